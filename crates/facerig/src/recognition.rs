//! Expression recognition from tracked weights (paper Eqs. 12–13, spec §6.2).

use crate::expression::Expression;
use crate::muscles::{MuscleId, MuscleWeights};

/// Largest main-contraction entry in the tables (§6.2).
pub const W_MAX: f64 = 1.0;
/// Softmax temperature (§6.2).
pub const TAU: f64 = 0.02;

/// Score of one class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassScore {
    /// The expression.
    pub expression: Expression,
    /// d(e): mean mismatch in [0, 1] (Eq. 12 as written).
    pub mismatch: f64,
    /// s(e) = 1 − d(e), the match percentage the paper meant.
    pub similarity: f64,
    /// P(e): softmax probability over the seven classes.
    pub probability: f64,
}

/// Result: all seven classes and the label.
#[derive(Debug, Clone, PartialEq)]
pub struct Recognition {
    /// Scores in [`Expression::ALL`] order.
    pub scores: Vec<ClassScore>,
    /// argmax P.
    pub label: Expression,
}

/// d(e) for one table against tracked increments (§6.2): `is_tracked(k, i)` says whether
/// control point i of muscle k was tracked; each muscle with a tracked point counts once,
/// its M_k averaged over its n_k tracked points.
pub fn mismatch(
    table: &MuscleWeights,
    tracked: &MuscleWeights,
    is_tracked: impl Fn(MuscleId, usize) -> bool,
) -> f64 {
    let mut sum_m = 0.0;
    let mut n = 0usize;
    for m in MuscleId::ALL {
        let (c, t) = (table.get(m), tracked.get(m));
        let (mut sum, mut n_k) = (0.0, 0usize);
        for i in (0..c.len()).filter(|&i| is_tracked(m, i)) {
            // Eq. 13, normalised by W_max and capped at 100 %.
            sum += ((c[i] - t[i]).abs() / W_MAX).min(1.0);
            n_k += 1;
        }
        if n_k == 0 {
            continue;
        }
        sum_m += 100.0 * sum / n_k as f64;
        n += 1;
    }
    if n == 0 {
        return 1.0;
    }
    sum_m / (100.0 * n as f64)
}

/// Classify tracked increments over neutral + the six (§6.2), all muscles tracked, against the
/// tables the face shows ([`Expression::table`]).
pub fn recognise(tracked: &MuscleWeights) -> Recognition {
    recognise_against(tracked, |e| e.table().weights)
}

/// [`recognise`] against other class tables (the spec's own, [`Expression::spec_table`], for
/// its test vector TV6).
pub fn recognise_against(
    tracked: &MuscleWeights,
    table: impl Fn(Expression) -> MuscleWeights,
) -> Recognition {
    let d: Vec<f64> = Expression::ALL
        .iter()
        .map(|e| mismatch(&table(*e), tracked, |_, _| true))
        .collect();
    classify(d)
}

/// The seven classes' scores from their mismatches d(e) in [`Expression::ALL`] order (§6.2).
fn classify(d: Vec<f64>) -> Recognition {
    let dmin = d.iter().copied().fold(f64::INFINITY, f64::min);
    let ex: Vec<f64> = d.iter().map(|x| (-(x - dmin) / TAU).exp()).collect();
    let z: f64 = ex.iter().sum();
    let scores: Vec<ClassScore> = Expression::ALL
        .iter()
        .zip(d.iter().zip(ex.iter()))
        .map(|(e, (d, x))| ClassScore {
            expression: *e,
            mismatch: *d,
            similarity: 1.0 - d,
            probability: x / z,
        })
        .collect();
    let label = scores
        .iter()
        .max_by(|a, b| a.probability.total_cmp(&b.probability))
        .map(|s| s.expression)
        .unwrap_or(Expression::Neutral);
    Recognition { scores, label }
}

/// [`recognise`] for a performance seen through markers: only the control points in
/// `observed` count. The tables' other entries (the eyelids, control points no marker stands
/// for) are not compared: a face tracked by 43 markers would otherwise mismatch every table
/// there and fall to neutral.
pub fn recognise_observed(tracked: &MuscleWeights, observed: &[(MuscleId, usize)]) -> Recognition {
    let seen = |m: MuscleId, i: usize| observed.contains(&(m, i));
    classify(
        Expression::ALL
            .iter()
            .map(|e| mismatch(&e.table().weights, tracked, seen))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tv6_recognition_of_a_slightly_weaker_smile() {
        let mut tracked = Expression::Happiness.spec_table().weights;
        tracked.get_mut(MuscleId::ZygomaticMajorL)[0] = 0.8;
        tracked.get_mut(MuscleId::ZygomaticMajorR)[0] = 0.8;
        let r = recognise_against(&tracked, |e| e.spec_table().weights);
        let expected = [
            (Expression::Neutral, 0.07273, 0.0341),
            (Expression::Happiness, 0.00606, 0.9552),
            (Expression::Sadness, 0.14364, 0.0010),
            (Expression::Surprise, 0.11576, 0.0040),
            (Expression::Fear, 0.12030, 0.0032),
            (Expression::Anger, 0.12848, 0.0021),
            (Expression::Disgust, 0.15491, 0.0006),
        ];
        for (score, (e, d, p)) in r.scores.iter().zip(expected) {
            assert_eq!(score.expression, e);
            assert!(
                (score.mismatch - d).abs() < 1e-5,
                "{e}: d {} vs {d}",
                score.mismatch
            );
            assert!(
                (score.probability - p).abs() < 1e-4,
                "{e}: P {} vs {p}",
                score.probability
            );
        }
        assert_eq!(r.label, Expression::Happiness);
    }

    #[test]
    fn a_face_seen_through_markers_is_judged_on_what_they_see() {
        // The brows and the mouth corners only, as markers might see them.
        let observed = [
            (MuscleId::FrontalisInnerL, 0),
            (MuscleId::FrontalisInnerR, 0),
            (MuscleId::ZygomaticMajorL, 0),
            (MuscleId::ZygomaticMajorR, 0),
            (MuscleId::AngularDepressorL, 0),
            (MuscleId::AngularDepressorR, 0),
        ];
        for e in Expression::ALL {
            let full = e.table().weights;
            let mut seen = MuscleWeights::ZERO;
            for &(m, i) in &observed {
                seen.get_mut(m)[i] = full.get(m)[i];
            }
            let r = recognise_observed(&seen, &observed);
            // Tables that agree on every observed point cannot be told apart; the truth
            // scores at least as well as any other.
            let own = r.scores.iter().find(|s| s.expression == e).unwrap();
            assert!(own.mismatch.abs() < 1e-12, "{e}: d {}", own.mismatch);
            assert!(r.scores.iter().all(|s| s.mismatch >= own.mismatch));
        }
        // An unobserved control point does not count, however far off it is.
        let mut smile = MuscleWeights::ZERO;
        for &(m, i) in &observed {
            smile.get_mut(m)[i] = Expression::Happiness.table().weights.get(m)[i];
        }
        smile.get_mut(MuscleId::FrontalisInnerL)[1] = 1.0;
        let r = recognise_observed(&smile, &observed);
        assert_eq!(r.label, Expression::Happiness);
    }

    #[test]
    fn every_table_is_recognised_as_itself() {
        for e in Expression::ALL {
            assert_eq!(recognise(&e.table().weights).label, e);
            assert_eq!(
                recognise_against(&e.spec_table().weights, |x| x.spec_table().weights).label,
                e
            );
        }
    }
}
