//! Greeting movies from RGBA frames and a mono voice: H.264 + AAC-LC in a faststart MP4, an
//! animated GIF, and WAV input. Pure and synchronous; the caller feeds frames in order.

pub mod audio;
pub mod gif_out;
mod isobmff;
pub mod mp4;
pub mod profile;
mod simd;

pub use audio::{read_wav, Voice};
pub use gif_out::GifWriter;
pub use mp4::{Mp4Stats, Mp4Writer};
pub use profile::{Format, VideoProfile};
pub use simd::{h264_simd_flags, h264_uses_simd};

/// Encoding failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MovieError {
    /// The voice could not be read.
    #[error("voice audio: {0}")]
    Wav(String),
    /// H.264 encoder error.
    #[error("H.264 encoder: {0}")]
    H264(String),
    /// AAC encoder error.
    #[error("AAC encoder: {0}")]
    Aac(String),
    /// MP4 muxer error.
    #[error("MP4 muxer: {0}")]
    Mux(String),
    /// GIF encoder error.
    #[error("GIF encoder: {0}")]
    Gif(String),
    /// A frame of the wrong size.
    #[error("frame is {0} bytes, expected {1} ({2}x{3} RGBA)")]
    FrameSize(usize, usize, usize, usize),
    /// Writing the output failed.
    #[error("writing: {0}")]
    Io(#[from] std::io::Error),
}
