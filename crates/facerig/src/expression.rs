//! Action units and the expression weight tables (spec §5).

use crate::muscles::{MuscleId, MuscleWeights};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use MuscleId::*;

/// The six basic expressions plus neutral (§5.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Expression {
    /// All increments zero; the reject class of §6.
    Neutral,
    /// Paper Table 1 (smile).
    Happiness,
    /// AU 1+4+15.
    Sadness,
    /// AU 1+2+5B+26.
    Surprise,
    /// AU 1+2+4+5+7+20+26.
    Fear,
    /// AU 4+5+7+23.
    Anger,
    /// AU 9+10+15+16.
    Disgust,
}

impl Expression {
    /// Neutral first, then the six in the paper's order.
    pub const ALL: [Expression; 7] = [
        Expression::Neutral,
        Expression::Happiness,
        Expression::Sadness,
        Expression::Surprise,
        Expression::Fear,
        Expression::Anger,
        Expression::Disgust,
    ];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Expression::Neutral => "neutral",
            Expression::Happiness => "happiness",
            Expression::Sadness => "sadness",
            Expression::Surprise => "surprise",
            Expression::Fear => "fear",
            Expression::Anger => "anger",
            Expression::Disgust => "disgust",
        }
    }

    /// The spec's §5.3 table as written (the test vectors of Appendix A use these). The face
    /// shows [`Expression::table`].
    pub fn spec_table(self) -> ExpressionTable {
        let mut w = MuscleWeights::ZERO;
        let mut jaw = 0.0;
        let lids = match self {
            Expression::Neutral => 0.0,
            Expression::Happiness => 0.2,
            Expression::Sadness => 0.25,
            Expression::Surprise => -0.35,
            Expression::Fear => -0.3,
            Expression::Anger => 0.3,
            Expression::Disgust => 0.3,
        };
        match self {
            Expression::Neutral => {}
            Expression::Happiness => {
                w.set_pair(ZygomaticMajorL, &[1.0, 0.5, 0.0]);
                w.set_pair(FrontalisInnerL, &[0.2, 0.1, 0.0]);
                w.set_pair(FrontalisMajorL, &[0.3, 0.1, 0.0]);
                w.set_pair(FrontalisOuterL, &[0.3, 0.1, 0.0]);
            }
            Expression::Sadness => {
                w.set_pair(FrontalisInnerL, &[0.8, 0.3, 0.0]);
                w.set_pair(SecondaryFrontalisL, &[0.4, 0.1, 0.0]);
                w.set_pair(FrontalisMajorL, &[0.3, 0.1, 0.0]);
                w.set_pair(LateralCorrigatorL, &[0.6, 0.18, 0.0]);
                w.set_pair(AngularDepressorL, &[0.8, 0.16, 0.0]);
            }
            Expression::Surprise => {
                w.set_pair(FrontalisInnerL, &[0.8, 0.3, 0.0]);
                w.set_pair(SecondaryFrontalisL, &[0.4, 0.1, 0.0]);
                w.set_pair(FrontalisMajorL, &[0.6, 0.2, 0.0]);
                w.set_pair(FrontalisOuterL, &[0.8, 0.3, 0.0]);
                w.set_pair(OrbicularisOris, &[0.0, 0.0, 0.4, 0.0, 0.0]);
                jaw = 0.64;
            }
            Expression::Fear => {
                w.set_pair(FrontalisInnerL, &[0.8, 0.3, 0.0]);
                w.set_pair(SecondaryFrontalisL, &[0.4, 0.1, 0.0]);
                w.set_pair(FrontalisMajorL, &[0.48, 0.16, 0.0]);
                w.set_pair(FrontalisOuterL, &[0.48, 0.18, 0.0]);
                w.set_pair(LateralCorrigatorL, &[0.6, 0.18, 0.0]);
                w.set_pair(ZygomaticMajorL, &[0.4, 0.0, 0.0]);
                w.set_pair(AngularDepressorL, &[0.4, 0.0, 0.0]);
                w.set_pair(OrbicularisOris, &[0.0, 0.0, 0.3, 0.0, 0.0]);
                jaw = 0.48;
            }
            Expression::Anger => {
                w.set_pair(LateralCorrigatorL, &[1.0, 0.3, 0.0]);
                w.set_pair(OrbicularisOris, &[0.6, 0.0, 0.6, 0.0, 0.6]);
            }
            Expression::Disgust => {
                w.set_pair(InnerLabiNasiL, &[1.0, 0.3, 0.0]);
                w.set_pair(LabiNasiL, &[0.24, 0.08, 0.0]);
                w.set_pair(LevatorLabiiL, &[0.32, 0.08, 0.04, 0.0, 0.0]);
                w.set_pair(AngularDepressorL, &[0.6, 0.12, 0.0]);
                w.set_pair(OrbicularisOris, &[0.0, 0.0, 0.36, 0.0, 0.0]);
            }
        }
        ExpressionTable {
            weights: w,
            jaw,
            lids,
            lower_lids: 0.0,
            cheeks: 0.0,
        }
    }

    /// The table the face shows at full intensity: §5.3 with the departures issue 12 needed so
    /// that a stranger names each one on the human cast (every change is measured by
    /// `crates/studio/tests/expression_aus.rs`):
    /// * happiness: lids 0.25 and lower lids 0.5, the lower lid pushed up with the cheek; the
    ///   Zygomatic Major at [0.79, 0.46] instead of Table 1's [1.0, 0.5], and AU6 carried by
    ///   the cheek raise (`cheeks` 1, orbicularis oculi's orbital part) rather than by the
    ///   ZM's fat point: lifting the whole zone about the zygion folded the cheek into a V
    ///   from under the eyes to the nose's base;
    /// * sadness: AU4 at D (LC 0.8) instead of C, so the inner brows visibly draw together;
    /// * surprise: jaw 1.5 (24°, of the heads with a mouth inside) and OO P₂ 0.8 for AU26/27:
    ///   at 1.2 the lips parted 88–99 % as far as the faceunits' jawOpen (OO P₂ alone, even at
    ///   1.4, adds only 4 %);
    /// * fear: AU20 as ZM 0.3 + AD 0.7, not equal pulls, which left the corners raised (fear
    ///   read as a smile); AU4 at E (LC 1.0), since at C the brows drew together only 60–70 %
    ///   as far as the faceunits' browDown (AU1 kept four times their raise on the humans),
    ///   with AU1's inner frontalis at 1.0 so that the generated heads, whose corrugator
    ///   lowers more, still raise the inner brow; AU26 as jaw 1.0 and OO P₂ 0.45; lids −0.4
    ///   (AU5);
    /// * anger: AU4 at 1.25 (LC), and AU23/24 as the ring narrowed and the lower lip pressed up
    ///   (OO [0.5, −0.6, −0.6, −0.6, 0.5], Mentalis ω₄ 1.25): the spec's OO [0.6, 0, 0.6, 0,
    ///   0.6] moved neither lip's edge; lids −0.25 (AU5) and lower lids 1 (AU7);
    /// * disgust: 9(C)+10(A)+15(E)+17(E)+4(C): the spec's AU16 (OO P₂) opened the mouth into an
    ///   "O" and AU9 at E lifted the upper lip's middle into an arch; the prototype asks
    ///   for AU15 + AU17 (corners down, chin raised), and Waters' macros lower the brows.
    pub fn table(self) -> ExpressionTable {
        let mut t = self.spec_table();
        let w = &mut t.weights;
        match self {
            Expression::Neutral => {}
            Expression::Happiness => {
                t.lids = 0.25;
                t.lower_lids = 0.5;
                // Chosen against the faceunits' smile field (BENCHMARKS, "The smile's V,
                // mended"): a stronger fat point lifts the mid-cheek twice as far as theirs and
                // folds it; this pair keeps AU12 above theirs on every human with the cheek's
                // edges bending no more than theirs do. AU6 is the cheek raise's.
                w.set_pair(ZygomaticMajorL, &[0.79, 0.46, 0.0]);
                t.cheeks = 1.0;
            }
            Expression::Sadness => w.set_pair(LateralCorrigatorL, &[0.8, 0.24, 0.0]),
            Expression::Surprise => {
                w.set_pair(OrbicularisOris, &[0.0, 0.0, 0.8, 0.0, 0.0]);
                t.jaw = 1.5;
            }
            Expression::Fear => {
                // AU20 as the spec's ZM + AD pair, but not equal: equal pulls left the corners
                // raised on some heads and fear read as a smile (issue 12).
                w.set_pair(ZygomaticMajorL, &[0.3, 0.0, 0.0]);
                w.set_pair(AngularDepressorL, &[0.7, 0.0, 0.0]);
                w.set_pair(LateralCorrigatorL, &[1.0, 0.3, 0.0]);
                w.set_pair(FrontalisInnerL, &[1.0, 0.35, 0.0]);
                w.set_pair(OrbicularisOris, &[0.0, 0.0, 0.45, 0.0, 0.0]);
                t.jaw = 1.0;
                t.lids = -0.4;
                t.lower_lids = 0.3;
            }
            Expression::Anger => {
                w.set_pair(LateralCorrigatorL, &[1.25, 0.35, 0.0]);
                w.set_pair(OrbicularisOris, &[0.5, -0.6, -0.6, -0.6, 0.5]);
                w.set_pair(Mentalis, &[0.0, 0.0, 0.0, 0.0, 1.25]);
                t.lids = -0.25;
                t.lower_lids = 1.0;
            }
            Expression::Disgust => {
                w.set_pair(InnerLabiNasiL, &[0.5, 0.15, 0.0]);
                w.set_pair(LabiNasiL, &[0.16, 0.05, 0.0]);
                w.set_pair(LevatorLabiiL, &[0.12, 0.04, 0.02, 0.0, 0.0]);
                w.set_pair(AngularDepressorL, &[0.7, 0.14, 0.0]);
                w.set_pair(LateralCorrigatorL, &[0.5, 0.15, 0.0]);
                w.set_pair(Mentalis, &[0.0, 0.25, 0.25, 0.25, 1.25]);
                w.set_pair(OrbicularisOris, &[0.0; 5]);
                t.lower_lids = 0.5;
            }
        }
        t
    }
}

impl fmt::Display for Expression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown expression name, or a bad intensity.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExpressionParseError {
    /// The name is not one of the seven.
    #[error("unknown expression `{0}`; valid names: neutral, happiness, sadness, surprise, fear, anger, disgust")]
    UnknownName(String),
    /// The intensity is not a number in 0..=1.
    #[error("intensity `{0}` must be a number between 0 and 1")]
    BadIntensity(String),
}

impl FromStr for Expression {
    type Err = ExpressionParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase();
        Expression::ALL
            .into_iter()
            .find(|e| e.name() == lower)
            .ok_or_else(|| ExpressionParseError::UnknownName(s.to_string()))
    }
}

/// `NAME[:INTENSITY]`, intensity in 0..=1 (default 1), as the CLI takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpressionSpec {
    /// Which expression.
    pub expression: Expression,
    /// How strongly, 0..=1.
    pub intensity: f64,
}

impl FromStr for ExpressionSpec {
    type Err = ExpressionParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (name, intensity) = match s.split_once(':') {
            Some((n, i)) => {
                let v: f64 = i
                    .trim()
                    .parse()
                    .map_err(|_| ExpressionParseError::BadIntensity(i.to_string()))?;
                if !(0.0..=1.0).contains(&v) {
                    return Err(ExpressionParseError::BadIntensity(i.to_string()));
                }
                (n, v)
            }
            None => (s, 1.0),
        };
        Ok(ExpressionSpec {
            expression: name.parse()?,
            intensity,
        })
    }
}

/// An expression's increments plus the optional jaw DOF (kept outside the 22, §4.3). The
/// default is the neutral face.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExpressionTable {
    /// Δω for all 22 muscles.
    pub weights: MuscleWeights,
    /// Jaw opening 0..1 (not used in recognition).
    pub jaw: f64,
    /// Eyelid aperture DOF (outside the 22, like the jaw): negative widens the eyes (AU5, upper
    /// lid raiser), positive narrows them (AU6/AU7 cheek raise and lid tightening). The spec
    /// leaves AU5 and AU7 unmodelled; without them surprise, fear and anger were hard to tell
    /// apart on the sheets. Not used in recognition.
    pub lids: f64,
    /// Lower-lid raise (AU7 lid tightener, 0..1; 1 lifts it as far as a blink does), added to
    /// what `lids` does to the lower lid. Anger's upper lids open (AU5) while the lower ones
    /// tense (AU7), which one aperture channel cannot show. Not used in recognition.
    pub lower_lids: f64,
    /// Cheek raise (AU6 as orbicularis oculi's orbital part, 0..1; see `place::orbital_setup`).
    /// Not used in recognition.
    pub cheeks: f64,
}

/// FACS action units that the basis models (§5.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum ActionUnit {
    Au1,
    Au2,
    Au4,
    Au6,
    Au9,
    Au10,
    Au12,
    Au15,
    Au16,
    Au17,
    Au20,
    Au23,
    Au26,
}

impl ActionUnit {
    /// Every modelled AU.
    pub const ALL: [ActionUnit; 13] = [
        ActionUnit::Au1,
        ActionUnit::Au2,
        ActionUnit::Au4,
        ActionUnit::Au6,
        ActionUnit::Au9,
        ActionUnit::Au10,
        ActionUnit::Au12,
        ActionUnit::Au15,
        ActionUnit::Au16,
        ActionUnit::Au17,
        ActionUnit::Au20,
        ActionUnit::Au23,
        ActionUnit::Au26,
    ];
}

/// An AU at full intensity as increments (§5.2). AU24 = AU23; AU5/AU7 are not modelled.
pub fn action_unit(au: ActionUnit) -> ExpressionTable {
    let mut w = MuscleWeights::ZERO;
    let mut jaw = 0.0;
    match au {
        ActionUnit::Au1 => {
            w.set_pair(FrontalisInnerL, &[0.8, 0.3, 0.0]);
            w.set_pair(SecondaryFrontalisL, &[0.4, 0.1, 0.0]);
            w.set_pair(FrontalisMajorL, &[0.3, 0.1, 0.0]);
        }
        ActionUnit::Au2 => {
            w.set_pair(FrontalisOuterL, &[0.8, 0.3, 0.0]);
            w.set_pair(FrontalisMajorL, &[0.3, 0.1, 0.0]);
        }
        ActionUnit::Au4 => w.set_pair(LateralCorrigatorL, &[1.0, 0.3, 0.0]),
        ActionUnit::Au6 => w.set_pair(ZygomaticMajorL, &[0.0, 0.5, 0.0]),
        ActionUnit::Au9 => w.set_pair(InnerLabiNasiL, &[1.0, 0.3, 0.0]),
        ActionUnit::Au10 => {
            w.set_pair(LabiNasiL, &[0.6, 0.2, 0.0]);
            w.set_pair(LevatorLabiiL, &[0.8, 0.2, 0.1, 0.0, 0.0]);
        }
        ActionUnit::Au12 => w.set_pair(ZygomaticMajorL, &[1.0, 0.0, 0.0]),
        ActionUnit::Au15 => w.set_pair(AngularDepressorL, &[1.0, 0.2, 0.0]),
        ActionUnit::Au16 => w.set_pair(OrbicularisOris, &[0.0, 0.0, 0.6, 0.0, 0.0]),
        ActionUnit::Au17 => w.set_pair(Mentalis, &[0.0, 0.2, 0.2, 0.2, 0.8]),
        ActionUnit::Au20 => {
            w.set_pair(ZygomaticMajorL, &[0.5, 0.0, 0.0]);
            w.set_pair(AngularDepressorL, &[0.5, 0.0, 0.0]);
        }
        ActionUnit::Au23 => w.set_pair(OrbicularisOris, &[0.6, 0.0, 0.6, 0.0, 0.6]),
        ActionUnit::Au26 => {
            w.set_pair(OrbicularisOris, &[0.0, 0.0, 0.5, 0.0, 0.0]);
            jaw = 0.8;
        }
    }
    ExpressionTable {
        weights: w,
        jaw,
        lids: 0.0,
        lower_lids: 0.0,
        cheeks: 0.0,
    }
}

/// FACS intensity letters A–E → 0.2…1.0 (§5.2).
pub fn intensity_letter(c: char) -> Option<f64> {
    match c.to_ascii_uppercase() {
        'A' => Some(0.2),
        'B' => Some(0.4),
        'C' => Some(0.6),
        'D' => Some(0.8),
        'E' => Some(1.0),
        _ => None,
    }
}

/// A blend of several expressions: Σ intensityᵢ·tableᵢ (how tracks mix them).
pub fn blend(parts: &[(Expression, f64)]) -> ExpressionTable {
    let mut w = MuscleWeights::ZERO;
    let mut jaw = 0.0;
    let mut lids = 0.0;
    let mut lower_lids = 0.0;
    let mut cheeks = 0.0;
    for (e, k) in parts {
        let t = e.table();
        w.add_scaled(&t.weights, *k);
        jaw += t.jaw * k;
        lids += t.lids * k;
        lower_lids += t.lower_lids * k;
        cheeks += t.cheeks * k;
    }
    ExpressionTable {
        weights: w,
        jaw,
        lids,
        lower_lids,
        cheeks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_au_basis_reproduces_the_papers_smile_mouth() {
        let mut w = action_unit(ActionUnit::Au6).weights;
        w.add_scaled(&action_unit(ActionUnit::Au12).weights, 1.0);
        assert_eq!(w.get(ZygomaticMajorL), &[1.0, 0.5, 0.0]);
        assert_eq!(
            Expression::Happiness
                .spec_table()
                .weights
                .get(ZygomaticMajorR),
            &[1.0, 0.5, 0.0]
        );
        // The face shows a lighter fat point and pull, and carries AU6 as the cheek raise
        // instead (the fat point's swing folded the cheek, issue 12).
        let shown = Expression::Happiness.table();
        assert_eq!(shown.weights.get(ZygomaticMajorR), &[0.79, 0.46, 0.0]);
        assert_eq!(shown.cheeks, 1.0);
    }

    #[test]
    fn sadness_table_is_the_au_sum_at_the_stated_intensities() {
        // The spec's 1(E) + 4(C) + 15(D); the face's AU4 at D (issue 12).
        let mut w = action_unit(ActionUnit::Au1).weights;
        w.add_scaled(&action_unit(ActionUnit::Au4).weights, 0.6);
        w.add_scaled(&action_unit(ActionUnit::Au15).weights, 0.8);
        let t = Expression::Sadness.spec_table().weights;
        for m in MuscleId::ALL {
            for (a, b) in w.get(m).iter().zip(t.get(m)) {
                assert!((a - b).abs() < 1e-12, "{}", m.abbr());
            }
        }
        w.add_scaled(&action_unit(ActionUnit::Au4).weights, 0.2);
        let t = Expression::Sadness.table().weights;
        for m in MuscleId::ALL {
            for (a, b) in w.get(m).iter().zip(t.get(m)) {
                assert!((a - b).abs() < 1e-12, "{}", m.abbr());
            }
        }
    }

    #[test]
    fn names_parse_with_optional_intensity_and_unknown_names_list_the_valid_ones() {
        let s: ExpressionSpec = "surprise:0.5".parse().unwrap();
        assert_eq!(s.expression, Expression::Surprise);
        assert_eq!(s.intensity, 0.5);
        let err = "joy".parse::<ExpressionSpec>().unwrap_err().to_string();
        assert!(
            err.contains("happiness") && err.contains("disgust"),
            "{err}"
        );
        assert!("anger:1.5".parse::<ExpressionSpec>().is_err());
    }

    #[test]
    fn neutral_is_all_zero() {
        assert!(Expression::Neutral.table().weights.is_zero());
    }
}
