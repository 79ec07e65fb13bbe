//! Vertex stage, near-plane clipping, culling, strip binning, rasterization, shading, resolve.

use crate::color::SrgbLut;
use crate::texture::Texture;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec3A, Vec4};
use std::sync::Mutex;

/// Sub-pixel precision: 8 bits.
const SUB: i64 = 256;
/// Rows per strip (the unit of parallel work).
const STRIP: usize = 16;
/// 4× rotated-grid sample offsets inside a pixel (in 1/256 px).
const MSAA4: [(i64, i64); 4] = [(96, 32), (224, 96), (32, 160), (160, 224)];
const CENTRE: (i64, i64) = (128, 128);
/// Triangles at most this many sub-pixels across (64 px) take the i32x4 coverage path: edge
/// values within their box stay below 2·(65·256)² < 2³¹.
const SMALL_TRI: i64 = 64 * SUB;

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

/// Frame settings, and working buffers kept between frames (a frame's worth of vertices,
/// triangles and strip buffers is several MB: allocating it afresh cost ~1 ms a frame).
#[derive(Debug)]
pub struct Renderer {
    width: usize,
    height: usize,
    samples: usize,
    threads: usize,
    /// Whether back faces are removed.
    pub cull_back: bool,
    /// The i32x4 path for small triangles (off only in tests, to compare with the general one).
    small_tris: bool,
    /// Per-vertex lighting of matte surfaces (off only in tests, to compare with per pixel).
    matte_per_vertex: bool,
    buffers: Mutex<Buffers>,
}

impl Clone for Renderer {
    fn clone(&self) -> Self {
        Self {
            buffers: Mutex::default(),
            ..*self
        }
    }
}

#[derive(Debug, Default)]
struct Buffers {
    vary: Vec<Varying>,
    clip: Vec<Vec4>,
    scr: Vec<Scr>,
    tris: Vec<Tri>,
    bins: Vec<Vec<u32>>,
    strips: Vec<Scratch>,
    lit_list: Vec<u32>,
    lit_mark: Vec<bool>,
    /// Studio-lit colour per vertex (only those of matte triangles are computed).
    vlit: Vec<Vec3A>,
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
    /// Lit per vertex (matte, untextured, studio lights): pixels interpolate `Varying::lit`.
    matte: bool,
    /// Screen barycentrics as planes over pixel centres relative to (`minx`, `miny`):
    /// `b_j = p[j][0]·u + p[j][1]·v + p[j][2]` (float: only shading reads them).
    plane: [[f32; 3]; 3],
    minx: i32,
    maxx: i32,
    miny: i32,
    maxy: i32,
}

impl Tri {
    /// Barycentrics at the centre of pixel (`px`, `py`), unclamped.
    #[inline]
    fn bary(&self, px: usize, py: usize) -> [f32; 3] {
        let u = px as f32 - self.minx as f32;
        let v = py as f32 - self.miny as f32;
        self.plane.map(|p| p[0] * u + p[1] * v + p[2])
    }

    /// [`Tri::bary`] clamped into the triangle (centroid-like, so a triangle that covers only
    /// an edge sample is not extrapolated).
    #[inline]
    fn bary_clamped(&self, px: usize, py: usize) -> [f32; 3] {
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
struct Varying {
    // 16-byte SIMD vectors: interpolation and dot products are one instruction each.
    pos: Vec3A,
    normal: Vec3A,
    color: Vec3A,
    gloss: f32,
    uv: Vec2,
}

/// Surfaces with all vertex gloss below this are lit per vertex (Gouraud): their highlight is
/// broad and faint (skin 0.08, hair 0.2, cloth 0.02), and a 640x480 face has triangles of
/// ~10 px, so the result is within 50 dB PSNR of per-pixel lighting (hair's sheen softens a
/// little) at a fraction of the cost. Lips, eyes and teeth (0.45–1.0) keep per-pixel highlights.
const MATTE_GLOSS: f32 = 0.25;

/// `v / |v|` (or zero) with an inverse square root by bit trick and two Newton steps (relative
/// error < 5e-6), cheaper than sqrt + divide.
#[inline]
fn unit(v: Vec3A) -> Vec3A {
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
struct Scr {
    x: i64,
    y: i64,
    z: f32,
    inv_w: f32,
}

/// Round to 1/256 px (half away from zero) without a libm call on baseline x86-64.
#[inline]
fn to_fixed(v: f32) -> i64 {
    let f = v * SUB as f32;
    (if f >= 0.0 { f + 0.5 } else { f - 0.5 }) as i64
}

#[inline]
fn project(c: Vec4, wf: f32, hf: f32) -> Scr {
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
            small_tris: true,
            matte_per_vertex: true,
            buffers: Mutex::default(),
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
        // A renderer used from two threads at once gives the second fresh buffers.
        let mut guard = self.buffers.try_lock().ok();
        let mut local = Buffers::default();
        let Buffers {
            vary,
            clip,
            scr,
            tris,
            bins,
            strips: scratch,
            lit_list,
            lit_mark,
            vlit,
        } = guard.as_deref_mut().unwrap_or(&mut local);
        vary.clear();
        clip.clear();
        scr.clear();
        tris.clear();
        let (wf, hf) = (self.width as f32, self.height as f32);
        let mut stats = RenderStats::default();
        let textured = meshes.iter().any(|m| m.texture.is_some());
        let lights: Option<LightsA> = match shading {
            Shading::Studio(l) => Some(l.into()),
            Shading::Lambert { .. } => None,
        };
        let eye: Vec3A = camera.eye.into();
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
            let base = vary.len();
            // Studio-lit, untextured meshes light their matte parts per vertex.
            let matte = self.matte_per_vertex && lights.is_some() && m.texture.is_none();
            let vp = camera.proj * camera.view * m.model;
            let nm = Mat3::from_mat4(m.model).inverse().transpose();
            clip.resize(base + n, Vec4::ZERO);
            scr.resize(base + n, Scr::default());
            vary.resize(base + n, Varying::default());
            // Vertex stage, split across threads (each vertex is independent).
            let chunk = n.div_ceil(self.threads).max(1024);
            let vertex = |first: usize, c: &mut [Vec4], s: &mut [Scr], v: &mut [Varying]| {
                for k in 0..c.len() {
                    let i = first + k;
                    let p = m.positions[i];
                    let cp = vp * p.extend(1.0);
                    c[k] = cp;
                    // Each vertex is shared by ~6 triangles: project it once here.
                    s[k] = if cp.z + cp.w > 0.0 {
                        project(cp, wf, hf)
                    } else {
                        Scr::default()
                    };
                    v[k] = Varying {
                        pos: m.model.transform_point3(p).into(),
                        normal: (nm * m.normals[i]).into(),
                        color: m.colors[i].into(),
                        gloss: m.gloss.map_or(0.0, |g| g[i]),
                        uv: m.uvs.map_or(Vec2::ZERO, |u| u[i]),
                    };
                }
            };
            let parts = clip[base..]
                .chunks_mut(chunk)
                .zip(scr[base..].chunks_mut(chunk))
                .zip(vary[base..].chunks_mut(chunk))
                .enumerate();
            if n <= chunk {
                for (k, ((c, s), v)) in parts {
                    vertex(k * chunk, c, s, v);
                }
            } else {
                std::thread::scope(|sc| {
                    for (k, ((c, s), v)) in parts {
                        let vertex = &vertex;
                        sc.spawn(move || vertex(k * chunk, c, s, v));
                    }
                });
            }
            // Triangle setup, split the same way; the rare triangles that cross the near
            // plane are clipped afterwards, in order, so the result does not depend on threads.
            let first_tri = tris.len();
            let tchunk = (m.indices.len() / 3).div_ceil(self.threads).max(2048) * 3;
            let base = base as u32;
            let results: Vec<(Vec<Tri>, Vec<[u32; 3]>, RenderStats)> = if m.indices.len() <= tchunk
            {
                vec![self.setup(m.indices, base, clip, scr, matte.then_some(&vary[..]))]
            } else {
                let (clip, scr) = (&*clip, &*scr);
                let mv = matte.then_some(&vary[..]);
                std::thread::scope(|sc| {
                    let hs: Vec<_> = m
                        .indices
                        .chunks(tchunk)
                        .map(|ix| sc.spawn(move || self.setup(ix, base, clip, scr, mv)))
                        .collect();
                    hs.into_iter()
                        .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
                        .collect()
                })
            };
            let mut pending = Vec::new();
            for (t, p, st) in results {
                tris.extend(t);
                pending.extend(p);
                stats.submitted += st.submitted;
                stats.culled += st.culled;
            }
            self.clip_near(&pending, clip, scr, vary, matte, tris, &mut stats);
            if textured {
                tex_of.resize(first_tri, None);
                tex_of.resize(tris.len(), m.texture);
            }
        }
        stats.drawn = tris.len();
        // Light the vertices of the matte triangles that survived culling (about a quarter
        // of a head's vertices face the camera), 8 at a time.
        if let Some(l) = &lights {
            lit_list.clear();
            lit_mark.clear();
            lit_mark.resize(vary.len(), false);
            vlit.resize(vary.len(), Vec3A::ZERO);
            for t in tris.iter().filter(|t| t.matte) {
                for &i in &t.v {
                    if !std::mem::replace(&mut lit_mark[i as usize], true) {
                        lit_list.push(i);
                    }
                }
            }
            for chunk in lit_list.chunks(8) {
                let mut a = [[0f32; 8]; 10];
                for (k, &i) in chunk.iter().enumerate() {
                    let va = &vary[i as usize];
                    pack(&mut a, k, va.normal, eye - va.pos, va.color, va.gloss);
                }
                for (&i, c) in chunk.iter().zip(light8(l, &a)) {
                    vlit[i as usize] = c.into();
                }
            }
        }
        // Bin triangles by strip.
        let strips = self.height.div_ceil(STRIP);
        bins.resize(strips, Vec::new());
        for b in bins.iter_mut() {
            b.clear();
        }
        for (i, t) in tris.iter().enumerate() {
            let s0 = t.miny as usize / STRIP;
            let s1 = t.maxy as usize / STRIP;
            for b in &mut bins[s0..=s1.min(strips - 1)] {
                b.push(i as u32);
            }
        }
        let ctx = Ctx {
            small_tris: self.small_tris,
            w: self.width,
            h: self.height,
            samples: self.samples,
            tris,
            vary,
            vlit,
            tex_of: &tex_of,
            lights,
            dir: match shading {
                Shading::Lambert { dir, .. } => (*dir).into(),
                Shading::Studio(_) => Vec3A::ZERO,
            },
            ambient: match shading {
                Shading::Lambert { ambient, .. } => *ambient,
                Shading::Studio(_) => 0.0,
            },
            background,
            eye: camera.eye.into(),
            lut: SrgbLut::shared(),
        };
        let row_bytes = self.width * 4;
        let workers = self.threads.min(strips);
        scratch.resize_with(workers, Scratch::default);
        let bins = &*bins;
        if workers <= 1 {
            for (s, chunk) in frame.rgba.chunks_mut(row_bytes * STRIP).enumerate() {
                ctx.strip(s, &bins[s], chunk, &mut scratch[0]);
            }
        } else {
            // Longest strips first (by triangle count), so the last ones to finish are short
            // and both threads end together.
            let mut order: Vec<(usize, &mut [u8])> = frame
                .rgba
                .chunks_mut(row_bytes * STRIP)
                .enumerate()
                .collect();
            order.sort_by_key(|(s, _)| std::cmp::Reverse(bins[*s].len()));
            let jobs = Mutex::new(order.into_iter());
            let (ctx, jobs) = (&ctx, &jobs);
            std::thread::scope(|sc| {
                for scratch in scratch.iter_mut() {
                    sc.spawn(move || loop {
                        let job = match jobs.lock() {
                            Ok(mut it) => it.next(),
                            Err(_) => None,
                        };
                        let Some((s, chunk)) = job else { break };
                        ctx.strip(s, &bins[s], chunk, scratch);
                    });
                }
            });
        }
        Ok(stats)
    }

    /// Cull and emit screen-space triangles; those crossing the near plane are returned for
    /// `clip_near`.
    fn setup(
        &self,
        indices: &[u32],
        base: u32,
        clip: &[Vec4],
        scr: &[Scr],
        matte: Option<&[Varying]>,
    ) -> (Vec<Tri>, Vec<[u32; 3]>, RenderStats) {
        let mut out = Vec::with_capacity(indices.len() / 6);
        let mut pending = Vec::new();
        let mut stats = RenderStats::default();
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
                self.emit(v, scr, matte, &mut out, &mut stats);
            } else {
                pending.push(v);
            }
        }
        (out, pending, stats)
    }

    /// Sutherland–Hodgman against z = −w; new vertices are appended to the arrays.
    #[allow(clippy::too_many_arguments)]
    fn clip_near(
        &self,
        pending: &[[u32; 3]],
        clip: &mut Vec<Vec4>,
        scr: &mut Vec<Scr>,
        vary: &mut Vec<Varying>,
        matte: bool,
        out: &mut Vec<Tri>,
        stats: &mut RenderStats,
    ) {
        let (wf, hf) = (self.width as f32, self.height as f32);
        for &v in pending {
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
                self.emit([poly[0], poly[k], poly[k + 1]], scr, matte, out, stats);
            }
        }
    }

    /// `matte`: the varyings, when this mesh may be lit per vertex.
    fn emit(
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
            x,
            y,
            z,
            inv_w,
            v,
            plane: [[0.0; 3]; 3],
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

#[derive(Debug, Default)]
struct Scratch {
    depth: Vec<f32>,
    /// Triangle visible at each sample, or `NONE`.
    id: Vec<u32>,
    /// Screen barycentrics (b0, b1) at each pixel centre (1× only).
    bary: Vec<[f32; 2]>,
    /// Shading work of the strip.
    jobs: Vec<Job>,
    /// The jobs lit per pixel (not matte).
    lit: Vec<Job>,
    /// Linear colour per window pixel.
    acc: Vec<Vec3>,
}

/// One (pixel, triangle) to shade, and its share of the pixel.
#[derive(Debug, Clone, Copy)]
struct Job {
    tri: u32,
    b: [f32; 3],
    px: u32,
    weight: f32,
}

/// ⌊v⌋ without a libm call (baseline x86-64 has no SSE4.1 `roundps`); |v| < 2⁶².
#[inline]
fn floor_i64(v: f32) -> i64 {
    let i = v as i64;
    i - ((i as f32) > v) as i64
}

/// Whether [min(v), max(v)] holds a value ≡ `phase` (mod `period`).
#[inline]
fn spans_sample(v: &[i64; 3], phase: i64, period: i64) -> bool {
    let lo = v[0].min(v[1]).min(v[2]);
    let hi = v[0].max(v[1]).max(v[2]);
    lo + (phase - lo).rem_euclid(period) <= hi
}

/// No triangle: the background shows.
const NONE: u32 = u32::MAX;

/// The columns and rows of one strip that have buffers.
struct Win {
    x0: usize,
    bw: usize,
    y0: usize,
    rows: usize,
}

struct Ctx<'a> {
    small_tris: bool,
    w: usize,
    h: usize,
    samples: usize,
    tris: &'a [Tri],
    vary: &'a [Varying],
    vlit: &'a [Vec3A],
    tex_of: &'a [Option<&'a Texture>],
    /// Studio lights, or none for Lambert + ambient.
    lights: Option<LightsA>,
    dir: Vec3A,
    ambient: f32,
    background: &'a Background,
    eye: Vec3A,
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

    /// Background bytes for row `y` (solid and gradient backgrounds are constant along a row).
    fn row_background(&self, y: usize, out_row: &mut [u8]) {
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

    fn strip(&self, s: usize, bin: &[u32], out: &mut [u8], sc: &mut Scratch) {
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
            for &ti in bin {
                self.raster4(&self.tris[ti as usize], ti, &win, sc);
            }
            sc.acc.clear();
            sc.acc.resize(npx, Vec3::ZERO);
            for r in 0..rows {
                let py = y0 + r;
                for x in 0..win.bw {
                    let pi = r * win.bw + x;
                    let i = pi * 4;
                    let ids: [u32; 4] = [sc.id[i], sc.id[i + 1], sc.id[i + 2], sc.id[i + 3]];
                    if ids == [NONE; 4] {
                        continue;
                    }
                    let px = win.x0 + x;
                    // Interior pixels (one triangle under all four samples) are the common
                    // case; their centre lies inside the samples' hull, so inside the triangle.
                    if ids[1] == ids[0] && ids[2] == ids[0] && ids[3] == ids[0] {
                        let t = &self.tris[ids[0] as usize];
                        let b = t.bary(px, py);
                        if t.matte {
                            // Final already: straight to the frame.
                            let o = r * row_bytes + px * 4;
                            out[o..o + 3].copy_from_slice(&self.lut.get3(self.lit_at(t, b)));
                            continue;
                        }
                        sc.jobs.push(Job {
                            tri: ids[0],
                            b,
                            px: pi as u32,
                            weight: 1.0,
                        });
                        continue;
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
                    groups[..ng].sort_by_key(|g| std::cmp::Reverse(g.1));
                    // Neighbours on one smooth surface (sharing a vertex) shade alike: one shade
                    // serves them. Occlusion edges (no shared vertex) are shaded on both sides.
                    // Most edge pixels lie inside one matte surface: all groups share a vertex
                    // with the first, which gives the one shade, final at once.
                    let first = groups[0].0;
                    if first != NONE {
                        let t0 = &self.tris[first as usize];
                        let one_surface = t0.matte
                            && groups[1..ng].iter().all(|&(id, _)| {
                                id != NONE
                                    && self.tris[id as usize].v.iter().any(|v| t0.v.contains(v))
                            });
                        if one_surface {
                            let c = self.lit_at(t0, t0.bary_clamped(px, py));
                            let o = r * row_bytes + px * 4;
                            out[o..o + 3].copy_from_slice(&self.lut.get3(c));
                            continue;
                        }
                    }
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
            out[o..o + 3].copy_from_slice(&self.lut.get3(c.into()));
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

    /// Shade all queued jobs into the accumulator: 8 at a time with studio lights.
    fn run_jobs(&self, sc: &mut Scratch) {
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
    fn shade8(&self, l: &LightsA, jobs: &[Job]) -> [Vec3; 8] {
        let mut a = [[0f32; 8]; 10];
        for (k, j) in jobs.iter().enumerate() {
            let (n, pos, alb, gloss) = self.interp(&self.tris[j.tri as usize], j.tri as usize, j.b);
            pack(&mut a, k, n, self.eye - pos, alb, gloss);
        }
        light8(l, &a)
    }
    fn edges(t: &Tri) -> [Edge; 3] {
        [
            Edge::new(t.x[1], t.y[1], t.x[2], t.y[2]),
            Edge::new(t.x[2], t.y[2], t.x[0], t.y[0]),
            Edge::new(t.x[0], t.y[0], t.x[1], t.y[1]),
        ]
    }

    /// One sample per pixel at the centre (the benchmark path).
    fn raster1(&self, t: &Tri, ti: u32, win: &Win, sc: &mut Scratch) {
        if !spans_sample(&t.x, CENTRE.0, SUB) || !spans_sample(&t.y, CENTRE.1, SUB) {
            return;
        }
        let e = Self::edges(t);
        let area = (e[0].at(t.x[0], t.y[0])) as f32;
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
    fn raster4(&self, t: &Tri, ti: u32, win: &Win, sc: &mut Scratch) {
        // Every 4× sample sits on x ≡ 32 and y ≡ 32 (mod 64) sub-pixels: a triangle whose box
        // holds no such column or row covers nothing (common for sub-pixel triangles).
        if !spans_sample(&t.x, 32, 64) || !spans_sample(&t.y, 32, 64) {
            return;
        }
        let e = Self::edges(t);
        let area = (e[0].at(t.x[0], t.y[0])) as f32;
        if area <= 0.0 {
            return;
        }
        let inv_area = 1.0 / area;
        let ext = |v: &[i64; 3]| v[0].max(v[1]).max(v[2]) - v[0].min(v[1]).min(v[2]);
        if self.small_tris && ext(&t.x) <= SMALL_TRI && ext(&t.y) <= SMALL_TRI {
            self.raster4_small(t, ti, &e, inv_area, win, sc);
            return;
        }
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
    fn raster4_small(
        &self,
        t: &Tri,
        ti: u32,
        e: &[Edge; 3],
        inv_area: f32,
        win: &Win,
        sc: &mut Scratch,
    ) {
        use wide::{f32x4, i32x4};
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
        let step = [e[0].a * SUB, e[1].a * SUB, e[2].a * SUB];
        // Depth is affine on screen: z = Σ e_j·z_j / area at each sample.
        let zs = t.z.map(|z| f32x4::splat(z * inv_area));
        let stepv = step.map(|s| i32x4::splat(s as i32));
        // Reciprocal steps for the span: pixels where base + hi ≥ 0 for every edge.
        let inv_step = step.map(|s| if s != 0 { 1.0 / s as f32 } else { 0.0 });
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
            let (mut d0, mut d1) = (0i64, maxx - minx);
            for j in 0..3 {
                let need = -(row_e[j] + hi[j]); // step·d ≥ need
                match step[j].signum() {
                    1 => d0 = d0.max(floor_i64(need as f32 * inv_step[j])),
                    -1 => d1 = d1.min(-floor_i64(-(need as f32 * inv_step[j]))),
                    _ if need > 0 => d1 = -1,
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
                let cov = (e0 | e1 | e2).simd_gt(neg1);
                if cov.to_bitmask() == 0 {
                    continue;
                }
                let zv = (e0.round_float() * zs[0] + e1.round_float() * zs[1])
                    + e2.round_float() * zs[2];
                let pi = row + px as usize - win.x0;
                let dv = f32x4::new(depth[pi]);
                let pass =
                    bytemuck::cast::<i32x4, f32x4>(cov) & zv.simd_lt(dv) & zv.simd_ge(z_floor);
                if pass.to_bitmask() == 0 {
                    continue;
                }
                depth[pi] = pass.select(zv, dv).to_array();
                let old = bytemuck::cast::<[u32; 4], i32x4>(ids[pi]);
                ids[pi] = bytemuck::cast(pass.select(idv, old));
            }
        }
    }

    /// Perspective-correct attributes at screen barycentrics `b`: normal (not normalised),
    /// world position, textured albedo, gloss.
    #[inline]
    fn interp(&self, t: &Tri, ti: usize, b: [f32; 3]) -> (Vec3A, Vec3A, Vec3A, f32) {
        let p = [b[0] * t.inv_w[0], b[1] * t.inv_w[1], b[2] * t.inv_w[2]];
        let s = 1.0 / (p[0] + p[1] + p[2]);
        let p = [p[0] * s, p[1] * s, p[2] * s];
        let va = &self.vary[t.v[0] as usize];
        let vb = &self.vary[t.v[1] as usize];
        let vc = &self.vary[t.v[2] as usize];
        let n = va.normal * p[0] + vb.normal * p[1] + vc.normal * p[2];
        let pos = va.pos * p[0] + vb.pos * p[1] + vc.pos * p[2];
        let mut albedo = va.color * p[0] + vb.color * p[1] + vc.color * p[2];
        if let Some(Some(tex)) = self.tex_of.get(ti) {
            let uv = va.uv * p[0] + vb.uv * p[1] + vc.uv * p[2];
            albedo *= Vec3A::from(tex.sample(uv));
        }
        let gloss = va.gloss * p[0] + vb.gloss * p[1] + vc.gloss * p[2];
        (n, pos, albedo, gloss)
    }

    /// The per-vertex lit colour at screen barycentrics `b`. Affine, not perspective-correct:
    /// a face triangle spans ~1 % of the head's distance in depth, so the difference is far
    /// below one level, and it saves a division per pixel.
    #[inline]
    fn lit_at(&self, t: &Tri, b: [f32; 3]) -> Vec3A {
        let [va, vb, vc] = t.v.map(|i| self.vlit[i as usize]);
        va * b[0] + vb * b[1] + vc * b[2]
    }

    /// Ambient + Lambert at screen barycentrics `b` (studio lights go through [`Ctx::shade8`]).
    fn shade_lambert(&self, t: &Tri, ti: usize, b: [f32; 3]) -> Vec3 {
        let (n, _, albedo, _) = self.interp(t, ti, b);
        (albedo * (self.ambient + unit(n).dot(self.dir).max(0.0))).into()
    }
}

/// Lane `k` of a [`light8`] input: normal (any length), surface → eye, albedo, gloss.
#[inline]
fn pack(a: &mut [[f32; 8]; 10], k: usize, n: Vec3A, v: Vec3A, alb: Vec3A, gloss: f32) {
    let vals = [n.x, n.y, n.z, v.x, v.y, v.z, alb.x, alb.y, alb.z, gloss];
    for (q, val) in vals.into_iter().enumerate() {
        a[q][k] = val;
    }
}

/// Studio lighting of 8 surface points at once (see [`pack`] for the layout).
fn light8(l: &LightsA, a: &[[f32; 8]; 10]) -> [Vec3; 8] {
    use wide::f32x8;
    let f = |q: usize| f32x8::from(a[q]);

    let sp = |x: f32| f32x8::splat(x);
    let zero = sp(0.0);
    // Normalise (zero-safe: a zero vector stays zero).
    let unit = |x: f32x8, y: f32x8, z: f32x8| {
        let l2 = x * x + y * y + z * z;
        let inv = sp(1.0) / l2.max(sp(1e-30)).sqrt();
        (x * inv, y * inv, z * inv)
    };
    let (nx, ny, nz) = unit(f(0), f(1), f(2));
    let (vx, vy, vz) = unit(f(3), f(4), f(5));
    // A normal facing away from the eye is bent back to the silhouette (as in `shade`).
    let ndv = nx * vx + ny * vy + nz * vz;
    let bend = ndv.min(zero);
    let (nx, ny, nz) = unit(nx - vx * bend, ny - vy * bend, nz - vz * bend);
    let dot = |d: Vec3A| nx * sp(d.x) + ny * sp(d.y) + nz * sp(d.z);
    let wrap = |ndl: f32x8| ((ndl + sp(0.25)) * sp(0.8)).max(zero);
    let hemi_t = sp(0.5) + sp(0.5) * ny;
    let kd = wrap(dot(l.key_dir));
    let fd = wrap(dot(l.fill_dir));
    let fr = sp(1.0) - (nx * vx + ny * vy + nz * vz).max(zero);
    let fres = fr * fr * fr;
    let rim = (dot(l.rim_dir).max(zero) * sp(0.6) + fres * sp(0.5)) * sp(0.5);
    let gloss = f(9);
    let ex = sp(16.0) + sp(112.0) * gloss;
    let lobe = |hx: f32x8, hy: f32x8, hz: f32x8| {
        let (hx, hy, hz) = unit(hx, hy, hz);
        let ndh = (nx * hx + ny * hy + nz * hz).max(sp(1e-6));
        (ex * ndh.ln() * sp(std::f32::consts::LOG2_E))
            .max(sp(-126.0))
            .exp2()
    };
    let spec = lobe(
        sp(l.key_dir.x) + vx,
        sp(l.key_dir.y) + vy,
        sp(l.key_dir.z) + vz,
    ) * (sp(0.06) + sp(0.5) * gloss * gloss);
    // The fill's highlight only shows on glossy parts (lips, eyes).
    let g2 = (gloss - sp(0.25)).max(zero) / (gloss - sp(0.25)).abs().max(sp(1e-9));
    let spec2 = lobe(
        sp(l.fill_dir.x) + vx,
        sp(l.fill_dir.y) + vy,
        sp(l.fill_dir.z) + vz,
    ) * sp(0.2)
        * gloss
        * gloss
        * g2;
    let has_gloss = gloss.max(zero) / gloss.abs().max(sp(1e-9));
    let chan = |c: usize| -> [f32; 8] {
        let pick = |v: Vec3A| match c {
            0 => v.x,
            1 => v.y,
            _ => v.z,
        };
        let diffuse = sp(pick(l.ground))
            + (sp(pick(l.sky)) - sp(pick(l.ground))) * hemi_t
            + sp(pick(l.key)) * kd
            + sp(pick(l.fill)) * fd
            + sp(pick(l.rim)) * rim;
        let col =
            f(6 + c) * diffuse + (sp(pick(l.key)) * spec + sp(pick(l.fill)) * spec2) * has_gloss;
        col.to_array()
    };
    let (r, g, b) = (chan(0), chan(1), chan(2));
    std::array::from_fn(|k| Vec3::new(r[k], g[k], b[k]))
}

/// Studio lights in SIMD layout.
struct LightsA {
    key: Vec3A,
    key_dir: Vec3A,
    fill: Vec3A,
    fill_dir: Vec3A,
    rim: Vec3A,
    rim_dir: Vec3A,
    sky: Vec3A,
    ground: Vec3A,
}

impl From<&Lights> for LightsA {
    fn from(l: &Lights) -> Self {
        Self {
            key: l.key.color.into(),
            key_dir: l.key.dir.into(),
            fill: l.fill.color.into(),
            fill_dir: l.fill.dir.into(),
            rim: l.rim.color.into(),
            rim_dir: l.rim.dir.into(),
            sky: l.sky.into(),
            ground: l.ground.into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_matches_normalize() {
        for v in [
            Vec3A::new(3.0, 4.0, 0.0),
            Vec3A::new(1e-3, -2e-3, 5e-4),
            Vec3A::splat(70.0),
        ] {
            assert!((unit(v) - v.normalize()).length() < 1e-5, "{v}");
        }
        assert_eq!(unit(Vec3A::ZERO), Vec3A::ZERO);
    }

    #[test]
    fn sample_spans() {
        assert!(spans_sample(&[0, 10, 40], 32, 64));
        assert!(!spans_sample(&[33, 40, 90], 32, 64));
        assert!(spans_sample(&[33, 40, 96], 32, 64));
        assert!(!spans_sample(&[-30, -20, -25], 32, 64));
        assert!(spans_sample(&[-40, -20, -32], 32, 64));
    }

    /// A lumpy sphere of ~8k small triangles, skin-like (matte) on top, glossy below.
    /// Positions, normals, colours, gloss, indices.
    type Geometry = (Vec<Vec3>, Vec<Vec3>, Vec<Vec3>, Vec<f32>, Vec<u32>);

    fn ball() -> Geometry {
        let (rings, segs) = (48u32, 96u32);
        let (mut p, mut n, mut c, mut g, mut ix) = (vec![], vec![], vec![], vec![], vec![]);
        for r in 0..=rings {
            let th = std::f32::consts::PI * r as f32 / rings as f32;
            for k in 0..=segs {
                let ph = std::f32::consts::TAU * k as f32 / segs as f32;
                let d = Vec3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
                let bump = 1.0 + 0.04 * (5.0 * ph).sin() * (7.0 * th).sin();
                p.push(d * bump);
                n.push(d);
                c.push(Vec3::new(0.8, 0.5 + 0.3 * d.y, 0.4));
                g.push(if d.y > -0.3 { 0.08 } else { 0.6 });
            }
        }
        for r in 0..rings {
            for k in 0..segs {
                let a = r * (segs + 1) + k;
                let b = a + segs + 1;
                ix.extend([a, a + 1, b, a + 1, b + 1, b]);
            }
        }
        (p, n, c, g, ix)
    }

    fn draw_ball(r: &Renderer) -> Frame {
        let (p, n, c, g, ix) = ball();
        let mesh = MeshRef {
            positions: &p,
            normals: &n,
            colors: &c,
            gloss: Some(&g),
            uvs: None,
            texture: None,
            indices: &ix,
            model: Mat4::from_rotation_y(0.3),
        };
        let cam = Camera::look_at(
            Vec3::new(0.2, 0.3, 3.2),
            Vec3::ZERO,
            0.8,
            4.0 / 3.0,
            0.1,
            20.0,
        );
        let bg = Background::Gradient(Vec3::new(0.3, 0.4, 0.6), Vec3::splat(0.05));
        let (f, stats) = r
            .render(&cam, &[mesh], &Shading::Studio(Lights::default()), &bg)
            .expect("renders");
        assert!(stats.drawn > 2500, "{stats:?}");
        f
    }

    #[test]
    fn the_small_triangle_path_gives_the_same_image_as_the_general_one() {
        let fast = Renderer::new(320, 240, 4, 1).expect("renderer");
        let mut general = fast.clone();
        general.small_tris = false;
        let (a, b) = (draw_ball(&fast), draw_ball(&general));
        let differ = a.rgba.iter().zip(&b.rgba).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{differ} bytes differ");
    }

    #[test]
    fn small_triangles_and_vertex_lighting_do_not_depend_on_the_thread_count() {
        let one = draw_ball(&Renderer::new(320, 240, 4, 1).expect("renderer"));
        let three = draw_ball(&Renderer::new(320, 240, 4, 3).expect("renderer"));
        assert!(one == three, "1 and 3 threads differ");
    }

    #[test]
    fn matte_surfaces_lit_per_vertex_look_like_per_pixel_lighting() {
        let fast = Renderer::new(320, 240, 4, 1).expect("renderer");
        let mut exact = fast.clone();
        exact.matte_per_vertex = false;
        let (a, b) = (draw_ball(&fast), draw_ball(&exact));
        let (mut se, mut worst, mut n) = (0.0f64, 0u8, 0usize);
        for (x, y) in a.rgba.iter().zip(&b.rgba) {
            let d = x.abs_diff(*y);
            worst = worst.max(d);
            se += (d as f64).powi(2);
            n += 1;
        }
        if std::env::var("DUMP").is_ok() {
            let dump = |f: &Frame, n: &str| std::fs::write(n, &f.rgba).ok();
            dump(&a, "/tmp/ball_fast.rgba");
            dump(&b, "/tmp/ball_exact.rgba");
        }
        let psnr = 10.0 * (255.0f64.powi(2) / (se / n as f64).max(1e-12)).log10();
        assert!(psnr >= 50.0, "PSNR {psnr:.1} dB");
        assert!(worst <= 4, "worst {worst} levels");
        assert_ne!(a, b, "the per-vertex path was not taken");
    }

    #[test]
    fn floor_matches_libm() {
        for v in [
            0.0f32,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.999,
            -2.999,
            1e6,
            -1e6 - 0.5,
            7.0,
            -7.0,
        ] {
            assert_eq!(floor_i64(v), v.floor() as i64, "{v}");
        }
    }

    #[test]
    fn to_fixed_rounds_half_away_from_zero() {
        assert_eq!(to_fixed(1.0), 256);
        assert_eq!(to_fixed(-1.0), -256);
        assert_eq!(to_fixed(0.5 / 256.0), 1);
        assert_eq!(to_fixed(-0.5 / 256.0), -1);
        assert_eq!(to_fixed(0.49 / 256.0), 0);
    }
}
