//! Coverage: edge functions in 8-bit sub-pixel fixed point, 1x and 4x samples with depth,
//! and the i32x4 path for small triangles.

use super::*;

impl Ctx<'_> {
    pub(super) fn edges(t: &Tri) -> [Edge; 3] {
        let (x, y) = (t.xs(), t.ys());
        [
            Edge::new(x[1], y[1], x[2], y[2]),
            Edge::new(x[2], y[2], x[0], y[0]),
            Edge::new(x[0], y[0], x[1], y[1]),
        ]
    }

    /// One sample per pixel at the centre (the benchmark path).
    pub(super) fn raster1(&self, t: &Tri, ti: u32, win: &Win, sc: &mut Scratch) {
        let (x, y) = (t.xs(), t.ys());
        if !spans_sample(&x, CENTRE.0, SUB) || !spans_sample(&y, CENTRE.1, SUB) {
            return;
        }
        let e = Self::edges(t);
        let area = (e[0].at(x[0], y[0])) as f32;
        if area <= 0.0 {
            return;
        }
        let inv_area = 1.0 / area;
        let ys = (t.miny as usize).max(win.y0);
        let ye = (t.maxy as usize).min(win.y0 + win.rows - 1);
        let xs = t.minx as i64;
        let (d0, d1, d2) = (e[0].a * SUB, e[1].a * SUB, e[2].a * SUB);
        for py in ys..=ye {
            let sy = py as i64 * SUB + CENTRE.1;
            let sx = xs * SUB + CENTRE.0;
            let mut w0 = e[0].at(sx, sy);
            let mut w1 = e[1].at(sx, sy);
            let mut w2 = e[2].at(sx, sy);
            let drow = (py - win.y0) * win.bw;
            for px in t.minx as usize..=t.maxx as usize {
                if (w0 | w1 | w2) >= 0 {
                    let b0 = w0 as f32 * inv_area;
                    let b1 = w1 as f32 * inv_area;
                    let b2 = w2 as f32 * inv_area;
                    let z = b0 * t.z[0] + b1 * t.z[1] + b2 * t.z[2];
                    let di = drow + px - win.x0;
                    if z < sc.depth[di] && z >= -1.0 {
                        sc.depth[di] = z;
                        sc.id[di] = ti;
                        sc.bary[di] = [b0, b1];
                    }
                }
                w0 += d0;
                w1 += d1;
                w2 += d2;
            }
        }
    }

    /// Four samples per pixel (rotated grid); shading happens at the resolve (MSAA).
    #[inline(never)]
    pub(super) fn raster4(&self, t: &Tri, ti: u32, win: &Win, sc: &mut Scratch) {
        // Every 4× sample sits on x ≡ 32 and y ≡ 32 (mod 64) sub-pixels: a triangle whose box
        // holds no such column or row covers nothing (common for sub-pixel triangles).
        let (x, y) = (t.xs(), t.ys());
        if !spans_sample(&x, 32, 64) || !spans_sample(&y, 32, 64) {
            return;
        }
        let e = Self::edges(t);
        let area = (e[0].at(x[0], y[0])) as f32;
        if area <= 0.0 {
            return;
        }
        let ext = |v: &[i64; 3]| v[0].max(v[1]).max(v[2]) - v[0].min(v[1]).min(v[2]);
        if self.small_tris && ext(&x) <= SMALL_TRI && ext(&y) <= SMALL_TRI {
            self.raster4_small(t, ti, &e, area, win, sc);
            return;
        }
        let inv_area = 1.0 / area;
        let ys = (t.miny as usize).max(win.y0);
        let ye = (t.maxy as usize).min(win.y0 + win.rows - 1);
        // Edge values at each sample, relative to the pixel corner (incremental evaluation).
        let off = |ox: i64, oy: i64| [0, 1, 2].map(|k| e[k].a * ox + e[k].b * oy);
        let soff = MSAA4.map(|(ox, oy)| off(ox, oy));
        let step = [e[0].a * SUB, e[1].a * SUB, e[2].a * SUB];
        let hi = [0, 1, 2].map(|j| soff.iter().map(|o| o[j]).max().unwrap_or(0));
        let lo = [0, 1, 2].map(|j| soff.iter().map(|o| o[j]).min().unwrap_or(0));
        let zs = t.z.map(|z| z * inv_area);
        for py in ys..=ye {
            let row = (py - win.y0) * win.bw;
            let by = py as i64 * SUB;
            let bx = t.minx as i64 * SUB;
            let mut w = [e[0].at(bx, by), e[1].at(bx, by), e[2].at(bx, by)];
            for px in t.minx as usize..=t.maxx as usize {
                let base = w;
                w = [w[0] + step[0], w[1] + step[1], w[2] + step[2]];
                // Whole-pixel tests first: no sample inside, or all four inside.
                if (0..3).any(|j| base[j] + hi[j] < 0) {
                    continue;
                }
                let all_in = (0..3).all(|j| base[j] + lo[j] >= 0);
                let pi = (row + px - win.x0) * 4;
                for (k, o) in soff.iter().enumerate() {
                    let ws = [base[0] + o[0], base[1] + o[1], base[2] + o[2]];
                    if all_in || (ws[0] | ws[1] | ws[2]) >= 0 {
                        // The same expression as the small-triangle path, lane by lane.
                        let z =
                            (ws[0] as f32 * zs[0] + ws[1] as f32 * zs[1]) + ws[2] as f32 * zs[2];
                        if z < sc.depth[pi + k] && z >= -1.0 {
                            sc.depth[pi + k] = z;
                            sc.id[pi + k] = ti;
                        }
                    }
                }
            }
        }
    }

    /// [`Ctx::raster4`] for triangles at most [`SMALL_TRI`] sub-pixels across (nearly all of
    /// a face): every edge value in the box fits in an i32, so the four samples of a pixel are
    /// tested as one i32x4 per edge and depth-tested as one f32x4; each row only visits the
    /// pixels between the edges (a conservative span from the edge slopes), not the whole box.
    /// Same integer tests and depth formula as the general path: identical output.
    pub(super) fn raster4_small(
        &self,
        t: &Tri,
        ti: u32,
        e: &[Edge; 3],
        area: f32,
        win: &Win,
        sc: &mut Scratch,
    ) {
        use wide::{f32x4, i32x4};
        let step = [e[0].a * SUB, e[1].a * SUB, e[2].a * SUB];
        // The area's and the three steps' reciprocals in one division: a triangle is set up
        // once per strip it reaches (~9k times a frame). `divps` rounds as `/` does.
        let lanes = [step[0] as f32, step[1] as f32, step[2] as f32, area];
        let inv =
            (f32x4::ONE / f32x4::new(lanes.map(|v| if v == 0.0 { 1.0 } else { v }))).to_array();
        let inv_area = inv[3];
        let ys = (t.miny as usize).max(win.y0);
        let ye = (t.maxy as usize).min(win.y0 + win.rows - 1);
        if ys > ye {
            return;
        }
        // Per edge, the sample offsets relative to the pixel corner (exact in i32: |a|, |b| are
        // at most SMALL_TRI and the offsets below one pixel).
        let soff: [i32x4; 3] = std::array::from_fn(|j| {
            i32x4::new(MSAA4.map(|(ox, oy)| (e[j].a * ox + e[j].b * oy) as i32))
        });
        let hi = soff.map(|o| o.reduce_max() as i64);
        // Depth is affine on screen: z = Σ e_j·z_j / area at each sample.
        let zs = t.z.map(|z| f32x4::splat(z * inv_area));
        let stepv = step.map(|s| i32x4::splat(s as i32));
        // Reciprocal steps for the span: pixels where base + hi ≥ 0 for every edge. An edge
        // stepping down bounds the span's end at ⌈need/step⌉ = −⌊need·(−1/step)⌋, so its lane
        // holds −1/step and every lane is floored alike, the three in one SIMD conversion
        // (three scalar floors a row cost ~4 % of a 640x480 frame).
        let inv_lane = f32x4::new(
            [0, 1, 2, 3].map(|j| match step.get(j).copied().unwrap_or(0) {
                s if s > 0 => inv[j],
                s if s < 0 => -inv[j],
                _ => 0.0,
            }),
        );
        let (minx, maxx) = (t.minx as i64, t.maxx as i64);
        let neg1 = i32x4::splat(-1);
        let z_floor = f32x4::splat(-1.0);
        let idv = i32x4::splat(ti as i32);
        let (depth, _) = sc.depth.as_chunks_mut::<4>();
        let (ids, _) = sc.id.as_chunks_mut::<4>();
        let row_step = [e[0].b * SUB, e[1].b * SUB, e[2].b * SUB];
        let by = ys as i64 * SUB;
        let mut next_e = [
            e[0].at(minx * SUB, by),
            e[1].at(minx * SUB, by),
            e[2].at(minx * SUB, by),
        ];
        for py in ys..=ye {
            let row_e = next_e;
            next_e = [0, 1, 2].map(|j| row_e[j] + row_step[j]);
            // Conservative span [d0, d1] in pixels from minx (the exact test below decides).
            let need = [0, 1, 2].map(|j| -(row_e[j] + hi[j])); // step·d ≥ need
            let f = floor_i32x4(
                f32x4::new([need[0] as f32, need[1] as f32, need[2] as f32, 0.0]) * inv_lane,
            )
            .to_array();
            let (mut d0, mut d1) = (0i64, maxx - minx);
            for j in 0..3 {
                match step[j].signum() {
                    1 => d0 = d0.max(f[j] as i64),
                    -1 => d1 = d1.min(-(f[j] as i64)),
                    _ if need[j] > 0 => d1 = -1,
                    _ => {}
                }
            }
            if d0 > d1 {
                continue;
            }
            let row = (py - win.y0) * win.bw;
            // Edge values at the four samples of the first pixel, stepped a pixel at a time.
            let mut ev: [i32x4; 3] =
                std::array::from_fn(|j| i32x4::splat((row_e[j] + step[j] * d0) as i32) + soff[j]);
            for px in minx + d0..=minx + d1 {
                let [e0, e1, e2] = ev;
                ev = [e0 + stepv[0], e1 + stepv[1], e2 + stepv[2]];
                // Branch-free: inside the span, the coverage and depth tests are each taken
                // or not about as often as not (overdraw), and a mispredicted branch cost more
                // than the stores it would skip.
                let cov = (e0 | e1 | e2).simd_gt(neg1);
                let zv = (e0.round_float() * zs[0] + e1.round_float() * zs[1])
                    + e2.round_float() * zs[2];
                let pi = row + px as usize - win.x0;
                let dv = f32x4::new(depth[pi]);
                let pass =
                    bytemuck::cast::<i32x4, f32x4>(cov) & zv.simd_lt(dv) & zv.simd_ge(z_floor);
                depth[pi] = pass.select(zv, dv).to_array();
                let old = bytemuck::cast::<[u32; 4], i32x4>(ids[pi]);
                ids[pi] = bytemuck::cast(pass.select(idv, old));
            }
        }
    }
}

/// ⌊v⌋ lane by lane in one truncation (SSE2 has no `roundps`), for |v| < 2³¹ (the span's
/// bounds are at most 2·65² pixels away: see [`SMALL_TRI`]).
#[inline]
pub(super) fn floor_i32x4(v: wide::f32x4) -> wide::i32x4 {
    use wide::{f32x4, i32x4};
    let v = v
        .fast_max(f32x4::splat(-2.0e9))
        .fast_min(f32x4::splat(2.0e9));
    let t = v.fast_trunc_int();
    // The truncation rounded a negative non-integer up: one less (the mask is −1 there).
    t + bytemuck::cast::<f32x4, i32x4>(t.round_float().simd_gt(v))
}
