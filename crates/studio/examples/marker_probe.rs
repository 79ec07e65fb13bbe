//! What the markers can see of each control point they solve for, on the reference head: at
//! ω = 0.5 alone, the largest frontal (x, y) and depth (z) motion of any vertex, and the
//! largest marker response |g| (spec §7.5, per temple distance). A control point whose |g| is
//! near 0 cannot be read from a frontal camera:
//! `cargo run --release -p studio --example marker_probe`.
use facerig::muscles::MuscleWeights;
use glam::Vec3;
use vision::markers;

fn main() -> anyhow::Result<()> {
    let r = studio::markers::reference()?;
    let rig = &r.head.rig;
    let n = rig.rest().len();
    println!("unknown\tmax_xy\tmax_z\tmax_g");
    for (k, &u) in r.model.unknowns.iter().enumerate() {
        let mut w = MuscleWeights::ZERO;
        markers::apply(&mut w, u, 0.5);
        let mut d = vec![Vec3::ZERO; n];
        rig.muscle_displacements(&w, &mut d);
        let xy = d.iter().map(|v| v.x.hypot(v.y)).fold(0.0f32, f32::max);
        let z = d.iter().map(|v| v.z.abs()).fold(0.0f32, f32::max);
        let g = r
            .model
            .g
            .iter()
            .map(|g| g[k][0].hypot(g[k][1]))
            .fold(0.0, f64::max);
        println!("{}.w{}\t{xy:.4}\t{z:.4}\t{g:.4}", u.0.abbr(), u.1);
    }
    Ok(())
}
