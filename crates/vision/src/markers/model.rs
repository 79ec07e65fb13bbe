//! Where the markers sit on a model and how they move (spec §7.5 calibration), and Eq. (11):
//! stacked with Tikhonov regularisation, and as the paper states it, one marker at a time.

use super::{apply, read, unknowns, Role, LAYOUT, MARKERS};
use facerig::muscles::{MuscleId, MuscleWeights};
use facerig::Rig;
use glam::Vec3;
use MuscleId::*;

/// Where the markers sit on a model and how each moves when each control point pulls:
/// the calibration of spec §7.5, per model.
#[derive(Debug, Clone)]
pub struct MarkerModel {
    /// Mesh vertex under each marker.
    pub vertices: [u32; MARKERS],
    /// Control points solved for.
    pub unknowns: Vec<(MuscleId, usize)>,
    /// G: for marker m and unknown k, the frontal-plane displacement per unit increment
    /// divided by the temple distance (spec §7.5's g_m), `[m][k]`.
    pub g: Vec<Vec<[f64; 2]>>,
}

/// Displacements of every vertex for one unknown at 0.5 (spec §7.5 calibration).
fn response(rig: &Rig, u: (MuscleId, usize)) -> Vec<Vec3> {
    let mut w = MuscleWeights::ZERO;
    apply(&mut w, u, 0.5);
    let mut d = vec![Vec3::ZERO; rig.rest().len()];
    rig.muscle_displacements(&w, &mut d);
    d
}

impl MarkerModel {
    /// Place the markers on a rigged head and calibrate. A marker that drives a control
    /// point goes on the front-facing skin vertex that control point moves most (markers
    /// "follow the distribution of the muscle control points", paper §7), at least `spacing`
    /// from the markers already placed; rigid ones go on their landmark, moved onto the
    /// front of the face where the landmark is at its edge (a marker must face the camera).
    /// `facing(v)`: how much vertex v faces the camera (its normal's z; below 0 for
    /// anything that is not skin).
    pub fn place(
        rig: &Rig,
        landmark: &dyn Fn(&str) -> Vec3,
        facing: &dyn Fn(usize) -> f32,
        spacing: f32,
    ) -> MarkerModel {
        let rest = rig.rest();
        let front = |i: usize| facing(i) > 0.35;
        let nearest = |p: Vec3| {
            (0..rest.len())
                .filter(|&i| facing(i) > 0.65)
                .min_by(|&a, &b| (rest[a] - p).length().total_cmp(&(rest[b] - p).length()))
                .unwrap_or(0) as u32
        };
        let mut vertices = [0u32; MARKERS];
        let mut placed: Vec<Vec3> = Vec::new();
        // Rigid and jaw markers first, so the others keep clear of them.
        for (k, (_, role)) in LAYOUT.iter().enumerate() {
            let p = match role {
                Role::Rigid(name) => landmark(name),
                Role::Jaw => landmark("menton"),
                Role::Drives(..) => continue,
            };
            vertices[k] = nearest(p);
            placed.push(rest[vertices[k] as usize]);
        }
        for (k, (_, role)) in LAYOUT.iter().enumerate() {
            let Role::Drives(m, i) = *role else { continue };
            let d = response(rig, (m, i));
            // The lower vermilion pair: the OO.ω₂ response is on the midline; place each
            // on its own side of it.
            let side = match LAYOUT[k].0.chars().last() {
                Some('L') => 1.0,
                Some('R') => -1.0,
                _ => 0.0,
            };
            let best = (0..rest.len())
                .filter(|&v| front(v))
                .filter(|&v| side == 0.0 || rest[v].x * side > 0.0)
                .filter(|&v| placed.iter().all(|p| (rest[v] - *p).length() >= spacing))
                .max_by(|&a, &b| {
                    let f = |v: usize| d[v].x.hypot(d[v].y);
                    f(a).total_cmp(&f(b))
                })
                .unwrap_or(0);
            vertices[k] = best as u32;
            placed.push(rest[best]);
        }
        let temple = (landmark("temple_l") - landmark("temple_r")).length() as f64;
        let unknowns = unknowns();
        let mut g = vec![vec![[0.0; 2]; unknowns.len()]; MARKERS];
        for (k, &u) in unknowns.iter().enumerate() {
            let d = response(rig, u);
            for m in 0..MARKERS {
                let v = d[vertices[m] as usize];
                // Frontal plane, image axes (y down), per unit increment, per temple distance.
                g[m][k] = [v.x as f64 / 0.5 / temple, -v.y as f64 / 0.5 / temple];
            }
        }
        MarkerModel {
            vertices,
            unknowns,
            g,
        }
    }

    /// Eq. (11) stacked (spec §7.5's refinement): solve G·Δω ≈ Δp̂ over every non-rigid
    /// marker that is seen, with Tikhonov regularisation, then clamp to the weight range.
    /// λ is 1e-2 of GᵀG's largest diagonal rather than the spec's 1e-3 (synthetic test: r
    /// 0.80 pooled against 0.79).
    #[allow(clippy::needless_range_loop)] // matrix algebra reads clearer with indices
    pub fn solve(&self, dp: &[Option<[f64; 2]>; MARKERS]) -> MuscleWeights {
        let n = self.unknowns.len();
        let mut ata = vec![vec![0.0; n]; n];
        let mut atb = vec![0.0; n];
        for m in 0..MARKERS {
            if !matches!(LAYOUT[m].1, Role::Drives(..)) {
                continue;
            }
            let Some(d) = dp[m] else { continue };
            for c in 0..2 {
                for a in 0..n {
                    let ga = self.g[m][a][c];
                    atb[a] += ga * d[c];
                    for b in 0..n {
                        ata[a][b] += ga * self.g[m][b][c];
                    }
                }
            }
        }
        let scale = (0..n).map(|a| ata[a][a]).fold(0.0, f64::max).max(1e-12);
        for (a, row) in ata.iter_mut().enumerate() {
            row[a] += 1e-2 * scale;
        }
        let x = solve_spd(ata, atb);
        let mut w = MuscleWeights::ZERO;
        for (k, &u) in self.unknowns.iter().enumerate() {
            apply(&mut w, u, x[k].clamp(-1.0, 1.5));
        }
        w
    }
}

impl MarkerModel {
    /// Eq. (11) as the paper states it (spec §7.5 "per frame"): each marker alone drives its
    /// control point, Δω = S₁·(Δp̂·d̂) with d̂ = g/|g| and S₁ = 1/|g|; the commissures by the
    /// 2×2 solve of ZM ω₀ and AD ω₀.
    pub fn solve_scalar(&self, dp: &[Option<[f64; 2]>; MARKERS]) -> MuscleWeights {
        let mut w = MuscleWeights::ZERO;
        let col = |u: (MuscleId, usize)| self.unknowns.iter().position(|&x| x == u);
        for m in 0..MARKERS {
            let (Role::Drives(mu, i), Some(d)) = (LAYOUT[m].1, dp[m]) else {
                continue;
            };
            if LAYOUT[m].0.starts_with("mouth corner") {
                let ad = if mu == ZygomaticMajorL {
                    AngularDepressorL
                } else {
                    AngularDepressorR
                };
                let (Some(a), Some(b)) = (col((mu, 0)), col((ad, 0))) else {
                    continue;
                };
                let (ga, gb) = (self.g[m][a], self.g[m][b]);
                let det = ga[0] * gb[1] - gb[0] * ga[1];
                if det.abs() > 1e-12 {
                    let x = (d[0] * gb[1] - gb[0] * d[1]) / det;
                    let y = (ga[0] * d[1] - d[0] * ga[1]) / det;
                    apply(&mut w, (mu, 0), x.clamp(-1.0, 1.5));
                    apply(&mut w, (ad, 0), y.clamp(-1.0, 1.5));
                }
                continue;
            }
            let Some(k) = col((mu, i)) else { continue };
            let g = self.g[m][k];
            let n2 = g[0] * g[0] + g[1] * g[1];
            if n2 < 1e-12 {
                continue;
            }
            // S₁·(Δp̂·d̂) = (Δp̂·g)/|g|².
            let v = (d[0] * g[0] + d[1] * g[1]) / n2;
            // Two markers on one control point (the lower vermilion pair): their mean.
            let prev = read(&w, (mu, i));
            let v = if prev != 0.0 { 0.5 * (prev + v) } else { v };
            apply(&mut w, (mu, i), v.clamp(-1.0, 1.5));
        }
        w
    }
}

/// Gaussian elimination with partial pivoting (n ≈ 40).
#[allow(clippy::needless_range_loop)] // matrix algebra reads clearer with indices
fn solve_spd(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap_or(c);
        a.swap(c, p);
        b.swap(c, p);
        let d = a[c][c];
        if d.abs() < 1e-300 {
            continue;
        }
        for r in c + 1..n {
            let f = a[r][c] / d;
            if f == 0.0 {
                continue;
            }
            for k in c..n {
                a[r][k] -= f * a[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for c in (0..n).rev() {
        let s: f64 = (c + 1..n).map(|k| a[c][k] * x[k]).sum();
        x[c] = if a[c][c].abs() < 1e-300 {
            0.0
        } else {
            (b[c] - s) / a[c][c]
        };
    }
    x
}
