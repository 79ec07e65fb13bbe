//! The tracks' specification, as tests.

use super::*;
use facerig::expression::Expression;
use facerig::lipmap::{lip_weights, target_delta, LipGains, MouthFrame};
use facerig::muscles::MuscleWeights;
use facerig::viseme::{LipTarget, Viseme};

fn msg(phonemes: Vec<(f64, f64, &str)>, set: &str) -> Message {
    Message {
        format: FORMAT_TAG.into(),
        version: FORMAT_VERSION,
        id: "t".into(),
        category: String::new(),
        text: "t".into(),
        lang: "en".into(),
        speak: None,
        voice: "voice.wav".into(),
        duration: 2.0,
        phonemes: Some(PhonemeTrack {
            symbols: set.into(),
            phonemes: phonemes
                .into_iter()
                .map(|(a, b, s)| Phoneme {
                    start: a,
                    end: b,
                    symbol: s.into(),
                })
                .collect(),
        }),
        lips: None,
        expression: None,
        life: Life::default(),
    }
}

#[test]
fn espeak_names_map_to_visemes_in_every_language() {
    use Viseme::*;
    assert_eq!(espeak_visemes("'aI"), vec![Aa, Ih]);
    assert_eq!(espeak_visemes("b"), vec![PP]);
    assert_eq!(espeak_visemes("_:"), vec![Sil]);
    assert_eq!(espeak_visemes("u:"), vec![Ou]);
    // Cantonese finals with tones, Mandarin pinyin finals with tones.
    assert_eq!(espeak_visemes("aang1"), vec![Aa, Kk]);
    assert_eq!(espeak_visemes("iE35"), vec![Ih, E]);
    // Unknown: the generic rule.
    assert_eq!(espeak_visemes("qq"), vec![Kk]);
    assert_eq!(espeak_visemes("Xoa"), vec![Oh, Aa]);
}

#[test]
fn a_bilabial_closes_the_mouth_and_a_vowel_opens_it() {
    let m = msg(
        vec![
            (0.0, 0.3, "_"),
            (0.3, 0.5, "m"),
            (0.5, 0.8, "a:"),
            (0.8, 1.0, "_"),
        ],
        "espeak:en",
    );
    let p = Performance::new(&m, None).unwrap();
    let closed = p.at(0.4);
    let open = p.at(0.65);
    assert!(closed.speaking && open.speaking);
    // PP's target lower lip (0.85) is held through the middle of the segment; an open vowel
    // drops it well below rest.
    assert!(closed.lips.0[1] <= 0.85 + 1e-9, "{:?}", closed.lips);
    assert!(open.lips.0[1] > 1.5, "{:?}", open.lips);
    assert!(!p.at(1.5).speaking);
}

#[test]
fn tracks_reject_bad_input_clearly() {
    let m = msg(vec![(0.5, 0.4, "AA")], "arpabet");
    assert!(matches!(
        Performance::new(&m, None),
        Err(TrackError::Timing(_))
    ));
    let m = msg(vec![(0.0, 0.4, "XX")], "arpabet");
    assert!(matches!(
        Performance::new(&m, None),
        Err(TrackError::Symbol { .. })
    ));
    let m = msg(vec![], "klingon");
    assert!(Performance::new(&m, None).is_ok());
    let m = msg(vec![(0.0, 0.1, "a")], "klingon");
    assert!(matches!(
        Performance::new(&m, None),
        Err(TrackError::SymbolSet(_))
    ));
    assert!(Message::from_json(
        r#"{"format":"x","version":1,"text":"","lang":"en","voice":"v","duration":1}"#
    )
    .is_err());
}

#[test]
fn expression_keys_ease_and_hold() {
    let e = ExpressionTrack::constant(Expression::Happiness, 1.0);
    let w0 = e.at(0.0).weights;
    let w1 = e.at(0.2).weights;
    let (w2, l2) = (e.at(3.0).weights, e.at(3.0).lids);
    assert_eq!(l2, Expression::Happiness.table().lids);
    let full = Expression::Happiness.table().weights;
    assert_eq!(w0, MuscleWeights::ZERO);
    assert_eq!(w2, full);
    let zm = facerig::MuscleId::ZygomaticMajorL;
    assert!((w1.get(zm)[0] - 0.5 * full.get(zm)[0]).abs() < 1e-9);
}

#[test]
fn life_blinks_every_two_to_six_seconds_and_is_reproducible() {
    let mut m = msg(vec![], "viseme");
    m.duration = 30.0;
    let p = Performance::new(&m, None).unwrap();
    let q = Performance::new(&m, None).unwrap();
    assert_eq!(p.blinks, q.blinks);
    assert!(p
        .blinks
        .windows(2)
        .all(|w| (2.0..=6.0).contains(&(w[1] - w[0]))));
    let closed = (0..3000)
        .filter(|&i| p.at(i as f64 / 100.0).blink > 0.99)
        .count();
    assert!(closed > 0);
    // The head is never exactly still.
    assert_ne!(p.at(1.0).head, p.at(1.04).head);
    m.life.seed = 2;
    assert_ne!(Performance::new(&m, None).unwrap().blinks, p.blinks);
}

/// A mouth frame on the axes, one unit wide.
#[test]
fn a_still_taken_near_a_blink_moves_to_open_eyes() {
    let mut m = msg(vec![], "viseme");
    m.duration = 30.0;
    for seed in 0..200 {
        m.life.seed = seed;
        let p = Performance::new(&m, None).unwrap();
        for &b in p.blinks.iter().filter(|&&b| b + 1.0 < m.duration) {
            // Into each blink (shut, half open) and just before it.
            for t in [b + 0.08, b + 0.15, b - 0.01, b + 1.0] {
                let s = p.eyes_open_near(t);
                assert!(
                    p.at(s).blink == 0.0,
                    "seed {seed}: {t:.2} s -> {s:.2} s still blinks"
                );
                assert!(
                    (s - t).abs() <= 0.24,
                    "seed {seed}: {t:.2} s moved to {s:.2} s"
                );
                // Open eyes are left where they are.
                if p.at(t.clamp(0.0, m.duration)).blink == 0.0 {
                    assert_eq!(s, t.clamp(0.0, m.duration));
                }
            }
        }
    }
}

fn unit_mouth() -> MouthFrame {
    MouthFrame {
        origin: glam::DVec3::ZERO,
        x: glam::DVec3::X,
        y: glam::DVec3::Y,
        z: glam::DVec3::Z,
        w0: 1.0,
        h1: 0.2,
        h2: 0.2,
        x_off: 0.1,
        head_centre: glam::DVec3::new(0.0, 0.0, -1.0),
    }
}

#[test]
fn speech_wins_on_shared_mouth_control_points() {
    let mouth_gains = LipGains::default();
    let mut d = Drive {
        lips: LipTarget([1.3, 1.0, 1.0, 1.0, 0.0]),
        speaking: true,
        expression: Expression::Sadness.table().weights,
        jaw: 0.0,
        blink: 0.0,
        lower_lid: 0.0,
        cheeks: 0.0,
        gaze: [0.0; 2],
        head: [0.0; 3],
    };
    let mouth = unit_mouth();
    let pose = compose(&d, &mouth, &mouth_gains);
    let zm = facerig::MuscleId::ZygomaticMajorL;
    let (lw, _) = lip_weights(&target_delta(&d.lips, &mouth), &mouth_gains);
    assert_eq!(pose.muscles.get(zm)[0], lw.get(zm)[0]);
    // A muscle speech does not drive keeps the expression.
    let fr = facerig::MuscleId::FrontalisInnerL;
    assert_eq!(pose.muscles.get(fr), d.expression.get(fr));
    d.speaking = false;
    assert_eq!(compose(&d, &mouth, &mouth_gains).muscles, d.expression);
}

#[test]
fn a_message_longer_than_a_minute_is_refused_before_anything_is_allocated() {
    let j = r#"{"format":"facegreet-message","version":1,"text":"x","lang":"en","voice":"v","duration":1e9}"#;
    let e = Message::from_json(j).unwrap_err();
    assert!(e.contains("at most 60"), "{e}");
    let j = j.replace("1e9", "59.5");
    let m = Message::from_json(&j).unwrap();
    assert!(Performance::new(&m, None).is_ok());
    let mut long = m.clone();
    long.duration = f64::INFINITY;
    assert!(Performance::new(&long, None).is_err());
}

#[test]
fn p_b_m_seal_the_lips_and_f_v_take_the_lower_lip_to_the_teeth() {
    let mouth = unit_mouth();
    let gains = LipGains::default();
    let pose = |v: Viseme| compose(&Drive::holding(v.target(), true), &mouth, &gains);
    let (pp, ff, aa) = (pose(Viseme::PP), pose(Viseme::FF), pose(Viseme::Aa));
    assert!(pp.seal > 0.999 && pp.tuck == 0.0, "{} {}", pp.seal, pp.tuck);
    assert!(ff.seal < 1e-9 && ff.tuck > 0.999, "{} {}", ff.seal, ff.tuck);
    assert_eq!((aa.seal, aa.tuck), (0.0, 0.0));
    // The tuck lifts the lower lip itself; the Mentalis (h₁ < 1's row) is left out for f.
    let me = facerig::MuscleId::Mentalis;
    assert!(pp.muscles.get(me)[4] > 0.0);
    assert_eq!(ff.muscles.get(me)[4], 0.0);
    // Not speaking, neither.
    let rest = compose(&Drive::holding(Viseme::FF.target(), false), &mouth, &gains);
    assert_eq!((rest.seal, rest.tuck), (0.0, 0.0));
}
