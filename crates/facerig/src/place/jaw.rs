//! The jaw's pivot and weights, and the tongue's drop (§4.3's jaw, outside the 22 muscles).

use super::lerp;
use crate::curve::smoothstep;
use crate::landmarks::Landmarks;
use crate::lipmap::MouthFrame;
use crate::mesh::{LipTag, Mesh, Part};
use glam::{DVec3, Vec3};

/// How far the tongue sinks as the jaw opens, beyond turning with it, as a share of the
/// lower incisors' drop.
const TONGUE_DROP: f32 = 0.5;

/// Jaw pivot (temporomandibular axis) and per-vertex jaw weights. `tags` are the rig's lip
/// tags, `sides` the lips as the slit's walk finds them.
pub(super) fn jaw_setup(
    mesh: &Mesh,
    lm: &Landmarks,
    mouth: &MouthFrame,
    tags: &[LipTag],
    sides: &[LipTag],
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
    let scan = crate::inside::is_scan(mesh);
    for (i, p) in mesh.positions.iter().enumerate() {
        let wgt = match mesh.parts[i] {
            Part::TeethLower | Part::Tongue => 1.0,
            // The cavity's floor goes down with the jaw: left still, a wide-open mouth (fear,
            // surprise) showed the backdrop past its lower corners on the generated heads.
            Part::Mouth => {
                let (_, y, _) = mouth.to_frame(p.as_dvec3());
                smoothstep(0.3 * w0, -0.6 * w0, y)
            }
            // The file says how much of the jaw's turn each vertex takes (the MakeHuman cast:
            // from its jawOpen faceunit, which keeps the inside of the upper lip still).
            Part::Skin if hinted => {
                let hint = f64::from(mesh.jaw_hint[i].clamp(0.0, 1.0));
                if sides.get(i) == Some(&LipTag::Upper) {
                    // The upper lip (by the slit: the frame's y = 0 cuts through the cast's
                    // upper lip, whose edge hangs below it) keeps its arch. The faceunit
                    // lowers it in proportion from the middle out, a straight roof from the
                    // philtrum to each dropped corner, and with the corners drawn in for o
                    // and u the mouth came to a peak (Lin's "oh"). Within 0.4·w₀ of the
                    // middle it stays up, and the drop gathers toward the corners (0.2–0.85·w₀
                    // still left Lin's "oh" a tall wedge).
                    let (x, _, _) = mouth.to_frame(p.as_dvec3());
                    hint * smoothstep(0.4 * w0, 1.0 * w0, x.abs())
                } else {
                    hint
                }
            }
            Part::Skin => {
                let q = p.as_dvec3();
                let (x, y, _) = mouth.to_frame(q);
                // In front of the ear, fading toward it.
                let front = smoothstep(pivot.z - 0.1 * w0, pivot.z + 1.2 * w0, q.z);
                // Down the neck the skin stays with the body.
                let neck = smoothstep(menton.y - 1.2 * w0, menton.y - 0.2 * w0, q.y);
                let by_height = smoothstep(0.5 * w0, -1.3 * w0, y) * front * neck;
                let lip = match tags[i] {
                    LipTag::Upper => Some(0.0),
                    LipTag::Lower => Some(front * neck),
                    LipTag::None => None,
                };
                match lip {
                    None => by_height,
                    // The generator's lips part along their whole width (its corners have
                    // pockets behind them), and so do lips that have nothing behind them.
                    Some(l) if !scan => l,
                    // A scan's lips part fully in the middle and, toward the corners, go over
                    // to the skin's share by height, which is one surface across the slit's
                    // ends: split to the corners and past them, Lee's cheeks tore from each
                    // corner down to the jaw.
                    Some(l) => {
                        let c = smoothstep(1.0 * w0, 0.55 * w0, x.abs());
                        by_height + (l - by_height) * c
                    }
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

/// The tongue sinks as the jaw opens: MakeHuman's fills the mouth up to the palate, and a
/// tongue that only turned with the teeth kept its back, which turns least, in the opening
/// ("aa" showed a red ball between the lips). Its vertices and their drop per radian. A tongue
/// whose top is below the lower teeth's edge at rest (the generated heads') already clears
/// the opening and stays: dropped, it came out through the chin in surprise.
pub(super) fn tongue_setup(mesh: &Mesh, pivot: Vec3) -> (Vec<u32>, Vec3) {
    let tongue: Vec<u32> = (0..mesh.parts.len() as u32)
        .filter(|&i| mesh.parts[i as usize] == Part::Tongue)
        .collect();
    let top = |part: Part| {
        mesh.positions
            .iter()
            .zip(&mesh.parts)
            .filter(|(_, p)| **p == part)
            .map(|(q, _)| q.y)
            .fold(f32::NEG_INFINITY, f32::max)
    };
    let incisor = mesh
        .positions
        .iter()
        .zip(&mesh.parts)
        .filter(|(_, p)| **p == Part::TeethLower)
        .map(|(q, _)| *q)
        .max_by(|a, b| a.z.total_cmp(&b.z));
    match incisor {
        Some(q) if !tongue.is_empty() && top(Part::Tongue) > top(Part::TeethLower) => {
            (tongue, Vec3::NEG_Y * (TONGUE_DROP * (q - pivot).length()))
        }
        _ => (Vec::new(), Vec3::ZERO),
    }
}
