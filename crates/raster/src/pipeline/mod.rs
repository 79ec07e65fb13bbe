//! The pipeline, one stage per file: `scene` (what is drawn: camera, lights, meshes, frames),
//! `vertex` (transform, near-plane clipping, culling, triangle setup), `strip` (binning into
//! strips, the per-strip loop, background and resolve), `coverage` (edge functions, 1x/4x
//! sample coverage and depth, the i32x4 small-triangle path), `shade` (attribute
//! interpolation, Lambert and studio lighting, 8 lanes at a time). This file holds the
//! constants and the [`Renderer`] that runs a frame through them.

mod coverage;
mod scene;
mod shade;
mod strip;
#[cfg(test)]
mod tests;
mod vertex;

pub use scene::*;
use shade::*;
use strip::*;
use vertex::*;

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
    /// Per triangle, its lit colour as a plane over pixel centres (matte triangles only).
    lit_plane: Vec<[Vec3A; 3]>,
    /// Per source triangle, whether it owned a sample of the last 4× frame: the others are
    /// drawn late in the next one (a guess only: the late test keeps the picture exact).
    shown: Vec<bool>,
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
            lit_plane,
            shown,
        } = guard.as_deref_mut().unwrap_or(&mut local);
        // Last frame's visibility, if it was of meshes with as many triangles.
        let sources: usize = meshes.iter().map(|m| m.indices.len() / 3).sum();
        let prev =
            (self.samples == 4 && shown.len() == sources && sources > 0).then_some(&shown[..]);
        let mut first_src = 0u32;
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
            if let Some(l) = m.late {
                if l.len() != n {
                    return Err(RenderError::BadMesh("late", l.len(), n));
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
            let late = |first| Lateness {
                flags: m.late,
                first,
                shown: prev,
            };
            let results: Vec<Setup> = if m.indices.len() <= tchunk {
                vec![self.setup(
                    m.indices,
                    base,
                    clip,
                    scr,
                    matte.then_some(&vary[..]),
                    late(first_src),
                )]
            } else {
                let (clip, scr) = (&*clip, &*scr);
                let mv = matte.then_some(&vary[..]);
                std::thread::scope(|sc| {
                    let hs: Vec<_> = m
                        .indices
                        .chunks(tchunk)
                        .enumerate()
                        .map(|(k, ix)| {
                            let l = late(first_src + (k * tchunk / 3) as u32);
                            sc.spawn(move || self.setup(ix, base, clip, scr, mv, l))
                        })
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
            first_src += (m.indices.len() / 3) as u32;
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
            // Matte colour is affine on screen: c(u, v) = c₀ + c_u·u + c_v·v from the pixel
            // (minx, miny), the screen barycentrics' planes applied to the vertices' light.
            // Runs and edge pixels evaluate it instead of gathering three vertices each.
            lit_plane.clear();
            lit_plane.extend(tris.iter().map(|t| {
                if !t.matte {
                    return [Vec3A::ZERO; 3];
                }
                let c = t.v.map(|i| vlit[i as usize]);
                let p = &t.plane;
                [2, 0, 1].map(|k| c[0] * p[0][k] + c[1] * p[1][k] + c[2] * p[2][k])
            }));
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
            lit_plane,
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
        for s in scratch.iter_mut() {
            s.hidden = 0;
            s.vis.clear();
            s.vis.resize(tris.len(), false);
        }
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
        stats.hidden = scratch.iter().map(|s| s.hidden).sum();
        shown.clear();
        if self.samples == 4 {
            shown.resize(sources, false);
            for s in scratch.iter() {
                for (t, _) in tris.iter().zip(&s.vis).filter(|(_, &v)| v) {
                    shown[t.src as usize] = true;
                }
            }
        }
        Ok(stats)
    }
}
