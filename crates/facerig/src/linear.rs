//! Linear muscles (paper Eqs. 4–9, spec §2).
//!
//! Conventions: A = the reference control point P[ref] (bony origin, cone apex);
//! B = rest mean of knots; B' = current mean of knots. A vertex C in the zone moves by
//! ΔC = K·D·R·(C' − C) where C' is C under the similarity fixing A and mapping B to B'.

use crate::curve::RationalBezier;
use glam::{DMat3, DVec3, Mat3, Vec3};

/// Rodrigues minimal rotation taking unit vector `from` onto unit vector `to` (§2.4).
pub fn minimal_rotation(from: DVec3, to: DVec3) -> DMat3 {
    let k = from.cross(to);
    let sin = k.length();
    let cos = from.dot(to);
    if sin < 1e-12 {
        return DMat3::IDENTITY;
    }
    let k = k / sin;
    // Rot = cosθ·I + sinθ·[k]× + (1 − cosθ)·k kᵀ
    let kx = DMat3::from_cols(
        DVec3::new(0.0, k.z, -k.y),
        DVec3::new(-k.z, 0.0, k.x),
        DVec3::new(k.y, -k.x, 0.0),
    );
    let kkt = DMat3::from_cols(k * k.x, k * k.y, k * k.z);
    DMat3::IDENTITY * cos + kx * sin + kkt * (1.0 - cos)
}

/// The similarity of §2.4: scale s and rotation taking a = B − A to a' = B' − A.
pub fn similarity(a: DVec3, a_new: DVec3) -> (f64, DMat3) {
    let la = a.length();
    let lb = a_new.length();
    if la < 1e-15 || lb < 1e-15 {
        return (1.0, DMat3::IDENTITY);
    }
    (lb / la, minimal_rotation(a / la, a_new / lb))
}

/// Radial factor D = (1 − ρ)·sin(πρ/2), ρ = |AC|/d₁ (Eq. 9), clamped at 0 outside [0, 1].
pub fn radial_factor(r: f64, d1: f64) -> f64 {
    let rho = r / d1;
    if !(0.0..=1.0).contains(&rho) {
        return 0.0;
    }
    ((1.0 - rho) * (std::f64::consts::FRAC_PI_2 * rho).sin()).max(0.0)
}

/// Angular factor R = cos β / cos α − 1 (Eq. 8), clamped at 0 outside the cone.
pub fn angular_factor(cos_beta: f64, cos_alpha: f64) -> f64 {
    (cos_beta / cos_alpha - 1.0).max(0.0)
}

/// One vertex inside a muscle's zone of influence, precomputed at rest (§2.6).
#[derive(Debug, Clone, Copy)]
pub struct ZoneVertex {
    /// Mesh vertex index.
    pub index: u32,
    /// C − A at rest.
    pub ac: Vec3,
    /// g = D·R at rest.
    pub g: f32,
}

/// A linear muscle with its precomputed zone (§2.6, §10 suggested type).
#[derive(Debug, Clone)]
pub struct LinearMuscle {
    /// The muscle curve.
    pub curve: RationalBezier,
    /// Index of the reference control point A (0 by convention).
    pub ref_idx: usize,
    /// Cone half-angle α in degrees (clamped to ≤ 85°).
    pub zone_deg: f64,
    /// Radius of influence d₁.
    pub d1: f64,
    /// Gain K (Eq. 7's contraction factor, §2.5).
    pub gain: f64,
    /// a = B − A at rest.
    a: DVec3,
    /// Vertices in the zone.
    pub zone: Vec<ZoneVertex>,
    /// The face's forward direction, for a muscle whose skin must not sink into the head
    /// (see [`LinearMuscle::riding`]).
    pub ride: Option<Vec3>,
}

impl LinearMuscle {
    /// Build a muscle without a zone (call [`LinearMuscle::build_zone`] next).
    pub fn new(curve: RationalBezier, zone_deg: f64, d1: f64) -> Self {
        let a = curve.knot_mean(&curve.rest_w) - curve.cps[0];
        Self {
            curve,
            ref_idx: 0,
            zone_deg: zone_deg.clamp(1.0, 85.0),
            d1,
            gain: 1.0,
            a,
            zone: Vec::new(),
            ride: None,
        }
    }

    /// The skin rides over the bone: no vertex moves backward along `forward` (unit).
    ///
    /// A departure for the Zygomatic Major (issue 12): with its fat point lifted toward the
    /// eye (AU6) the similarity swings the cheek up *and back* about the zygion, ~0.07 F into
    /// the head at a full smile, and where the zone's weight fades (the eye guard) the skin
    /// folded into a trench under each eye. The cheek's soft tissue cannot pass into the
    /// maxilla; its lift is kept, the sinking dropped.
    pub fn riding(mut self, forward: Vec3) -> Self {
        self.ride = Some(forward.normalize_or_zero());
        self
    }

    /// A, the reference point.
    pub fn apex(&self) -> DVec3 {
        self.curve.cps[self.ref_idx]
    }

    /// Whether the muscle is degenerate (|a| < ε, §2.5): it then never moves anything.
    pub fn is_degenerate(&self) -> bool {
        self.a.length() < 1e-9 * self.curve.length().max(1e-12)
    }

    /// (β in degrees, R, D) for a rest point C, or `None` outside the zone (§2.5).
    pub fn influence(&self, c: DVec3) -> Option<(f64, f64, f64)> {
        let ac = c - self.apex();
        let r = ac.length();
        let eps = 1e-9 * self.curve.length();
        if r <= eps || r >= self.d1 || self.is_degenerate() {
            return None;
        }
        let cos_beta = (self.a.dot(ac) / (self.a.length() * r)).clamp(-1.0, 1.0);
        let cos_alpha = self.zone_deg.to_radians().cos();
        if cos_beta < cos_alpha {
            return None;
        }
        let rr = angular_factor(cos_beta, cos_alpha);
        let dd = radial_factor(r, self.d1);
        Some((cos_beta.acos().to_degrees(), rr, dd))
    }

    /// Scale s and rotation for the given increments (§2.4).
    pub fn transform(&self, increments: &[f64]) -> (f64, DMat3) {
        let w = self.curve.applied_weights(increments);
        let a_new = self.curve.knot_mean(&w) - self.apex();
        similarity(self.a, a_new)
    }

    /// C' for a rest point (§2.4), exact f64 path used by tests and calibration.
    pub fn similar_point(&self, c: DVec3, increments: &[f64]) -> DVec3 {
        let (s, rot) = self.transform(increments);
        self.apex() + rot * (c - self.apex()) * s
    }

    /// ΔC = K·D·R·(C' − C) for a rest point C (Eq. 7), f64 reference path (the spec's, which
    /// calibrates the gain: without [`LinearMuscle::riding`]'s clamp).
    pub fn point_displacement(&self, c: DVec3, increments: &[f64]) -> DVec3 {
        match self.influence(c) {
            Some((_, r, d)) => (self.similar_point(c, increments) - c) * (self.gain * d * r),
            None => DVec3::ZERO,
        }
    }

    /// Precompute the zone over a rest mesh; `mask(i)` scales each vertex's share (the masks of
    /// §2.5: 0 leaves it out, 1 keeps it whole; in between fades a mask's edge so nothing tears).
    pub fn build_zone(&mut self, rest: &[Vec3], mask: impl Fn(usize) -> f64) {
        self.zone.clear();
        for (i, p) in rest.iter().enumerate() {
            let k = mask(i);
            if k <= 0.0 {
                continue;
            }
            let c = p.as_dvec3();
            if let Some((_, r, d)) = self.influence(c) {
                let g = r * d * k.min(1.0);
                if g > 0.0 {
                    self.zone.push(ZoneVertex {
                        index: i as u32,
                        ac: (c - self.apex()).as_vec3(),
                        g: g as f32,
                    });
                }
            }
        }
    }

    /// Whether every increment is zero, so the muscle contributes nothing (bit-exact).
    pub fn is_idle(increments: &[f64]) -> bool {
        increments.iter().all(|&d| d == 0.0)
    }

    /// disp[v] += K·g_v·(s·Rot − I)·(C − A) for every zone vertex (§2.6, per frame).
    pub fn accumulate(&self, increments: &[f64], disp: &mut [Vec3]) {
        if Self::is_idle(increments) || self.is_degenerate() {
            return;
        }
        let (s, rot) = self.transform(increments);
        let m = ((rot * s) - DMat3::IDENTITY) * self.gain;
        let m: Mat3 = m.as_mat3();
        // Without a ride the clamp's axis is zero and takes nothing off.
        let f = self.ride.unwrap_or(Vec3::ZERO);
        for z in &self.zone {
            let d = (m * z.ac) * z.g;
            disp[z.index as usize] += d - f * d.dot(f).min(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tv2() -> LinearMuscle {
        let curve = RationalBezier::new(vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.0, 0.5, 0.3),
            DVec3::new(4.0, 0.0, 0.0),
        ]);
        LinearMuscle::new(curve, 45.0, 5.0)
    }

    fn close(a: DVec3, b: [f64; 3], tol: f64) -> bool {
        (a - DVec3::from(b)).abs().max_element() <= tol
    }

    /// One row of TV2: C, increments, β, R, D, s, C', ΔC.
    #[allow(clippy::too_many_arguments)]
    fn check(
        c: [f64; 3],
        inc: [f64; 3],
        beta: f64,
        r: f64,
        d: f64,
        s: f64,
        c_new: [f64; 3],
        dc: [f64; 3],
    ) {
        let m = tv2();
        let c = DVec3::from(c);
        let (b, rr, dd) = m.influence(c).expect("inside the zone");
        assert!((b - beta).abs() < 1e-4, "β {b} vs {beta}");
        assert!((rr - r).abs() < 1e-5, "R {rr} vs {r}");
        assert!((dd - d).abs() < 1e-5, "D {dd} vs {d}");
        let (ss, _) = m.transform(&inc);
        assert!((ss - s).abs() < 1e-5, "s {ss} vs {s}");
        let cp = m.similar_point(c, &inc);
        assert!(close(cp, c_new, 1e-5), "C' {cp} vs {c_new:?}");
        let got = m.point_displacement(c, &inc);
        assert!(close(got, dc, 1e-5), "ΔC {got} vs {dc:?}");
    }

    #[test]
    fn tv2_rest_mean_of_knots() {
        let m = tv2();
        let b = m.curve.knot_mean(&m.curve.rest_w);
        assert!(close(b, [2.0, 0.083333, 0.05], 1e-5), "{b}");
    }

    #[test]
    fn tv2_raising_the_origin_weight_pulls_the_vertex_toward_the_bone() {
        check(
            [3.0, 0.4, 0.1],
            [1.0, 0.0, 0.0],
            5.2269,
            0.408333,
            0.321085,
            0.933042,
            [2.801607, 0.356582, 0.083323],
            [-0.026011, -0.005693, -0.002186],
        );
        let b_new = tv2().curve.knot_mean(&[2.0, 1.0, 1.0]);
        assert!(close(b_new, [1.866667, 0.066667, 0.04], 1e-5));
    }

    #[test]
    fn tv2_raising_the_fat_point_moves_the_vertex_up_and_out() {
        check(
            [3.0, 0.4, 0.1],
            [0.0, 1.0, 0.0],
            5.2269,
            0.408333,
            0.321085,
            1.000916,
            [2.995982, 0.441891, 0.125006],
            [-0.000527, 0.005492, 0.003279],
        );
    }

    #[test]
    fn tv2_vertex_near_the_insertion() {
        check(
            [3.9, 0.2, 0.0],
            [1.0, 0.0, 0.0],
            1.5328,
            0.413708,
            0.206149,
            0.933042,
            [3.639884, 0.164989, -0.012971],
            [-0.022184, -0.002986, -0.001106],
        );
    }

    #[test]
    fn tv2_vertex_near_the_cone_edge() {
        check(
            [3.0, 3.0, 0.0],
            [1.0, 0.0, 0.0],
            42.6335,
            0.040439,
            0.147205,
            0.933042,
            [2.815685, 2.782448, -0.010006],
            [-0.001097, -0.001295, -0.000060],
        );
    }

    #[test]
    fn tv2_vertices_outside_the_cone_or_beyond_d1_do_not_move() {
        let m = tv2();
        for c in [[1.0, 1.2, 0.0], [5.5, 0.0, 0.0]] {
            assert!(m.influence(DVec3::from(c)).is_none());
            assert_eq!(
                m.point_displacement(DVec3::from(c), &[1.0, 1.0, 0.0]),
                DVec3::ZERO
            );
        }
    }

    #[test]
    fn similarity_preserves_the_two_angles_of_eqs_5_and_6() {
        let m = tv2();
        let c = DVec3::new(3.0, 0.4, 0.1);
        let inc = [0.7, 0.4, 0.0];
        let a = m.apex();
        let b = m.curve.knot_mean(&m.curve.rest_w);
        let b2 = m.curve.knot_mean(&m.curve.applied_weights(&inc));
        let c2 = m.similar_point(c, &inc);
        let ang = |p: DVec3, q: DVec3, r: DVec3| (q - p).angle_between(r - p);
        assert!((ang(a, b, c) - ang(a, b2, c2)).abs() < 1e-9);
        assert!((ang(b, a, c) - ang(b2, a, c2)).abs() < 1e-9);
    }

    #[test]
    fn factors_never_multiply_two_negatives_into_a_positive() {
        assert_eq!(radial_factor(6.0, 5.0), 0.0);
        assert_eq!(angular_factor(0.1, 0.7), 0.0);
        let peak = radial_factor(0.4523 * 5.0, 5.0);
        assert!((peak - 0.3572).abs() < 1e-3);
    }

    #[test]
    fn per_frame_path_matches_the_reference_path() {
        let mut m = tv2();
        let pts = vec![
            Vec3::new(3.0, 0.4, 0.1),
            Vec3::new(3.9, 0.2, 0.0),
            Vec3::new(1.0, 1.2, 0.0),
        ];
        m.build_zone(&pts, |_| 1.0);
        let inc = [1.0, 0.3, 0.0];
        let mut disp = vec![Vec3::ZERO; 3];
        m.accumulate(&inc, &mut disp);
        for (i, p) in pts.iter().enumerate() {
            let want = m.point_displacement(p.as_dvec3(), &inc);
            assert!((disp[i].as_dvec3() - want).abs().max_element() < 1e-6);
        }
    }

    #[test]
    fn a_riding_muscle_keeps_the_lift_and_drops_only_the_sinking() {
        // TV2's fat point raised swings the zone out of the plane (+z, "up and out"); seen
        // with −z as the face's forward direction, that motion is into the head.
        let pts = vec![
            Vec3::new(3.0, 0.4, 0.1),
            Vec3::new(2.0, 0.6, -0.2),
            Vec3::new(1.0, 1.2, 0.0),
        ];
        let inc = [0.0, 1.0, 0.0];
        let mut plain = tv2();
        plain.build_zone(&pts, |_| 1.0);
        let riding = tv2().riding(Vec3::new(0.0, 0.0, -1.0));
        let mut riding = LinearMuscle {
            zone: plain.zone.clone(),
            ..riding
        };
        riding.gain = plain.gain;
        let (mut a, mut b) = (vec![Vec3::ZERO; 3], vec![Vec3::ZERO; 3]);
        plain.accumulate(&inc, &mut a);
        riding.accumulate(&inc, &mut b);
        let mut sank = 0;
        for (p, r) in a.iter().zip(&b) {
            assert!(
                (p.x - r.x).abs() < 1e-7 && (p.y - r.y).abs() < 1e-7,
                "the lift is kept"
            );
            assert!(r.z <= 1e-7, "nothing moves backward");
            if p.z > 1e-4 {
                sank += 1;
                assert_eq!(r.z, 0.0);
            } else {
                assert_eq!(p.z, r.z, "forward motion is untouched");
            }
        }
        assert!(sank > 0, "the test vector must move some vertex backward");
    }
}
