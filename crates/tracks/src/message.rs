//! The message file (`message.json`): format, caps on every length it controls, errors.

use crate::{ExpressionTrack, LipTrack, PhonemeTrack};
use serde::{Deserialize, Serialize};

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

/// Longest message (seconds): a greeting, not a film.
pub const MAX_DURATION: f64 = 60.0;
/// Most entries in one track (60 s at 120 lip frames a second is 7,200).
pub const MAX_TRACK_ENTRIES: usize = 10_000;

pub fn check_duration(d: f64) -> Result<(), TrackError> {
    if d.is_finite() && (0.0..=MAX_DURATION).contains(&d) {
        Ok(())
    } else {
        Err(TrackError::TooLarge(format!(
            "a message lasts at most {MAX_DURATION} s, not {d} s"
        )))
    }
}
