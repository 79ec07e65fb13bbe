//! The orbicularis oris sphincter (paper Eq. 10, spec §3).
//!
//! A closed rational quartic ring with P₄ ≡ P₀ (§3.4). Each vertex follows its nearest
//! rest knot; each changed control point c contributes D₂,c·Δe⁽ᶜ⁾ (§3.3).

use crate::curve::RationalBezier;
use glam::{DVec3, Vec3};

/// Number of dense samples on the ring (§3.3, M_s = 64).
pub const RING_SAMPLES: usize = 64;
/// Distinct control-point groups: 0 = {P₀, P₄}, 1, 2, 3.
pub const GROUPS: usize = 4;

/// f(x, d) = cos(πx/2d) for x < d, else 0 (§3.3). Each factor clamped on its own.
pub fn falloff(x: f64, d: f64) -> f64 {
    if x < d {
        (std::f64::consts::PI * x / (2.0 * d)).cos().max(0.0)
    } else {
        0.0
    }
}

/// D₂ = f(a, d₁)·f(b, d₂) (Eq. 10 with clamping, TV3).
pub fn sphincter_factor(a: f64, b: f64, d1: f64, d2: f64) -> f64 {
    falloff(a, d1) * falloff(b, d2)
}

/// In-plane ring layout of §3.4 in the mouth frame (x along corners, y up).
pub fn ring_layout(w0: f64, a: f64, b: f64) -> [(f64, f64); 5] {
    [
        (0.0, a),
        (8.0 * w0 / 3.0, 3.0 * b - 4.0 * a / 3.0),
        (0.0, 13.0 * a / 9.0 - 20.0 * b / 3.0),
        (-8.0 * w0 / 3.0, 3.0 * b - 4.0 * a / 3.0),
        (0.0, a),
    ]
}

#[derive(Debug, Clone, Copy)]
struct RingVertex {
    index: u32,
    knot: u16,
    factors: [f32; GROUPS],
}

/// Which half of the ring a vertex may follow (lip masks extended to the sphincter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RingHalf {
    /// Any sample.
    Any,
    /// Only the upper half (u ∈ [0, ¼] ∪ [¾, 1]).
    Upper,
    /// Only the lower half (u ∈ [¼, ¾]).
    Lower,
}

/// The sphincter muscle (§10 suggested type).
#[derive(Debug, Clone)]
pub struct Sphincter {
    /// The ring curve, 5 control points with P₄ ≡ P₀.
    pub curve: RationalBezier,
    /// Band half-width d₁ around the curve.
    pub d1: f64,
    /// Ball radius d₂ around the current control point.
    pub d2: f64,
    /// Gain K_s.
    pub gain: f64,
    /// Where each control-point group is on the face, for b of Eq. (10): the control point
    /// itself unless [`Sphincter::with_centres`] said otherwise.
    centres: [DVec3; GROUPS],
    /// If set, the knots' motion is kept in the plane with this unit normal.
    plane: Option<DVec3>,
    rest_samples: Vec<DVec3>,
    verts: Vec<RingVertex>,
}

impl Sphincter {
    /// A sphincter over the given ring curve.
    pub fn new(curve: RationalBezier, d1: f64, d2: f64) -> Self {
        let rest_samples = (0..RING_SAMPLES)
            .map(|j| curve.eval_rest(j as f64 / RING_SAMPLES as f64))
            .collect();
        let centres = std::array::from_fn(|g| curve.cps[g]);
        Self {
            centres,
            plane: None,
            curve,
            d1,
            d2,
            gain: 1.0,
            rest_samples,
            verts: Vec::new(),
        }
    }

    /// Rest knot positions.
    pub fn rest_samples(&self) -> &[DVec3] {
        &self.rest_samples
    }

    fn group_point(&self, g: usize) -> DVec3 {
        self.centres[g]
    }

    /// Keep the knots' motion in the plane with unit normal `n` (the mouth's): what the ring
    /// does across the face, not toward or away from it.
    pub fn in_plane(mut self, n: DVec3) -> Self {
        self.plane = Some(n);
        self
    }

    fn flatten(&self, d: DVec3) -> DVec3 {
        match self.plane {
            Some(n) => d - n * n.dot(d),
            None => d,
        }
    }

    /// Measure Eq. (10)'s b from these points (one per group) rather than from the control
    /// points. Call before [`Sphincter::build`].
    pub fn with_centres(mut self, centres: [DVec3; GROUPS]) -> Self {
        self.centres = centres;
        self
    }

    fn nearest_knot(&self, c: DVec3, half: RingHalf) -> (usize, f64) {
        let mut best = (0, f64::INFINITY);
        for (j, s) in self.rest_samples.iter().enumerate() {
            let u = j as f64 / RING_SAMPLES as f64;
            let upper = !(0.25..=0.75).contains(&u);
            let ok = match half {
                RingHalf::Any => true,
                RingHalf::Upper => upper || u == 0.25 || u == 0.75,
                RingHalf::Lower => !upper,
            };
            if !ok {
                continue;
            }
            let d = (c - *s).length();
            if d < best.1 {
                best = (j, d);
            }
        }
        best
    }

    /// Number of vertices the ring may move.
    pub fn vertex_count(&self) -> usize {
        self.verts.len()
    }

    /// Precompute nearest knots and factors; `half(i)` restricts the knot, `None` skips.
    pub fn build(&mut self, rest: &[Vec3], half: impl Fn(usize) -> Option<RingHalf>) {
        self.verts.clear();
        for (i, p) in rest.iter().enumerate() {
            let Some(h) = half(i) else { continue };
            let c = p.as_dvec3();
            let (j, a) = self.nearest_knot(c, h);
            let fa = falloff(a, self.d1);
            if fa <= 0.0 {
                continue;
            }
            let mut factors = [0.0f32; GROUPS];
            for (g, f) in factors.iter_mut().enumerate() {
                let b = (c - self.group_point(g)).length();
                *f = (fa * falloff(b, self.d2)) as f32;
            }
            if factors.iter().any(|&f| f > 0.0) {
                self.verts.push(RingVertex {
                    index: i as u32,
                    knot: j as u16,
                    factors,
                });
            }
        }
    }

    /// Increments of one group applied alone (ω₀ and ω₄ move together, §3.4).
    fn group_increments(g: usize, inc: &[f64]) -> [f64; 5] {
        let mut one = [0.0; 5];
        if g == 0 {
            // A change on P₀ is always applied to ω₀ and ω₄ together.
            let d = if inc[0] != 0.0 {
                inc[0]
            } else {
                inc.get(4).copied().unwrap_or(0.0)
            };
            one[0] = d;
            one[4] = d;
        } else {
            one[g] = inc[g];
        }
        one
    }

    /// Δe_j⁽ᶜ⁾ for all knots j (§3.3).
    fn knot_motion(&self, g: usize, inc: &[f64]) -> Vec<Vec3> {
        let w = self.curve.applied_weights(&Self::group_increments(g, inc));
        self.rest_samples
            .iter()
            .enumerate()
            .map(|(j, e0)| {
                self.flatten(self.curve.eval_with(&w, j as f64 / RING_SAMPLES as f64) - *e0)
                    .as_vec3()
            })
            .collect()
    }

    /// The same ring moving only the kept vertices, renumbered by `map` (old → new index).
    pub(crate) fn restricted(&self, map: &std::collections::HashMap<u32, u32>) -> Sphincter {
        let mut s = self.clone();
        s.verts = self
            .verts
            .iter()
            .filter_map(|v| {
                map.get(&v.index).map(|&index| RingVertex {
                    index,
                    knot: v.knot,
                    factors: v.factors,
                })
            })
            .collect();
        s
    }

    /// disp[v] += K_s·Σ_c D₂,c(v)·Δe⁽ᶜ⁾_{j*(v)} (§3.3). `inc` has 5 entries.
    pub fn accumulate(&self, inc: &[f64], disp: &mut [Vec3]) {
        for g in 0..GROUPS {
            if Self::group_increments(g, inc).iter().all(|&d| d == 0.0) {
                continue;
            }
            let motion = self.knot_motion(g, inc);
            let k = self.gain as f32;
            for v in &self.verts {
                let f = v.factors[g];
                if f > 0.0 {
                    disp[v.index as usize] += motion[v.knot as usize] * (k * f);
                }
            }
        }
    }

    /// Reference f64 path for a single rest point.
    pub fn point_displacement(&self, c: DVec3, inc: &[f64], half: RingHalf) -> DVec3 {
        let (j, a) = self.nearest_knot(c, half);
        let mut sum = DVec3::ZERO;
        for g in 0..GROUPS {
            let one = Self::group_increments(g, inc);
            if one.iter().all(|&d| d == 0.0) {
                continue;
            }
            let b = (c - self.group_point(g)).length();
            let f = sphincter_factor(a, b, self.d1, self.d2);
            let w = self.curve.applied_weights(&one);
            let de = self.flatten(
                self.curve.eval_with(&w, j as f64 / RING_SAMPLES as f64) - self.rest_samples[j],
            );
            sum += de * f;
        }
        sum * self.gain
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(a: f64, b: f64, expected: f64) {
        let got = sphincter_factor(a, b, 0.6, 2.0);
        assert!(
            (got - expected).abs() < 1e-5,
            "D₂({a},{b}) = {got}, expected {expected}"
        );
    }

    #[test]
    fn tv3_sphincter_factor() {
        check(0.2, 1.0, 0.612372);
        check(0.7, 1.0, 0.0);
        // Both cosines negative: each clamped, so no spurious positive product.
        check(0.7, 2.5, 0.0);
    }

    #[test]
    fn ring_layout_passes_through_top_corners_and_bottom() {
        let (w0, a, b) = (1.0, 0.2, 0.25);
        let pts = ring_layout(w0, a, b).map(|(x, y)| DVec3::new(x, y, 0.0));
        let c = RationalBezier::new(pts.to_vec());
        let at = |u: f64| c.eval_rest(u);
        assert!((at(0.0) - DVec3::new(0.0, a, 0.0)).length() < 1e-9);
        assert!((at(0.25) - DVec3::new(w0, 0.0, 0.0)).length() < 1e-9);
        assert!((at(0.5) - DVec3::new(0.0, -b, 0.0)).length() < 1e-9);
        assert!((at(0.75) - DVec3::new(-w0, 0.0, 0.0)).length() < 1e-9);
        let max_x = (0..1000)
            .map(|i| at(i as f64 / 1000.0).x.abs())
            .fold(0.0, f64::max);
        assert!((max_x - 1.026 * w0).abs() < 0.01, "max |x| = {max_x}");
    }

    #[test]
    fn raising_the_lower_point_moves_the_lower_lip_down() {
        let pts = ring_layout(1.0, 0.2, 0.25).map(|(x, y)| DVec3::new(x, y, 0.0));
        let mut s = Sphincter::new(RationalBezier::new(pts.to_vec()), 0.6, 2.0);
        let rest = vec![Vec3::new(0.0, -0.25, 0.0), Vec3::new(0.0, 0.2, 0.0)];
        s.build(&rest, |i| {
            Some(if i == 0 {
                RingHalf::Lower
            } else {
                RingHalf::Upper
            })
        });
        let inc = [0.0, 0.0, 1.0, 0.0, 0.0];
        let mut disp = vec![Vec3::ZERO; 2];
        s.accumulate(&inc, &mut disp);
        assert!(disp[0].y < -0.05, "lower lip moved {:?}", disp[0]);
        assert!(
            disp[1].y.abs() < disp[0].y.abs() * 0.2,
            "upper lip barely moves"
        );
        let want = s.point_displacement(DVec3::new(0.0, -0.25, 0.0), &inc, RingHalf::Lower);
        assert!((disp[0].as_dvec3() - want).length() < 1e-6);
    }
}
