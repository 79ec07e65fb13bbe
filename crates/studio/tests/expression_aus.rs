//! Expressions a stranger names (issue 12): each of the six carries the action units of its
//! FACS prototype (Ekman & Friesen) on every character, measured on the deformed mesh at the
//! landmark vertices ([`facerig::facs`]) as signed fractions of the face height F (brow to
//! menton).
//!
//! Two bars:
//! * **Visible.** Every AU moves its landmark by at least [`SEEN`] of F in its direction: on the
//!   mobile movie (320×240) F is about 110 px, so 0.012·F ≈ 1.3 px there and 2.6 px on the PC
//!   movie, past the rasteriser's sub-pixel shading noise. The lids get [`SEEN_LID`] (0.9 px
//!   at 320×240): a lid's edge is a sharp line against the eyeball's white and reads at less.
//! * **As strong as the yardstick.** On the MakeHuman humans, each AU is at least as strong as
//!   MakeHuman's own CC0 ARKit faceunits make it with the textbook ARKit weights of the same
//!   prototype (`assets/cast/faceunits.json`, from `facegreet cast faceunit-reference`), where
//!   those carry it visibly. [`SHORT`] lists what the muscles knowingly fall short of, with why.

use facerig::facs::{Measure, Probe};
use facerig::{Expression, ExpressionSpec, FacePose};
use std::collections::BTreeMap;

const SEEN: f32 = 0.012;
const SEEN_LID: f32 = 0.008;

/// One AU: its name, the measure, and the direction it must move (+1 up/out/open, −1).
struct Au {
    name: &'static str,
    get: fn(&Measure) -> f32,
    sign: f32,
    lid: bool,
}

macro_rules! au {
    ($name:expr, $field:ident, $sign:expr) => {
        Au {
            name: $name,
            get: |m| m.$field,
            sign: $sign,
            lid: false,
        }
    };
    ($name:expr, $field:ident, $sign:expr, lid) => {
        Au {
            name: $name,
            get: |m| m.$field,
            sign: $sign,
            lid: true,
        }
    };
}

/// The AUs the issue asks each expression to show.
fn prototype(e: Expression) -> Vec<Au> {
    match e {
        Expression::Neutral => vec![],
        Expression::Happiness => vec![
            au!("AU6 cheeks raised", cheek_raise, 1.0),
            au!("AU6 lower lids pushed up", lower_lid_raise, 1.0, lid),
            au!("AU12 corners up", corner_raise, 1.0),
            au!("AU12 corners out", mouth_widen, 1.0),
        ],
        Expression::Sadness => vec![
            au!("AU1 inner brows raised", inner_brow_raise, 1.0),
            au!("AU4 brows drawn together", brow_gap, -1.0),
            au!("AU15 corners down", corner_raise, -1.0),
        ],
        Expression::Surprise => vec![
            au!("AU1 inner brows raised", inner_brow_raise, 1.0),
            au!("AU2 outer brows raised", outer_brow_raise, 1.0),
            au!("AU5 upper lids raised", upper_lid_raise, 1.0, lid),
            au!("AU26 jaw dropped", jaw_drop, 1.0),
            au!("AU26 mouth open", lip_height, 1.0),
        ],
        Expression::Fear => vec![
            au!("AU1 inner brows raised", inner_brow_raise, 1.0),
            au!("AU2 outer brows raised", outer_brow_raise, 1.0),
            au!("AU4 brows drawn together", brow_gap, -1.0),
            au!("AU5 upper lids raised", upper_lid_raise, 1.0, lid),
            au!("AU20 lips stretched sideways", mouth_widen, 1.0),
            au!("AU25/26 mouth open", lip_height, 1.0),
        ],
        Expression::Anger => vec![
            au!("AU4 brows lowered", inner_brow_raise, -1.0),
            au!("AU4 brows drawn together", brow_gap, -1.0),
            au!("AU5 upper lids raised", upper_lid_raise, 1.0, lid),
            au!("AU7 lower lids tense", lower_lid_raise, 1.0, lid),
            au!("AU23/24 red lip height reduced", lip_height, -1.0),
        ],
        Expression::Disgust => vec![
            au!("AU9 alae pulled up", alar_raise, 1.0),
            au!("AU10 upper lip raised", upper_lip_raise, 1.0),
            au!("AU15 corners down", corner_raise, -1.0),
            au!("AU17 lower lip pushed up", lower_lip_raise, 1.0),
        ],
    }
}

/// (character or "*", expression, AU, why) where the muscle rig knowingly does less than the
/// faceunits. The visible bar still holds for each of them.
const SHORT: &[(&str, &str, &str, &str)] = &[(
    "lin",
    "*",
    "*",
    "the faceunits are offsets in centimetres authored on an adult; on a nine-year-old's \
         shorter face the same offsets are a larger share of F, while the muscles scale with the \
         face. Lin is held to the visible bar only",
)];

fn reference() -> BTreeMap<String, BTreeMap<String, Measure>> {
    #[derive(serde::Deserialize)]
    struct R {
        characters: BTreeMap<String, BTreeMap<String, Measure>>,
    }
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../assets/cast/faceunits.json"
    );
    let text = std::fs::read_to_string(path).expect("assets/cast/faceunits.json");
    serde_json::from_str::<R>(&text)
        .expect("faceunits.json parses")
        .characters
}

#[test]
fn every_character_shows_the_action_units_of_each_expression() {
    let reference = reference();
    let mut failures = Vec::new();
    for (id, _) in studio::cast::list() {
        let head = studio::cast::load(&id).unwrap();
        let probe = Probe::new(&head.mesh, &head.landmarks, &head.rig);
        let (mut disp, mut rest, mut out) = (Vec::new(), Vec::new(), Vec::new());
        head.rig.deform(&FacePose::default(), &mut disp, &mut rest);
        for e in Expression::ALL {
            let pose = FacePose::expression(ExpressionSpec {
                expression: e,
                intensity: 1.0,
            });
            head.rig.deform(&pose, &mut disp, &mut out);
            let m = probe.measure(&head.rig, &rest, &out);
            for au in prototype(e) {
                if au.lid && !head.rig.can_blink() {
                    continue; // a sealed scan with no lids (Lee) shows no lid AUs
                }
                let v = (au.get)(&m) * au.sign;
                let floor = if au.lid { SEEN_LID } else { SEEN };
                let exempt = SHORT.iter().any(|s| {
                    (s.0 == "*" || s.0 == id)
                        && (s.1 == "*" || s.1 == e.name())
                        && (s.2 == "*" || s.2 == au.name)
                });
                if v < floor {
                    failures.push(format!(
                        "{id} {e}: {} moves {v:+.4} F, below {floor}",
                        au.name
                    ));
                }
                let Some(r) = reference.get(&id).and_then(|c| c.get(e.name())) else {
                    continue;
                };
                let theirs = (au.get)(r) * au.sign;
                if theirs >= floor && v < theirs && !exempt {
                    failures.push(format!(
                        "{id} {e}: {} moves {v:+.4} F, the faceunits {theirs:+.4} F",
                        au.name
                    ));
                }
            }
            // What must not happen: fear's stretched mouth must not smile (AU20 keeps the
            // corners at or below neutral), sadness and disgust must not smile either.
            if matches!(
                e,
                Expression::Fear | Expression::Sadness | Expression::Disgust
            ) && m.corner_raise > 0.0025
            {
                failures.push(format!(
                    "{id} {e}: the corners rise {:+.4} F (a smile)",
                    m.corner_raise
                ));
            }
            // Surprise's mouth hangs open, relaxed, not stretched.
            if e == Expression::Surprise && m.mouth_widen > 0.01 {
                failures.push(format!(
                    "{id} surprise: the mouth stretches {:+.4} F",
                    m.mouth_widen
                ));
            }
            // Anger's lips narrow, never widen.
            if e == Expression::Anger && m.mouth_widen > 0.0025 {
                failures.push(format!(
                    "{id} anger: the mouth widens {:+.4} F",
                    m.mouth_widen
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_faceunit_reference_covers_every_human_and_expression() {
    let reference = reference();
    for (id, ..) in studio::cast::HUMANS {
        let c = reference
            .get(id)
            .unwrap_or_else(|| panic!("{id} has no reference"));
        for e in Expression::ALL {
            assert!(c.contains_key(e.name()), "{id} {e}");
        }
        // The yardstick is not empty: its surprise opens the mouth and raises the brows.
        let s = &c["surprise"];
        assert!(
            s.lip_height > 0.05 && s.inner_brow_raise > 0.01,
            "{id}: {s:?}"
        );
    }
}
