//! Where an expression folds the skin: each skin triangle of the front, at rest, coloured by
//! how its deformed edges squeeze (red, full at a third shorter) or stretch (blue, at a third
//! longer) and how far it turns (green). A band of red beside unmoved skin is a crease:
//! `cargo run --release -p studio --example strain -- ID EXPRESSION OUT.png`.
use facerig::expression::{Expression, ExpressionSpec};
use facerig::FacePose;
use glam::Vec3;
fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 4 {
        anyhow::bail!("usage: strain ID EXPRESSION OUT.png");
    }
    let head = studio::cast::load(&a[1])?;
    let rig = &head.rig;
    let rest = rig.rest();
    let lm = &head.landmarks;
    let expression: Expression = a[2].parse()?;
    let p = FacePose::expression(ExpressionSpec {
        expression,
        intensity: 1.0,
    });
    let (mut disp, mut out) = (Vec::new(), Vec::new());
    rig.deform(&p, &mut disp, &mut out);
    let top =
        lm.get("eye_outer_l").y + 0.25 * (lm.get("eye_outer_l") - lm.get("eye_outer_r")).length();
    let bot = lm.get("menton").y;
    let cx = lm.midline_x();
    let hgt = top - bot;
    let (w, h) = (700usize, 700usize);
    let mut img = vec![0u8; w * h * 4];
    let mut zb = vec![f32::MIN; w * h];
    for px in img.chunks_exact_mut(4) {
        px[3] = 255;
    }
    let map = |v: Vec3| -> (f64, f64) {
        (
            ((v.x as f64 - cx) / hgt * 0.95 + 0.5) * w as f64,
            ((top - v.y as f64) / hgt * 0.95 + 0.03) * h as f64,
        )
    };
    let mesh = &head.mesh;
    for t in mesh.indices.chunks_exact(3) {
        let [i, j, k] = [t[0] as usize, t[1] as usize, t[2] as usize];
        if mesh.parts[i] != facerig::mesh::Part::Skin {
            continue;
        }
        let (r0, r1, r2) = (rest[i], rest[j], rest[k]);
        let n = (r1 - r0).cross(r2 - r0);
        if n.z.abs() < 1e-9 {
            continue;
        }
        let ratio = |a: usize, b: usize| {
            (out[a] - out[b]).length() / (rest[a] - rest[b]).length().max(1e-6)
        };
        let rs = [ratio(i, j), ratio(j, k), ratio(k, i)];
        let squeeze = rs.iter().cloned().fold(f32::MAX, f32::min);
        let stretch = rs.iter().cloned().fold(0f32, f32::max);
        let nn = (out[j] - out[i]).cross(out[k] - out[i]);
        let tilt = 1.0 - n.normalize().dot(nn.normalize_or_zero()).abs();
        let c = [
            ((1.0 - squeeze) * 3.0).clamp(0.0, 1.0),
            (tilt * 4.0).clamp(0.0, 1.0),
            ((stretch - 1.0) * 3.0).clamp(0.0, 1.0),
        ];
        // Unmoved skin is grey.
        let rgb = c.map(|v| (50.0 + v * 205.0) as u8);
        let pts = [map(r0), map(r1), map(r2)];
        let (minx, maxx) = (
            pts.iter().map(|p| p.0).fold(f64::MAX, f64::min).floor() as i64,
            pts.iter().map(|p| p.0).fold(f64::MIN, f64::max).ceil() as i64,
        );
        let (miny, maxy) = (
            pts.iter().map(|p| p.1).fold(f64::MAX, f64::min).floor() as i64,
            pts.iter().map(|p| p.1).fold(f64::MIN, f64::max).ceil() as i64,
        );
        let zc = (r0.z + r1.z + r2.z) / 3.0;
        for y in miny.max(0)..=maxy.min(h as i64 - 1) {
            for x in minx.max(0)..=maxx.min(w as i64 - 1) {
                let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
                let e = |a: (f64, f64), b: (f64, f64)| {
                    (b.0 - a.0) * (fy - a.1) - (b.1 - a.1) * (fx - a.0)
                };
                let (e0, e1, e2) = (e(pts[0], pts[1]), e(pts[1], pts[2]), e(pts[2], pts[0]));
                if (e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0) || (e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0) {
                    let o = y as usize * w + x as usize;
                    if zc > zb[o] {
                        zb[o] = zc;
                        img[o * 4..o * 4 + 3].copy_from_slice(&rgb);
                    }
                }
            }
        }
    }
    studio::png_io::write(
        &raster::Frame {
            width: w,
            height: h,
            rgba: img,
        },
        std::path::Path::new(&a[3]),
    )?;
    Ok(())
}
