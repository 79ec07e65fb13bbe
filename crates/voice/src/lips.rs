//! Lips from the audio alone, for a recording without its text: each 10 ms frame is classed by
//! its level and spectrum into silence, closed, open, spread or rounded, the classes are
//! smoothed, and runs become viseme segments (`sil`, `PP`, `aa`, `E`, `ou`, `SS`) that go
//! through the same coarticulation as phonemes. A rough guide, and the review page says so.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// One timed viseme name.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Seconds.
    pub start: f64,
    /// Seconds.
    pub end: f64,
    /// A viseme name (`sil`, `PP`, `aa`, `E`, `ou`, `SS`).
    pub viseme: &'static str,
}

const HOP: f64 = 0.010;
/// Shortest run kept (a syllable's nucleus is 60–250 ms).
const MIN_RUN: usize = 6;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    Sil,
    Closed,
    Open,
    Spread,
    Round,
    Hiss,
}

impl Class {
    fn viseme(self) -> &'static str {
        match self {
            Class::Sil => "sil",
            Class::Closed => "PP",
            Class::Open => "aa",
            Class::Spread => "E",
            Class::Round => "ou",
            Class::Hiss => "SS",
        }
    }
}

/// Viseme segments for a recording.
pub fn from_audio(samples: &[f32], rate: u32) -> Vec<Segment> {
    let hop = ((HOP * rate as f64).round() as usize).max(1);
    let win = (hop * 3).next_power_of_two();
    let frames = samples.len() / hop;
    if frames == 0 {
        return Vec::new();
    }
    let fft = FftPlanner::<f32>::new().plan_fft_forward(win);
    let mut buf = vec![Complex::new(0.0f32, 0.0); win];
    let bin_hz = rate as f64 / win as f64;
    let mut level = Vec::with_capacity(frames);
    let mut shape = Vec::with_capacity(frames);
    for fr in 0..frames {
        let start = (fr * hop + hop / 2).saturating_sub(win / 2);
        for (i, c) in buf.iter_mut().enumerate() {
            let s = samples.get(start + i).copied().unwrap_or(0.0);
            let w = 0.5 - 0.5 * (std::f32::consts::TAU * i as f32 / win as f32).cos();
            *c = Complex::new(s * w, 0.0);
        }
        fft.process(&mut buf);
        let (mut total, mut low, mut high, mut moment) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for (b, c) in buf.iter().take(win / 2).enumerate() {
            let f = b as f64 * bin_hz;
            let p = c.norm_sqr() as f64;
            if f < 80.0 {
                continue;
            }
            total += p;
            if f < 4_000.0 {
                moment += p * f;
                low += p;
            } else {
                high += p;
            }
        }
        level.push(10.0 * (total + 1e-12).log10());
        // Centroid of the voiced band (a proxy for the second formant) and the hiss share.
        shape.push((moment / low.max(1e-12), high / total.max(1e-12)));
    }
    let mut sorted = level.clone();
    sorted.sort_by(f64::total_cmp);
    let loud = sorted[sorted.len() * 95 / 100];
    let classes: Vec<Class> = level
        .iter()
        .zip(&shape)
        .map(|(&l, &(centroid, hiss))| {
            let rel = l - loud;
            if rel < -35.0 {
                Class::Sil
            } else if hiss > 0.5 && rel < -8.0 {
                Class::Hiss
            } else if rel < -18.0 {
                Class::Closed
            } else if centroid < 750.0 {
                Class::Round
            } else if centroid > 1_700.0 {
                Class::Spread
            } else {
                Class::Open
            }
        })
        .collect();
    // A 7-frame majority filter, then runs shorter than MIN_RUN join their longer neighbour.
    let smooth: Vec<Class> = (0..classes.len())
        .map(|i| {
            let lo = i.saturating_sub(3);
            let hi = (i + 4).min(classes.len());
            let win = &classes[lo..hi];
            *win.iter()
                .max_by_key(|c| win.iter().filter(|d| d == c).count())
                .unwrap_or(&classes[i])
        })
        .collect();
    let mut runs: Vec<(usize, usize, Class)> = Vec::new();
    for (i, &c) in smooth.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if r.2 == c => r.1 = i + 1,
            _ => runs.push((i, i + 1, c)),
        }
    }
    let mut merged: Vec<(usize, usize, Class)> = Vec::new();
    for r in runs {
        match merged.last_mut() {
            Some(m) if r.1 - r.0 < MIN_RUN => m.1 = r.1,
            Some(m) if m.1 - m.0 < MIN_RUN => {
                m.1 = r.1;
                m.2 = r.2;
            }
            _ => merged.push(r),
        }
    }
    let mut out: Vec<Segment> = Vec::new();
    for (a, b, c) in merged {
        match out.last_mut() {
            Some(s) if s.viseme == c.viseme() => s.end = b as f64 * HOP,
            _ => out.push(Segment {
                start: a as f64 * HOP,
                end: b as f64 * HOP,
                viseme: c.viseme(),
            }),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A buzz through one formant at `f1` Hz.
    fn vowel(rate: u32, secs: f64, formant: f64) -> Vec<f32> {
        (0..(rate as f64 * secs) as usize)
            .map(|i| {
                let t = i as f64 / rate as f64;
                (1..40)
                    .map(|h| {
                        let f = 110.0 * h as f64;
                        (-((f - formant) / 200.0).powi(2)).exp()
                            * (std::f64::consts::TAU * f * t).sin()
                    })
                    .sum::<f64>() as f32
                    * 0.2
            })
            .collect()
    }

    #[test]
    fn silence_then_an_open_vowel_then_a_rounded_one() {
        let rate = 16_000;
        let mut s = vec![0.0f32; 8_000];
        s.extend(vowel(rate, 0.5, 1_200.0));
        s.extend(vowel(rate, 0.5, 400.0));
        s.extend(vec![0.0f32; 8_000]);
        let segs = from_audio(&s, rate);
        let names: Vec<&str> = segs.iter().map(|s| s.viseme).collect();
        assert_eq!(names, ["sil", "aa", "ou", "sil"], "{segs:?}");
        assert!((segs[1].start - 0.5).abs() < 0.05, "{segs:?}");
        assert!((segs[2].start - 1.0).abs() < 0.05, "{segs:?}");
    }
}
