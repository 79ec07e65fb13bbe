//! Every way a recording can lie gets its own clear refusal (issue 14, "Limits and bad input").

use std::path::{Path, PathBuf};
use std::process::Command;
use voice::{decode_file, Caps, VoiceError};

fn wav_header(rate: u32, data_bytes: u32) -> Vec<u8> {
    let mut h = Vec::new();
    h.extend(b"RIFF");
    h.extend((36u32.wrapping_add(data_bytes)).to_le_bytes());
    h.extend(b"WAVEfmt ");
    h.extend(16u32.to_le_bytes());
    h.extend(1u16.to_le_bytes()); // PCM
    h.extend(1u16.to_le_bytes()); // mono
    h.extend(rate.to_le_bytes());
    h.extend((rate * 2).to_le_bytes());
    h.extend(2u16.to_le_bytes());
    h.extend(16u16.to_le_bytes());
    h.extend(b"data");
    h.extend(data_bytes.to_le_bytes());
    h
}

/// A 2 s 440 Hz tone as a 16 kHz WAV.
fn tone_wav(secs: f64) -> Vec<u8> {
    let n = (16_000.0 * secs) as u32;
    let mut b = wav_header(16_000, n * 2);
    for i in 0..n {
        let s =
            (0.3 * (i as f32 * 440.0 * std::f32::consts::TAU / 16_000.0).sin() * 32767.0) as i16;
        b.extend(s.to_le_bytes());
    }
    b
}

fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn ext(p: &Path) -> Option<&str> {
    p.extension().and_then(|e| e.to_str())
}

#[test]
fn a_good_wav_decodes_to_its_length() {
    let d = tempfile::tempdir().unwrap();
    let p = put(d.path(), "ok.wav", &tone_wav(2.0));
    let a = decode_file(&p, ext(&p), &Caps::default()).unwrap();
    assert_eq!(a.rate, 16_000);
    assert_eq!(a.samples.len(), 32_000);
}

#[test]
fn a_zero_length_file_is_empty() {
    let d = tempfile::tempdir().unwrap();
    let p = put(d.path(), "empty.wav", b"");
    let e = decode_file(&p, ext(&p), &Caps::default()).unwrap_err();
    assert_eq!(e, VoiceError::Empty);
    assert!(e.to_string().contains("empty"), "{e}");
}

#[test]
fn a_png_renamed_wav_is_named_as_a_png() {
    let d = tempfile::tempdir().unwrap();
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend([0u8; 64]);
    let p = put(d.path(), "voice.wav", &png);
    let e = decode_file(&p, ext(&p), &Caps::default()).unwrap_err();
    assert!(e.to_string().contains("a PNG image"), "{e}");
}

#[test]
fn random_bytes_are_not_a_recording() {
    let d = tempfile::tempdir().unwrap();
    let junk: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let p = put(d.path(), "voice.mp3", &junk);
    let e = decode_file(&p, ext(&p), &Caps::default()).unwrap_err();
    assert!(
        matches!(
            e,
            VoiceError::NotAudio(_) | VoiceError::Empty | VoiceError::Damaged(_)
        ),
        "{e:?}"
    );
}

#[test]
fn a_ten_hour_silent_wav_header_is_refused_before_decoding() {
    // The header announces 10 h at 16 kHz; a second of silence follows.
    let d = tempfile::tempdir().unwrap();
    let mut b = wav_header(16_000, 10 * 3600 * 16_000 * 2);
    b.extend(vec![0u8; 32_000]);
    let p = put(d.path(), "long.wav", &b);
    let e = decode_file(&p, ext(&p), &Caps::default()).unwrap_err();
    assert!(
        matches!(e, VoiceError::TooLong(s, _) if s > 35_000.0),
        "{e:?}"
    );
    assert!(e.to_string().contains("at most 60 s"), "{e}");
}

#[test]
fn a_wav_cut_short_of_its_header_is_truncated() {
    let d = tempfile::tempdir().unwrap();
    let full = tone_wav(4.0);
    let p = put(d.path(), "cut.wav", &full[..full.len() / 2]);
    let e = decode_file(&p, ext(&p), &Caps::default()).unwrap_err();
    assert!(matches!(e, VoiceError::Truncated(..)), "{e:?}");
    assert!(e.to_string().contains("cut off"), "{e}");
}

#[test]
fn over_a_minute_is_too_long() {
    let d = tempfile::tempdir().unwrap();
    let p = put(d.path(), "long.wav", &tone_wav(61.0));
    let e = decode_file(&p, ext(&p), &Caps::default()).unwrap_err();
    assert!(matches!(e, VoiceError::TooLong(..)), "{e:?}");
}

#[test]
fn a_4_khz_rate_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let mut b = wav_header(4_000, 8_000);
    b.extend(vec![0u8; 8_000]);
    let p = put(d.path(), "low.wav", &b);
    let e = decode_file(&p, ext(&p), &Caps::default()).unwrap_err();
    assert_eq!(e, VoiceError::Rate(4_000, 8_000, 192_000));
}

#[test]
fn a_silent_recording_is_refused_by_the_trim() {
    let d = tempfile::tempdir().unwrap();
    let mut b = wav_header(16_000, 64_000);
    b.extend(vec![0u8; 64_000]);
    let p = put(d.path(), "silent.wav", &b);
    let a = decode_file(&p, ext(&p), &Caps::default()).unwrap();
    assert_eq!(voice::prepare(a).unwrap_err(), VoiceError::Silent);
}

/// MP3, OGG/Vorbis, FLAC and M4A/AAC from ffmpeg all decode; an MP3 cut in half is truncated.
#[test]
fn every_accepted_format_decodes_and_a_cut_mp3_is_truncated() {
    if Command::new("ffmpeg").arg("-version").output().is_err() {
        assert!(
            std::env::var_os("FACEGREET_REQUIRE_ESPEAK").is_none(),
            "ffmpeg is required"
        );
        return;
    }
    let d = tempfile::tempdir().unwrap();
    let wav = put(d.path(), "tone.wav", &tone_wav(3.0));
    for (name, codec) in [
        ("t.mp3", ["-c:a", "libmp3lame"]),
        ("t.ogg", ["-c:a", "libvorbis"]),
        ("t.flac", ["-c:a", "flac"]),
        ("t.m4a", ["-c:a", "aac"]),
    ] {
        let out = d.path().join(name);
        let ok = Command::new("ffmpeg")
            .args(["-v", "error", "-y", "-i"])
            .arg(&wav)
            .args(codec)
            .arg(&out)
            .status()
            .unwrap()
            .success();
        assert!(ok, "ffmpeg {name}");
        let a = decode_file(&out, ext(&out), &Caps::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            (a.duration() - 3.0).abs() < 0.1,
            "{name}: {} s",
            a.duration()
        );
        if name == "t.mp3" {
            let bytes = std::fs::read(&out).unwrap();
            let cut = put(d.path(), "cut.mp3", &bytes[..bytes.len() / 2]);
            let e = decode_file(&cut, ext(&cut), &Caps::default()).unwrap_err();
            assert!(matches!(e, VoiceError::Truncated(..)), "{e:?}");
        }
    }
}
