//! A recorded voice becomes a message whose phonemes fall where the recording says them
//! (issue 14). The "recording" is eSpeak NG reading the text at another rate and pitch than
//! the aligner's own reading, with silence around it, put through ffmpeg's MP3 and Vorbis
//! encoders; its own phoneme events are the truth.

use std::path::Path;
use std::process::Command;
use studio::greeting::Speaker;
use studio::recorded::{message_from_recording, LipSource, Recording};

const TEXT: &str = "Happy birthday to you, my dear friend. I hope this year brings you joy, \
                    good health and many happy surprises.";

fn tools_here() -> bool {
    let ffmpeg = Command::new("ffmpeg").arg("-version").output().is_ok();
    if espeak::available() && ffmpeg {
        return true;
    }
    assert!(
        std::env::var_os("FACEGREET_REQUIRE_ESPEAK").is_none(),
        "eSpeak NG and ffmpeg are required (FACEGREET_REQUIRE_ESPEAK is set)"
    );
    eprintln!("skipped: eSpeak NG or ffmpeg missing");
    false
}

/// The recording as WAV with `lead` s of silence before and 0.7 s after; its true onsets.
fn record(dir: &Path, lead: f64) -> (std::path::PathBuf, Vec<(f64, String)>) {
    let s = espeak::speak_with(TEXT, "en", 120, 75).expect("speak");
    let pad = |secs: f64| vec![0i16; (secs * s.sample_rate as f64) as usize];
    let mut pcm = pad(lead);
    pcm.extend(&s.samples);
    pcm.extend(pad(0.7));
    let wav = dir.join("take.wav");
    std::fs::write(&wav, movie::audio::wav_bytes(&pcm, s.sample_rate).unwrap()).unwrap();
    let truth = s
        .phonemes
        .iter()
        .map(|p| (p.start + lead, p.name.clone()))
        .collect();
    (wav, truth)
}

fn encode(wav: &Path, out: &Path, codec: &[&str]) {
    let st = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-i"])
        .arg(wav)
        .args(codec)
        .arg(out)
        .status()
        .expect("ffmpeg");
    assert!(st.success(), "ffmpeg {codec:?}");
}

/// Median and 90th percentile of |aligned − true| over the phoneme onsets.
fn errors(file: &Path, ext: &str, truth: &[(f64, String)]) -> (f64, f64, usize) {
    let dir = tempfile::tempdir().unwrap();
    let rec = Recording {
        path: file,
        ext: Some(ext),
        text: Some(TEXT),
        lang: "en",
        speaker: Speaker {
            name: "en",
            wpm: 150,
            pitch: 50,
        },
    };
    let (msg, report) = message_from_recording(&rec, "t", "birthday", dir.path()).unwrap();
    assert_eq!(report.lips, LipSource::Aligned);
    assert!(
        (report.loudness.1 - voice::TARGET_LUFS).abs() < 1.0,
        "{report:?}"
    );
    assert!(dir.path().join("voice.wav").exists());
    let got = msg.phonemes.unwrap().phonemes;
    let names: Vec<&str> = got.iter().map(|p| p.symbol.as_str()).collect();
    let want: Vec<&str> = truth.iter().map(|(_, n)| n.as_str()).collect();
    assert_eq!(
        names, want,
        "the same text at another rate gives the same phonemes"
    );
    let lead = report.trimmed.0;
    let mut err: Vec<f64> = got
        .iter()
        .zip(truth)
        .map(|(p, (t, _))| (p.start - (t - lead)).abs())
        .collect();
    err.sort_by(f64::total_cmp);
    let n = err.len();
    // What no alignment at all would score: our reading's onsets stretched to the take's length.
    let ours = espeak::speak_with(TEXT, "en", 150, 50).unwrap();
    let scale = msg.duration / (ours.samples.len() as f64 / ours.sample_rate as f64);
    let mut naive: Vec<f64> = ours
        .phonemes
        .iter()
        .zip(truth)
        .map(|(p, (t, _))| (p.start * scale - (t - lead)).abs())
        .collect();
    naive.sort_by(f64::total_cmp);
    assert!(
        err[n / 2] * 3.0 < naive[n / 2],
        "the warp should beat a straight stretch ({:.1} ms) by far",
        naive[n / 2] * 1e3
    );
    (err[n / 2], err[n * 9 / 10], n)
}

#[test]
fn aligned_phonemes_fall_within_40_ms_of_the_recordings_own_onsets() {
    if !tools_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (wav, truth) = record(dir.path(), 0.5);
    let mp3 = dir.path().join("take.mp3");
    encode(&wav, &mp3, &["-c:a", "libmp3lame", "-b:a", "64k"]);
    let ogg = dir.path().join("take.ogg");
    encode(&wav, &ogg, &["-c:a", "libvorbis", "-q:a", "3"]);
    for (file, ext) in [(&mp3, "mp3"), (&ogg, "ogg")] {
        let (median, p90, n) = errors(file, ext, &truth);
        eprintln!(
            "{ext}: {n} onsets, median {:.1} ms, p90 {:.1} ms",
            median * 1e3,
            p90 * 1e3
        );
        // The bound; DTW over 10 ms frames typically lands at 10–20 ms here.
        assert!(
            median <= 0.040,
            "{ext}: median error {:.1} ms",
            median * 1e3
        );
    }
}

#[test]
fn without_text_the_lips_follow_the_sound_and_say_so() {
    if !tools_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (wav, _) = record(dir.path(), 0.3);
    let out = dir.path().join("msg");
    let rec = Recording {
        path: &wav,
        ext: Some("wav"),
        text: None,
        lang: "en",
        speaker: Speaker {
            name: "en",
            wpm: 150,
            pitch: 50,
        },
    };
    let (msg, report) = message_from_recording(&rec, "t", "birthday", &out).unwrap();
    assert_eq!(report.lips, LipSource::AudioOnly);
    assert!(report.note.contains("No text"), "{}", report.note);
    let track = msg.phonemes.unwrap();
    assert_eq!(track.symbols, "viseme");
    let open = track
        .phonemes
        .iter()
        .filter(|p| matches!(p.symbol.as_str(), "aa" | "E" | "ou"))
        .count();
    // About 30 syllables: the mouth opens for many of them, and closes between.
    assert!(open >= 8, "{open} open segments: {:?}", track.phonemes);
    assert!(track
        .phonemes
        .iter()
        .any(|p| p.symbol == "PP" || p.symbol == "sil"));
    // Trimmed: the 0.3 s lead is gone, save 80 ms.
    assert!((report.trimmed.0 - 0.22).abs() < 0.03, "{report:?}");
}

#[test]
fn a_recording_of_other_words_than_the_text_is_flagged_on_the_review_note() {
    if !tools_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (wav, _) = record(dir.path(), 0.3);
    let speaker = Speaker {
        name: "en",
        wpm: 150,
        pitch: 50,
    };
    let said = |text: &'static str, out: &str| {
        let rec = Recording {
            path: &wav,
            ext: Some("wav"),
            text: Some(text),
            lang: "en",
            speaker,
        };
        message_from_recording(&rec, "t", "birthday", &dir.path().join(out))
            .unwrap()
            .1
    };
    let right = said(TEXT, "right");
    assert!(right.note.contains("were aligned"), "{right:?}");
    let wrong = said(
        "The quick brown fox jumps over the lazy dog, then naps under the old oak tree \
         until the farmer calls everyone in for supper at seven.",
        "wrong",
    );
    eprintln!(
        "crooked: right {:.2}, wrong {:.2}; order: right {:.2}, wrong {:.2}",
        right.crooked, wrong.crooked, right.order, wrong.order
    );
    assert!(wrong.note.contains("may not say this text"), "{wrong:?}");
}
