//! Try a resting lip seal: `mh_close WHEEL ID OUT.png W…` renders the mouth of ID built with
//! the mouthClose faceunit at each weight W, neutral and at PP and aa.
use facerig::viseme::Viseme;
use studio::makehuman::{build_with, landmark_vertices, recipes, Assets, BaseMesh, HM08_LANDMARKS};
use studio::stage::{HeadMotion, Studio};
use tracks::{compose, Drive};

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let assets = Assets::open(std::path::Path::new(&a[0]))?;
    let base = BaseMesh::parse(&String::from_utf8_lossy(
        &assets.read("mpfb2/3dobjs/base.obj")?,
    ))?;
    let chosen = landmark_vertices(HM08_LANDMARKS)?;
    let r = recipes().into_iter().find(|r| r.id == a[1]).unwrap();
    let ws: Vec<f32> = a[3..].iter().map(|s| s.parse().unwrap()).collect();
    let (cw, ch, k) = (60usize, 40usize, 3usize);
    let vis = [Viseme::Sil, Viseme::PP, Viseme::FF, Viseme::Aa, Viseme::Ou];
    let (w, h) = (vis.len() * cw * k, ws.len() * ch * k);
    let mut sheet = raster::Frame {
        width: w,
        height: h,
        rgba: vec![255; w * h * 4],
    };
    for (row, &wt) in ws.iter().enumerate() {
        let b = build_with(
            &assets,
            &base,
            &r,
            Some(&chosen),
            &[("faceunits/mouthClose".into(), wt)],
        )?;
        let i = studio::intake::inspect(
            &b.glb,
            &studio::intake::Limits::stored(),
            &Default::default(),
        )
        .map_err(|e| anyhow::anyhow!("w {wt}: {e}"))?;
        let lm = studio::cast::load(r.id)?.landmarks;
        let head = studio::cast::place_mesh(r.id, r.name.into(), i.mesh, lm)?;
        let mut st = Studio::new(&head, 320, 240, 4, 1)?;
        let lm = &head.landmarks;
        let c = (lm.get("mouth_corner_l") + lm.get("mouth_corner_r")) * 0.5;
        let (mx, my) = st.project(c.as_vec3(), HeadMotion::default(), 320, 240);
        for (col, v) in vis.iter().enumerate() {
            let d = Drive {
                lips: v.target(),
                speaking: *v != Viseme::Sil,
                expression: facerig::MuscleWeights::ZERO,
                jaw: 0.0,
                blink: 0.0,
                lower_lid: 0.0,
                gaze: [0.0; 2],
                head: [0.0; 3],
            };
            let pose = compose(&d, &head.rig.mouth, &head.rig.lip_gains);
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
    studio::png_io::write(&sheet, std::path::Path::new(&a[2]))?;
    Ok(())
}
