//! The human cast (issue 12): every character is taken in, rigged, and its lids of skin close
//! over its eyes.

use facerig::{FacePose, Part};
use glam::Vec3;

/// Whether a ray from far in front (+z) down to `target` meets a skin triangle before it.
fn skin_in_front(pos: &[Vec3], idx: &[u32], parts: &[Part], target: Vec3) -> bool {
    let origin = target + Vec3::Z * 50.0;
    let dir = -Vec3::Z;
    idx.chunks_exact(3).any(|t| {
        if !t.iter().all(|&i| parts[i as usize] == Part::Skin) {
            return false;
        }
        let (a, b, c) = (pos[t[0] as usize], pos[t[1] as usize], pos[t[2] as usize]);
        // Möller–Trumbore.
        let (e1, e2) = (b - a, c - a);
        let p = dir.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-9 {
            return false;
        }
        let s = origin - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = dir.dot(q) / det;
        let d = e2.dot(q) / det;
        (0.0..=1.0).contains(&u) && v >= 0.0 && u + v <= 1.0 && d > 0.0 && d < 50.0 - 0.02
    })
}

#[test]
fn every_human_is_rigged_and_blinks_its_lids_of_skin_over_the_iris() {
    for (id, ..) in studio::cast::HUMANS {
        let head = studio::cast::load(id).unwrap();
        assert!(head.rig.can_blink(), "{id} cannot blink");
        let m = &head.mesh;
        for eye in [Part::EyeL, Part::EyeR] {
            let ev: Vec<Vec3> = (0..m.positions.len())
                .filter(|&i| m.parts[i] == eye)
                .map(|i| m.positions[i])
                .collect();
            let (lo, hi) = ev
                .iter()
                .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
            let c = (lo + hi) / 2.0;
            let r = (hi.z - lo.z) / 2.0;
            // The pupil (the front pole) and the iris's top and bottom edges.
            let targets = [
                Vec3::new(c.x, c.y, hi.z),
                Vec3::new(c.x, c.y + 0.35 * r, c.z + 0.92 * r),
                Vec3::new(c.x, c.y - 0.35 * r, c.z + 0.92 * r),
            ];
            let mut disp = Vec::new();
            let mut out = Vec::new();
            head.rig.deform(&FacePose::default(), &mut disp, &mut out);
            assert!(
                !skin_in_front(&out, &m.indices, &m.parts, targets[0]),
                "{id}: the pupil of {eye:?} is hidden with the eyes open"
            );
            let shut = FacePose {
                blink: 1.0,
                ..Default::default()
            };
            head.rig.deform(&shut, &mut disp, &mut out);
            for (k, t) in targets.iter().enumerate() {
                assert!(
                    skin_in_front(&out, &m.indices, &m.parts, *t),
                    "{id}: point {k} of {eye:?}'s iris still shows with the lids shut"
                );
            }
        }
    }
}

/// MakeHuman's tongue fills the mouth up to the palate: as the jaw opens it sinks further than
/// the lower teeth it turns with. Turned only with them, its back (which turns least) stayed
/// in the opening and filled it ("aa" showed a red ball between the lips). Clenched, it only
/// turns with the jaw.
#[test]
fn the_tongue_sinks_below_the_lower_teeth_as_the_jaw_opens() {
    for (id, ..) in studio::cast::HUMANS {
        let head = studio::cast::load(id).unwrap();
        let m = &head.mesh;
        let (mut disp, mut rest, mut out) = (Vec::new(), Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        let mean_dy = |out: &[Vec3], part: Part| {
            let ix: Vec<usize> = (0..m.parts.len()).filter(|&i| m.parts[i] == part).collect();
            assert!(!ix.is_empty(), "{id} has a {part:?}");
            ix.iter().map(|&i| out[i].y - rest[i].y).sum::<f32>() / ix.len() as f32
        };
        let open = FacePose {
            jaw: 1.0,
            ..Default::default()
        };
        head.rig.deform(&open, &mut disp, &mut out);
        let (tongue, teeth) = (mean_dy(&out, Part::Tongue), mean_dy(&out, Part::TeethLower));
        assert!(
            teeth < 0.0 && tongue < 1.2 * teeth,
            "{id}: the tongue drops {tongue}, the lower teeth {teeth}"
        );
        let clenched = FacePose {
            jaw: -0.2,
            ..Default::default()
        };
        head.rig.deform(&clenched, &mut disp, &mut out);
        let (tongue, teeth) = (mean_dy(&out, Part::Tongue), mean_dy(&out, Part::TeethLower));
        assert!(
            tongue > 0.0 && tongue < teeth,
            "{id}: clenched, the tongue rises {tongue}, the lower teeth {teeth}"
        );
    }
}

/// The Angular Depressor pulls the corner down onto the jaw's front, not back into the head:
/// its origin lies at most 1.4 w₀ behind the corner on every head. On four humans (and ada)
/// the ray that placed it passed under the jaw and met the neck, 2.2–2.8 w₀ behind, and
/// sadness pressed the corners' skin onto the lower teeth, which showed between the lips.
#[test]
fn the_angular_depressor_rises_from_the_jaws_front() {
    let ids = studio::cast::HUMANS
        .iter()
        .map(|(id, ..)| *id)
        .chain(["ada", "kofi", "mei"]);
    for id in ids {
        let head = studio::cast::load(id).unwrap();
        let mf = &head.rig.mouth;
        for (m, mus) in head.rig.linear_muscles() {
            if !matches!(
                m,
                facerig::MuscleId::AngularDepressorL | facerig::MuscleId::AngularDepressorR
            ) {
                continue;
            }
            let (origin, corner) = (mus.curve.cps[0], mus.curve.cps[mus.curve.cps.len() - 1]);
            let (o, c) = (mf.to_frame(origin), mf.to_frame(corner));
            let (down, back) = ((c.1 - o.1) / mf.w0, (c.2 - o.2) / mf.w0);
            assert!(
                back <= 1.4 + 1e-9 && down > back,
                "{id} {m:?}: the origin lies {down:.2} w0 below and {back:.2} w0 behind the corner"
            );
        }
    }
}

/// The orbicularis oris is on the lips of every human and of the scan, and spec §3.3's
/// calibration holds on each: OO ω₂ = +1 lowers the lower lip's middle by 0.25·h₁. On 8 of our
/// 10 heads the ring once ran 1–3 cm inside the head and the lip moved by 0.1 mm.
#[test]
fn the_mouth_ring_lies_on_the_lips_and_moves_the_lower_lip_as_calibrated() {
    let ids = studio::cast::HUMANS.iter().map(|h| h.0);
    let ids: Vec<&str> = ids.chain([studio::cast::SCAN_ID]).collect();
    for id in ids {
        let head = studio::cast::load(id).unwrap();
        if let Err(e) = head.rig.sphincter_verdict() {
            panic!("{id}: {e}");
        }
    }
}
