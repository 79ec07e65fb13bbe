//! Action units measured on a deformed face (issue 12): signed landmark displacements from
//! neutral as fractions of the face height (mean brow to menton), what a stranger reads.
//!
//! The measures are mesh facts, independent of how the face was moved, so the same code
//! measures the muscle rig and the MakeHuman ARKit faceunits it is compared with.

use crate::landmarks::Landmarks;
use crate::lipgain;
use crate::mesh::{Mesh, Part};
use crate::rig::Rig;
use glam::Vec3;

/// The vertices a [`Measure`] reads, chosen once per head.
#[derive(Debug, Clone)]
pub struct Probe {
    brow_inner: [usize; 2],
    brow_outer: [usize; 2],
    corner: [usize; 2],
    upper_lip: usize,
    lower_lip: usize,
    alar: [usize; 2],
    cheek: [usize; 2],
    chin: usize,
    menton: usize,
    /// (upper, lower) lid margin vertex at the middle of each eye, when the head has lids.
    lids: Vec<(u32, u32)>,
    /// Brow (mean brow_mid) to menton, model units.
    pub face_height: f32,
}

/// One expression's action units, each a signed fraction of the face height.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Measure {
    /// AU1: inner brows up (+).
    pub inner_brow_raise: f32,
    /// AU2: outer brows up (+).
    pub outer_brow_raise: f32,
    /// AU4 (−): the inner brows' gap; negative is drawn together.
    pub brow_gap: f32,
    /// AU5: upper lids up (+), at the middle of the eye.
    pub upper_lid_raise: f32,
    /// AU6/AU7: lower lids up (+).
    pub lower_lid_raise: f32,
    /// AU6: the cheeks (below the outer eye corners) up (+).
    pub cheek_raise: f32,
    /// AU12 (+) / AU15 (−): mouth corners' height.
    pub corner_raise: f32,
    /// AU20 (+) / AU23 (−): mouth corners' spread (the width change, both sides).
    pub mouth_widen: f32,
    /// AU10: upper lip's top midline up (+).
    pub upper_lip_raise: f32,
    /// AU23/24 (−): outer lip height (upper lip top to lower lip bottom, the lip model's
    /// h₁ + h₂) change, with the opening of the jaw and lower lip included.
    pub lip_height: f32,
    /// AU26/27: menton down (+).
    pub jaw_drop: f32,
    /// AU9: the alae up (+).
    pub alar_raise: f32,
    /// AU17: chin boss up (+). Our Mentalis has its cone's apex on the chin (spec §4.3), so it
    /// lifts the lower lip ([`Measure::lower_lip_raise`]) rather than the boss itself.
    pub chin_raise: f32,
    /// AU17/AU24: the lower lip's bottom midline up (+).
    pub lower_lip_raise: f32,
}

impl Probe {
    /// The probe vertices of a head: the skin vertex nearest each landmark.
    pub fn new(mesh: &Mesh, lm: &Landmarks, rig: &Rig) -> Probe {
        let nearest = |p: glam::DVec3| -> usize {
            let p = p.as_vec3();
            (0..mesh.positions.len())
                .filter(|&i| mesh.parts[i] == Part::Skin)
                .min_by(|&a, &b| {
                    (mesh.positions[a] - p)
                        .length_squared()
                        .total_cmp(&(mesh.positions[b] - p).length_squared())
                })
                .unwrap_or(0)
        };
        let at = |name: &str| nearest(lm.get(name));
        let both = |base: &str| [at(&format!("{base}_l")), at(&format!("{base}_r"))];
        // The malar fat pad: a third of the way from the outer eye corner to the mouth corner.
        let cheek = |s: &str| {
            let (e, c) = (lm.sided("eye_outer", s), lm.sided("mouth_corner", s));
            nearest(e + (c - e) * 0.33)
        };
        let brow = (lm.get("brow_mid_l").y + lm.get("brow_mid_r").y) * 0.5;
        Probe {
            brow_inner: both("brow_inner"),
            brow_outer: both("brow_outer"),
            corner: both("mouth_corner"),
            upper_lip: at("upper_lip_top"),
            lower_lip: at("lower_lip_bottom"),
            alar: both("alar"),
            cheek: [cheek("l"), cheek("r")],
            chin: at("chin"),
            menton: at("menton"),
            lids: rig.lid_margins(),
            face_height: (brow - lm.get("menton").y) as f32,
        }
    }

    /// The action units of `out` against `rest` (both deformed by the same rig's mesh order).
    pub fn measure(&self, rig: &Rig, rest: &[Vec3], out: &[Vec3]) -> Measure {
        let h = self.face_height.max(1e-6);
        let dy = |i: usize| (out[i].y - rest[i].y) / h;
        let mean = |ix: [usize; 2], f: &dyn Fn(usize) -> f32| (f(ix[0]) + f(ix[1])) * 0.5;
        let gap = |ix: [usize; 2], p: &[Vec3]| (p[ix[0]].x - p[ix[1]].x).abs();
        let lid = |upper: bool| -> f32 {
            if self.lids.is_empty() {
                return 0.0;
            }
            let s: f32 = self
                .lids
                .iter()
                .map(|&(u, l)| dy(if upper { u } else { l } as usize))
                .sum();
            s / self.lids.len() as f32
        };
        let (r0, r1) = (lipgain::measure(rig, rest), lipgain::measure(rig, out));
        Measure {
            inner_brow_raise: mean(self.brow_inner, &dy),
            outer_brow_raise: mean(self.brow_outer, &dy),
            brow_gap: (gap(self.brow_inner, out) - gap(self.brow_inner, rest)) / h,
            upper_lid_raise: lid(true),
            lower_lid_raise: lid(false),
            cheek_raise: mean(self.cheek, &dy),
            corner_raise: mean(self.corner, &dy),
            mouth_widen: (gap(self.corner, out) - gap(self.corner, rest)) / h,
            upper_lip_raise: dy(self.upper_lip),
            lip_height: ((r1.h1 + r1.h2) - (r0.h1 + r0.h2)) as f32 / h,
            jaw_drop: -dy(self.menton),
            alar_raise: mean(self.alar, &dy),
            chin_raise: dy(self.chin),
            lower_lip_raise: dy(self.lower_lip),
        }
    }
}
