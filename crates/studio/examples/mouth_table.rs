//! The mouth at each viseme on each head (issue 12): the outer lip height's change as a
//! fraction of the face height, and the width over the rest width:
//! `cargo run --release -p studio --example mouth_table -- ID [ID…]`.
use facerig::facs::Probe;
use facerig::viseme::Viseme;
use facerig::FacePose;
use tracks::{compose, Drive};

fn main() -> anyhow::Result<()> {
    println!("id\tviseme\tlipH\twidth");
    for id in std::env::args().skip(1) {
        let head = studio::cast::load(&id)?;
        let probe = Probe::new(&head.mesh, &head.landmarks, &head.rig);
        let (mut disp, mut rest, mut out) = (Vec::new(), Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        let w0 = facerig::lipgain::measure(&head.rig, &rest).w;
        for v in Viseme::ALL {
            let pose = compose(
                &Drive::holding(v.target(), v != Viseme::Sil),
                &head.rig.mouth,
                &head.rig.lip_gains,
            );
            head.rig.deform(&pose, &mut disp, &mut out);
            let m = probe.measure(&head.rig, &rest, &out);
            let w = facerig::lipgain::measure(&head.rig, &out).w;
            println!("{id}\t{}\t{:+.4}\t{:.3}", v.name(), m.lip_height, w / w0);
        }
    }
    Ok(())
}
