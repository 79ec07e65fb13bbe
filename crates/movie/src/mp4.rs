//! H.264 (openh264) + AAC-LC (rusty_aac) into a fast-start MP4 (`isobmff.rs`), one frame at a
//! time: encoded samples are spooled to disk as they come, never held whole in memory.

use crate::audio::{encode_aac, Voice};
use crate::isobmff::Mux;
use crate::{MovieError, VideoProfile};
use openh264::encoder::{
    BitRate, Complexity, Encoder, EncoderConfig, FrameRate, FrameType, IntraFramePeriod, Profile,
    RateControlMode, UsageType,
};
use openh264::formats::{RgbaSliceU8, YUVBuffer};
use openh264::OpenH264API;
use std::io::Write;
use std::time::{Duration, Instant};

/// What was written, and where the time went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Mp4Stats {
    /// Video frames.
    pub frames: usize,
    /// Audio access units.
    pub audio_frames: usize,
    /// Time in colour conversion + H.264.
    pub encode: Duration,
    /// Time in AAC.
    pub audio: Duration,
    /// Time in the muxer.
    pub mux: Duration,
}

/// The voice's AAC: encoded on its own thread while the first frames render (it used to hold
/// up the start of every movie by 7–13 ms), then ready.
enum Aac {
    Pending(std::thread::JoinHandle<Result<AacUnits, MovieError>>),
    Ready(Vec<Vec<u8>>),
}

/// Access units, and the time encoding them took.
type AacUnits = (Vec<Vec<u8>>, Duration);

/// Streams RGBA frames into an MP4 with the voice.
pub struct Mp4Writer<W: Write> {
    enc: Encoder,
    mux: Mux<W>,
    yuv: YUVBuffer,
    profile: VideoProfile,
    aac: Aac,
    aac_rate: u32,
    next_audio: usize,
    bitstream: Vec<u8>,
    stats: Mp4Stats,
}

impl<W: Write> Mp4Writer<W> {
    /// Start a movie; the voice is encoded on a thread of its own while frames arrive. The
    /// encoded samples are spooled in `spool_dir` (an unlinked file) until `finish`.
    pub fn new(
        out: W,
        profile: VideoProfile,
        voice: &Voice,
        spool_dir: &std::path::Path,
    ) -> Result<Self, MovieError> {
        Self::with_audio_thread(out, profile, voice, true, spool_dir)
    }

    /// Start a movie; `threaded`: encode the voice on its own thread (else here, up front).
    pub fn with_audio_thread(
        out: W,
        profile: VideoProfile,
        voice: &Voice,
        threaded: bool,
        spool_dir: &std::path::Path,
    ) -> Result<Self, MovieError> {
        let voice = voice.aac_ready();
        let rate = voice.rate;
        let bps = profile.audio_bps;
        let job = move || {
            let t = Instant::now();
            encode_aac(&voice, bps).map(|a| (a, t.elapsed()))
        };
        let (aac, audio) = if threaded {
            (Aac::Pending(std::thread::spawn(job)), Duration::ZERO)
        } else {
            let (units, took) = job()?;
            (Aac::Ready(units), took)
        };
        let config = EncoderConfig::new()
            .bitrate(BitRate::from_bps(profile.video_bps))
            .max_frame_rate(FrameRate::from_hz(profile.fps as f32))
            // The default drops frames to hold the rate; a movie needs every frame.
            .skip_frames(false)
            .usage_type(UsageType::CameraVideoRealTime)
            .rate_control_mode(RateControlMode::Bitrate)
            // openh264 writes constrained baseline whatever is asked; say so.
            .profile(Profile::Baseline)
            .intra_frame_period(IntraFramePeriod::from_num_frames(profile.fps * 4))
            .complexity(complexity(profile));
        let enc = Encoder::with_api_config(OpenH264API::from_source(), config)
            .map_err(|e| MovieError::H264(e.to_string()))?;
        let mux = Mux::new(
            out,
            spool_dir,
            profile.width,
            profile.height,
            profile.fps,
            rate,
        )
        .map_err(|e| MovieError::Mux(format!("spool: {e}")))?;
        Ok(Self {
            enc,
            mux,
            yuv: YUVBuffer::new(profile.width, profile.height),
            profile,
            aac,
            aac_rate: rate,
            next_audio: 0,
            bitstream: Vec::new(),
            stats: Mp4Stats {
                audio,
                ..Mp4Stats::default()
            },
        })
    }

    /// Encode the next frame (RGBA, the profile's size).
    pub fn push(&mut self, rgba: &[u8]) -> Result<(), MovieError> {
        let (w, h) = (self.profile.width, self.profile.height);
        if rgba.len() != w * h * 4 {
            return Err(MovieError::FrameSize(rgba.len(), w * h * 4, w, h));
        }
        let t = Instant::now();
        self.yuv.read_rgba8(RgbaSliceU8::new(rgba, (w, h)));
        let bs = self
            .enc
            .encode(&self.yuv)
            .map_err(|e| MovieError::H264(e.to_string()))?;
        let key = matches!(bs.frame_type(), FrameType::IDR | FrameType::I);
        self.bitstream.clear();
        bs.write_vec(&mut self.bitstream);
        self.stats.encode += t.elapsed();
        let t = Instant::now();
        self.mux
            .write_video(&self.bitstream, key)
            .map_err(|e| MovieError::Mux(e.to_string()))?;
        self.stats.frames += 1;
        // Interleave the audio up to the end of this frame.
        let until = self.stats.frames as f64 / self.profile.fps as f64;
        self.write_audio(until)?;
        self.stats.mux += t.elapsed();
        Ok(())
    }

    fn write_audio(&mut self, until: f64) -> Result<(), MovieError> {
        if let Aac::Pending(_) = self.aac {
            if let Aac::Pending(job) = std::mem::replace(&mut self.aac, Aac::Ready(Vec::new())) {
                let (units, took) = job
                    .join()
                    .map_err(|_| MovieError::Aac("the AAC encoder thread panicked".into()))??;
                self.stats.audio = took;
                self.aac = Aac::Ready(units);
            }
        }
        let Aac::Ready(aac) = &self.aac else {
            return Ok(());
        };
        while self.next_audio < aac.len() {
            let pts = self.next_audio as f64 * 1024.0 / self.aac_rate as f64;
            if pts >= until {
                break;
            }
            self.mux
                .write_audio(&aac[self.next_audio])
                .map_err(|e| MovieError::Mux(e.to_string()))?;
            self.next_audio += 1;
            self.stats.audio_frames += 1;
        }
        Ok(())
    }

    /// Write the rest of the audio, the index and close the file.
    pub fn finish(mut self) -> Result<(Mp4Stats, W), MovieError> {
        let t = Instant::now();
        // Audio beyond the last frame is dropped so the tracks end together (±1 frame).
        let frames = self.mux.video_frames();
        debug_assert_eq!(frames, self.stats.frames);
        let out = self
            .mux
            .finish()
            .map_err(|e| MovieError::Mux(e.to_string()))?;
        self.stats.mux += t.elapsed();
        Ok((self.stats, out))
    }
}

/// The encoder's search effort. At 640x480 the bit rate leaves room to spare (a greeting's
/// luma PSNR is ~50 dB), and the low setting encodes 17 % faster for 0.05 dB and 2 % more
/// bytes (BENCHMARKS.md, session 21); the phone's tight rate keeps the medium search.
fn complexity(profile: VideoProfile) -> Complexity {
    if profile.width >= 640 {
        Complexity::Low
    } else {
        Complexity::Medium
    }
}
