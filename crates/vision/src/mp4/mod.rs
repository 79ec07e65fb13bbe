//! An MP4 (ISO BMFF) demuxer that reads only what it needs: the `moov` box whole (capped), then
//! each sample by seeking. Our own, beside our own writer (`movie::isobmff`): the crates we
//! looked at either read the whole file into memory or ignore the edit list, and both matter
//! here (memory bounded by a few frames; frame k must be ffmpeg's frame k).

mod boxes;
mod entries;
mod tables;

use crate::VisionError;
use boxes::{children, fourcc, need, Cur};
use entries::parse_trak;
use std::io::{Read, Seek, SeekFrom};

/// Largest `moov` we read (a 60 s clip's tables are well under 1 MB).
const MAX_MOOV: u64 = 32 << 20;

/// What codec a track carries, as named to a person.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Codec {
    /// H.264 with its `avcC` record.
    H264(AvcConfig),
    /// AAC with its AudioSpecificConfig.
    Aac(Vec<u8>),
    /// Anything else, by name (`HEVC`, `AV1`, `MPEG-4 Part 2`…).
    Other(String),
}

/// The decoder configuration of an H.264 track (ISO 14496-15 `avcC`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AvcConfig {
    /// Bytes of each NAL length prefix (1, 2 or 4).
    pub nal_length_size: usize,
    /// Sequence parameter sets.
    pub sps: Vec<Vec<u8>>,
    /// Picture parameter sets.
    pub pps: Vec<Vec<u8>>,
}

/// Colour description from a `colr` box (ITU-T H.273 code points).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ColourBox {
    /// matrix_coefficients (1 = BT.709, 5/6 = BT.601, 9 = BT.2020).
    pub matrix: u16,
    /// Full (0–255) or limited (16–235) range; QuickTime's `nclc` has no flag (limited).
    pub full_range: bool,
}

/// One sample: where it is and when.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sample {
    /// File offset.
    pub offset: u64,
    /// Bytes.
    pub size: u32,
    /// Decode time (media timescale).
    pub dts: i64,
    /// Composition (presentation) time before the edit list (media timescale).
    pub cts: i64,
}

/// A track's samples and what is needed to present them.
#[derive(Debug, Clone)]
pub struct Track {
    /// `vide`, `soun`, …
    pub handler: [u8; 4],
    /// Media timescale (ticks per second).
    pub timescale: u32,
    /// What the samples are.
    pub codec: Codec,
    /// Pixel size (video).
    pub width: u32,
    /// Pixel size (video).
    pub height: u32,
    /// Audio rate (Hz) and channels.
    pub audio: Option<(u32, u16)>,
    /// Colour description, if the file gives one.
    pub colour: Option<ColourBox>,
    /// Samples in decode order.
    pub samples: Vec<Sample>,
    /// The presentation window in media ticks, from the edit list: [start, end).
    pub window: (i64, Option<i64>),
}

impl Track {
    /// Composition times (media ticks) of the samples that are shown, sorted; samples outside
    /// the edit window are decoded but not shown, as ffmpeg does.
    pub fn shown_times(&self) -> Vec<i64> {
        let mut cts: Vec<i64> = self
            .samples
            .iter()
            .map(|s| s.cts)
            .filter(|&c| self.in_window(c))
            .collect();
        cts.sort_unstable();
        cts
    }

    /// Whether a composition time is inside the edit window.
    pub fn in_window(&self, cts: i64) -> bool {
        cts >= self.window.0 && self.window.1.is_none_or(|e| cts < e)
    }

    /// Seconds of presentation, from the [`Track::shown_times`].
    pub fn duration(&self, shown: &[i64]) -> f64 {
        match (shown.first(), shown.last()) {
            (Some(a), Some(b)) => {
                let step = self.samples.last().map_or(0, |s| {
                    let n = self.samples.len() as i64;
                    if n > 1 {
                        (s.dts - self.samples[0].dts) / (n - 1)
                    } else {
                        0
                    }
                });
                (b - a + step) as f64 / self.timescale.max(1) as f64
            }
            _ => 0.0,
        }
    }
}

/// The parsed movie: its tracks.
#[derive(Debug, Clone)]
pub struct Movie {
    /// Tracks in file order.
    pub tracks: Vec<Track>,
}

impl Movie {
    /// Parse the box structure and sample tables; every sample is checked to lie inside the
    /// file, so a truncated file is refused here, before anything is decoded.
    pub fn read<R: Read + Seek>(r: &mut R) -> Result<Movie, VisionError> {
        let len = r.seek(SeekFrom::End(0))?;
        r.seek(SeekFrom::Start(0))?;
        let mut pos = 0u64;
        let mut moov = None;
        let mut first = true;
        while pos + 8 <= len {
            r.seek(SeekFrom::Start(pos))?;
            let mut h = [0u8; 8];
            r.read_exact(&mut h)?;
            let mut size = u32::from_be_bytes([h[0], h[1], h[2], h[3]]) as u64;
            let kind = [h[4], h[5], h[6], h[7]];
            let mut header = 8;
            if size == 1 {
                let mut l = [0u8; 8];
                r.read_exact(&mut l)?;
                size = u64::from_be_bytes(l);
                header = 16;
            } else if size == 0 {
                size = len - pos;
            }
            if first {
                const TOP: [&[u8; 4]; 8] = [
                    b"ftyp", b"moov", b"mdat", b"free", b"skip", b"wide", b"uuid", b"pdin",
                ];
                if !TOP.contains(&&kind) {
                    return Err(VisionError::NotMp4(
                        "it does not start with an MP4 box (ftyp/moov/mdat)".into(),
                    ));
                }
                first = false;
            }
            if size < header {
                return Err(VisionError::NotMp4(format!(
                    "box '{}' at byte {pos} has an impossible size {size}",
                    fourcc(&kind)
                )));
            }
            if &kind == b"moov" {
                let body = size - header;
                if body > MAX_MOOV {
                    return Err(VisionError::Malformed(format!(
                        "the movie header is {body} bytes, more than {MAX_MOOV}"
                    )));
                }
                if pos + size > len {
                    return Err(VisionError::Truncated(
                        "the file ends inside its movie header (moov)".into(),
                    ));
                }
                let mut buf = vec![0u8; body as usize];
                r.read_exact(&mut buf)?;
                moov = Some(buf);
            } else if &kind == b"moof" {
                return Err(VisionError::Unsupported(
                    "fragmented MP4 (moof); re-mux it with `ffmpeg -i IN -c copy -movflags +faststart OUT.mp4`"
                        .into(),
                ));
            }
            pos = pos.saturating_add(size);
        }
        if first {
            return Err(VisionError::NotMp4("the file is empty or too short".into()));
        }
        let Some(moov) = moov else {
            return Err(VisionError::Truncated(
                "no movie header (moov): the file is truncated or not finished recording".into(),
            ));
        };
        let mvhd = need(&moov, b"mvhd", "moov")?;
        let mut c = Cur::new(mvhd, "mvhd");
        let v = c.u8()?;
        c.take(if v == 1 { 19 } else { 11 })?;
        let movie_scale = c.u32()?;
        let mut tracks = Vec::new();
        for (kind, body) in children(&moov)? {
            if &kind == b"trak" {
                tracks.push(parse_trak(body, movie_scale)?);
            }
        }
        for t in &tracks {
            for s in &t.samples {
                if s.offset + s.size as u64 > len {
                    return Err(VisionError::Truncated(format!(
                        "the file is cut short: a sample at byte {} needs {} bytes, the file has {len}",
                        s.offset, s.size
                    )));
                }
            }
        }
        Ok(Movie { tracks })
    }

    /// The first video track.
    pub fn video(&self) -> Option<&Track> {
        self.tracks.iter().find(|t| &t.handler == b"vide")
    }

    /// The first audio track.
    pub fn audio(&self) -> Option<&Track> {
        self.tracks.iter().find(|t| &t.handler == b"soun")
    }
}

/// Read one sample's bytes.
pub fn read_sample<R: Read + Seek>(
    r: &mut R,
    s: &Sample,
    buf: &mut Vec<u8>,
) -> Result<(), VisionError> {
    r.seek(SeekFrom::Start(s.offset))?;
    buf.resize(s.size as usize, 0);
    r.read_exact(buf).map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            VisionError::Truncated(format!("the sample at byte {} is cut short", s.offset))
        } else {
            VisionError::Io(e)
        }
    })
}
