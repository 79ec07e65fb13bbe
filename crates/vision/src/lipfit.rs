//! Fitting the 5-parameter lip model (spec §8.3) to the lip map by Nelder–Mead on
//! J(θ) = Σ_inside L (spec §8.5), and reading the mouth off the fit.

use crate::lipmap::LipMap;
use facerig::lips::{LipParams, LipShape};
use facerig::optim::nelder_mead;

/// Contour samples per lip (spec §8.5: 48–64 in all).
const SAMPLES: usize = 28;

/// θ → the closed contour in image pixels: upper lip left→right, lower lip right→left.
pub fn contour(p: &LipParams, n: usize) -> Vec<(f64, f64)> {
    let w = p.shape.w;
    let mut out = Vec::with_capacity(2 * n);
    for k in 0..n {
        let t = -w + 2.0 * w * k as f64 / (n - 1) as f64;
        out.push(p.to_image(p.shape.upper(t)));
    }
    for k in (1..n - 1).rev() {
        let t = -w + 2.0 * w * k as f64 / (n - 1) as f64;
        out.push(p.to_image(p.shape.lower(t)));
    }
    out
}

/// The contour's abscissa fractions t/w and their logarithms, computed once per fit: the
/// cost is evaluated thousands of times a frame and `powf` was a tenth of the analysis.
struct Abscissae {
    /// (|t/w|, ln|t/w|) in contour order (upper left→right, then lower right→left).
    upper: Vec<(f64, f64, f64)>,
    lower: Vec<(f64, f64, f64)>,
}

impl Abscissae {
    fn new(n: usize) -> Self {
        let f = |k: usize| -1.0 + 2.0 * k as f64 / (n - 1) as f64;
        let entry = |k: usize| {
            let v: f64 = f(k);
            (
                v,
                v.abs(),
                if v == 0.0 {
                    f64::NEG_INFINITY
                } else {
                    v.abs().ln()
                },
            )
        };
        Abscissae {
            upper: (0..n).map(entry).collect(),
            lower: (1..n - 1).rev().map(entry).collect(),
        }
    }

    /// The same points as [`contour`], in grid coordinates, without allocating.
    fn contour_into(&self, p: &LipParams, g: &crate::lipmap::Grid, out: &mut [(f64, f64)]) {
        let sh = &p.shape;
        let (sn, cs) = p.phi.sin_cos();
        let place = |x: f64, y: f64| {
            let (ix, iy) = (p.xc + x * cs - y * sn, p.yc - (x * sn + y * cs));
            ((ix - g.x0) / g.step, (iy - g.y0) / g.step)
        };
        let e = 2.0 * (1.0 + sh.delta * sh.delta);
        let mut k = 0;
        for &(f, a, _) in &self.upper {
            let q = (a * sh.w - sh.x_off) / (sh.w - sh.x_off);
            let y = sh.h2 * (1.0 - q * q);
            out[k] = place(f * sh.w + sh.s * y, y);
            k += 1;
        }
        for &(f, _, ln) in &self.lower {
            let y = -sh.h1 * (1.0 - (e * ln).exp());
            out[k] = place(f * sh.w + sh.s * y, y);
            k += 1;
        }
    }
}

/// The reparametrisation of spec §8.5: w = e^λw, h = e^λ, x_off = 0.45w·σ(ξ), δ = |δ|.
fn decode(x: &[f64]) -> LipParams {
    let w = x[3].exp();
    let sig = 1.0 / (1.0 + (-x[6]).exp());
    LipParams {
        xc: x[0],
        yc: x[1],
        phi: x[2].clamp(-0.6, 0.6),
        shape: LipShape {
            w,
            h1: x[4].exp(),
            h2: x[5].exp(),
            x_off: 0.45 * w * sig,
            delta: x[7].abs(),
            s: x[8].clamp(-0.5, 0.5),
        },
    }
}

fn encode(p: &LipParams) -> [f64; 9] {
    let frac = (p.shape.x_off / (0.45 * p.shape.w)).clamp(0.02, 0.98);
    [
        p.xc,
        p.yc,
        p.phi,
        p.shape.w.max(1e-3).ln(),
        p.shape.h1.max(1e-3).ln(),
        p.shape.h2.max(1e-3).ln(),
        (frac / (1.0 - frac)).ln(),
        p.shape.delta,
        p.shape.s,
    ]
}

/// Fit θ on `map` from `init` (image pixels). `full` runs the first-frame schedule (1500
/// iterations, then a restart with steps ÷3); tracking frames start from the previous θ or
/// the map's own guess and stop at 120 iterations (300 cost 40 % of the analysis for the
/// same tracks: d11 opening r 0.912 at 300, 0.919 at 120, 0.903 at 80). Returns θ and J.
pub fn fit(map: &LipMap, init: &LipParams, full: bool, max_w: f64) -> (LipParams, f64) {
    let g = map.grid;
    let table = Abscissae::new(SAMPLES);
    let cost = |x: &[f64]| {
        let p = decode(x);
        let sh = &p.shape;
        // Keep the mouth a mouth: not thinner than a line, not taller than it is wide.
        if sh.h1 > 1.2 * sh.w || sh.h2 > 0.8 * sh.w || sh.w < 2.0 * g.step || sh.w > max_w {
            return 1e9;
        }
        let mut poly = [(0.0, 0.0); 2 * SAMPLES - 2];
        table.contour_into(&p, &g, &mut poly);
        -map.integral(&poly)
    };
    // Spec §8.5 steps, the pixel ones scaled from an 80-px mouth to this one.
    let k = (init.shape.w / 40.0).max(0.25);
    let steps = [3.0 * k, 3.0 * k, 0.1, 0.15, 0.2, 0.2, 0.8, 0.2, 0.1];
    let x0 = encode(init);
    let (iters, tol) = if full { (1500, 1e-6) } else { (120, 1e-5) };
    let best = nelder_mead(&cost, &x0, &steps, iters, tol);
    let best = if full {
        nelder_mead(&cost, &best, &steps.map(|s| s / 3.0), iters, tol)
    } else {
        best
    };
    let j = -cost(&best);
    (decode(&best), j)
}

/// What one frame's fit says about the mouth, in image pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MouthReading {
    /// The fitted θ.
    pub params: LipParams,
    /// Inner opening over the middle of the mouth: the non-lip stretch between the lips,
    /// pixels.
    pub gap: f64,
    /// Corner to corner, pixels.
    pub width: f64,
    /// Lip membership inside the contour minus just outside it, 0–1.
    pub contrast: f64,
}

/// The mouth scaled about its centre: w, h₁ and h₂ by `scale`.
fn grown(p: &LipParams, scale: f64) -> LipParams {
    let mut q = *p;
    q.shape.w *= scale;
    q.shape.h1 *= scale;
    q.shape.h2 *= scale;
    q
}

/// Which grid cells a closed contour covers, row by row: each row's crossings (at the
/// row's centre line), so a cell test is a range check rather than a polygon walk.
struct Cover {
    rows: Vec<Vec<f64>>,
}

impl Cover {
    /// `p` grown by `scale` (see [`grown`]), in grid coordinates.
    fn new(p: &LipParams, scale: f64, g: &crate::lipmap::Grid) -> Cover {
        let poly: Vec<(f64, f64)> = contour(&grown(p, scale), 32)
            .into_iter()
            .map(|v| g.to_grid(v))
            .collect();
        let rows = (0..g.h)
            .map(|j| {
                let y = j as f64 + 0.5;
                let mut xs: Vec<f64> = (0..poly.len())
                    .filter_map(|k| {
                        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                        ((a.1 > y) != (b.1 > y))
                            .then(|| a.0 + (y - a.1) / (b.1 - a.1) * (b.0 - a.0))
                    })
                    .collect();
                xs.sort_by(f64::total_cmp);
                xs
            })
            .collect();
        Cover { rows }
    }

    /// Whether cell (i, j) is inside.
    fn has(&self, i: usize, j: usize) -> bool {
        let x = i as f64 + 0.5;
        self.rows[j]
            .chunks(2)
            .any(|c| c.len() == 2 && x >= c[0] && x < c[1])
    }
}

/// Read the gap, width and contrast off a fit.
///
/// Both the gap and the width are read off the map around the fitted contour, not off the
/// contour's parameters: the model's corners and lower edge are a compromise of the whole
/// shape, while the lips' own extent is in the map (d11 width r 0.72 from 2w, 0.88 from
/// the map; d20 0.74 and 0.81).
pub fn read_mouth(map: &LipMap, p: &LipParams) -> MouthReading {
    let g = map.grid;
    let sh = &p.shape;
    let lip = |i: usize, j: usize| map.m[j * g.w + i] > 0.5;
    // Gap: in each grid column over the middle of the mouth (half its width either side),
    // the cells from the upper lip down to the lower lip that are not lip. The upper end is
    // the first run of two lip cells, or an inside-of-the-mouth cell (dark, teeth) near the
    // mouth: a wide-open mouth's pale upper lip can be too thin to be seen, its dark
    // cavity cannot. The tongue is lip-coloured and is not counted; that is the method's
    // bias on a tongue that fills the mouth. The mean over the columns, in pixels.
    let near = Cover::new(p, 1.6, &g);
    let (cx, _) = g.to_grid((p.xc, p.yc));
    let half = 0.5 * sh.w / g.step;
    let (c0, c1) = (
        (cx - half).max(0.0) as usize,
        ((cx + half).max(0.0) as usize).min(g.w),
    );
    let mut total = 0.0;
    let mut columns = 0usize;
    for i in c0..c1 {
        columns += 1;
        let run = |j: usize| j + 1 < g.h && lip(i, j) && lip(i, j + 1);
        let cavity = |j: usize| map.open[j * g.w + i] && near.has(i, j);
        let top = (0..g.h).find(|&j| run(j) || cavity(j));
        let bottom = (1..g.h).rev().find(|&j| run(j - 1));
        if let (Some(a), Some(b)) = (top, bottom) {
            let n = (a..=b)
                .filter(|&j| !lip(i, j) || map.open[j * g.w + i])
                .count() as f64;
            total += n * g.step;
        }
    }
    let gap = if columns > 0 {
        total / columns as f64
    } else {
        0.0
    };
    // Width: the lip cells within 1.3 times the contour, projected on the mouth's axis,
    // from the 3rd to the 97th percentile (a stray cell at a corner neither makes nor
    // breaks it).
    let wide = Cover::new(p, 1.3, &g);
    let (sn, cs) = p.phi.sin_cos();
    let mut along = Vec::new();
    for j in 0..g.h {
        for i in 0..g.w {
            if lip(i, j) && wide.has(i, j) {
                let (x, y) = g.to_image((i as f64 + 0.5, j as f64 + 0.5));
                along.push((x - p.xc) * cs - (y - p.yc) * sn);
            }
        }
    }
    let width = if along.len() > 10 {
        let mut q = |f: f64| {
            let k = ((along.len() - 1) as f64 * f) as usize;
            *along.select_nth_unstable_by(k, f64::total_cmp).1
        };
        q(0.97) - q(0.03)
    } else {
        2.0 * sh.w
    };
    // Contrast: mean membership inside the (filled) contour against a ring around it.
    let inner = contour(&grown(p, 0.8), 16);
    let outer = contour(&grown(p, 1.35), 16);
    let mean = |pts: &[(f64, f64)], filled: bool| {
        let mut s = 0.0;
        for &q in pts {
            let (gx, gy) = g.to_grid(q);
            s += if filled {
                let (i, j) = (gx as isize, gy as isize);
                if i < 0 || j < 0 || i >= g.w as isize || j >= g.h as isize {
                    0.02
                } else {
                    map.filled[j as usize * g.w + i as usize] as f64
                }
            } else {
                map.at(gx, gy) as f64
            };
        }
        s / pts.len() as f64
    };
    let contrast = (mean(&inner, true) - mean(&outer, false)).clamp(0.0, 1.0);
    MouthReading {
        params: *p,
        gap,
        width,
        contrast,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lipmap::{Centres, Grid, LipMap};

    /// A map whose lip cells are exactly those inside a known contour, plus noise.
    fn synthetic(truth: &LipParams, noise: f32) -> LipMap {
        let grid = Grid {
            x0: 0.0,
            y0: 0.0,
            step: 1.0,
            w: 160,
            h: 120,
        };
        let poly = contour(truth, 200);
        let inside = |x: f64, y: f64| {
            let mut c = false;
            for k in 0..poly.len() {
                let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                if (a.1 > y) != (b.1 > y) && x < a.0 + (y - a.1) / (b.1 - a.1) * (b.0 - a.0) {
                    c = !c;
                }
            }
            c
        };
        let mut rng = 12345u64;
        let mut m = Vec::new();
        for j in 0..grid.h {
            for i in 0..grid.w {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let r = ((rng >> 33) as f32 / (1u64 << 31) as f32 - 0.5) * 2.0 * noise;
                let base = if inside(i as f64 + 0.5, j as f64 + 0.5) {
                    0.85
                } else {
                    0.15
                };
                m.push((base + r).clamp(0.02, 0.98));
            }
        }
        LipMap::from_membership(
            grid,
            m,
            Centres {
                lip: [0.0; 2],
                skin: [0.0; 2],
            },
        )
    }

    #[test]
    fn the_fast_contour_is_the_model_contour() {
        let p = LipParams {
            xc: 50.0,
            yc: 40.0,
            phi: 0.1,
            shape: LipShape {
                w: 30.0,
                h1: 12.0,
                h2: 9.0,
                x_off: 7.0,
                delta: 0.4,
                s: 0.1,
            },
        };
        let g = Grid {
            x0: 10.0,
            y0: 5.0,
            step: 1.5,
            w: 10,
            h: 10,
        };
        let slow: Vec<(f64, f64)> = contour(&p, SAMPLES)
            .into_iter()
            .map(|q| g.to_grid(q))
            .collect();
        let mut fast = [(0.0, 0.0); 2 * SAMPLES - 2];
        Abscissae::new(SAMPLES).contour_into(&p, &g, &mut fast);
        for (a, b) in slow.iter().zip(&fast) {
            assert!(
                (a.0 - b.0).abs() < 1e-9 && (a.1 - b.1).abs() < 1e-9,
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn the_fit_recovers_a_known_mouth_from_a_noisy_map() {
        let truth = LipParams {
            xc: 80.0,
            yc: 60.0,
            phi: 0.05,
            shape: LipShape {
                w: 40.0,
                h1: 18.0,
                h2: 12.0,
                x_off: 10.0,
                delta: 0.4,
                s: 0.0,
            },
        };
        let map = synthetic(&truth, 0.15);
        let init = LipParams {
            xc: 84.0,
            yc: 57.0,
            phi: 0.0,
            shape: LipShape::first_guess(34.0),
        };
        let (got, _) = fit(&map, &init, true, 60.0);
        let rel = |a: f64, b: f64| (a - b).abs() / b;
        assert!(rel(got.shape.w, 40.0) < 0.06, "{got:?}");
        assert!(rel(got.shape.h1, 18.0) < 0.08, "{got:?}");
        assert!(rel(got.shape.h2, 12.0) < 0.1, "{got:?}");
        assert!(
            (got.xc - 80.0).abs() < 1.5 && (got.yc - 60.0).abs() < 1.5,
            "{got:?}"
        );
    }
}
