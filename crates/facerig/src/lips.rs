//! The 5-parameter lip model (paper Eqs. 14–15, spec §8.3) and a least-squares fit.

use crate::optim::nelder_mead;
use serde::{Deserialize, Serialize};

/// Shape parameters p = {w, h₁, h₂, x_off, δ} plus skew s (§8.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LipShape {
    /// Half-width w.
    pub w: f64,
    /// Lower-lip depth h₁.
    pub h1: f64,
    /// Upper-lip height h₂.
    pub h2: f64,
    /// Cupid's-bow peak offset x_off.
    pub x_off: f64,
    /// Lower-lip deviation from a parabola δ.
    pub delta: f64,
    /// Skew s.
    pub s: f64,
}

/// The full fitted vector θ: pose (x_c, y_c, φ) and shape (§8.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LipParams {
    /// Centre x.
    pub xc: f64,
    /// Centre y.
    pub yc: f64,
    /// Tilt φ (radians).
    pub phi: f64,
    /// Shape.
    pub shape: LipShape,
}

impl LipShape {
    /// The first-frame guess of spec §8.5 for a half-width w: h₂ = 0.35w, h₁ = 0.45w,
    /// x_off = 0.25w, δ = 0.3, no skew.
    pub fn first_guess(w: f64) -> Self {
        LipShape {
            w,
            h1: 0.45 * w,
            h2: 0.35 * w,
            x_off: 0.25 * w,
            delta: 0.3,
            s: 0.0,
        }
    }

    /// Upper lip y_U(t) = h₂·[1 − ((|t| − x_off)/(w − x_off))²] (Eq. 15 corrected).
    pub fn upper_y(&self, t: f64) -> f64 {
        let q = (t.abs() - self.x_off) / (self.w - self.x_off);
        self.h2 * (1.0 - q * q)
    }

    /// Lower lip y_L(t) = −h₁·[1 − |t/w|^{2(1+δ²)}] (Eq. 14 corrected).
    pub fn lower_y(&self, t: f64) -> f64 {
        -self.h1
            * (1.0
                - (t / self.w)
                    .abs()
                    .powf(2.0 * (1.0 + self.delta * self.delta)))
    }

    /// Upper contour point at abscissa t, with skew (x = t + s·y).
    pub fn upper(&self, t: f64) -> (f64, f64) {
        let y = self.upper_y(t);
        (t + self.s * y, y)
    }

    /// Lower contour point at abscissa t, with skew.
    pub fn lower(&self, t: f64) -> (f64, f64) {
        let y = self.lower_y(t);
        (t + self.s * y, y)
    }

    /// Mouth opening at the midline, h₁ + y_U(0) (a lip-sync observable).
    pub fn opening(&self) -> f64 {
        self.h1 + self.upper_y(0.0)
    }
}

impl LipParams {
    /// Image point (y down) for a model point (y up) (§8.3 pose).
    pub fn to_image(&self, (x, y): (f64, f64)) -> (f64, f64) {
        let (s, c) = self.phi.sin_cos();
        (self.xc + x * c - y * s, self.yc - (x * s + y * c))
    }
}

/// Abscissae used to sample a contour: `n` values over [−w, w] (chebyshev-like spacing).
pub fn sample_ts(w: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| -w * (std::f64::consts::PI * i as f64 / (n - 1) as f64).cos())
        .collect()
}

/// Fit shape + centre to frontal-plane points (model frame, y up) with known abscissa
/// fractions: `upper[i]`/`lower[i]` correspond to t = frac·w. Least squares by Nelder–Mead
/// (§8.6 calibration). φ is fixed at 0; the starting guess is `init`.
pub fn fit_points(
    upper: &[(f64, (f64, f64))],
    lower: &[(f64, (f64, f64))],
    init: &LipShape,
    centre: (f64, f64),
) -> (LipShape, (f64, f64)) {
    // x = [ln w, ln h1, ln h2, xoff/(0.45w) logit, δ, s, xc, yc]
    let logit = |p: f64| (p / (1.0 - p)).ln();
    let frac0 = (init.x_off / (0.45 * init.w)).clamp(0.02, 0.98);
    let x0 = [
        init.w.ln(),
        init.h1.max(1e-6).ln(),
        init.h2.max(1e-6).ln(),
        logit(frac0),
        init.delta,
        init.s,
        centre.0,
        centre.1,
    ];
    let decode = |x: &[f64]| {
        let w = x[0].exp();
        let sig = 1.0 / (1.0 + (-x[3]).exp());
        (
            LipShape {
                w,
                h1: x[1].exp(),
                h2: x[2].exp(),
                x_off: 0.45 * w * sig,
                delta: x[4].abs(),
                s: x[5].clamp(-0.5, 0.5),
            },
            (x[6], x[7]),
        )
    };
    let cost = |x: &[f64]| {
        let (sh, (cx, cy)) = decode(x);
        let mut e = 0.0;
        for (f, (px, py)) in upper {
            let (mx, my) = sh.upper(f * sh.w);
            e += (mx + cx - px).powi(2) + (my + cy - py).powi(2);
        }
        for (f, (px, py)) in lower {
            let (mx, my) = sh.lower(f * sh.w);
            e += (mx + cx - px).powi(2) + (my + cy - py).powi(2);
        }
        e
    };
    let scale = init.w;
    let steps = [0.1, 0.2, 0.2, 0.5, 0.2, 0.05, 0.05 * scale, 0.05 * scale];
    let best = nelder_mead(&cost, &x0, &steps, 3000, 1e-12);
    let best = nelder_mead(&cost, &best, &steps.map(|s| s / 3.0), 3000, 1e-14);
    decode(&best)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tv4() -> LipShape {
        LipShape {
            w: 1.0,
            h1: 0.5,
            h2: 0.4,
            x_off: 0.3,
            delta: 0.5,
            s: 0.1,
        }
    }

    fn check(t: f64, upper: (f64, f64), lower: (f64, f64)) {
        let m = tv4();
        let u = m.upper(t);
        let l = m.lower(t);
        assert!(
            (u.0 - upper.0).abs() < 1e-5 && (u.1 - upper.1).abs() < 1e-5,
            "upper({t}) = {u:?}"
        );
        assert!(
            (l.0 - lower.0).abs() < 1e-5 && (l.1 - lower.1).abs() < 1e-5,
            "lower({t}) = {l:?}"
        );
    }

    #[test]
    fn tv4_lip_model_contour_points() {
        check(-1.0, (-1.0, 0.0), (-1.0, 0.0));
        check(-0.5, (-0.463265, 0.367347), (-0.541161, -0.411612));
        check(0.0, (0.032653, 0.326531), (-0.05, -0.5));
        check(0.3, (0.34, 0.4), (0.252465, -0.475352));
        check(0.5, (0.536735, 0.367347), (0.458839, -0.411612));
        check(1.0, (1.0, 0.0), (1.0, 0.0));
    }

    #[test]
    fn fitting_recovers_a_known_shape_from_its_own_points() {
        let truth = LipShape {
            w: 1.2,
            h1: 0.45,
            h2: 0.35,
            x_off: 0.25,
            delta: 0.4,
            s: 0.0,
        };
        let fr: Vec<f64> = sample_ts(1.0, 17);
        let up: Vec<_> = fr.iter().map(|&f| (f, truth.upper(f * truth.w))).collect();
        let lo: Vec<_> = fr.iter().map(|&f| (f, truth.lower(f * truth.w))).collect();
        let init = LipShape {
            w: 1.0,
            h1: 0.4,
            h2: 0.4,
            x_off: 0.2,
            delta: 0.3,
            s: 0.0,
        };
        let (got, c) = fit_points(&up, &lo, &init, (0.0, 0.0));
        assert!((got.w - truth.w).abs() < 1e-3, "{got:?}");
        assert!((got.h1 - truth.h1).abs() < 1e-3, "{got:?}");
        assert!((got.h2 - truth.h2).abs() < 1e-3, "{got:?}");
        assert!(c.0.abs() < 1e-3 && c.1.abs() < 1e-3);
    }
}
