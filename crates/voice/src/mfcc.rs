//! Mel-frequency cepstral coefficients: 25 ms Hamming frames every 10 ms, pre-emphasis 0.97,
//! 40 triangular mel filters from 60 Hz to `fmax`, log energies, DCT-II, c1…c12 kept (c0, the
//! loudness, is left out so a louder take matches a quieter one), then each coefficient
//! normalised to zero mean and unit variance over the utterance (CMVN: the microphone and the
//! voice's timbre cancel out). The filters are laid in Hz, so two signals at different sample
//! rates give comparable features when they share `fmax`.

use rustfft::num_complex::Complex;
use rustfft::FftPlanner;

/// Seconds between frames.
pub const HOP: f64 = 0.010;
/// Seconds a frame spans.
pub const WINDOW: f64 = 0.025;
/// Coefficients per frame.
pub const COEFFS: usize = 13;
const FILTERS: usize = 40;

fn mel(f: f64) -> f64 {
    2595.0 * (1.0 + f / 700.0).log10()
}

fn hz(m: f64) -> f64 {
    700.0 * (10f64.powf(m / 2595.0) - 1.0)
}

/// Features, one row of [`COEFFS`] per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    /// Row-major, `frames × COEFFS`.
    pub data: Vec<f32>,
    /// Frames.
    pub frames: usize,
}

impl Features {
    /// Frame `i`.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * COEFFS..(i + 1) * COEFFS]
    }
}

/// MFCCs of a mono signal.
pub fn mfcc(samples: &[f32], rate: u32, fmax: f64) -> Features {
    let win = ((WINDOW * rate as f64).round() as usize).max(16);
    let hop = ((HOP * rate as f64).round() as usize).max(1);
    let nfft = win.next_power_of_two();
    let frames = if samples.len() >= win {
        1 + (samples.len() - win) / hop
    } else {
        usize::from(!samples.is_empty())
    };
    let fmax = fmax.min(rate as f64 / 2.0);
    // Filter edges in FFT bins (§ any textbook: triangular, half-overlapping on the mel scale).
    let (m0, m1) = (mel(60.0), mel(fmax));
    let edges: Vec<f64> = (0..FILTERS + 2)
        .map(|k| hz(m0 + (m1 - m0) * k as f64 / (FILTERS + 1) as f64) * nfft as f64 / rate as f64)
        .collect();
    let bins = nfft / 2 + 1;
    let mut bank = vec![0f32; FILTERS * bins];
    for f in 0..FILTERS {
        let (lo, mid, hi) = (edges[f], edges[f + 1], edges[f + 2]);
        for b in 0..bins {
            let x = b as f64;
            let w = if x > lo && x <= mid {
                (x - lo) / (mid - lo).max(1e-9)
            } else if x > mid && x < hi {
                (hi - x) / (hi - mid).max(1e-9)
            } else {
                0.0
            };
            bank[f * bins + b] = w as f32;
        }
    }
    let hamming: Vec<f32> = (0..win)
        .map(|i| (0.54 - 0.46 * (std::f64::consts::TAU * i as f64 / (win - 1) as f64).cos()) as f32)
        .collect();
    let dct: Vec<f32> = (0..COEFFS)
        .flat_map(|c| {
            (0..FILTERS).map(move |f| {
                (std::f64::consts::PI * c as f64 * (f as f64 + 0.5) / FILTERS as f64).cos() as f32
            })
        })
        .collect();
    let fft = FftPlanner::<f32>::new().plan_fft_forward(nfft);
    let mut buf = vec![Complex::new(0.0f32, 0.0); nfft];
    let mut scratch = vec![Complex::new(0.0f32, 0.0); fft.get_inplace_scratch_len()];
    let mut power = vec![0f32; bins];
    let mut energies = [0f32; FILTERS];
    let mut data = vec![0f32; frames * COEFFS];
    for fr in 0..frames {
        let start = fr * hop;
        for (i, c) in buf.iter_mut().enumerate() {
            let x = if i < win {
                let s = samples.get(start + i).copied().unwrap_or(0.0);
                let prev = if start + i > 0 {
                    samples.get(start + i - 1).copied().unwrap_or(0.0)
                } else {
                    0.0
                };
                (s - 0.97 * prev) * hamming[i]
            } else {
                0.0
            };
            *c = Complex::new(x, 0.0);
        }
        fft.process_with_scratch(&mut buf, &mut scratch);
        for (p, c) in power.iter_mut().zip(&buf) {
            *p = c.norm_sqr();
        }
        for (f, e) in energies.iter_mut().enumerate() {
            let row = &bank[f * bins..(f + 1) * bins];
            let s: f32 = row.iter().zip(&power).map(|(w, p)| w * p).sum();
            *e = (s + 1e-10).ln();
        }
        let out = &mut data[fr * COEFFS..(fr + 1) * COEFFS];
        for (c, o) in out.iter_mut().enumerate() {
            let basis = &dct[c * FILTERS..(c + 1) * FILTERS];
            *o = basis.iter().zip(&energies).map(|(b, e)| b * e).sum();
        }
    }
    cmvn(&mut data, frames);
    Features { data, frames }
}

/// Zero mean, unit variance per coefficient.
fn cmvn(data: &mut [f32], frames: usize) {
    if frames < 2 {
        return;
    }
    for c in 0..COEFFS {
        let mean = (0..frames)
            .map(|i| data[i * COEFFS + c] as f64)
            .sum::<f64>()
            / frames as f64;
        let var = (0..frames)
            .map(|i| (data[i * COEFFS + c] as f64 - mean).powi(2))
            .sum::<f64>()
            / frames as f64;
        let sd = var.sqrt().max(1e-6);
        for i in 0..frames {
            let v = &mut data[i * COEFFS + c];
            *v = ((*v as f64 - mean) / sd) as f32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_second_gives_98_frames_at_any_rate() {
        // (1 s − 25 ms) / 10 ms + 1 = 98.5 → 98 frames.
        for rate in [8_000, 16_000, 22_050, 44_100, 48_000] {
            let s: Vec<f32> = (0..rate)
                .map(|i| ((i * 7) % 13) as f32 / 13.0 - 0.5)
                .collect();
            assert_eq!(mfcc(&s, rate, 3_800.0).frames, 98, "{rate}");
        }
    }

    #[test]
    fn the_same_sound_at_two_rates_gives_the_same_features() {
        // A vowel-like buzz (harmonics of 120 Hz shaped by two formants) at 16 and 44.1 kHz.
        let make = |rate: u32| -> Vec<f32> {
            (0..rate as usize)
                .map(|i| {
                    let t = i as f64 / rate as f64;
                    (1..30)
                        .map(|h| {
                            let f = 120.0 * h as f64;
                            let g = (-((f - 700.0) / 150.0).powi(2)).exp()
                                + 0.5 * (-((f - 1200.0) / 200.0).powi(2)).exp();
                            g * (std::f64::consts::TAU * f * t).sin()
                        })
                        .sum::<f64>() as f32
                        * (0.5 + 0.5 * (std::f64::consts::TAU * 2.0 * t).sin()) as f32
                })
                .collect()
        };
        let a = mfcc(&make(16_000), 16_000, 7_600.0);
        let b = mfcc(&make(44_100), 44_100, 7_600.0);
        let n = a.frames.min(b.frames);
        let mut err = 0.0;
        for i in 0..n {
            err += a
                .row(i)
                .iter()
                .zip(b.row(i))
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f32>()
                / COEFFS as f32;
        }
        assert!(
            err / (n as f32) < 0.05,
            "mean square difference {}",
            err / n as f32
        );
    }
}
