//! The studio path (paper §7, spec §7): 43 colour markers found by their chroma, labelled
//! against the rest layout, tracked by mean shift, compensated for head motion with the rigid
//! markers, and turned into muscle weights by Eq. (11) (spec §7.5, in its stacked form).

use crate::video::Frame;
use facerig::muscles::{MuscleId, MuscleWeights};
use facerig::Rig;
use glam::Vec3;
use MuscleId::*;

/// Number of markers.
pub const MARKERS: usize = 43;

/// An image point (pixels).
pub type Point = (f64, f64);

/// What a marker stands for (spec §7.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// It sits where a control point pulls: (muscle, control point).
    Drives(MuscleId, usize),
    /// A reference for head motion (temples, nasion, nose tip).
    Rigid(&'static str),
    /// Menton: the jaw, outside the 22 (tracked, not solved).
    Jaw,
}

/// The 43 markers of spec §7.4 in id order (ids 1–43 are indices 0–42). The commissure
/// (25/26), the lower vermilion (33/34) and the lower-lip midline (38) drive several control
/// points; the stacked solve of §7.5 sorts that out, so each is placed by its first one.
pub const LAYOUT: [(&str, Role); MARKERS] = [
    ("brow head L", Role::Drives(FrontalisInnerL, 0)),
    ("brow head R", Role::Drives(FrontalisInnerR, 0)),
    ("brow peak L", Role::Drives(FrontalisMajorL, 0)),
    ("brow peak R", Role::Drives(FrontalisMajorR, 0)),
    ("brow tail L", Role::Drives(FrontalisOuterL, 0)),
    ("brow tail R", Role::Drives(FrontalisOuterR, 0)),
    ("mid-forehead L", Role::Drives(FrontalisInnerL, 1)),
    ("mid-forehead R", Role::Drives(FrontalisInnerR, 1)),
    ("forehead above tail L", Role::Drives(FrontalisOuterL, 1)),
    ("forehead above tail R", Role::Drives(FrontalisOuterR, 1)),
    ("brow body L", Role::Drives(LateralCorrigatorL, 0)),
    ("brow body R", Role::Drives(LateralCorrigatorR, 0)),
    ("nasal root L", Role::Drives(SecondaryFrontalisL, 0)),
    ("nasal root R", Role::Drives(SecondaryFrontalisR, 0)),
    ("alar crease L", Role::Drives(InnerLabiNasiL, 0)),
    ("alar crease R", Role::Drives(InnerLabiNasiR, 0)),
    ("side of nose L", Role::Drives(InnerLabiNasiL, 1)),
    ("side of nose R", Role::Drives(InnerLabiNasiR, 1)),
    ("upper lip L", Role::Drives(LabiNasiL, 0)),
    ("upper lip R", Role::Drives(LabiNasiR, 0)),
    ("nasolabial fold L", Role::Drives(LabiNasiL, 1)),
    ("nasolabial fold R", Role::Drives(LabiNasiR, 1)),
    ("cheek L", Role::Drives(ZygomaticMajorL, 1)),
    ("cheek R", Role::Drives(ZygomaticMajorR, 1)),
    ("mouth corner L", Role::Drives(ZygomaticMajorL, 0)),
    ("mouth corner R", Role::Drives(ZygomaticMajorR, 0)),
    ("marionette L", Role::Drives(AngularDepressorL, 1)),
    ("marionette R", Role::Drives(AngularDepressorR, 1)),
    ("cupid's peak L", Role::Drives(LevatorLabiiL, 0)),
    ("cupid's peak R", Role::Drives(LevatorLabiiR, 0)),
    ("upper-lip skin L", Role::Drives(LevatorLabiiL, 2)),
    ("upper-lip skin R", Role::Drives(LevatorLabiiR, 2)),
    ("lower vermilion L", Role::Drives(OrbicularisOris, 2)),
    ("lower vermilion R", Role::Drives(OrbicularisOris, 2)),
    ("temple L", Role::Rigid("temple_l")),
    ("temple R", Role::Rigid("temple_r")),
    ("upper-lip midline", Role::Drives(OrbicularisOris, 0)),
    ("lower-lip midline", Role::Drives(Mentalis, 4)),
    ("labiomental fold", Role::Drives(Mentalis, 1)),
    ("chin boss", Role::Drives(Mentalis, 2)),
    ("menton", Role::Jaw),
    ("nasion", Role::Rigid("nasion")),
    ("nose tip", Role::Rigid("nose_tip")),
];

/// The control points the markers solve for (spec §7.4's "Drives" column): each an
/// increment applied to one control point, or to OO's ω₀ and ω₄ together (they are one).
pub fn unknowns() -> Vec<(MuscleId, usize)> {
    let mut u: Vec<(MuscleId, usize)> = Vec::new();
    for (_, r) in LAYOUT {
        if let Role::Drives(m, i) = r {
            if !u.contains(&(m, i)) {
                u.push((m, i));
            }
        }
    }
    // The commissure also drives AD.ω₀; the lower-lip midline OO.ω₂ (already in).
    for m in [AngularDepressorL, AngularDepressorR] {
        if !u.contains(&(m, 0)) {
            u.push((m, 0));
        }
    }
    u
}

/// Set one unknown's increment in a weight vector.
pub fn apply(w: &mut MuscleWeights, (m, i): (MuscleId, usize), v: f64) {
    let cp = w.get_mut(m);
    cp[i] = v;
    if m == OrbicularisOris && i == 0 {
        cp[4] = v;
    }
}

/// Read one unknown's increment.
pub fn read(w: &MuscleWeights, (m, i): (MuscleId, usize)) -> f64 {
    w.get(m)[i]
}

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

/// BT.601 full-range chroma of a pixel (spec §7.2's conversion).
fn chroma(f: &Frame, conv: &crate::colour::YuvToRgb, x: usize, y: usize) -> (f64, f64) {
    let [r, g, b] = f.rgb(conv, x, y).map(|c| c as f64);
    (
        128.0 - 0.168_736 * r - 0.331_264 * g + 0.5 * b,
        128.0 + 0.5 * r - 0.418_688 * g - 0.081_312 * b,
    )
}

/// The stream's own (Cb, Cr) at a sub-pixel luma position, bilinear from the 4:2:0 planes
/// (H.264's default siting: co-sited horizontally, between rows vertically).
fn raw_chroma(f: &Frame, x: f64, y: f64) -> (f64, f64) {
    let cw = f.cw();
    let ch = f.height.div_ceil(2);
    let gx = (x / 2.0).clamp(0.0, (cw - 1) as f64);
    let gy = ((y - 0.5) / 2.0).clamp(0.0, (ch - 1) as f64);
    let (x0, y0) = (gx.floor() as usize, gy.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(cw - 1), (y0 + 1).min(ch - 1));
    let (fx, fy) = (gx - x0 as f64, gy - y0 as f64);
    let bl = |p: &[u8]| {
        let a = p[y0 * cw + x0] as f64 * (1.0 - fx) + p[y0 * cw + x1] as f64 * fx;
        let b = p[y1 * cw + x0] as f64 * (1.0 - fx) + p[y1 * cw + x1] as f64 * fx;
        a * (1.0 - fy) + b * fy
    };
    (bl(&f.u), bl(&f.v))
}

/// Skin (Chai & Ngan, spec §7.2): 77 ≤ Cb ≤ 127 and 133 ≤ Cr ≤ 173.
fn is_skin((cb, cr): (f64, f64)) -> bool {
    (77.0..=127.0).contains(&cb) && (133.0..=173.0).contains(&cr)
}

/// Blobs of a marker colour in a frame: connected pixels within τ of `reference` chroma,
/// their centroids, largest first. Blobs over 1/400 of the picture are not markers (a blue
/// backdrop, a shirt) and are left out.
pub fn find_blobs(
    f: &Frame,
    reference: (f64, f64),
    tau: f64,
    min_pixels: usize,
) -> Vec<(f64, f64)> {
    let max_pixels = (f.width * f.height / 400).max(min_pixels + 1);
    let conv = f.colour.converter();
    let (w, h) = (f.width, f.height);
    let mut hit = vec![false; w * h];
    for y in 0..h {
        for x in 0..w {
            let c = chroma(f, &conv, x, y);
            hit[y * w + x] = !is_skin(c) && (c.0 - reference.0).hypot(c.1 - reference.1) < tau;
        }
    }
    let mut seen = vec![false; w * h];
    let mut blobs = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !hit[start] || seen[start] {
            continue;
        }
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0usize);
        stack.push(start);
        seen[start] = true;
        while let Some(k) = stack.pop() {
            let (x, y) = (k % w, k / w);
            sx += x as f64;
            sy += y as f64;
            n += 1;
            let neighbours = [
                (x > 0).then(|| k - 1),
                (x + 1 < w).then(|| k + 1),
                (y > 0).then(|| k - w),
                (y + 1 < h).then(|| k + w),
            ];
            for q in neighbours.into_iter().flatten() {
                if hit[q] && !seen[q] {
                    seen[q] = true;
                    stack.push(q);
                }
            }
        }
        if n >= min_pixels && n <= max_pixels {
            blobs.push((n, (sx / n as f64, sy / n as f64)));
        }
    }
    blobs.sort_by_key(|b| std::cmp::Reverse(b.0));
    blobs.into_iter().map(|b| b.1).collect()
}

/// Label detected blobs against an expected layout (any frame of reference): both clouds
/// normalised (centroid, RMS radius), then nearest-neighbour assignment refined by a
/// similarity fit a few times (ICP). Returns, per layout marker, the blob it got.
pub fn label(blobs: &[(f64, f64)], layout: &[(f64, f64)]) -> Vec<Option<(f64, f64)>> {
    let norm = |pts: &[(f64, f64)]| {
        let n = pts.len().max(1) as f64;
        let c = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let r = (pts
            .iter()
            .map(|p| (p.0 - c.0).powi(2) + (p.1 - c.1).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
            .max(1e-9);
        (c, r)
    };
    let (cb, rb) = norm(blobs);
    let (cl, rl) = norm(layout);
    // Layout → image: p' = s·R·(p − cl) + cb, starting with scale only.
    let (mut s, mut ang, mut t) = (rb / rl, 0.0f64, cb);
    let mut assign = vec![None; layout.len()];
    for _ in 0..8 {
        let map = |p: &(f64, f64)| {
            let (sn, cs) = ang.sin_cos();
            let (x, y) = (p.0 - cl.0, p.1 - cl.1);
            (t.0 + s * (cs * x - sn * y), t.1 + s * (sn * x + cs * y))
        };
        // Mutual nearest neighbours.
        let mapped: Vec<(f64, f64)> = layout.iter().map(map).collect();
        let d = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
        for (i, m) in mapped.iter().enumerate() {
            let best =
                (0..blobs.len()).min_by(|&a, &b| d(*m, blobs[a]).total_cmp(&d(*m, blobs[b])));
            assign[i] = best.filter(|&b| {
                (0..mapped.len())
                    .min_by(|&x, &y| d(mapped[x], blobs[b]).total_cmp(&d(mapped[y], blobs[b])))
                    == Some(i)
            });
        }
        // Similarity fit (Umeyama in 2D) on the pairs.
        let pairs: Vec<((f64, f64), (f64, f64))> = assign
            .iter()
            .enumerate()
            .filter_map(|(i, a)| a.map(|b| (layout[i], blobs[b])))
            .collect();
        if pairs.len() < 3 {
            break;
        }
        let (ss, a2, tt) = similarity(&pairs);
        // Re-express as centred on cl.
        s = ss;
        ang = a2;
        let (sn, cs) = ang.sin_cos();
        t = (
            tt.0 + s * (cs * cl.0 - sn * cl.1),
            tt.1 + s * (sn * cl.0 + cs * cl.1),
        );
    }
    assign.into_iter().map(|a| a.map(|b| blobs[b])).collect()
}

/// Least-squares similarity q ≈ s·R(θ)·p + t for pairs (p, q); returns (s, θ, t).
pub fn similarity(pairs: &[(Point, Point)]) -> (f64, f64, Point) {
    let n = pairs.len() as f64;
    let (mut px, mut py, mut qx, mut qy) = (0.0, 0.0, 0.0, 0.0);
    for ((a, b), (c, d)) in pairs {
        px += a;
        py += b;
        qx += c;
        qy += d;
    }
    let (px, py, qx, qy) = (px / n, py / n, qx / n, qy / n);
    let (mut sxx, mut sxy, mut var) = (0.0, 0.0, 0.0);
    for ((a, b), (c, d)) in pairs {
        let (x, y, u, v) = (a - px, b - py, c - qx, d - qy);
        sxx += x * u + y * v;
        sxy += x * v - y * u;
        var += x * x + y * y;
    }
    let theta = sxy.atan2(sxx);
    let s = (sxx * sxx + sxy * sxy).sqrt() / var.max(1e-12);
    let (sn, cs) = theta.sin_cos();
    let t = (qx - s * (cs * px - sn * py), qy - s * (sn * px + cs * py));
    (s, theta, t)
}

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

/// The rigid markers (temples, nasion, nose tip).
const RIGID: [usize; 4] = [34, 35, 41, 42];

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
    /// markers back onto frame 0, divided by s₀; `None` for markers not seen.
    #[allow(clippy::needless_range_loop)] // several per-marker arrays in step
    pub fn displacements(&self) -> [Option<[f64; 2]>; MARKERS] {
        let pairs: Vec<_> = RIGID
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

    #[test]
    fn the_layout_has_43_markers_and_four_rigid_references() {
        assert_eq!(LAYOUT.len(), 43);
        for m in RIGID {
            assert!(matches!(LAYOUT[m].1, Role::Rigid(_)), "{}", LAYOUT[m].0);
        }
        assert_eq!(unknowns().len(), 39);
    }

    #[test]
    fn a_similarity_is_recovered() {
        let p = [(0.0, 0.0), (1.0, 0.0), (0.0, 2.0), (3.0, 1.0)];
        let (s, th, t) = (1.7f64, 0.3f64, (5.0, -2.0));
        let (sn, cs) = th.sin_cos();
        let pairs: Vec<_> = p
            .iter()
            .map(|&(x, y)| {
                (
                    (x, y),
                    (t.0 + s * (cs * x - sn * y), t.1 + s * (sn * x + cs * y)),
                )
            })
            .collect();
        let (s2, th2, t2) = similarity(&pairs);
        assert!((s2 - s).abs() < 1e-9 && (th2 - th).abs() < 1e-9);
        assert!((t2.0 - t.0).abs() < 1e-9 && (t2.1 - t.1).abs() < 1e-9);
    }

    #[test]
    fn labelling_survives_a_shuffle_a_rotation_and_a_scale() {
        let layout: Vec<(f64, f64)> = (0..43)
            .map(|k| {
                let a = k as f64 * 2.4;
                ((k as f64).sqrt() * a.cos(), (k as f64).sqrt() * a.sin())
            })
            .collect();
        let (s, th) = (40.0f64, 0.1f64);
        let (sn, cs) = th.sin_cos();
        let moved: Vec<(f64, f64)> = layout
            .iter()
            .map(|&(x, y)| (300.0 + s * (cs * x - sn * y), 200.0 + s * (sn * x + cs * y)))
            .collect();
        let mut shuffled = moved.clone();
        shuffled.reverse();
        shuffled.swap(3, 17);
        let got = label(&shuffled, &layout);
        for (k, g) in got.iter().enumerate() {
            let g = g.expect("every marker labelled");
            assert!(
                (g.0 - moved[k].0).hypot(g.1 - moved[k].1) < 1e-6,
                "marker {k}"
            );
        }
    }
}
