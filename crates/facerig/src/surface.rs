//! Point-to-surface queries used to place muscles on a mesh (spec §3.4, §4.1).

use glam::{DVec3, Vec3};

/// The skin triangles of a mesh, for closest-point and ray queries.
#[derive(Debug, Clone)]
pub struct Surface {
    tris: Vec<[DVec3; 3]>,
}

fn closest_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    // Ericson, Real-Time Collision Detection §5.1.5.
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

impl Surface {
    /// Triangles whose three vertices pass `keep`.
    pub fn new(positions: &[Vec3], indices: &[u32], keep: impl Fn(usize) -> bool) -> Self {
        let tris = indices
            .chunks_exact(3)
            .filter(|t| t.iter().all(|&i| keep(i as usize)))
            .map(|t| [0, 1, 2].map(|k| positions[t[k] as usize].as_dvec3()))
            .collect();
        Self { tris }
    }

    /// Closest surface point and its face normal.
    pub fn closest(&self, p: DVec3) -> (DVec3, DVec3) {
        let mut best = (p, DVec3::Z, f64::INFINITY);
        for [a, b, c] in &self.tris {
            let q = closest_on_triangle(p, *a, *b, *c);
            let d = (q - p).length_squared();
            if d < best.2 {
                let n = (*b - *a).cross(*c - *a).normalize_or_zero();
                best = (q, n, d);
            }
        }
        (best.0, best.1)
    }

    /// First hit of a ray from far in front (+z) going along −z through (x, y):
    /// the frontmost surface point, if any (§3.4 "projecting along −z").
    pub fn project_z(&self, x: f64, y: f64) -> Option<(DVec3, DVec3)> {
        let mut best: Option<(DVec3, DVec3)> = None;
        for [a, b, c] in &self.tris {
            // Barycentric in the xy plane.
            let d = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
            if d.abs() < 1e-18 {
                continue;
            }
            let u = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / d;
            let v = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / d;
            if u < 0.0 || v < 0.0 || u + v > 1.0 {
                continue;
            }
            let z = a.z + u * (b.z - a.z) + v * (c.z - a.z);
            if best.is_none_or(|(p, _)| z > p.z) {
                let n = (*b - *a).cross(*c - *a).normalize_or_zero();
                let n = if n.z < 0.0 { -n } else { n };
                best = Some((DVec3::new(x, y, z), n));
            }
        }
        best
    }

    /// Projection along −z, falling back to the closest point.
    pub fn snap_front(&self, p: DVec3) -> (DVec3, DVec3) {
        self.project_z(p.x, p.y).unwrap_or_else(|| self.closest(p))
    }
}

impl Surface {
    /// Number of triangles.
    pub fn tri_count(&self) -> usize {
        self.tris.len()
    }

    /// Whether no triangle was kept.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }
}
