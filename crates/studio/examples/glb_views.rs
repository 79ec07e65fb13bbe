//! Front and side height-field views of any GLB, without the intake (for looking at a file
//! the intake refuses): `cargo run -p studio --example glb_views FILE.glb OUT_PREFIX`.
fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    anyhow::ensure!(a.len() == 3, "usage: glb_views FILE.glb OUT_PREFIX");
    let mesh = studio::gltf_io::import(
        std::path::Path::new(&a[1]),
        glam::Vec3::new(0.8, 0.55, 0.43),
    )?;
    let v = studio::intake::views::Views::new(&mesh).ok_or_else(|| anyhow::anyhow!("empty"))?;
    for (view, name) in [
        (studio::intake::View::Front, "front"),
        (studio::intake::View::Left, "side"),
    ] {
        let f = v.picture(view, &[]);
        studio::png_io::write(&f, std::path::Path::new(&format!("{}-{name}.png", a[2])))?;
    }
    Ok(())
}
