use std::fs::File;
use std::io::BufReader;
fn main() {
    let path = std::env::args().nth(1).unwrap();
    let (reader, _) =
        vision::VideoReader::open(BufReader::new(File::open(&path).unwrap())).unwrap();
    let mut ff = vision::face::FaceFinder::new().unwrap();
    for f in reader {
        let f = f.unwrap();
        if f.index % 40 != 0 {
            continue;
        }
        let t = std::time::Instant::now();
        let b = ff.detect(&f);
        eprintln!("{} {:?} {:?}", f.index, b, t.elapsed());
        let mut rgba = f.rgba();
        if let Some(b) = b {
            for k in 0..(b.w as usize) {
                for (x, y) in [
                    (b.x as usize + k, b.y as usize),
                    (b.x as usize + k, (b.y + b.h) as usize),
                    (b.x as usize, b.y as usize + k),
                    ((b.x + b.w) as usize, b.y as usize + k),
                ] {
                    if x < f.width && y < f.height {
                        let o = (y * f.width + x) * 4;
                        rgba[o] = 255;
                        rgba[o + 1] = 255;
                        rgba[o + 2] = 0;
                    }
                }
            }
        }
        let out = File::create(format!("/tmp/v/f{}.png", f.index)).unwrap();
        let mut e = png::Encoder::new(out, f.width as u32, f.height as u32);
        e.set_color(png::ColorType::Rgba);
        e.write_header().unwrap().write_image_data(&rgba).unwrap();
    }
}
