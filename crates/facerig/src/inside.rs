//! A mouth's inside for heads that come without one (issue 12: scans and uploads like Lee).
//!
//! A scanned head's lips usually meet as two surfaces that roll a little way inward and end:
//! behind them is the head's culled inside. Held shut (the rig used to open such a mouth a
//! quarter of the way), its vowels only stretched the lips' inner faces into a skin-coloured
//! curtain. This adds what the generated heads have (`characters`): a cavity in the
//! mouth's dark red, a tongue on its floor and a row of teeth above and below, placed in the
//! mouth frame behind the deepest point of the lips' inner faces, so that nothing of them
//! passes through the lips. The rig then opens the mouth as far as any other's.
//!
//! Not in the spec (§8 assumes a head with a mouth interior).

use crate::characters::{ellipsoid, teeth};
use crate::landmarks::Landmarks;
use crate::lipmap::MouthFrame;
use crate::mesh::{Mesh, Part};
use glam::Vec3;

/// The generated heads' mouth half-width, the unit their mouth parts are made in.
const GEN_W0: f32 = 2.25;

/// Whether `mesh` has something behind its lips: a cavity, or teeth above and below.
pub fn has_mouth_inside(mesh: &Mesh) -> bool {
    mesh.parts.contains(&Part::Mouth)
        || (mesh.parts.contains(&Part::TeethUpper) && mesh.parts.contains(&Part::TeethLower))
}

/// How far behind the deepest point of the lips' inner faces the teeth's front stands, and
/// the cavity's front, in mouth half-widths w₀.
const TEETH_CLEAR: f64 = 0.08;
const CAVITY_CLEAR: f64 = 0.12;

/// Linear RGB of the cavity and the tongue (the generated heads' colours, in sRGB 0.28, 0.06,
/// 0.07 and 0.75, 0.33, 0.35).
const CAVITY: Vec3 = Vec3::new(0.0648, 0.0052, 0.0060);
const TONGUE: Vec3 = Vec3::new(0.5225, 0.0887, 0.1000);

/// Add a cavity, a tongue and teeth behind the lips of a head that has none
/// ([`has_mouth_inside`]); returns whether it did. Normals of the new parts are computed;
/// the rest of the mesh is left as it is.
pub fn add_mouth_inside(mesh: &mut Mesh, lm: &Landmarks) -> bool {
    if has_mouth_inside(mesh) || mesh.positions.is_empty() {
        return false;
    }
    let fr = MouthFrame::from_landmarks(lm);
    let w0 = fr.w0;
    // Depth behind the corners (+ is into the head) of the lips' inner faces: the skin round
    // the slit between the corners, from the upper gum's height to the lower's.
    let deepest = |x_max: f64, y0: f64, y1: f64| {
        mesh.positions
            .iter()
            .zip(&mesh.parts)
            .filter(|(_, p)| **p == Part::Skin)
            .filter_map(|(p, _)| {
                let (x, y, z) = fr.to_frame(p.as_dvec3());
                (x.abs() < x_max * w0 && (y0 * w0..y1 * w0).contains(&y)).then_some(-z / w0)
            })
            .filter(|d| *d < 1.5)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let lining = deepest(0.9, -0.7, 0.6);
    if !lining.is_finite() {
        return false;
    }
    // The lips' front at the midline, for the teeth's arch.
    let front = mesh
        .positions
        .iter()
        .zip(&mesh.parts)
        .filter(|(_, p)| **p == Part::Skin)
        .filter_map(|(p, _)| {
            let (x, y, z) = fr.to_frame(p.as_dvec3());
            (x.abs() < 0.1 * w0 && y.abs() < 0.4 * w0).then_some(-z / w0)
        })
        .fold(f64::INFINITY, f64::min)
        .min(lining);
    // Built in the mouth frame (x to the subject's left, y up, z toward the viewer) in the
    // generated heads' units (their mouth is [`GEN_W0`] across half), scaled to this one's.
    let k = w0 / f64::from(GEN_W0);
    let to_model = |q: Vec3| -> Vec3 {
        let q = q.as_dvec3() * k;
        (fr.origin + fr.x * q.x + fr.y * q.y + fr.z * q.z).as_vec3()
    };
    let g = |d_w0: f64| (d_w0 * f64::from(GEN_W0)) as f32;
    let mut inside = Mesh::default();
    // The cavity (seen from within), as the generated heads' (2.5 x 1.9 x 2.4 round, 0.7
    // below the slit), its front just behind the lips' inner faces.
    let radii = Vec3::new(2.5, 1.9, 2.4);
    let c_front = g(lining + CAVITY_CLEAR);
    inside.append(&ellipsoid(
        Vec3::new(0.0, -0.7, -(c_front + radii.z)),
        radii,
        14,
        24,
        CAVITY,
        0.05,
        Part::Mouth,
        true,
    ));
    // The tongue on its floor.
    inside.append(&ellipsoid(
        Vec3::new(0.0, -1.1, -(c_front + 1.7)),
        Vec3::new(1.45, 0.55, 1.6),
        10,
        16,
        TONGUE,
        0.3,
        Part::Tongue,
        false,
    ));
    // Teeth: the generated heads' rows, their front clear of the lips' inner faces where
    // they stand.
    let t_front = g(deepest(0.6, -0.5, 0.25).max(front) + TEETH_CLEAR);
    let centre = Vec3::new(0.0, 0.0, -(t_front + 2.0));
    inside.append(&teeth(centre, 2.0, 0.35, -0.32, Part::TeethUpper));
    inside.append(&teeth(
        centre + Vec3::new(0.0, 0.0, -0.12),
        1.85,
        -0.4,
        -1.0,
        Part::TeethLower,
    ));
    for p in &mut inside.positions {
        *p = to_model(*p);
    }
    inside.recompute_normals();
    mesh.append(&inside);
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::Surface;

    /// Ada, the generated head, with her mouth's inside taken out: a head as a scan comes.
    fn hollow_ada() -> (Mesh, Landmarks) {
        let c = crate::characters::generate(&crate::characters::find("ada").expect("ada"));
        let mut m = c.mesh;
        let gone = |p: Part| {
            matches!(
                p,
                Part::Mouth | Part::TeethUpper | Part::TeethLower | Part::Tongue
            )
        };
        let idx: Vec<u32> = m
            .indices
            .chunks_exact(3)
            .filter(|t| !t.iter().any(|&i| gone(m.parts[i as usize])))
            .flatten()
            .copied()
            .collect();
        m.indices = idx;
        for p in &mut m.parts {
            if gone(*p) {
                *p = Part::Accessory;
            }
        }
        (m, c.landmarks)
    }

    #[test]
    fn a_head_with_a_mouth_inside_is_left_as_it_is() {
        let c = crate::characters::generate(&crate::characters::find("ada").expect("ada"));
        let mut m = c.mesh.clone();
        assert!(has_mouth_inside(&m));
        assert!(!add_mouth_inside(&mut m, &c.landmarks));
        assert_eq!(m.positions, c.mesh.positions);
        assert_eq!(m.indices, c.mesh.indices);
    }

    #[test]
    fn a_hollow_head_gets_a_cavity_tongue_and_teeth_behind_its_skin() {
        let (mut m, lm) = hollow_ada();
        assert!(!has_mouth_inside(&m));
        let before = m.positions.len();
        assert!(add_mouth_inside(&mut m, &lm));
        assert!(m.validate().is_ok());
        for part in [
            Part::Mouth,
            Part::Tongue,
            Part::TeethUpper,
            Part::TeethLower,
        ] {
            assert!(m.parts[before..].contains(&part), "{part:?} missing");
        }
        // Nothing added stands in front of the face: wherever a ray from the front meets the
        // skin's outside first, every added vertex on it is behind that point.
        let skin = Surface::new(&m.positions, &m.indices, |i| m.parts[i] == Part::Skin);
        let mut covered = 0;
        for p in &m.positions[before..] {
            let p = p.as_dvec3();
            if let Some((hit, n)) = skin.project_z(p.x, p.y) {
                if n.z > 0.0 {
                    covered += 1;
                    assert!(
                        hit.z >= p.z,
                        "an added vertex at {p:?} is in front of the skin ({:.3})",
                        hit.z
                    );
                }
            }
        }
        assert!(covered > 0);
    }
}
