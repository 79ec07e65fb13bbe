//! The reference head for marker analysis (paper §7): where the 43 markers sit on Ada, the
//! calibration of Eq. (11) on her rig, and her marker layout seen from the front, which a
//! performer's first frame is labelled against. Muscle weights are solved on this head and
//! stored in the message; any other head plays them like an expression track.

use crate::cast::{self, Head};
use facerig::{Mesh, Part};
use glam::Vec3;
use std::sync::OnceLock;
use vision::markers::MarkerModel;

/// The reference head, its markers and their frontal layout.
pub struct Reference {
    /// Ada.
    pub head: Head,
    /// Markers placed and calibrated on her rig.
    pub model: MarkerModel,
    /// Rest positions seen from the front (x right, y down), model units.
    pub layout: Vec<(f64, f64)>,
}

/// Marker spacing on the face, in face heights (hairline to menton).
pub const SPACING: f32 = 0.07;
/// Marker radius, in face heights.
pub const RADIUS: f32 = 0.018;

static REFERENCE: OnceLock<Result<Reference, String>> = OnceLock::new();

/// The reference (built once).
pub fn reference() -> anyhow::Result<&'static Reference> {
    REFERENCE
        .get_or_init(|| build().map_err(|e| format!("{e:#}")))
        .as_ref()
        .map_err(|e| anyhow::anyhow!("the marker reference head: {e}"))
}

fn build() -> anyhow::Result<Reference> {
    let head = cast::load("ada")?;
    let model = place(&head);
    let rest = head.rig.rest();
    let layout = model
        .vertices
        .iter()
        .map(|&v| (rest[v as usize].x as f64, -rest[v as usize].y as f64))
        .collect();
    Ok(Reference {
        head,
        model,
        layout,
    })
}

/// Place and calibrate the markers on a head (front-facing skin only).
pub fn place(head: &Head) -> MarkerModel {
    let lm = &head.landmarks;
    let face_h = (lm.get("hairline") - lm.get("menton")).length() as f32;
    let get = |n: &str| lm.get(n).as_vec3();
    let normals = &head.mesh.normals;
    let parts = &head.mesh.parts;
    let facing = |i: usize| {
        if parts[i] == Part::Skin {
            normals[i].z
        } else {
            -1.0
        }
    };
    let model = MarkerModel::place(&head.rig, &get, &facing, SPACING * face_h);
    let patches: Vec<Vec<u32>> = model
        .vertices
        .iter()
        .map(|&v| {
            // What the camera sees of it: the skin that faces it (a patch on the lower lip
            // wraps over the lip's edge, and that part moves unseen).
            patch(head, v)
                .into_iter()
                .filter(|&i| normals[i].z > 0.3)
                .map(|i| i as u32)
                .collect()
        })
        .collect();
    model.with_patches(&head.rig, &patches)
}

/// The skin a marker on vertex `v` covers: every skin vertex within [`RADIUS`] of it.
fn patch(head: &Head, v: u32) -> Vec<usize> {
    let lm = &head.landmarks;
    let face_h = (lm.get("hairline") - lm.get("menton")).length() as f32;
    let r = RADIUS * face_h;
    let mesh = &head.mesh;
    let c = mesh.positions[v as usize];
    (0..mesh.positions.len())
        .filter(|&i| mesh.parts[i] == Part::Skin && (mesh.positions[i] - c).length() < r)
        .collect()
}

/// Paint the markers on a copy of a head's mesh (saturated blue, every skin vertex within
/// [`RADIUS`] of a marker's vertex); returns the mesh and each marker's painted vertices.
pub fn paint(head: &Head, model: &MarkerModel) -> (Mesh, Vec<Vec<usize>>) {
    let mut mesh = head.mesh.clone();
    let painted: Vec<Vec<usize>> = model.vertices.iter().map(|&v| patch(head, v)).collect();
    for &i in painted.iter().flatten() {
        mesh.colors[i] = Vec3::new(0.01, 0.04, 0.75);
    }
    (mesh, painted)
}
