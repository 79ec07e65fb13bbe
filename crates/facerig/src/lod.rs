//! Levels of detail: fewer triangles over the same vertices, for small pictures.
//!
//! A 640x480 frame of a 38k-triangle head gives each visible triangle ~3.5 pixels, and a
//! 320x240 one about one: the rasterizer then spends its time on triangle edges, not pixels.
//! A level keeps a subset of the original vertices (meshoptimizer's quadric simplifier only
//! collapses edges onto existing vertices), so the rig still deforms the full vertex array
//! and a level is just another index buffer into it. Normals stay those of the full mesh.
//!
//! Not in the spec (§8 renders the full mesh); what is kept is judged on the posed face:
//! the error of a collapse is measured in the rest pose *and* in the extreme poses given
//! (vertex displacements as attributes), so vertices that move differently (lip edges,
//! lids, the jaw line) are not merged even where the rest shape is flat.

use crate::mesh::Mesh;
use glam::Vec3;
use meshopt::{SimplifyOptions, VertexDataAdapter};

/// A level could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LodError {
    /// A posed copy has a different vertex count from the mesh.
    #[error("posed copy {0} has {1} vertices, the mesh {2}")]
    PoseLength(usize, usize, usize),
    /// More posed copies than the simplifier takes attributes for.
    #[error("{0} posed copies given, at most {MAX_POSES}")]
    TooManyPoses(usize),
}

/// Posed copies that fit in meshoptimizer's 32 attributes beside colour, gloss and part.
pub const MAX_POSES: usize = 8;

/// Weight of a colour difference of 1 (linear RGB) against a position error of the whole
/// mesh extent; colour borders (lips, brows, iris) stay where they are.
const COLOR_WEIGHT: f32 = 0.6;
/// Gloss marks lips and eyes.
const GLOSS_WEIGHT: f32 = 0.3;
/// Parts never merge (they move by different rules).
const PART_WEIGHT: f32 = 4.0;
/// A displacement error is weighed like a position error (both relative to the extent).
const MOTION_WEIGHT: f32 = 1.0;

/// An index buffer with about `target_triangles` triangles over the vertices of `mesh`.
/// `posed` are the mesh's positions in extreme poses (same vertex order). Returns the
/// original indices when the target is not below the mesh's count.
pub fn simplify(
    mesh: &Mesh,
    posed: &[Vec<Vec3>],
    target_triangles: usize,
) -> Result<Vec<u32>, LodError> {
    let n = mesh.positions.len();
    if posed.len() > MAX_POSES {
        return Err(LodError::TooManyPoses(posed.len()));
    }
    if let Some((k, p)) = posed.iter().enumerate().find(|(_, p)| p.len() != n) {
        return Err(LodError::PoseLength(k, p.len(), n));
    }
    if target_triangles >= mesh.triangle_count() || n == 0 {
        return Ok(mesh.indices.clone());
    }
    let flat: Vec<f32> = mesh
        .positions
        .iter()
        .flat_map(|p| [p.x, p.y, p.z])
        .collect();
    let Ok(adapter) = VertexDataAdapter::new(meshopt::typed_to_bytes(&flat), 12, 0) else {
        return Ok(mesh.indices.clone());
    };
    // Attributes are not rescaled by the simplifier; positions are (to the mesh extent).
    let (lo, hi) = mesh.bounds();
    let extent = (hi - lo).max_element().max(1e-9);
    let per = 5 + 3 * posed.len();
    let mut attrs = Vec::with_capacity(n * per);
    for i in 0..n {
        let c = mesh.colors[i];
        attrs.extend([c.x, c.y, c.z, mesh.gloss[i], mesh.parts[i] as u8 as f32]);
        for p in posed {
            let d = (p[i] - mesh.positions[i]) / extent;
            attrs.extend([d.x, d.y, d.z]);
        }
    }
    let mut weights = vec![
        COLOR_WEIGHT,
        COLOR_WEIGHT,
        COLOR_WEIGHT,
        GLOSS_WEIGHT,
        PART_WEIGHT,
    ];
    weights.extend(std::iter::repeat_n(MOTION_WEIGHT, 3 * posed.len()));
    let locks = vec![false; n];
    let out = meshopt::simplify_with_attributes_and_locks(
        &mesh.indices,
        &adapter,
        &attrs,
        &weights,
        per * 4,
        &locks,
        target_triangles * 3,
        // No error cap: the budget decides (the caller picks it from the picture size).
        1.0,
        SimplifyOptions::None,
        None,
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::characters;

    fn ada() -> Mesh {
        let spec = characters::find("ada").expect("ada is in the cast");
        characters::generate(&spec).mesh
    }

    #[test]
    fn a_level_keeps_about_the_asked_share_over_the_same_vertices() {
        let mesh = ada();
        let target = mesh.triangle_count() * 2 / 5;
        let lod = simplify(&mesh, &[], target).expect("simplifies");
        let got = lod.len() / 3;
        assert_eq!(lod.len() % 3, 0);
        assert!(got <= target + target / 20, "{got} triangles for {target}");
        assert!(got >= target / 2, "{got} triangles for {target}: too few");
        assert!(lod.iter().all(|&i| (i as usize) < mesh.positions.len()));
        // Parts move by different rules (lids, eyes, teeth): no triangle may join two.
        for t in lod.chunks_exact(3) {
            let p = mesh.parts[t[0] as usize];
            assert!(t.iter().all(|&i| mesh.parts[i as usize] == p), "{t:?}");
        }
    }

    #[test]
    fn asking_for_more_than_the_mesh_has_returns_it_unchanged() {
        let mesh = ada();
        let lod = simplify(&mesh, &[], mesh.triangle_count()).expect("simplifies");
        assert_eq!(lod, mesh.indices);
    }

    #[test]
    fn posed_copies_must_match_the_mesh() {
        let mesh = ada();
        let short = vec![Vec3::ZERO; 3];
        assert_eq!(
            simplify(&mesh, &[short], 100),
            Err(LodError::PoseLength(0, 3, mesh.positions.len()))
        );
        let many = vec![mesh.positions.clone(); MAX_POSES + 1];
        assert_eq!(
            simplify(&mesh, &many, 100),
            Err(LodError::TooManyPoses(MAX_POSES + 1))
        );
    }
}
