//! The smile against the yardstick's, vertex by vertex (issue 12): per MakeHuman human, AU6,
//! AU12 and the mouth's widening (ours/faceunits'), how far the skin between the mouth and the
//! eyes folds (the dihedral angle change of its edges, beside the nose and under the eyes: the
//! 0.5 % and 2 % worst, ours/theirs; a fold shows as tens of degrees), and the RMS difference of
//! the two displacement fields (in F):
//! `cargo run --release -p studio --example smile_field -- anny-0.6.2-py3-none-any.whl amara kenji`.
//! The faceunits' field is cached in the temp directory per character.
use facerig::expression::{Expression, ExpressionSpec};
use facerig::facs::Probe;
use facerig::FacePose;
use glam::Vec3;
fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 3 {
        anyhow::bail!("usage: smile_field WHEEL ID...");
    }
    let mut tot = [0f64; 6];
    for id in &a[2..] {
        let head = studio::cast::load(id)?;
        let rig = &head.rig;
        let lm = &head.landmarks;
        let mesh = &head.mesh;
        let p = FacePose::expression(ExpressionSpec {
            expression: Expression::Happiness,
            intensity: 1.0,
        });
        let (mut disp, mut out, mut rest) = (Vec::new(), Vec::new(), Vec::new());
        rig.deform(&FacePose::default(), &mut disp, &mut rest);
        rig.deform(&p, &mut disp, &mut out);
        let cache = std::env::temp_dir().join(format!("facegreet-smile-{id}.json"));
        // A cache from another build of the cast (other vertices) is made again.
        let cached: Option<Vec<Vec3>> = std::fs::read(&cache)
            .ok()
            .and_then(|b| serde_json::from_slice::<Vec<[f32; 3]>>(&b).ok())
            .map(|v| v.into_iter().map(Vec3::from).collect())
            .filter(|v: &Vec<Vec3>| v.len() == rest.len());
        let fu: Vec<Vec3> = match cached {
            Some(v) => v,
            None => {
                let f = studio::makehuman::reference::faceunit_positions(
                    std::path::Path::new(&a[1]),
                    id,
                    Expression::Happiness,
                )?;
                std::fs::write(
                    &cache,
                    serde_json::to_vec(&f.iter().map(|v| v.to_array()).collect::<Vec<_>>())?,
                )?;
                f
            }
        };
        let probe = Probe::new(mesh, lm, rig);
        let m = probe.measure(rig, &rest, &out);
        let mf = probe.measure(rig, &rest, &fu);
        let mouth = &rig.mouth;
        let h = (lm.get("nasion").y - lm.get("menton").y) as f32;
        // Front skin in a box of the mouth frame (|x| and y in w₀).
        let in_box = |i: usize, xs: std::ops::Range<f64>, ys: std::ops::Range<f64>| {
            let (x, y, z) = mouth.to_frame(rest[i].as_dvec3());
            mesh.parts[i] == facerig::mesh::Part::Skin
                && z > -1.2 * mouth.w0
                && xs.contains(&(x.abs() / mouth.w0))
                && ys.contains(&(y / mouth.w0))
        };
        // The field is compared over the cheeks and lips; folds are looked for between the
        // mouth and the eyes, away from the lips and lids.
        let field_region = |i: usize| in_box(i, 0.3..2.6, -1.0..3.2);
        let fold_region = |i: usize| in_box(i, 0.4..2.2, 0.6..2.4);
        let tris: Vec<[usize; 3]> = mesh
            .indices
            .chunks_exact(3)
            .map(|t| [t[0] as usize, t[1] as usize, t[2] as usize])
            .filter(|t| t.iter().all(|&i| fold_region(i)))
            .collect();
        let mut edges: std::collections::HashMap<(usize, usize), Vec<usize>> = Default::default();
        for (k, t) in tris.iter().enumerate() {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                edges.entry((a.min(b), a.max(b))).or_default().push(k);
            }
        }
        let crease = |f: &[Vec3]| {
            let nrm = |p: &[Vec3], t: &[usize; 3]| {
                (p[t[1]] - p[t[0]])
                    .cross(p[t[2]] - p[t[0]])
                    .normalize_or_zero()
            };
            let mut v: Vec<f32> = edges
                .values()
                .filter(|ts| ts.len() == 2)
                .map(|ts| {
                    let r = nrm(&rest, &tris[ts[0]])
                        .dot(nrm(&rest, &tris[ts[1]]))
                        .clamp(-1.0, 1.0)
                        .acos();
                    let d = nrm(f, &tris[ts[0]])
                        .dot(nrm(f, &tris[ts[1]]))
                        .clamp(-1.0, 1.0)
                        .acos();
                    (d - r).to_degrees()
                })
                .collect();
            if v.is_empty() {
                return (0.0, 0.0);
            }
            v.sort_by(|a, b| b.total_cmp(a));
            (v[v.len() / 200], v[v.len() / 50])
        };
        let (c1, c5) = crease(&out);
        let (t1, t5) = crease(&fu);
        let (mut se, mut n) = (0f64, 0f64);
        for i in 0..rest.len() {
            if field_region(i) {
                let d = ((out[i] - rest[i]) - (fu[i] - rest[i])).length() / h;
                se += (d * d) as f64;
                n += 1.0;
            }
        }
        let rms = (se / n).sqrt();
        println!("{id:7} AU6 {:.3}/{:.3} AU12 {:.3}/{:.3} widen {:.3}/{:.3} bend.5% {:.1}/{:.1} 2% {:.1}/{:.1} rms {:.3}",
            m.cheek_raise, mf.cheek_raise, m.corner_raise, mf.corner_raise, m.mouth_widen, mf.mouth_widen, c1, t1, c5, t5, rms);
        for (k, v) in [
            m.cheek_raise / mf.cheek_raise,
            m.corner_raise / mf.corner_raise,
            m.mouth_widen / mf.mouth_widen,
            c1,
            c5,
            rms as f32,
        ]
        .into_iter()
        .enumerate()
        {
            tot[k] += v as f64 / (a.len() - 2) as f64;
        }
    }
    println!(
        "MEAN   AU6x {:.2} AU12x {:.2} widenx {:.2} bend.5% {:.2} 2% {:.2} rms {:.4}",
        tot[0], tot[1], tot[2], tot[3], tot[4], tot[5]
    );
    Ok(())
}
