//! A recording in, mono f32 out: WAV, MP3, OGG/Vorbis, FLAC or M4A/AAC decoded by symphonia,
//! with the caps checked before the samples are kept (the header's length first, then the
//! decoded count), and the usual ways a file lies named.

use crate::VoiceError;
use std::io::Read;
use std::path::Path;
use symphonia::core::codecs::audio::AudioDecoderOptions;
use symphonia::core::errors::Error as SymError;
use symphonia::core::formats::probe::Hint;
use symphonia::core::formats::{FormatOptions, TrackType};
use symphonia::core::io::MediaSourceStream;
use symphonia::core::meta::MetadataOptions;

/// What a recording may be.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Caps {
    /// Longest recording (seconds).
    pub max_seconds: f64,
    /// Lowest and highest sample rate (Hz).
    pub rates: (u32, u32),
    /// Most channels.
    pub max_channels: usize,
}

impl Default for Caps {
    fn default() -> Self {
        Caps {
            max_seconds: 60.0,
            rates: (8_000, 192_000),
            max_channels: 8,
        }
    }
}

/// A decoded recording, mixed to mono.
#[derive(Debug, Clone, PartialEq)]
pub struct Audio {
    /// Samples in [-1, 1].
    pub samples: Vec<f32>,
    /// Hz.
    pub rate: u32,
    /// Channels before the mix.
    pub channels: usize,
    /// The container and codec as found (`wav/pcm`, `mp3`, `ogg/vorbis`…).
    pub format: String,
}

impl Audio {
    /// Seconds.
    pub fn duration(&self) -> f64 {
        self.samples.len() as f64 / self.rate.max(1) as f64
    }
}

/// Other files people upload by mistake, from their first bytes.
fn sniff_other(head: &[u8]) -> Option<&'static str> {
    const KNOWN: [(&[u8], &str); 9] = [
        (b"\x89PNG", "a PNG image"),
        (b"\xFF\xD8\xFF", "a JPEG image"),
        (b"GIF8", "a GIF image"),
        (b"%PDF", "a PDF document"),
        (b"PK\x03\x04", "a ZIP archive"),
        (b"glTF", "a glTF model"),
        (b"\x1F\x8B", "a gzip archive"),
        (b"<!DOC", "an HTML page"),
        (b"<html", "an HTML page"),
    ];
    KNOWN
        .iter()
        .find(|(magic, _)| head.starts_with(magic))
        .map(|(_, what)| *what)
        .or_else(|| {
            (head.len() >= 12 && &head[0..4] == b"RIFF" && &head[8..12] == b"WEBP")
                .then_some("a WebP image")
        })
}

/// Decode the recording at `path`. `ext` (without the dot) helps the probe.
pub fn decode_file(path: &Path, ext: Option<&str>, caps: &Caps) -> Result<Audio, VoiceError> {
    let mut f = std::fs::File::open(path).map_err(|e| VoiceError::Io(e.to_string()))?;
    let mut head = [0u8; 16];
    let mut got = 0;
    while got < head.len() {
        match f.read(&mut head[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) => return Err(VoiceError::Io(e.to_string())),
        }
    }
    if got == 0 {
        return Err(VoiceError::Empty);
    }
    if let Some(what) = sniff_other(&head[..got]) {
        return Err(VoiceError::NotAudio(format!("the file is {what}")));
    }
    let f = std::fs::File::open(path).map_err(|e| VoiceError::Io(e.to_string()))?;
    decode(
        MediaSourceStream::new(Box::new(f), Default::default()),
        ext,
        caps,
    )
}

/// Decode a recording held in memory.
pub fn decode_bytes(bytes: Vec<u8>, ext: Option<&str>, caps: &Caps) -> Result<Audio, VoiceError> {
    if bytes.is_empty() {
        return Err(VoiceError::Empty);
    }
    if let Some(what) = sniff_other(&bytes[..bytes.len().min(16)]) {
        return Err(VoiceError::NotAudio(format!("the file is {what}")));
    }
    let src = std::io::Cursor::new(bytes);
    decode(
        MediaSourceStream::new(Box::new(src), Default::default()),
        ext,
        caps,
    )
}

fn decode(
    mss: MediaSourceStream<'static>,
    ext: Option<&str>,
    caps: &Caps,
) -> Result<Audio, VoiceError> {
    let mut hint = Hint::new();
    if let Some(e) = ext {
        hint.with_extension(&e.to_ascii_lowercase());
    }
    let mut format = symphonia::default::get_probe()
        .probe(
            &hint,
            mss,
            FormatOptions::default(),
            MetadataOptions::default(),
        )
        .map_err(|e| {
            VoiceError::NotAudio(format!(
                "it is not a WAV, MP3, OGG/Vorbis, FLAC or M4A/AAC recording ({e})"
            ))
        })?;
    let container = format.format_info().short_name.to_string();
    let track = format
        .default_track(TrackType::Audio)
        .ok_or_else(|| VoiceError::NotAudio("the file has no audio track".into()))?;
    let params = track
        .codec_params
        .as_ref()
        .and_then(|p| p.audio())
        .ok_or_else(|| VoiceError::NotAudio("its audio track has no codec parameters".into()))?
        .clone();
    let track_id = track.id;
    let rate = params
        .sample_rate
        .ok_or_else(|| VoiceError::NotAudio("its audio track has no sample rate".into()))?;
    if rate < caps.rates.0 || rate > caps.rates.1 {
        return Err(VoiceError::Rate(rate, caps.rates.0, caps.rates.1));
    }
    if let Some(ch) = &params.channels {
        if ch.count() > caps.max_channels {
            return Err(VoiceError::Channels(ch.count(), caps.max_channels));
        }
    }
    // The header's length is checked before a sample is decoded: a 10-hour header is refused
    // at once, whatever follows it.
    let declared = track.num_frames;
    if let Some(n) = declared {
        let secs = n as f64 / rate as f64;
        if secs > caps.max_seconds {
            return Err(VoiceError::TooLong(secs, caps.max_seconds));
        }
    }
    let mut decoder = symphonia::default::get_codecs()
        .make_audio_decoder(&params, &AudioDecoderOptions::default())
        .map_err(|e| VoiceError::NotAudio(format!("its codec cannot be decoded here ({e})")))?;
    let codec = symphonia::default::get_codecs()
        .get_audio_decoder(params.codec)
        .map(|d| d.codec.info.short_name.to_string())
        .unwrap_or_else(|| "audio".into());
    let max_frames = (caps.max_seconds * rate as f64).ceil() as usize;
    let (mut mono, mut inter) = (Vec::<f32>::new(), Vec::<f32>::new());
    let mut channels = params.channels.as_ref().map_or(1, |c| c.count()).max(1);
    let mut damaged = 0usize;
    let mut cut_short = false;
    loop {
        let packet = match format.next_packet() {
            Ok(Some(p)) => p,
            Ok(None) => break,
            Err(SymError::IoError(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                cut_short = true;
                break;
            }
            Err(SymError::ResetRequired) => break,
            Err(SymError::DecodeError(_)) => {
                damaged += 1;
                if damaged > 16 {
                    return Err(VoiceError::Damaged(mono.len() as f64 / rate as f64));
                }
                continue;
            }
            Err(e) => return Err(VoiceError::NotAudio(format!("reading it failed ({e})"))),
        };
        if packet.track_id != track_id {
            continue;
        }
        match decoder.decode(&packet) {
            Ok(buf) => {
                let spec = buf.spec();
                if spec.rate() != rate {
                    return Err(VoiceError::NotAudio(
                        "its sample rate changes part way".into(),
                    ));
                }
                channels = spec.channels().count().max(1);
                if channels > caps.max_channels {
                    return Err(VoiceError::Channels(channels, caps.max_channels));
                }
                inter.clear();
                buf.copy_to_vec_interleaved(&mut inter);
                mono.extend(
                    inter
                        .chunks(channels)
                        .map(|c| c.iter().sum::<f32>() / channels as f32),
                );
                if mono.len() > max_frames {
                    return Err(VoiceError::TooLong(
                        mono.len() as f64 / rate as f64,
                        caps.max_seconds,
                    ));
                }
            }
            Err(SymError::DecodeError(_)) => {
                damaged += 1;
                if damaged > 16 {
                    return Err(VoiceError::Damaged(mono.len() as f64 / rate as f64));
                }
            }
            Err(SymError::IoError(_)) => {
                cut_short = true;
                break;
            }
            Err(e) => return Err(VoiceError::NotAudio(format!("decoding it failed ({e})"))),
        }
    }
    let got = mono.len() as f64 / rate as f64;
    if mono.is_empty() {
        return Err(if cut_short {
            VoiceError::Truncated(0.0, declared.map(|n| n as f64 / rate as f64))
        } else {
            VoiceError::Empty
        });
    }
    // A file that ends well before its header said is cut off, not a short recording (a few
    // codec frames of slack: encoders round the count).
    if let Some(n) = declared {
        let want = n as f64 / rate as f64;
        if got + 0.1 < want * 0.98 {
            return Err(VoiceError::Truncated(got, Some(want)));
        }
    }
    if cut_short && container != "wav" {
        return Err(VoiceError::Truncated(
            got,
            declared.map(|n| n as f64 / rate as f64),
        ));
    }
    if mono.iter().any(|s| !s.is_finite()) {
        return Err(VoiceError::NotAudio("it decodes to invalid samples".into()));
    }
    Ok(Audio {
        samples: mono,
        rate,
        channels,
        format: if container.eq_ignore_ascii_case(&codec) {
            codec
        } else {
            format!("{container}/{codec}")
        },
    })
}
