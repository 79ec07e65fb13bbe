//! Per-frame face box and lip fit of a clip, as CSV on stdout (for looking at the tracker).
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
    println!("frame,fx,fy,fw,xc,yc,phi,w,h1,h2,gap,contrast");
    for f in r {
        let f = f?;
        let o = tracker.push(&f);
        if o.face.is_some() {
            face = o.face;
        }
        let b = face.map(|b| (b.x, b.y, b.w)).unwrap_or_default();
        let m = o.mouth.map(|m| {
            let p = m.params;
            (
                p.xc, p.yc, p.phi, p.shape.w, p.shape.h1, p.shape.h2, m.gap, m.contrast,
            )
        });
        let m = m.unwrap_or_default();
        println!(
            "{},{:.1},{:.1},{:.1},{:.2},{:.2},{:.3},{:.2},{:.2},{:.2},{:.2},{:.3}",
            f.index, b.0, b.1, b.2, m.0, m.1, m.2, m.3, m.4, m.5, m.6, m.7
        );
    }
    Ok(())
}
