//! One strip of the frame: its bins, the per-strip loop, background, and the resolve of
//! covered samples into pixels.

use super::*;

#[derive(Debug, Default)]
pub(super) struct Scratch {
    pub(super) depth: Vec<f32>,
    /// Triangle visible at each sample, or `NONE`.
    pub(super) id: Vec<u32>,
    /// Screen barycentrics (b0, b1) at each pixel centre (1× only).
    pub(super) bary: Vec<[f32; 2]>,
    /// Shading work of the strip.
    pub(super) jobs: Vec<Job>,
    /// The jobs lit per pixel (not matte).
    pub(super) lit: Vec<Job>,
    /// Linear colour per window pixel.
    pub(super) acc: Vec<Vec3>,
    /// The strip's late triangles, drawn after the rest.
    pub(super) late: Vec<u32>,
    /// Farthest depth per [`HIZ`]-pixel tile of the window once the rest is drawn (NaN: not
    /// yet looked at).
    pub(super) hiz: Vec<f32>,
    /// Late triangles found hidden this frame.
    pub(super) hidden: usize,
    /// Per triangle of the frame, whether it owns a sample of this worker's strips.
    pub(super) vis: Vec<bool>,
}

/// Side of the square tiles late triangles are tested against, in pixels: eyeball triangles
/// are ~3 px², and tiles much larger than them straddle the lid's edge.
const HIZ: usize = 8;

/// One (pixel, triangle) to shade, and its share of the pixel.
#[derive(Debug, Clone, Copy)]
pub(super) struct Job {
    pub(super) tri: u32,
    pub(super) b: [f32; 3],
    pub(super) px: u32,
    pub(super) weight: f32,
}

/// Whether [min(v), max(v)] holds a value ≡ `phase` (mod `period`).
#[inline]
pub(super) fn spans_sample(v: &[i64; 3], phase: i64, period: i64) -> bool {
    let lo = v[0].min(v[1]).min(v[2]);
    let hi = v[0].max(v[1]).max(v[2]);
    lo + (phase - lo).rem_euclid(period) <= hi
}

/// No triangle: the background shows.
pub(super) const NONE: u32 = u32::MAX;

/// The columns and rows of one strip that have buffers.
pub(super) struct Win {
    pub(super) x0: usize,
    pub(super) bw: usize,
    pub(super) y0: usize,
    pub(super) rows: usize,
}

pub(super) struct Ctx<'a> {
    pub(super) small_tris: bool,
    pub(super) w: usize,
    pub(super) h: usize,
    pub(super) samples: usize,
    pub(super) tris: &'a [Tri],
    pub(super) vary: &'a [Varying],
    pub(super) vlit: &'a [Vec3A],
    /// Per triangle, [c₀, c_u, c_v] of its lit colour (matte ones, studio lights).
    pub(super) lit_plane: &'a [[Vec3A; 3]],
    pub(super) tex_of: &'a [Option<&'a Texture>],
    /// Studio lights, or none for Lambert + ambient.
    pub(super) lights: Option<LightsA>,
    pub(super) dir: Vec3A,
    pub(super) ambient: f32,
    pub(super) background: &'a Background,
    pub(super) eye: Vec3A,
    pub(super) lut: &'static SrgbLut,
}

/// Edge function setup: E(X, Y) = A·X + B·Y + C ≥ 0 inside (after the top-left bias).
#[derive(Clone, Copy)]
pub(super) struct Edge {
    pub(super) a: i64,
    pub(super) b: i64,
    pub(super) c: i64,
}

impl Edge {
    pub(super) fn new(x0: i64, y0: i64, x1: i64, y1: i64) -> Self {
        // Standard edge function of (x0,y0)→(x1,y1), negated: front faces (negative area with
        // y down) are then ≥ 0 inside.
        let a = -(y0 - y1);
        let b = -(x1 - x0);
        let mut c = -(x0 * y1 - y0 * x1);
        // Tie rule: of two triangles sharing an edge (which see it with opposite a, b), exactly
        // one owns the pixels on it.
        if !(a > 0 || (a == 0 && b > 0)) {
            c -= 1;
        }
        Edge { a, b, c }
    }

    #[inline]
    pub(super) fn at(&self, x: i64, y: i64) -> i64 {
        self.a * x + self.b * y + self.c
    }
}

impl Ctx<'_> {
    pub(super) fn background(&self, x: usize, y: usize) -> Vec3 {
        match self.background {
            Background::Solid(c) => *c,
            Background::Gradient(top, bottom) => {
                top.lerp(*bottom, (y as f32 + 0.5) / self.h as f32)
            }
            Background::Image(t) => t.sample(Vec2::new(
                (x as f32 + 0.5) / self.w as f32,
                (y as f32 + 0.5) / self.h as f32,
            )),
        }
    }

    /// Background bytes for row `y` (solid and gradient backgrounds are constant along a row).
    pub(super) fn row_background(&self, y: usize, out_row: &mut [u8]) {
        let enc = |c: Vec3| [self.lut.get(c.x), self.lut.get(c.y), self.lut.get(c.z), 255];
        if let Background::Image(_) = self.background {
            for (x, px) in out_row.chunks_exact_mut(4).enumerate() {
                px.copy_from_slice(&enc(self.background(x, y)));
            }
        } else {
            let px = enc(self.background(0, y));
            for d in out_row.chunks_exact_mut(4) {
                d.copy_from_slice(&px);
            }
        }
    }

    pub(super) fn strip(&self, s: usize, bin: &[u32], out: &mut [u8], sc: &mut Scratch) {
        let y0 = s * STRIP;
        let row_bytes = self.w * 4;
        let rows = out.len() / row_bytes;
        for (r, row) in out.chunks_exact_mut(row_bytes).enumerate() {
            self.row_background(y0 + r, row);
        }
        if bin.is_empty() {
            return;
        }
        // Only the columns some triangle of this strip can touch need buffers and a resolve.
        let (mut x0, mut x1) = (i32::MAX, i32::MIN);
        for &ti in bin {
            let t = &self.tris[ti as usize];
            x0 = x0.min(t.minx);
            x1 = x1.max(t.maxx);
        }
        let win = Win {
            x0: x0 as usize,
            bw: (x1 - x0 + 1) as usize,
            y0,
            rows,
        };
        let ns = self.samples;
        let n = win.bw * rows * ns;
        sc.depth.clear();
        sc.depth.resize(n, f32::INFINITY);
        sc.id.clear();
        sc.id.resize(n, NONE);
        // Visibility first, shading after: every visible (pixel, triangle) pair is shaded
        // exactly once, however much the mesh overdraws itself, and in batches of 8.
        sc.jobs.clear();
        let npx = win.bw * rows;
        if ns == 1 {
            sc.bary.resize(n, [0.0; 2]);
            for &ti in bin {
                self.raster1(&self.tris[ti as usize], ti, &win, sc);
            }
            for i in 0..npx {
                let id = sc.id[i];
                if id != NONE {
                    let [b0, b1] = sc.bary[i];
                    sc.jobs.push(Job {
                        tri: id,
                        b: [b0, b1, 1.0 - b0 - b1],
                        px: i as u32,
                        weight: 1.0,
                    });
                }
            }
            sc.acc.clear();
            sc.acc.resize(npx, Vec3::ZERO);
            self.run_jobs(sc);
        } else {
            sc.late.clear();
            for &ti in bin {
                let t = &self.tris[ti as usize];
                if t.late {
                    sc.late.push(ti);
                } else {
                    self.raster4(t, ti, &win, sc);
                }
            }
            if !sc.late.is_empty() {
                let tiles = win.bw.div_ceil(HIZ) * rows.div_ceil(HIZ);
                sc.hiz.clear();
                sc.hiz.resize(tiles, f32::NAN);
                let late = std::mem::take(&mut sc.late);
                for &ti in &late {
                    let t = &self.tris[ti as usize];
                    if self.hidden(t, &win, sc) {
                        sc.hidden += 1;
                    } else {
                        self.raster4(t, ti, &win, sc);
                    }
                }
                sc.late = late;
            }
            // Only pixels left to the jobs accumulate, and each is zeroed when it is queued:
            // clearing the whole window (~2 MB a frame at 640x480) cost more than the jobs.
            if sc.acc.len() < npx {
                sc.acc.resize(npx, Vec3::ZERO);
            }
            let (id4, _) = sc.id.as_chunks::<4>();
            for r in 0..rows {
                let py = y0 + r;
                let row_ids = &id4[r * win.bw..(r + 1) * win.bw];
                let mut x = 0;
                while x < win.bw {
                    let pi = r * win.bw + x;
                    let ids = row_ids[x];
                    let px = win.x0 + x;
                    x += 1;
                    if ids == [NONE; 4] {
                        continue;
                    }
                    // Interior pixels (one triangle under all four samples) are the common
                    // case; their centre lies inside the samples' hull, so inside the triangle.
                    if ids[1] == ids[0] && ids[2] == ids[0] && ids[3] == ids[0] {
                        sc.vis[ids[0] as usize] = true;
                        let t = &self.tris[ids[0] as usize];
                        if t.matte {
                            // Final already: straight to the frame, with the pixels after it
                            // that are wholly this triangle's too. Its colour is affine along
                            // the row (screen barycentrics of vertex colours), so the run
                            // steps it rather than gathering the vertices again per pixel.
                            let mut c = self.plane_lit(t, ids[0], px, py);
                            let dc = self.lit_plane[ids[0] as usize][1];
                            let mut o = r * row_bytes + px * 4;
                            loop {
                                out[o..o + 4].copy_from_slice(&self.lut.get4(c));
                                if row_ids.get(x) != Some(&ids) {
                                    break;
                                }
                                x += 1;
                                o += 4;
                                c += dc;
                            }
                            continue;
                        }
                        let b = t.bary(px, py);
                        sc.acc[pi] = Vec3::ZERO;
                        sc.jobs.push(Job {
                            tri: ids[0],
                            b,
                            px: pi as u32,
                            weight: 1.0,
                        });
                        continue;
                    }
                    for id in ids {
                        if id != NONE {
                            sc.vis[id as usize] = true;
                        }
                    }
                    // The common edge pixel: two triangles of one matte surface. (The general
                    // path below gives the same; this one skips its groups.)
                    let a = ids[0];
                    let b = if ids[1] != a {
                        ids[1]
                    } else if ids[2] != a {
                        ids[2]
                    } else {
                        ids[3]
                    };
                    if ids.iter().all(|&i| i == a || i == b) {
                        let na = ids.iter().filter(|&&i| i == a).count();
                        // Ties go to the first seen, as below.
                        let (lead, other) = if 4 - na > na { (b, a) } else { (a, b) };
                        if lead != NONE && other != NONE {
                            let t0 = &self.tris[lead as usize];
                            if t0.matte
                                && self.tris[other as usize].v.iter().any(|v| t0.v.contains(v))
                            {
                                let c = self.one_shade(t0, lead, px, py);
                                let o = r * row_bytes + px * 4;
                                out[o..o + 4].copy_from_slice(&self.lut.get4(c));
                                continue;
                            }
                        }
                    }
                    // Distinct triangles under the four samples, most samples first.
                    let mut groups = [(NONE, 0u8); 4];
                    let mut ng = 0;
                    for id in ids {
                        match groups[..ng].iter_mut().find(|g| g.0 == id) {
                            Some(g) => g.1 += 1,
                            None => {
                                groups[ng] = (id, 1);
                                ng += 1;
                            }
                        }
                    }
                    // Neighbours on one smooth surface (sharing a vertex) shade alike: one shade
                    // serves them. Occlusion edges (no shared vertex) are shaded on both sides.
                    // Most edge pixels lie inside one matte surface: all groups share a vertex
                    // with the one of most samples (the first such: the order a stable sort
                    // would give), which gives the one shade, final at once. Only the other
                    // pixels need the groups sorted.
                    let lead =
                        (1..ng).fold(0, |m, k| if groups[k].1 > groups[m].1 { k } else { m });
                    let first = groups[lead].0;
                    if first != NONE {
                        let t0 = &self.tris[first as usize];
                        let one_surface = t0.matte
                            && groups[..ng].iter().enumerate().all(|(k, &(id, _))| {
                                k == lead
                                    || (id != NONE
                                        && self.tris[id as usize]
                                            .v
                                            .iter()
                                            .any(|v| t0.v.contains(v)))
                            });
                        if one_surface {
                            let c = self.one_shade(t0, first, px, py);
                            let o = r * row_bytes + px * 4;
                            out[o..o + 4].copy_from_slice(&self.lut.get4(c));
                            continue;
                        }
                    }
                    groups[..ng].sort_by_key(|g| std::cmp::Reverse(g.1));
                    sc.acc[pi] = Vec3::ZERO;
                    let mut done: [(u32, usize); 4] = [(NONE, 0); 4];
                    let mut nd = 0;
                    for &(id, count) in &groups[..ng] {
                        let w = count as f32 * 0.25;
                        if id == NONE {
                            sc.acc[pi] += self.background(px, py) * w;
                            continue;
                        }
                        let t = &self.tris[id as usize];
                        let near = done[..nd].iter().find(|(j, _)| {
                            let u = &self.tris[*j as usize].v;
                            t.v.iter().any(|v| u.contains(v))
                        });
                        match near {
                            Some(&(_, job)) => sc.jobs[job].weight += w,
                            None => {
                                done[nd] = (id, sc.jobs.len());
                                nd += 1;
                                sc.jobs.push(Job {
                                    tri: id,
                                    b: t.bary_clamped(px, py),
                                    px: pi as u32,
                                    weight: w,
                                });
                            }
                        }
                    }
                }
            }
            self.run_jobs(sc);
        }
        // Encode what the jobs shaded (in 4×, pixels finished above are already written).
        let mut put = |pi: usize, c: Vec3| {
            let (r, x) = (pi / win.bw, pi % win.bw);
            let o = r * row_bytes + (win.x0 + x) * 4;
            out[o..o + 4].copy_from_slice(&self.lut.get4(c.into()));
        };
        if ns == 1 {
            for pi in 0..win.bw * rows {
                if sc.id[pi] != NONE {
                    put(pi, sc.acc[pi]);
                }
            }
        } else {
            for j in &sc.jobs {
                put(j.px as usize, sc.acc[j.px as usize]);
            }
        }
    }

    /// Whether every sample `t` could cover already holds something nearer (so `raster4` would
    /// change nothing): its nearest vertex, less the most its interpolated depth can fall
    /// below it, against the farthest depth of each tile its box touches. Tiles' depths are
    /// taken once, when first asked: later draws only bring samples nearer, so a stale
    /// figure hides less, never more.
    fn hidden(&self, t: &Tri, win: &Win, sc: &mut Scratch) -> bool {
        // A sample's depth is Σ e_j·z_j / area with the edge values e_j summing to the area
        // less the tie biases (at most 3), plus float rounding of a few ulps.
        let (x, y) = (t.xs(), t.ys());
        let area = Self::edges(t)[0].at(x[0], y[0]).unsigned_abs().max(1) as f32;
        let zmin = t.z[0].min(t.z[1]).min(t.z[2]);
        let zmax = t.z[0].abs().max(t.z[1].abs()).max(t.z[2].abs());
        let near = zmin - zmax * (4.0 / area + 1e-5);
        let bw = win.bw;
        let x0 = t.minx as usize - win.x0;
        let x1 = t.maxx as usize - win.x0;
        let y0 = (t.miny as usize).max(win.y0) - win.y0;
        let y1 = (t.maxy as usize).min(win.y0 + win.rows - 1) - win.y0;
        let tx = bw.div_ceil(HIZ);
        for ty in y0 / HIZ..=y1 / HIZ {
            for txi in x0 / HIZ..=x1 / HIZ {
                let k = ty * tx + txi;
                let mut far = sc.hiz[k];
                if far.is_nan() {
                    // A pixel's four samples are one f32x4: the lanes' maxima, then theirs.
                    let mut m = wide::f32x4::splat(f32::NEG_INFINITY);
                    let (d4, _) = sc.depth.as_chunks::<4>();
                    let cols = txi * HIZ..((txi + 1) * HIZ).min(bw);
                    for r in ty * HIZ..((ty + 1) * HIZ).min(win.rows) {
                        for d in &d4[r * bw + cols.start..r * bw + cols.end] {
                            m = m.fast_max(wide::f32x4::new(*d));
                        }
                    }
                    let l = m.to_array();
                    far = l[0].max(l[1]).max(l[2].max(l[3]));
                    sc.hiz[k] = far;
                }
                // An empty sample (∞) never hides anything.
                if near < far {
                    return false;
                }
            }
        }
        true
    }

    /// The one shade of an edge pixel inside a matte surface, from its lead triangle `t`
    /// (number `id`): the colour plane where the centre is inside it, else the vertices'
    /// light at the clamped barycentrics (not extrapolated).
    #[inline]
    fn one_shade(&self, t: &Tri, id: u32, px: usize, py: usize) -> Vec3A {
        let b = t.bary(px, py);
        if b.iter().all(|&b| b >= 0.0) {
            self.plane_lit(t, id, px, py)
        } else {
            self.lit_at(t, t.bary_clamped(px, py))
        }
    }

    /// A matte triangle's lit colour at the centre of pixel (`px`, `py`), from its plane.
    #[inline]
    fn plane_lit(&self, t: &Tri, id: u32, px: usize, py: usize) -> Vec3A {
        let [c0, du, dv] = self.lit_plane[id as usize];
        c0 + du * (px as f32 - t.minx as f32) + dv * (py as f32 - t.miny as f32)
    }

    /// Shade all queued jobs into the accumulator: 8 at a time with studio lights.
    pub(super) fn run_jobs(&self, sc: &mut Scratch) {
        let Scratch { jobs, lit, acc, .. } = sc;
        match &self.lights {
            Some(l) => {
                // Matte surfaces interpolate their vertex colours; the rest is lit here.
                lit.clear();
                for j in jobs.iter() {
                    let t = &self.tris[j.tri as usize];
                    if t.matte {
                        acc[j.px as usize] += Vec3::from(self.lit_at(t, j.b)) * j.weight;
                    } else {
                        lit.push(*j);
                    }
                }
                for chunk in lit.chunks(8) {
                    let c = self.shade8(l, chunk);
                    for (j, c) in chunk.iter().zip(c) {
                        acc[j.px as usize] += c * j.weight;
                    }
                }
            }
            None => {
                for j in jobs.iter() {
                    let t = &self.tris[j.tri as usize];
                    acc[j.px as usize] += self.shade_lambert(t, j.tri as usize, j.b) * j.weight;
                }
            }
        }
    }

    /// Studio lighting (key, fill and rim, wrapped diffuse, gloss specular) for up to 8 jobs at
    /// once in SIMD lanes; the attribute gather stays scalar.
    pub(super) fn shade8(&self, l: &LightsA, jobs: &[Job]) -> [Vec3; 8] {
        let mut a = [[0f32; 8]; 10];
        for (k, j) in jobs.iter().enumerate() {
            let (n, pos, alb, gloss) = self.interp(&self.tris[j.tri as usize], j.tri as usize, j.b);
            pack(&mut a, k, n, self.eye - pos, alb, gloss);
        }
        light8(l, &a)
    }
}
