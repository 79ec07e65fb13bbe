//! Vertex stage, near-plane clipping, culling, strip binning, rasterization, shading, resolve.

use crate::color::SrgbLut;
use crate::texture::Texture;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use std::sync::Mutex;

/// Sub-pixel precision: 8 bits.
const SUB: i64 = 256;
/// Rows per strip (the unit of parallel work).
const STRIP: usize = 16;
/// 4× rotated-grid sample offsets inside a pixel (in 1/256 px).
const MSAA4: [(i64, i64); 4] = [(96, 32), (224, 96), (32, 160), (160, 224)];
const CENTRE: (i64, i64) = (128, 128);

/// Rendering refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// Width or height is zero or too large.
    #[error("frame size {0}x{1} is not drawable (1..=8192 each)")]
    BadSize(usize, usize),
    /// Only 1 or 4 samples per pixel are supported.
    #[error("{0} samples per pixel is not supported (use 1 or 4)")]
    BadSamples(usize),
    /// Attribute arrays disagree.
    #[error("mesh attribute `{0}` has {1} entries, expected {2}")]
    BadMesh(&'static str, usize, usize),
    /// An index points past the vertices.
    #[error("triangle index {0} is out of range ({1} vertices)")]
    BadIndex(u32, usize),
}

/// A perspective camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// World → view.
    pub view: Mat4,
    /// View → clip (OpenGL convention).
    pub proj: Mat4,
    /// Eye position in world space.
    pub eye: Vec3,
}

impl Camera {
    /// Look from `eye` at `target`, vertical field of view `fov_y` (radians).
    pub fn look_at(eye: Vec3, target: Vec3, fov_y: f32, aspect: f32, near: f32, far: f32) -> Self {
        Self {
            view: Mat4::look_at_rh(eye, target, Vec3::Y),
            proj: Mat4::perspective_rh_gl(fov_y, aspect, near, far),
            eye,
        }
    }
}

/// A directional light: `dir` points from the surface toward the light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Unit direction toward the light.
    pub dir: Vec3,
    /// Linear RGB intensity.
    pub color: Vec3,
}

/// Three-point studio lighting plus a sky/ground ambient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lights {
    /// Main light.
    pub key: Light,
    /// Softer opposite light.
    pub fill: Light,
    /// Back light that outlines the silhouette.
    pub rim: Light,
    /// Ambient from above.
    pub sky: Vec3,
    /// Ambient from below.
    pub ground: Vec3,
}

impl Default for Lights {
    fn default() -> Self {
        Self {
            key: Light {
                dir: Vec3::new(-0.45, 0.55, 0.7).normalize(),
                color: Vec3::new(1.0, 0.96, 0.9) * 1.05,
            },
            fill: Light {
                dir: Vec3::new(0.7, 0.1, 0.6).normalize(),
                color: Vec3::new(0.55, 0.62, 0.75) * 0.45,
            },
            rim: Light {
                dir: Vec3::new(0.3, 0.6, -0.75).normalize(),
                color: Vec3::new(1.0, 0.95, 0.9) * 0.8,
            },
            sky: Vec3::new(0.22, 0.24, 0.28),
            ground: Vec3::new(0.10, 0.08, 0.07),
        }
    }
}

/// How pixels are lit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shading {
    /// ambient + Lambert from one light (the benchmark workload).
    Lambert {
        /// Unit direction toward the light.
        dir: Vec3,
        /// Ambient term.
        ambient: f32,
    },
    /// Key, fill and rim with wrapped diffuse and a soft specular scaled by per-vertex gloss.
    Studio(Lights),
}

/// What is behind the model.
#[derive(Debug, Clone)]
pub enum Background {
    /// One colour (linear RGB).
    Solid(Vec3),
    /// Vertical gradient top → bottom (linear RGB).
    Gradient(Vec3, Vec3),
    /// An image stretched over the frame.
    Image(Texture),
}

/// Borrowed mesh data to draw.
#[derive(Debug, Clone, Copy)]
pub struct MeshRef<'a> {
    /// Positions (world or model, see `model`).
    pub positions: &'a [Vec3],
    /// Unit normals.
    pub normals: &'a [Vec3],
    /// Linear RGB albedo per vertex.
    pub colors: &'a [Vec3],
    /// Specular strength per vertex (Studio shading), or none.
    pub gloss: Option<&'a [f32]>,
    /// Texture coordinates, if textured.
    pub uvs: Option<&'a [Vec2]>,
    /// Texture modulating the vertex colour.
    pub texture: Option<&'a Texture>,
    /// Triangles, counter-clockwise when front-facing.
    pub indices: &'a [u32],
    /// Model → world.
    pub model: Mat4,
}

/// An RGBA8 sRGB image.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Frame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major RGBA, sRGB-encoded, alpha 255.
    pub rgba: Vec<u8>,
}

/// Counters of the last frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Triangles submitted.
    pub submitted: usize,
    /// Triangles removed by back-face or zero-area culling.
    pub culled: usize,
    /// Triangles produced by near-plane clipping.
    pub clipped: usize,
    /// Triangles rasterized.
    pub drawn: usize,
}

/// Frame settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Renderer {
    width: usize,
    height: usize,
    samples: usize,
    threads: usize,
    /// Whether back faces are removed.
    pub cull_back: bool,
}

/// A triangle ready for rasterization.
#[derive(Debug, Clone, Copy)]
struct Tri {
    // Screen fixed point (1/256 px).
    x: [i64; 3],
    y: [i64; 3],
    z: [f32; 3],
    inv_w: [f32; 3],
    // Attribute slots into the vertex arrays.
    v: [u32; 3],
    minx: i32,
    maxx: i32,
    miny: i32,
    maxy: i32,
}

/// Post-vertex-stage attributes.
#[derive(Debug, Clone, Copy, Default)]
struct Varying {
    pos: Vec3,
    normal: Vec3,
    color: Vec3,
    gloss: f32,
    uv: Vec2,
}

impl Renderer {
    /// A renderer for `width`×`height` with 1 or 4 samples per pixel on `threads` threads.
    pub fn new(
        width: usize,
        height: usize,
        samples: usize,
        threads: usize,
    ) -> Result<Self, RenderError> {
        if width == 0 || height == 0 || width > 8192 || height > 8192 {
            return Err(RenderError::BadSize(width, height));
        }
        if samples != 1 && samples != 4 {
            return Err(RenderError::BadSamples(samples));
        }
        Ok(Self {
            width,
            height,
            samples,
            threads: threads.max(1),
            cull_back: true,
        })
    }

    /// Frame width.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Frame height.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Draw meshes over a background into a new frame.
    pub fn render(
        &self,
        camera: &Camera,
        meshes: &[MeshRef<'_>],
        shading: &Shading,
        background: &Background,
    ) -> Result<(Frame, RenderStats), RenderError> {
        let mut frame = Frame {
            width: self.width,
            height: self.height,
            rgba: vec![0; self.width * self.height * 4],
        };
        let stats = self.render_into(camera, meshes, shading, background, &mut frame)?;
        Ok((frame, stats))
    }

    /// Draw into an existing frame (reused between frames to avoid allocation).
    pub fn render_into(
        &self,
        camera: &Camera,
        meshes: &[MeshRef<'_>],
        shading: &Shading,
        background: &Background,
        frame: &mut Frame,
    ) -> Result<RenderStats, RenderError> {
        frame.width = self.width;
        frame.height = self.height;
        frame.rgba.resize(self.width * self.height * 4, 0);
        let mut vary: Vec<Varying> = Vec::new();
        let mut clip: Vec<Vec4> = Vec::new();
        let mut tris: Vec<Tri> = Vec::new();
        let mut stats = RenderStats::default();
        let textured = meshes.iter().any(|m| m.texture.is_some());
        let mut tex_of: Vec<Option<&Texture>> = Vec::new();
        for m in meshes {
            let n = m.positions.len();
            for (name, len) in [("normals", m.normals.len()), ("colors", m.colors.len())] {
                if len != n {
                    return Err(RenderError::BadMesh(name, len, n));
                }
            }
            if let Some(g) = m.gloss {
                if g.len() != n {
                    return Err(RenderError::BadMesh("gloss", g.len(), n));
                }
            }
            if let Some(u) = m.uvs {
                if u.len() != n {
                    return Err(RenderError::BadMesh("uvs", u.len(), n));
                }
            }
            if let Some(&bad) = m.indices.iter().find(|&&i| i as usize >= n) {
                return Err(RenderError::BadIndex(bad, n));
            }
            let base = vary.len() as u32;
            let vp = camera.proj * camera.view * m.model;
            let nm = Mat3::from_mat4(m.model).inverse().transpose();
            vary.reserve(n);
            clip.reserve(n);
            for i in 0..n {
                let p = m.positions[i];
                clip.push(vp * p.extend(1.0));
                vary.push(Varying {
                    pos: m.model.transform_point3(p),
                    normal: nm * m.normals[i],
                    color: m.colors[i],
                    gloss: m.gloss.map_or(0.0, |g| g[i]),
                    uv: m.uvs.map_or(Vec2::ZERO, |u| u[i]),
                });
            }
            let first_tri = tris.len();
            self.setup(m.indices, base, &mut clip, &mut vary, &mut tris, &mut stats);
            if textured {
                tex_of.resize(first_tri, None);
                tex_of.resize(tris.len(), m.texture);
            }
        }
        stats.drawn = tris.len();
        // Bin triangles by strip.
        let strips = self.height.div_ceil(STRIP);
        let mut bins: Vec<Vec<u32>> = vec![Vec::new(); strips];
        for (i, t) in tris.iter().enumerate() {
            let s0 = t.miny as usize / STRIP;
            let s1 = t.maxy as usize / STRIP;
            for b in &mut bins[s0..=s1.min(strips - 1)] {
                b.push(i as u32);
            }
        }
        let ctx = Ctx {
            w: self.width,
            h: self.height,
            samples: self.samples,
            tris: &tris,
            vary: &vary,
            tex_of: &tex_of,
            shading,
            background,
            eye: camera.eye,
            lut: SrgbLut::shared(),
        };
        let row_bytes = self.width * 4;
        if self.threads <= 1 {
            let mut scratch = Scratch::default();
            for (s, chunk) in frame.rgba.chunks_mut(row_bytes * STRIP).enumerate() {
                ctx.strip(s, &bins[s], chunk, &mut scratch);
            }
        } else {
            let jobs = Mutex::new(frame.rgba.chunks_mut(row_bytes * STRIP).enumerate());
            std::thread::scope(|sc| {
                for _ in 0..self.threads.min(strips) {
                    sc.spawn(|| {
                        let mut scratch = Scratch::default();
                        loop {
                            let job = match jobs.lock() {
                                Ok(mut it) => it.next(),
                                Err(_) => None,
                            };
                            let Some((s, chunk)) = job else { break };
                            ctx.strip(s, &bins[s], chunk, &mut scratch);
                        }
                    });
                }
            });
        }
        Ok(stats)
    }

    /// Clip against the near plane, project, cull, and emit screen-space triangles.
    fn setup(
        &self,
        indices: &[u32],
        base: u32,
        clip: &mut Vec<Vec4>,
        vary: &mut Vec<Varying>,
        out: &mut Vec<Tri>,
        stats: &mut RenderStats,
    ) {
        let (wf, hf) = (self.width as f32, self.height as f32);
        for t in indices.chunks_exact(3) {
            stats.submitted += 1;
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
                self.emit(v, clip, wf, hf, out, stats);
                continue;
            }
            // Sutherland–Hodgman against z = −w, new vertices appended to the arrays.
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
                    clip.push(ca.lerp(cb, s));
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
                self.emit([poly[0], poly[k], poly[k + 1]], clip, wf, hf, out, stats);
            }
        }
    }

    fn emit(
        &self,
        v: [u32; 3],
        clip: &[Vec4],
        wf: f32,
        hf: f32,
        out: &mut Vec<Tri>,
        stats: &mut RenderStats,
    ) {
        let mut x = [0i64; 3];
        let mut y = [0i64; 3];
        let mut z = [0f32; 3];
        let mut inv_w = [0f32; 3];
        for k in 0..3 {
            let c = clip[v[k] as usize];
            let iw = 1.0 / c.w;
            // NDC → pixels, y down; clamp to a guard band so fixed point cannot overflow.
            let sx = ((c.x * iw * 0.5 + 0.5) * wf).clamp(-1.0e6, 1.0e6);
            let sy = ((0.5 - c.y * iw * 0.5) * hf).clamp(-1.0e6, 1.0e6);
            x[k] = (sx * SUB as f32).round() as i64;
            y[k] = (sy * SUB as f32).round() as i64;
            z[k] = c.z * iw;
            inv_w[k] = iw;
        }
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
        out.push(Tri {
            x,
            y,
            z,
            inv_w,
            v,
            minx,
            maxx,
            miny,
            maxy,
        });
    }
}

#[derive(Default)]
struct Scratch {
    color: Vec<Vec3>,
    depth: Vec<f32>,
}

struct Ctx<'a> {
    w: usize,
    h: usize,
    samples: usize,
    tris: &'a [Tri],
    vary: &'a [Varying],
    tex_of: &'a [Option<&'a Texture>],
    shading: &'a Shading,
    background: &'a Background,
    eye: Vec3,
    lut: &'static SrgbLut,
}

/// Edge function setup: E(X, Y) = A·X + B·Y + C ≥ 0 inside (after the top-left bias).
#[derive(Clone, Copy)]
struct Edge {
    a: i64,
    b: i64,
    c: i64,
}

impl Edge {
    fn new(x0: i64, y0: i64, x1: i64, y1: i64) -> Self {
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
    fn at(&self, x: i64, y: i64) -> i64 {
        self.a * x + self.b * y + self.c
    }
}

impl Ctx<'_> {
    fn background(&self, x: usize, y: usize) -> Vec3 {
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

    fn strip(&self, s: usize, bin: &[u32], out: &mut [u8], sc: &mut Scratch) {
        let y0 = s * STRIP;
        let rows = out.len() / (self.w * 4);
        let ns = self.samples;
        let n = self.w * rows * ns;
        sc.color.clear();
        sc.depth.clear();
        sc.depth.resize(n, f32::INFINITY);
        sc.color.reserve(n);
        for r in 0..rows {
            if let Background::Image(_) = self.background {
                for x in 0..self.w {
                    let bg = self.background(x, y0 + r);
                    sc.color.extend(std::iter::repeat_n(bg, ns));
                }
            } else {
                // Solid and gradient backgrounds are constant along a row.
                let bg = self.background(0, y0 + r);
                sc.color.extend(std::iter::repeat_n(bg, self.w * ns));
            }
        }
        for &ti in bin {
            let t = &self.tris[ti as usize];
            if ns == 1 {
                self.raster1(t, ti as usize, y0, rows, sc);
            } else {
                self.raster4(t, ti as usize, y0, rows, sc);
            }
        }
        // Resolve and encode.
        if ns == 1 {
            for (c, px) in sc.color.iter().zip(out.chunks_exact_mut(4)) {
                px[0] = self.lut.get(c.x);
                px[1] = self.lut.get(c.y);
                px[2] = self.lut.get(c.z);
                px[3] = 255;
            }
            return;
        }
        let inv = 1.0 / ns as f32;
        for (i, px) in out.chunks_exact_mut(4).enumerate() {
            let mut c = Vec3::ZERO;
            for k in 0..ns {
                c += sc.color[i * ns + k];
            }
            c *= inv;
            px[0] = self.lut.get(c.x);
            px[1] = self.lut.get(c.y);
            px[2] = self.lut.get(c.z);
            px[3] = 255;
        }
    }

    fn edges(t: &Tri) -> [Edge; 3] {
        [
            Edge::new(t.x[1], t.y[1], t.x[2], t.y[2]),
            Edge::new(t.x[2], t.y[2], t.x[0], t.y[0]),
            Edge::new(t.x[0], t.y[0], t.x[1], t.y[1]),
        ]
    }

    /// One sample per pixel (the fast path, also the benchmark path).
    fn raster1(&self, t: &Tri, ti: usize, y0: usize, rows: usize, sc: &mut Scratch) {
        let e = Self::edges(t);
        let area = (e[0].at(t.x[0], t.y[0])) as f32;
        if area <= 0.0 {
            return;
        }
        let inv_area = 1.0 / area;
        let ys = (t.miny as usize).max(y0);
        let ye = (t.maxy as usize).min(y0 + rows - 1);
        let xs = t.minx as i64;
        for py in ys..=ye {
            let sy = py as i64 * SUB + CENTRE.1;
            let sx = xs * SUB + CENTRE.0;
            let mut w0 = e[0].at(sx, sy);
            let mut w1 = e[1].at(sx, sy);
            let mut w2 = e[2].at(sx, sy);
            let (d0, d1, d2) = (e[0].a * SUB, e[1].a * SUB, e[2].a * SUB);
            let row = (py - y0) * self.w;
            for px in t.minx..=t.maxx {
                if (w0 | w1 | w2) >= 0 {
                    let b = [
                        w0 as f32 * inv_area,
                        w1 as f32 * inv_area,
                        w2 as f32 * inv_area,
                    ];
                    let z = b[0] * t.z[0] + b[1] * t.z[1] + b[2] * t.z[2];
                    let idx = row + px as usize;
                    if z < sc.depth[idx] && z >= -1.0 {
                        sc.depth[idx] = z;
                        sc.color[idx] = self.shade(t, ti, b);
                    }
                }
                w0 += d0;
                w1 += d1;
                w2 += d2;
            }
        }
    }

    /// Four samples per pixel; shading once per pixel at the centre (MSAA).
    fn raster4(&self, t: &Tri, ti: usize, y0: usize, rows: usize, sc: &mut Scratch) {
        let e = Self::edges(t);
        let area = (e[0].at(t.x[0], t.y[0])) as f32;
        if area <= 0.0 {
            return;
        }
        let inv_area = 1.0 / area;
        let ys = (t.miny as usize).max(y0);
        let ye = (t.maxy as usize).min(y0 + rows - 1);
        for py in ys..=ye {
            let row = (py - y0) * self.w;
            for px in t.minx..=t.maxx {
                let bx = px as i64 * SUB;
                let by = py as i64 * SUB;
                let mut covered = [false; 4];
                let mut zs = [0f32; 4];
                let mut any = false;
                for (k, &(ox, oy)) in MSAA4.iter().enumerate() {
                    let (sx, sy) = (bx + ox, by + oy);
                    let w = [e[0].at(sx, sy), e[1].at(sx, sy), e[2].at(sx, sy)];
                    if (w[0] | w[1] | w[2]) >= 0 {
                        let b = [
                            w[0] as f32 * inv_area,
                            w[1] as f32 * inv_area,
                            w[2] as f32 * inv_area,
                        ];
                        let z = b[0] * t.z[0] + b[1] * t.z[1] + b[2] * t.z[2];
                        let si = (row + px as usize) * 4 + k;
                        if z < sc.depth[si] && z >= -1.0 {
                            covered[k] = true;
                            zs[k] = z;
                            any = true;
                        }
                    }
                }
                if !any {
                    continue;
                }
                // Shade at the pixel centre, clamped into the triangle (centroid-like).
                let (sx, sy) = (bx + CENTRE.0, by + CENTRE.1);
                let w = [e[0].at(sx, sy), e[1].at(sx, sy), e[2].at(sx, sy)];
                let mut b = [w[0].max(0) as f32, w[1].max(0) as f32, w[2].max(0) as f32];
                let s = b[0] + b[1] + b[2];
                if s > 0.0 {
                    b = [b[0] / s, b[1] / s, b[2] / s];
                } else {
                    b = [1.0 / 3.0; 3];
                }
                let c = self.shade(t, ti, b);
                for k in 0..4 {
                    if covered[k] {
                        let si = (row + px as usize) * 4 + k;
                        sc.depth[si] = zs[k];
                        sc.color[si] = c;
                    }
                }
            }
        }
    }

    /// Perspective-correct attributes and lighting at screen barycentrics `b`.
    #[inline]
    fn shade(&self, t: &Tri, ti: usize, b: [f32; 3]) -> Vec3 {
        let p = [b[0] * t.inv_w[0], b[1] * t.inv_w[1], b[2] * t.inv_w[2]];
        let s = 1.0 / (p[0] + p[1] + p[2]);
        let p = [p[0] * s, p[1] * s, p[2] * s];
        let va = &self.vary[t.v[0] as usize];
        let vb = &self.vary[t.v[1] as usize];
        let vc = &self.vary[t.v[2] as usize];
        let n = (va.normal * p[0] + vb.normal * p[1] + vc.normal * p[2]).normalize_or_zero();
        let mut albedo = va.color * p[0] + vb.color * p[1] + vc.color * p[2];
        if let Some(Some(tex)) = self.tex_of.get(ti) {
            let uv = va.uv * p[0] + vb.uv * p[1] + vc.uv * p[2];
            albedo *= tex.sample(uv);
        }
        match self.shading {
            Shading::Lambert { dir, ambient } => albedo * (ambient + n.dot(*dir).max(0.0)),
            Shading::Studio(l) => {
                let pos = va.pos * p[0] + vb.pos * p[1] + vc.pos * p[2];
                let gloss = va.gloss * p[0] + vb.gloss * p[1] + vc.gloss * p[2];
                let v = (self.eye - pos).normalize_or_zero();
                let n = if n.dot(v) < 0.0 {
                    n - v * (2.0 * n.dot(v)) * 0.5
                } else {
                    n
                }
                .normalize_or_zero();
                // Wrapped diffuse softens the terminator like skin scattering.
                let wrap = |ndl: f32| ((ndl + 0.25) / 1.25).max(0.0);
                let hemi = l.ground.lerp(l.sky, 0.5 + 0.5 * n.y);
                let mut diffuse = hemi;
                diffuse += l.key.color * wrap(n.dot(l.key.dir));
                diffuse += l.fill.color * wrap(n.dot(l.fill.dir));
                let fres = (1.0 - n.dot(v).max(0.0)).powi(3);
                diffuse += l.rim.color * (n.dot(l.rim.dir).max(0.0) * 0.6 + fres * 0.5) * 0.5;
                let mut c = albedo * diffuse;
                if gloss > 0.0 {
                    let h = (l.key.dir + v).normalize_or_zero();
                    let ex = 16.0 + 112.0 * gloss;
                    let spec = n.dot(h).max(0.0).powf(ex) * (0.06 + 0.5 * gloss * gloss);
                    let h2 = (l.fill.dir + v).normalize_or_zero();
                    let spec2 = n.dot(h2).max(0.0).powf(ex) * 0.2 * gloss * gloss;
                    c += l.key.color * spec + l.fill.color * spec2;
                }
                c
            }
        }
    }
}
