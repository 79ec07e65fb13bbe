//! A mouth's inside for heads that come without one (issue 12: scans and uploads like Lee).
//!
//! A scanned head's lips usually meet as two surfaces that roll a little way inward and end:
//! behind them is the head's culled inside. Held shut (the rig opens a mouth with nothing
//! behind its lips a sixth of the way), its vowels only stretched the lips' inner faces into
//! a skin-coloured curtain. This adds what the generated heads have (`characters`): a cavity
//! in the mouth's dark red, a tongue on its floor and a row of teeth above and below, placed
//! in the mouth frame behind the deepest point of the lips' inner faces, so that nothing of
//! them passes through the lips. The rig then opens the mouth as far as any other's.
//!
//! Lips sculpted as one surface (the statue, `nemetona.glb`) are parted first, between the
//! corners, where the lips' heights say they meet (`part_lips`).
//!
//! Not in the spec (§8 assumes a head with a mouth interior).

use crate::characters::{corner_pocket, ellipsoid, mouth_cavity, teeth_rows, CAVITY_RADII};
use crate::landmarks::Landmarks;
use crate::lipmap::MouthFrame;
use crate::mesh::{Mesh, Part, SurfaceGraph};
use glam::Vec3;

/// The generated heads' mouth half-width, the unit their mouth parts are made in.
const GEN_W0: f32 = 2.25;

/// Whether `mesh` has something behind its lips: a cavity, or teeth above and below.
pub fn has_mouth_inside(mesh: &Mesh) -> bool {
    mesh.parts.contains(&Part::Mouth)
        || (mesh.parts.contains(&Part::TeethUpper) && mesh.parts.contains(&Part::TeethLower))
}

/// A head from a file, without the cast's jaw hint or the generator's lip hint, whose mouth
/// has an inside: a scan or an upload whose lips part ([`add_mouth_inside`] gives one to those
/// that come without). The rig walks its lips by the surface.
pub(crate) fn is_scan(mesh: &Mesh) -> bool {
    mesh.jaw_hint.is_empty() && mesh.lip_hint.is_empty() && has_mouth_inside(mesh)
}

/// How far behind the deepest point of the lips' inner faces the teeth's front stands, and
/// the cavity's front, in mouth half-widths w₀.
const TEETH_CLEAR: f64 = 0.08;
const CAVITY_CLEAR: f64 = 0.12;

/// Linear RGB of the cavity and the tongue, close to the generated heads' (sRGB 0.28, 0.06,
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
    // Lips sculpted as one surface must be parted first, or the jaw only stretches them.
    if fused(mesh, lm, &fr) {
        // Parted, the lips must be apart between the corners; where they still join (a way
        // round that the parting missed) the head is left as it came.
        let mut parted = mesh.clone();
        if !part_lips(&mut parted, lm, &fr) || fused(&parted, lm, &fr) {
            return false;
        }
        *mesh = parted;
    }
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
    // The cavity, as the generated heads', its front just behind the lips' inner faces, and a
    // pocket behind each corner (a spread or torn corner showed the backdrop past the
    // cavity: the statue's).
    let c_front = g(lining + CAVITY_CLEAR);
    inside.append(&mouth_cavity(
        Vec3::new(0.0, -0.7, -(c_front + CAVITY_RADII.z)),
        CAVITY,
    ));
    for side in [-1.0f32, 1.0] {
        inside.append(&corner_pocket(Vec3::new(
            side * 0.95 * GEN_W0,
            -0.35,
            -(c_front.max(0.0) + 0.85),
        )));
    }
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
    inside.append(&teeth_rows(Vec3::new(0.0, 0.0, -(t_front + 2.0)), 0.0));
    for p in &mut inside.positions {
        *p = to_model(*p);
    }
    inside.recompute_normals();
    mesh.append(&inside);
    true
}

/// Skin vertices round the lips (within `x_max`·w₀ across, from `reach`·w₀ below the lower
/// lip's bottom to as far above the upper lip's top, and in front of (1.2 + `reach`)·w₀
/// behind the corners) over welded vertices ([`Mesh::weld_map`]).
fn lips_graph(mesh: &Mesh, fr: &MouthFrame, x_max: f64, reach: f64) -> SurfaceGraph {
    let w0 = fr.w0;
    SurfaceGraph::new(mesh, mesh.weld_map(), |i| {
        let (x, y, z) = fr.to_frame(mesh.positions[i].as_dvec3());
        mesh.parts[i] == Part::Skin
            && x.abs() < x_max * w0
            && (-(fr.h1 + reach * w0)..fr.h2 + reach * w0).contains(&y)
            && -z < (1.2 + reach) * w0
    })
}

/// Distances over `g` from the vertex nearest `p` (∞ everywhere if it has none).
fn from_nearest(g: &SurfaceGraph, mesh: &Mesh, p: glam::DVec3) -> Vec<f64> {
    g.nearest(mesh, p).map_or_else(
        || vec![f64::INFINITY; mesh.positions.len()],
        |seed| g.distances(mesh, seed),
    )
}

/// Whether the lips are one surface between the corners: the skin runs from the upper lip's
/// top to the lower lip's bottom without going round a corner. (A scan like Lee's has the
/// lips' inner faces end apart: a slit.)
fn fused(mesh: &Mesh, lm: &Landmarks, fr: &MouthFrame) -> bool {
    // Short of the corners by 0.4·w₀: on a coarse mesh, a triangle there reaches past them.
    let g = lips_graph(mesh, fr, 0.6, 0.3);
    let (Some(up), Some(low)) = (
        g.nearest(mesh, lm.get("upper_lip_top")),
        g.nearest(mesh, lm.get("lower_lip_bottom")),
    ) else {
        return false;
    };
    g.distances(mesh, up)[low].is_finite()
}

/// How far out from the middle fused lips are parted, in w₀.
const PARTED_TO: f64 = 0.8;
/// Passes of the majority filter that straightens the parting.
const SMOOTHING_PASSES: usize = 3;

/// Part lips that are one surface. Between the corners, each vertex round the lips goes with
/// the lip whose edge (the upper lip's top, the lower lip's bottom) is nearer over the
/// surface, in units of that lip's height, so that the parting falls where the lips' heights
/// say they meet; every triangle goes with most of its vertices, and a vertex that triangles
/// of both lips use is doubled for the lower lip's. Vertices that the skin beyond (past the
/// corners) also uses are not, nor those past [`PARTED_TO`]: the corners stay joined. Returns
/// whether the lips were parted.
fn part_lips(mesh: &mut Mesh, lm: &Landmarks, fr: &MouthFrame) -> bool {
    let w0 = fr.w0;
    // Wide above, below and behind the lips, so that only the skin past the corners is
    // beyond.
    let g = lips_graph(mesh, fr, 1.1, 2.0);
    let up = from_nearest(&g, mesh, lm.get("upper_lip_top"));
    let low = from_nearest(&g, mesh, lm.get("lower_lip_bottom"));
    let (h_up, h_low) = (fr.h2.max(0.05 * w0), fr.h1.max(0.05 * w0));
    let w = |v: u32| g.weld[v as usize] as usize;
    let lower_vertex = |c: usize| low[c] / h_low < up[c] / h_up;
    // Each triangle: inside the lips' region (all its vertices reached), and which lip.
    let tris = mesh.indices.len() / 3;
    let mut lower_tri = vec![None; tris];
    for (t, lt) in lower_tri.iter_mut().enumerate() {
        let c = [0, 1, 2].map(|k| w(mesh.indices[3 * t + k]));
        if c.iter()
            .all(|&c| g.near[c] && (up[c].is_finite() || low[c].is_finite()))
        {
            *lt = Some(c.iter().filter(|&&c| lower_vertex(c)).count() >= 2);
        }
    }
    // A parting along triangle edges is a saw where the triangles are coarse (the statue's
    // left corner: its teeth stretched into spikes as the mouth opened, with the backdrop
    // between them): a triangle whose neighbours across two or three of its edges went with
    // the other lip goes too.
    {
        let mut by_edge: std::collections::HashMap<(usize, usize), Vec<usize>> = Default::default();
        for (t, lt) in lower_tri.iter().enumerate() {
            if lt.is_none() {
                continue;
            }
            let c = [0, 1, 2].map(|k| w(mesh.indices[3 * t + k]));
            for k in 0..3 {
                let (a, b) = (c[k], c[(k + 1) % 3]);
                by_edge.entry((a.min(b), a.max(b))).or_default().push(t);
            }
        }
        for _ in 0..SMOOTHING_PASSES {
            let mut flip = Vec::new();
            for (t, lt) in lower_tri.iter().enumerate() {
                let Some(side) = *lt else { continue };
                let c = [0, 1, 2].map(|k| w(mesh.indices[3 * t + k]));
                let other = (0..3)
                    .filter(|&k| {
                        let (a, b) = (c[k], c[(k + 1) % 3]);
                        by_edge.get(&(a.min(b), a.max(b))).is_some_and(|ts| {
                            ts.iter().any(|&u| u != t && lower_tri[u] == Some(!side))
                        })
                    })
                    .count();
                if other >= 2 {
                    flip.push(t);
                }
            }
            if flip.is_empty() {
                break;
            }
            for t in flip {
                lower_tri[t] = lower_tri[t].map(|s| !s);
            }
        }
    }
    // Per welded vertex: used by an upper triangle, by a lower one, by one beyond.
    let n = mesh.positions.len();
    let (mut by_up, mut by_low, mut beyond) = (vec![false; n], vec![false; n], vec![false; n]);
    for (t, lt) in lower_tri.iter().enumerate() {
        for k in 0..3 {
            let c = w(mesh.indices[3 * t + k]);
            match lt {
                Some(true) => by_low[c] = true,
                Some(false) => by_up[c] = true,
                None => beyond[c] = true,
            }
        }
    }
    // The last fifth of each lip stays joined: parted up to the corner, the lips tore into the
    // skin beside it as they opened.
    let inner: Vec<bool> = mesh
        .positions
        .iter()
        .map(|p| fr.to_frame(p.as_dvec3()).0.abs() < PARTED_TO * w0)
        .collect();
    let split = |c: usize| by_up[c] && by_low[c] && !beyond[c] && inner[c];
    if !(0..n).any(split) {
        return false;
    }
    let mut copy: std::collections::HashMap<u32, u32> = Default::default();
    for (t, lt) in lower_tri.iter().enumerate() {
        if *lt != Some(true) {
            continue;
        }
        for k in 0..3 {
            let v = mesh.indices[3 * t + k];
            if !split(w(v)) {
                continue;
            }
            let c = match copy.get(&v) {
                Some(&c) => c,
                None => {
                    let c = duplicate(mesh, v as usize);
                    // A hair below the upper lip's (10⁻⁴·w₀): at the same point the copy
                    // would weld back onto it.
                    mesh.positions[c as usize] -= (fr.y * (1e-4 * w0)).as_vec3();
                    copy.insert(v, c);
                    c
                }
            };
            mesh.indices[3 * t + k] = c;
        }
    }
    true
}

/// Append a copy of vertex `v` with all its attributes; its index.
fn duplicate(mesh: &mut Mesh, v: usize) -> u32 {
    fn push<T: Clone>(a: &mut Vec<T>, v: usize) {
        if let Some(x) = a.get(v).cloned() {
            a.push(x);
        }
    }
    let n = mesh.positions.len();
    push(&mut mesh.positions, v);
    push(&mut mesh.normals, v);
    push(&mut mesh.colors, v);
    push(&mut mesh.gloss, v);
    push(&mut mesh.parts, v);
    if mesh.lip_hint.len() == n {
        push(&mut mesh.lip_hint, v);
    }
    if mesh.lid_hint.len() == n {
        push(&mut mesh.lid_hint, v);
    }
    if mesh.jaw_hint.len() == n {
        push(&mut mesh.jaw_hint, v);
    }
    n as u32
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
    fn lips_sculpted_as_one_surface_are_parted_between_the_corners() {
        // Ada's lips meet in coincident vertices: welded, they are one surface, as a
        // sculpt's are.
        let (mut m, lm) = hollow_ada();
        let weld = m.weld_map();
        for i in &mut m.indices {
            *i = weld[*i as usize];
        }
        let fr = MouthFrame::from_landmarks(&lm);
        assert!(fused(&m, &lm, &fr));
        let before = m.positions.len();
        assert!(add_mouth_inside(&mut m, &lm));
        assert!(
            !fused(&m, &lm, &fr),
            "the lips still join between the corners"
        );
        // The copies the lower lip took lie on the groove, between the corners.
        let copies: Vec<_> = m.positions[before..]
            .iter()
            .zip(&m.parts[before..])
            .filter(|(_, p)| **p == Part::Skin)
            .map(|(p, _)| fr.to_frame(p.as_dvec3()))
            .collect();
        assert!(!copies.is_empty());
        for (x, y, _) in copies {
            assert!(
                x.abs() < 1.15 * fr.w0 && y.abs() < 0.5 * fr.w0,
                "a copy at ({x:.2}, {y:.2})"
            );
        }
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
