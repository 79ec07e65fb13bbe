//! From per-frame observations to tracks: normalised by the face size, low-confidence frames
//! bridged from their neighbours (never invented), lightly smoothed, and the message's lip
//! track p̂ relative to the performer's rest mouth (spec §8.6, §9.2).

use crate::lipfit::MouthReading;
use crate::track::Observation;
use facerig::lips::LipShape;
use tracks::LipTrack;

/// Below this a frame's own reading is not used; it is bridged.
pub const MIN_CONFIDENCE: f64 = 0.3;

/// One displayed frame of the result (the `tracks.csv` row).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Displayed frame number.
    pub frame: usize,
    /// Seconds.
    pub t: f64,
    /// Inner-lip opening over the face width.
    pub opening: f64,
    /// Corner-to-corner width over the face width.
    pub width: f64,
    /// Jaw opening, 0–1 (the opening beyond rest, 0.12 face widths = 1).
    pub jaw: f64,
    /// 0–1.
    pub confidence: f64,
    /// Whether this frame's values were bridged from its neighbours.
    pub bridged: bool,
    /// The fitted shape (normalised by the face width), bridged like the rest.
    pub shape: Option<LipShape>,
}

/// The lips of a clip.
#[derive(Debug, Clone, PartialEq)]
pub struct LipSeries {
    /// One per displayed frame.
    pub rows: Vec<Row>,
    /// Frames per second.
    pub fps: f64,
    /// The rest mouth (normalised shape) the lip track is relative to.
    pub rest: Option<LipShape>,
    /// The inner opening at rest (face widths).
    pub rest_opening: f64,
}

/// Linear interpolation over the gaps of `v` (None), holding the ends.
fn bridge(v: &[Option<f64>]) -> Vec<f64> {
    let known: Vec<usize> = (0..v.len()).filter(|&i| v[i].is_some()).collect();
    if known.is_empty() {
        return vec![0.0; v.len()];
    }
    (0..v.len())
        .map(|i| {
            if let Some(x) = v[i] {
                return x;
            }
            let after = known.partition_point(|&k| k < i);
            match (after.checked_sub(1).map(|a| known[a]), known.get(after)) {
                (Some(a), Some(&b)) => {
                    let (va, vb) = (v[a].unwrap_or(0.0), v[b].unwrap_or(0.0));
                    va + (vb - va) * (i - a) as f64 / (b - a) as f64
                }
                (Some(a), None) => v[a].unwrap_or(0.0),
                (None, Some(&b)) => v[b].unwrap_or(0.0),
                (None, None) => 0.0,
            }
        })
        .collect()
}

fn median3(v: &[f64]) -> Vec<f64> {
    (0..v.len())
        .map(|i| {
            if i == 0 || i + 1 == v.len() {
                return v[i];
            }
            let mut w = [v[i - 1], v[i], v[i + 1]];
            w.sort_by(f64::total_cmp);
            w[1]
        })
        .collect()
}

/// A [1 2 3 2 1]/9 filter: the fit's frame-to-frame jitter is noise, a mouth does not
/// change shape at 12 Hz; symmetric, so it adds no lag.
fn smooth5(v: &[f64]) -> Vec<f64> {
    const K: [f64; 5] = [1.0, 2.0, 3.0, 2.0, 1.0];
    (0..v.len())
        .map(|i| {
            let (mut s, mut w) = (0.0, 0.0);
            for (d, k) in K.iter().enumerate() {
                let j = i as i64 + d as i64 - 2;
                if j >= 0 && (j as usize) < v.len() {
                    s += k * v[j as usize];
                    w += k;
                }
            }
            s / w
        })
        .collect()
}

fn moving_average(v: &[f64], half: usize) -> Vec<f64> {
    (0..v.len())
        .map(|i| {
            let a = i.saturating_sub(half);
            let b = (i + half + 1).min(v.len());
            v[a..b].iter().sum::<f64>() / (b - a) as f64
        })
        .collect()
}

impl LipSeries {
    /// Build the series from a clip's observations.
    pub fn from_observations(obs: &[Observation], fps: f64) -> LipSeries {
        // Face width per frame: the detections, interpolated, then averaged over ±0.5 s so
        // the detector's jitter does not become lip motion.
        let faces: Vec<Option<f64>> = obs.iter().map(|o| o.face.map(|f| f.w)).collect();
        let half = (fps * 0.5).round().max(1.0) as usize;
        let face_w = moving_average(&bridge(&faces), half);
        let good = |o: &Observation| o.confidence >= MIN_CONFIDENCE && o.mouth.is_some();
        // `smooth`: the shape's slow parts; the opening keeps its quick peaks (a plosive
        // opens the mouth for two or three frames), so it is only median-filtered.
        let pick = |get: &dyn Fn(&MouthReading, f64) -> f64, smooth: bool| -> Vec<f64> {
            let raw: Vec<Option<f64>> = obs
                .iter()
                .zip(&face_w)
                .map(|(o, &fw)| o.mouth.filter(|_| good(o) && fw > 0.0).map(|r| get(&r, fw)))
                .collect();
            let v = median3(&bridge(&raw));
            if smooth {
                smooth5(&v)
            } else {
                v
            }
        };
        let opening = pick(&|m, fw| m.gap / fw, false);
        let width = pick(&|m, fw| m.width / fw, true);
        let sw = pick(&|m, fw| m.params.shape.w / fw, true);
        let h1 = pick(&|m, fw| m.params.shape.h1 / fw, true);
        let h2 = pick(&|m, fw| m.params.shape.h2 / fw, true);
        let xo = pick(&|m, fw| m.params.shape.x_off / fw, true);
        let dl = pick(&|m, _| m.params.shape.delta, true);
        let any = obs.iter().any(good);
        // Rest: the median shape over the least open fifth of the good frames.
        let mut order: Vec<usize> = (0..obs.len()).filter(|&i| good(&obs[i])).collect();
        order.sort_by(|&a, &b| opening[a].total_cmp(&opening[b]));
        let rest_frames = &order[..order.len().div_ceil(5)];
        let med = |v: &[f64]| {
            let mut s: Vec<f64> = rest_frames.iter().map(|&i| v[i]).collect();
            s.sort_by(f64::total_cmp);
            s.get(s.len() / 2).copied().unwrap_or(0.0)
        };
        let rest = (!rest_frames.is_empty()).then(|| LipShape {
            w: med(&sw),
            h1: med(&h1),
            h2: med(&h2),
            x_off: med(&xo),
            delta: med(&dl),
            s: 0.0,
        });
        let rest_open = rest_frames
            .iter()
            .map(|&i| opening[i])
            .fold(f64::INFINITY, f64::min);
        let rows = obs
            .iter()
            .enumerate()
            .map(|(i, o)| Row {
                frame: o.index,
                t: o.t,
                opening: opening[i],
                width: width[i],
                jaw: if rest_open.is_finite() {
                    ((opening[i] - rest_open) / 0.12).clamp(0.0, 1.0)
                } else {
                    0.0
                },
                confidence: o.confidence,
                bridged: !good(o),
                shape: any.then_some(LipShape {
                    w: sw[i],
                    h1: h1[i],
                    h2: h2[i],
                    x_off: xo[i],
                    delta: dl[i],
                    s: 0.0,
                }),
            })
            .collect();
        LipSeries {
            rows,
            fps,
            rest,
            rest_opening: if rest_open.is_finite() {
                rest_open
            } else {
                0.0
            },
        }
    }

    /// The message's lip track: p̂ = (w/w₀, h₁/h₁₀, h₂/h₂₀, x_off/x_off₀, δ − δ₀) per frame.
    /// The lower lip's depth h₁ is taken as its rest depth plus the measured inner opening
    /// beyond rest: the opening is read straight off the mouth's inside, the fitted outer
    /// contour's lower edge only softly off the chin (d20 round trip: character against
    /// performer r 0.75 with the fitted h₁).
    pub fn lip_track(&self) -> Option<LipTrack> {
        let rest = self.rest?;
        let ratio = |a: f64, b: f64| {
            if b > 1e-9 {
                (a / b).clamp(0.3, 4.0)
            } else {
                1.0
            }
        };
        let frames = self
            .rows
            .iter()
            .map(|r| {
                let s = r.shape.unwrap_or(rest);
                let h1 = rest.h1 + (r.opening - self.rest_opening).max(0.0);
                [
                    ratio(s.w, rest.w),
                    ratio(h1, rest.h1),
                    ratio(s.h2, rest.h2),
                    ratio(s.x_off, rest.x_off),
                    s.delta - rest.delta,
                ]
            })
            .collect();
        Some(LipTrack {
            fps: self.fps,
            frames,
        })
    }

    /// Frames whose reading was bridged from their neighbours.
    pub fn bridged(&self) -> usize {
        self.rows.iter().filter(|r| r.bridged).count()
    }

    /// `tracks.csv`: `frame,t,opening,width,jaw,confidence`.
    pub fn csv(&self) -> String {
        let mut s = String::from("frame,t,opening,width,jaw,confidence\n");
        for r in &self.rows {
            s.push_str(&format!(
                "{},{:.4},{:.5},{:.5},{:.4},{:.3}\n",
                r.frame, r.t, r.opening, r.width, r.jaw, r.confidence
            ));
        }
        s
    }
}

/// A reference lip track as the shared clips carry it (`frame,t,gap,width,…`, one row per
/// displayed frame): its gap and width columns.
pub fn reference_track(csv: &str) -> (Vec<f64>, Vec<f64>) {
    let (mut gap, mut width) = (Vec::new(), Vec::new());
    for line in csv.lines().skip(1) {
        let v: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
        if v.len() >= 4 {
            gap.push(v[2]);
            width.push(v[3]);
        }
    }
    (gap, width)
}

/// Pearson's r.
pub fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return 0.0;
    }
    let (ma, mb) = (
        a[..n].iter().sum::<f64>() / n as f64,
        b[..n].iter().sum::<f64>() / n as f64,
    );
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x, y) = (a[i] - ma, b[i] - mb);
        sab += x * y;
        saa += x * x;
        sbb += y * y;
    }
    sab / (saa * sbb).sqrt().max(1e-300)
}

/// The best Pearson r of `a` against `b` over lags −max..=max frames, and that lag
/// (positive: `a` is late).
pub fn best_lagged_r(a: &[f64], b: &[f64], max: i64) -> (f64, i64) {
    let mut best = (f64::NEG_INFINITY, 0);
    for lag in -max..=max {
        let (x, y): (Vec<f64>, Vec<f64>) = (0..a.len() as i64)
            .filter_map(|i| {
                let j = i - lag;
                (j >= 0 && (j as usize) < b.len()).then(|| (a[i as usize], b[j as usize]))
            })
            .unzip();
        let r = pearson(&x, &y);
        if r > best.0 {
            best = (r, lag);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_bridged_linearly_and_ends_held() {
        let v = [None, Some(1.0), None, None, Some(4.0), None];
        assert_eq!(bridge(&v), vec![1.0, 1.0, 2.0, 3.0, 4.0, 4.0]);
    }

    #[test]
    fn pearson_of_a_line_and_of_its_negation() {
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [2.0, 4.0, 6.0, 8.0];
        assert!((pearson(&a, &b) - 1.0).abs() < 1e-12);
        let c = [-1.0, -2.0, -3.0, -4.0];
        assert!((pearson(&a, &c) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_lag_is_found() {
        let a: Vec<f64> = (0..50).map(|i| ((i as f64) * 0.4).sin()).collect();
        let b: Vec<f64> = (0..50).map(|i| ((i as f64 - 2.0) * 0.4).sin()).collect();
        let (r, lag) = best_lagged_r(&b, &a, 3);
        assert!(r > 0.999 && lag == 2, "{r} {lag}");
    }
}
