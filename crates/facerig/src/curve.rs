//! Rational Bézier muscle curves (spec §1).
//!
//! The paper's "NURBS" muscle is a single-span NURBS with a clamped knot vector,
//! i.e. a rational Bézier curve of degree n = control points − 1 (§1.2). All maths
//! here is `f64`; meshes are `f32` and only meet curves through displacements.

use glam::DVec3;

/// The smooth ramp from 0 at `e0` to 1 at `e1` (cubic Hermite), for the rig's fall-offs.
pub(crate) fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Smallest weight a control point may take (§0); 0 would make an end undefined.
pub const W_MIN: f64 = 0.05;
/// Largest weight a control point may take (§0).
pub const W_MAX: f64 = 20.0;

/// Binomial coefficient C(n, i) for the small degrees a muscle uses.
fn binomial(n: usize, i: usize) -> f64 {
    let mut c = 1.0;
    for k in 0..i {
        c = c * (n - k) as f64 / (k + 1) as f64;
    }
    c
}

/// Bernstein blending function Bᵢ,ₙ(u) (paper Eq. 2).
pub fn bernstein(i: usize, n: usize, u: f64) -> f64 {
    binomial(n, i) * u.powi(i as i32) * (1.0 - u).powi((n - i) as i32)
}

/// W(u) = Σ ωᵢ Bᵢ,ₙ(u): the denominator of Eq. 1. It is *not* 1 in general (§1.3).
pub fn weighted_basis_sum(weights: &[f64], u: f64) -> f64 {
    let n = weights.len().saturating_sub(1);
    weights
        .iter()
        .enumerate()
        .map(|(i, w)| w * bernstein(i, n, u))
        .sum()
}

/// The rational basis Rᵢ(u) = ωᵢBᵢ,ₙ(u)/W(u); these sum to 1 (§1.3).
pub fn rational_basis(weights: &[f64], u: f64) -> Vec<f64> {
    let n = weights.len().saturating_sub(1);
    let total = weighted_basis_sum(weights, u);
    weights
        .iter()
        .enumerate()
        .map(|(i, w)| w * bernstein(i, n, u) / total)
        .collect()
}

/// Evaluate e(u) (Eq. 1) by de Casteljau on homogeneous points (ωP, ω) (§1.2).
///
/// `points` and `weights` must have the same length (≥ 2); weights must be > 0.
pub fn eval(points: &[DVec3], weights: &[f64], u: f64) -> DVec3 {
    debug_assert_eq!(points.len(), weights.len());
    let mut hp = [(DVec3::ZERO, 0.0f64); 8];
    let n = points.len().min(8);
    for i in 0..n {
        hp[i] = (points[i] * weights[i], weights[i]);
    }
    for level in 1..n {
        for i in 0..n - level {
            let (a, aw) = hp[i];
            let (b, bw) = hp[i + 1];
            hp[i] = (a * (1.0 - u) + b * u, aw * (1.0 - u) + bw * u);
        }
    }
    hp[0].0 / hp[0].1
}

/// A rational Bézier curve with its rest weights ω⁰ (§10 suggested type).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RationalBezier {
    /// Control points P₀…Pₙ in model space.
    pub cps: Vec<DVec3>,
    /// Rest weights ω⁰ (1.0 by default, §0).
    pub rest_w: Vec<f64>,
}

impl RationalBezier {
    /// A curve with all rest weights 1.
    pub fn new(cps: Vec<DVec3>) -> Self {
        let rest_w = vec![1.0; cps.len()];
        Self { cps, rest_w }
    }

    /// Degree n.
    pub fn degree(&self) -> usize {
        self.cps.len() - 1
    }

    /// Applied weights ωᵢ = clamp(ω⁰ᵢ + Δωᵢ, ω_min, ω_max) (§0). Missing increments are 0.
    pub fn applied_weights(&self, increments: &[f64]) -> Vec<f64> {
        self.rest_w
            .iter()
            .enumerate()
            .map(|(i, w0)| (w0 + increments.get(i).copied().unwrap_or(0.0)).clamp(W_MIN, W_MAX))
            .collect()
    }

    /// e(u) with the given absolute weights.
    pub fn eval_with(&self, weights: &[f64], u: f64) -> DVec3 {
        eval(&self.cps, weights, u)
    }

    /// e(u) at rest.
    pub fn eval_rest(&self, u: f64) -> DVec3 {
        eval(&self.cps, &self.rest_w, u)
    }

    /// Mean of the M = n+1 "knots" e(j/n) (§1.5, Eq. 4's B or B').
    pub fn knot_mean(&self, weights: &[f64]) -> DVec3 {
        let n = self.degree();
        let mut sum = DVec3::ZERO;
        for j in 0..=n {
            sum += self.eval_with(weights, j as f64 / n as f64);
        }
        sum / (n + 1) as f64
    }

    /// Length L = |P_first − P_last| at rest (§0).
    pub fn length(&self) -> f64 {
        (self.cps[0] - self.cps[self.cps.len() - 1]).length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: DVec3, b: DVec3, tol: f64) -> bool {
        (a - b).abs().max_element() <= tol
    }

    fn tv1() -> Vec<DVec3> {
        vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 2.0, 0.0),
            DVec3::new(3.0, 0.0, 0.0),
        ]
    }

    fn check(w: [f64; 3], u: f64, expected: [f64; 3]) {
        let got = eval(&tv1(), &w, u);
        assert!(
            close(got, DVec3::from(expected), 1e-5),
            "e({u}) with ω={w:?}: got {got}, expected {expected:?}"
        );
    }

    #[test]
    fn tv1_rational_bezier_samples_match_the_spec_table() {
        check([1.0, 1.0, 1.0], 0.0, [0.0, 0.0, 0.0]);
        check([1.0, 1.0, 1.0], 0.25, [0.5625, 0.75, 0.0]);
        check([1.0, 1.0, 1.0], 0.5, [1.25, 1.0, 0.0]);
        check([1.0, 1.0, 1.0], 1.0, [3.0, 0.0, 0.0]);
        check([2.0, 1.0, 1.0], 0.0, [0.0, 0.0, 0.0]);
        check([2.0, 1.0, 1.0], 0.25, [0.36, 0.48, 0.0]);
        check([2.0, 1.0, 1.0], 0.5, [1.0, 0.8, 0.0]);
        check([2.0, 1.0, 1.0], 1.0, [3.0, 0.0, 0.0]);
        check([1.0, 3.0, 1.0], 0.0, [0.0, 0.0, 0.0]);
        check([1.0, 3.0, 1.0], 0.25, [0.75, 1.285714, 0.0]);
        check([1.0, 3.0, 1.0], 0.5, [1.125, 1.5, 0.0]);
        check([1.0, 3.0, 1.0], 1.0, [3.0, 0.0, 0.0]);
    }

    #[test]
    fn tv1_line_property_predicts_the_moved_point() {
        // §1.4: raising ω₀ from 1 to 2 moves e(0.25) along the line toward P₀.
        let p = tv1();
        let u = 0.25;
        let e = eval(&p, &[1.0, 1.0, 1.0], u);
        let w = weighted_basis_sum(&[1.0, 1.0, 1.0], u);
        let b0 = bernstein(0, 2, u);
        let t = b0 / (w + b0);
        let predicted = e * (1.0 - t) + p[0] * t;
        assert!(close(predicted, DVec3::new(0.36, 0.48, 0.0), 1e-9));
    }

    #[test]
    fn tv1_weighted_basis_sum_is_not_one_so_eq3_is_wrong() {
        let s = weighted_basis_sum(&[2.0, 1.0, 0.5], 0.3);
        assert!((s - 1.445).abs() < 1e-9, "got {s}");
    }

    #[test]
    fn tv1_knot_means_before_and_after() {
        let c = RationalBezier::new(tv1());
        let b = c.knot_mean(&[1.0, 1.0, 1.0]);
        let b2 = c.knot_mean(&[2.0, 1.0, 1.0]);
        assert!(close(b, DVec3::new(1.416667, 0.333333, 0.0), 1e-5), "{b}");
        assert!(close(b2, DVec3::new(1.333333, 0.266667, 0.0), 1e-5), "{b2}");
    }

    #[test]
    fn applied_weights_are_clamped_to_the_allowed_range() {
        let c = RationalBezier::new(tv1());
        assert_eq!(
            c.applied_weights(&[-5.0, 0.5, 100.0]),
            vec![W_MIN, 1.5, W_MAX]
        );
    }

    proptest! {
        #[test]
        fn rational_basis_sums_to_one(
            w in proptest::collection::vec(0.05f64..20.0, 2..=5),
            u in 0.0f64..=1.0,
        ) {
            let s: f64 = rational_basis(&w, u).iter().sum();
            prop_assert!((s - 1.0).abs() < 1e-12);
        }

        #[test]
        fn end_points_never_move(
            w in proptest::collection::vec(0.05f64..20.0, 5),
            pts in proptest::collection::vec((-5.0f64..5.0, -5.0f64..5.0, -5.0f64..5.0), 5),
        ) {
            let p: Vec<DVec3> = pts.iter().map(|&(x, y, z)| DVec3::new(x, y, z)).collect();
            prop_assert!(close(eval(&p, &w, 0.0), p[0], 1e-9));
            prop_assert!(close(eval(&p, &w, 1.0), p[4], 1e-9));
        }
    }
}
