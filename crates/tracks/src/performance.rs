//! Sampling a message at any time (speech, lips, expression, life), and composing a sample
//! onto a head (spec §10).

use crate::{check_duration, ExpressionTrack, Life, LipTrack, Message, TrackError};
use facerig::lipmap::{lip_weights, target_delta, LipGains, MouthFrame};
use facerig::muscles::MuscleWeights;
use facerig::rig::FacePose;
use facerig::viseme::{Coarticulation, LipTarget, Viseme, VisemeSegment};

/// Everything sampled for one instant, before it meets a head.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Speech lips p̂ (neutral when silent).
    pub lips: LipTarget,
    /// Whether speech (or a lip track) is driving the mouth now.
    pub speaking: bool,
    /// Expression increments.
    pub expression: MuscleWeights,
    /// Expression jaw.
    pub jaw: f64,
    /// Eyelid closure.
    pub blink: f64,
    /// Lower-lid raise (AU7).
    pub lower_lid: f64,
    /// Cheek raise (AU6).
    pub cheeks: f64,
    /// Gaze (yaw, pitch) radians.
    pub gaze: [f64; 2],
    /// Head (yaw, pitch, roll) radians.
    pub head: [f64; 3],
}

impl Drive {
    /// A still mouth: lips held at `lips` (speaking or not), face otherwise at rest.
    pub fn holding(lips: LipTarget, speaking: bool) -> Drive {
        Drive {
            lips,
            speaking,
            expression: MuscleWeights::ZERO,
            jaw: 0.0,
            blink: 0.0,
            lower_lid: 0.0,
            cheeks: 0.0,
            gaze: [0.0; 2],
            head: [0.0; 3],
        }
    }
}

/// A message ready to sample.
#[derive(Debug, Clone)]
pub struct Performance {
    segs: Vec<VisemeSegment>,
    lips: Option<LipTrack>,
    expression: Option<ExpressionTrack>,
    co: Coarticulation,
    life: Life,
    pub(crate) blinks: Vec<f64>,
    gazes: Vec<(f64, [f64; 2])>,
    phase: [f64; 6],
    /// Seconds.
    pub duration: f64,
}

/// SplitMix64: small, seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

const BLINK_CLOSE: f64 = 0.06;
const BLINK_HOLD: f64 = 0.04;
const BLINK_OPEN: f64 = 0.12;

impl Performance {
    /// Prepare a message; `expression` (from the command line) replaces the message's own track.
    pub fn new(msg: &Message, expression: Option<ExpressionTrack>) -> Result<Self, TrackError> {
        let segs = match &msg.phonemes {
            Some(p) => p.visemes()?,
            None => Vec::new(),
        };
        let expression = expression.or_else(|| msg.expression.clone());
        if let Some(e) = &expression {
            e.check()?;
        }
        let duration = msg.duration.max(segs.last().map_or(0.0, |s| s.end)).max(
            msg.lips
                .as_ref()
                .map_or(0.0, |l| l.frames.len() as f64 / l.fps.max(1e-9)),
        );
        check_duration(duration)?;
        let mut rng = Rng(msg.life.seed);
        let mut blinks = Vec::new();
        let mut t = rng.range(0.6, 2.0);
        while t < duration + 6.0 {
            blinks.push(t);
            t += rng.range(2.0, 6.0);
        }
        let mut gazes = vec![(0.0, [0.0, 0.0])];
        let mut t = rng.range(1.0, 2.5);
        while t < duration + 4.0 {
            gazes.push((t, [rng.range(-0.12, 0.12), rng.range(-0.05, 0.06)]));
            t += rng.range(1.0, 3.5);
        }
        let phase = [0; 6].map(|_| rng.range(0.0, std::f64::consts::TAU));
        Ok(Self {
            segs,
            lips: msg.lips.clone(),
            expression,
            co: Coarticulation::default(),
            life: msg.life,
            blinks,
            gazes,
            phase,
            duration,
        })
    }

    /// Number of frames at `fps` (at least one).
    pub fn frames(&self, fps: f64) -> usize {
        ((self.duration * fps).round() as usize).max(1)
    }

    /// How far a blink has the lids closed at `t` (0 open, 1 shut), before any expression's.
    fn blinking(&self, t: f64) -> f64 {
        if !self.life.blinks {
            return 0.0;
        }
        self.blinks
            .iter()
            .map(|&b| {
                let d = t - b;
                if !(0.0..=BLINK_CLOSE + BLINK_HOLD + BLINK_OPEN).contains(&d) {
                    0.0
                } else if d < BLINK_CLOSE {
                    d / BLINK_CLOSE
                } else if d < BLINK_CLOSE + BLINK_HOLD {
                    1.0
                } else {
                    1.0 - (d - BLINK_CLOSE - BLINK_HOLD) / BLINK_OPEN
                }
            })
            .fold(0.0, f64::max)
    }

    /// The time nearest `t` (within the greeting) at which no blink is under way: a still
    /// taken from the greeting (its poster, a character's thumbnail) must not catch the eyes
    /// shut. Kenji's thumbnail did: his first blink fell on the poster's moment.
    pub fn eyes_open_near(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration);
        // Blinks are at least 2 s apart, so one blink's length away either way is enough.
        let step = 0.02;
        let steps = ((BLINK_CLOSE + BLINK_HOLD + BLINK_OPEN) / step).ceil() as usize + 1;
        for k in 0..=steps {
            for c in [t + k as f64 * step, t - k as f64 * step] {
                if (0.0..=self.duration).contains(&c) && self.blinking(c) == 0.0 {
                    return c;
                }
            }
        }
        t
    }

    /// Sample everything at time `t` (seconds).
    pub fn at(&self, t: f64) -> Drive {
        let (lips, speaking) = match &self.lips {
            Some(l) if !l.frames.is_empty() => {
                let i = ((t * l.fps).floor().max(0.0) as usize).min(l.frames.len() - 1);
                (LipTarget(l.frames[i]), true)
            }
            _ => {
                let talking = self
                    .segs
                    .iter()
                    .any(|s| s.viseme != Viseme::Sil && t >= s.start - 0.15 && t <= s.end + 0.15);
                if talking {
                    (self.co.lip_target(&self.segs, t), true)
                } else {
                    (LipTarget::NEUTRAL, false)
                }
            }
        };
        let held = self
            .expression
            .as_ref()
            .map(|e| e.at(t))
            .unwrap_or_default();
        let blink = self.blinking(t);
        let gaze = if self.life.gaze {
            let i = self.gazes.iter().rposition(|g| g.0 <= t).unwrap_or(0);
            let cur = self.gazes[i];
            let prev = if i > 0 { self.gazes[i - 1].1 } else { cur.1 };
            // A saccade takes ~80 ms.
            let u = ((t - cur.0) / 0.08).clamp(0.0, 1.0);
            [
                prev[0] + (cur.1[0] - prev[0]) * u,
                prev[1] + (cur.1[1] - prev[1]) * u,
            ]
        } else {
            [0.0, 0.0]
        };
        let a = self.life.head;
        let p = &self.phase;
        let tau = std::f64::consts::TAU;
        let head = [
            a * (0.045 * (tau * 0.13 * t + p[0]).sin() + 0.025 * (tau * 0.31 * t + p[1]).sin()),
            a * (0.025 * (tau * 0.17 * t + p[2]).sin() + 0.012 * (tau * 0.43 * t + p[3]).sin()),
            a * (0.015 * (tau * 0.11 * t + p[4]).sin() + 0.008 * (tau * 0.37 * t + p[5]).sin()),
        ];
        // Blinks close the lids from wherever the expression holds them.
        let blink = blink + (1.0 - blink) * held.lids;
        Drive {
            lips,
            speaking,
            expression: held.weights,
            jaw: held.jaw,
            blink,
            lower_lid: held.lower_lids,
            cheeks: held.cheeks,
            gaze,
            head,
        }
    }
}

/// The face pose for a sample on a head (spec §10 d): lip weights by Eq. 16, expression weights
/// elsewhere; where both drive a control point, the lip value wins. The jaw takes the larger.
pub fn compose(d: &Drive, mouth: &MouthFrame, gains: &LipGains) -> FacePose {
    let mut w = d.expression;
    let mut jaw = d.jaw;
    let closing = if d.speaking {
        ((0.95 - d.lips.0[1]) / 0.15).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let tuck = closing * ((d.lips.0[2] - 1.0) / 0.08).clamp(0.0, 1.0);
    if d.speaking {
        let mut delta = target_delta(&d.lips, mouth);
        // The tuck raises the lower lip to the teeth itself: the Mentalis would lift it over
        // them (h₁ < 1 is its row).
        if delta[1] < 0.0 {
            delta[1] *= 1.0 - tuck;
        }
        let (lw, lj) = lip_weights(&delta, gains);
        for (row, lrow) in w.0.iter_mut().zip(lw.0.iter()) {
            for (x, &l) in row.iter_mut().zip(lrow.iter()) {
                if l.abs() > 1e-9 {
                    *x = l;
                }
            }
        }
        jaw = jaw.max(lj);
    }
    FacePose {
        muscles: w,
        jaw: jaw.clamp(0.0, 1.0),
        blink: d.blink,
        lower_lid: d.lower_lid,
        cheeks: d.cheeks,
        // The lip seal and the tuck, outside the 22, read off p̂ like the jaw (§9.2 table): p,
        // b, m, f and v (h₁ ≤ 0.8) close the lips' resting gap, and of them f and v, whose
        // upper lip rises (h₂ > 1; p, b and m press it, 0.9), take the lower lip to the upper
        // teeth instead. No other viseme reaches either.
        seal: closing * (1.0 - tuck),
        tuck,
        gaze: d.gaze,
    }
}
