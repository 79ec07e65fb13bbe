//! The rig placed on the built-in cast behaves like faces do.

use facerig::characters::{cast, generate};
use facerig::{Expression, FacePose, MuscleId, MuscleWeights, Rig};
use glam::Vec3;
use proptest::prelude::*;
use std::sync::OnceLock;

fn ada() -> &'static (facerig::characters::Character, Rig) {
    static C: OnceLock<(facerig::characters::Character, Rig)> = OnceLock::new();
    C.get_or_init(|| {
        let c = generate(&cast()[0]);
        let rig = Rig::build(&c.mesh, &c.landmarks).expect("rig places itself");
        (c, rig)
    })
}

fn deform(rig: &Rig, pose: &FacePose) -> Vec<Vec3> {
    let (mut d, mut out) = (Vec::new(), Vec::new());
    rig.deform(pose, &mut d, &mut out);
    out
}

fn nearest(rig: &Rig, p: glam::DVec3) -> usize {
    let p = p.as_vec3();
    let tags = rig.lip_tags();
    (0..rig.rest().len())
        .filter(|&i| tags[i] != facerig::LipTag::None || (rig.rest()[i] - p).length() < 5.0)
        .min_by(|&a, &b| {
            (rig.rest()[a] - p)
                .length()
                .total_cmp(&(rig.rest()[b] - p).length())
        })
        .unwrap()
}

fn pose_of(e: Expression) -> FacePose {
    FacePose::expression(facerig::ExpressionSpec {
        expression: e,
        intensity: 1.0,
    })
}

/// Mean y of the tenth of a lid part's vertices nearest the eye's opening.
fn lid_edge(c: &facerig::characters::Character, pos: &[Vec3], part: facerig::Part) -> f32 {
    let mut ys: Vec<f32> = (0..pos.len())
        .filter(|&i| c.mesh.parts[i] == part)
        .map(|i| pos[i].y)
        .collect();
    ys.sort_by(f32::total_cmp);
    if part == facerig::Part::LidLowerL {
        ys.reverse();
    }
    let n = (ys.len() / 10).max(1);
    ys[..n].iter().sum::<f32>() / n as f32
}

#[test]
fn surprise_fear_and_anger_raise_the_upper_lids_and_anger_tenses_the_lower() {
    let (c, rig) = ada();
    let up = |pos: &[Vec3]| lid_edge(c, pos, facerig::Part::LidUpperL);
    let lo = |pos: &[Vec3]| lid_edge(c, pos, facerig::Part::LidLowerL);
    let rest = up(rig.rest());
    // AU5 in all three (FACS: surprise 5B, fear 5, anger 5+7).
    for e in [Expression::Surprise, Expression::Fear, Expression::Anger] {
        let u = up(&deform(rig, &pose_of(e)));
        assert!(u > rest + 0.02, "{e}: upper lid {u} vs {rest}");
    }
    // AU7: anger's lower lid rises; happiness's (AU6) too, and its upper lid lowers.
    let anger = deform(rig, &pose_of(Expression::Anger));
    assert!(
        lo(&anger) > lo(rig.rest()) + 0.01,
        "{} vs {}",
        lo(&anger),
        lo(rig.rest())
    );
    let happy = deform(rig, &pose_of(Expression::Happiness));
    assert!(up(&happy) < rest - 0.02);
}

#[test]
fn surprise_raises_the_brows_by_a_visible_amount() {
    let (c, rig) = ada();
    let lm = &c.landmarks;
    let face_h = (lm.get("hairline") - lm.get("menton")).length() as f32;
    let out = deform(rig, &pose_of(Expression::Surprise));
    let i = nearest(rig, lm.get("brow_mid_l"));
    let up = (out[i] - rig.rest()[i]).y / face_h;
    // A real surprise lifts the brows by several % of the face height (2 % before the brow κ).
    assert!(up > 0.03 && up < 0.12, "{up}");
}

#[test]
fn the_rig_places_itself_on_every_built_in_character() {
    for sp in cast() {
        let c = generate(&sp);
        let rig = Rig::build(&c.mesh, &c.landmarks).unwrap();
        for (m, muscle) in rig.linear_muscles() {
            assert!(
                !muscle.zone.is_empty(),
                "{}: {} has no vertices in its zone",
                sp.id,
                m.abbr()
            );
            assert!(muscle.gain.is_finite() && muscle.gain > 0.0);
        }
        assert!(rig.sphincter().vertex_count() > 50, "{}", sp.id);
        sphincter_is_on_the_lips_and_calibrated(sp.id, &rig);
        // The rows that carry speech must calibrate.
        for row in facerig::lipmap::LipGains::SPEECH_ROWS {
            assert!(
                !rig.lip_gains.uncalibrated.iter().any(|r| r == row),
                "{}: {row} uncalibrated",
                sp.id
            );
        }
    }
}

/// Spec §3.3's calibration holds: OO ω₂ = +1 moves the lower lip's middle down by 0.25·h₁
/// (in the mouth's plane). It did not on most heads while the ring ran inside the head: the
/// lower lip lay beyond d₁ of it and the lip moved 0.1 mm.
fn sphincter_is_on_the_lips_and_calibrated(id: &str, rig: &Rig) {
    if let Err(e) = rig.sphincter_verdict() {
        panic!("{id}: {e}");
    }
}

#[test]
fn a_zero_pose_leaves_the_mesh_bit_identical() {
    let (c, rig) = ada();
    assert_eq!(deform(rig, &FacePose::default()), c.mesh.positions);
}

#[test]
fn happiness_lifts_the_mouth_corners_and_sadness_lowers_them() {
    let (c, rig) = ada();
    let corner = nearest(rig, c.landmarks.get("mouth_corner_l"));
    let rest_y = rig.rest()[corner].y;
    let happy = deform(rig, &pose_of(Expression::Happiness))[corner].y;
    let sad = deform(rig, &pose_of(Expression::Sadness))[corner].y;
    assert!(happy > rest_y + 0.2, "corner rose {}", happy - rest_y);
    assert!(sad < rest_y - 0.1, "corner fell {}", rest_y - sad);
}

#[test]
fn the_cheek_raise_lifts_the_cheek_below_the_eye_and_leaves_the_nose_and_mouth() {
    // AU6 as orbicularis oculi's orbital part: the malar skin a third of the way from the outer
    // eye corner to the mouth corner rises, sliding along the face (it may not push out into
    // a bag); the nose's side, the mouth corners and the forehead stay.
    let (c, rig) = ada();
    let lm = &c.landmarks;
    let pose = FacePose {
        cheeks: 1.0,
        ..FacePose::default()
    };
    let out = deform(rig, &pose);
    let rest = rig.rest();
    let (eye, corner) = (lm.get("eye_outer_l"), lm.get("mouth_corner_l"));
    let cheek = nearest(rig, eye + (corner - eye) * 0.33);
    let lift = out[cheek] - rest[cheek];
    let face = (lm.get("nasion").y - lm.get("menton").y) as f32;
    assert!(lift.y > 0.02 * face, "cheek rose {:.4} F", lift.y / face);
    assert!(
        lift.z.abs() < 0.5 * lift.y,
        "cheek moved {:.3} out for {:.3} up",
        lift.z,
        lift.y
    );
    for name in ["alar_l", "mouth_corner_l", "nasion", "brow_mid_l"] {
        let i = nearest(rig, lm.get(name));
        let d = (out[i] - rest[i]).length();
        assert!(d < 1e-3 * face, "{name} moved {d}");
    }
    // Both sides alike.
    let right = nearest(
        rig,
        lm.get("eye_outer_r") + (lm.get("mouth_corner_r") - lm.get("eye_outer_r")) * 0.33,
    );
    let r = out[right] - rest[right];
    assert!(
        (r.y - lift.y).abs() < 0.1 * lift.y,
        "left {} right {}",
        lift.y,
        r.y
    );
}

#[test]
fn surprise_raises_the_brows_and_opens_the_mouth() {
    let (c, rig) = ada();
    let brow = nearest(rig, c.landmarks.get("brow_mid_l"));
    let lower = nearest(rig, c.landmarks.get("lower_lip_bottom"));
    let p = deform(rig, &pose_of(Expression::Surprise));
    assert!(p[brow].y > rig.rest()[brow].y + 0.2);
    assert!(
        p[lower].y < rig.rest()[lower].y - 0.5,
        "lower lip dropped {}",
        rig.rest()[lower].y - p[lower].y
    );
}

#[test]
fn anger_pulls_the_inner_brows_down() {
    let (c, rig) = ada();
    let brow = nearest(rig, c.landmarks.get("brow_inner_l"));
    let p = deform(rig, &pose_of(Expression::Anger));
    assert!(p[brow].y < rig.rest()[brow].y - 0.05);
}

#[test]
fn lip_measurement_follows_the_mouth_opening() {
    let (_, rig) = ada();
    let rest = facerig::lipgain::measure(rig, rig.rest());
    let open = facerig::lipgain::measure(
        rig,
        &deform(
            rig,
            &FacePose {
                jaw: 0.8,
                ..Default::default()
            },
        ),
    );
    assert!(open.h1 > rest.h1 * 1.3, "h1 {} → {}", rest.h1, open.h1);
}

#[test]
fn a_blink_closes_the_upper_lid() {
    let (c, rig) = ada();
    assert!(rig.can_blink());
    let lid: Vec<usize> = (0..c.mesh.parts.len())
        .filter(|&i| c.mesh.parts[i] == facerig::Part::LidUpperL)
        .collect();
    let p = deform(
        rig,
        &FacePose {
            blink: 1.0,
            ..Default::default()
        },
    );
    let mean = |v: &[Vec3]| lid.iter().map(|&i| v[i].y).sum::<f32>() / lid.len() as f32;
    assert!(mean(&p) < mean(rig.rest()) - 0.3);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    #[test]
    fn the_same_pose_always_gives_the_same_mesh(k in 0usize..22, cp in 0usize..3, v in -1.0f64..2.0) {
        let (_, rig) = ada();
        let mut w = MuscleWeights::ZERO;
        w.get_mut(MuscleId::ALL[k])[cp] = v;
        let pose = FacePose { muscles: w, ..Default::default() };
        prop_assert_eq!(deform(rig, &pose), deform(rig, &pose));
    }
}

/// A rig restricted to a few vertices moves them exactly as the whole rig does.
#[test]
fn a_restricted_rig_moves_its_vertices_as_the_whole_rig_does() {
    let (_, rig) = ada();
    let n = rig.rest().len();
    let keep: Vec<u32> = (0..n as u32).step_by(97).collect();
    let small = rig.restricted(&keep);
    assert_eq!(small.rest().len(), keep.len());
    for e in [
        Expression::Happiness,
        Expression::Surprise,
        Expression::Anger,
    ] {
        let w = e.table().weights;
        let mut full = vec![Vec3::ZERO; n];
        rig.muscle_displacements(&w, &mut full);
        let mut part = vec![Vec3::ZERO; keep.len()];
        small.muscle_displacements(&w, &mut part);
        let moved = keep
            .iter()
            .filter(|&&k| full[k as usize].length() > 1e-4)
            .count();
        assert!(moved > 5, "{e:?} moves {moved} of the kept vertices");
        for (i, &k) in keep.iter().enumerate() {
            assert_eq!(part[i], full[k as usize], "{e:?} vertex {k}");
            assert_eq!(small.rest()[i], rig.rest()[k as usize]);
        }
    }
}

/// A tongue that sits below the lower teeth's edge at rest (the generated heads') only turns
/// with the jaw, and less than the teeth in front of it (it sits nearer the hinge): sunk as
/// MakeHuman's is (`crates/studio/tests/human_cast.rs`), it came out through ada's, kofi's
/// and mei's chins in surprise.
#[test]
fn a_tongue_below_the_lower_teeth_only_turns_with_the_jaw() {
    let (c, rig) = ada();
    let rest = deform(rig, &FacePose::default());
    let mean_dy = |out: &[Vec3], part: facerig::Part| {
        let ix: Vec<usize> = (0..c.mesh.parts.len())
            .filter(|&i| c.mesh.parts[i] == part)
            .collect();
        assert!(!ix.is_empty(), "ada has a {part:?}");
        ix.iter().map(|&i| out[i].y - rest[i].y).sum::<f32>() / ix.len() as f32
    };
    for (jaw, what) in [(1.0, "open"), (-0.2, "clenched")] {
        let out = deform(
            rig,
            &FacePose {
                jaw,
                ..FacePose::default()
            },
        );
        let (tongue, teeth) = (
            mean_dy(&out, facerig::Part::Tongue),
            mean_dy(&out, facerig::Part::TeethLower),
        );
        assert!(
            tongue * teeth > 0.0 && tongue.abs() < teeth.abs(),
            "{what}, the tongue moves {tongue}, the lower teeth {teeth}"
        );
    }
}
