//! Tracks and messages: what drives a greeting over time (documented in `docs/tracks.md`).
//!
//! A message is text + language + voice + a phoneme track (+ optional lip and expression
//! tracks). [`Performance`] samples all of it, plus "life" (blinks, head motion, gaze), at any
//! time; [`compose`] turns one sample into a [`FacePose`] for a given head (spec §10).

//!
//! Pure data and maths, no renderer: the video analysis writes these tracks, the studio reads
//! them. Files: `message.rs` (the file format, its caps and errors), `phonemes.rs` (phoneme
//! tracks and the eSpeak NG table), `timeline.rs` (lip and expression tracks), `performance.rs`
//! (sampling, life, and [`compose`] onto a head).

mod message;
mod performance;
mod phonemes;
mod timeline;

pub use message::{
    check_duration, Life, Message, TrackError, FORMAT_TAG, FORMAT_VERSION, MAX_DURATION,
    MAX_TRACK_ENTRIES,
};
pub use performance::{compose, Drive, Performance};
pub use phonemes::{espeak_visemes, Phoneme, PhonemeTrack};
pub use timeline::{Ease, ExpressionKey, ExpressionTrack, LipTrack};

#[cfg(test)]
mod tests;
