//! Recorded voices (issue 14): a recording is decoded with caps, brought to −16 LUFS, trimmed
//! of silence, and given a phoneme track by aligning a synthesis of its text (MFCC + DTW), or
//! visemes from the audio alone when there is no text.
//!
//! Pure and synchronous: bytes or a path in, samples and times out. The synthesis itself is
//! the caller's (eSpeak NG lives in its own crate).

pub mod align;
pub mod decode;
pub mod dtw;
pub mod level;
pub mod lips;
pub mod mfcc;

pub use align::{align, Alignment, Reference};
pub use decode::{decode_bytes, decode_file, Audio, Caps};
pub use level::{normalise, speech_range, Loudness, TARGET_LUFS};

/// A recording cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VoiceError {
    /// Reading the file failed.
    #[error("the recording could not be read: {0}")]
    Io(String),
    /// A zero-length file, or one with no samples.
    #[error("the recording is empty (no sound in it)")]
    Empty,
    /// Not audio we can read.
    #[error("this is not a recording we can read: {0}")]
    NotAudio(String),
    /// Over the length cap.
    #[error("the recording is {0:.0} s long; at most {1:.0} s")]
    TooLong(f64, f64),
    /// The file stops before its header's length.
    #[error("the recording is cut off: it stops at {0:.1} s{announced}", announced = .1.map(|w| format!(" of the {w:.1} s its header announces")).unwrap_or_default())]
    Truncated(f64, Option<f64>),
    /// Too many damaged packets.
    #[error("the recording is damaged after {0:.1} s")]
    Damaged(f64),
    /// Sample rate outside the caps.
    #[error("the recording's sample rate is {0} Hz; {1}–{2} Hz are accepted")]
    Rate(u32, u32, u32),
    /// Too many channels.
    #[error("the recording has {0} channels; at most {1}")]
    Channels(usize, usize),
    /// Nothing above the noise floor.
    #[error("the recording is silent")]
    Silent,
    /// Shorter than a few frames.
    #[error("the recording is too short to align (under 50 ms)")]
    TooShort,
    /// The warp failed.
    #[error("the text could not be aligned to the recording: {0}")]
    Align(String),
}

/// A recording made ready to be a message's voice.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    /// Normalised and trimmed samples.
    pub samples: Vec<f32>,
    /// Hz.
    pub rate: u32,
    /// What the loudness step did.
    pub loudness: Loudness,
    /// Seconds trimmed from the start and from the end.
    pub trimmed: (f64, f64),
}

/// Normalise then trim.
pub fn prepare(audio: Audio) -> Result<Prepared, VoiceError> {
    let Audio {
        mut samples, rate, ..
    } = audio;
    let (a, b) = speech_range(&samples, rate)?;
    let trimmed = (
        a as f64 / rate as f64,
        (samples.len() - b) as f64 / rate as f64,
    );
    samples.truncate(b);
    samples.drain(..a);
    let loudness = normalise(&mut samples, rate)?;
    Ok(Prepared {
        samples,
        rate,
        loudness,
        trimmed,
    })
}
