//! Build each MakeHuman recipe with the hm08 landmarks and draw the intake's front and side
//! views with them: `cargo run -p studio --example mh_try WHEEL OUTDIR`.
use studio::intake::views::{Dot, Views};
use studio::makehuman::*;
fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let assets = Assets::open(std::path::Path::new(&a[1]))?;
    let base = BaseMesh::parse(&String::from_utf8_lossy(
        &assets.read("mpfb2/3dobjs/base.obj")?,
    ))?;
    let lm = landmark_vertices(&std::fs::read_to_string(&a[3])?)?;
    for r in recipes() {
        let b = build(&assets, &base, &r, Some(&lm))?;
        let i = studio::intake::inspect(
            &b.glb,
            &studio::intake::Limits::default(),
            &Default::default(),
        )
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        let dots: Vec<Dot> = lm
            .iter()
            .map(|(n, h)| Dot {
                name: n.clone(),
                point: i.mesh.positions[b.skin_of[h] as usize],
                confidence: 1.0,
                placed: false,
            })
            .collect();
        let v = Views::new(&i.mesh).unwrap();
        for (view, name) in [
            (studio::intake::View::Front, "front"),
            (studio::intake::View::Left, "side"),
        ] {
            let f = v.picture(view, &dots);
            studio::png_io::write(
                &f,
                &std::path::Path::new(&a[2]).join(format!("{}-{name}.png", r.id)),
            )?;
        }
    }
    Ok(())
}
