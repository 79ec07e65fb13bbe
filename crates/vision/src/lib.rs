//! Video analysis (paper §7–§8, spec §7–§8): a performer's clip becomes a message's voice,
//! lip track and expression track. Pure and synchronous: no tokio, no HTTP, no SQL.

pub mod audio;
pub mod colour;
pub mod face;
pub mod h264;
pub mod lipfit;
pub mod lipmap;
pub mod markers;
pub mod mp4;
pub mod overlay;
pub mod series;
pub mod track;
pub mod video;

pub use video::{ClipInfo, Frame, VideoReader};

/// Why a clip cannot be analysed, in words for the person who uploaded it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum VisionError {
    /// Not an MP4 at all.
    #[error("not an MP4 file: {0}")]
    NotMp4(String),
    /// An MP4 without pictures.
    #[error("the file has no video track")]
    NoVideo,
    /// A codec we do not decode, by name.
    #[error("the video is {0}; only H.264 is read (re-encode with `ffmpeg -i IN -c:v libx264 -c:a aac OUT.mp4`)")]
    Codec(String),
    /// Over the length limit.
    #[error("the clip is {0:.1} s long; at most 60 s is analysed")]
    TooLong(f64),
    /// Over the size limit.
    #[error("the video is {width}×{height}; at most 1920×1080 is analysed")]
    TooLarge {
        /// Pixels.
        width: u32,
        /// Pixels.
        height: u32,
    },
    /// The file ends early.
    #[error("the file is truncated: {0}")]
    Truncated(String),
    /// A structure that contradicts itself.
    #[error("the MP4 is damaged: {0}")]
    Malformed(String),
    /// Valid but not something we handle.
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// The H.264 decoder refused a frame.
    #[error("H.264 decoding failed: {0}")]
    Decode(String),
    /// Reading or writing failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}
