//! Triangle meshes as the rig and the renderer see them.
//!
//! Model space (§0): right-handed, y up, the face looks down +z, the subject's left is +x.

use glam::Vec3;

/// What a vertex belongs to; muscles move only [`Part::Skin`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
#[allow(missing_docs)]
pub enum Part {
    Skin = 0,
    EyeL,
    EyeR,
    LidUpperL,
    LidUpperR,
    LidLowerL,
    LidLowerR,
    TeethUpper,
    TeethLower,
    Tongue,
    Mouth,
    Accessory,
}

/// Lip side of a skin vertex, for the muscle masks of §2.5.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LipTag {
    /// Not on a lip.
    None,
    /// Upper lip (above the mouth line).
    Upper,
    /// Lower lip (below the mouth line).
    Lower,
}

/// An indexed triangle mesh with per-vertex colour (linear RGB) and gloss.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    /// Rest positions.
    pub positions: Vec<Vec3>,
    /// Smooth normals of the rest positions.
    pub normals: Vec<Vec3>,
    /// Linear-light RGB albedo.
    pub colors: Vec<Vec3>,
    /// Specular strength 0..1 (lips and eyes shine).
    pub gloss: Vec<f32>,
    /// Triangles, counter-clockwise seen from outside.
    pub indices: Vec<u32>,
    /// Part of each vertex.
    pub parts: Vec<Part>,
    /// Optional lip side per vertex from the generator (empty: the rig infers it).
    pub lip_hint: Vec<LipTag>,
    /// Optional eyelid weight per vertex from the file, for lids that are skin: > 0 the upper
    /// lid (1 at its margin), < 0 the lower (empty: the rig looks for separate lid parts).
    pub lid_hint: Vec<f32>,
    /// Optional jaw weight per vertex from the file (0..1; empty: the rig infers it from the
    /// mouth frame).
    pub jaw_hint: Vec<f32>,
}

/// Append an optional per-vertex hint: kept only if either side has one, the side without
/// it filled with `none` (`base` vertices before, `total` after).
fn append_hint<T: Clone>(dst: &mut Vec<T>, src: &[T], base: usize, total: usize, none: T) {
    if src.is_empty() && dst.is_empty() {
        return;
    }
    dst.resize(base, none.clone());
    if src.is_empty() {
        dst.resize(total, none);
    } else {
        dst.extend_from_slice(src);
    }
}

/// The skin of a region as a graph for walks over the surface: its vertices (`near`, each
/// standing for the vertices welded onto it), and the triangles' edges between them.
pub(crate) struct SurfaceGraph {
    pub(crate) near: Vec<bool>,
    pub(crate) adj: Vec<Vec<u32>>,
    /// Each vertex's stand-in (itself, or the first at its point: [`Mesh::weld_map`]).
    pub(crate) weld: Vec<u32>,
}

impl SurfaceGraph {
    /// The vertices `keep` takes, with `weld` as their stand-ins.
    pub(crate) fn new(mesh: &Mesh, weld: Vec<u32>, keep: impl Fn(usize) -> bool) -> Self {
        let n = mesh.positions.len();
        let near: Vec<bool> = (0..n).map(|i| weld[i] as usize == i && keep(i)).collect();
        let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
        for t in mesh.indices.chunks_exact(3) {
            for k in 0..3 {
                let (a, b) = (
                    weld[t[k] as usize] as usize,
                    weld[t[(k + 1) % 3] as usize] as usize,
                );
                if near[a] && near[b] && a != b {
                    adj[a].push(b as u32);
                    adj[b].push(a as u32);
                }
            }
        }
        SurfaceGraph { near, adj, weld }
    }

    /// The graph's vertex nearest `p`.
    pub(crate) fn nearest(&self, mesh: &Mesh, p: glam::DVec3) -> Option<usize> {
        (0..self.near.len())
            .filter(|&i| self.near[i])
            .min_by(|&a, &b| {
                (mesh.positions[a].as_dvec3() - p)
                    .length_squared()
                    .total_cmp(&(mesh.positions[b].as_dvec3() - p).length_squared())
            })
    }

    /// Distances over the surface (along the edges, Dijkstra) from `seed`; ∞ where it does
    /// not reach.
    pub(crate) fn distances(&self, mesh: &Mesh, seed: usize) -> Vec<f64> {
        use std::cmp::Reverse;
        let mut dist = vec![f64::INFINITY; self.near.len()];
        dist[seed] = 0.0;
        // Distances are non-negative: their bits order as the values do.
        let mut heap = std::collections::BinaryHeap::from([Reverse((0u64, seed))]);
        while let Some(Reverse((bits, v))) = heap.pop() {
            let d = f64::from_bits(bits);
            if d > dist[v] {
                continue;
            }
            for &u in &self.adj[v] {
                let u = u as usize;
                let nd = d + f64::from((mesh.positions[u] - mesh.positions[v]).length());
                if nd < dist[u] {
                    dist[u] = nd;
                    heap.push(Reverse((nd.to_bits(), u)));
                }
            }
        }
        dist
    }
}

impl Mesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Append another mesh, offsetting its indices.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.colors.extend_from_slice(&other.colors);
        self.gloss.extend_from_slice(&other.gloss);
        self.parts.extend_from_slice(&other.parts);
        let total = self.positions.len();
        append_hint(
            &mut self.lip_hint,
            &other.lip_hint,
            base as usize,
            total,
            LipTag::None,
        );
        append_hint(
            &mut self.lid_hint,
            &other.lid_hint,
            base as usize,
            total,
            0.0,
        );
        append_hint(
            &mut self.jaw_hint,
            &other.jaw_hint,
            base as usize,
            total,
            0.0,
        );
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// Each vertex's first vertex at the same position and of the same part. Files split
    /// vertices along seams of their UVs and normals (the statue's face is all seams), and
    /// the surface is one across them. (The generated heads' lips meet in coincident vertices
    /// that are meant to part: the lips' walk in `slit` does not weld.)
    pub fn weld_map(&self) -> Vec<u32> {
        let mut first: std::collections::HashMap<([u32; 3], Part), u32> = Default::default();
        self.positions
            .iter()
            .zip(&self.parts)
            .enumerate()
            .map(|(i, (p, part))| {
                *first
                    .entry((p.to_array().map(f32::to_bits), *part))
                    .or_insert(i as u32)
            })
            .collect()
    }

    /// Recompute smooth normals from the current positions.
    pub fn recompute_normals(&mut self) {
        compute_normals(&self.positions, &self.indices, &mut self.normals);
    }

    /// Axis-aligned bounds (min, max).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in &self.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        (lo, hi)
    }

    /// Check that buffers agree and indices are in range.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.positions.len();
        if self.normals.len() != n
            || self.colors.len() != n
            || self.gloss.len() != n
            || self.parts.len() != n
        {
            return Err("vertex attribute lengths differ".into());
        }
        if !self.indices.len().is_multiple_of(3) {
            return Err("index count is not a multiple of 3".into());
        }
        if let Some(i) = self.indices.iter().find(|&&i| i as usize >= n) {
            return Err(format!("index {i} out of range ({n} vertices)"));
        }
        Ok(())
    }
}

/// Area-weighted smooth normals (recomputed after deformation, issue 2).
pub fn compute_normals(positions: &[Vec3], indices: &[u32], out: &mut Vec<Vec3>) {
    out.clear();
    out.resize(positions.len(), Vec3::ZERO);
    for t in indices.chunks_exact(3) {
        let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
        let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        out[a] += n;
        out[b] += n;
        out[c] += n;
    }
    for n in out.iter_mut() {
        let l = n.length();
        *n = if l > 0.0 { *n / l } else { Vec3::Z };
    }
}
