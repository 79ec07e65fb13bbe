//! `bench render`: the product render path, frames per second.

use super::Resolution;
use anyhow::bail;
use facerig::{Expression, FacePose};
use raster::{Frame, Shading};
use studio::{cast, HeadMotion, Studio};

pub(super) fn bench_render(
    id: &str,
    size: Resolution,
    frames: usize,
    threads: usize,
    samples: usize,
    shading: &str,
) -> anyhow::Result<()> {
    if frames == 0 {
        bail!("--frames must be at least 1");
    }
    let head = cast::load(id)?;
    let mut st = Studio::new(&head, size.width, size.height, samples, threads)?;
    match shading {
        "studio" => {}
        "lambert" => st.set_shading(Shading::Lambert {
            dir: glam::Vec3::new(-0.4, 0.5, 0.77).normalize(),
            ambient: 0.2,
        }),
        other => bail!("unknown shading `{other}` (studio or lambert)"),
    }
    let mut frame = Frame {
        width: 0,
        height: 0,
        rgba: Vec::new(),
    };
    let (mut deform, mut raster) = (0.0, 0.0);
    let (mut drawn, mut hidden) = (0usize, 0usize);
    let start = std::time::Instant::now();
    for i in 0..frames {
        let t = i as f32 / frames.max(2) as f32;
        // Cycle through the expressions, blending between neighbours.
        let k = t * 6.0;
        let (a, b) = (
            Expression::ALL[1 + (k as usize % 6)],
            Expression::ALL[1 + ((k as usize + 1) % 6)],
        );
        let f = (k.fract()) as f64;
        let ta = a.table();
        let tb = b.table();
        let mut w = ta.weights.scaled(1.0 - f);
        w.add_scaled(&tb.weights, f);
        let pose = FacePose {
            muscles: w,
            jaw: ta.jaw * (1.0 - f) + tb.jaw * f,
            blink: 0.0,
            lower_lid: 0.0,
            cheeks: ta.cheeks * (1.0 - f) + tb.cheeks * f,
            seal: 0.0,
            tuck: 0.0,
            gaze: [0.0, 0.0],
        };
        deform += st.pose(&pose);
        let t0 = std::time::Instant::now();
        let motion = HeadMotion {
            yaw: 0.5 * (t * std::f32::consts::TAU).sin(),
            pitch: 0.05 * (t * 9.0).sin(),
            roll: 0.0,
        };
        let s = st.draw(motion, &mut frame)?;
        raster += t0.elapsed().as_secs_f64();
        (drawn, hidden) = (drawn + s.drawn, hidden + s.hidden);
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "{{\"frames\":{frames},\"seconds\":{secs:.4},\"fps\":{:.2},\"deform_ms\":{:.4},\"raster_ms\":{:.4},\"triangles_drawn\":{},\"hidden\":{}}}",
        frames as f64 / secs,
        deform * 1000.0 / frames as f64,
        raster * 1000.0 / frames as f64,
        drawn / frames.max(1),
        hidden / frames.max(1)
    );
    Ok(())
}
