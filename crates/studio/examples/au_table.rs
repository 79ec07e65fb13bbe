//! The action units of each expression on each head (issue 12), as signed fractions of the
//! face height (brow to menton): `cargo run --release -p studio --example au_table -- ID [ID…]`.
use facerig::facs::Probe;
use facerig::{Expression, ExpressionSpec, FacePose};

fn main() -> anyhow::Result<()> {
    let ids: Vec<String> = std::env::args().skip(1).collect();
    println!("id\texpr\tAU1\tAU2\tgap4\tlid5\tlid7\tcheek6\tcorner\twiden\tlip10\tlipH\tjaw26\tala9\tchin17\tlowLip");
    for id in ids {
        let head = studio::cast::load(&id)?;
        let probe = Probe::new(&head.mesh, &head.landmarks, &head.rig);
        let (mut disp, mut rest, mut out) = (Vec::new(), Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        for e in &Expression::ALL[1..] {
            let pose = FacePose::expression(ExpressionSpec {
                expression: *e,
                intensity: 1.0,
            });
            head.rig.deform(&pose, &mut disp, &mut out);
            let m = probe.measure(&head.rig, &rest, &out);
            println!(
                "{id}\t{e}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}\t{:+.4}",
                m.inner_brow_raise,
                m.outer_brow_raise,
                m.brow_gap,
                m.upper_lid_raise,
                m.lower_lid_raise,
                m.cheek_raise,
                m.corner_raise,
                m.mouth_widen,
                m.upper_lip_raise,
                m.lip_height,
                m.jaw_drop,
                m.alar_raise,
                m.chin_raise,
                m.lower_lip_raise
            );
        }
    }
    Ok(())
}
