//! Dynamic time warping of two feature sequences inside a Sakoe–Chiba band around the straight
//! line from (0, 0) to (n−1, m−1): steps (1,0), (0,1), (1,1), Euclidean frame distance. Memory
//! is one byte per band cell plus two rows of costs, so a minute against a minute (6,000 ×
//! 6,000 frames) stays near 15 MB.

use crate::mfcc::{Features, COEFFS};
use crate::VoiceError;

/// Most cells one alignment may visit (a minute each way with a 40 % band).
const MAX_CELLS: usize = 40_000_000;

/// The warping path as, for each frame of `a`, the first and last frame of `b` it meets.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// `rows[i] = (first j, last j)`.
    pub rows: Vec<(usize, usize)>,
    /// Mean frame distance along the path.
    pub cost: f64,
    /// Share of 0.5 s stretches of `a` that the path squeezes or stretches past 3× (speech
    /// read at another pace stays near 1×; words that differ make the warp lurch).
    pub crooked: f64,
}

/// Mean distance from every 4th frame of `b` to its nearest frame of `a`, in any order: the
/// cost a warp could reach if order did not matter. A path near it follows the same sounds in
/// the same order; words that differ force the path well above it.
pub fn unordered_cost(a: &Features, b: &Features) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for j in (0..b.frames).step_by(4) {
        let rb = b.row(j);
        let best = (0..a.frames)
            .map(|i| dist(a.row(i), rb))
            .fold(f32::INFINITY, f32::min);
        if best.is_finite() {
            sum += best as f64;
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// See [`Path::crooked`].
fn crooked(rows: &[(usize, usize)]) -> f64 {
    const SPAN: usize = 50;
    if rows.len() <= SPAN {
        return 0.0;
    }
    let mid = |r: &(usize, usize)| (r.0 + r.1) as f64 / 2.0;
    let (mut bad, mut all) = (0usize, 0usize);
    for i in (0..rows.len() - SPAN).step_by(SPAN / 2) {
        let slope = (mid(&rows[i + SPAN]) - mid(&rows[i])) / SPAN as f64;
        all += 1;
        if !(1.0 / 3.0..=3.0).contains(&slope) {
            bad += 1;
        }
    }
    bad as f64 / all as f64
}

fn dist(a: &[f32], b: &[f32]) -> f32 {
    let mut s = 0.0;
    for k in 0..COEFFS {
        let d = a[k] - b[k];
        s += d * d;
    }
    s.sqrt()
}

/// Half-width of the band for sequences of `n` and `m` frames: 40 % of the longer, at least
/// 1.5 s (150 frames), so pauses placed differently still fit.
fn band(n: usize, m: usize) -> usize {
    (n.max(m) * 2 / 5).max(150)
}

/// Align `a` to `b`.
pub fn dtw(a: &Features, b: &Features) -> Result<Path, VoiceError> {
    let (n, m) = (a.frames, b.frames);
    if n < 2 || m < 2 {
        return Err(VoiceError::TooShort);
    }
    let w = band(n, m);
    let centre = |i: usize| i * (m - 1) / (n - 1);
    let span = |i: usize| {
        let c = centre(i);
        (c.saturating_sub(w), (c + w).min(m - 1))
    };
    let cells: usize = (0..n).map(|i| span(i).1 - span(i).0 + 1).sum();
    if cells > MAX_CELLS {
        return Err(VoiceError::TooLong(
            (n.max(m) as f64) * crate::mfcc::HOP,
            60.0,
        ));
    }
    // dir: 0 = diagonal, 1 = from (i−1, j), 2 = from (i, j−1).
    let mut dirs: Vec<u8> = Vec::with_capacity(cells);
    let mut offsets: Vec<(usize, usize, usize)> = Vec::with_capacity(n); // (lo, hi, start in dirs)
    let mut prev = vec![f32::INFINITY; m];
    let mut cur = vec![f32::INFINITY; m];
    for i in 0..n {
        let (lo, hi) = span(i);
        offsets.push((lo, hi, dirs.len()));
        let ra = a.row(i);
        for j in lo..=hi {
            let d = dist(ra, b.row(j));
            let (best, dir) = if i == 0 && j == 0 {
                (0.0, 0u8)
            } else {
                let diag = if i > 0 && j > 0 {
                    prev[j - 1]
                } else {
                    f32::INFINITY
                };
                let up = if i > 0 { prev[j] } else { f32::INFINITY };
                let left = if j > lo { cur[j - 1] } else { f32::INFINITY };
                if diag <= up && diag <= left {
                    (diag, 0)
                } else if up <= left {
                    (up, 1)
                } else {
                    (left, 2)
                }
            };
            cur[j] = best + d;
            dirs.push(dir);
        }
        // Cells outside this row's band are unreachable from the next row.
        if i > 0 {
            let (plo, phi, _) = offsets[i - 1];
            for v in &mut prev[plo..=phi] {
                *v = f32::INFINITY;
            }
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    let total = prev[m - 1];
    if !total.is_finite() {
        return Err(VoiceError::Align("no path fits the band".into()));
    }
    let mut rows = vec![(usize::MAX, 0usize); n];
    let (mut i, mut j) = (n - 1, m - 1);
    let mut steps = 0usize;
    loop {
        let r = &mut rows[i];
        r.0 = r.0.min(j);
        r.1 = r.1.max(j);
        steps += 1;
        if i == 0 && j == 0 {
            break;
        }
        let (lo, _, start) = offsets[i];
        match dirs[start + (j - lo)] {
            0 => {
                i -= 1;
                j -= 1;
            }
            1 => i -= 1,
            _ => j -= 1,
        }
    }
    let warp = crooked(&rows);
    Ok(Path {
        rows,
        cost: total as f64 / steps as f64,
        crooked: warp,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seq(values: &[f32]) -> Features {
        let mut data = Vec::new();
        for &v in values {
            data.extend(std::iter::repeat_n(v, COEFFS));
        }
        Features {
            data,
            frames: values.len(),
        }
    }

    #[test]
    fn a_sequence_played_twice_as_slow_maps_each_frame_to_two() {
        let a: Vec<f32> = (0..200).map(|i| (i as f32 * 0.1).sin()).collect();
        let b: Vec<f32> = (0..400).map(|i| (i as f32 * 0.05).sin()).collect();
        let p = dtw(&seq(&a), &seq(&b)).unwrap();
        for (i, &(lo, hi)) in p.rows.iter().enumerate().skip(5).take(190) {
            let mid = (lo + hi) as f64 / 2.0;
            assert!((mid - 2.0 * i as f64).abs() <= 2.5, "row {i}: {lo}..{hi}");
        }
    }

    #[test]
    fn identical_sequences_take_the_diagonal_at_no_cost() {
        let a: Vec<f32> = (0..300).map(|i| ((i * 37) % 11) as f32).collect();
        let p = dtw(&seq(&a), &seq(&a)).unwrap();
        assert!(p.cost < 1e-6);
        assert!(p.rows.iter().enumerate().all(|(i, &r)| r == (i, i)));
    }
}
