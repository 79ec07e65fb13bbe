//! Per-frame face box, lip fit and readings of a clip, as CSV on stdout, for looking at the
//! tracker; with `DUMP_MAPS=DIR` every 12th frame's lip map as a PNG too (grey: lip
//! membership, blue: the inside of the mouth).
//! `cargo run --release -p vision --example dump_fits -- CLIP.mp4`
use std::fs::File;
use std::io::BufReader;
use vision::track::LipTracker;
use vision::VideoReader;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).ok_or("usage: dump_fits CLIP.mp4")?;
    let (r, _) = VideoReader::open(BufReader::new(File::open(path)?))?;
    let mut tracker = LipTracker::new()?;
    let mut face = None;
    let maps = std::env::var("DUMP_MAPS").ok();
    println!("frame,fx,fy,fw,xc,yc,phi,w,h1,h2,gap,width,contrast,fcm_iterations");
    for f in r {
        let f = f?;
        let o = tracker.push(&f);
        if o.face.is_some() {
            face = o.face;
        }
        let b = face.map(|b| (b.x, b.y, b.w)).unwrap_or_default();
        if let (Some(dir), Some(map)) = (&maps, tracker.map.as_ref()) {
            if f.index % 12 == 6 {
                let g = map.grid;
                let mut px = Vec::new();
                for k in 0..g.w * g.h {
                    let v = (map.m[k] * 255.0) as u8;
                    px.extend_from_slice(&if map.open[k] { [0, 0, 255] } else { [v, v, v] });
                }
                let file = File::create(format!("{dir}/map{:03}.png", f.index))?;
                let mut e =
                    png::Encoder::new(std::io::BufWriter::new(file), g.w as u32, g.h as u32);
                e.set_color(png::ColorType::Rgb);
                e.write_header()?.write_image_data(&px)?;
            }
        }
        let m = o.mouth.map(|m| {
            let p = m.params;
            let s = p.shape;
            (
                p.xc, p.yc, p.phi, s.w, s.h1, s.h2, m.gap, m.width, m.contrast,
            )
        });
        let m = m.unwrap_or_default();
        let it = tracker.map.as_ref().map_or(0, |m| m.iterations);
        println!(
            "{},{:.1},{:.1},{:.1},{:.2},{:.2},{:.3},{:.2},{:.2},{:.2},{:.2},{:.2},{:.3},{it}",
            f.index, b.0, b.1, b.2, m.0, m.1, m.2, m.3, m.4, m.5, m.6, m.7, m.8
        );
    }
    Ok(())
}
