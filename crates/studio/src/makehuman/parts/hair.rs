//! Hair: the mask of the scalp it covers (a hairline round the head by angle), and the cap
//! grown from it (the scalp lifted along its normals, cut along the hairline, smoothed where
//! it is thick). Units are the head frame's centimetres.

use super::{noise, smooth_noise, smoothstep, sphere, Frame, Hair, Poly, Prim, Recipe, EAR};
use glam::Vec3;
use std::collections::{BTreeMap, HashMap};

impl Frame {
    /// Angle round the head from the front (0) to the back (180 degrees).
    fn theta(&self, p: Vec3) -> f32 {
        p.x.abs().atan2(p.z - self.zc).to_degrees()
    }

    /// Height of the hairline at angle `t`.
    fn hairline(&self, t: f32) -> f32 {
        let up = self.top_y - self.eye_y;
        let keys = [
            (0.0, self.eye_y + 0.60 * up),
            (30.0, self.eye_y + 0.58 * up),
            (70.0, self.eye_y + 0.16 * up),
            (105.0, self.eye_y + 0.05 * up),
            (135.0, self.neck_y + 0.30 * (self.eye_y - self.neck_y)),
            (180.0, self.neck_y + 0.25 * (self.eye_y - self.neck_y)),
        ];
        for w in keys.windows(2) {
            let ((t0, h0), (t1, h1)) = (w[0], w[1]);
            if t <= t1 {
                let s = smoothstep(t0, t1, t);
                return h0 + (h1 - h0) * s;
            }
        }
        keys[keys.len() - 1].1
    }
}

/// How much hair covers the scalp at `p` (0..1), `ear` the ears' mask there.
pub(super) fn hair_mask(fr: &Frame, style: Hair, p: Vec3, ear: f32) -> f32 {
    let t = fr.theta(p);
    let h = fr.hairline(t);
    let mut m = smoothstep(h - 0.7, h + 0.7, p.y) * (1.0 - smoothstep(0.2, 0.6, ear));
    // Nothing below the ears' bottom at the sides and front (no beards here).
    m *= smoothstep(fr.neck_y, fr.neck_y + 1.0, p.y);
    let up = fr.top_y - fr.eye_y;
    match style {
        Hair::Bald => 0.0,
        Hair::Receding => {
            m * smoothstep(60.0, 95.0, t)
                * (1.0 - smoothstep(fr.eye_y + 0.45 * up, fr.eye_y + 0.6 * up, p.y))
        }
        _ => m,
    }
}

/// The hairline: the hair cap is cut along this contour of the hair mask (a smooth curve
/// across the triangles), and is the hair's colour to its edge.
const HAIR_LINE: f32 = 0.5;
/// How far the cap stands off the scalp where it is thinnest (cm): enough to stay in front
/// of the skin in the depth test.
const LIFT: f32 = 0.04;
/// Where the skin under the cap turns the hair's colour, inside the hairline, so that no
/// skin shows between hairs and the colour's ragged contour (the skin's colours are per
/// vertex) stays under the cap.
pub(super) const HAIR_PAINT: (f32, f32) = (0.6, 0.85);

pub(super) fn hair_cap(
    skin: &Poly,
    normals: &[Vec3],
    m: &[f32],
    r: &Recipe,
    fr: &Frame,
    colour: Vec3,
) -> Option<Prim> {
    let (base_t, top_t) = match r.hair {
        Hair::Bald => return None,
        Hair::Receding => (0.25, 0.0),
        Hair::Cropped => (0.25, 0.1),
        Hair::Short => (0.5, 0.9),
        Hair::Curly => (1.4, 2.6),
        Hair::Bun => (0.35, 0.3),
    };
    let up = fr.top_y - fr.eye_y;
    // The cap is cut along the mask's contour HAIR_LINE and is thin there: its edge is a
    // smooth curve on the skin. Cut along the faces instead (every face touching the mask),
    // its edge was a staircase of lifted teeth with a brown band of half-blended colour
    // above it; blended over a band of the mask, the colour's contour was ragged too (it
    // crosses a row of triangles).
    let m0 = HAIR_LINE;
    let mut map: HashMap<u32, u32> = HashMap::new();
    let mut cuts: HashMap<(u32, u32), u32> = HashMap::new();
    let mut positions = Vec::new();
    let mut colors = Vec::new();
    let mut indices = Vec::new();
    let mut curls: Vec<(Vec3, Vec3, f32)> = Vec::new();
    // A skin vertex's cap vertex: lifted position, colour, and what the curls need.
    let data = |v: u32| {
        let p = skin.positions[v as usize];
        let n = normals[v as usize];
        let mv = m[v as usize];
        let top = smoothstep(fr.eye_y + 0.3 * up, fr.top_y, p.y);
        let k = smoothstep(m0, 1.0, mv);
        let t = (base_t + top_t * top) * k;
        let shade = 0.75 + 0.4 * smooth_noise(p, 3.0);
        (p + n * (t + LIFT), colour * shade, (p, n, k))
    };
    // Where along the skin's edge lo–hi the mask crosses the hairline, found on the mask
    // itself (bisection): interpolated linearly from the ends, the cut zigzagged by a
    // triangle's width where the hairline bends (the temples).
    let contour = |lo: u32, hi: u32| {
        let (pl, ph) = (skin.positions[lo as usize], skin.positions[hi as usize]);
        let (el, eh) = (
            skin.attrs[lo as usize * skin.k + EAR],
            skin.attrs[hi as usize * skin.k + EAR],
        );
        let above = |s: f32| hair_mask(fr, r.hair, pl.lerp(ph, s), el + (eh - el) * s) >= m0;
        let (mut a, mut b) = (0.0f32, 1.0f32);
        let a_above = m[lo as usize] >= m0;
        for _ in 0..16 {
            let c = 0.5 * (a + b);
            if above(c) == a_above {
                a = c;
            } else {
                b = c;
            }
        }
        0.5 * (a + b)
    };
    let mut push = |(q, c, curl): (Vec3, Vec3, (Vec3, Vec3, f32))| {
        positions.push(q);
        colors.push(c);
        curls.push(curl);
        (positions.len() - 1) as u32
    };
    for f in &skin.faces {
        if f.iter().all(|&v| m[v as usize] < m0) {
            continue;
        }
        for i in 1..f.len() - 1 {
            let tri = [f[0], f[i], f[i + 1]];
            // The triangle's part on the hair's side of the contour (3 or 4 corners).
            let mut poly: Vec<u32> = Vec::with_capacity(4);
            for j in 0..3 {
                let (a, b) = (tri[j], tri[(j + 1) % 3]);
                let (ma, mb) = (m[a as usize], m[b as usize]);
                if ma >= m0 {
                    poly.push(*map.entry(a).or_insert_with(|| push(data(a))));
                }
                if (ma >= m0) != (mb >= m0) {
                    let (lo, hi) = (a.min(b), a.max(b));
                    poly.push(*cuts.entry((lo, hi)).or_insert_with(|| {
                        let (da, db) = (data(lo), data(hi));
                        let s = contour(lo, hi);
                        // On the skin between the ends, lifted only the least (the ends'
                        // lifted points, interpolated, stood up to half a cap thick).
                        let (p, n) = (da.2 .0.lerp(db.2 .0, s), da.2 .1.lerp(db.2 .1, s));
                        let n = n.normalize_or_zero();
                        push((p + n * LIFT, da.1.lerp(db.1, s), (p, n, 0.0)))
                    }));
                }
            }
            for k in 1..poly.len().saturating_sub(1) {
                indices.extend_from_slice(&[poly[0], poly[k], poly[k + 1]]);
            }
        }
    }
    // Offset a long way along the normals, the scalp's hollows fold the cap over itself
    // (behind the ears, over the occiput), and the folds' normals lit it in grey blotches
    // (Amara's curls). Taubin smoothing (a shrink-free Laplacian) irons them out; the cap's
    // edge, on the skin, stays where it is, and the thin cap near it (which the smoothing
    // folded under the skin's own hollows) moves by as much as it is thick.
    if base_t + top_t > 1.0 {
        let weights: Vec<f32> = curls.iter().map(|c| c.2).collect();
        smooth_cap(&mut positions, &indices, &weights, 12);
    }
    // Curls: small bumps (±0.8 mm, 4 mm across) on the smoothed cap; large ones (±20 %
    // of the thickness), before the smoothing, were lit as grey blotches.
    if r.hair == Hair::Curly {
        for (q, &(p, n, k)) in positions.iter_mut().zip(&curls) {
            *q += n * (0.08 * k * (2.0 * smooth_noise(p, 2.5) - 1.0));
        }
    }
    // Neither the smoothing nor the curls may take the cap under the scalp: near its thin
    // edge the skin showed through it in notches.
    for (q, &(p, n, _)) in positions.iter_mut().zip(&curls) {
        let lift = (*q - p).dot(n);
        if lift < LIFT {
            *q += n * (LIFT - lift);
        }
    }
    if r.hair == Hair::Bun {
        // A bun at the back of the crown.
        let c = Vec3::new(0.0, fr.top_y - 0.22 * up, fr.zc - 0.48 * up);
        let s = sphere(c, Vec3::new(0.30, 0.26, 0.26) * up, 16, 12);
        let base = positions.len() as u32;
        for p in &s.0 {
            colors.push(colour * (0.8 + 0.35 * noise(*p, 2.5)));
        }
        positions.extend(s.0);
        indices.extend(s.1.iter().map(|i| i + base));
    }
    (!indices.is_empty()).then(|| Prim {
        name: "hair".into(),
        positions,
        colors,
        indices,
        lid: None,
        jaw: None,
    })
}

/// Taubin λ|μ smoothing of a triangle mesh's interior vertices (`rounds` pairs of passes),
/// each moving by its weight's share of the step; vertices on its boundary (an edge with one
/// triangle) stay.
fn smooth_cap(positions: &mut [Vec3], indices: &[u32], weight: &[f32], rounds: usize) {
    let n = positions.len();
    // Ordered, so that the sums (and the committed GLBs) are the same on every run.
    let mut edges: BTreeMap<(u32, u32), u32> = BTreeMap::new();
    for t in indices.chunks_exact(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    let mut nb: Vec<Vec<u32>> = vec![Vec::new(); n];
    let mut fixed = vec![false; n];
    for (&(a, b), &k) in &edges {
        nb[a as usize].push(b);
        nb[b as usize].push(a);
        if k == 1 {
            fixed[a as usize] = true;
            fixed[b as usize] = true;
        }
    }
    let mut next = positions.to_vec();
    for _ in 0..rounds {
        for f in [0.5f32, -0.53] {
            for i in 0..n {
                if fixed[i] || nb[i].is_empty() {
                    continue;
                }
                let mean =
                    nb[i].iter().map(|&j| positions[j as usize]).sum::<Vec3>() / nb[i].len() as f32;
                next[i] = positions[i] + f * weight[i] * (mean - positions[i]);
            }
            positions.copy_from_slice(&next);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ball of radius 1 as quads (rings × around), its normals, and a frame on it.
    fn ball(rings: usize, around: usize) -> (Poly, Vec<Vec3>, Frame) {
        let (positions, _) = sphere(Vec3::ZERO, Vec3::ONE, around, rings);
        let mut faces = Vec::new();
        for i in 0..rings {
            for j in 0..around {
                let (a, b) = (i * around + j, i * around + (j + 1) % around);
                faces.push(vec![
                    a as u32,
                    (a + around) as u32,
                    (b + around) as u32,
                    b as u32,
                ]);
            }
        }
        let normals = positions.iter().map(|p| p.normalize_or_zero()).collect();
        let attrs = vec![0.0; positions.len() * 7];
        let poly = Poly {
            positions,
            attrs,
            k: 7,
            faces,
        };
        let fr = Frame {
            eye_l: (Vec3::new(0.3, 0.0, 0.9), 0.1),
            eye_r: (Vec3::new(-0.3, 0.0, 0.9), 0.1),
            eye_y: 0.0,
            top_y: 1.0,
            neck_y: -1.0,
            zc: 0.0,
        };
        (poly, normals, fr)
    }

    #[test]
    fn the_hair_caps_edge_is_the_hairline_in_the_hairs_colour_and_above_the_skin() {
        let (skin, normals, fr) = ball(48, 64);
        for r in crate::makehuman::recipes()
            .into_iter()
            .filter(|r| r.hair != Hair::Bald)
        {
            let m: Vec<f32> = skin
                .positions
                .iter()
                .map(|p| hair_mask(&fr, r.hair, *p, 0.0))
                .collect();
            let colour = crate::makehuman::linear(r.hair_colour);
            let cap = hair_cap(&skin, &normals, &m, &r, &fr, colour).expect("a cap");
            // The cap's own edge: vertices on an edge of one triangle.
            let mut edges: BTreeMap<(u32, u32), u32> = BTreeMap::new();
            for t in cap.indices.chunks_exact(3) {
                for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
                }
            }
            let rim: std::collections::BTreeSet<u32> = edges
                .iter()
                .filter(|(_, &k)| k == 1)
                .flat_map(|(&(a, b), _)| [a, b])
                .collect();
            assert!(rim.len() > 50, "{}: a rim of {}", r.id, rim.len());
            // A bun is a ball of its own (16 × 13 vertices) after the cap.
            let n = cap.positions.len() - if r.hair == Hair::Bun { 16 * 13 } else { 0 };
            for &v in rim.iter().filter(|&&v| (v as usize) < n) {
                let q = cap.positions[v as usize];
                let on_skin = q.normalize_or_zero();
                // The ball's pole is a ring of one point: its edges have one quad each.
                if on_skin.y > 0.99 {
                    continue;
                }
                let mv = hair_mask(&fr, r.hair, on_skin, 0.0);
                // On the hairline (cut along the faces, the rim was at 0.02 of the mask)...
                assert!((mv - HAIR_LINE).abs() < 0.02, "{}: rim at {mv}", r.id);
                // ...and only the thin lift above the skin.
                assert!(
                    q.length() - 1.0 < 0.06,
                    "{}: rim {} above",
                    r.id,
                    q.length() - 1.0
                );
            }
            for (q, c) in cap.positions.iter().zip(&cap.colors).take(n) {
                // Nowhere under the skin (the ball's chords lie 0.002 inside it).
                assert!(
                    q.length() > 1.0 + 0.03,
                    "{}: {} under the skin",
                    r.id,
                    q.length()
                );
                // The hair's colour to the edge, no blend with the skin's.
                assert!(
                    c.max_element() <= colour.max_element() * 1.16 + 1e-6,
                    "{}: colour {c}",
                    r.id
                );
            }
        }
    }
}
