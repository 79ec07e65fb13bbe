//! A text's phonemes placed on a recording (aeneas's method): the text is synthesised (by the
//! caller, with eSpeak NG, whose phoneme onsets are exact for its own audio), both signals are
//! turned into MFCCs, DTW warps the synthesis onto the recording, and every onset is carried
//! through the warp.

use crate::dtw::{dtw, Path};
use crate::mfcc::{mfcc, Features, HOP, WINDOW};
use crate::VoiceError;

/// A synthesis of the text with its phoneme onsets (seconds from its first sample).
#[derive(Debug, Clone, Copy)]
pub struct Reference<'a> {
    /// Mono samples.
    pub samples: &'a [f32],
    /// Hz.
    pub rate: u32,
    /// Onsets in order.
    pub onsets: &'a [f64],
}

/// Onsets carried onto the recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// One per reference onset, seconds from the recording's first sample, non-decreasing.
    pub onsets: Vec<f64>,
    /// Mean MFCC distance along the path (about 2–3 for the same words; higher when the words
    /// differ).
    pub cost: f64,
}

/// Highest frequency the features look at: speech's useful band, and below both Nyquists.
fn fmax(a: u32, b: u32) -> f64 {
    (a.min(b) as f64 / 2.0 * 0.95).min(7_600.0)
}

/// Align the reference's onsets to `recording`.
pub fn align(reference: &Reference<'_>, recording: &[f32], rate: u32) -> Result<Alignment, VoiceError> {
    let top = fmax(reference.rate, rate);
    let a = mfcc(reference.samples, reference.rate, top);
    let b = mfcc(recording, rate, top);
    let path = dtw(&a, &b)?;
    let duration = recording.len() as f64 / rate as f64;
    let onsets = carry(&path, &a, &b, reference.onsets, duration);
    Ok(Alignment {
        onsets,
        cost: path.cost,
    })
}

/// Time of frame `i`'s centre.
fn centre(i: f64) -> f64 {
    i * HOP + WINDOW / 2.0
}

/// Each onset through the warp: the path's rows give, for each reference frame, the middle of
/// the recording frames it meets; between frame centres the map is linear.
fn carry(path: &Path, a: &Features, b: &Features, onsets: &[f64], duration: f64) -> Vec<f64> {
    let map: Vec<f64> = path
        .rows
        .iter()
        .map(|&(lo, hi)| (lo + hi) as f64 / 2.0)
        .collect();
    let last_a = (a.frames - 1) as f64;
    let last_b = (b.frames - 1) as f64;
    let mut out = Vec::with_capacity(onsets.len());
    let mut floor = 0.0f64;
    for &t in onsets {
        let x = ((t - WINDOW / 2.0) / HOP).clamp(0.0, last_a);
        let i = x.floor() as usize;
        let f = x - i as f64;
        let y = if i + 1 < map.len() {
            map[i] * (1.0 - f) + map[i + 1] * f
        } else {
            map[i]
        };
        let mut tb = centre(y.clamp(0.0, last_b));
        // The ends: before the first centre and after the last, time passes at the same rate.
        if x <= 0.0 {
            tb = t.min(centre(0.0));
        }
        let tb = tb.clamp(floor, duration);
        floor = tb;
        out.push(tb);
    }
    out
}
