//! Stills of a character with its lids open, half shut and shut:
//! `cargo run -p studio --example blink ID OUT.png` (three pictures side by side).
fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    anyhow::ensure!(a.len() == 3, "usage: blink ID OUT.png");
    let head = studio::cast::load(&a[1])?;
    let mut st = studio::stage::Studio::new(&head, 320, 320, 4, 2)?;
    let mut all = raster::Frame {
        width: 960,
        height: 320,
        rgba: vec![0; 960 * 320 * 4],
    };
    for (k, b) in [0.0, 0.5, 1.0].iter().enumerate() {
        let pose = facerig::FacePose {
            blink: *b,
            ..Default::default()
        };
        let f = st.still(&pose, Default::default())?;
        for y in 0..320 {
            let src = &f.rgba[y * 320 * 4..(y + 1) * 320 * 4];
            all.rgba[(y * 960 + k * 320) * 4..(y * 960 + k * 320 + 320) * 4].copy_from_slice(src);
        }
    }
    studio::png_io::write(&all, std::path::Path::new(&a[2]))
}
