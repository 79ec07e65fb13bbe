//! The studio path (paper §7, spec §7): 43 colour markers found by their chroma, labelled
//! against the rest layout, tracked by mean shift, compensated for head motion with the rigid
//! markers, and turned into muscle weights by Eq. (11) (spec §7.5, in its stacked form).
//!
//! `detect`: chroma, blobs, labelling · `tracker`: mean shift frame to frame · `model`:
//! placement and calibration on a rig, and the solve.

mod detect;
mod model;
mod tracker;

pub use detect::{find_blobs, label, similarity};
pub use model::{Camera, MarkerModel};
pub use tracker::MarkerTracker;

use facerig::muscles::{MuscleId, MuscleWeights};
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

/// The rigid markers (temples, nasion, nose tip).
const RIGID: [usize; 4] = [34, 35, 41, 42];

/// The markers the head's motion is taken from: the rigid ones without the nasion. Spec §7.4
/// fits all four, but on our rigs the frontalis moves the nasion's skin (9 px at the synthetic
/// clip's surprise, where the brow heads move 12.6): fitted to it, the similarity dragged every
/// marker 2–3 px down and the frontalis read 35–50 % low.
const ALIGN: [usize; 3] = [34, 35, 42];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_has_43_markers_and_four_rigid_references() {
        assert_eq!(LAYOUT.len(), 43);
        for m in RIGID {
            assert!(matches!(LAYOUT[m].1, Role::Rigid(_)), "{}", LAYOUT[m].0);
        }
        assert!(ALIGN.iter().all(|m| RIGID.contains(m)));
        assert_eq!(unknowns().len(), 39);
    }
}
