//! Tracks and messages: what drives a greeting over time (documented in `docs/tracks.md`).
//!
//! A message is text + language + voice + a phoneme track (+ optional lip and expression
//! tracks). [`Performance`] samples all of it, plus "life" (blinks, head motion, gaze), at any
//! time; [`compose`] turns one sample into a [`FacePose`] for a given head (spec §10).

use crate::expression::{blend, Expression};
use crate::lipmap::{lip_weights, target_delta, LipGains, MouthFrame};
use crate::muscles::MuscleWeights;
use crate::rig::FacePose;
use crate::viseme::{split_segment, Coarticulation, LipTarget, Viseme, VisemeSegment};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Version of the message file format.
pub const FORMAT_VERSION: u32 = 1;
/// The `format` tag of a message file.
pub const FORMAT_TAG: &str = "facegreet-message";

/// A track is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TrackError {
    /// Unknown symbol set.
    #[error("unknown phoneme symbol set `{0}` (espeak:<lang>, arpabet, jyutping, viseme)")]
    SymbolSet(String),
    /// A symbol the set does not know.
    #[error("phoneme `{symbol}` is not in the `{set}` set")]
    Symbol {
        /// The set.
        set: String,
        /// The symbol.
        symbol: String,
    },
    /// Times out of order or negative.
    #[error("{0}")]
    Timing(String),
    /// Unknown expression name in a key.
    #[error("unknown expression `{0}` in an expression key")]
    Expression(String),
    /// Longer than [`MAX_DURATION`], or not a finite length; or a track with too many entries.
    #[error("{0}")]
    TooLarge(String),
    /// Wrong file format or version.
    #[error("not a facegreet message (format `{0}`, version {1}; expected `{FORMAT_TAG}` {FORMAT_VERSION})")]
    Format(String, u32),
}

/// One timed phoneme (seconds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Phoneme {
    /// Start.
    pub start: f64,
    /// End.
    pub end: f64,
    /// Symbol in the track's set.
    pub symbol: String,
}

/// Time-stamped phonemes in a named symbol set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhonemeTrack {
    /// `espeak:<lang>` (eSpeak NG mnemonics), `arpabet`, `jyutping` or `viseme`.
    pub symbols: String,
    /// In time order.
    pub phonemes: Vec<Phoneme>,
}

impl PhonemeTrack {
    /// Viseme segments for coarticulation (§9.2).
    pub fn visemes(&self) -> Result<Vec<VisemeSegment>, TrackError> {
        let mut out = Vec::new();
        let mut last = 0.0f64;
        for p in &self.phonemes {
            if !(p.start >= 0.0 && p.end >= p.start && p.start + 1e-9 >= last) {
                return Err(TrackError::Timing(format!(
                    "phoneme `{}` at {:.3}–{:.3} s is out of order",
                    p.symbol, p.start, p.end
                )));
            }
            last = p.start;
            let v: Vec<Viseme> = match self.symbols.as_str() {
                s if s.starts_with("espeak") => espeak_visemes(&p.symbol),
                "arpabet" => crate::viseme::arpabet(&p.symbol)
                    .map(|v| v.to_vec())
                    .ok_or_else(|| TrackError::Symbol {
                        set: self.symbols.clone(),
                        symbol: p.symbol.clone(),
                    })?,
                "jyutping" => crate::viseme::jyutping(&p.symbol),
                "viseme" => {
                    vec![
                        Viseme::from_name(&p.symbol).ok_or_else(|| TrackError::Symbol {
                            set: self.symbols.clone(),
                            symbol: p.symbol.clone(),
                        })?,
                    ]
                }
                other => return Err(TrackError::SymbolSet(other.into())),
            };
            out.extend(split_segment(p.start, p.end, &v));
        }
        Ok(out)
    }
}

/// eSpeak NG phoneme mnemonic → visemes, for every language. Stress (`'`, `,`), length (`:`)
/// and tone digits are dropped; known mnemonics (English, Spanish, French, German, Mandarin
/// pinyin, Cantonese finals) are looked up; anything else falls back to the generic rule: each
/// vowel letter gives its vowel viseme and a leading consonant its place of articulation.
pub fn espeak_visemes(name: &str) -> Vec<Viseme> {
    use Viseme::*;
    let marks: String = name
        .chars()
        .filter(|c| !matches!(c, '\'' | ',' | ':' | ';' | '^' | '!' | '#' | '-'))
        .collect();
    // Tone digits go, but `0` (the vowel of "lot") and `3` (of "bird") are phonemes.
    let core: String = if marks == "0" || marks == "3" {
        marks
    } else {
        marks
            .trim_end_matches(|c: char| c.is_ascii_digit())
            .to_string()
    };
    if core.is_empty() || core.starts_with('_') || core == "|" {
        return vec![Sil];
    }
    let table: &[(&str, &[Viseme])] = &[
        // Consonants.
        ("p", &[PP]),
        ("b", &[PP]),
        ("m", &[PP]),
        ("ph", &[PP]),
        ("f", &[FF]),
        ("v", &[FF]),
        ("pf", &[PP, FF]),
        ("T", &[TH]),
        ("D", &[TH]),
        ("t", &[DD]),
        ("d", &[DD]),
        ("th", &[DD]),
        ("t.", &[DD]),
        ("n", &[Nn]),
        ("l", &[Nn]),
        ("L", &[Nn]),
        ("l/", &[Nn]),
        ("n.", &[Nn]),
        ("k", &[Kk]),
        ("g", &[Kk]),
        ("N", &[Kk]),
        ("x", &[Kk]),
        ("kh", &[Kk]),
        ("h", &[Kk]),
        ("Q", &[Kk]),
        ("C", &[Ih]),
        ("G", &[Kk]),
        ("tS", &[CH]),
        ("dZ", &[CH]),
        ("S", &[CH]),
        ("Z", &[CH]),
        ("s.", &[CH]),
        ("z.", &[CH]),
        ("ts.", &[CH]),
        ("ts.h", &[CH]),
        ("tsh", &[SS]),
        ("s", &[SS]),
        ("z", &[SS]),
        ("ts", &[SS]),
        ("dz", &[SS]),
        ("c", &[SS]),
        ("r", &[RR]),
        ("R", &[RR]),
        ("*", &[RR]),
        ("RR", &[RR]),
        ("w", &[Ou]),
        ("j", &[Ih]),
        ("y", &[Ou]),
        ("Y", &[Ou]),
        ("W", &[Oh]),
        ("H", &[Ou]),
        // Vowels.
        ("a", &[Aa]),
        ("A", &[Aa]),
        ("aa", &[Aa]),
        ("&", &[Aa]),
        ("V", &[Aa]),
        ("a.", &[Aa]),
        ("e", &[E]),
        ("E", &[E]),
        ("@", &[E]),
        ("3", &[RR]),
        ("@L", &[E, Nn]),
        ("E2", &[E]),
        ("O@", &[Oh, E]),
        ("i", &[Ih]),
        ("I", &[Ih]),
        ("I2", &[Ih]),
        ("i.", &[Ih]),
        ("o", &[Oh]),
        ("O", &[Oh]),
        ("0", &[Oh]),
        ("oe", &[Oh]),
        ("eo", &[Oh]),
        ("O~", &[Oh]),
        ("u", &[Ou]),
        ("U", &[Ou]),
        ("yu", &[Ou]),
        ("u.", &[Ou]),
        ("a~", &[Aa]),
        ("E~", &[E]),
        ("W~", &[Oh]),
        ("o~", &[Oh]),
        ("y~", &[Ou]),
        // Diphthongs.
        ("aI", &[Aa, Ih]),
        ("aU", &[Aa, Ou]),
        ("eI", &[E, Ih]),
        ("OI", &[Oh, Ih]),
        ("oU", &[Oh, Ou]),
        ("@U", &[Oh, Ou]),
        ("I@", &[Ih, E]),
        ("e@", &[E, E]),
        ("U@", &[Ou, E]),
        ("aI@", &[Aa, Ih]),
        ("aU@", &[Aa, Ou]),
        ("OY", &[Oh, Ih]),
        ("ai", &[Aa, Ih]),
        ("au", &[Aa, Ou]),
        ("ei", &[E, Ih]),
        ("oi", &[Oh, Ih]),
        ("ou", &[Oh, Ou]),
        ("iE", &[Ih, E]),
        ("uai", &[Ou, Aa, Ih]),
        ("uo", &[Ou, Oh]),
        ("ia", &[Ih, Aa]),
        ("ua", &[Ou, Aa]),
        ("iou", &[Ih, Oh, Ou]),
        ("uei", &[Ou, E, Ih]),
        ("ye", &[Ou, E]),
        ("ie", &[Ih, E]),
        ("ue", &[Ou, E]),
    ];
    if let Some((_, v)) = table.iter().find(|(k, _)| *k == core) {
        return v.to_vec();
    }
    // Cantonese finals (aang, aai, ung, …) follow the Jyutping rules.
    if core.chars().all(|c| c.is_ascii_lowercase()) {
        let v = crate::viseme::jyutping(&core);
        if v != [Sil] {
            return v;
        }
    }
    generic_visemes(&core)
}

/// The documented fallback: vowel letters → vowel visemes; otherwise the first letter's place.
fn generic_visemes(s: &str) -> Vec<Viseme> {
    use Viseme::*;
    let vowels: Vec<Viseme> = s
        .chars()
        .filter_map(|c| match c.to_ascii_lowercase() {
            'a' | '&' => Some(Aa),
            'e' | '@' | '3' => Some(E),
            'i' => Some(Ih),
            'o' => Some(Oh),
            'u' | 'y' | 'w' => Some(Ou),
            _ => None,
        })
        .collect();
    if !vowels.is_empty() {
        let mut v = vowels;
        v.dedup();
        v.truncate(3);
        return v;
    }
    vec![match s.chars().next().map(|c| c.to_ascii_lowercase()) {
        Some('p' | 'b' | 'm') => PP,
        Some('f' | 'v') => FF,
        Some('t' | 'd') => DD,
        Some('n' | 'l') => Nn,
        Some('s' | 'z') => SS,
        Some('r') => RR,
        Some('k' | 'g' | 'x' | 'h' | 'q') => Kk,
        Some('j') => Ih,
        _ => Sil,
    }]
}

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

    fn check(&self) -> Result<(), TrackError> {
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

    /// Muscle increments, jaw and eyelid aperture at time t.
    pub fn at(&self, t: f64) -> (MuscleWeights, f64, f64) {
        match self {
            ExpressionTrack::Muscles { fps, frames } => {
                let i = ((t * fps).floor().max(0.0) as usize).min(frames.len().saturating_sub(1));
                (
                    frames.get(i).copied().unwrap_or(MuscleWeights::ZERO),
                    0.0,
                    0.0,
                )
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
                let e = blend(&parts);
                (e.weights, e.jaw, e.lids)
            }
        }
    }
}

/// Small involuntary motion so no frame looks frozen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Life {
    /// Seed of the blink and gaze schedule.
    pub seed: u64,
    /// Blink every 2–6 s.
    pub blinks: bool,
    /// Scale of head motion (1 = default, 0 = still).
    pub head: f64,
    /// Gaze shifts every 1–3.5 s.
    pub gaze: bool,
}

impl Default for Life {
    fn default() -> Self {
        Self {
            seed: 1,
            blinks: true,
            head: 1.0,
            gaze: true,
        }
    }
}

/// A message on disk (`message.json` beside its voice file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Message {
    /// Always `facegreet-message`.
    pub format: String,
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// Short id (`birthday-en`).
    #[serde(default)]
    pub id: String,
    /// Category slug (birthday, new-year, thanks, love, get-well, congratulations, festive).
    #[serde(default)]
    pub category: String,
    /// What is said, as shown.
    pub text: String,
    /// BCP-47-ish language code (`en`, `yue`, `cmn`, `es`, `fr`, `de`).
    pub lang: String,
    /// What the speech engine was given, when it differs from `text` (pinyin for `cmn`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speak: Option<String>,
    /// Voice WAV file, relative to the message file.
    pub voice: String,
    /// Seconds of voice.
    pub duration: f64,
    /// What the lips say.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phonemes: Option<PhonemeTrack>,
    /// Measured lips (overrides phonemes where present).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lips: Option<LipTrack>,
    /// The rest of the face.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expression: Option<ExpressionTrack>,
    /// Blinks, head motion, gaze.
    #[serde(default)]
    pub life: Life,
}

impl Message {
    /// Parse and check a message file.
    pub fn from_json(s: &str) -> Result<Self, String> {
        let m: Message = serde_json::from_str(s).map_err(|e| e.to_string())?;
        if m.format != FORMAT_TAG || m.version != FORMAT_VERSION {
            return Err(TrackError::Format(m.format, m.version).to_string());
        }
        m.check_size().map_err(|e| e.to_string())?;
        Ok(m)
    }

    /// Every length a file controls is bounded before anything is allocated from it: the
    /// duration (blink and gaze times are drawn over it) and the number of track entries.
    pub fn check_size(&self) -> Result<(), TrackError> {
        let too = |what: &str, n: usize, max: usize| {
            if n > max {
                Err(TrackError::TooLarge(format!(
                    "{what}: {n} entries, at most {max} in a message"
                )))
            } else {
                Ok(())
            }
        };
        check_duration(self.duration)?;
        let max = MAX_TRACK_ENTRIES;
        too(
            "phonemes",
            self.phonemes.as_ref().map_or(0, |p| p.phonemes.len()),
            max,
        )?;
        too(
            "lips",
            self.lips.as_ref().map_or(0, |l| l.frames.len()),
            max,
        )?;
        let entries = match &self.expression {
            Some(ExpressionTrack::Keys { keys }) => keys.len(),
            Some(ExpressionTrack::Muscles { frames, .. }) => frames.len(),
            None => 0,
        };
        too("expression", entries, max)?;
        if let Some(l) = &self.lips {
            check_duration(l.frames.len() as f64 / l.fps.max(1e-9))?;
        }
        Ok(())
    }
}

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
    /// Gaze (yaw, pitch) radians.
    pub gaze: [f64; 2],
    /// Head (yaw, pitch, roll) radians.
    pub head: [f64; 3],
}

/// A message ready to sample.
#[derive(Debug, Clone)]
pub struct Performance {
    segs: Vec<VisemeSegment>,
    lips: Option<LipTrack>,
    expression: Option<ExpressionTrack>,
    co: Coarticulation,
    life: Life,
    blinks: Vec<f64>,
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

/// Longest message (seconds): a greeting, not a film.
pub const MAX_DURATION: f64 = 60.0;
/// Most entries in one track (60 s at 120 lip frames a second is 7,200).
pub const MAX_TRACK_ENTRIES: usize = 10_000;

fn check_duration(d: f64) -> Result<(), TrackError> {
    if d.is_finite() && (0.0..=MAX_DURATION).contains(&d) {
        Ok(())
    } else {
        Err(TrackError::TooLarge(format!(
            "a message lasts at most {MAX_DURATION} s, not {d} s"
        )))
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
        let (expression, jaw, lids) = self
            .expression
            .as_ref()
            .map_or((MuscleWeights::ZERO, 0.0, 0.0), |e| e.at(t));
        let blink = if self.life.blinks {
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
        } else {
            0.0
        };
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
        let blink = blink + (1.0 - blink) * lids;
        Drive {
            lips,
            speaking,
            expression,
            jaw,
            blink,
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
    if d.speaking {
        let (lw, lj) = lip_weights(&target_delta(&d.lips, mouth), gains);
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
        gaze: d.gaze,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let (w0, _, _) = e.at(0.0);
        let (w1, _, _) = e.at(0.2);
        let (w2, _, l2) = e.at(3.0);
        assert_eq!(l2, Expression::Happiness.table().lids);
        let full = Expression::Happiness.table().weights;
        assert_eq!(w0, MuscleWeights::ZERO);
        assert_eq!(w2, full);
        let zm = crate::MuscleId::ZygomaticMajorL;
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

    #[test]
    fn speech_wins_on_shared_mouth_control_points() {
        let mouth_gains = LipGains::default();
        let mut d = Drive {
            lips: LipTarget([1.3, 1.0, 1.0, 1.0, 0.0]),
            speaking: true,
            expression: Expression::Sadness.table().weights,
            jaw: 0.0,
            blink: 0.0,
            gaze: [0.0; 2],
            head: [0.0; 3],
        };
        let mouth = MouthFrame {
            origin: glam::DVec3::ZERO,
            x: glam::DVec3::X,
            y: glam::DVec3::Y,
            z: glam::DVec3::Z,
            w0: 1.0,
            h1: 0.2,
            h2: 0.2,
            x_off: 0.1,
            head_centre: glam::DVec3::new(0.0, 0.0, -1.0),
        };
        let pose = compose(&d, &mouth, &mouth_gains);
        let zm = crate::MuscleId::ZygomaticMajorL;
        let (lw, _) = lip_weights(&target_delta(&d.lips, &mouth), &mouth_gains);
        assert_eq!(pose.muscles.get(zm)[0], lw.get(zm)[0]);
        // A muscle speech does not drive keeps the expression.
        let fr = crate::MuscleId::FrontalisInnerL;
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
}
