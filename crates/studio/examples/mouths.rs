//! Mouth shapes of the visemes at the mobile size (issue 12): one strip per character of the
//! mouth region at 320×240, 3× enlarged, for sil, PP, FF, aa, E, ih, oh, ou:
//! `cargo run --release -p studio --example mouths -- OUT.png ID [ID…]`.
use facerig::viseme::Viseme;
use studio::stage::{HeadMotion, Studio};
use tracks::{compose, Drive};

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = args.next().unwrap_or_else(|| "mouths.png".into());
    let ids: Vec<String> = args.collect();
    let vis = [
        Viseme::Sil,
        Viseme::PP,
        Viseme::FF,
        Viseme::Aa,
        Viseme::E,
        Viseme::Ih,
        Viseme::Oh,
        Viseme::Ou,
    ];
    let (cw, ch, k) = (60usize, 40usize, 3usize);
    let (w, h) = (vis.len() * cw * k, ids.len() * ch * k);
    let mut sheet = raster::Frame {
        width: w,
        height: h,
        rgba: vec![255; w * h * 4],
    };
    for (row, id) in ids.iter().enumerate() {
        let head = studio::cast::load(id)?;
        let mut st = Studio::new(&head, 320, 240, 4, 1)?;
        let lm = &head.landmarks;
        let c = (lm.get("mouth_corner_l") + lm.get("mouth_corner_r")) * 0.5;
        let (mx, my) = st.project(c.as_vec3(), HeadMotion::default(), 320, 240);
        for (col, v) in vis.iter().enumerate() {
            let pose = compose(
                &Drive::holding(v.target(), *v != Viseme::Sil),
                &head.rig.mouth,
                &head.rig.lip_gains,
            );
            let f = st.still(&pose, HeadMotion::default())?;
            for y in 0..ch * k {
                for x in 0..cw * k {
                    let sx = (mx as i64 - cw as i64 / 2 + (x / k) as i64).clamp(0, 319) as usize;
                    let sy = (my as i64 - ch as i64 / 2 + (y / k) as i64).clamp(0, 239) as usize;
                    let s = (sy * 320 + sx) * 4;
                    let d = ((row * ch * k + y) * w + col * cw * k + x) * 4;
                    sheet.rgba[d..d + 4].copy_from_slice(&f.rgba[s..s + 4]);
                }
            }
        }
    }
    studio::png_io::write(&sheet, std::path::Path::new(&out))?;
    println!("wrote {out}: sil PP FF aa E ih oh ou");
    Ok(())
}
