//! Mouth shapes a viewer sees at the mobile size (issue 12): each character is drawn at
//! 320×240 holding a viseme, with the mouth's inside (teeth, tongue, the cavity behind the lips)
//! painted pure green, and the green that shows is counted. Measured in pixels of that
//! picture, against the face height F in pixels there (brow to menton, about 100 px), because
//! "visible at 320×240" is the bar.
//!
//! * Open vowels show the inside: `aa` at least 5 % of F down the mouth's middle column
//!   (5 px: teeth and tongue read), `oh` at least 3 %, `E` (a mid vowel) 2.5 %.
//! * p, b and m show none of it: the lips meet (at most 4 pixels of it in the mouth, at the
//!   corners where the lips' surfaces fold into each other).
//! * o and u round the lips: the lip model's width at `ou` at most 95 % of rest (the mouth is
//!   35-40 px wide there, so 2 px narrower; the humans reach 63-79 % since the mouth ring lies
//!   on the lips), `oh` at most 97 %.
//! * f and v put the upper teeth on the lower lip: at least 10 pixels of the teeth show and at
//!   most 4 of the tongue or the cavity (the rig's tuck lifts the upper lip off the incisors,
//!   which sit behind it on the MakeHuman cast, and raises the lower lip to them).
//!
//! * Nothing shows the backdrop through the mouth (at most [`HOLES_MAX`] pixels): no viseme,
//!   nor surprise, fear, happiness or speech through a smile.
//!
//! A scan comes without teeth, tongue or cavity (Lee: its lips roll inward and end). It is
//! given them (`facerig::inside`) and held to the same bars; at rest (`sil`) its lips hide
//! them (at most 4 pixels show). Before, its vowels only stretched the lips' inner faces.

use facerig::viseme::Viseme;
use facerig::{FacePose, Part};
use glam::Vec3;
use studio::cast::{Head, Lod};
use studio::stage::{HeadMotion, Studio};
use tracks::{compose, Drive};

const W: usize = 320;
const H: usize = 240;

/// Backdrop pixels allowed in the lips' band (partly covered ones count whole). The
/// generated heads showed 22–33 at "E", 62–94 in fear and 21–77 speaking through a smile,
/// before the pockets behind their corners (`facerig::characters`), the cavity's floor going
/// down with the jaw (`facerig::place::jaw`) and its lining following the corners
/// (`place::lining_setup`). The MakeHuman cast showed none.
const HOLES_MAX: usize = 0;

/// What each vertex is painted: the teeth green, the rest of the inside (tongue, cavity) blue.
#[derive(Clone, Copy, PartialEq)]
enum Paint {
    Keep,
    Teeth,
    Inside,
}

fn paint(head: &Head) -> Vec<Paint> {
    let m = &head.mesh;
    let mouth = &head.rig.mouth;
    (0..m.positions.len())
        .map(|i| match m.parts[i] {
            Part::TeethUpper | Part::TeethLower => Paint::Teeth,
            Part::Tongue | Part::Mouth => Paint::Inside,
            Part::Skin => {
                // The cavity's lining: skin well behind the lips, inside the mouth's box.
                let (x, y, z) = mouth.to_frame(m.positions[i].as_dvec3());
                if z < -0.8 * mouth.w0 && x.abs() < 1.1 * mouth.w0 && y.abs() < 1.2 * mouth.w0 {
                    Paint::Inside
                } else {
                    Paint::Keep
                }
            }
            _ => Paint::Keep,
        })
        .collect()
}

struct Shot {
    /// Longest vertical run of the inside (teeth or not) down the mouth's middle (±2
    /// columns), px.
    column: usize,
    /// Teeth pixels in the mouth's box.
    teeth: usize,
    /// Other inside pixels (tongue, cavity) there.
    other: usize,
    /// Backdrop pixels there: holes through the head.
    holes: usize,
}

fn shoot(head: &Head, lod: &Lod, v: Viseme) -> Shot {
    let pose = compose(
        &Drive::holding(v.target(), v != Viseme::Sil),
        &head.rig.mouth,
        &head.rig.lip_gains,
    );
    shoot_pose(head, lod, &pose, v.name())
}

fn shoot_pose(head: &Head, lod: &Lod, pose: &FacePose, name: &str) -> Shot {
    // A backdrop of pure cyan, which nothing on a face comes near: where it shows in the
    // mouth, the head has a hole there.
    let mut st = Studio::new(head, W, H, 4, 1)
        .unwrap()
        .with_lod(lod)
        .with_background(raster::Background::Solid(Vec3::new(0.0, 1.0, 1.0)));
    let lm = &head.landmarks;
    let f = st.still(pose, HeadMotion::default()).unwrap();
    if let Ok(dir) = std::env::var("MOUTH_SHAPES_DUMP") {
        let path = std::path::Path::new(&dir).join(format!("{}-{name}.png", head.id));
        studio::png_io::write(&f, &path).unwrap();
    }
    let at = |n: &str| st.project(lm.get(n).as_vec3(), HeadMotion::default(), W, H);
    let (cl, cr) = (at("mouth_corner_l"), at("mouth_corner_r"));
    let (top, bottom) = (at("nose_tip").1, at("menton").1);
    let cx = ((cl.0 + cr.0) * 0.5).round() as i64;
    let (x0, x1) = (cl.0.min(cr.0).floor() as i64, cl.0.max(cr.0).ceil() as i64);
    let px = |x: i64, y: i64| {
        if x < 0 || y < 0 || x >= W as i64 || y >= H as i64 {
            return (0.0, 0.0, 0.0);
        }
        let p = &f.rgba[(y as usize * W + x as usize) * 4..][..3];
        (p[0] as f32, p[1] as f32, p[2] as f32)
    };
    // Pure green and pure blue, however dimly lit (the cavity is in shadow); nothing else in
    // the mouth's box (skin, lips: red over green over blue) comes near either.
    let teeth = |x: i64, y: i64| {
        let (r, g, b) = px(x, y);
        g > 1.5 * r.max(b) && g > 12.0
    };
    let other = |x: i64, y: i64| {
        let (r, g, b) = px(x, y);
        b > 1.5 * r.max(g) && b > 12.0
    };
    let hole = |x: i64, y: i64| {
        let (r, g, b) = px(x, y);
        g > 1.5 * r + 20.0 && b > 1.5 * r + 20.0 && (g - b).abs() < 0.25 * g.max(b)
    };
    let green = |x: i64, y: i64| teeth(x, y) || other(x, y);
    let mut column = 0;
    for x in cx - 2..=cx + 2 {
        let mut run = 0;
        for y in top as i64..=bottom as i64 {
            run = if green(x, y) { run + 1 } else { 0 };
            column = column.max(run);
        }
    }
    let (mut t, mut o, mut h) = (0, 0, 0);
    for y in top as i64..=bottom as i64 {
        for x in x0..=x1 {
            t += teeth(x, y) as usize;
            o += other(x, y) as usize;
        }
    }
    // Holes are looked for in the lips' band, and past the rest corners: a spread mouth's
    // corners move out.
    let reach = (x1 - x0) / 4;
    let (lip_top, lip_bottom) = (at("upper_lip_top").1, at("lower_lip_bottom").1);
    for y in lip_top as i64 - 2..=lip_bottom as i64 + 2 {
        for x in x0 - reach..=x1 + reach {
            h += hole(x, y) as usize;
        }
    }
    Shot {
        column,
        teeth: t,
        other: o,
        holes: h,
    }
}

#[test]
fn visemes_open_close_and_round_the_mouth_visibly_at_320x240() {
    let mut failures = Vec::new();
    for (id, _) in studio::cast::list() {
        let head = studio::cast::load(&id).unwrap();
        let st = Studio::new(&head, W, H, 4, 1).unwrap();
        let lm = &head.landmarks;
        let brow = (lm.get("brow_mid_l") + lm.get("brow_mid_r")) * 0.5;
        let f_px = (st
            .project(lm.get("menton").as_vec3(), HeadMotion::default(), W, H)
            .1
            - st.project(brow.as_vec3(), HeadMotion::default(), W, H).1) as f32;
        let marks = paint(&head);
        let mut lod = Lod::full(&head.mesh);
        for (c, &m) in lod.colors.iter_mut().zip(&marks) {
            match m {
                Paint::Teeth => *c = Vec3::new(0.0, 1.0, 0.0),
                Paint::Inside => *c = Vec3::new(0.0, 0.0, 1.0),
                Paint::Keep => {}
            }
        }
        let (mut disp, mut rest, mut out) = (Vec::new(), Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        let w0 = facerig::lipgain::measure(&head.rig, &rest).w;
        let mut held = |v: Viseme| {
            let pose = compose(
                &Drive::holding(v.target(), true),
                &head.rig.mouth,
                &head.rig.lip_gains,
            );
            head.rig.deform(&pose, &mut disp, &mut out);
            facerig::lipgain::measure(&head.rig, &out).w / w0
        };
        for (v, max) in [(Viseme::Ou, 0.95), (Viseme::Oh, 0.97)] {
            let w = held(v);
            if w > max {
                failures.push(format!(
                    "{id} {}: width {w:.3} of rest, above {max}",
                    v.name()
                ));
            }
        }
        // No viseme opens a hole through the head: drawn matte black over the cyan backdrop
        // (so that only the backdrop is cyan: the paints' green and blue blend into cyan at
        // the teeth's edges), at the level of detail the phone movie draws.
        let mut black = head.lod_for(H).clone();
        black.colors.iter_mut().for_each(|c| *c = Vec3::ZERO);
        black.gloss.iter_mut().for_each(|g| *g = 0.0);
        let mut shots: Vec<(String, Shot)> = Viseme::ALL
            .iter()
            .map(|&v| (v.name().to_string(), shoot(&head, &black, v)))
            .collect();
        // The expressions that open or spread the mouth most, too.
        for e in [
            facerig::Expression::Happiness,
            facerig::Expression::Surprise,
            facerig::Expression::Fear,
        ] {
            let pose = FacePose::expression(facerig::ExpressionSpec {
                expression: e,
                intensity: 1.0,
            });
            shots.push((
                e.name().to_string(),
                shoot_pose(&head, &black, &pose, e.name()),
            ));
        }
        // And speech through a smile, as the greetings have it (happiness at 0.8).
        let smile = facerig::Expression::Happiness.table();
        for v in [Viseme::Aa, Viseme::E, Viseme::Ih, Viseme::Oh] {
            let drive = Drive {
                expression: smile.weights.scaled(0.8),
                jaw: smile.jaw * 0.8,
                lower_lid: smile.lower_lids * 0.8,
                cheeks: smile.cheeks * 0.8,
                ..Drive::holding(v.target(), true)
            };
            let pose = compose(&drive, &head.rig.mouth, &head.rig.lip_gains);
            let name = format!("smiling {}", v.name());
            shots.push((name.clone(), shoot_pose(&head, &black, &pose, &name)));
        }
        for (name, s) in &shots {
            if s.holes > 0 {
                eprintln!("{id} {name}: {} px of the backdrop in the mouth", s.holes);
            }
            if s.holes > HOLES_MAX {
                failures.push(format!(
                    "{id} {name}: {} px of the backdrop show through the mouth",
                    s.holes
                ));
            }
        }
        if id == studio::cast::SCAN_ID {
            let sil = shoot(&head, &lod, Viseme::Sil);
            eprintln!("{id} sil: {} px of the inside", sil.teeth + sil.other);
            if sil.teeth + sil.other > 4 {
                failures.push(format!(
                    "{id} sil: {} px of the inside it was given show at rest",
                    sil.teeth + sil.other
                ));
            }
        }
        for (v, min) in [(Viseme::Aa, 0.05), (Viseme::E, 0.025), (Viseme::Oh, 0.03)] {
            let s = shoot(&head, &lod, v);
            let frac = s.column as f32 / f_px;
            eprintln!(
                "{id} {}: {frac:.3} F of the inside down the middle",
                v.name()
            );
            if frac < min {
                failures.push(format!(
                    "{id} {}: {} px of the inside show down the middle ({frac:.3} F), below {min}",
                    v.name(),
                    s.column
                ));
            }
        }
        let pp = shoot(&head, &lod, Viseme::PP);
        if pp.teeth + pp.other > 4 {
            failures.push(format!(
                "{id} PP: {} px of the inside show",
                pp.teeth + pp.other
            ));
        }
        let ff = shoot(&head, &lod, Viseme::FF);
        eprintln!(
            "{id} FF: {} px of teeth, {} of the inside",
            ff.teeth, ff.other
        );
        if ff.other > 4 {
            failures.push(format!(
                "{id} FF: {} px of the tongue or cavity show ({} of teeth)",
                ff.other, ff.teeth
            ));
        }
        // f and v: the upper teeth on the lower lip, a band of them between the lips (19–57 px
        // on our heads; 0–4 before the tuck, 32 on kofi whose lips rest apart).
        if ff.teeth < 10 {
            failures.push(format!(
                "{id} FF: {} px of the upper teeth show, below 10",
                ff.teeth
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The seal (p, b, m) and the tuck (f, v) move a lip vertex and its mirror image alike. Both
/// find the lips' edges in bins across the mouth; a bin the lower lip's edge had no vertex in
/// (left of Lin's midline) left a strip of the upper lip unlifted, a notch down the middle of
/// every f and v (0.345 half-widths w₀ against its mirror), and the midline counting in one
/// middle bin only notched Rosa's closed lips (0.209 w₀). On a symmetric head (the MakeHuman
/// cast is) a vertex's vertical motion and its mirror's differ by at most 2 % of w₀, about a
/// tenth of a pixel at 320×240.
#[test]
fn the_seal_and_the_tuck_move_both_halves_of_the_lips_alike() {
    let mut failures = Vec::new();
    for (id, _) in studio::cast::list() {
        let head = studio::cast::load(&id).unwrap();
        let m = &head.rig.mouth;
        let (mut disp, mut rest) = (Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        let frame: Vec<_> = rest.iter().map(|p| m.to_frame(p.as_dvec3())).collect();
        // Lip vertices left of the midline with a mirror on the right (within 0.5 % of w₀).
        let lips: Vec<usize> = (0..rest.len())
            .filter(|&i| {
                let (x, y, z) = frame[i];
                head.mesh.parts[i] == Part::Skin
                    && x < -0.01 * m.w0
                    && x > -0.8 * m.w0
                    && y.abs() < 0.6 * m.w0
                    && z > 0.0
            })
            .collect();
        // Every vertex at the mirror point (a slit cut through the mesh has an upper and a
        // lower copy of each vertex on it).
        let mirrors = |i: usize| -> Vec<usize> {
            let (x, y, z) = frame[i];
            (0..rest.len())
                .filter(|&j| {
                    let (a, b, c) = frame[j];
                    head.mesh.parts[j] == Part::Skin
                        && ((a + x).powi(2) + (b - y).powi(2) + (c - z).powi(2)).sqrt()
                            < 0.005 * m.w0
                })
                .collect()
        };
        let pairs: Vec<(usize, Vec<usize>)> = lips
            .iter()
            .map(|&i| (i, mirrors(i)))
            .filter(|(_, js)| !js.is_empty())
            .collect();
        if pairs.len() < lips.len() / 2 {
            // Not a symmetric head: nothing to compare.
            continue;
        }
        for (name, pose) in [
            (
                "seal",
                FacePose {
                    seal: 1.0,
                    ..FacePose::default()
                },
            ),
            (
                "tuck",
                FacePose {
                    tuck: 1.0,
                    ..FacePose::default()
                },
            ),
        ] {
            let mut out = Vec::new();
            head.rig.deform(&pose, &mut disp, &mut out);
            let dy = |i: usize| m.to_frame(out[i].as_dvec3()).1 - frame[i].1;
            let worst = pairs
                .iter()
                .map(|(i, js)| {
                    let d = js
                        .iter()
                        .map(|&j| (dy(*i) - dy(j)).abs())
                        .fold(f64::INFINITY, f64::min);
                    (d / m.w0, *i)
                })
                .max_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((d, i)) = worst {
                println!(
                    "{id} {name}: worst mirror difference {d:.4} w0 over {} pairs",
                    pairs.len()
                );
                if d > 0.02 {
                    let (x, y, _) = frame[i];
                    failures.push(format!(
                        "{id} {name}: the vertex at x {:+.3}, y {:+.3} w0 moves {:.3} w0 \
                         otherwise than its mirror",
                        x / m.w0,
                        y / m.w0,
                        d
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Rounding the lips (o, u) draws both lips' ends in alike. Measured on the deformed mesh: of
/// the lip vertices whose rest place is 0.8–1.0 w₀ out from the middle (the last fifth of each
/// lip, beside the corner), the mean distance out after `oh` and `ou`, upper lip against lower,
/// each side. The mouth ring's pull on its lateral control points was measured from above the
/// corner line (their height), so the upper lip's ends came in further than the lower lip's:
/// Lin's by 0.13–0.14 w₀, Kenji's by 0.06, and Lin's upper lip hung over the opening's sides
/// as hooks with skin below them. Measured from the corner line, no head's gap is over
/// 0.025 w₀; the bar, 0.05 w₀, is a pixel at 320×240 (w₀ is about 19 px there).
#[test]
fn rounding_the_lips_draws_both_lips_ends_in_alike() {
    let mut failures = Vec::new();
    for (id, _) in studio::cast::list() {
        let head = studio::cast::load(&id).unwrap();
        let m = &head.rig.mouth;
        let tags = head.rig.lip_tags();
        let (mut disp, mut out) = (Vec::new(), Vec::new());
        for v in [Viseme::Oh, Viseme::Ou] {
            let pose = compose(
                &Drive::holding(v.target(), true),
                &head.rig.mouth,
                &head.rig.lip_gains,
            );
            head.rig.deform(&pose, &mut disp, &mut out);
            for side in [1.0, -1.0] {
                let mean = |want: facerig::LipTag| {
                    let xs: Vec<f64> = head
                        .rig
                        .rest()
                        .iter()
                        .enumerate()
                        .filter(|&(i, p)| {
                            let (x, y, z) = m.to_frame(p.as_dvec3());
                            let xf = side * x / m.w0;
                            head.mesh.parts[i] == Part::Skin
                                && tags[i] == want
                                && (0.8..=1.0).contains(&xf)
                                && y.abs() < 0.6 * m.w0
                                && z > -0.3 * m.w0
                        })
                        .map(|(i, _)| side * m.to_frame(out[i].as_dvec3()).0 / m.w0)
                        .collect();
                    (!xs.is_empty()).then(|| xs.iter().sum::<f64>() / xs.len() as f64)
                };
                let (Some(up), Some(lo)) =
                    (mean(facerig::LipTag::Upper), mean(facerig::LipTag::Lower))
                else {
                    continue;
                };
                println!(
                    "{id} {} {}: ends at {up:.3} w0 (upper) and {lo:.3} w0 (lower)",
                    v.name(),
                    if side > 0.0 { "left" } else { "right" }
                );
                if (up - lo).abs() > 0.05 {
                    failures.push(format!(
                        "{id} {}: the upper lip's end comes in to {up:.3} w0, the lower's to {lo:.3} w0",
                        v.name()
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Rounding narrows the mouth about as far as the viseme asks: the lip model's width (fitted to
/// the deformed lip loop, over its rest width) at CH, RR, oh and ou is at most 0.05 narrower
/// than asked (2 px of a ~38 px mouth at 320×240) and narrower than rest by at least half of
/// what is asked. Lin's OO.ω₁ = ω₃ moved her lips' peaks by 0.004 at +0.5, so its calibrated
/// gain sat at the clamp (40) and drove that group to its limit in every rounding: 0.68 at CH
/// and RR for 0.85 asked, 0.66 at oh for 0.80. Such a group now keeps the default gain. Her
/// narrowing, calibrated at +0.5, still took "ou" to 0.63 for 0.70; it is now brought back
/// to what "ou" asks (`lipgain`).
#[test]
fn rounding_narrows_the_mouth_about_as_far_as_asked() {
    let mut failures = Vec::new();
    for (id, _) in studio::cast::list() {
        let head = studio::cast::load(&id).unwrap();
        let (mut disp, mut rest, mut out) = (Vec::new(), Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        let w0 = facerig::lipgain::measure(&head.rig, &rest).w;
        for v in [Viseme::CH, Viseme::RR, Viseme::Oh, Viseme::Ou] {
            let asked = v.target().0[0];
            let pose = compose(
                &Drive::holding(v.target(), true),
                &head.rig.mouth,
                &head.rig.lip_gains,
            );
            head.rig.deform(&pose, &mut disp, &mut out);
            let w = facerig::lipgain::measure(&head.rig, &out).w / w0;
            println!("{id} {}: width {w:.3} of rest, {asked:.2} asked", v.name());
            if w < asked - 0.05 || w > 1.0 - 0.5 * (1.0 - asked) {
                failures.push(format!(
                    "{id} {}: width {w:.3} of rest for {asked:.2} asked",
                    v.name()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The statue's lips are one sculpted surface, parted by `facerig::inside::part_lips` along
/// its triangles' edges. Where they are coarse (her left corner) the parting was a saw whose
/// teeth stretched into spikes as the mouth opened, with the backdrop showing between them:
/// drawn matte black over a cyan backdrop at 960×720, 89 pixels of it in fear, 6 in surprise,
/// 69 in disgust and 3 in anger. Straightened by a majority filter over the triangles and kept
/// joined over each lip's last fifth: 2, 1, 0 and 0. The bar is 3 pixels (a sliver 17 px in
/// from one corner stays in fear and surprise, where the pocket behind the corner does not
/// quite reach; at the pc movie's 640×480 it is a pixel).
#[test]
fn the_statues_parted_lips_open_without_holes() {
    let Some(path) = studio::cast::testdata_dir()
        .map(|d| d.join("heads/nemetona.glb"))
        .filter(|p| p.exists())
    else {
        assert!(
            std::env::var_os("FACEGREET_REQUIRE_TESTDATA").is_none(),
            "../shared/testdata/heads/nemetona.glb is required (FACEGREET_REQUIRE_TESTDATA is set)"
        );
        eprintln!("SKIPPED: ../shared/testdata/heads/nemetona.glb is not beside the checkout");
        return;
    };
    let head =
        studio::cast::load_source("statue", studio::cast::HeadFile::Upload(&path, "[]"), None)
            .unwrap();
    let (w, h) = (960usize, 720usize);
    let mut black = Lod::full(&head.mesh);
    black.colors.iter_mut().for_each(|c| *c = Vec3::ZERO);
    let mut st = Studio::new(&head, w, h, 4, 1)
        .unwrap()
        .with_lod(&black)
        .with_background(raster::Background::Solid(Vec3::new(0.0, 1.0, 1.0)));
    let lm = &head.landmarks;
    let at = |st: &Studio, n: &str| st.project(lm.get(n).as_vec3(), HeadMotion::default(), w, h);
    let (cl, cr) = (at(&st, "mouth_corner_l"), at(&st, "mouth_corner_r"));
    let (top, bottom) = (at(&st, "nose_tip").1, at(&st, "menton").1);
    let (x0, x1) = (cl.0.min(cr.0), cl.0.max(cr.0));
    let reach = (x1 - x0) / 4.0;
    let mut failures = Vec::new();
    for e in ["fear", "surprise", "disgust", "anger", "happiness"] {
        let spec: facerig::ExpressionSpec = e.parse().unwrap();
        let f = st
            .still(&FacePose::expression(spec), HeadMotion::default())
            .unwrap();
        let mut holes = 0;
        for y in top as usize..=(bottom as usize).min(h - 1) {
            for x in (x0 - reach).max(0.0) as usize..=((x1 + reach) as usize).min(w - 1) {
                let p = &f.rgba[(y * w + x) * 4..][..3];
                let (r, g, b) = (p[0] as f32, p[1] as f32, p[2] as f32);
                holes += (g > 1.5 * r + 20.0 && b > 1.5 * r + 20.0) as usize;
            }
        }
        println!("statue {e}: {holes} px of the backdrop through the mouth");
        if holes > 3 {
            failures.push(format!(
                "{e}: {holes} px of the backdrop show through the mouth"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
