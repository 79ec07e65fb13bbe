//! The vertex stage: transform and project, cull, clip at the near plane, set up triangles.

use super::*;

/// A triangle ready for rasterization.
#[derive(Debug, Clone, Copy)]
pub(super) struct Tri {
    // Screen fixed point (1/256 px), within the guard band of ±10⁶ px (i32; widened to
    // i64 for the edge functions). A frame's triangles are read again and again by coverage
    // and the resolve: the smaller they are, the more of them stay in cache.
    pub(super) x: [i32; 3],
    pub(super) y: [i32; 3],
    pub(super) z: [f32; 3],
    pub(super) inv_w: [f32; 3],
    // Attribute slots into the vertex arrays.
    pub(super) v: [u32; 3],
    /// Lit per vertex (matte, untextured, studio lights): pixels interpolate `Varying::lit`.
    pub(super) matte: bool,
    /// Drawn after the rest of its strip, and only where the rest does not hide it
    /// ([`MeshRef::late`]).
    pub(super) late: bool,
    /// The source triangle (its index among all the frame's meshes' triangles), for the
    /// visibility carried to the next frame.
    pub(super) src: u32,
    /// Screen barycentrics as planes over pixel centres relative to (`minx`, `miny`):
    /// `b_j = p[j][0]·u + p[j][1]·v + p[j][2]` (float: only shading reads them).
    pub(super) plane: [[f32; 3]; 3],
    pub(super) minx: i32,
    pub(super) maxx: i32,
    pub(super) miny: i32,
    pub(super) maxy: i32,
}

impl Tri {
    /// Vertex x in fixed point.
    #[inline]
    pub(super) fn xs(&self) -> [i64; 3] {
        self.x.map(i64::from)
    }

    /// Vertex y in fixed point.
    #[inline]
    pub(super) fn ys(&self) -> [i64; 3] {
        self.y.map(i64::from)
    }

    /// Barycentrics at the centre of pixel (`px`, `py`), unclamped.
    #[inline]
    pub(super) fn bary(&self, px: usize, py: usize) -> [f32; 3] {
        let u = px as f32 - self.minx as f32;
        let v = py as f32 - self.miny as f32;
        self.plane.map(|p| p[0] * u + p[1] * v + p[2])
    }

    /// [`Tri::bary`] clamped into the triangle (centroid-like, so a triangle that covers only
    /// an edge sample is not extrapolated).
    #[inline]
    pub(super) fn bary_clamped(&self, px: usize, py: usize) -> [f32; 3] {
        let b = self.bary(px, py);
        if b[0] >= 0.0 && b[1] >= 0.0 && b[2] >= 0.0 {
            // The centre is inside: the three already sum to one.
            return b;
        }
        let b = b.map(|b| b.max(0.0));
        let s = b[0] + b[1] + b[2];
        if s > 0.0 {
            let k = 1.0 / s;
            [b[0] * k, b[1] * k, b[2] * k]
        } else {
            [1.0 / 3.0; 3]
        }
    }
}

/// Post-vertex-stage attributes.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Varying {
    // 16-byte SIMD vectors: interpolation and dot products are one instruction each.
    pub(super) pos: Vec3A,
    pub(super) normal: Vec3A,
    pub(super) color: Vec3A,
    pub(super) gloss: f32,
    pub(super) uv: Vec2,
}

/// Surfaces with all vertex gloss below this are lit per vertex (Gouraud): their highlight is
/// broad and faint (skin 0.08, hair 0.2, cloth 0.02), and a 640x480 face has triangles of
/// ~10 px, so the result is within 50 dB PSNR of per-pixel lighting (hair's sheen softens a
/// little) at a fraction of the cost. Lips, eyes and teeth (0.45–1.0) keep per-pixel highlights.
pub(super) const MATTE_GLOSS: f32 = 0.25;

/// `v / |v|` (or zero) with an inverse square root by bit trick and two Newton steps (relative
/// error < 5e-6), cheaper than sqrt + divide.
#[inline]
pub(super) fn unit(v: Vec3A) -> Vec3A {
    let l2 = v.dot(v);
    if l2 <= 1e-30 {
        return Vec3A::ZERO;
    }
    let mut y = f32::from_bits(0x5f37_59df - (l2.to_bits() >> 1));
    y *= 1.5 - 0.5 * l2 * y * y;
    y *= 1.5 - 0.5 * l2 * y * y;
    v * y
}

/// A vertex projected to the screen (only valid in front of the near plane).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Scr {
    pub(super) x: i64,
    pub(super) y: i64,
    pub(super) z: f32,
    pub(super) inv_w: f32,
}

/// Round to 1/256 px (half away from zero) without a libm call on baseline x86-64.
#[inline]
pub(super) fn to_fixed(v: f32) -> i64 {
    let f = v * SUB as f32;
    (if f >= 0.0 { f + 0.5 } else { f - 0.5 }) as i64
}

#[inline]
pub(super) fn project(c: Vec4, wf: f32, hf: f32) -> Scr {
    let iw = 1.0 / c.w;
    // NDC → pixels, y down; clamp to a guard band so fixed point cannot overflow.
    let sx = ((c.x * iw * 0.5 + 0.5) * wf).clamp(-1.0e6, 1.0e6);
    let sy = ((0.5 - c.y * iw * 0.5) * hf).clamp(-1.0e6, 1.0e6);
    Scr {
        x: to_fixed(sx),
        y: to_fixed(sy),
        z: c.z * iw,
        inv_w: iw,
    }
}

/// A triangle crossing the near plane: its vertex slots and its source triangle.
pub(super) type Pending = ([u32; 3], u32);

/// What `setup` gives: the triangles, those left for `clip_near`, and the counts.
pub(super) type Setup = (Vec<Tri>, Vec<Pending>, RenderStats);

/// Which of a run of source triangles are drawn late.
#[derive(Clone, Copy)]
pub(super) struct Lateness<'a> {
    /// The mesh's per-vertex flags ([`MeshRef::late`]).
    pub(super) flags: Option<&'a [bool]>,
    /// The source index of the run's first triangle.
    pub(super) first: u32,
    /// Per source triangle, whether it showed last frame (none: no history).
    pub(super) shown: Option<&'a [bool]>,
}

impl Renderer {
    /// Cull and emit screen-space triangles; those crossing the near plane are returned for
    /// `clip_near`.
    pub(super) fn setup(
        &self,
        indices: &[u32],
        base: u32,
        clip: &[Vec4],
        scr: &[Scr],
        matte: Option<&[Varying]>,
        late: Lateness<'_>,
    ) -> Setup {
        let mut out = Vec::with_capacity(indices.len() / 6);
        let mut pending = Vec::new();
        let mut stats = RenderStats::default();
        for (k, t) in indices.chunks_exact(3).enumerate() {
            stats.submitted += 1;
            let src = late.first + k as u32;
            let t0 = t[0];
            let v = [t[0] + base, t[1] + base, t[2] + base];
            let c = [
                clip[v[0] as usize],
                clip[v[1] as usize],
                clip[v[2] as usize],
            ];
            // Inside the near plane when z > −w.
            let inside = c.map(|p| p.z + p.w > 0.0);
            if inside.iter().all(|&b| !b) {
                stats.culled += 1;
                continue;
            }
            // Trivial reject against the side planes.
            if c.iter().all(|p| p.x > p.w)
                || c.iter().all(|p| p.x < -p.w)
                || c.iter().all(|p| p.y > p.w)
                || c.iter().all(|p| p.y < -p.w)
            {
                stats.culled += 1;
                continue;
            }
            if inside.iter().all(|&b| b) {
                let n = out.len();
                self.emit(v, scr, matte, &mut out, &mut stats);
                if let Some(t) = out.get_mut(n) {
                    t.src = src;
                    // Drawn late: a hidden part, or a triangle no sample showed last frame
                    // (most stay behind what hid them: hair over the scalp, the chin over the
                    // neck), so the late test skips them rather than rasterizing them.
                    t.late = late.flags.is_some_and(|l| l[t0 as usize])
                        || late
                            .shown
                            .is_some_and(|s| !s.get(src as usize).copied().unwrap_or(true));
                }
            } else {
                pending.push((v, src));
            }
        }
        (out, pending, stats)
    }

    /// Sutherland–Hodgman against z = −w; new vertices are appended to the arrays.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn clip_near(
        &self,
        pending: &[Pending],
        clip: &mut Vec<Vec4>,
        scr: &mut Vec<Scr>,
        vary: &mut Vec<Varying>,
        matte: bool,
        out: &mut Vec<Tri>,
        stats: &mut RenderStats,
    ) {
        let (wf, hf) = (self.width as f32, self.height as f32);
        for &(v, src) in pending {
            let mut poly: Vec<u32> = Vec::with_capacity(4);
            for k in 0..3 {
                let (a, b) = (v[k], v[(k + 1) % 3]);
                let (ca, cb) = (clip[a as usize], clip[b as usize]);
                let (da, db) = (ca.z + ca.w, cb.z + cb.w);
                if da > 0.0 {
                    poly.push(a);
                }
                if (da > 0.0) != (db > 0.0) {
                    let s = da / (da - db);
                    let va = vary[a as usize];
                    let vb = vary[b as usize];
                    let c = ca.lerp(cb, s);
                    clip.push(c);
                    scr.push(project(c, wf, hf));
                    vary.push(Varying {
                        pos: va.pos.lerp(vb.pos, s),
                        normal: va.normal.lerp(vb.normal, s),
                        color: va.color.lerp(vb.color, s),
                        gloss: va.gloss + (vb.gloss - va.gloss) * s,
                        uv: va.uv.lerp(vb.uv, s),
                    });
                    poly.push(clip.len() as u32 - 1);
                }
            }
            for k in 1..poly.len().saturating_sub(1) {
                stats.clipped += 1;
                let matte = matte.then_some(&vary[..]);
                let n = out.len();
                self.emit([poly[0], poly[k], poly[k + 1]], scr, matte, out, stats);
                if let Some(t) = out.get_mut(n) {
                    t.src = src;
                }
            }
        }
    }

    /// `matte`: the varyings, when this mesh may be lit per vertex.
    pub(super) fn emit(
        &self,
        v: [u32; 3],
        scr: &[Scr],
        matte: Option<&[Varying]>,
        out: &mut Vec<Tri>,
        stats: &mut RenderStats,
    ) {
        let q = v.map(|i| scr[i as usize]);
        let x = q.map(|s| s.x);
        let y = q.map(|s| s.y);
        let z = q.map(|s| s.z);
        let inv_w = q.map(|s| s.inv_w);
        // Twice the signed area; with y down, counter-clockwise front faces are negative.
        let area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
        if area == 0 || (self.cull_back && area > 0) {
            stats.culled += 1;
            return;
        }
        let (mut v, mut x, mut y, mut z, mut inv_w) = (v, x, y, z, inv_w);
        if area > 0 {
            // Back face kept (culling off): swap to the front-face winding.
            v.swap(1, 2);
            x.swap(1, 2);
            y.swap(1, 2);
            z.swap(1, 2);
            inv_w.swap(1, 2);
        }
        let minx = ((*x.iter().min().unwrap_or(&0)) >> 8).max(0) as i32;
        let maxx = ((*x.iter().max().unwrap_or(&0)) >> 8).min(self.width as i64 - 1) as i32;
        let miny = ((*y.iter().min().unwrap_or(&0)) >> 8).max(0) as i32;
        let maxy = ((*y.iter().max().unwrap_or(&0)) >> 8).min(self.height as i64 - 1) as i32;
        if minx > maxx || miny > maxy {
            stats.culled += 1;
            return;
        }
        let mut t = Tri {
            x: x.map(|v| v as i32),
            y: y.map(|v| v as i32),
            z,
            inv_w,
            v,
            plane: [[0.0; 3]; 3],
            late: false,
            src: 0,
            matte: matte.is_some_and(|va| {
                v.iter()
                    .all(|&i| va.get(i as usize).is_some_and(|a| a.gloss < MATTE_GLOSS))
            }),
            minx,
            maxx,
            miny,
            maxy,
        };
        // The same edges the coverage test uses, as float planes over pixel centres.
        let inv_area = 1.0 / area.abs() as f64;
        let (cx, cy) = (minx as i64 * SUB + CENTRE.0, miny as i64 * SUB + CENTRE.1);
        t.plane = Ctx::edges(&t).map(|e| {
            [
                (e.a * SUB) as f64 * inv_area,
                (e.b * SUB) as f64 * inv_area,
                e.at(cx, cy) as f64 * inv_area,
            ]
            .map(|v| v as f32)
        });
        out.push(t);
    }
}
