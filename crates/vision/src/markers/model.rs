//! Where the markers sit on a model and how they move (spec §7.5 calibration), and Eq. (11):
//! stacked with Tikhonov regularisation, and as the paper states it, one marker at a time.

use super::{apply, read, unknowns, Point, Role, LAYOUT, MARKERS, RIGID};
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
    /// The rig restricted to the markers' patches, for the nonlinear refinement of the
    /// solve: marker m is the mean of its vertices `spans[m]` there.
    rig: Rig,
    spans: Vec<std::ops::Range<usize>>,
    /// Soft ties of the solve (see [`fat_ties`]): (main unknown, fat unknown, share).
    ties: Vec<(usize, usize, f64)>,
    /// Each marker's rest position: its patch's mean.
    rest: Vec<Vec3>,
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
        // Each marker its own vertex until `with_patches` gives them their discs.
        let one: Vec<Vec<u32>> = vertices.iter().map(|&v| vec![v]).collect();
        Self::calibrated(vertices, rig, &one)
    }

    /// Markers as the discs they are: `patches[m]` are the mesh vertices marker m covers.
    /// The camera sees a disc's centroid, which moves as the mean of its skin, not as its
    /// centre vertex; at the frontalis and the lower lip, where the muscles' zones fall off
    /// across a marker, the difference was enough to turn FI ω₁ from r 0.97 to 0.75.
    pub fn with_patches(self, rig: &Rig, patches: &[Vec<u32>]) -> MarkerModel {
        Self::calibrated(self.vertices, rig, patches)
    }

    /// The rig cut down to the patches, and G (spec §7.5) on the patch means, per temple
    /// distance between the temple markers.
    fn calibrated(vertices: [u32; MARKERS], rig: &Rig, patches: &[Vec<u32>]) -> MarkerModel {
        let mut keep = Vec::new();
        let mut spans = Vec::new();
        for (m, p) in patches.iter().enumerate().take(MARKERS) {
            let start = keep.len();
            if p.is_empty() {
                keep.push(vertices[m]);
            } else {
                keep.extend_from_slice(p);
            }
            spans.push(start..keep.len());
        }
        let rig = rig.restricted(&keep);
        let sub = rig.rest();
        let rest: Vec<Vec3> = spans
            .iter()
            .map(|s| s.clone().map(|i| sub[i]).sum::<Vec3>() / s.len() as f32)
            .collect();
        let temple = (rest[RIGID[0]] - rest[RIGID[1]]).length() as f64;
        let unknowns = unknowns();
        let mut g = vec![vec![[0.0; 2]; unknowns.len()]; MARKERS];
        for (k, &u) in unknowns.iter().enumerate() {
            let d = response(&rig, u);
            for (m, s) in spans.iter().enumerate() {
                let v = s.clone().map(|i| d[i]).sum::<Vec3>() / s.len() as f32;
                // Frontal plane, image axes (y down), per unit increment, per temple distance.
                g[m][k] = [v.x as f64 / 0.5 / temple, -v.y as f64 / 0.5 / temple];
            }
        }
        let ties = fat_ties(&unknowns);
        MarkerModel {
            vertices,
            unknowns,
            g,
            rig,
            spans,
            rest,
            ties,
        }
    }

    /// Eq. (11) stacked, then refined on the rig itself: the linear solve below gives the
    /// start and Gauss–Newton on the rig's true response at the marker vertices finishes.
    ///
    /// A departure from spec §7.5, which stops at the linear solve. A muscle's control
    /// points act through one rational curve, so their effects do not add: two frontalis
    /// points raised together move the brow less than the sum of each alone, and the
    /// linear solve made up the difference by driving the other point the wrong way (FI ω₁,
    /// FO ω₁ and OO ω₂ came out anti-correlated with the truth, r ≈ −0.96 even on exact
    /// displacements; refined, 0.97–1.0).
    ///
    /// The rig's motion is seen through `camera` (fitted on the neutral frame), because
    /// perspective matters at marker scale: a brow that moves forward as it rises shifts
    /// in the picture, and with an orthographic model the projected truth alone gave FI ω₁
    /// r = −0.12.
    pub fn solve(&self, dp: &[Option<[f64; 2]>; MARKERS], camera: &Camera) -> MuscleWeights {
        let start = self.solve_linear(dp);
        self.refine(dp, camera, start, 6)
    }

    /// The markers' rest positions on the model (marker order).
    pub fn rest(&self) -> &[Vec3] {
        &self.rest
    }

    /// How the neutral frame `p0` sees this model (see [`Camera`]).
    pub fn camera(&self, p0: &[Point; MARKERS]) -> Camera {
        Camera::fit(&self.rest, p0)
    }

    /// The displacements `w` gives, as [`MarkerModel::solve`] expects to see them.
    pub fn predicted(&self, w: &MuscleWeights, camera: &Camera) -> Vec<[f64; 2]> {
        let mut scratch = vec![Vec3::ZERO; self.rig.rest().len()];
        let mut out = vec![[0.0; 2]; MARKERS];
        self.predict(w, camera, &mut scratch, &mut out);
        out
    }

    /// The marker displacements (in neutral-frame image pixels over s₀) the rig gives for
    /// `w`, seen through `camera`.
    fn predict(
        &self,
        w: &MuscleWeights,
        camera: &Camera,
        scratch: &mut [Vec3],
        out: &mut [[f64; 2]],
    ) {
        scratch.iter_mut().for_each(|d| *d = Vec3::ZERO);
        self.rig.muscle_displacements(w, scratch);
        let sub = self.rig.rest();
        for (o, s) in out.iter_mut().zip(&self.spans) {
            let (mut dx, mut dy) = (0.0, 0.0);
            for i in s.clone() {
                let (a, b) = (camera.project(sub[i] + scratch[i]), camera.project(sub[i]));
                dx += a.0 - b.0;
                dy += a.1 - b.1;
            }
            let n = s.len() as f64 * camera.s0;
            *o = [dx / n, dy / n];
        }
    }

    /// Gauss–Newton with Levenberg damping on the seen driving markers; the
    /// Jacobian by forward differences, one muscle at a time (an unknown moves only its
    /// own muscle, so each column costs one muscle's evaluation).
    #[allow(clippy::needless_range_loop)] // matrix algebra reads clearer with indices
    fn refine(
        &self,
        dp: &[Option<[f64; 2]>; MARKERS],
        camera: &Camera,
        start: MuscleWeights,
        iterations: usize,
    ) -> MuscleWeights {
        let rows: Vec<usize> = (0..MARKERS)
            .filter(|&m| matches!(LAYOUT[m].1, Role::Drives(..)) && dp[m].is_some())
            .collect();
        let n = self.unknowns.len();
        let mut w = start;
        let mut scratch = vec![Vec3::ZERO; self.rig.rest().len()];
        let mut base = vec![[0.0; 2]; MARKERS];
        let mut one = vec![[0.0; 2]; MARKERS];
        let mut moved = vec![[0.0; 2]; MARKERS];
        const H: f64 = 1e-3;
        for _ in 0..iterations {
            self.predict(&w, camera, &mut scratch, &mut base);
            let resid: Vec<f64> = rows
                .iter()
                .flat_map(|&m| {
                    let (p, o) = (base[m], dp[m].unwrap_or([0.0; 2]));
                    [o[0] - p[0], o[1] - p[1]]
                })
                .collect();
            let mut jac = vec![vec![0.0; n]; resid.len()];
            // Each muscle's own motion, once per iteration (several unknowns share one).
            let mut alone_of: Vec<(MuscleId, Vec<[f64; 2]>)> = Vec::new();
            for (k, &u) in self.unknowns.iter().enumerate() {
                let mut alone = MuscleWeights::ZERO;
                alone.get_mut(u.0).copy_from_slice(w.get(u.0));
                match alone_of.iter().find(|(m, _)| *m == u.0) {
                    Some((_, d)) => one.copy_from_slice(d),
                    None => {
                        self.predict(&alone, camera, &mut scratch, &mut one);
                        alone_of.push((u.0, one.clone()));
                    }
                }
                let mut bumped = alone;
                apply(&mut bumped, u, read(&alone, u) + H);
                self.predict(&bumped, camera, &mut scratch, &mut moved);
                for (r, &m) in rows.iter().enumerate() {
                    let (a, b) = (one[m], moved[m]);
                    jac[2 * r][k] = (b[0] - a[0]) / H;
                    jac[2 * r + 1][k] = (b[1] - a[1]) / H;
                }
            }
            let mut ata = vec![vec![0.0; n]; n];
            let mut atb = vec![0.0; n];
            for (r, row) in jac.iter().enumerate() {
                for a in 0..n {
                    atb[a] += row[a] * resid[r];
                    for b in 0..n {
                        ata[a][b] += row[a] * row[b];
                    }
                }
            }
            let scale = self.damping_scale(&ata);
            for (a, row) in ata.iter_mut().enumerate() {
                // Damped as the linear solve is: on the tracked clip 1e-4 let the tracking
                // noise through (pooled r 0.63), 1e-2 to 3e-2 gave 0.87.
                row[a] += 1e-2 * scale;
            }
            let now: Vec<f64> = self.unknowns.iter().map(|&u| read(&w, u)).collect();
            self.tie(&mut ata, &mut atb, Some(&now), TIE * scale);
            let dx = solve_spd(ata, atb);
            let mut step = 0.0f64;
            for (k, &u) in self.unknowns.iter().enumerate() {
                let v = (read(&w, u) + dx[k]).clamp(-1.0, 1.5);
                step = step.max((v - read(&w, u)).abs());
                apply(&mut w, u, v);
            }
            if step < 1e-4 {
                break;
            }
        }
        w
    }

    /// Eq. (11) stacked (spec §7.5's refinement): solve G·Δω ≈ Δp̂ over every non-rigid
    /// marker that is seen, with Tikhonov regularisation, then clamp to the weight range.
    /// λ is 1e-2 of GᵀG's largest diagonal rather than the spec's 1e-3 (synthetic test: r
    /// 0.80 pooled against 0.79).
    #[allow(clippy::needless_range_loop)] // matrix algebra reads clearer with indices
    pub fn solve_linear(&self, dp: &[Option<[f64; 2]>; MARKERS]) -> MuscleWeights {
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
        let scale = self.damping_scale(&ata);
        for (a, row) in ata.iter_mut().enumerate() {
            row[a] += 1e-2 * scale;
        }
        self.tie(&mut ata, &mut atb, None, TIE * scale);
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

impl MarkerModel {
    /// The scale of the damping and the ties: the largest diagonal of the normal matrix over
    /// the contraction points (the commissure's), not over every unknown. A fat point that
    /// moves much skin (ZM ω₁ once AU6 lifted the cheek toward the eye, issue 12) would
    /// otherwise raise the damping of every weak unknown with it: FO_L read a third of its
    /// truth at the surprise's peak and the synthetic round trip fell from r 0.98 to 0.96.
    fn damping_scale(&self, ata: &[Vec<f64>]) -> f64 {
        self.unknowns
            .iter()
            .enumerate()
            .filter(|(_, &(m, i))| m == OrbicularisOris || i == m.contraction_point())
            .map(|(k, _)| ata[k][k])
            .fold(0.0, f64::max)
            .max(1e-12)
    }
}

/// Weight of the fat ties against the data, as a share of the normal matrix's largest
/// diagonal (the commissure's): about a fat point's own data term where the markers see it
/// least (FI ω₁), a few per cent of a contraction point's.
const TIE: f64 = 1e-2;

/// The fat points a frontal camera can hardly see, tied to their muscle's contraction by the
/// share the AU basis gives them (spec §5.2): for each unknown (m, i) that is not m's main
/// point (ω₀; the Mentalis' ω₄), where the main point is also an unknown and no AU moves (m, i)
/// without it, the tie (main, fat, c) with c = Σ ω_main·ω_i / Σ ω_main² over the AUs.
///
/// A departure from spec §7.5. A fat point moves its skin outward, toward the camera: FI ω₁ at
/// 0.5 moves the markers by a twelfth of what FI ω₀ does, and the solve, free to set it, traded
/// it against the perspective and the curve's coupling (FI ω₁ and FO ω₁ r from −0.7 to 0
/// against the truth). An AU that moves a fat point alone (AU6 on ZM ω₁) leaves it untied.
fn fat_ties(unknowns: &[(MuscleId, usize)]) -> Vec<(usize, usize, f64)> {
    use facerig::expression::{action_unit, ActionUnit};
    let tables: Vec<MuscleWeights> = ActionUnit::ALL
        .iter()
        .map(|&a| action_unit(a).weights)
        .collect();
    let mut ties = Vec::new();
    for (kf, &(m, i)) in unknowns.iter().enumerate() {
        if m == OrbicularisOris {
            continue;
        }
        let main = m.contraction_point();
        if i == main {
            continue;
        }
        let Some(km) = unknowns.iter().position(|&u| u == (m, main)) else {
            continue;
        };
        let (mut num, mut den, mut alone) = (0.0, 0.0, false);
        for t in &tables {
            let (wm, wi) = (t.get(m)[main], t.get(m)[i]);
            num += wm * wi;
            den += wm * wm;
            alone |= wi != 0.0 && wm == 0.0;
        }
        if !alone && den > 0.0 && num > 0.0 {
            ties.push((km, kf, num / den));
        }
    }
    ties
}

impl MarkerModel {
    /// Add the ties' penalty λ·(x_fat − c·x_main)² to the normal equations; with `at` the
    /// current estimate (the unknowns are then the step from it).
    fn tie(&self, ata: &mut [Vec<f64>], atb: &mut [f64], at: Option<&[f64]>, lambda: f64) {
        for &(km, kf, c) in &self.ties {
            let r = at.map_or(0.0, |x| x[kf] - c * x[km]);
            ata[kf][kf] += lambda;
            ata[km][km] += lambda * c * c;
            ata[kf][km] -= lambda * c;
            ata[km][kf] -= lambda * c;
            atb[kf] -= lambda * r;
            atb[km] += lambda * c * r;
        }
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

/// How the neutral frame sees the model: a turn (pitch, then yaw) about the markers'
/// centroid, perspective division by depth, then a similarity onto the picture, all fitted
/// on the 43 markers' rest positions against where they are in the first frame. κ is the
/// inverse camera distance in model units; 0 is orthographic. The turn matters: a camera a
/// little above the face moves every point in the picture by its depth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    kappa: f64,
    /// The markers' centroid (model units), the turn's pivot.
    centre: Vec3,
    turn: glam::Quat,
    /// The similarity: p = t + a·q with a complex (scale and roll).
    a: (f64, f64),
    t: (f64, f64),
    /// The tracker's s₀ (temple distance in the first frame, pixels), the displacements' unit.
    pub s0: f64,
}

impl Camera {
    /// Turned, perspective-divided frontal coordinates, image axes (y down).
    fn divide(&self, x: Vec3) -> (f64, f64) {
        let v = self.turn * (x - self.centre);
        let k = 1.0 - self.kappa * v.z as f64;
        (v.x as f64 / k, -v.y as f64 / k)
    }

    /// A model point in first-frame pixels.
    pub fn project(&self, x: Vec3) -> (f64, f64) {
        let q = self.divide(x);
        (
            self.t.0 + self.a.0 * q.0 - self.a.1 * q.1,
            self.t.1 + self.a.1 * q.0 + self.a.0 * q.1,
        )
    }

    /// The best similarity for a given turn and κ, and its squared residual.
    fn fit_at(rest: &[Vec3], p0: &[Point; MARKERS], mut c: Camera) -> (Camera, f64) {
        let q: Vec<(f64, f64)> = rest.iter().map(|&x| c.divide(x)).collect();
        let n = q.len() as f64;
        let qm = q
            .iter()
            .fold((0.0, 0.0), |s, v| (s.0 + v.0 / n, s.1 + v.1 / n));
        let pm = p0
            .iter()
            .fold((0.0, 0.0), |s, v| (s.0 + v.0 / n, s.1 + v.1 / n));
        // Complex least squares: a = Σ conj(q)·p / Σ |q|² (centred).
        let (mut re, mut im, mut den) = (0.0, 0.0, 0.0);
        for (qv, pv) in q.iter().zip(p0) {
            let (qx, qy) = (qv.0 - qm.0, qv.1 - qm.1);
            let (px, py) = (pv.0 - pm.0, pv.1 - pm.1);
            re += qx * px + qy * py;
            im += qx * py - qy * px;
            den += qx * qx + qy * qy;
        }
        c.a = (re / den.max(1e-12), im / den.max(1e-12));
        c.t = (
            pm.0 - (c.a.0 * qm.0 - c.a.1 * qm.1),
            pm.1 - (c.a.1 * qm.0 + c.a.0 * qm.1),
        );
        let err = rest
            .iter()
            .zip(p0)
            .map(|(&x, p)| {
                let r = c.project(x);
                (r.0 - p.0).powi(2) + (r.1 - p.1).powi(2)
            })
            .sum();
        (c, err)
    }

    /// Fit on the rest positions `rest` (marker order) and the first frame's `p0`: pitch,
    /// yaw and κ by Nelder–Mead (κ kept between orthographic and a camera 1.25 temple
    /// distances away), the similarity in closed form inside.
    pub fn fit(rest: &[Vec3], p0: &[Point; MARKERS]) -> Camera {
        let s0 = (p0[RIGID[0]].0 - p0[RIGID[1]].0).hypot(p0[RIGID[0]].1 - p0[RIGID[1]].1);
        let centre = rest.iter().copied().sum::<Vec3>() / rest.len().max(1) as f32;
        let temple = ((rest[RIGID[0]] - rest[RIGID[1]]).length() as f64).max(1e-9);
        let make = |x: &[f64]| Camera {
            kappa: (x[2] / temple).clamp(0.0, 0.8 / temple),
            centre,
            turn: glam::Quat::from_euler(
                glam::EulerRot::YXZ,
                x[1].clamp(-0.6, 0.6) as f32,
                x[0].clamp(-0.6, 0.6) as f32,
                0.0,
            ),
            a: (1.0, 0.0),
            t: (0.0, 0.0),
            s0,
        };
        let cost = |x: &[f64]| Self::fit_at(rest, p0, make(x)).1;
        let best =
            facerig::optim::nelder_mead(&cost, &[0.0, 0.0, 0.2], &[0.1, 0.1, 0.1], 400, 1e-10);
        Self::fit_at(rest, p0, make(&best)).0
    }

    /// Inverse camera distance found (model units).
    pub fn kappa(&self) -> f64 {
        self.kappa
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fat_points_are_tied_by_the_au_basis_unless_an_au_moves_them_alone() {
        let u = unknowns();
        let ties = fat_ties(&u);
        let tie = |m: MuscleId, i: usize| {
            let k = u.iter().position(|&x| x == (m, i)).unwrap();
            ties.iter().find(|t| t.1 == k).map(|t| (u[t.0], t.2))
        };
        // AU1: FI [0.8, 0.3, 0]; AU2: FO [0.8, 0.3, 0].
        let (main, c) = tie(FrontalisInnerL, 1).unwrap();
        assert_eq!(main, (FrontalisInnerL, 0));
        assert!((c - 0.375).abs() < 1e-12);
        assert!((tie(FrontalisOuterR, 1).unwrap().1 - 0.375).abs() < 1e-12);
        // AU15 [1.0, 0.2, 0] and AU20 [0.5, 0, 0]: 0.2 / 1.25.
        assert!((tie(AngularDepressorL, 1).unwrap().1 - 0.16).abs() < 1e-12);
        // AU6 raises ZM ω₁ alone, and the ring has no main point: neither is tied.
        assert_eq!(tie(ZygomaticMajorL, 1), None);
        assert_eq!(tie(OrbicularisOris, 2), None);
        // The Mentalis' main point is ω₄ (AU17 [0, 0.2, 0.2, 0.2, 0.8]).
        let (main, c) = tie(Mentalis, 1).unwrap();
        assert_eq!(main, (Mentalis, 4));
        assert!((c - 0.25).abs() < 1e-12);
    }

    #[test]
    fn the_camera_is_recovered_from_a_neutral_frame() {
        // 43 points on a face-sized bump, seen from a little above and to the side.
        let rest: Vec<Vec3> = (0..MARKERS)
            .map(|k| {
                let (x, y) = ((k % 7) as f32 - 3.0, (k / 7) as f32 - 3.0);
                Vec3::new(x, y, 2.0 - 0.08 * (x * x + y * y))
            })
            .collect();
        let truth = Camera {
            kappa: 0.04,
            centre: rest.iter().copied().sum::<Vec3>() / MARKERS as f32,
            turn: glam::Quat::from_euler(glam::EulerRot::YXZ, 0.1, -0.15, 0.0),
            a: (30.0, 2.0),
            t: (320.0, 240.0),
            s0: 0.0,
        };
        let mut p0 = [(0.0, 0.0); MARKERS];
        for (p, &x) in p0.iter_mut().zip(&rest) {
            *p = truth.project(x);
        }
        let got = Camera::fit(&rest, &p0);
        for (p, &x) in p0.iter().zip(&rest) {
            let q = got.project(x);
            assert!((q.0 - p.0).hypot(q.1 - p.1) < 0.01, "{q:?} against {p:?}");
        }
        assert!((got.kappa() - 0.04).abs() < 0.004, "κ {}", got.kappa());
        // A displacement towards the camera shows as the true camera shows it.
        let (a, b) = (rest[3], rest[3] + Vec3::new(0.0, 0.0, 0.3));
        let (ta, tb) = (truth.project(a), truth.project(b));
        let (ga, gb) = (got.project(a), got.project(b));
        assert!(((tb.0 - ta.0) - (gb.0 - ga.0)).abs() < 0.02);
        assert!(((tb.1 - ta.1) - (gb.1 - ga.1)).abs() < 0.02);
    }
}
