//! Signed landmark displacements from neutral for each expression, as fractions of the face
//! height (hairline to menton) — the action units a stranger reads (issue 12):
//! `cargo run --release -p studio --example au_table -- ID [ID…]`.
use facerig::{Expression, ExpressionSpec, FacePose};
use glam::Vec3;

fn main() -> anyhow::Result<()> {
    let ids: Vec<String> = std::env::args().skip(1).collect();
    println!("id\texpr\tbrowIn↑\tbrowIn↔\tbrowOut↑\tcorner↑\tcorner↔\tupperLip↑\tlowerLip↓\tmenton↓\talar↑\tchin↑");
    for id in ids {
        let head = studio::cast::load(&id)?;
        let lm = &head.landmarks;
        let idx = |name: &str| {
            let p = lm.get(name).as_vec3();
            (0..head.mesh.positions.len())
                .filter(|&i| head.mesh.parts[i] == facerig::Part::Skin)
                .min_by(|&a, &b| {
                    (head.mesh.positions[a] - p)
                        .length_squared()
                        .total_cmp(&(head.mesh.positions[b] - p).length_squared())
                })
                .unwrap_or(0)
        };
        let h = (lm.get("hairline") - lm.get("menton")).length() as f32;
        let names = [
            "brow_inner_l",
            "brow_inner_r",
            "brow_outer_l",
            "mouth_corner_l",
            "mouth_corner_r",
            "upper_lip_top",
            "lower_lip_bottom",
            "menton",
            "alar_l",
            "chin",
        ];
        let ix: Vec<usize> = names.iter().map(|n| idx(n)).collect();
        let (mut disp, mut rest, mut out) = (Vec::new(), Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        for e in [
            Expression::Happiness,
            Expression::Sadness,
            Expression::Surprise,
            Expression::Fear,
            Expression::Anger,
            Expression::Disgust,
        ] {
            let pose = FacePose::expression(ExpressionSpec {
                expression: e,
                intensity: 1.0,
            });
            head.rig.deform(&pose, &mut disp, &mut out);
            let d = |k: usize| -> Vec3 { (out[ix[k]] - rest[ix[k]]) / h };
            let gap_in = ((out[ix[0]].x - out[ix[1]].x) - (rest[ix[0]].x - rest[ix[1]].x)) / h;
            let gap_c = ((out[ix[3]].x - out[ix[4]].x) - (rest[ix[3]].x - rest[ix[4]].x)) / h;
            println!(
                "{id}\t{e:?}\t{:+.3}\t{:+.3}\t{:+.3}\t{:+.3}\t{:+.3}\t{:+.3}\t{:+.3}\t{:+.3}\t{:+.3}\t{:+.3}",
                d(0).y, gap_in, d(2).y, d(3).y, gap_c, d(5).y, -d(6).y, -d(7).y, d(8).y, d(9).y
            );
        }
    }
    Ok(())
}
