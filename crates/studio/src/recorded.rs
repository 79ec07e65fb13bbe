//! A recorded voice into a message directory (issue 14): decoded with caps, −16 LUFS, silence
//! trimmed, and phonemes from aligning eSpeak's reading of the text to it, or visemes from the
//! audio alone when there is no text.

use crate::greeting::Speaker;
use anyhow::Context;
use movie::Voice;
use std::path::Path;
use tracks::{Life, Message, Phoneme, PhonemeTrack, FORMAT_TAG, FORMAT_VERSION};

/// How the lips were found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LipSource {
    /// The text's phonemes aligned to the recording.
    Aligned,
    /// Level and spectrum only (no text).
    AudioOnly,
}

/// What was done to a recording.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecordingReport {
    /// Container/codec as decoded.
    pub format: String,
    /// Seconds as uploaded.
    pub uploaded: f64,
    /// Seconds kept.
    pub kept: f64,
    /// Seconds trimmed at the start and the end.
    pub trimmed: (f64, f64),
    /// Integrated loudness before and after (LUFS), and the gain (dB).
    pub loudness: (f64, f64, f64),
    /// The gain was held back so the peak stays under −1 dBFS.
    pub peak_limited: bool,
    /// Aligned or audio only.
    pub lips: LipSource,
    /// Mean MFCC distance along the alignment (about 2–3 for the same words).
    pub cost: Option<f64>,
    /// Share of half-second stretches the alignment warped past 3× (0 for no text).
    pub crooked: f64,
    /// The alignment's cost over the cost of matching sounds in any order (0 for no text).
    pub order: f64,
    /// Seconds spent aligning (synthesis included).
    pub align_seconds: f64,
    /// Said to the admin on the review page.
    pub note: String,
}

/// The words probably differ from the text when the warp lurches in more than this share of
/// half-second stretches, or when its cost is more than [`SUSPECT_ORDER`] times that of
/// matching the sounds in any order. Measured (BENCHMARKS.md, "Recorded voices"): the same
/// words gave (0.00, 1.30) for eSpeak's own take and (0.02, 1.48) for a LibriVox reader; other
/// words gave (0.00, 2.49) and (0.33, 1.40). Each case trips one of the two, and neither
/// reading of the right words comes near.
const SUSPECT_CROOKED: f64 = 0.15;
/// See [`SUSPECT_CROOKED`].
const SUSPECT_ORDER: f64 = 1.9;
/// Highest rate stored (the movies carry 48 kHz at most).
const MAX_RATE: u32 = 48_000;

/// What to make of a recording.
#[derive(Debug, Clone, Copy)]
pub struct Recording<'a> {
    /// The upload.
    pub path: &'a Path,
    /// Its extension, as a hint (`mp3`).
    pub ext: Option<&'a str>,
    /// What is said, if known.
    pub text: Option<&'a str>,
    /// Our language code.
    pub lang: &'a str,
    /// The eSpeak voice that reads the text for the alignment.
    pub speaker: Speaker<'a>,
}

/// Decode and check a recording without keeping it (the upload's verdict).
pub fn check(path: &Path, ext: Option<&str>) -> Result<voice::Audio, voice::VoiceError> {
    let a = voice::decode_file(path, ext, &voice::Caps::default())?;
    voice::speech_range(&a.samples, a.rate)?;
    Ok(a)
}

/// Phoneme onsets of `text` placed on prepared samples; the track and the alignment cost.
pub fn align_text(
    text: &str,
    speaker: Speaker<'_>,
    lang: &str,
    samples: &[f32],
    rate: u32,
) -> anyhow::Result<(PhonemeTrack, voice::Alignment)> {
    let s = espeak::speak_with(text, speaker.name, speaker.wpm, speaker.pitch)?;
    let synth: Vec<f32> = s.samples.iter().map(|&x| x as f32 / 32768.0).collect();
    // The synthesis is trimmed like the recording, so both warps start and end on speech.
    let (a, b) = voice::speech_range(&synth, s.sample_rate)
        .context("eSpeak's reading of the text is silent")?;
    let shift = a as f64 / s.sample_rate as f64;
    let synth_len = (b - a) as f64 / s.sample_rate as f64;
    let onsets: Vec<f64> = s
        .phonemes
        .iter()
        .map(|p| (p.start - shift).clamp(0.0, synth_len))
        .collect();
    let r = voice::Reference {
        samples: &synth[a..b],
        rate: s.sample_rate,
        onsets: &onsets,
    };
    let al = voice::align(&r, samples, rate)?;
    let duration = samples.len() as f64 / rate as f64;
    let phonemes = s
        .phonemes
        .iter()
        .enumerate()
        .map(|(i, p)| Phoneme {
            start: al.onsets[i],
            end: al
                .onsets
                .get(i + 1)
                .copied()
                .unwrap_or(duration)
                .max(al.onsets[i]),
            symbol: p.name.clone(),
        })
        .collect();
    Ok((
        PhonemeTrack {
            symbols: format!("espeak:{lang}"),
            phonemes,
        },
        al,
    ))
}

/// Make `message.json` + `voice.wav` in `dir` from a recording.
pub fn message_from_recording(
    rec: &Recording<'_>,
    id: &str,
    category: &str,
    dir: &Path,
) -> anyhow::Result<(Message, RecordingReport)> {
    let audio = voice::decode_file(rec.path, rec.ext, &voice::Caps::default())?;
    let format = audio.format.clone();
    let uploaded = audio.duration();
    let mut p = voice::prepare(audio)?;
    if p.rate > MAX_RATE {
        let v = Voice {
            samples: std::mem::take(&mut p.samples),
            rate: p.rate,
        }
        .resampled(MAX_RATE);
        p.samples = v.samples;
        p.rate = MAX_RATE;
    }
    let duration = p.samples.len() as f64 / p.rate as f64;
    tracks::check_duration(duration)?;
    let started = std::time::Instant::now();
    let text = rec.text.map(str::trim).filter(|t| !t.is_empty());
    let (mut crooked, mut order) = (0.0, 0.0);
    let (phonemes, lips, cost, note) = match text {
        Some(t) => {
            let (track, al) = align_text(t, rec.speaker, rec.lang, &p.samples, p.rate)?;
            let cost = al.cost;
            crooked = al.crooked;
            order = al.order;
            let note = if al.crooked > SUSPECT_CROOKED || al.order > SUSPECT_ORDER {
                format!(
                    "The recording may not say this text: the alignment lurched in {:.0} % of it and cost {:.1}× an unordered match (readings of the same words stay under {:.0} % and {SUSPECT_ORDER:.1}×). Check the text and its language ({}).",
                    al.crooked * 100.0,
                    al.order,
                    SUSPECT_CROOKED * 100.0,
                    rec.lang
                )
            } else {
                format!(
                    "The text's {} phonemes were aligned to the recording.",
                    track.phonemes.len()
                )
            };
            (track, LipSource::Aligned, Some(cost), note)
        }
        None => {
            let segs = voice::lips::from_audio(&p.samples, p.rate);
            let track = PhonemeTrack {
                symbols: "viseme".into(),
                phonemes: segs
                    .into_iter()
                    .map(|s| Phoneme {
                        start: s.start.min(duration),
                        end: s.end.min(duration),
                        symbol: s.viseme.into(),
                    })
                    .collect(),
            };
            let note = "No text was given: the lips follow the sound alone (loudness and spectrum → open, closed, rounded), not the words. Add the text for lips that say them.".to_string();
            (track, LipSource::AudioOnly, None, note)
        }
    };
    let align_seconds = started.elapsed().as_secs_f64();
    let msg = Message {
        format: FORMAT_TAG.into(),
        version: FORMAT_VERSION,
        id: id.into(),
        category: category.into(),
        text: text.unwrap_or("").into(),
        lang: rec.lang.into(),
        speak: None,
        voice: "voice.wav".into(),
        duration,
        phonemes: Some(phonemes),
        lips: None,
        expression: None,
        life: Life {
            seed: id
                .bytes()
                .fold(1u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64)),
            ..Life::default()
        },
    };
    msg.check_size()?;
    let pcm: Vec<i16> = p
        .samples
        .iter()
        .map(|&s| (s.clamp(-1.0, 1.0) * 32767.0).round() as i16)
        .collect();
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    crate::atomic::write(
        &dir.join("voice.wav"),
        &movie::audio::wav_bytes(&pcm, p.rate)?,
    )?;
    crate::atomic::write(
        &dir.join("message.json"),
        serde_json::to_string_pretty(&msg)?.as_bytes(),
    )?;
    let report = RecordingReport {
        format,
        uploaded,
        kept: duration,
        trimmed: p.trimmed,
        loudness: (p.loudness.before, p.loudness.after, p.loudness.gain_db),
        peak_limited: p.loudness.peak_limited,
        lips,
        cost,
        crooked,
        order,
        align_seconds,
        note,
    };
    Ok((msg, report))
}
