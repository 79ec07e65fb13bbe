//! Following the markers frame to frame (spec §7.3) and their displacements from neutral with
//! head motion removed (spec §7.5).

use super::detect::{chroma, is_skin, raw_chroma, similarity};
use super::{ALIGN, MARKERS};
use crate::video::Frame;

/// Tracks the 43 markers through a clip (spec §7.3).
pub struct MarkerTracker {
    /// Current positions.
    pub p: [(f64, f64); MARKERS],
    /// Neutral positions (frame 0).
    pub p0: [(f64, f64); MARKERS],
    /// Each marker's own (Cb, Cr) as stored in the stream, at frame 0.
    raw: [(f64, f64); MARKERS],
    /// Whether each was found in the last frame.
    pub seen: [bool; MARKERS],
    /// Last motion per frame (the prediction for the next).
    velocity: [(f64, f64); MARKERS],
    /// Search half-window (pixels).
    half: i64,
    /// Face scale s₀: the temple distance in frame 0.
    pub s0: f64,
}

impl MarkerTracker {
    /// Start from labelled positions in the neutral first frame. The search window is
    /// sized to the marker spacing (the spec's 8×8 is for the paper's resolution).
    pub fn new(f: &Frame, start: &[(f64, f64); MARKERS]) -> MarkerTracker {
        let conv = f.colour.converter();
        let mut reference = [(0.0, 0.0); MARKERS];
        for (m, &(x, y)) in start.iter().enumerate() {
            let (mut a, mut b, mut n) = (0.0, 0.0, 0.0);
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let c = chroma(
                        f,
                        &conv,
                        (x.round() as i64 + dx).max(0) as usize,
                        (y.round() as i64 + dy).max(0) as usize,
                    );
                    a += c.0;
                    b += c.1;
                    n += 1.0;
                }
            }
            reference[m] = (a / n, b / n);
        }
        let mut nearest = f64::INFINITY;
        for i in 0..MARKERS {
            for j in i + 1..MARKERS {
                nearest = nearest.min((start[i].0 - start[j].0).hypot(start[i].1 - start[j].1));
            }
        }
        // The window must hold a whole marker (else mean shift stops short of its centre and
        // lags) but not its neighbour: the marker's radius plus a margin, within the spacing.
        let mut radius: f64 = 1.0;
        for (m, &(x, y)) in start.iter().enumerate() {
            let mut n = 0usize;
            for dy in -12i64..=12 {
                for dx in -12i64..=12 {
                    let (px, py) = (x.round() as i64 + dx, y.round() as i64 + dy);
                    if px < 0 || py < 0 || px >= f.width as i64 || py >= f.height as i64 {
                        continue;
                    }
                    let c = chroma(f, &conv, px as usize, py as usize);
                    let r = reference[m];
                    if !is_skin(c) && (c.0 - r.0).hypot(c.1 - r.1) < 15.0 {
                        n += 1;
                    }
                }
            }
            radius = radius.max((n as f64 / std::f64::consts::PI).sqrt());
        }
        let raw: Vec<(f64, f64)> = start.iter().map(|&(x, y)| raw_chroma(f, x, y)).collect();
        let mut raw_ref = [(0.0, 0.0); MARKERS];
        raw_ref.copy_from_slice(&raw);
        let half = ((radius + 3.0).ceil() as i64)
            .min((nearest - radius - 1.0).floor() as i64)
            .clamp(3, 16);
        let mut t = MarkerTracker {
            p: *start,
            p0: *start,
            raw: raw_ref,
            seen: [true; MARKERS],
            velocity: [(0.0, 0.0); MARKERS],
            half,
            s0: 1.0,
        };
        // The neutral positions by the same estimator the tracking uses, or its difference
        // from the start positions' would read as motion.
        t.track(f);
        t.p0 = t.p;
        t.velocity = [(0.0, 0.0); MARKERS];
        t.s0 = (t.p0[34].0 - t.p0[35].0).hypot(t.p0[34].1 - t.p0[35].1);
        t
    }

    /// Follow every marker into the next frame: likelihood-weighted centroid in a window
    /// around the predicted position, re-centred until it settles (mean shift; the spec's 3
    /// re-centrings and 0.5 px leave a lag that accumulates at 25 fps); a marker with too
    /// little likelihood is lost for this frame and searched in a window twice as large next.
    pub fn track(&mut self, f: &Frame) {
        let conv = f.colour.converter();
        const TAU: f64 = 15.0;
        // Constant-velocity predictions; every marker owns the pixels nearer its prediction
        // than any other's (markers share one colour, so a window can hold a neighbour).
        let pred: Vec<(f64, f64)> = (0..MARKERS)
            .map(|m| {
                (
                    self.p[m].0 + self.velocity[m].0,
                    self.p[m].1 + self.velocity[m].1,
                )
            })
            .collect();
        for m in 0..MARKERS {
            let half = if self.seen[m] {
                self.half
            } else {
                2 * self.half
            };
            let reach = 4.0 * half as f64;
            let rivals: Vec<(f64, f64)> = (0..MARKERS)
                .filter(|&o| o != m && (pred[o].0 - pred[m].0).hypot(pred[o].1 - pred[m].1) < reach)
                .map(|o| pred[o])
                .collect();
            let mut p = pred[m];
            let mut found = false;
            for _ in 0..8 {
                let (cx, cy) = (p.0.round() as i64, p.1.round() as i64);
                let (mut sx, mut sy, mut sl) = (0.0, 0.0, 0.0);
                for y in (cy - half).max(0)..(cy + half).min(f.height as i64) {
                    for x in (cx - half).max(0)..(cx + half).min(f.width as i64) {
                        let (xf, yf) = (x as f64, y as f64);
                        let mine = (xf - pred[m].0).hypot(yf - pred[m].1);
                        if rivals.iter().any(|o| (xf - o.0).hypot(yf - o.1) < mine) {
                            continue;
                        }
                        // Chroma interpolated from the half-resolution planes: a smooth
                        // likelihood, so the centroid is not quantised to 2 pixels, and
                        // hue-only, so shading does not pull it.
                        let c = raw_chroma(f, xf, yf);
                        let r = self.raw[m];
                        let l = 1.0 - (c.0 - r.0).hypot(c.1 - r.1) / TAU;
                        if l > 0.0 && !is_skin(chroma(f, &conv, x as usize, y as usize)) {
                            sx += l * xf;
                            sy += l * yf;
                            sl += l;
                        }
                    }
                }
                if sl < 2.0 {
                    found = false;
                    break;
                }
                let q = (sx / sl, sy / sl);
                let shift = (q.0 - p.0).hypot(q.1 - p.1);
                p = q;
                found = true;
                if shift < 0.05 {
                    break;
                }
            }
            self.seen[m] = found;
            if found {
                self.velocity[m] = (p.0 - self.p[m].0, p.1 - self.p[m].1);
                self.p[m] = p;
            } else {
                self.velocity[m] = (0.0, 0.0);
            }
        }
    }

    /// Δp̂ per marker (spec §7.5): head motion removed by a similarity fit of the rigid
    /// markers (temples and nose tip, see [`ALIGN`]) back onto frame 0, divided by s₀;
    /// `None` for markers not seen.
    #[allow(clippy::needless_range_loop)] // several per-marker arrays in step
    pub fn displacements(&self) -> [Option<[f64; 2]>; MARKERS] {
        let pairs: Vec<_> = ALIGN
            .iter()
            .filter(|&&m| self.seen[m])
            .map(|&m| (self.p[m], self.p0[m]))
            .collect();
        let (s, th, t) = if pairs.len() >= 2 {
            similarity(&pairs)
        } else {
            (1.0, 0.0, (0.0, 0.0))
        };
        let (sn, cs) = th.sin_cos();
        let mut out = [None; MARKERS];
        for m in 0..MARKERS {
            if !self.seen[m] {
                continue;
            }
            let (x, y) = self.p[m];
            let q = (t.0 + s * (cs * x - sn * y), t.1 + s * (sn * x + cs * y));
            out[m] = Some([
                (q.0 - self.p0[m].0) / self.s0,
                (q.1 - self.p0[m].1) / self.s0,
            ]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::colour::Colour;

    /// A tracker at rest on a blank picture, its markers on a grid (the picture is only read
    /// for the markers' colours).
    fn at_rest() -> MarkerTracker {
        let (w, h) = (320usize, 320usize);
        let f = Frame {
            index: 0,
            t: 0.0,
            width: w,
            height: h,
            y: vec![128; w * h],
            u: vec![128; w.div_ceil(2) * h.div_ceil(2)],
            v: vec![128; w.div_ceil(2) * h.div_ceil(2)],
            colour: Colour::from_code(None, true, h as u32),
        };
        let mut start = [(0.0, 0.0); MARKERS];
        for (m, s) in start.iter_mut().enumerate() {
            *s = (40.0 + 35.0 * (m % 7) as f64, 40.0 + 35.0 * (m / 7) as f64);
        }
        MarkerTracker::new(&f, &start)
    }

    #[test]
    fn head_motion_is_taken_from_the_temples_and_nose_tip_not_from_a_moving_nasion() {
        let mut t = at_rest();
        // The head turns 3°, grows 4 % and moves (12, −7) px; on top of that the nasion
        // rises 9 px, as the frontalis moves it on our rigs, and one brow marker 12 px.
        let (s, th, d) = (1.04f64, 3f64.to_radians(), (12.0, -7.0));
        let (sn, cs) = th.sin_cos();
        for m in 0..MARKERS {
            let (x, y) = t.p0[m];
            t.p[m] = (d.0 + s * (cs * x - sn * y), d.1 + s * (sn * x + cs * y));
            t.seen[m] = true;
        }
        let lift = |p: (f64, f64), dy: f64| (p.0 - s * sn * dy, p.1 + s * cs * dy);
        t.p[41] = lift(t.p[41], -9.0);
        t.p[0] = lift(t.p[0], -12.0);
        for (m, d) in t.displacements().iter().enumerate() {
            let [x, y] = d.unwrap();
            let want = match m {
                41 => -9.0,
                0 => -12.0,
                _ => 0.0,
            } / t.s0;
            assert!(
                x.abs() < 1e-9 && (y - want).abs() < 1e-9,
                "marker {m}: ({x:.4}, {y:.4}) against (0, {want:.4})"
            );
        }
    }
}
