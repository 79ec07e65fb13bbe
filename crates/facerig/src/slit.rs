//! The lips' slit (issue 12): which lip each vertex round it belongs to, the lips' free edges
//! as the front sees them, and the two lip motions outside the 22 muscles that are built on
//! them, the seal (p, b, m) and the tuck (f, v).

use crate::curve::smoothstep;
use crate::landmarks::Landmarks;
use crate::lipmap::MouthFrame;
use crate::mesh::{LipTag, Mesh, Part};
use crate::rig::LipMove;
use glam::DVec3;

/// The lips' free edges as seen from the front, across the mouth in bins: the upper lip's
/// lowest front-facing vertex and the lower lip's highest (mouth frame), with every vertex's
/// frame coordinates and lip side.
pub(crate) struct LipEdges {
    tags: Vec<LipTag>,
    frame: Vec<(f64, f64, f64)>,
    up: [f64; EDGE_BINS],
    lo: [f64; EDGE_BINS],
    w0: f64,
}

const EDGE_BINS: usize = 16;

impl LipEdges {
    pub(crate) fn new(mesh: &Mesh, lm: &Landmarks, mouth: &MouthFrame) -> LipEdges {
        let tags = lip_sides(mesh, lm, mouth);
        let w0 = mouth.w0;
        let frame: Vec<(f64, f64, f64)> = mesh
            .positions
            .iter()
            .map(|p| mouth.to_frame(p.as_dvec3()))
            .collect();
        let facing = |i: usize| {
            mesh.normals
                .get(i)
                .is_some_and(|n| n.as_dvec3().dot(mouth.z) > 0.25)
        };
        let mut e = LipEdges {
            tags,
            frame,
            up: [f64::INFINITY; EDGE_BINS],
            lo: [f64::NEG_INFINITY; EDGE_BINS],
            w0,
        };
        for i in 0..e.frame.len() {
            let (x, y, z) = e.frame[i];
            // The edges as seen from the front: the lips' inner faces curl back under each other.
            if mesh.parts[i] != Part::Skin || x.abs() >= 1.1 * w0 || z < -0.5 * w0 || !facing(i) {
                continue;
            }
            let b = e.bin(x);
            match e.tags[i] {
                LipTag::Upper => e.up[b] = e.up[b].min(y),
                LipTag::Lower => e.lo[b] = e.lo[b].max(y),
                LipTag::None => {}
            }
        }
        e
    }

    /// Bins over ±1.1·w₀: the slit runs a little past the landmarked corners.
    fn bin(&self, x: f64) -> usize {
        let b = ((x / (1.1 * self.w0) + 1.0) * 0.5 * EDGE_BINS as f64).floor() as isize;
        b.clamp(0, EDGE_BINS as isize - 1) as usize
    }

    /// Each lip vertex with its bin's edges: (vertex, x, y, lip, upper edge, lower edge).
    fn lip_vertices(&self, mesh: &Mesh) -> Vec<(usize, f64, f64, LipTag, f64, f64)> {
        (0..self.frame.len())
            .filter_map(|i| {
                let (x, y, _) = self.frame[i];
                if mesh.parts[i] != Part::Skin
                    || x.abs() >= 1.1 * self.w0
                    || self.tags[i] == LipTag::None
                {
                    return None;
                }
                let b = self.bin(x);
                (self.up[b].is_finite() && self.lo[b].is_finite()).then_some((
                    i,
                    x,
                    y,
                    self.tags[i],
                    self.up[b],
                    self.lo[b],
                ))
            })
            .collect()
    }
}

/// The lip seal (p, b, m): how far each lip vertex moves to close the gap the lips have at
/// rest. MakeHuman's mouths rest slightly open (the teeth show through the slit), and no
/// muscle of the 22 brings the lips' free edges together: the Mentalis and the ring move the
/// lips' outer contour. Each lip moves 0.7 of its bin's gap, fully at its edge and fading over
/// 0.8 of its height, and not at all at the corners where the lips join.
pub(crate) fn seal_setup(e: &LipEdges, mesh: &Mesh, mouth: &MouthFrame) -> Vec<LipMove> {
    let w0 = mouth.w0;
    let mut out = Vec::new();
    for (i, x, y, tag, up, lo) in e.lip_vertices(mesh) {
        let gap = (up - lo).max(0.0);
        let corner = 1.0 - smoothstep(0.9 * w0, 1.1 * w0, x.abs());
        let (edge, h, dir) = match tag {
            LipTag::Upper => (up, mouth.h2, -1.0),
            _ => (lo, mouth.h1, 1.0),
        };
        let fall = 1.0 - smoothstep(0.0, 0.8 * h.max(1e-9), (y - edge).abs());
        // Each lip goes a little past the middle: for p, b and m the lips press together, and
        // edges that only just meet still let a pixel of the teeth through between them.
        let d = 0.7 * gap * fall * corner;
        if d > 1e-6 * w0 {
            out.push(LipMove {
                index: i as u32,
                full: (mouth.y * (dir * d)).as_vec3(),
            });
        }
    }
    out
}

/// The lower lip to the upper teeth (f, v): at tuck = 1 the upper lip's edge is lifted to
/// [`TUCK_BAND`] above the upper incisors' edge in the middle of the mouth (less toward the
/// corners, none from 0.8 of the half-width out) and the lower lip's rises to the incisors,
/// so a band of the upper teeth shows between the lips and nothing of the inside. Heads without upper teeth (a sealed scan)
/// get none. No muscle of the 22 does this: the ring and the levators move the lips' outer
/// contour, and the incisors on the human cast sit 0.7–2.5 mm above the slit, behind the upper
/// lip.
pub(crate) fn tuck_setup(e: &LipEdges, mesh: &Mesh, mouth: &MouthFrame) -> Vec<LipMove> {
    let w0 = mouth.w0;
    let incisors = mesh
        .positions
        .iter()
        .zip(&mesh.parts)
        .filter(|(_, &p)| p == Part::TeethUpper)
        .map(|(p, _)| mouth.to_frame(p.as_dvec3()))
        .filter(|f| f.0.abs() < 0.3 * w0)
        .map(|f| f.1)
        .fold(f64::INFINITY, f64::min);
    if !incisors.is_finite() {
        return Vec::new();
    }
    let band = TUCK_BAND * w0;
    let mut out = Vec::new();
    for (i, x, y, tag, up, lo) in e.lip_vertices(mesh) {
        let middle = 1.0 - smoothstep(0.3 * w0, 0.8 * w0, x.abs());
        // Where the lips' edges go in this bin: the upper one part of the way to the band
        // above the incisors, the lower one to the upper one's new edge where that still
        // covers the teeth, else over the incisors' edge with 0.4 of the band of margin (they
        // sit a centimetre behind the lips, and a camera a little above sees them lower), so
        // that only teeth show between.
        let upper = up + middle * (incisors + band - up).max(0.0);
        let lower = if upper > incisors {
            (incisors + 0.4 * band)
                .max(upper - (1.0 - 0.4) * band)
                .min(upper)
        } else {
            upper
        };
        let (edge, h, target) = match tag {
            LipTag::Upper => (up, mouth.h2, upper),
            _ => (lo, mouth.h1, lower),
        };
        let rise = (target - edge).max(0.0);
        // Over at least twice the rise, or a thin lip lifted past its own height folds over.
        let reach = (1.2 * h).max(2.0 * rise).max(1e-9);
        let fall = 1.0 - smoothstep(0.0, reach, (y - edge).abs());
        let mut d = rise * fall;
        if tag == LipTag::Lower && y > edge {
            // The lower lip's inner face, which rests behind the upper lip above the edge seen
            // from the front: it goes no higher than the edge's target, or it rises into the
            // gap in front of the teeth and hides them.
            d = d.min((target - y).max(0.0));
        }
        if d > 1e-6 * w0 {
            out.push(LipMove {
                index: i as u32,
                full: (mouth.y * d).as_vec3(),
            });
        }
    }
    out
}

/// The band above the upper incisors' edge the upper lip lifts to for f and v, in
/// half-widths of the mouth (0.45 cm on the human cast; 0.6 of it shows as teeth, about
/// 2.5 pixels of a 320×240 frame).
const TUCK_BAND: f64 = 0.2;

/// Which lip each vertex round the mouth's slit belongs to, by the surface: a breadth-first walk
/// over the lip region's triangles from the upper lip's top and the lower lip's bottom at
/// once, each vertex taking the side that reaches it first. Where the lips rest apart the two
/// walks meet only round the corners and deep inside, so the free edges get the right side;
/// the mouth frame's y = 0 cuts through them on heads whose slit is not straight (the
/// MakeHuman cast), and the seal then measured no gap where a pixel of teeth showed.
fn lip_sides(mesh: &Mesh, lm: &Landmarks, mouth: &MouthFrame) -> Vec<LipTag> {
    let n = mesh.positions.len();
    let w0 = mouth.w0;
    let h = mouth.h1.max(mouth.h2);
    let inside: Vec<bool> = (0..n)
        .map(|i| {
            let (x, y, z) = mouth.to_frame(mesh.positions[i].as_dvec3());
            mesh.parts[i] == Part::Skin && x.abs() < 1.1 * w0 && y.abs() < 2.0 * h && z > -w0
        })
        .collect();
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for t in mesh.indices.chunks_exact(3) {
        for k in 0..3 {
            let (a, b) = (t[k] as usize, t[(k + 1) % 3] as usize);
            if inside[a] && inside[b] {
                adj[a].push(b as u32);
                adj[b].push(a as u32);
            }
        }
    }
    let nearest = |p: DVec3| {
        (0..n).filter(|&i| inside[i]).min_by(|&a, &b| {
            (mesh.positions[a].as_dvec3() - p)
                .length_squared()
                .total_cmp(&(mesh.positions[b].as_dvec3() - p).length_squared())
        })
    };
    let mut side = vec![LipTag::None; n];
    let mut queue = std::collections::VecDeque::new();
    for (name, tag) in [
        ("upper_lip_top", LipTag::Upper),
        ("lower_lip_bottom", LipTag::Lower),
    ] {
        if let Some(i) = nearest(lm.get(name)) {
            side[i] = tag;
            queue.push_back(i);
        }
    }
    while let Some(i) = queue.pop_front() {
        for &j in &adj[i] {
            let j = j as usize;
            if side[j] == LipTag::None {
                side[j] = side[i];
                queue.push_back(j);
            }
        }
    }
    side
}
