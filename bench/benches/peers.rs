//! Our rasterizer against euc 0.5.3 on the same exported head, 640x480, one thread, depth test,
//! Lambert + ambient, no anti-aliasing. Prints one JSON line per renderer.
//! Usage: `bash bench/run.sh` (exports the head, runs this and bench/llvmpipe.py).

use facegreet_bench::{load, BenchMesh, Framing, AMBIENT, LIGHT};
use glam::Vec3;
use std::time::Instant;

const W: usize = 640;
const H: usize = 480;

fn ours(m: &BenchMesh, frames: usize) -> (f64, usize) {
    let r = raster::Renderer::new(W, H, 1, 1).expect("renderer");
    let shading = raster::Shading::Lambert {
        dir: Vec3::from(LIGHT).normalize(),
        ambient: AMBIENT,
    };
    let bg = raster::Background::Solid(Vec3::ZERO);
    let mut frame = raster::Frame {
        width: W,
        height: H,
        rgba: vec![],
    };
    let mut covered = 0;
    let framing = Framing::new(m);
    let t = Instant::now();
    for i in 0..frames {
        let (model, view, proj) = framing.camera(i, frames, W as f32 / H as f32);
        let cam = raster::Camera {
            view,
            proj,
            eye: view.inverse().w_axis.truncate(),
        };
        let mesh = raster::MeshRef {
            positions: &m.positions,
            normals: &m.normals,
            colors: &m.colors,
            gloss: None,
            uvs: None,
            texture: None,
            indices: &m.indices,
            late: None,
            model,
        };
        r.render_into(&cam, &[mesh], &shading, &bg, &mut frame)
            .expect("render");
        covered = frame
            .rgba
            .chunks(4)
            .filter(|p| p[0] | p[1] | p[2] != 0)
            .count();
    }
    (t.elapsed().as_secs_f64(), covered)
}

struct EucHead<'a> {
    mvp: vek::Mat4<f32>,
    model: vek::Mat4<f32>,
    m: &'a BenchMesh,
    light: vek::Vec3<f32>,
}

impl euc::Pipeline for EucHead<'_> {
    type Vertex = u32;
    type VsOut = (vek::Vec3<f32>, vek::Vec3<f32>);
    type Pixel = u32;

    fn vert(&self, v: &u32) -> ([f32; 4], Self::VsOut) {
        let i = *v as usize;
        let p = self.m.positions[i];
        let n = self.m.normals[i];
        let c = self.m.colors[i];
        let n = (self.model * vek::Vec4::new(n.x, n.y, n.z, 0.0)).xyz();
        (
            (self.mvp * vek::Vec4::new(p.x, p.y, p.z, 1.0)).into_array(),
            (n, vek::Vec3::new(c.x, c.y, c.z)),
        )
    }

    fn frag(&self, (n, c): &Self::VsOut) -> u32 {
        let l = AMBIENT + n.normalized().dot(self.light).max(0.0);
        let c = (*c * l).map(|v| (v.clamp(0.0, 1.0) * 255.0) as u32);
        c.x << 16 | c.y << 8 | c.z | 0xFF00_0000
    }
}

fn to_vek(m: glam::Mat4) -> vek::Mat4<f32> {
    vek::Mat4::from_col_array(m.to_cols_array())
}

fn euc_run(m: &BenchMesh, frames: usize) -> (f64, usize) {
    use euc::{buffer::Buffer2d, rasterizer, Pipeline, Target};
    let mut color = Buffer2d::new([W, H], 0u32);
    let mut depth = Buffer2d::new([W, H], 1.0f32);
    let mut covered = 0;
    let framing = Framing::new(m);
    let t = Instant::now();
    for i in 0..frames {
        let (model, view, proj) = framing.camera(i, frames, W as f32 / H as f32);
        color.clear(0);
        depth.clear(1.0);
        let p = EucHead {
            mvp: to_vek(proj * view * model),
            model: to_vek(model),
            m,
            light: vek::Vec3::from(LIGHT).normalized(),
        };
        p.draw::<rasterizer::Triangles<Buffer2d<f32>, rasterizer::BackfaceCullingEnabled>, _>(
            &m.indices,
            &mut color,
            Some(&mut depth),
        );
        covered = color
            .as_ref()
            .iter()
            .filter(|&&c| c & 0xFF_FFFF != 0)
            .count();
    }
    (t.elapsed().as_secs_f64(), covered)
}

fn main() {
    let path = std::env::var("FACEGREET_BENCH_GLB")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../target/bench/ada.glb").into());
    let frames: usize = std::env::var("FACEGREET_BENCH_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let m = load(&path);
    let tris = m.indices.len() / 3;
    // Warm up once each.
    ours(&m, 3);
    euc_run(&m, 3);
    let (s, cov) = ours(&m, frames);
    println!("{{\"renderer\":\"facegreet-raster\",\"triangles\":{tris},\"frames\":{frames},\"seconds\":{s:.4},\"fps\":{:.1},\"covered_px\":{cov}}}", frames as f64 / s);
    let (s, cov) = euc_run(&m, frames);
    println!("{{\"renderer\":\"euc-0.5.3\",\"triangles\":{tris},\"frames\":{frames},\"seconds\":{s:.4},\"fps\":{:.1},\"covered_px\":{cov}}}", frames as f64 / s);
}
