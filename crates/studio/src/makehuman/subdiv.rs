//! One step of Catmull–Clark subdivision (1978) on a polygon mesh with boundaries, carrying
//! per-vertex attributes linearly. Input vertices keep their indices in the output (then edge
//! points, then face points), so landmarks named by base-mesh vertex stay valid.

use glam::Vec3;
use std::collections::HashMap;

/// A polygon mesh with `k` floats of attributes per vertex.
#[derive(Debug, Clone, Default)]
pub struct Poly {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Attributes, `k` per vertex.
    pub attrs: Vec<f32>,
    /// Attribute stride.
    pub k: usize,
    /// Polygons (3 or more vertices, counter-clockwise from outside).
    pub faces: Vec<Vec<u32>>,
}

impl Poly {
    fn attr(&self, i: u32) -> &[f32] {
        &self.attrs[i as usize * self.k..(i as usize + 1) * self.k]
    }

    /// Triangles (fans of each polygon).
    pub fn triangles(&self) -> Vec<u32> {
        let mut out = Vec::with_capacity(self.faces.len() * 6);
        for f in &self.faces {
            for i in 1..f.len() - 1 {
                out.extend_from_slice(&[f[0], f[i], f[i + 1]]);
            }
        }
        out
    }
}

/// Subdivide once: every n-gon becomes n quads.
pub fn catmull_clark(m: &Poly) -> Poly {
    let n = m.positions.len();
    let k = m.k;
    // Edges and the faces on each.
    let mut edge_id: HashMap<(u32, u32), usize> = HashMap::new();
    let mut edges: Vec<(u32, u32, Vec<usize>)> = Vec::new();
    for (fi, f) in m.faces.iter().enumerate() {
        for i in 0..f.len() {
            let (a, b) = (f[i], f[(i + 1) % f.len()]);
            let key = (a.min(b), a.max(b));
            let e = *edge_id.entry(key).or_insert_with(|| {
                edges.push((key.0, key.1, Vec::new()));
                edges.len() - 1
            });
            edges[e].2.push(fi);
        }
    }
    let face_pts: Vec<Vec3> = m
        .faces
        .iter()
        .map(|f| f.iter().map(|&i| m.positions[i as usize]).sum::<Vec3>() / f.len() as f32)
        .collect();
    let face_attr: Vec<Vec<f32>> = m
        .faces
        .iter()
        .map(|f| {
            let mut a = vec![0.0; k];
            for &i in f {
                for (x, y) in a.iter_mut().zip(m.attr(i)) {
                    *x += y / f.len() as f32;
                }
            }
            a
        })
        .collect();
    let interior = |e: &(u32, u32, Vec<usize>)| e.2.len() == 2;
    let edge_pts: Vec<Vec3> = edges
        .iter()
        .map(|e| {
            let (a, b) = (m.positions[e.0 as usize], m.positions[e.1 as usize]);
            if interior(e) {
                (a + b + face_pts[e.2[0]] + face_pts[e.2[1]]) / 4.0
            } else {
                (a + b) / 2.0
            }
        })
        .collect();
    // Vertex points.
    let mut touch_faces: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (fi, f) in m.faces.iter().enumerate() {
        for &v in f {
            touch_faces[v as usize].push(fi);
        }
    }
    let mut touch_edges: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (ei, e) in edges.iter().enumerate() {
        touch_edges[e.0 as usize].push(ei);
        touch_edges[e.1 as usize].push(ei);
    }
    let mut positions = Vec::with_capacity(n + edges.len() + m.faces.len());
    for v in 0..n {
        let p = m.positions[v];
        let es = &touch_edges[v];
        if es.is_empty() {
            positions.push(p);
            continue;
        }
        let boundary: Vec<usize> = es
            .iter()
            .copied()
            .filter(|&e| !interior(&edges[e]))
            .collect();
        if !boundary.is_empty() {
            // Boundary rule (a crease): only the boundary neighbours count; a corner stays.
            if boundary.len() == 2 {
                let other = |e: usize| {
                    let (a, b, _) = &edges[e];
                    m.positions[if *a as usize == v { *b } else { *a } as usize]
                };
                positions.push(p * 0.75 + (other(boundary[0]) + other(boundary[1])) * 0.125);
            } else {
                positions.push(p);
            }
            continue;
        }
        let nf = touch_faces[v].len() as f32;
        let f = touch_faces[v].iter().map(|&i| face_pts[i]).sum::<Vec3>() / nf;
        let r = es
            .iter()
            .map(|&e| (m.positions[edges[e].0 as usize] + m.positions[edges[e].1 as usize]) / 2.0)
            .sum::<Vec3>()
            / es.len() as f32;
        let valence = es.len() as f32;
        positions.push((f + 2.0 * r + (valence - 3.0) * p) / valence);
    }
    let mut attrs = m.attrs.clone();
    for e in &edges {
        positions.push(edge_pts[positions.len() - n]);
        for j in 0..k {
            attrs.push((m.attr(e.0)[j] + m.attr(e.1)[j]) / 2.0);
        }
    }
    positions.extend_from_slice(&face_pts);
    for a in &face_attr {
        attrs.extend_from_slice(a);
    }
    let e0 = n as u32;
    let f0 = (n + edges.len()) as u32;
    let mut faces = Vec::with_capacity(m.faces.len() * 4);
    for (fi, f) in m.faces.iter().enumerate() {
        let l = f.len();
        let e = |i: usize| {
            let (a, b) = (f[i % l], f[(i + 1) % l]);
            e0 + edge_id[&(a.min(b), a.max(b))] as u32
        };
        for (i, &v) in f.iter().enumerate() {
            faces.push(vec![v, e(i), f0 + fi as u32, e(i + l - 1)]);
        }
    }
    Poly {
        positions,
        attrs,
        k,
        faces,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Poly {
        let p = [
            (-1., -1., -1.),
            (1., -1., -1.),
            (1., 1., -1.),
            (-1., 1., -1.),
            (-1., -1., 1.),
            (1., -1., 1.),
            (1., 1., 1.),
            (-1., 1., 1.),
        ];
        Poly {
            positions: p.iter().map(|&(x, y, z)| Vec3::new(x, y, z)).collect(),
            attrs: (0..8).map(|i| i as f32).collect(),
            k: 1,
            faces: vec![
                vec![0, 3, 2, 1],
                vec![4, 5, 6, 7],
                vec![0, 1, 5, 4],
                vec![2, 3, 7, 6],
                vec![1, 2, 6, 5],
                vec![0, 4, 7, 3],
            ],
        }
    }

    #[test]
    fn a_cube_rounds_toward_a_sphere_and_keeps_its_vertices_first() {
        let s = catmull_clark(&cube());
        // 8 vertices, 12 edge points, 6 face points; 24 quads.
        assert_eq!(s.positions.len(), 26);
        assert_eq!(s.faces.len(), 24);
        // A cube corner (valence 3): (F + 2R)/3 with F = 1/3 and R = 2/3 on each axis: 5/9.
        assert!(
            (s.positions[6] - Vec3::splat(5.0 / 9.0)).length() < 1e-6,
            "{}",
            s.positions[6]
        );
        // Edge point of a cube edge: (a + b + two face centres) / 4 = (0.75, 0.75, 0) style.
        let radii: Vec<f32> = s.positions.iter().map(|p| p.length()).collect();
        let (lo, hi) = radii
            .iter()
            .fold((f32::MAX, 0f32), |(a, b), &r| (a.min(r), b.max(r)));
        assert!(hi / lo < 1.25, "{lo} {hi}");
        assert_eq!(s.attrs.len(), 26);
        assert_eq!(s.attrs[3], 3.0);
    }

    #[test]
    fn an_open_quad_follows_the_boundary_curve_rule_and_stays_flat() {
        let q = Poly {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1., 1., 0.), Vec3::Y],
            attrs: vec![0.0, 1.0, 1.0, 0.0],
            k: 1,
            faces: vec![vec![0, 1, 2, 3]],
        };
        let s = catmull_clark(&q);
        // Each corner has two boundary edges: ¾ of itself and ⅛ of each neighbour.
        assert_eq!(s.positions[0], Vec3::new(0.125, 0.125, 0.0));
        assert_eq!(s.positions[2], Vec3::new(0.875, 0.875, 0.0));
        assert_eq!(s.faces.len(), 4);
        assert!(s.positions.iter().all(|p| p.z == 0.0));
        assert_eq!(s.positions[8], Vec3::new(0.5, 0.5, 0.0));
    }
}
