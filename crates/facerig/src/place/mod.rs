//! Placing the rig on a head (spec §2.5, §3.3–§4.3, §10 step 1): muscles from landmarks,
//! snapped to the skin, zones and masks, per-muscle calibration, jaw and eyes; then the lip
//! gains (§8.6, `lipgain.rs`). The result is a [`Rig`] whose `deform` needs nothing else.
//! The jaw and tongue are set up in `jaw.rs`, the eyes and lids in `lids.rs`.

use crate::curve::{smoothstep, RationalBezier};
use crate::landmarks::Landmarks;
use crate::linear::LinearMuscle;
use crate::lipmap::{LipGains, MouthFrame};
use crate::mesh::{LipTag, Mesh, Part};
use crate::muscles::MuscleId;
use crate::rig::{kappa, EyeRig, Rig, RigError, TAU_FAT};
use crate::slit::{seal_setup, tuck_setup, LipEdges};
use crate::sphincter::{ring_layout, RingHalf, Sphincter};
use crate::surface::Surface;
use glam::{DVec3, Vec3};
use MuscleId::*;

mod jaw;
mod lids;
use jaw::{jaw_setup, tongue_setup};
use lids::eye_setup;

/// How far toward the outer eye corner the Zygomatic Major's fat point sits, per unit length.
/// At 0.38 AU6 lifted the cheek 2-4 % of F where the faceunits' cheekSquint lifts it 6-7 %; at
/// 0.6 and up the marker analysis could no longer tell the fat point from the outer frontalis
/// (FO_L r 0.61 → 0.25 at 1.0, `studio/tests/markers.rs`).
const MALAR_LIFT: f64 = 0.43;
/// How far behind the mouth corner (in w₀) the Angular Depressor's origin may lie: Rosa's and
/// Amara's lie 1.17 w₀ behind, on the jaw's front; deeper is the neck under the jaw.
const DEPRESSOR_DEPTH: f64 = 1.4;

/// α and d₁/L per muscle (§2.7).
fn zone_params(m: MuscleId) -> (f64, f64) {
    match m {
        ZygomaticMajorL | ZygomaticMajorR => (58.0, 1.31),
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
/// lower lip it fades in nearly alike (0 inside 0.45·w₀, whole at 0.9·w₀). Fading in from
/// 0.15·w₀ it dropped the lower lip's outer half away from the upper, and sadness showed the
/// lower teeth in the gap at both sides (Kenji, Rosa, Walter); an upper mask widened to
/// 0.3–0.8 instead changed nothing visible, the zone's fall-off keeps the upper lip still.
fn allowed(m: MuscleId, tag: LipTag, xf: f64) -> f64 {
    let whole = |ok: bool| if ok { 1.0 } else { 0.0 };
    match m {
        LevatorLabiiL | LevatorLabiiR | LabiNasiL | LabiNasiR | InnerLabiNasiL | InnerLabiNasiR => {
            whole(tag != LipTag::Lower)
        }
        AngularDepressorL | AngularDepressorR if tag == LipTag::Upper => smoothstep(0.55, 0.9, xf),
        // Depressor anguli oris inserts at the modiolus: the lower lip's middle is the depressor
        // labii's (AU16). Whole, or from 0.15·w₀, it bared the lower teeth in sadness.
        AngularDepressorL | AngularDepressorR if tag == LipTag::Lower => smoothstep(0.45, 0.9, xf),
        Mentalis | AngularDepressorL | AngularDepressorR => whole(tag != LipTag::Upper),
        // The Zygomatic Major's share is `cheek_mask`, by height as well.
        _ => 1.0,
    }
}

/// The Zygomatic Major's share of a skin vertex at (`xf`, `yf`) = (|x|, y)/w₀ in the mouth
/// frame (`h2f` = h₂₀/w₀): one ramp in |x| whose ends move with height, from the lips'
/// (0.2 → 1.0 w₀: it inserts at the modiolus) to beside the nose (0.46 → 2.1 w₀).
///
/// A departure from §2.5's per-tag masks (issue 12). There, the skin above the upper lip went
/// from none of the muscle at 0.5 w₀ to all of it at 0.95 w₀, beside a nose that does not move,
/// and the smile lifted that block 0.15–0.2 F: the edges between bent 30–130° (the V from under
/// the eyes to the nose's base). The faceunits' smile rises gently from the nose outward; this
/// ramp follows theirs, and one function of (x, y) leaves no seam at the lip tags' border.
fn cheek_mask(xf: f64, yf: f64, h2f: f64) -> f64 {
    // Over 1.6 w₀ of height, not 0.9: faster, the share fell along a line across the cheek at
    // the nose's base and the skin folded there (Kwame's sheet).
    let s = smoothstep(0.0, h2f + 1.6, yf);
    let a = 0.2 + (0.46 - 0.2) * s;
    let b = 1.0 + (2.1 - 1.0) * s;
    smoothstep(a, b, xf)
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
        // The lips' edges as the front sees them, for the seal and the tuck, and which lip
        // each vertex by the slit belongs to, for the jaw and a scan's lip tags.
        let edges = LipEdges::new(mesh, lm, &mouth);
        let lip_tags = infer_lip_tags(mesh, &mouth, edges.sides());

        let eyes = eye_setup(mesh);
        let clear_of_eyes = |p: Vec3| {
            eyes.iter()
                .map(|e| {
                    let (r, d) = (f64::from(e.radius), f64::from((p - e.centre).length()));
                    // Faded out to 1.9 eye radii: with the stronger lift, a fade ending at 1.5
                    // left the lower lid's skin sliding off the eyeball (a grey line under it).
                    smoothstep(1.08 * r, 2.15 * r, d)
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
            let mut p0 = snap(ends[0]);
            let pl = snap(ends[1]);
            if matches!(m, AngularDepressorL | AngularDepressorR) {
                // Near the chin's lower edge a ray from the front can pass under the jaw and
                // meet the neck: the origin then lay 2.2–2.8 w₀ behind the corner, the pull
                // ran more back than down and pressed the corners' skin onto the lower teeth
                // (issue 12). Move it up toward the corner until it sits on the jaw's front.
                let depth = |q: DVec3| mouth.to_frame(pl).2 - mouth.to_frame(q).2;
                let mut raw = ends[0];
                for _ in 0..8 {
                    if depth(p0) <= DEPRESSOR_DEPTH * mouth.w0 {
                        break;
                    }
                    raw = lerp(raw, ends[1], 0.1);
                    p0 = snap(raw);
                }
            }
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
            if matches!(m, ZygomaticMajorL | ZygomaticMajorR) {
                muscle = muscle.riding(mouth.z.as_vec3());
            }
            if muscle.is_degenerate() {
                return Err(RigError::Degenerate(m.abbr()));
            }
            let cheek = matches!(m, ZygomaticMajorL | ZygomaticMajorR);
            muscle.build_zone(&rest, |i| {
                if !is_skin(i) {
                    return 0.0;
                }
                let (x, y, _) = mouth.to_frame(rest[i].as_dvec3());
                let xf = x.abs() / mouth.w0;
                if cheek {
                    // The malar lift must not slide the lower lid's skin off the eyeball below
                    // it (the white showed through under the eyes at a full smile).
                    cheek_mask(xf, y / mouth.w0, mouth.h2 / mouth.w0) * clear_of_eyes(rest[i])
                } else {
                    allowed(m, lip_tags[i], xf)
                }
            });
            calibrate_linear(m, &mut muscle, &rest);
            linear.push((m, muscle));
        }

        // §3.4: the orbicularis oris ring in the mouth frame, on the skin.
        let (a, b) = (0.5 * mouth.h2, 0.5 * mouth.h1);
        let skin = |x: f64, y: f64| surface.snap_front(mouth.to_model(x, y)).0;
        let (cps, centres) = ring_on_skin(&mouth, a, b, |x, y| mouth.to_frame(skin(x, y)).2);
        let mut sph = Sphincter::new(RationalBezier::new(cps), 0.6 * mouth.w0, 2.0 * mouth.w0)
            .with_centres(centres)
            .in_plane(mouth.z);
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
        calibrate_sphincter(&mut sph, &mouth);

        let lining = lining_setup(mesh, lm, &mouth);
        let orbital = orbital_setup(mesh, lm, &eyes, &mouth);
        let (jaw_pivot, jaw_weights) = jaw_setup(mesh, lm, &mouth, &lip_tags, edges.sides());
        let (tongue, tongue_drop) = tongue_setup(mesh, jaw_pivot);
        let lip_loop = crate::lipmap::lip_loop(mesh, &mouth, &lip_tags);
        let seal = seal_setup(&edges, mesh, &mouth);
        let tuck = tuck_setup(&edges, mesh, &mouth);
        let mut rig = Rig {
            rest,
            linear,
            sphincter: sph,
            jaw_pivot,
            jaw_weights,
            tongue,
            tongue_drop,
            // A head with an inside to its mouth (a cavity part, or teeth behind the lips, as
            // the MakeHuman cast has) opens fully (24°: surprise's jaw 1.5 drops the lips as far
            // as the faceunits' jawOpen; speech stays within 1); a head with nothing behind
            // its lips only a little, or it tears (the studio gives scans an inside first).
            jaw_limit: if mesh.parts.contains(&Part::Mouth)
                || (mesh.parts.contains(&Part::TeethUpper)
                    && mesh.parts.contains(&Part::TeethLower))
            {
                1.5
            } else {
                0.25
            },
            eyes,
            lip_tags,
            mouth,
            lip_gains: LipGains::default(),
            lip_loop,
            seal,
            tuck,
            lining,
            orbital,
        };
        rig.lip_gains = crate::lipgain::calibrate(&rig);
        Ok(rig)
    }
}

/// The ring's control points in the model, each at its in-plane place (§3.4) and at a depth
/// (along the mouth frame's z; `depth(x, y)` is the skin's there) that puts the rest ring on
/// the skin at the top (u = 0), the corners (u = ¼, ¾) and the lower lip's middle (u = ½).
///
/// A departure from §3.4, which lifts every control point onto the skin along −z. Only P₀ is on
/// the curve; P₁ and P₃ lie 8w0/3 out, past the mouth, where the skin is the side of the cheek
/// 3–7 cm behind the lips. Lifted there, the ring ran inside the head, its lower half farther
/// than d₁ from the lower lip, and the calibration vertex did not move at all on 8 of our 10
/// heads (K_s left at 1, OO ω₂ moving the lip by 0.1 mm).
///
/// Also returns where Eq. (10)'s b is measured from for each group: the control point's
/// in-plane place at the depth of the lip it governs (P₀ the upper lip's middle, P₁ and P₃ the
/// corners, P₂ the lower lip's middle). The off-curve points themselves are up to 9 cm in
/// front of the lips or behind them, and P₂ lifted onto the skin lands on the chin or the
/// neck, beyond d₂ of the lower lip on some heads. P₁'s and P₃'s are also brought down to the
/// corner line (the spec's ball is round the control point itself): see below.
fn ring_on_skin(
    mouth: &MouthFrame,
    a: f64,
    b: f64,
    depth: impl Fn(f64, f64) -> f64,
) -> (Vec<DVec3>, [DVec3; crate::sphincter::GROUPS]) {
    let ring = ring_layout(mouth.w0, a, b);
    let z0 = depth(0.0, a);
    let zc = 0.5 * (depth(mouth.w0, 0.0) + depth(-mouth.w0, 0.0));
    let zb = depth(0.0, -b);
    // With unit weights z(u) = Σ Bᵢ,₄(u) zᵢ, z₀ = z₄ and z₁ = z₃ (the layout is symmetric):
    // z(¼) = (82 z₀ + 120 z₁ + 54 z₂)/256 = zc and z(½) = (2 z₀ + 8 z₁ + 6 z₂)/16 = zb.
    let (r1, r2) = (256.0 * zc - 82.0 * z0, 16.0 * zb - 2.0 * z0);
    let z1 = (6.0 * r1 - 54.0 * r2) / 288.0;
    let z2 = (120.0 * r2 - 8.0 * r1) / 288.0;
    let cps = ring
        .iter()
        .zip([z0, z1, z2, z1, z0])
        .map(|(&(x, y), z)| mouth.to_model(x, y) + mouth.z * z)
        .collect();
    let lips = [z0, zc, zb, zc];
    // The lateral groups' centres sit on the corner line, not at their control points'
    // height (3b − 4a/3 above it): measured from there, Eq. (10)'s ball pulled the upper
    // lip's ends in harder than the lower lip's (Lin's "oh": rest x = w₀ went to 0.66 w₀
    // above the corner and 0.80–0.92 w₀ below), and the upper lip hung over the opening's
    // sides as hooks.
    let centres = std::array::from_fn(|g| {
        let y = if g == 1 || g == 3 { 0.0 } else { ring[g].1 };
        mouth.to_model(ring[g].0, y) + mouth.z * lips[g]
    });
    (cps, centres)
}

/// The mouth's lining (a cavity part) near each corner is held to the skin it lies behind:
/// each vertex takes the muscle displacement of its nearest skin vertex, all of it within
/// 0.4 w₀ of a corner and none past w₀. Left still, a smile's corners moved up and out off
/// the generated heads' cavity and the backdrop showed through them in speech; held to the
/// corner alone, the pockets behind the corners poked through the cheek beside it
/// (`studio/tests/mouth_shapes.rs`).
fn lining_setup(mesh: &Mesh, lm: &Landmarks, mouth: &MouthFrame) -> Vec<(u32, u32, f32)> {
    if !mesh.parts.contains(&Part::Mouth) {
        return Vec::new();
    }
    let corners = [lm.sided("mouth_corner", "l"), lm.sided("mouth_corner", "r")];
    let near_corner = |p: DVec3| {
        let d = corners
            .iter()
            .map(|c| (p - *c).length())
            .fold(f64::MAX, f64::min);
        1.0 - smoothstep(0.4 * mouth.w0, mouth.w0, d)
    };
    // The skin a lining vertex can lie behind: around the corners.
    let skin: Vec<usize> = (0..mesh.positions.len())
        .filter(|&i| {
            mesh.parts[i] == Part::Skin
                && corners
                    .iter()
                    .any(|c| (mesh.positions[i].as_dvec3() - *c).length() < 2.0 * mouth.w0)
        })
        .collect();
    (0..mesh.positions.len())
        .filter(|&i| mesh.parts[i] == Part::Mouth)
        .filter_map(|i| {
            let p = mesh.positions[i];
            let k = near_corner(p.as_dvec3());
            if k <= 1e-3 {
                return None;
            }
            let anchor = skin.iter().copied().min_by(|&a, &b| {
                (mesh.positions[a] - p)
                    .length_squared()
                    .total_cmp(&(mesh.positions[b] - p).length_squared())
            })?;
            Some((i as u32, anchor as u32, k as f32))
        })
        .collect()
}

/// §2.5 gain calibration for a linear muscle.
fn calibrate_linear(m: MuscleId, muscle: &mut LinearMuscle, rest: &[Vec3]) {
    let mut inc = vec![0.0; m.control_points()];
    inc[m.contraction_point()] = 1.0;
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
fn calibrate_sphincter(s: &mut Sphincter, mouth: &MouthFrame) {
    // At the ring's bottom itself (u = ½, on the lower lip's middle), where §3.3 names the
    // lower-lip midline vertex: which vertex lies nearest is the mesh's accident, and off the
    // ring D₂ falls (the lip's lower edge, which this once was, is at the band's edge on some
    // heads, and the gain blew up ×4).
    let bottom = s.rest_samples()[crate::sphincter::RING_SAMPLES / 2];
    s.gain = 1.0;
    let d = s
        .point_displacement(bottom, &[0.0, 0.0, 1.0, 0.0, 0.0], RingHalf::Lower)
        .length();
    if d > 1e-12 {
        s.gain = 0.25 * mouth.h1 / d;
    }
}

/// Lip side of every vertex: the generator's hint if it gave one, else from the mouth frame,
/// and on a scan ([`crate::inside::is_scan`]) by the slit's walk (`sides`) round the mouth
/// where that reaches.
///
/// A scan's lips roll inward under each other, the upper lip's inner face below the frame's
/// y = 0: split there, that face went down with the jaw and the lower lip's muscles, and
/// every vowel stretched the upper lip into a curtain (Lee). The MakeHuman cast's upper lip
/// hangs below y = 0 too, but its masks and ring were tuned on the split by height (from the
/// walk, Amara's f and v showed 7 px of the cavity), and its jaw follows the walk anyway
/// (`jaw::jaw_setup`).
fn infer_lip_tags(mesh: &Mesh, mouth: &MouthFrame, sides: &[LipTag]) -> Vec<LipTag> {
    if mesh.lip_hint.len() == mesh.positions.len() {
        return mesh.lip_hint.clone();
    }
    let walked = crate::inside::is_scan(mesh) && sides.len() == mesh.positions.len();
    mesh.positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if mesh.parts[i] != Part::Skin {
                return LipTag::None;
            }
            if walked && sides[i] != LipTag::None {
                return sides[i];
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

/// How far orbicularis oculi's orbital part lifts the cheek at `cheeks` = 1, in eye radii.
const ORBITAL_LIFT: f64 = 0.46;

/// AU6 as orbicularis oculi's orbital part: the skin below each eye slides up along the face
/// toward it, most between 1.7 and 2 eye radii from the eyeball's centre (where the malar pad
/// is), fading to nothing at the lower lid's margin (the lids are the lids' own) and by 3.6
/// radii, sideways within 1–2.6 radii of a point a little outside the pupil, and medially
/// before the inner eye corner.
///
/// Not in the spec: §5.2 makes AU6 the Zygomatic Major's fat point, which swings the whole
/// zone about the zygion; strong enough to raise the cheek as far as the faceunits' cheekSquint,
/// it folded the cheek (see [`cheek_mask`]). A turn about the eye's centre, tried first, pushed
/// the cheek out into bags; this slides it along the surface (the rest normal's tangent plane,
/// [`Mesh::normals`]).
fn orbital_setup(
    mesh: &Mesh,
    lm: &Landmarks,
    eyes: &[EyeRig],
    mouth: &MouthFrame,
) -> Vec<(u32, Vec3)> {
    let up = mouth.y.as_vec3();
    let mid = lm.midline_x();
    let mut out = Vec::new();
    for e in eyes {
        let r = f64::from(e.radius);
        let side = (f64::from(e.centre.x) - mid).signum();
        // Medial of the inner eye corner is the nose's side, which AU6 leaves: faded in from
        // 0.3 to 1.2 radii outside it (on Lin's child face the radii reached the nose's side and
        // wrinkled it; a fade over 0.7 radii left a ridge beside Amara's nose at a full smile).
        let inner = (lm.sided("eye_inner", if side > 0.0 { "l" } else { "r" }).x - mid).abs();
        for (i, p) in mesh.positions.iter().enumerate() {
            if !matches!(mesh.parts[i], Part::Skin | Part::Accessory) {
                continue;
            }
            let q = (*p - e.centre).as_dvec3();
            if q.z < -0.3 * r {
                continue;
            }
            let d = q.length();
            let lateral = (q.x - side * 0.3 * r).abs();
            let w = smoothstep(1.0 * r, 1.7 * r, d)
                * (1.0 - smoothstep(2.0 * r, 3.6 * r, d))
                * (1.0 - smoothstep(1.0 * r, 2.6 * r, lateral))
                * (1.0 - smoothstep(-0.5 * r, 0.3 * r, q.y))
                * smoothstep(
                    inner + 0.3 * r,
                    inner + 1.2 * r,
                    (f64::from(p.x) - mid).abs(),
                );
            if w > 1e-3 {
                let n = mesh.normals.get(i).copied().unwrap_or(Vec3::Z);
                let along = (up - n * up.dot(n)).normalize_or_zero();
                out.push((i as u32, along * (w * ORBITAL_LIFT * r) as f32));
            }
        }
    }
    out
}
