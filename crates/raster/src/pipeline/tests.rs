//! The pipeline's fast paths held to the general ones.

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

/// The ball's pose and material, untextured.
fn ball_mesh<'a>(
    (p, n, c, g): (&'a [Vec3], &'a [Vec3], &'a [Vec3], &'a [f32]),
    indices: &'a [u32],
    late: Option<&'a [bool]>,
) -> MeshRef<'a> {
    MeshRef {
        positions: p,
        normals: n,
        colors: c,
        gloss: Some(g),
        uvs: None,
        texture: None,
        indices,
        late,
        model: Mat4::from_rotation_y(0.3),
    }
}

/// The camera the ball is drawn with.
fn ball_camera() -> Camera {
    Camera::look_at(
        Vec3::new(0.2, 0.3, 3.2),
        Vec3::ZERO,
        0.8,
        4.0 / 3.0,
        0.1,
        20.0,
    )
}

fn draw_ball(r: &Renderer) -> Frame {
    let (p, n, c, g, ix) = ball();
    let mesh = ball_mesh((&p, &n, &c, &g), &ix, None);
    let cam = ball_camera();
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

/// The ball with a smaller one inside it, pushed forward so that its front pokes out through
/// the big one's: the inner ball (its vertices flagged) is hidden but for that cap.
#[test]
fn late_triangles_are_skipped_where_hidden_and_the_picture_does_not_change() {
    let (mut p, mut n, mut c, mut g, mut ix) = ball();
    let (q, m, _, h, jx) = ball();
    let base = p.len() as u32;
    p.extend(q.iter().map(|v| *v * 0.8 + Vec3::new(0.1, 0.1, 0.25)));
    n.extend(m);
    c.extend(q.iter().map(|_| Vec3::new(0.9, 0.9, 0.85)));
    g.extend(h);
    ix.extend(jx.iter().map(|i| i + base));
    let late: Vec<bool> = (0..p.len()).map(|i| i >= base as usize).collect();
    let cam = ball_camera();
    let bg = Background::Solid(Vec3::splat(0.1));
    // A fresh renderer each: no visibility carried from the frame before.
    let draw = |late: Option<&[bool]>, tris: &[u32]| {
        let r = Renderer::new(320, 240, 4, 2).expect("renderer");
        let mesh = ball_mesh((&p, &n, &c, &g), tris, late);
        r.render(&cam, &[mesh], &Shading::Studio(Lights::default()), &bg)
            .expect("renders")
    };
    let (plain, s0) = draw(None, &ix);
    let (culled, s1) = draw(Some(&late), &ix);
    // The outer ball alone (its triangles come first).
    let (outer, s2) = draw(None, &ix[..jx.len()]);
    assert_eq!(s0.hidden, 0);
    // Most of the inner ball's front-facing triangles are under the outer ball...
    let inner_drawn = s1.drawn - s2.drawn;
    assert!(s1.hidden * 2 > inner_drawn, "{s1:?}, inner {inner_drawn}");
    // ...but its cap shows, and is drawn.
    assert_ne!(plain, outer, "the inner ball never shows");
    assert!(
        plain == culled,
        "skipping hidden triangles changed the picture"
    );
}

/// A renderer carries which triangles showed to the next frame and draws the others late.
/// Here an inner ball comes forward through the outer one frame by frame, so triangles hidden
/// in one frame show in the next: every frame of the sequence must be the picture a fresh
/// renderer draws of it, and the carried visibility must have skipped work.
#[test]
fn triangles_hidden_last_frame_are_drawn_late_and_the_frames_do_not_change() {
    let (mut p, mut n, mut c, mut g, mut ix) = ball();
    let (q, m, _, h, jx) = ball();
    let base = p.len();
    p.extend(q.iter().map(|v| *v * 0.8));
    n.extend(m);
    c.extend(q.iter().map(|_| Vec3::new(0.9, 0.9, 0.85)));
    g.extend(h);
    ix.extend(jx.iter().map(|i| i + base as u32));
    let cam = ball_camera();
    let bg = Background::Solid(Vec3::splat(0.1));
    let seq = Renderer::new(320, 240, 4, 2).expect("renderer");
    let (mut carried, mut fresh) = (0, 0);
    let mut q = p.clone();
    for k in 0..6 {
        let forward = Vec3::new(0.02, 0.02, 0.06 * k as f32);
        for (i, v) in q.iter_mut().enumerate().skip(base) {
            *v = p[i] + forward;
        }
        let mesh = ball_mesh((&q, &n, &c, &g), &ix, None);
        let light = Shading::Studio(Lights::default());
        let (a, sa) = seq.render(&cam, &[mesh], &light, &bg).expect("renders");
        let alone = Renderer::new(320, 240, 4, 2).expect("renderer");
        let (b, sb) = alone.render(&cam, &[mesh], &light, &bg).expect("renders");
        assert!(a == b, "frame {k} differs from the same frame drawn alone");
        carried += sa.hidden;
        fresh += sb.hidden;
    }
    assert_eq!(fresh, 0, "no mesh flags, no history: nothing is late");
    // The inner ball's front (~2k triangles) stays hidden for most frames.
    assert!(carried > 4000, "only {carried} triangle-strips skipped");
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
        let f = super::coverage::floor_i32x4(wide::f32x4::new([v, -v, v * 0.5, v + 0.25]));
        let want = [v, -v, v * 0.5, v + 0.25].map(|x| x.floor() as i32);
        assert_eq!(f.to_array(), want, "{v}");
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
