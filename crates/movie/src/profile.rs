//! The named output profiles (documented in docs/tracks.md and the README).

use std::fmt;
use std::str::FromStr;

/// An output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// MP4 for PCs: H.264 640x480 25 fps, AAC-LC 96 kbit/s.
    Pc,
    /// MP4 for phones: H.264 constrained baseline 320x240 15 fps, AAC-LC mono; ≤ 300 KB / 10 s.
    Mobile,
    /// Animated GIF 240x180, 10 fps, loops; ≤ 300 KB / 5 s.
    Gif,
    /// One PNG frame.
    Poster,
}

impl Format {
    /// Every format.
    pub const ALL: [Format; 4] = [Format::Pc, Format::Mobile, Format::Gif, Format::Poster];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Format::Pc => "pc",
            Format::Mobile => "mobile",
            Format::Gif => "gif",
            Format::Poster => "poster",
        }
    }

    /// File extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Pc | Format::Mobile => "mp4",
            Format::Gif => "gif",
            Format::Poster => "png",
        }
    }

    /// Frame size and rate.
    pub fn profile(self) -> VideoProfile {
        match self {
            Format::Pc => VideoProfile {
                width: 640,
                height: 480,
                fps: 25,
                video_bps: 900_000,
                // rusty_aac reaches ~28 dB SNR on our voices here (19 dB at 64k): BENCHMARKS.md.
                audio_bps: 96_000,
            },
            // 300 KB for 10 s is 240 kbit/s in all; leave ~10 % for the container.
            Format::Mobile => VideoProfile {
                width: 320,
                height: 240,
                fps: 15,
                video_bps: 170_000,
                audio_bps: 40_000,
            },
            Format::Gif => VideoProfile {
                width: 240,
                height: 180,
                fps: 10,
                video_bps: 0,
                audio_bps: 0,
            },
            Format::Poster => VideoProfile {
                width: 640,
                height: 480,
                fps: 1,
                video_bps: 0,
                audio_bps: 0,
            },
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Format::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| format!("unknown format `{s}`; valid: pc, mobile, gif, poster"))
    }
}

/// Frame geometry and bit rates of a format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VideoProfile {
    /// Width (even).
    pub width: usize,
    /// Height (even).
    pub height: usize,
    /// Frames per second.
    pub fps: u32,
    /// Target H.264 bit rate.
    pub video_bps: u32,
    /// Target AAC bit rate.
    pub audio_bps: u32,
}
