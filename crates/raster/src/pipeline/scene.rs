//! What is drawn and how: camera, lights, shading, background, meshes, frames, stats.

use super::*;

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
    /// Per vertex: the triangles starting at such a vertex are usually hidden behind the rest
    /// (a mouth's inside, eyeballs under the lids). They are drawn after the others in each
    /// strip and skipped where what is already drawn lies nearer everywhere they could reach,
    /// which is exact: the picture does not change, only the work. (A renderer also draws
    /// late, in its next 4× frame, every triangle that owned no sample of its last one.)
    pub late: Option<&'a [bool]>,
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
    /// Late triangles ([`MeshRef::late`], or unseen in the renderer's last frame) skipped as
    /// hidden, counted once per strip they reach.
    pub hidden: usize,
}
