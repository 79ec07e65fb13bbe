//! The lips' slit (issue 12): which lip each vertex round it belongs to, the lips' free edges
//! as the front sees them, and the two lip motions outside the 22 muscles that are built on
//! them, the seal (p, b, m) and the tuck (f, v).

use crate::curve::smoothstep;
use crate::landmarks::Landmarks;
use crate::lipmap::MouthFrame;
use crate::mesh::{LipTag, Mesh, Part, SurfaceGraph};
use crate::rig::LipMove;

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
            // A vertex on the midline is on the border of the two middle bins: it counts in
            // both, so that a symmetric head gets symmetric edges.
            let b = e.bin(x);
            let also = if x.abs() < 1e-4 * w0 {
                EDGE_BINS / 2 - 1
            } else {
                b
            };
            for b in [b, also] {
                match e.tags[i] {
                    LipTag::Upper => e.up[b] = e.up[b].min(y),
                    LipTag::Lower => e.lo[b] = e.lo[b].max(y),
                    LipTag::None => {}
                }
            }
        }
        fill_gaps(&mut e.up);
        fill_gaps(&mut e.lo);
        e
    }

    /// Which lip each vertex belongs to, by the surface (see [`lip_sides`]).
    pub(crate) fn sides(&self) -> &[LipTag] {
        &self.tags
    }

    /// Where `x` falls across the bins, in bins from the left end: they span ±1.1·w₀, as the
    /// slit runs a little past the landmarked corners.
    fn slot(&self, x: f64) -> f64 {
        (x / (1.1 * self.w0) + 1.0) * 0.5 * EDGE_BINS as f64
    }

    /// The bin `x` falls in.
    fn bin(&self, x: f64) -> usize {
        (self.slot(x).floor() as isize).clamp(0, EDGE_BINS as isize - 1) as usize
    }

    /// The edges at `x`: linear between the bins' centres (constant past the outer ones), so
    /// that the seal and the tuck move neighbours across a bin's border alike (bin by bin,
    /// a vertex a hair left of the midline could rise half as far as its mirror).
    fn edges_at(&self, x: f64) -> (f64, f64) {
        let t = (self.slot(x) - 0.5).clamp(0.0, (EDGE_BINS - 1) as f64);
        let b = (t.floor() as usize).min(EDGE_BINS - 2);
        let f = t - b as f64;
        let lerp = |v: &[f64; EDGE_BINS]| v[b] + (v[b + 1] - v[b]) * f;
        (lerp(&self.up), lerp(&self.lo))
    }

    /// Each lip vertex with its edges there: (vertex, x, y, lip, upper edge, lower edge).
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
                let (up, lo) = self.edges_at(x);
                (up.is_finite() && lo.is_finite()).then_some((i, x, y, self.tags[i], up, lo))
            })
            .collect()
    }
}

/// Bins no vertex of a lip's edge fell in take the line between the nearest bins that have
/// one (or the nearest one's value, at the ends). On Lin's head the lower lip's front edge
/// had no vertex between x = −0.14·w₀ and the midline (which fell in the right-hand bin
/// only), and the tuck left that strip of the upper lip behind: a notch down the middle of
/// every f and v.
fn fill_gaps(v: &mut [f64; EDGE_BINS]) {
    let known: Vec<usize> = (0..EDGE_BINS).filter(|&b| v[b].is_finite()).collect();
    let (Some(&first), Some(&last)) = (known.first(), known.last()) else {
        return;
    };
    for pair in known.windows(2) {
        let (l, r) = (pair[0], pair[1]);
        for b in l + 1..r {
            v[b] = v[l] + (v[r] - v[l]) * (b - l) as f64 / (r - l) as f64;
        }
    }
    let (head, tail) = (v[first], v[last]);
    v[..first].fill(head);
    v[last + 1..].fill(tail);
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
/// so a band of the upper teeth shows between the lips and nothing of the inside. Heads
/// without upper teeth (a sealed scan) get none. No muscle of the 22 does this: the ring and
/// the levators move the lips' outer contour, and the incisors on the human cast sit 0.7–2.5
/// mm above the slit, behind the upper lip.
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

/// Which lip each vertex round the mouth's slit belongs to, by the surface: walks over the lip
/// region's triangles from the upper lip's top and from the lower lip's bottom, each vertex
/// taking the side nearer along the surface. Where the lips rest apart the two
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
    // A scan's surface is walked over welded vertices (a file splits them along its seams;
    // the statue's face is all seams). Not the generated heads': their lips meet in
    // coincident vertices that part.
    let weld: Vec<u32> = if crate::inside::is_scan(mesh) {
        mesh.weld_map()
    } else {
        (0..n as u32).collect()
    };
    let g = SurfaceGraph::new(mesh, weld, |i| inside[i]);
    // Distances over the surface (along the edges) from each lip's seed; each vertex takes
    // the nearer lip. Counting steps instead depends on which way the mesh's quads were cut,
    // which differs between the halves of a generated head: a vertex on Kofi's slit went to
    // one lip and its mirror image to the other. A vertex both reach alike (on the slit of
    // lips that meet) takes the upper lip above the frame's y = 0 and the lower below.
    let dist = ["upper_lip_top", "lower_lip_bottom"].map(|name| {
        g.nearest(mesh, lm.get(name))
            .map_or_else(|| vec![f64::INFINITY; n], |seed| g.distances(mesh, seed))
    });
    let tie = 1e-6 * w0;
    (0..n)
        .map(|i| {
            let c = g.weld[i] as usize;
            let (u, l) = (dist[0][c], dist[1][c]);
            if !u.is_finite() && !l.is_finite() {
                LipTag::None
            } else if u < l - tie {
                LipTag::Upper
            } else if l < u - tie {
                LipTag::Lower
            } else if mouth.to_frame(mesh.positions[i].as_dvec3()).1 > -1e-4 * w0 {
                LipTag::Upper
            } else {
                LipTag::Lower
            }
        })
        .collect()
}
