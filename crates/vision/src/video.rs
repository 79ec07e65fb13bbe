//! Reading a performer's clip: frames in presentation order (B-frames reordered by the
//! decoder, the edit list honoured, the decoder flushed at the end) and its voice.

use crate::colour::{Colour, YuvToRgb};
use crate::h264::{avcc_to_annexb, parse_sps};
use crate::mp4::{read_sample, AvcConfig, Codec, Movie, Track};
use crate::VisionError;
use openh264::decoder::{DecodeOptions, Decoder, DecoderConfig, Flush};
use openh264::formats::YUVSource;
use openh264::OpenH264API;
use std::collections::VecDeque;
use std::io::{Read, Seek};

/// Longest clip we analyse (a greeting, as `tracks::MAX_DURATION`).
pub const MAX_SECONDS: f64 = tracks::MAX_DURATION;
/// Largest picture (1080p, either way up).
pub const MAX_PIXELS: u64 = 1920 * 1080;

/// One decoded picture (4:2:0 planes, tightly packed).
#[derive(Debug, Clone)]
pub struct Frame {
    /// Displayed-frame number from 0 (ffmpeg's numbering).
    pub index: usize,
    /// Presentation time in seconds (edit list applied).
    pub t: f64,
    /// Pixels.
    pub width: usize,
    /// Pixels.
    pub height: usize,
    /// Luma, `width × height`.
    pub y: Vec<u8>,
    /// Cb, `⌈w/2⌉ × ⌈h/2⌉`.
    pub u: Vec<u8>,
    /// Cr.
    pub v: Vec<u8>,
    /// How to turn the samples into colours.
    pub colour: Colour,
}

impl Frame {
    /// Chroma plane width.
    pub fn cw(&self) -> usize {
        self.width.div_ceil(2)
    }

    /// RGB at a pixel (clamped to the picture).
    #[inline]
    pub fn rgb(&self, conv: &YuvToRgb, x: usize, y: usize) -> [u8; 3] {
        let x = x.min(self.width - 1);
        let y = y.min(self.height - 1);
        let c = (y / 2) * self.cw() + x / 2;
        conv.rgb8(self.y[y * self.width + x], self.u[c], self.v[c])
    }

    /// The whole picture as RGBA.
    pub fn rgba(&self) -> Vec<u8> {
        let conv = self.colour.converter();
        let mut out = vec![255u8; self.width * self.height * 4];
        for y in 0..self.height {
            for x in 0..self.width {
                let [r, g, b] = self.rgb(&conv, x, y);
                let o = (y * self.width + x) * 4;
                out[o] = r;
                out[o + 1] = g;
                out[o + 2] = b;
            }
        }
        out
    }
}

/// A decoded picture's planes without the decoder's stride padding.
struct Planes {
    w: usize,
    h: usize,
    y: Vec<u8>,
    u: Vec<u8>,
    v: Vec<u8>,
}

impl Planes {
    fn copy(p: &impl YUVSource) -> Planes {
        let (w, h) = p.dimensions();
        let (sy, su, sv) = p.strides();
        let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
        let rows = |plane: &[u8], stride: usize, width: usize, n: usize| {
            let mut out = Vec::with_capacity(width * n);
            for r in 0..n {
                out.extend_from_slice(&plane[r * stride..r * stride + width]);
            }
            out
        };
        Planes {
            w,
            h,
            y: rows(p.y(), sy, w, h),
            u: rows(p.u(), su, cw, ch),
            v: rows(p.v(), sv, cw, ch),
        }
    }
}

/// What a clip is, before decoding.
#[derive(Debug, Clone, PartialEq)]
pub struct ClipInfo {
    /// Pixels.
    pub width: u32,
    /// Pixels.
    pub height: u32,
    /// Frames shown.
    pub frames: usize,
    /// Frames per second (shown frames over the shown duration).
    pub fps: f64,
    /// Seconds.
    pub duration: f64,
    /// The colour interpretation used.
    pub colour: Colour,
}

/// Decodes the video track of an MP4 one frame at a time; memory stays at the decoder's
/// reference pictures plus the frames it has handed back but we have not yet returned.
pub struct VideoReader<R: Read + Seek> {
    r: R,
    track: Track,
    avc: AvcConfig,
    decoder: Decoder,
    info: ClipInfo,
    /// Composition times of all samples, sorted: the k-th picture out is the k-th here.
    order: Vec<i64>,
    next_sample: usize,
    produced: usize,
    shown: usize,
    out: VecDeque<Frame>,
    flushed: bool,
    nal: Vec<u8>,
    buf: Vec<u8>,
}

impl<R: Read + Seek> VideoReader<R> {
    /// Open a clip: parse, check every limit, prepare the decoder. Nothing is decoded yet.
    pub fn open(mut r: R) -> Result<(Self, Movie), VisionError> {
        let movie = Movie::read(&mut r)?;
        let track = movie.video().cloned().ok_or(VisionError::NoVideo)?;
        let avc = match &track.codec {
            Codec::H264(a) => a.clone(),
            Codec::Other(name) => return Err(VisionError::Codec(name.clone())),
            Codec::Aac(_) => return Err(VisionError::NoVideo),
        };
        let sps = parse_sps(&avc.sps[0])?;
        if sps.chroma_format != 1 || sps.bit_depth != 8 {
            return Err(VisionError::Unsupported(format!(
                "H.264 with {} chroma at {} bits; re-encode as 8-bit 4:2:0 (`ffmpeg -i IN -pix_fmt yuv420p -c:v libx264 OUT.mp4`)",
                match sps.chroma_format {
                    0 => "no",
                    2 => "4:2:2",
                    3 => "4:4:4",
                    _ => "4:2:0",
                },
                sps.bit_depth
            )));
        }
        let (w, h) = (track.width as u64, track.height as u64);
        if w == 0 || h == 0 {
            return Err(VisionError::Malformed("the video has no size".into()));
        }
        if w * h > MAX_PIXELS || w.max(h) > 1920 {
            return Err(VisionError::TooLarge {
                width: track.width,
                height: track.height,
            });
        }
        let shown = track.shown_times();
        let duration = track.duration(&shown);
        if duration > MAX_SECONDS {
            return Err(VisionError::TooLong(duration));
        }
        let colour = match track.colour {
            Some(c) => Colour::from_code(Some(c.matrix), c.full_range, track.height),
            None => Colour::from_code(sps.matrix.map(u16::from), sps.full_range, track.height),
        };
        if shown.is_empty() {
            return Err(VisionError::Malformed(
                "the video track shows no frames".into(),
            ));
        }
        let fps = shown.len() as f64 / duration.max(1e-9);
        let info = ClipInfo {
            width: track.width,
            height: track.height,
            frames: shown.len(),
            fps,
            duration,
            colour,
        };
        let mut order: Vec<i64> = track.samples.iter().map(|s| s.cts).collect();
        order.sort_unstable();
        let config = DecoderConfig::new().flush_after_decode(Flush::NoFlush);
        let decoder = Decoder::with_api_config(OpenH264API::from_source(), config)
            .map_err(|e| VisionError::Decode(e.to_string()))?;
        Ok((
            VideoReader {
                r,
                track,
                avc,
                decoder,
                info,
                order,
                next_sample: 0,
                produced: 0,
                shown: 0,
                out: VecDeque::new(),
                flushed: false,
                nal: Vec::new(),
                buf: Vec::new(),
            },
            movie,
        ))
    }

    /// What the clip is.
    pub fn info(&self) -> &ClipInfo {
        &self.info
    }

    /// Give a decoded picture its place in presentation order; pictures outside the edit
    /// window are dropped here.
    fn place(&mut self, pic: Planes) {
        let k = self.produced;
        self.produced += 1;
        let Some(&cts) = self.order.get(k) else {
            return;
        };
        if !self.track.in_window(cts) {
            return;
        }
        self.out.push_back(Frame {
            index: self.shown,
            t: (cts - self.track.window.0) as f64 / self.track.timescale as f64,
            width: pic.w,
            height: pic.h,
            y: pic.y,
            u: pic.u,
            v: pic.v,
            colour: self.info.colour,
        });
        self.shown += 1;
    }

    fn step(&mut self) -> Result<(), VisionError> {
        if self.next_sample < self.track.samples.len() {
            let s = self.track.samples[self.next_sample];
            read_sample(&mut self.r, &s, &mut self.buf)?;
            self.nal.clear();
            if self.next_sample == 0 {
                for p in self.avc.sps.iter().chain(&self.avc.pps) {
                    self.nal.extend_from_slice(&[0, 0, 0, 1]);
                    self.nal.extend_from_slice(p);
                }
            }
            avcc_to_annexb(&self.buf, self.avc.nal_length_size, &mut self.nal)?;
            self.next_sample += 1;
            let opts = DecodeOptions::new().flush_after_decode(Flush::NoFlush);
            let got = self
                .decoder
                .decode_with_options(&self.nal, opts)
                .map_err(|e| VisionError::Decode(format!("frame {}: {e}", self.next_sample - 1)))?;
            if let Some(p) = got {
                let pic = Planes::copy(&p);
                self.place(pic);
            }
        } else if !self.flushed {
            self.flushed = true;
            let rest = self
                .decoder
                .flush_remaining()
                .map_err(|e| VisionError::Decode(format!("flushing: {e}")))?;
            let pics: Vec<Planes> = rest.iter().map(Planes::copy).collect();
            for pic in pics {
                self.place(pic);
            }
        }
        Ok(())
    }
}

impl<R: Read + Seek> Iterator for VideoReader<R> {
    type Item = Result<Frame, VisionError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(f) = self.out.pop_front() {
                return Some(Ok(f));
            }
            if self.flushed {
                if self.shown < self.info.frames {
                    let (got, want) = (self.shown, self.info.frames);
                    self.shown = want;
                    return Some(Err(VisionError::Decode(format!(
                        "the decoder gave {got} of {want} frames"
                    ))));
                }
                return None;
            }
            if let Err(e) = self.step() {
                self.flushed = true;
                self.shown = self.info.frames;
                return Some(Err(e));
            }
        }
    }
}
