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

use crate::mesh::{Mesh, Part};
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
const COLOR_WEIGHT: f32 = 3.0;
/// Gloss marks lips and eyes.
const GLOSS_WEIGHT: f32 = 0.3;
/// Normals keep the shading (the nose bridge's highlight, the brow ridge).
const NORMAL_WEIGHT: f32 = 0.5;
/// A displacement error is weighed like a position error (both relative to the extent).
const MOTION_WEIGHT: f32 = 1.0;

/// An index buffer with about `target_triangles` triangles over the vertices of `mesh`.
/// `posed` are the mesh's positions in extreme poses (same vertex order). Returns the
/// original indices when the target is not below the mesh's count.
///
/// Each part is simplified on its own (parts move by different rules and never merge). The
/// eyes keep more: iris and pupil are colour detail on few vertices, and people look at the
/// eyes first (at a flat 40 % the pupils were gone); the lids keep a little more for the
/// blink's edge. The skin and the rest share what is left of the budget.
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
    let total = mesh.triangle_count();
    if target_triangles >= total || n == 0 {
        return Ok(mesh.indices.clone());
    }
    let share = target_triangles as f32 / total as f32;
    // Triangles by part (of their first vertex; parts are not mixed within a triangle).
    let mut groups: Vec<(Part, Vec<u32>)> = Vec::new();
    for t in mesh.indices.chunks_exact(3) {
        let part = mesh.parts.get(t[0] as usize).copied().unwrap_or(Part::Skin);
        match groups.iter_mut().find(|(p, _)| *p == part) {
            Some((_, ix)) => ix.extend_from_slice(t),
            None => groups.push((part, t.to_vec())),
        }
    }
    let boosted = |p: Part| match p {
        Part::EyeL | Part::EyeR => Some((share * EYE_BOOST).min(1.0)),
        Part::LidUpperL | Part::LidUpperR | Part::LidLowerL | Part::LidLowerR => {
            Some((share * LID_BOOST).min(1.0))
        }
        Part::TeethUpper | Part::TeethLower | Part::Tongue | Part::Mouth => {
            Some((share * MOUTH_BOOST).min(1.0))
        }
        _ => None,
    };
    let fixed: usize = groups
        .iter()
        .filter_map(|(p, ix)| boosted(*p).map(|s| (ix.len() as f32 / 3.0 * s) as usize))
        .sum();
    let rest: usize = groups
        .iter()
        .filter(|(p, _)| boosted(*p).is_none())
        .map(|(_, ix)| ix.len() / 3)
        .sum();
    let rest_share = (target_triangles.saturating_sub(fixed) as f32 / rest.max(1) as f32).min(1.0);
    let attrs = Attributes::new(mesh, posed);
    let mut out = Vec::with_capacity(target_triangles * 3 + 3);
    for (part, ix) in &groups {
        let s = boosted(*part).unwrap_or(rest_share);
        let want = ((ix.len() / 3) as f32 * s).round() as usize;
        if want * 3 >= ix.len() {
            out.extend_from_slice(ix);
        } else {
            out.extend(attrs.simplify(ix, want.max(1)));
        }
    }
    Ok(out)
}

/// How much more of the eyes than of the whole is kept.
const EYE_BOOST: f32 = 2.5;
/// How much more of the lids.
const LID_BOOST: f32 = 1.5;
/// How much more of the mouth's inside: its shading falls off with depth
/// (`MouthFrame::shade_cavity`), which a coarse tongue draws as blotches in an open mouth.
const MOUTH_BOOST: f32 = 2.0;

/// Positions and weighted attributes in meshoptimizer's layout.
struct Attributes {
    flat: Vec<f32>,
    attrs: Vec<f32>,
    weights: Vec<f32>,
    locks: Vec<bool>,
}

impl Attributes {
    fn new(mesh: &Mesh, posed: &[Vec<Vec3>]) -> Self {
        let n = mesh.positions.len();
        let flat = mesh
            .positions
            .iter()
            .flat_map(|p| [p.x, p.y, p.z])
            .collect();
        // Attributes are not rescaled by the simplifier; positions are (to the extent).
        let (lo, hi) = mesh.bounds();
        let extent = (hi - lo).max_element().max(1e-9);
        let per = 7 + 3 * posed.len();
        let mut attrs = Vec::with_capacity(n * per);
        for i in 0..n {
            let (c, nn) = (mesh.colors[i], mesh.normals[i]);
            attrs.extend([c.x, c.y, c.z, mesh.gloss[i], nn.x, nn.y, nn.z]);
            for p in posed {
                let d = (p[i] - mesh.positions[i]) / extent;
                attrs.extend([d.x, d.y, d.z]);
            }
        }
        let (cw, gw, nw) = (COLOR_WEIGHT, GLOSS_WEIGHT, NORMAL_WEIGHT);
        let mut weights = vec![cw, cw, cw, gw, nw, nw, nw];
        weights.extend(std::iter::repeat_n(MOTION_WEIGHT, 3 * posed.len()));
        Self {
            flat,
            attrs,
            weights,
            locks: vec![false; n],
        }
    }

    fn simplify(&self, indices: &[u32], target_triangles: usize) -> Vec<u32> {
        let Ok(adapter) = VertexDataAdapter::new(meshopt::typed_to_bytes(&self.flat), 12, 0) else {
            return indices.to_vec();
        };
        meshopt::simplify_with_attributes_and_locks(
            indices,
            &adapter,
            &self.attrs,
            &self.weights,
            self.weights.len() * 4,
            &self.locks,
            target_triangles * 3,
            // No error cap: the budget decides (the caller picks it from the picture size).
            1.0,
            // One part of a larger buffer at a time.
            SimplifyOptions::Sparse,
            None,
        )
    }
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
