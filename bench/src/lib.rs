//! Shared set-up for the peer benchmarks: load a GLB and describe the camera path, so that our
//! rasterizer, euc and llvmpipe (bench/llvmpipe.py) draw exactly the same frames.

use glam::{Mat4, Vec3};

/// A triangle mesh as loaded from the GLB.
pub struct BenchMesh {
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Normals.
    pub normals: Vec<Vec3>,
    /// Linear colours (COLOR_0, or grey).
    pub colors: Vec<Vec3>,
    /// Indices.
    pub indices: Vec<u32>,
}

/// Load a GLB with the product's loader (node transforms applied, normals from the surface,
/// COLOR_0 or grey).
pub fn load(path: &str) -> BenchMesh {
    let m = studio::gltf_io::import(std::path::Path::new(path), Vec3::splat(0.7))
        .unwrap_or_else(|e| panic!("cannot load {path}: {e:#}"));
    BenchMesh {
        positions: m.positions,
        normals: m.normals,
        colors: m.colors,
        indices: m.indices,
    }
}

/// The light of the Lambert + ambient workload.
pub const LIGHT: [f32; 3] = [-0.4, 0.5, 0.77];
/// Ambient term.
pub const AMBIENT: f32 = 0.2;

/// Where the camera frames a mesh: its bounding-box centre and radius, computed once.
pub struct Framing {
    centre: Vec3,
    radius: f32,
}

impl Framing {
    /// Frame `m`'s bounding box.
    pub fn new(m: &BenchMesh) -> Self {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for p in &m.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        Self {
            centre: (lo + hi) * 0.5,
            radius: (hi - lo).length() * 0.5,
        }
    }

    /// Camera for frame `i` of `n`: the model turns ±0.5 rad about y in front of a fixed
    /// camera. Returns (model, view, projection).
    pub fn camera(&self, i: usize, n: usize, aspect: f32) -> (Mat4, Mat4, Mat4) {
        let (c, r) = (self.centre, self.radius);
        let yaw = 0.5 * (i as f32 / n.max(1) as f32 * std::f32::consts::TAU).sin();
        let model =
            Mat4::from_translation(c) * Mat4::from_rotation_y(yaw) * Mat4::from_translation(-c);
        let eye = c + Vec3::new(0.0, 0.0, 2.6 * r);
        let view = Mat4::look_at_rh(eye, c, Vec3::Y);
        let proj = Mat4::perspective_rh_gl(0.8, aspect, 0.1 * r, 10.0 * r);
        (model, view, proj)
    }
}
