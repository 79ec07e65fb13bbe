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
    /// The path's cost over [`crate::dtw::unordered_cost`]: near 1 when the recording says the
    /// reference's sounds in its order.
    pub order: f64,
    /// Share of half-second stretches warped past 3× either way ([`crate::dtw::Path::crooked`]).
    pub crooked: f64,
}

/// Highest frequency the features look at: speech's useful band, and below both Nyquists.
fn fmax(a: u32, b: u32) -> f64 {
    (a.min(b) as f64 / 2.0 * 0.95).min(7_600.0)
}

/// Align the reference's onsets to `recording`.
pub fn align(
    reference: &Reference<'_>,
    recording: &[f32],
    rate: u32,
) -> Result<Alignment, VoiceError> {
    let top = fmax(reference.rate, rate);
    let matched = with_floor_of(reference, recording, rate);
    let a = mfcc(&matched, reference.rate, top);
    let b = mfcc(recording, rate, top);
    let path = dtw(&a, &b)?;
    let duration = recording.len() as f64 / rate as f64;
    let onsets = carry(&path, &a, &b, reference.onsets, duration);
    Ok(Alignment {
        onsets,
        cost: path.cost,
        order: path.cost / crate::dtw::unordered_cost(&a, &b).max(1e-6),
        crooked: path.crooked,
    })
}

/// The reading brought to the recording's loudness, with the recording's noise floor added
/// (white noise at the RMS of its quietest 5 % of frames): a synthesis is digitally silent
/// between words and a microphone never is, and pauses should look alike to the warp.
fn with_floor_of(reference: &Reference<'_>, recording: &[f32], rate: u32) -> Vec<f32> {
    let mut out = reference.samples.to_vec();
    let (la, lb) = (
        crate::level::integrated(&out, reference.rate),
        crate::level::integrated(recording, rate),
    );
    if let (Some(la), Some(lb)) = (la, lb) {
        let g = 10f64.powf((lb - la) / 20.0) as f32;
        for s in &mut out {
            *s *= g;
        }
    }
    let (levels, _) = crate::level::frame_levels(recording, rate);
    let mut sorted = levels;
    sorted.sort_by(f64::total_cmp);
    let floor_db = sorted
        .get(sorted.len() / 20)
        .copied()
        .unwrap_or(-90.0)
        .max(-90.0);
    let amp = 10f64.powf(floor_db / 20.0) as f32 * 3f32.sqrt();
    // A fixed-seed LCG: the same inputs give the same alignment.
    let mut x: u32 = 0x2545_f491;
    for s in &mut out {
        x = x.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        *s += amp * ((x >> 8) as f32 / (1u32 << 23) as f32 - 1.0);
    }
    out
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
