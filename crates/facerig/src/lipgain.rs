//! §8.6 calibration on a placed rig: each routed muscle group at +0.5, the lip model fitted to
//! the deformed lip loop, gain S = 0.5/Δp̂. Separate from `lipmap` (the routing, which knows
//! nothing of rigs) so that the modules form no cycle: place → lipgain → rig → lipmap.

use crate::lipmap::{lip_delta, lip_weights, target_delta, LipGains, NARROW};
use crate::lips::{fit_points, LipShape};
use crate::muscles::MuscleId::*;
use crate::muscles::MuscleWeights;
use crate::rig::{FacePose, Rig};
use crate::viseme::Viseme;
use glam::Vec3;

/// Fit the lip model to the loop vertices of `positions` (frontal projection, §8.6).
pub fn measure(rig: &Rig, positions: &[Vec3]) -> LipShape {
    let m = &rig.mouth;
    let pts = |l: &[(f64, u32)]| -> Vec<(f64, (f64, f64))> {
        l.iter()
            .map(|&(f, i)| {
                let (x, y, _) = m.to_frame(positions[i as usize].as_dvec3());
                (f, (x, y))
            })
            .collect()
    };
    let (u, l) = (&rig.lip_loop.0, &rig.lip_loop.1);
    fit_points(&pts(u), &pts(l), &m.rest_shape(), (0.0, 0.0)).0
}

/// The largest gain a calibration gives (a weight 40 times the parameter's change).
const MAX_GAIN: f64 = 40.0;

/// §8.6 calibration: each routed group at +0.5, measure Δp̂, S = 0.5/Δp̂.
pub fn calibrate(rig: &Rig) -> LipGains {
    let mut gains = LipGains {
        ring_share: if rig.jaw_limit < 1.0 { 0.4 } else { 0.0 },
        ..LipGains::default()
    };
    if rig.lip_loop.0.len() < 5 || rig.lip_loop.1.len() < 5 {
        gains.uncalibrated.push("all (no lip loop)".into());
        return gains;
    }
    let rest = measure(rig, rig.rest());
    let pose = |set: fn(&mut MuscleWeights)| {
        let mut w = MuscleWeights::ZERO;
        set(&mut w);
        FacePose {
            muscles: w,
            ..Default::default()
        }
    };
    type Slot = fn(&mut LipGains) -> &mut f64;
    type Row = (&'static str, Slot, usize, f64);
    // Each calibration pose is deformed and fitted once. Row: (name, gain, Δp̂ index, expected
    // sign).
    let mut groups: Vec<(FacePose, Vec<Row>)> = vec![
        (
            pose(|w| {
                for m in [
                    ZygomaticMajorL,
                    ZygomaticMajorR,
                    AngularDepressorL,
                    AngularDepressorR,
                ] {
                    w.get_mut(m)[0] = 0.5;
                }
            }),
            vec![("w", |g| &mut g.w, 0, 1.0)],
        ),
        (
            pose(|w| {
                for (o, n) in w.get_mut(OrbicularisOris).iter_mut().zip(NARROW) {
                    *o = 0.5 * n;
                }
            }),
            vec![("w_narrow", |g| &mut g.w_narrow, 0, -1.0)],
        ),
        (
            pose(|w| {
                w.get_mut(LevatorLabiiL)[0] = 0.5;
                w.get_mut(LevatorLabiiR)[0] = 0.5;
            }),
            vec![("h2", |g| &mut g.h2, 2, 1.0)],
        ),
        (
            pose(|w| {
                let o = w.get_mut(OrbicularisOris);
                o[1] = 0.5;
                o[3] = 0.5;
            }),
            vec![("x", |g| &mut g.x, 3, 1.0)],
        ),
        (
            FacePose {
                jaw: 0.5,
                ..Default::default()
            },
            vec![("h1_jaw", |g| &mut g.h1_jaw, 1, 1.0)],
        ),
        (
            pose(|w| w.get_mut(Mentalis)[4] = 0.5),
            vec![("h1_mentalis", |g| &mut g.h1_mentalis, 1, -1.0)],
        ),
        (
            pose(|w| {
                for v in &mut w.get_mut(Mentalis)[1..=3] {
                    *v = 0.5;
                }
            }),
            vec![("delta", |g| &mut g.delta, 4, 1.0)],
        ),
    ];
    // The ring's share of an opening is calibrated only where it has one (a sealed scan).
    if gains.ring_share > 0.0 {
        groups.push((
            pose(|w| w.get_mut(OrbicularisOris)[2] = 0.5),
            vec![("h1_ring", |g| &mut g.h1_ring, 1, 1.0)],
        ));
    }
    let (mut disp, mut pos) = (Vec::new(), Vec::new());
    for (p, rows) in groups {
        rig.deform(&p, &mut disp, &mut pos);
        let delta = lip_delta(&measure(rig, &pos), &rest);
        for (name, slot, k, sign) in rows {
            let d = delta[k] * sign;
            // A group that moves its parameter by less than 0.5/MAX_GAIN at +0.5 does not make
            // it on this head; its gain stays the default. Clamped to MAX_GAIN instead, Lin's
            // OO.ω₁ = ω₃ (x, moved 0.004) was driven to its limit in every rounding and
            // narrowed her mouth to 0.68 at CH for 0.85 asked.
            if d > 0.5 / MAX_GAIN {
                *slot(&mut gains) = (0.5 / d).max(0.1);
            } else {
                gains.uncalibrated.push(name.to_string());
            }
        }
    }
    bring_back_the_deepest_rounding(rig, &rest, &mut gains);
    gains
}

/// §8.6 calibrates the narrowing at +0.5, but "ou" (0.70 of the width) drives it three to
/// seven times as hard, where a head's response is no longer linear. Where "ou" then narrows
/// the mouth by more than asked (Lin: 0.63 for 0.70), the narrowing's gain is lowered until it
/// does what is asked (bisection on the deformed, fitted mouth); a head that narrows less is
/// left as it is (a higher gain would only saturate its ring). Not in the spec.
fn bring_back_the_deepest_rounding(rig: &Rig, rest: &LipShape, gains: &mut LipGains) {
    if gains.uncalibrated.iter().any(|n| n == "w_narrow") || rest.w <= 0.0 {
        return;
    }
    let target = Viseme::Ou.target();
    let asked = target.0[0];
    let delta = target_delta(&target, &rig.mouth);
    let (mut disp, mut pos) = (Vec::new(), Vec::new());
    // "ou" held as `tracks::compose` poses a held viseme (that crate stands above this one;
    // "ou" opens the lips, so neither the seal nor the tuck takes part).
    let mut width = |g: &LipGains| {
        let (muscles, jaw) = lip_weights(&delta, g);
        let pose = FacePose {
            muscles,
            jaw: jaw.clamp(0.0, 1.0),
            ..Default::default()
        };
        rig.deform(&pose, &mut disp, &mut pos);
        measure(rig, &pos).w / rest.w
    };
    if width(gains) >= asked - 0.02 {
        return;
    }
    let full = gains.w_narrow;
    let (mut lo, mut hi) = (0.2, 1.0);
    for _ in 0..8 {
        let mid = 0.5 * (lo + hi);
        gains.w_narrow = full * mid;
        if width(gains) < asked {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    gains.w_narrow = full * lo;
}
