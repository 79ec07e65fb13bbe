//! Placing the rig on a head (spec §2.5, §3.3–§4.3, §10 step 1): muscles from landmarks,
//! snapped to the skin, zones and masks, per-muscle calibration, jaw and eyes; then the lip
//! gains (§8.6, `lipgain.rs`). The result is a [`Rig`] whose `deform` needs nothing else.

use crate::curve::RationalBezier;
use crate::landmarks::Landmarks;
use crate::linear::LinearMuscle;
use crate::lipmap::{LipGains, MouthFrame};
use crate::mesh::{LipTag, Mesh, Part};
use crate::muscles::MuscleId;
use crate::rig::{kappa, EyeRig, Rig, RigError, TAU_FAT};
use crate::sphincter::{ring_layout, RingHalf, Sphincter};
use crate::surface::Surface;
use glam::{DVec3, Vec3};
use MuscleId::*;

/// How far toward the outer eye corner the Zygomatic Major's fat point sits, per unit length.
const MALAR_LIFT: f64 = 0.38;

/// α and d₁/L per muscle (§2.7).
fn zone_params(m: MuscleId) -> (f64, f64) {
    match m {
        ZygomaticMajorL | ZygomaticMajorR => (45.0, 1.20),
        AngularDepressorL | AngularDepressorR => (65.0, 1.28),
        FrontalisInnerL | FrontalisInnerR => (35.0, 1.31),
        FrontalisMajorL | FrontalisMajorR => (65.0, 1.35),
        FrontalisOuterL | FrontalisOuterR => (45.0, 1.33),
        LabiNasiL | LabiNasiR => (35.0, 1.81),
        InnerLabiNasiL | InnerLabiNasiR => (35.0, 1.6),
        LateralCorrigatorL | LateralCorrigatorR => (45.0, 1.49),
        SecondaryFrontalisL | SecondaryFrontalisR => (45.0, 2.59),
        LevatorLabiiL | LevatorLabiiR => (35.0, 1.50),
        Mentalis => (60.0, 1.50),
        OrbicularisOris => (0.0, 0.0),
    }
}

/// The masks of §2.5: how much of a muscle a vertex takes, by its lip side and where it sits
/// along the mouth (`xf` = |x|/w₀ in the mouth frame, 1 at a corner).
///
/// The spec keeps the depressors off the upper lip whole. On heads whose lips meet in a seam
/// (the MakeHuman cast) the corner vertices lie on the upper side of the corner line, so the
/// Angular Depressor never reached the corner and sadness and disgust could not pull it down
/// (AU15 measured 0.000). It now fades in over the upper lip's outer part, 0 medial of 0.55·w₀
/// to 1 at 0.9·w₀: the modiolus moves as one and the upper lip's middle stays put. On the
/// lower lip it fades out toward the middle likewise (0 inside 0.15·w₀, whole from 0.7·w₀).
fn allowed(m: MuscleId, tag: LipTag, xf: f64) -> f64 {
    let whole = |ok: bool| if ok { 1.0 } else { 0.0 };
    match m {
        LevatorLabiiL | LevatorLabiiR | LabiNasiL | LabiNasiR | InnerLabiNasiL | InnerLabiNasiR => {
            whole(tag != LipTag::Lower)
        }
        AngularDepressorL | AngularDepressorR if tag == LipTag::Upper => smoothstep(0.55, 0.9, xf),
        // Depressor anguli oris inserts at the modiolus: the lower lip's middle is the depressor
        // labii's (AU16). Whole, it dropped the lower lip and bared the teeth in sadness.
        AngularDepressorL | AngularDepressorR if tag == LipTag::Lower => smoothstep(0.15, 0.7, xf),
        Mentalis | AngularDepressorL | AngularDepressorR => whole(tag != LipTag::Upper),
        // The zygomaticus inserts at the modiolus too: whole on the lips' middle and the nose
        // it dragged the upper lip and the alae into a bulge at a full smile.
        ZygomaticMajorL | ZygomaticMajorR if tag != LipTag::None => smoothstep(0.2, 0.75, xf),
        ZygomaticMajorL | ZygomaticMajorR => smoothstep(0.5, 0.95, xf),
        _ => 1.0,
    }
}

fn lerp(a: DVec3, b: DVec3, t: f64) -> DVec3 {
    a + (b - a) * t
}

/// Control points (before snapping) of a linear muscle from the landmarks, left or right.
fn raw_points(m: MuscleId, lm: &Landmarks) -> (Vec<DVec3>, bool) {
    let side = match m.side() {
        crate::muscles::Side::Right => "r",
        _ => "l",
    };
    let g = |n: &str| lm.sided(n, side);
    let hair = lm.get("hairline");
    let brow_i = g("brow_inner");
    let brow_m = g("brow_mid");
    let brow_o = g("brow_outer");
    let eye_i = g("eye_inner");
    let eye_o = g("eye_outer");
    let eye_c = lerp(eye_i, eye_o, 0.5);
    let alar = g("alar");
    let corner = g("mouth_corner");
    let peak = g("cupid_peak");
    let nasion = lm.get("nasion");
    let up_top = lm.get("upper_lip_top");
    let hf = hair.y - brow_m.y;
    let up = |p: DVec3, k: f64| DVec3::new(p.x, p.y + k * hf, p.z);
    // `true` = lateral point, snap to the closest surface point instead of along −z.
    match m {
        FrontalisInnerL | FrontalisInnerR => (vec![up(brow_i, 0.8), brow_i], false),
        FrontalisMajorL | FrontalisMajorR => (vec![up(brow_m, 0.85), brow_m], false),
        FrontalisOuterL | FrontalisOuterR => {
            (vec![up(lerp(brow_m, brow_o, 1.1), 0.75), brow_o], true)
        }
        SecondaryFrontalisL | SecondaryFrontalisR => {
            let p0 = up(lerp(nasion, brow_i, 0.85), 0.45);
            let p2 = DVec3::new(
                lerp(nasion, brow_i, 0.55).x,
                lerp(brow_i, eye_i, 0.2).y,
                brow_i.z,
            );
            (vec![p0, p2], false)
        }
        LateralCorrigatorL | LateralCorrigatorR => {
            let p0 = DVec3::new(
                lerp(nasion, eye_i, 0.05).x,
                lerp(brow_i, eye_i, 0.8).y,
                nasion.z,
            );
            let p2 = DVec3::new(
                lerp(eye_i, eye_c, 0.5).x,
                lerp(brow_i, brow_m, 0.4).y + 0.05 * hf,
                brow_i.z,
            );
            (vec![p0, p2], false)
        }
        InnerLabiNasiL | InnerLabiNasiR => {
            let p0 = DVec3::new(
                lerp(nasion, eye_i, 0.45).x,
                lerp(eye_i, alar, 0.1).y,
                eye_i.z,
            );
            (vec![p0, alar], false)
        }
        LabiNasiL | LabiNasiR => {
            let p0 = DVec3::new(lerp(eye_i, eye_c, 0.6).x, lerp(eye_i, alar, 0.4).y, eye_c.z);
            let p2 = DVec3::new(
                lerp(peak, corner, 0.45).x,
                lerp(up_top, alar, 0.25).y,
                peak.z,
            );
            (vec![p0, p2], false)
        }
        ZygomaticMajorL | ZygomaticMajorR => {
            let p2 = corner + (corner - lm.get("mouth_line")) * 0.1;
            (vec![g("zygion"), p2], true)
        }
        AngularDepressorL | AngularDepressorR => {
            let men = lm.get("menton");
            let w0 = (corner - lm.get("mouth_line")).length();
            let x = corner.x + (corner.x - lm.midline_x()).signum() * 0.3 * w0;
            let p0 = DVec3::new(x, lerp(men, corner, 0.2).y, corner.z);
            (vec![p0, corner], false)
        }
        LevatorLabiiL | LevatorLabiiR => {
            let p0 = DVec3::new(lerp(alar, corner, 0.6).x, lerp(alar, eye_i, 0.35).y, alar.z);
            (vec![p0, peak], false)
        }
        Mentalis => (vec![lm.get("chin"), lm.get("lower_lip_bottom")], false),
        OrbicularisOris => (vec![], false),
    }
}

impl Rig {
    /// Place and calibrate the 22 muscles on `mesh` using `lm` (§10 step 1).
    pub fn build(mesh: &Mesh, lm: &Landmarks) -> Result<Rig, RigError> {
        let rest = mesh.positions.clone();
        let is_skin = |i: usize| mesh.parts[i] == Part::Skin;
        let surface = Surface::new(&rest, &mesh.indices, is_skin);
        if surface.is_empty() {
            return Err(RigError::NoSkin);
        }
        let mouth = MouthFrame::from_landmarks(lm);
        let lip_tags = infer_lip_tags(mesh, &mouth);

        let eyes = eye_setup(mesh);
        let clear_of_eyes = |p: Vec3| {
            eyes.iter()
                .map(|e| {
                    let (r, d) = (f64::from(e.radius), f64::from((p - e.centre).length()));
                    smoothstep(1.05 * r, 1.5 * r, d)
                })
                .fold(1.0, f64::min)
        };
        // §4.1, §4.3: linear muscles from landmarks, snapped to the skin, fat points pushed out.
        let mut linear = Vec::new();
        for m in MuscleId::ALL {
            if m.is_sphincter() {
                continue;
            }
            let (ends, lateral) = raw_points(m, lm);
            let snap = |p: DVec3| {
                if lateral {
                    surface.closest(p).0
                } else {
                    surface.snap_front(p).0
                }
            };
            let p0 = snap(ends[0]);
            let pl = snap(ends[1]);
            let len = (pl - p0).length();
            let fracs: &[f64] = if m.control_points() == 3 {
                &[0.5]
            } else {
                &[0.25, 0.5, 0.75]
            };
            let mut cps = vec![p0];
            for &f in fracs {
                let (q, n) = surface.closest(lerp(p0, pl, f));
                let n = if n.dot(q - mouth.head_centre) < 0.0 {
                    -n
                } else {
                    n
                };
                // §4.1 pushes the fat point out along the normal. The Zygomatic Major's also
                // sits toward the outer eye corner, the malar pad's way, so its fat weight
                // lifts the cheek (AU6) rather than only swelling it.
                let lift = if matches!(m, ZygomaticMajorL | ZygomaticMajorR) {
                    let eye = lm.sided("eye_outer", if m == ZygomaticMajorL { "l" } else { "r" });
                    (eye - q).normalize_or_zero() * (MALAR_LIFT * len)
                } else {
                    DVec3::ZERO
                };
                cps.push(q + n * (TAU_FAT * len) + lift);
            }
            cps.push(pl);
            let (alpha, d1_ratio) = zone_params(m);
            let mut muscle = LinearMuscle::new(RationalBezier::new(cps), alpha, d1_ratio * len);
            if muscle.is_degenerate() {
                return Err(RigError::Degenerate(m.abbr()));
            }
            let cheek = matches!(m, ZygomaticMajorL | ZygomaticMajorR);
            muscle.build_zone(&rest, |i| {
                if !is_skin(i) {
                    return 0.0;
                }
                let xf = mouth.to_frame(rest[i].as_dvec3()).0.abs() / mouth.w0;
                // The malar lift must not slide the lower lid's skin off the eyeball below
                // it (the white showed through under the eyes at a full smile).
                let eye = if cheek { clear_of_eyes(rest[i]) } else { 1.0 };
                allowed(m, lip_tags[i], xf) * eye
            });
            calibrate_linear(m, &mut muscle, &rest);
            linear.push((m, muscle));
        }

        // §3.4: the orbicularis oris ring in the mouth frame, lifted onto the skin along −z.
        let ring = ring_layout(mouth.w0, 0.5 * mouth.h2, 0.5 * mouth.h1);
        let cps: Vec<DVec3> = ring
            .iter()
            .map(|&(x, y)| {
                let p = mouth.to_model(x, y);
                surface.snap_front(p).0
            })
            .collect();
        let mut cps = cps;
        cps[4] = cps[0];
        let mut sph = Sphincter::new(RationalBezier::new(cps), 0.6 * mouth.w0, 2.0 * mouth.w0);
        sph.build(&rest, |i| {
            if !is_skin(i) {
                return None;
            }
            Some(match lip_tags[i] {
                LipTag::Upper => RingHalf::Upper,
                LipTag::Lower => RingHalf::Lower,
                LipTag::None => RingHalf::Any,
            })
        });
        calibrate_sphincter(&mut sph, &rest, &mouth, &lip_tags);

        let (jaw_pivot, jaw_weights) = jaw_setup(mesh, lm, &mouth, &lip_tags);
        let lip_loop = crate::lipmap::lip_loop(mesh, &mouth, &lip_tags);
        let seal = seal_setup(mesh, lm, &mouth);
        let mut rig = Rig {
            rest,
            linear,
            sphincter: sph,
            jaw_pivot,
            jaw_weights,
            // A head with an inside to its mouth (a cavity part, or teeth behind the lips, as
            // the MakeHuman cast has) opens fully; a sealed scan only a little, or it tears.
            jaw_limit: if mesh.parts.contains(&Part::Mouth)
                || (mesh.parts.contains(&Part::TeethUpper)
                    && mesh.parts.contains(&Part::TeethLower))
            {
                1.2
            } else {
                0.25
            },
            eyes,
            lip_tags,
            mouth,
            lip_gains: LipGains::default(),
            lip_loop,
            seal,
        };
        rig.lip_gains = crate::lipgain::calibrate(&rig);
        Ok(rig)
    }
}

/// §2.5 gain calibration for a linear muscle.
fn calibrate_linear(m: MuscleId, muscle: &mut LinearMuscle, rest: &[Vec3]) {
    let main = if m == Mentalis { 4 } else { 0 };
    let mut inc = vec![0.0; m.control_points()];
    inc[main] = 1.0;
    let target = muscle.curve.cps[muscle.curve.cps.len() - 1];
    muscle.gain = 1.0;
    // The insertion vertex: the zone vertex nearest P_last.
    let best = muscle
        .zone
        .iter()
        .min_by(|a, b| {
            let da = (rest[a.index as usize].as_dvec3() - target).length();
            let db = (rest[b.index as usize].as_dvec3() - target).length();
            da.total_cmp(&db)
        })
        .map(|z| rest[z.index as usize].as_dvec3());
    if let Some(c) = best {
        let d = muscle.point_displacement(c, &inc).length();
        if d > 1e-12 {
            muscle.gain = kappa(m) * muscle.curve.length() / d;
        }
    }
}

/// §3.3: Δω = +1 on P₂ moves the lower-lip midline vertex by 0.25·h1₀.
fn calibrate_sphincter(s: &mut Sphincter, rest: &[Vec3], mouth: &MouthFrame, tags: &[LipTag]) {
    let target = mouth.to_model(0.0, -mouth.h1);
    let c = rest
        .iter()
        .enumerate()
        .filter(|(i, _)| tags[*i] == LipTag::Lower)
        .min_by(|a, b| {
            (a.1.as_dvec3() - target)
                .length()
                .total_cmp(&(b.1.as_dvec3() - target).length())
        })
        .map(|(_, p)| p.as_dvec3());
    s.gain = 1.0;
    if let Some(c) = c {
        let d = s
            .point_displacement(c, &[0.0, 0.0, 1.0, 0.0, 0.0], RingHalf::Lower)
            .length();
        if d > 1e-12 {
            s.gain = 0.25 * mouth.h1 / d;
        }
    }
}

/// Lip side of every vertex: the generator's hint if it gave one, else from the mouth frame.
fn infer_lip_tags(mesh: &Mesh, mouth: &MouthFrame) -> Vec<LipTag> {
    if mesh.lip_hint.len() == mesh.positions.len() {
        return mesh.lip_hint.clone();
    }
    mesh.positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if mesh.parts[i] != Part::Skin {
                return LipTag::None;
            }
            let (x, y, z) = mouth.to_frame(p.as_dvec3());
            let front = z > -0.9 * mouth.w0;
            if !front || x.abs() > 1.25 * mouth.w0 {
                return LipTag::None;
            }
            if y >= 0.0 && y < mouth.h2 + 0.9 * mouth.w0 {
                LipTag::Upper
            } else if y < 0.0 && y > -(mouth.h1 + 1.6 * mouth.w0) {
                LipTag::Lower
            } else {
                LipTag::None
            }
        })
        .collect()
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Jaw pivot (temporomandibular axis) and per-vertex jaw weights.
fn jaw_setup(
    mesh: &Mesh,
    lm: &Landmarks,
    mouth: &MouthFrame,
    tags: &[LipTag],
) -> (Vec3, Vec<(u32, f32)>) {
    let ear = lerp(lm.get("ear_l"), lm.get("ear_r"), 0.5);
    let nose = lm.get("nose_tip");
    let pivot = DVec3::new(
        ear.x,
        ear.y - 0.1 * (ear.y - mouth.origin.y),
        ear.z + 0.15 * (nose.z - ear.z),
    );
    let menton = lm.get("menton");
    let w0 = mouth.w0;
    let mut weights = Vec::new();
    let hinted = mesh.jaw_hint.len() == mesh.positions.len();
    for (i, p) in mesh.positions.iter().enumerate() {
        let wgt = match mesh.parts[i] {
            Part::TeethLower | Part::Tongue => 1.0,
            // The file says how much of the jaw's turn each vertex takes (the MakeHuman cast:
            // from its jawOpen faceunit, which keeps the inside of the upper lip still).
            Part::Skin if hinted => f64::from(mesh.jaw_hint[i].clamp(0.0, 1.0)),
            Part::Skin => {
                let q = p.as_dvec3();
                if tags[i] == LipTag::Upper {
                    0.0
                } else {
                    let (_, y, _) = mouth.to_frame(q);
                    let below = if tags[i] == LipTag::Lower {
                        1.0
                    } else {
                        smoothstep(0.5 * w0, -1.3 * w0, y)
                    };
                    // In front of the ear, fading toward it.
                    let front = smoothstep(pivot.z - 0.1 * w0, pivot.z + 1.2 * w0, q.z);
                    // Down the neck the skin stays with the body.
                    let neck = smoothstep(menton.y - 1.2 * w0, menton.y - 0.2 * w0, q.y);
                    below * front * neck
                }
            }
            _ => 0.0,
        };
        if wgt > 1e-4 {
            weights.push((i as u32, wgt as f32));
        }
    }
    (pivot.as_vec3(), weights)
}

/// The lip seal (p, b, m): how far each lip vertex moves to close the gap the lips have at
/// rest. MakeHuman's mouths rest slightly open (the teeth show through the slit), and no
/// muscle of the 22 brings the lips' free edges together: the Mentalis and the ring move the
/// lips' outer contour. Across the mouth in bins, the upper lip's lowest front-facing vertex and the
/// lower lip's highest give the gap; each lip moves 0.7 of it, fully at its edge and fading
/// over 0.8 of its height, and not at all at the corners where the lips join.
fn seal_setup(mesh: &Mesh, lm: &Landmarks, mouth: &MouthFrame) -> Vec<crate::rig::SealVertex> {
    const BINS: usize = 16;
    let tags = &lip_sides(mesh, lm, mouth);
    let w0 = mouth.w0;
    // Bins over ±1.1·w₀: the slit runs a little past the landmarked corners.
    let bin = |x: f64| {
        (((x / (1.1 * w0) + 1.0) * 0.5 * BINS as f64).floor() as isize).clamp(0, BINS as isize - 1)
            as usize
    };
    let mut up = [f64::INFINITY; BINS];
    let mut lo = [f64::NEG_INFINITY; BINS];
    let frame: Vec<(f64, f64, f64)> = mesh
        .positions
        .iter()
        .map(|p| mouth.to_frame(p.as_dvec3()))
        .collect();
    let facing = |i: usize| {
        mesh.normals
            .get(i)
            .is_some_and(|n| n.as_dvec3().dot(mouth.z) > 0.25)
    };
    for (i, &(x, y, z)) in frame.iter().enumerate() {
        // The edges as seen from the front: the lips' inner faces curl back under each other.
        if mesh.parts[i] != Part::Skin || x.abs() >= 1.1 * w0 || z < -0.5 * w0 || !facing(i) {
            continue;
        }
        match tags[i] {
            LipTag::Upper => up[bin(x)] = up[bin(x)].min(y),
            LipTag::Lower => lo[bin(x)] = lo[bin(x)].max(y),
            LipTag::None => {}
        }
    }
    let mut out = Vec::new();
    for (i, &(x, y, _)) in frame.iter().enumerate() {
        if mesh.parts[i] != Part::Skin || x.abs() >= 1.1 * w0 || tags[i] == LipTag::None {
            continue;
        }
        let b = bin(x);
        if !up[b].is_finite() || !lo[b].is_finite() {
            continue;
        }
        let gap = (up[b] - lo[b]).max(0.0);
        let corner = 1.0 - smoothstep(0.9 * w0, 1.1 * w0, x.abs());
        let (edge, h, dir) = match tags[i] {
            LipTag::Upper => (up[b], mouth.h2, -1.0),
            _ => (lo[b], mouth.h1, 1.0),
        };
        let fall = 1.0 - smoothstep(0.0, 0.8 * h.max(1e-9), (y - edge).abs());
        // Each lip goes a little past the middle: for p, b and m the lips press together, and
        // edges that only just meet still let a pixel of the teeth through between them.
        let d = 0.7 * gap * fall * corner;
        if d > 1e-6 * w0 {
            out.push(crate::rig::SealVertex {
                index: i as u32,
                seal: (mouth.y * (dir * d)).as_vec3(),
            });
        }
    }
    out
}

/// Which lip each vertex round the mouth's slit belongs to, by the surface: a breadth-first walk
/// over the lip region's triangles from the upper lip's top and the lower lip's bottom at
/// once, each vertex taking the side that reaches it first. Where the lips rest apart the two
/// walks meet only round the corners and deep inside, so the free edges get the right side;
/// the mouth frame's y = 0 cuts through them on heads whose slit is not straight (the
/// MakeHuman cast), and the seal then measured no gap where a pixel of teeth showed.
fn lip_sides(mesh: &Mesh, lm: &Landmarks, mouth: &MouthFrame) -> Vec<LipTag> {
    let n = mesh.positions.len();
    let w0 = mouth.w0;
    let h = mouth.h1.max(mouth.h2);
    let inside: Vec<bool> = (0..n)
        .map(|i| {
            let (x, y, z) = mouth.to_frame(mesh.positions[i].as_dvec3());
            mesh.parts[i] == Part::Skin && x.abs() < 1.1 * w0 && y.abs() < 2.0 * h && z > -w0
        })
        .collect();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in mesh.indices.chunks_exact(3) {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            if inside[a] && inside[b] {
                adj[a].push(b as u32);
                adj[b].push(a as u32);
            }
        }
    }
    let nearest = |p: DVec3| {
        (0..n).filter(|&i| inside[i]).min_by(|&a, &b| {
            (mesh.positions[a].as_dvec3() - p)
                .length_squared()
                .total_cmp(&(mesh.positions[b].as_dvec3() - p).length_squared())
        })
    };
    let mut side = vec![LipTag::None; n];
    let mut queue = std::collections::VecDeque::new();
    for (name, tag) in [
        ("upper_lip_top", LipTag::Upper),
        ("lower_lip_bottom", LipTag::Lower),
    ] {
        if let Some(i) = nearest(lm.get(name)) {
            side[i] = tag;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        for &j in &adj[i] {
            let j = j as usize;
            if side[j] == LipTag::None {
                side[j] = side[i];
                queue.push_back(j);
            }
        }
    }
    side
}

fn eye_setup(mesh: &Mesh) -> Vec<EyeRig> {
    let mut out = Vec::new();
    for (eye, up, lo) in [
        (Part::EyeL, Part::LidUpperL, Part::LidLowerL),
        (Part::EyeR, Part::LidUpperR, Part::LidLowerR),
    ] {
        let idx = |p: Part| -> Vec<u32> {
            mesh.parts
                .iter()
                .enumerate()
                .filter(|(_, q)| **q == p)
                .map(|(i, _)| i as u32)
                .collect()
        };
        let e = idx(eye);
        if e.is_empty() {
            continue;
        }
        let (mut lo_b, mut hi_b) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &i in &e {
            lo_b = lo_b.min(mesh.positions[i as usize]);
            hi_b = hi_b.max(mesh.positions[i as usize]);
        }
        let centre = (lo_b + hi_b) * 0.5;
        let radius = e
            .iter()
            .map(|&i| (mesh.positions[i as usize] - centre).length())
            .fold(0.0f32, f32::max);
        let (upper, lower) = (idx(up), idx(lo));
        let rig = if upper.is_empty() {
            // Lids that are skin (a made or uploaded head with an opening round the eyeball).
            skin_lids(
                mesh,
                centre,
                ((hi_b - lo_b) * 0.5).element_sum() / 3.0,
                radius,
                e.clone(),
            )
        } else {
            None
        };
        out.push(rig.unwrap_or_else(|| EyeRig {
            centre,
            radius,
            eye: e,
            upper_lid: upper.into_iter().map(|i| (i, 1.0)).collect(),
            lower_lid: lower.into_iter().map(|i| (i, 1.0)).collect(),
            close_upper: crate::rig::LID_CLOSE_DEG.to_radians(),
            close_lower: crate::rig::LOWER_LID_CLOSE_DEG.to_radians(),
            curve: 1.0,
        }));
    }
    out
}

/// Lids of skin, from the file's lid weights ([`Mesh::lid_hint`]): the upper lid swings down
/// about the eye's centre to meet the lower (which rises a quarter of the way), each vertex by
/// its weight (1 at the margin, fading to the crease and the cheek), so nothing tears. The
/// closing angles come from where the two margins (weight > 0.9) sit. `None` without weights
/// near this eye.
fn skin_lids(mesh: &Mesh, c: Vec3, r: f32, radius: f32, eye: Vec<u32>) -> Option<EyeRig> {
    if mesh.lid_hint.len() != mesh.positions.len() {
        return None;
    }
    let near = |i: usize| (mesh.positions[i] - c).length() < 3.0 * r;
    let mut upper_lid = Vec::new();
    let mut lower_lid = Vec::new();
    for (i, &h) in mesh.lid_hint.iter().enumerate() {
        if h == 0.0 || !near(i) {
            continue;
        }
        if h > 0.0 {
            upper_lid.push((i as u32, h));
        } else {
            lower_lid.push((i as u32, -h));
        }
    }
    // Elevation about the x axis through the centre: 0 straight ahead, up positive.
    let elev = |i: u32| {
        let p = mesh.positions[i as usize];
        (p.y - c.y).atan2(p.z - c.z)
    };
    let margin = |lid: &[(u32, f32)]| -> Option<f32> {
        let m: Vec<u32> = lid
            .iter()
            .filter(|(i, w)| *w > 0.9 && mesh.parts[*i as usize] == Part::Skin)
            .map(|(i, _)| *i)
            .collect();
        let (x0, x1) = m.iter().fold((f32::MAX, f32::MIN), |(a, b), &i| {
            let x = mesh.positions[i as usize].x;
            (a.min(x), b.max(x))
        });
        let mid: Vec<f32> = m
            .iter()
            .filter(|&&i| {
                let x = mesh.positions[i as usize].x;
                x >= x0 + (x1 - x0) / 3.0 && x <= x1 - (x1 - x0) / 3.0
            })
            .map(|&i| elev(i))
            .collect();
        (!mid.is_empty()).then(|| mid.iter().sum::<f32>() / mid.len() as f32)
    };
    let up_a = margin(&upper_lid)?;
    let lo_a = margin(&lower_lid).unwrap_or(up_a - 0.6);
    let meet = lo_a + 0.25 * (up_a - lo_a);
    Some(EyeRig {
        centre: c,
        radius,
        eye,
        upper_lid,
        lower_lid,
        close_upper: up_a - meet,
        close_lower: meet - lo_a,
        curve: 1.6,
    })
}
