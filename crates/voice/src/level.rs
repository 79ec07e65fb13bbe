//! Loudness (EBU R128 integrated, via `ebur128`) normalised to a target, and silence trimmed at
//! both ends.

use crate::VoiceError;

/// The loudness we aim for (LUFS): speech on the web, about −16.
pub const TARGET_LUFS: f64 = -16.0;
/// Highest sample peak after the gain (−1 dBFS), so normalising never clips.
const PEAK_CEILING: f32 = 0.891;

/// What normalising did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loudness {
    /// Integrated loudness before (LUFS).
    pub before: f64,
    /// Gain applied (dB).
    pub gain_db: f64,
    /// Integrated loudness after (LUFS).
    pub after: f64,
    /// The peak ceiling held the gain back.
    pub peak_limited: bool,
}

/// Integrated loudness (LUFS) of a mono signal; `None` when it is too short or too quiet to gate.
pub fn integrated(samples: &[f32], rate: u32) -> Option<f64> {
    let mut m = ebur128::EbuR128::new(1, rate, ebur128::Mode::I).ok()?;
    m.add_frames_f32(samples).ok()?;
    let l = m.loudness_global().ok()?;
    l.is_finite().then_some(l)
}

/// Scale to [`TARGET_LUFS`]; peaks that would pass −1 dBFS are held down by a 5 ms look-ahead
/// limiter rather than held back by lowering the whole take (speech peaks 15–20 dB over its
/// loudness, so plain gain would often stop short of the target). Measured again after the
/// limiter, and the gain corrected twice at most.
pub fn normalise(samples: &mut [f32], rate: u32) -> Result<Loudness, VoiceError> {
    let before = integrated(samples, rate).ok_or(VoiceError::Silent)?;
    if samples.iter().all(|s| *s == 0.0) {
        return Err(VoiceError::Silent);
    }
    let original = samples.to_vec();
    let mut gain_db = TARGET_LUFS - before;
    let mut after = before;
    let mut limited = false;
    for _ in 0..3 {
        let g = 10f64.powf(gain_db / 20.0) as f32;
        for (s, o) in samples.iter_mut().zip(&original) {
            *s = o * g;
        }
        limited = limit(samples, rate);
        after = integrated(samples, rate).unwrap_or(before + gain_db);
        if (after - TARGET_LUFS).abs() < 0.2 {
            break;
        }
        // Each further dB over the ceiling costs the limiter more; never more than 30 dB.
        gain_db = (gain_db + TARGET_LUFS - after).min(30.0);
    }
    Ok(Loudness {
        before,
        gain_db,
        after,
        peak_limited: limited,
    })
}

/// Hold every |sample| under [`PEAK_CEILING`]: the gain each sample needs, its minimum over a
/// window of ±2.5 ms, then the mean over the same window. Each mean only averages minima whose
/// windows hold that sample, so it never exceeds the sample's own need: no overshoot, and the
/// gain moves in 5 ms ramps instead of clicks. Returns whether any gain was taken.
fn limit(samples: &mut [f32], rate: u32) -> bool {
    let need: Vec<f32> = samples
        .iter()
        .map(|s| (PEAK_CEILING / s.abs().max(1e-9)).min(1.0))
        .collect();
    if need.iter().all(|&g| g >= 1.0) {
        return false;
    }
    let half = ((rate as usize) / 400).max(1);
    let n = need.len();
    // Sliding minimum (monotone deque), window [i − half, i + half].
    let mut mins = vec![1.0f32; n];
    let mut dq: std::collections::VecDeque<usize> = std::collections::VecDeque::new();
    let mut next = 0usize;
    for (i, m) in mins.iter_mut().enumerate() {
        let hi = (i + half).min(n - 1);
        while next <= hi {
            while dq.back().is_some_and(|&b| need[b] >= need[next]) {
                dq.pop_back();
            }
            dq.push_back(next);
            next += 1;
        }
        while dq.front().is_some_and(|&f| f + half < i) {
            dq.pop_front();
        }
        *m = dq.front().map_or(1.0, |&f| need[f]);
    }
    // Sliding mean of the minima over the same window (running sum; edges average fewer).
    let mut sum = 0.0f64;
    let (mut lo, mut hi) = (0usize, 0usize);
    for i in 0..n {
        let (want_lo, want_hi) = (i.saturating_sub(half), (i + half).min(n - 1));
        while hi <= want_hi {
            sum += mins[hi] as f64;
            hi += 1;
        }
        while lo < want_lo {
            sum -= mins[lo] as f64;
            lo += 1;
        }
        let mean = (sum / (hi - lo) as f64) as f32;
        samples[i] *= mean.min(need[i]);
    }
    true
}

/// 10 ms frame levels (dBFS of the RMS).
pub fn frame_levels(samples: &[f32], rate: u32) -> (Vec<f64>, usize) {
    let hop = (rate as usize / 100).max(1);
    let levels = samples
        .chunks(hop)
        .map(|c| {
            let e = c.iter().map(|&s| (s as f64) * (s as f64)).sum::<f64>() / c.len() as f64;
            10.0 * (e + 1e-12).log10()
        })
        .collect();
    (levels, hop)
}

/// The sample range that holds the speech: the first and last 10 ms frames within 35 dB of the
/// loud frames (their 95th percentile) and above −55 dBFS, widened by 80 ms either side so no
/// onset or release is cut.
pub fn speech_range(samples: &[f32], rate: u32) -> Result<(usize, usize), VoiceError> {
    let (levels, hop) = frame_levels(samples, rate);
    let mut sorted: Vec<f64> = levels.clone();
    sorted.sort_by(f64::total_cmp);
    let loud = sorted
        .get(sorted.len() * 95 / 100)
        .copied()
        .ok_or(VoiceError::Silent)?;
    let floor = (loud - 35.0).max(-55.0);
    let first = levels.iter().position(|&l| l > floor);
    let last = levels.iter().rposition(|&l| l > floor);
    let (Some(a), Some(b)) = (first, last) else {
        return Err(VoiceError::Silent);
    };
    let pad = 8;
    let start = a.saturating_sub(pad) * hop;
    let end = ((b + 1 + pad) * hop).min(samples.len());
    if end <= start || loud < -60.0 {
        return Err(VoiceError::Silent);
    }
    Ok((start, end))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(rate: u32, secs: f64, amp: f32) -> Vec<f32> {
        (0..(rate as f64 * secs) as usize)
            .map(|i| amp * (i as f32 * 440.0 * std::f32::consts::TAU / rate as f32).sin())
            .collect()
    }

    #[test]
    fn a_quiet_tone_is_brought_to_minus_16_lufs() {
        let mut s = tone(16_000, 3.0, 0.01);
        let l = normalise(&mut s, 16_000).unwrap();
        assert!(l.before < -35.0, "{l:?}");
        assert!((l.after - TARGET_LUFS).abs() < 0.5, "{l:?}");
        assert!(!l.peak_limited);
    }

    #[test]
    fn loud_peaks_are_limited_and_the_target_still_reached() {
        // A quiet tone with full-scale clicks: the clicks may not pass −1 dBFS, and the
        // loudness still arrives at −16.
        let mut s = tone(16_000, 3.0, 0.02);
        for k in 0..6 {
            s[4000 + k * 7000] = 0.9;
        }
        let l = normalise(&mut s, 16_000).unwrap();
        assert!(l.peak_limited);
        assert!((l.after - TARGET_LUFS).abs() < 0.5, "{l:?}");
        assert!(s.iter().all(|x| x.abs() <= PEAK_CEILING + 1e-5));
    }

    #[test]
    fn silence_is_refused() {
        let mut s = vec![0.0f32; 48_000];
        assert!(matches!(normalise(&mut s, 16_000), Err(VoiceError::Silent)));
        assert!(matches!(speech_range(&s, 16_000), Err(VoiceError::Silent)));
    }

    #[test]
    fn silence_is_trimmed_to_80_ms_either_side() {
        let rate = 16_000;
        let mut s = vec![0.0f32; rate as usize];
        s.extend(tone(rate, 1.0, 0.3));
        s.extend(vec![0.0f32; 2 * rate as usize]);
        let (a, b) = speech_range(&s, rate).unwrap();
        assert_eq!(a, 16_000 - 1280);
        assert_eq!(b, 32_000 + 1280);
    }
}
