//! The 22-muscle rig placed on a head from its landmarks (spec §2.5, §3.3–§4.3, §10).
//!
//! Everything that depends on the mesh is computed once in [`Rig::build`] (`place/`, with the
//! lip gains from `lipgain.rs`): control points, zones, masks, gains. [`Rig::deform`] (here) is
//! then a pure function of a [`FacePose`].

use crate::landmarks::LandmarkError;
use crate::linear::LinearMuscle;
use crate::lipmap::{LipGains, MouthFrame};
use crate::mesh::LipTag;
use crate::muscles::{MuscleId, MuscleWeights};
use crate::sphincter::Sphincter;
use glam::{Mat3, Quat, Vec3};
use MuscleId::*;

/// κ of §2.5: Δω = +1 on the main point moves the insertion by κ·L. The spec's 0.12 gave
/// expressions too faint to name on our stylised heads; 0.18 reads clearly (see the sheets).
pub const KAPPA: f64 = 0.18;
/// κ for the brow muscles (frontalis, secondary frontalis, corrugator). With the common κ a full
/// surprise raised the brows by 2 % of the face height (a real one is 5–8 %) and anger barely
/// lowered them: the brows carry surprise, fear, sadness and anger, so they get their own. Above
/// ~0.4 the forehead skin folds where it bunches (visible on the scanned head).
pub const KAPPA_BROW: f64 = 0.38;

/// κ for the Zygomatic Major. At the common κ a full smile raised the corners 5 % of the face
/// height where MakeHuman's mouthSmile faceunit raises them 8 %, and read as a thin grin.
pub const KAPPA_SMILE: f64 = 0.26;
/// κ for a muscle.
pub fn kappa(m: MuscleId) -> f64 {
    match m {
        ZygomaticMajorL | ZygomaticMajorR => KAPPA_SMILE,
        FrontalisInnerL | FrontalisInnerR | FrontalisMajorL | FrontalisMajorR | FrontalisOuterL
        | FrontalisOuterR | SecondaryFrontalisL | SecondaryFrontalisR | LateralCorrigatorL
        | LateralCorrigatorR => KAPPA_BROW,
        _ => KAPPA,
    }
}
/// τ_fat of §4.1.
pub const TAU_FAT: f64 = 0.05;
/// Upper-lid rotation at blink = 1 (degrees); the generated lids close at this angle.
pub const LID_CLOSE_DEG: f32 = 50.0;
/// Lower-lid rotation at blink = 1 (degrees).
pub const LOWER_LID_CLOSE_DEG: f32 = 22.0;
/// Jaw rotation at jaw = 1 (degrees).
pub const JAW_MAX_DEG: f32 = 16.0;

/// Everything that drives one frame of the face.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FacePose {
    /// Δω of the 22 muscles.
    pub muscles: MuscleWeights,
    /// Jaw opening 0..1 (outside the 22, §4.3).
    pub jaw: f64,
    /// Eyelid closure 0 (open) .. 1 (closed); down to −0.4 opens wider than rest (AU5).
    pub blink: f64,
    /// Extra lower-lid raise (AU7), 0..1, on top of what `blink` does to the lower lid.
    pub lower_lid: f64,
    /// Cheeks raised toward the eyes (AU6, orbicularis oculi's orbital part), 0..1: outside
    /// the 22 like the lids.
    pub cheeks: f64,
    /// Lip seal 0..1 (outside the 22, like the jaw): closes the gap the head's lips have at
    /// rest, for p, b and m.
    pub seal: f64,
    /// Lower lip to the upper teeth 0..1 (outside the 22, like the seal), for f and v: the
    /// upper lip lifts off the incisors and the lower lip rises to them.
    pub tuck: f64,
    /// Gaze (yaw, pitch) in radians.
    pub gaze: [f64; 2],
}

impl FacePose {
    /// The pose of an expression at an intensity (§5: its table's Δω, jaw and lids, scaled).
    pub fn expression(spec: crate::expression::ExpressionSpec) -> Self {
        let t = spec.expression.table();
        FacePose {
            muscles: t.weights.scaled(spec.intensity),
            jaw: t.jaw * spec.intensity,
            blink: t.lids * spec.intensity,
            lower_lid: t.lower_lids * spec.intensity,
            cheeks: t.cheeks * spec.intensity,
            ..Default::default()
        }
    }
}

/// The rig could not be placed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RigError {
    /// Bad landmarks.
    #[error(transparent)]
    Landmarks(#[from] LandmarkError),
    /// The mesh has no skin to place muscles on.
    #[error("mesh has no skin triangles")]
    NoSkin,
    /// A muscle came out degenerate.
    #[error("muscle {0} is degenerate (its control points coincide)")]
    Degenerate(&'static str),
}

#[derive(Debug, Clone)]
pub(crate) struct EyeRig {
    pub(crate) centre: Vec3,
    /// The eyeball's radius (its farthest vertex from the centre).
    pub(crate) radius: f32,
    pub(crate) eye: Vec<u32>,
    /// Upper-lid vertices and how much of the closing rotation each takes (1 for a separate
    /// lid part; fading away from the lid margin for lids that are skin).
    pub(crate) upper_lid: Vec<(u32, f32)>,
    /// Lower-lid vertices, likewise.
    pub(crate) lower_lid: Vec<(u32, f32)>,
    /// Rotation about +x through the centre that closes the upper lid at blink = 1 (radians).
    pub(crate) close_upper: f32,
    /// The lower lid's rotation at blink = 1 (radians, upward).
    pub(crate) close_lower: f32,
    /// The upper lid's turn at blink = −1 (radians, upward; AU5 uses down to −0.4 of it).
    pub(crate) open_upper: f32,
}

/// A lip vertex moved by one of the slit's motions (the seal for p, b, m; the tuck for f, v).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LipMove {
    pub(crate) index: u32,
    /// Displacement at the motion's full strength (1).
    pub(crate) full: Vec3,
}

/// A placed, calibrated rig.
#[derive(Debug, Clone)]
pub struct Rig {
    pub(crate) rest: Vec<Vec3>,
    pub(crate) linear: Vec<(MuscleId, LinearMuscle)>,
    pub(crate) sphincter: Sphincter,
    pub(crate) jaw_pivot: Vec3,
    pub(crate) jaw_weights: Vec<(u32, f32)>,
    /// The tongue's vertices and how far they sink per radian of the jaw's opening.
    pub(crate) tongue: Vec<u32>,
    pub(crate) tongue_drop: Vec3,
    /// Largest useful jaw opening: 1.5 with a mouth interior; a head with nothing behind its
    /// lips (a scan before `inside::add_mouth_inside` gives it one) only stretches them when the
    /// jaw drops, so it opens a sixth as far.
    pub(crate) jaw_limit: f64,
    pub(crate) eyes: Vec<EyeRig>,
    pub(crate) lip_tags: Vec<LipTag>,
    /// Mouth frame derived from the landmarks.
    pub mouth: MouthFrame,
    /// Lip-parameter → weight gains (§8.6).
    pub lip_gains: LipGains,
    /// Vertex loop of the outer lip contour (upper then lower) used for lip measurements.
    pub lip_loop: crate::lipmap::LipLoop,
    /// The lip vertices the seal moves.
    pub(crate) seal: Vec<LipMove>,
    /// The lip vertices the tuck (f, v) moves.
    pub(crate) tuck: Vec<LipMove>,
    /// The mouth's lining near the corners (a cavity part), each vertex with the skin vertex
    /// whose muscle displacement it shares, and how much of it.
    pub(crate) lining: Vec<(u32, u32, f32)>,
    /// The cheek below each eye raised by orbicularis oculi's orbital part (AU6): each vertex
    /// with its displacement at `cheeks` = 1.
    pub(crate) orbital: Vec<(u32, Vec3)>,
}

impl Rig {
    /// Rest positions.
    pub fn rest(&self) -> &[Vec3] {
        &self.rest
    }

    /// The placed linear muscles.
    pub fn linear_muscles(&self) -> impl Iterator<Item = (MuscleId, &LinearMuscle)> {
        self.linear.iter().map(|(m, l)| (*m, l))
    }

    /// The sphincter.
    pub fn sphincter(&self) -> &Sphincter {
        &self.sphincter
    }

    /// Spec §3.3's calibration as it came out: how far the lower lip's vertex nearest the
    /// ring's bottom is from the ring, and how far OO ω₂ = +1 moves it down in the mouth's plane.
    fn sphincter_check(&self) -> Option<(f64, f64)> {
        let bottom = self.sphincter.rest_samples()[crate::sphincter::RING_SAMPLES / 2];
        let d = |i: usize| (self.rest[i].as_dvec3() - bottom).length();
        let lip = (0..self.rest.len())
            .filter(|&i| self.lip_tags[i] == LipTag::Lower)
            .min_by(|&a, &b| d(a).total_cmp(&d(b)))?;
        let mut w = MuscleWeights::ZERO;
        w.get_mut(OrbicularisOris)[2] = 1.0;
        let mut disp = vec![Vec3::ZERO; self.rest.len()];
        self.muscle_displacements(&w, &mut disp);
        Some((d(lip), -disp[lip].as_dvec3().dot(self.mouth.y)))
    }

    /// Whether the mouth ring is on the lips and calibrated (spec §3.3): within 0.2·h₁ of the
    /// lower lip's vertex nearest its bottom, which OO ω₂ = 1 lowers by 0.25·h₁ ± 0.05·h₁.
    pub fn sphincter_verdict(&self) -> Result<(), String> {
        let h1 = self.mouth.h1;
        let (gap, down) = self.sphincter_check().ok_or("no lower lip")?;
        if gap >= 0.2 * h1 {
            return Err(format!("the ring passes {gap:.3} from the lower lip"));
        }
        if (down - 0.25 * h1).abs() >= 0.05 * h1 {
            return Err(format!(
                "OO ω₂ = 1 lowers the lower lip {down:.4}, not 0.25·h₁ = {:.4}",
                0.25 * h1
            ));
        }
        Ok(())
    }

    /// Lip side of each vertex.
    pub fn lip_tags(&self) -> &[LipTag] {
        &self.lip_tags
    }

    /// For each eye with lids, its (upper, lower) lid margin vertex at the middle of the eye:
    /// of the lid vertices in front of the eyeball's centre and near its vertical, the lowest
    /// of the upper lid above the centre and the highest of the lower lid below it.
    pub fn lid_margins(&self) -> Vec<(u32, u32)> {
        let p = |i: u32| self.rest[i as usize];
        let pick = |e: &EyeRig, lid: &[(u32, f32)], upper: bool| -> Option<u32> {
            let r = e.radius;
            let cand: Vec<u32> = lid
                .iter()
                .filter(|&&(i, w)| {
                    let d = p(i) - e.centre;
                    w > 0.0 && d.z > 0.0 && d.x.abs() < 0.35 * r && (d.y > 0.0) == upper
                })
                .map(|l| l.0)
                .collect();
            let key = |i: &u32| if upper { p(*i).y } else { -p(*i).y };
            cand.into_iter().min_by(|a, b| key(a).total_cmp(&key(b)))
        };
        self.eyes
            .iter()
            .filter_map(|e| Some((pick(e, &e.upper_lid, true)?, pick(e, &e.lower_lid, false)?)))
            .collect()
    }

    /// Whether the mesh has eyelids that can blink.
    pub fn can_blink(&self) -> bool {
        self.eyes.iter().any(|e| !e.upper_lid.is_empty())
    }

    /// The muscles' action on a few vertices only: a rig whose vertex i is `keep[i]` of this
    /// one, with no jaw, eyes, seal or lip tags. Evaluating it costs as many zone entries as
    /// it keeps, which makes a per-frame nonlinear solve on a handful of markers cheap.
    pub fn restricted(&self, keep: &[u32]) -> Rig {
        let map: std::collections::HashMap<u32, u32> = keep
            .iter()
            .enumerate()
            .map(|(new, &old)| (old, new as u32))
            .collect();
        let linear = self
            .linear
            .iter()
            .map(|(m, l)| {
                let mut l = l.clone();
                l.zone = l
                    .zone
                    .iter()
                    .filter_map(|z| {
                        map.get(&z.index)
                            .map(|&index| crate::linear::ZoneVertex { index, ..*z })
                    })
                    .collect();
                (*m, l)
            })
            .collect();
        Rig {
            rest: keep.iter().map(|&i| self.rest[i as usize]).collect(),
            linear,
            sphincter: self.sphincter.restricted(&map),
            jaw_weights: Vec::new(),
            tongue: Vec::new(),
            eyes: Vec::new(),
            lip_tags: Vec::new(),
            seal: Vec::new(),
            tuck: Vec::new(),
            lining: Vec::new(),
            orbital: Vec::new(),
            ..self.clone()
        }
    }

    /// Muscle displacements only (§1.6 stateless superposition), added into `disp`.
    pub fn muscle_displacements(&self, w: &MuscleWeights, disp: &mut [Vec3]) {
        for (m, muscle) in &self.linear {
            muscle.accumulate(w.get(*m), disp);
        }
        let oo = w.get(OrbicularisOris);
        if oo.iter().any(|&d| d != 0.0) {
            self.sphincter.accumulate(oo, disp);
        }
    }

    /// Deformed positions for a pose (§10 e). A zero pose reproduces the rest mesh bit for bit.
    pub fn deform(&self, pose: &FacePose, disp: &mut Vec<Vec3>, out: &mut Vec<Vec3>) {
        out.clear();
        out.extend_from_slice(&self.rest);
        if !pose.muscles.is_zero() {
            disp.clear();
            disp.resize(self.rest.len(), Vec3::ZERO);
            self.muscle_displacements(&pose.muscles, disp);
            for (o, d) in out.iter_mut().zip(disp.iter()) {
                *o += *d;
            }
            for &(i, corner, k) in &self.lining {
                out[i as usize] += disp[corner as usize] * k;
            }
        }
        for (moves, amount) in [(&self.seal, pose.seal), (&self.tuck, pose.tuck)] {
            if amount > 0.0 {
                let a = amount.min(1.0) as f32;
                for v in moves {
                    out[v.index as usize] += v.full * a;
                }
            }
        }
        if pose.jaw != 0.0 {
            // Positive rotation about +x swings the chin down and back (y' = y·cosθ − z·sinθ).
            let ang = (pose.jaw.clamp(-0.2, self.jaw_limit) as f32) * JAW_MAX_DEG.to_radians();
            for &(i, wj) in &self.jaw_weights {
                let p = out[i as usize];
                let rot = Mat3::from_rotation_x(ang * wj);
                out[i as usize] = self.jaw_pivot + rot * (p - self.jaw_pivot);
            }
            if ang > 0.0 {
                for &i in &self.tongue {
                    out[i as usize] += self.tongue_drop * ang;
                }
            }
        }
        if pose.cheeks > 0.0 {
            let k = pose.cheeks.min(1.0) as f32;
            for &(i, full) in &self.orbital {
                out[i as usize] += full * k;
            }
        }
        if pose.gaze != [0.0, 0.0] {
            let q = Quat::from_euler(
                glam::EulerRot::YXZ,
                pose.gaze[0] as f32,
                -pose.gaze[1] as f32,
                0.0,
            );
            for e in &self.eyes {
                for &i in &e.eye {
                    out[i as usize] = e.centre + q * (out[i as usize] - e.centre);
                }
            }
        }
        if pose.blink != 0.0 || pose.lower_lid != 0.0 {
            let b = pose.blink.clamp(-0.4, 1.0) as f32;
            let tense = pose.lower_lid.clamp(0.0, 1.0) as f32;
            for e in &self.eyes {
                let bl = (b + tense).min(1.0);
                let turn = if b > 0.0 { e.close_upper } else { e.open_upper };
                for &(i, w) in &e.upper_lid {
                    let up = Mat3::from_rotation_x(b * w * turn);
                    out[i as usize] = e.centre + up * (out[i as usize] - e.centre);
                }
                for &(i, w) in &e.lower_lid {
                    let lo = Mat3::from_rotation_x(-bl * w * e.close_lower);
                    out[i as usize] = e.centre + lo * (out[i as usize] - e.centre);
                }
            }
        }
    }
}
