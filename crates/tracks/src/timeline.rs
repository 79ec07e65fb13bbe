//! Lip tracks (measured p̂ per frame) and expression tracks (keys or raw weights).

use crate::TrackError;
use facerig::expression::{blend, Expression, ExpressionTable};
use facerig::muscles::MuscleWeights;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Per-frame normalised lip parameters p̂ = (w/w₀, h₁/h₁₀, h₂/h₂₀, x_off/x_off₀, δ−δ₀) (§9.2),
/// the form video analysis produces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LipTrack {
    /// Frames per second of `frames`.
    pub fps: f64,
    /// One p̂ per frame.
    pub frames: Vec<[f64; 5]>,
}

/// How a key eases into the next one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ease {
    /// Straight line.
    Linear,
    /// Smoothstep (slow in, slow out).
    #[default]
    Smooth,
    /// Keep this key's value until the next.
    Hold,
}

/// An expression mix at a time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExpressionKey {
    /// Seconds.
    pub t: f64,
    /// Expression name → intensity (any mix of the six).
    pub mix: BTreeMap<String, f64>,
    /// Easing toward the next key.
    #[serde(default)]
    pub ease: Ease,
}

/// Expression over time: key-framed mixes, or raw per-frame muscle weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ExpressionTrack {
    /// Key-framed mixes.
    Keys {
        /// In time order.
        keys: Vec<ExpressionKey>,
    },
    /// Δω for the 22 muscles per frame.
    Muscles {
        /// Frames per second.
        fps: f64,
        /// One weight set per frame.
        frames: Vec<MuscleWeights>,
    },
}

impl ExpressionTrack {
    /// A constant expression that eases in over the first 0.4 s and holds.
    pub fn constant(e: Expression, intensity: f64) -> Self {
        let mut mix = BTreeMap::new();
        mix.insert(e.name().to_string(), intensity);
        ExpressionTrack::Keys {
            keys: vec![
                ExpressionKey {
                    t: 0.0,
                    mix: BTreeMap::new(),
                    ease: Ease::Smooth,
                },
                ExpressionKey {
                    t: 0.4,
                    mix,
                    ease: Ease::Hold,
                },
            ],
        }
    }

    pub(crate) fn check(&self) -> Result<(), TrackError> {
        if let ExpressionTrack::Keys { keys } = self {
            for k in keys {
                for name in k.mix.keys() {
                    name.parse::<Expression>()
                        .map_err(|_| TrackError::Expression(name.clone()))?;
                }
            }
            if keys.windows(2).any(|w| w[1].t < w[0].t) {
                return Err(TrackError::Timing("expression keys out of order".into()));
            }
        }
        Ok(())
    }

    /// Muscle increments, jaw and eyelids at time t.
    pub fn at(&self, t: f64) -> ExpressionTable {
        match self {
            ExpressionTrack::Muscles { fps, frames } => {
                let i = ((t * fps).floor().max(0.0) as usize).min(frames.len().saturating_sub(1));
                ExpressionTable {
                    weights: frames.get(i).copied().unwrap_or(MuscleWeights::ZERO),
                    ..Default::default()
                }
            }
            ExpressionTrack::Keys { keys } => {
                // The keys around t with their shares, mixed by `expression::blend`.
                let mut parts: Vec<(Expression, f64)> = Vec::new();
                let mut take = |k: &ExpressionKey, s: f64| {
                    parts.extend(k.mix.iter().filter_map(|(name, v)| {
                        name.parse::<Expression>().ok().map(|e| (e, s * v))
                    }));
                };
                if let Some(first) = keys.first().filter(|k| t <= k.t) {
                    take(first, 1.0);
                } else if let Some(i) = keys.iter().rposition(|k| k.t <= t) {
                    let a = &keys[i];
                    match keys.get(i + 1) {
                        None => take(a, 1.0),
                        Some(b) => {
                            let u = ((t - a.t) / (b.t - a.t).max(1e-9)).clamp(0.0, 1.0);
                            let s = match a.ease {
                                Ease::Linear => u,
                                Ease::Smooth => u * u * (3.0 - 2.0 * u),
                                Ease::Hold => 0.0,
                            };
                            take(a, 1.0 - s);
                            take(b, s);
                        }
                    }
                }
                blend(&parts)
            }
        }
    }
}
