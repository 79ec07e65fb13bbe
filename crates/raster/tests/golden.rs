//! Golden-image tests: reference PNGs under tests/images/raster/, compared with a tolerance.
//! On failure the actual and difference images are written beside the reference.
//! References change only when a person asks: `UPDATE_GOLDEN=1 cargo test -p raster`.

use glam::{Mat4, Vec2, Vec3};
use raster::{Background, Camera, Frame, Lights, MeshRef, Renderer, Shading, Texture};
use std::path::PathBuf;

fn read_png(p: &PathBuf) -> Option<Frame> {
    let f = std::fs::File::open(p).ok()?;
    let mut d = png::Decoder::new(std::io::BufReader::new(f));
    d.set_transformations(png::Transformations::EXPAND | png::Transformations::ALPHA);
    let mut r = d.read_info().ok()?;
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).ok()?;
    Some(Frame {
        width: info.width as usize,
        height: info.height as usize,
        rgba: buf[..info.buffer_size()].to_vec(),
    })
}

fn write_png(p: &PathBuf, f: &Frame) {
    let file = std::fs::File::create(p).expect("create png");
    let mut e = png::Encoder::new(
        std::io::BufWriter::new(file),
        f.width as u32,
        f.height as u32,
    );
    e.set_color(png::ColorType::Rgba);
    e.set_depth(png::BitDepth::Eight);
    e.write_header().unwrap().write_image_data(&f.rgba).unwrap();
}

/// Compare against the reference: mean absolute error ≤ 0.5 and 99th percentile ≤ 6 (of 255).
fn check(name: &str, actual: &Frame) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/images/raster");
    let reference = dir.join(format!("{name}.png"));
    if std::env::var("UPDATE_GOLDEN").is_ok() {
        write_png(&reference, actual);
        return;
    }
    let Some(expected) = read_png(&reference) else {
        write_png(&dir.join(format!("{name}-actual.png")), actual);
        panic!(
            "missing reference {} (run with UPDATE_GOLDEN=1 to create it)",
            reference.display()
        );
    };
    assert_eq!(
        (expected.width, expected.height),
        (actual.width, actual.height),
        "{name}: size changed"
    );
    let mut errs: Vec<u8> = expected
        .rgba
        .iter()
        .zip(&actual.rgba)
        .map(|(a, b)| a.abs_diff(*b))
        .collect();
    let mean = errs.iter().map(|&e| e as f64).sum::<f64>() / errs.len() as f64;
    let diff = Frame {
        width: actual.width,
        height: actual.height,
        rgba: errs
            .chunks(4)
            .flat_map(|p| {
                let m = p[0].max(p[1]).max(p[2]).saturating_mul(8);
                [m, m, m, 255]
            })
            .collect(),
    };
    errs.sort_unstable();
    let p99 = errs[errs.len() * 99 / 100];
    if mean > 0.5 || p99 > 6 {
        write_png(&dir.join(format!("{name}-actual.png")), actual);
        write_png(&dir.join(format!("{name}-difference.png")), &diff);
        panic!("{name}: mean error {mean:.3}, p99 {p99} exceed tolerance; see {name}-actual.png");
    }
}

struct Geo {
    pos: Vec<Vec3>,
    nrm: Vec<Vec3>,
    col: Vec<Vec3>,
    uv: Vec<Vec2>,
    idx: Vec<u32>,
}

/// A unit cube with per-face normals, colours and uvs.
fn cube() -> Geo {
    let mut g = Geo {
        pos: vec![],
        nrm: vec![],
        col: vec![],
        uv: vec![],
        idx: vec![],
    };
    let faces = [
        (Vec3::X, Vec3::Y, Vec3::new(0.9, 0.3, 0.3)),
        (Vec3::NEG_X, Vec3::Y, Vec3::new(0.3, 0.9, 0.3)),
        (Vec3::Y, Vec3::Z, Vec3::new(0.3, 0.3, 0.9)),
        (Vec3::NEG_Y, Vec3::Z, Vec3::new(0.9, 0.9, 0.3)),
        (Vec3::Z, Vec3::Y, Vec3::new(0.9, 0.3, 0.9)),
        (Vec3::NEG_Z, Vec3::Y, Vec3::new(0.3, 0.9, 0.9)),
    ];
    for (n, up, c) in faces {
        let right = up.cross(n);
        let base = g.pos.len() as u32;
        for (u, v) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            g.pos.push(n + right * u + up * v);
            g.nrm.push(n);
            g.col.push(c);
            g.uv.push(Vec2::new((u + 1.0) * 0.5, (1.0 - v) * 0.5));
        }
        g.idx
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    g
}

fn draw(
    g: &Geo,
    cam: &Camera,
    r: &Renderer,
    shading: &Shading,
    tex: Option<&Texture>,
    model: Mat4,
) -> Frame {
    let m = MeshRef {
        positions: &g.pos,
        normals: &g.nrm,
        colors: &g.col,
        gloss: None,
        uvs: Some(&g.uv),
        texture: tex,
        indices: &g.idx,
        late: None,
        model,
    };
    r.render(
        cam,
        &[m],
        shading,
        &Background::Gradient(Vec3::new(0.2, 0.2, 0.3), Vec3::splat(0.02)),
    )
    .unwrap()
    .0
}

fn checker() -> Texture {
    let mut px = Vec::new();
    for y in 0..8 {
        for x in 0..8 {
            let v = if (x + y) % 2 == 0 { 240 } else { 30 };
            px.extend_from_slice(&[v, v, v, 255]);
        }
    }
    Texture::from_srgb8_rgba(8, 8, &px).unwrap()
}

fn view() -> Camera {
    Camera::look_at(Vec3::new(2.5, 2.0, 3.5), Vec3::ZERO, 0.8, 1.0, 0.1, 50.0)
}

#[test]
fn a_lambert_cube_without_antialiasing() {
    let r = Renderer::new(96, 96, 1, 1).unwrap();
    let s = Shading::Lambert {
        dir: Vec3::new(0.3, 0.8, 0.5).normalize(),
        ambient: 0.2,
    };
    check(
        "cube-lambert-1x",
        &draw(&cube(), &view(), &r, &s, None, Mat4::IDENTITY),
    );
}

#[test]
fn a_textured_cube_with_studio_lights_and_4x_antialiasing() {
    let r = Renderer::new(96, 96, 4, 2).unwrap();
    check(
        "cube-textured-4x",
        &draw(
            &cube(),
            &view(),
            &r,
            &Shading::Studio(Lights::default()),
            Some(&checker()),
            Mat4::IDENTITY,
        ),
    );
}

#[test]
fn a_cube_cut_by_the_near_plane_is_clipped_not_dropped() {
    // The camera sits just outside a big cube's corner: many triangles cross the near plane.
    let cam = Camera::look_at(
        Vec3::new(1.75, 1.6, 1.7),
        Vec3::new(-1.0, -1.0, -1.0),
        1.4,
        1.0,
        0.45,
        50.0,
    );
    let r = Renderer::new(96, 96, 4, 1).unwrap();
    let s = Shading::Lambert {
        dir: Vec3::new(0.3, 0.8, 0.5).normalize(),
        ambient: 0.3,
    };
    let f = draw(
        &cube(),
        &cam,
        &r,
        &s,
        None,
        Mat4::from_scale(Vec3::splat(1.5)),
    );
    check("cube-near-clipped", &f);
}

#[test]
fn the_image_does_not_depend_on_the_thread_count() {
    let s = Shading::Studio(Lights::default());
    let tex = checker();
    let with = |threads| {
        let r = Renderer::new(128, 100, 4, threads).unwrap();
        draw(&cube(), &view(), &r, &s, Some(&tex), Mat4::IDENTITY)
    };
    let one = with(1);
    assert_eq!(one, with(2));
    assert_eq!(one, with(7));
}

#[test]
fn antialiasing_softens_edges() {
    let s = Shading::Lambert {
        dir: Vec3::Z,
        ambient: 0.2,
    };
    let f1 = draw(
        &cube(),
        &view(),
        &Renderer::new(64, 64, 1, 1).unwrap(),
        &s,
        None,
        Mat4::IDENTITY,
    );
    let f4 = draw(
        &cube(),
        &view(),
        &Renderer::new(64, 64, 4, 1).unwrap(),
        &s,
        None,
        Mat4::IDENTITY,
    );
    let distinct = |f: &Frame| {
        let mut v: Vec<[u8; 4]> = f.rgba.chunks(4).map(|p| [p[0], p[1], p[2], p[3]]).collect();
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    assert!(
        distinct(&f4) > distinct(&f1) + 20,
        "4x should add intermediate edge colours"
    );
}

#[test]
fn nonsense_sizes_and_sample_counts_are_refused() {
    assert!(Renderer::new(0, 10, 1, 1).is_err());
    assert!(Renderer::new(10, 10, 3, 1).is_err());
}
