//! Quick look: analyse a clip and compare with the MediaPipe reference beside it.
use std::fs::File;
use std::io::BufReader;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let t0 = std::time::Instant::now();
    let (reader, _) =
        vision::VideoReader::open(BufReader::new(File::open(&path).unwrap())).unwrap();
    let fps = reader.info().fps;
    let mut tr = vision::track::LipTracker::new().unwrap();
    let mut obs = Vec::new();
    let want: Vec<usize> = std::env::args()
        .skip(2)
        .map(|a| a.parse().unwrap())
        .collect();
    let mut face = None;
    for f in reader {
        let f = f.unwrap();
        let o = tr.push(&f);
        if let Some(b) = o.face {
            face = Some((b.x, b.y, b.w, b.h));
        }
        if want.contains(&f.index) {
            let mut rgba = f.rgba();
            let mut c = vision::overlay::Canvas {
                px: &mut rgba,
                w: f.width,
                h: f.height,
            };
            vision::overlay::draw(&mut c, &o, face, tr.map.as_ref());
            let out = File::create(format!("/tmp/v/o{}.png", f.index)).unwrap();
            let mut e = png::Encoder::new(out, f.width as u32, f.height as u32);
            e.set_color(png::ColorType::Rgba);
            e.write_header().unwrap().write_image_data(&rgba).unwrap();
        }
        obs.push(o);
    }
    let el = t0.elapsed();
    let s = vision::series::LipSeries::from_observations(&obs, fps);
    eprintln!(
        "{} frames in {:?} ({:.0} fps)",
        obs.len(),
        el,
        obs.len() as f64 / el.as_secs_f64()
    );
    let csv = std::fs::read_to_string(path.replace(".mp4", ".mediapipe.csv")).unwrap();
    let (mut gap, mut wid) = (Vec::new(), Vec::new());
    for l in csv.lines().skip(1) {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        gap.push(v[2]);
        wid.push(v[3]);
    }
    let o: Vec<f64> = s.rows.iter().map(|r| r.opening).collect();
    let w: Vec<f64> = s.rows.iter().map(|r| r.width).collect();
    let low = s.rows.iter().filter(|r| r.bridged).count();
    eprintln!(
        "opening r {:?}  width r {:?}  bridged {low}",
        vision::series::best_lagged_r(&o, &gap, 2),
        vision::series::best_lagged_r(&w, &wid, 2)
    );
    std::fs::write("/tmp/v/ours.csv", s.csv()).unwrap();
}
