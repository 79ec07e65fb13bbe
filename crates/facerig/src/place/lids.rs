//! The eyes and their lids: separate lid parts, or lids of skin found round the eyeball.

use crate::curve::smoothstep;
use crate::mesh::{Mesh, Part};
use crate::rig::EyeRig;
use glam::Vec3;

pub(super) fn eye_setup(mesh: &Mesh) -> Vec<EyeRig> {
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
            open_upper: crate::rig::LID_CLOSE_DEG.to_radians(),
        }));
    }
    out
}

/// The lower lid of skin: its margin lies within this many eye radii of the centre.
const LOWER_LID_REACH: f32 = 1.25;

/// Its weight falls to 0 this far below the margin (rad of elevation; about 1 cm on an adult,
/// where the lid meets the cheek).
const LOWER_LID_SPAN: f64 = 0.7;

/// How far past the lower margin a shut upper lid of skin turns (rad).
const LID_TUCK: f32 = 0.12;

/// The share of the opening the lower lid of skin closes in a blink; AU7 (`lower_lid` 1)
/// raises it as far. A quarter left the faceunits' cheekSquint and eyeSquint ahead on the
/// lower lid on three heads.
const LOWER_SHARE: f32 = 1.0 / 3.0;

/// An upper lid of skin opens by this share of the opening at blink = −1 (AU5 at −0.4).
const LID_OPEN: f32 = 1.35;

/// Lids of skin, from the file's lid weights ([`Mesh::lid_hint`]) for the upper lid and from
/// the eye's opening for the lower: the upper lid swings down about the eye's centre to meet
/// the lower (which rises a third of the way), each vertex by its weight (1 at the margin,
/// fading to the crease and the cheek), so nothing tears. The closing angles come from where
/// the two margins sit. `None` without upper weights near this eye.
///
/// Why the lower lid is not the file's: MakeHuman's eyeBlink, which the importer reads the
/// weights from, barely moves the visible lower lid (under 5 % of the upper margin's travel,
/// so it was left still) and moves the socket's lining behind the eye most. Taken from the
/// file, the "lower lid" was that lining: AU6 and AU7 moved nothing a viewer sees, and its
/// margin at −2.1 rad of elevation made the upper lid's closing turn 1.8 rad instead of 0.5.
fn skin_lids(mesh: &Mesh, c: Vec3, r: f32, radius: f32, eye: Vec<u32>) -> Option<EyeRig> {
    if mesh.lid_hint.len() != mesh.positions.len() {
        return None;
    }
    let near = |i: usize| (mesh.positions[i] - c).length() < 3.0 * r;
    let upper_lid: Vec<(u32, f32)> = mesh
        .lid_hint
        .iter()
        .enumerate()
        .filter(|&(i, &h)| h > 0.0 && near(i))
        .map(|(i, &h)| (i as u32, h))
        .collect();
    // Elevation about the x axis through the centre: 0 straight ahead, up positive.
    let elev = |q: Vec3| q.y.atan2(q.z);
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
            .map(|&i| elev(mesh.positions[i as usize] - c))
            .collect();
        (!mid.is_empty()).then(|| mid.iter().sum::<f32>() / mid.len() as f32)
    };
    let up_a = margin(&upper_lid)?;
    // Below the centre, in front of the eyeball, not of the upper lid: the lower lid's skin
    // and its lashes (which poked through the cheek when only the skin moved).
    let below: Vec<(u32, Vec3)> = (0..mesh.positions.len())
        .filter(|&i| {
            matches!(mesh.parts[i], Part::Skin | Part::Accessory) && mesh.lid_hint[i] <= 0.0
        })
        .map(|i| (i as u32, mesh.positions[i] - c))
        .filter(|(_, q)| q.z > 0.0 && q.y < 0.0)
        .collect();
    // The margin: the highest of that skin near the eye's vertical, within the lid's thickness
    // of the eyeball (the opening's bottom edge).
    let lo_a = below
        .iter()
        .filter(|(i, q)| {
            mesh.parts[*i as usize] == Part::Skin
                && q.x.abs() < 0.35 * r
                && q.length() < LOWER_LID_REACH * r
        })
        .map(|(_, q)| elev(*q))
        .fold(f32::NEG_INFINITY, f32::max);
    let lo_a = if lo_a.is_finite() && lo_a < up_a {
        lo_a
    } else {
        up_a - 0.6
    };
    // Weights: 1 at the margin, fading down the lid to the cheek, out from the eyeball and
    // toward the corners (where the lids join and barely move).
    let reach = f64::from(LOWER_LID_REACH);
    let lower_lid: Vec<(u32, f32)> = below
        .iter()
        .filter_map(|&(i, q)| {
            let (d, x) = (f64::from(q.length() / r), f64::from(q.x.abs() / r));
            let down = f64::from((lo_a - elev(q)).max(0.0));
            let w = (1.0 - smoothstep(0.05, LOWER_LID_SPAN, down))
                * (1.0 - smoothstep(reach - 0.1, reach + 0.35, d))
                * (1.0 - smoothstep(0.5, 1.15, x));
            (w > 1e-3).then_some((i, w as f32))
        })
        .collect();
    let gap = up_a - lo_a;
    Some(EyeRig {
        centre: c,
        radius,
        eye,
        upper_lid,
        lower_lid,
        // A little past the meeting line: it tucks behind the lower lid, and the corners'
        // sclera, where the margins part, is covered too.
        close_upper: (1.0 - LOWER_SHARE) * gap + LID_TUCK,
        close_lower: LOWER_SHARE * gap,
        // A turn about the eye's centre undersells a lid that opens: the real one folds up
        // into its crease. At the closing turn AU5 reached 60-80 % of the faceunits' eyeWide.
        open_upper: LID_OPEN * gap,
    })
}
