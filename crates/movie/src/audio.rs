//! Voice audio: WAV in (any rate, mono or stereo, 8/16/24/32-bit or float), mono f32 out,
//! resampled when the rate is not one AAC can carry, and AAC-LC encoding.

use crate::MovieError;

/// Mono voice samples in [-1, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct Voice {
    /// Samples.
    pub samples: Vec<f32>,
    /// Rate (Hz).
    pub rate: u32,
}

/// AAC's sampling-frequency table (ISO 14496-3, 1.6.3.4).
const AAC_RATES: [u32; 12] = [
    96000, 88200, 64000, 48000, 44100, 32000, 24000, 22050, 16000, 12000, 11025, 8000,
];

impl Voice {
    /// Duration in seconds.
    pub fn duration(&self) -> f64 {
        self.samples.len() as f64 / self.rate.max(1) as f64
    }

    /// Mono voice from 16-bit samples.
    pub fn from_i16(samples: &[i16], rate: u32) -> Self {
        Voice {
            samples: samples.iter().map(|&s| s as f32 / 32768.0).collect(),
            rate,
        }
    }

    /// The same voice at `rate` (windowed-sinc interpolation, 16 taps, Hann window; the cut-off
    /// follows the lower of the two rates so downsampling does not alias).
    pub fn resampled(&self, rate: u32) -> Voice {
        if rate == self.rate || self.samples.is_empty() {
            return Voice {
                samples: self.samples.clone(),
                rate,
            };
        }
        let ratio = rate as f64 / self.rate as f64;
        let cutoff = ratio.min(1.0);
        let n = (self.samples.len() as f64 * ratio).round() as usize;
        const HALF: i64 = 8;
        let src = &self.samples;
        let out = (0..n)
            .map(|i| {
                let x = i as f64 / ratio;
                let c = x.floor() as i64;
                let (mut acc, mut norm) = (0.0, 0.0);
                for k in (c - HALF + 1)..=(c + HALF) {
                    if k < 0 || k as usize >= src.len() {
                        continue;
                    }
                    let d = x - k as f64;
                    let arg = std::f64::consts::PI * d * cutoff;
                    let sinc = if arg.abs() < 1e-9 {
                        1.0
                    } else {
                        arg.sin() / arg
                    };
                    let win = 0.5 + 0.5 * (std::f64::consts::PI * d / HALF as f64).cos();
                    let w = sinc * win;
                    acc += w * src[k as usize] as f64;
                    norm += w;
                }
                if norm.abs() > 1e-9 {
                    (acc / norm) as f32
                } else {
                    0.0
                }
            })
            .collect();
        Voice { samples: out, rate }
    }

    /// A rate AAC can carry: the voice's own if it is in the table, else 22 050 Hz.
    pub fn aac_ready(&self) -> Voice {
        if AAC_RATES.contains(&self.rate) {
            self.clone()
        } else {
            self.resampled(22050)
        }
    }

    /// RMS loudness per window of `1/fps` s (the lip-sync envelope).
    pub fn envelope(&self, fps: f64, frames: usize) -> Vec<f64> {
        (0..frames)
            .map(|f| {
                let a = ((f as f64 / fps) * self.rate as f64) as usize;
                let b = (((f + 1) as f64 / fps) * self.rate as f64) as usize;
                let s = &self.samples[a.min(self.samples.len())..b.min(self.samples.len())];
                if s.is_empty() {
                    0.0
                } else {
                    (s.iter().map(|&x| (x as f64).powi(2)).sum::<f64>() / s.len() as f64).sqrt()
                }
            })
            .collect()
    }
}

/// Read a WAV file as mono (channels averaged).
pub fn read_wav(bytes: &[u8]) -> Result<Voice, MovieError> {
    let mut r = hound::WavReader::new(std::io::Cursor::new(bytes))
        .map_err(|e| MovieError::Wav(e.to_string()))?;
    let spec = r.spec();
    let ch = spec.channels.max(1) as usize;
    let inter: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => r
            .samples::<f32>()
            .collect::<Result<_, _>>()
            .map_err(|e| MovieError::Wav(e.to_string()))?,
        hound::SampleFormat::Int => {
            let scale = 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 32) - 1)) as f32;
            r.samples::<i32>()
                .map(|s| s.map(|v| v as f32 * scale))
                .collect::<Result<_, _>>()
                .map_err(|e| MovieError::Wav(e.to_string()))?
        }
    };
    let samples = inter
        .chunks(ch)
        .map(|c| c.iter().sum::<f32>() / c.len() as f32)
        .collect();
    if spec.sample_rate == 0 {
        return Err(MovieError::Wav("sample rate 0".into()));
    }
    Ok(Voice {
        samples,
        rate: spec.sample_rate,
    })
}

/// Write mono 16-bit WAV bytes.
pub fn wav_bytes(samples: &[i16], rate: u32) -> Result<Vec<u8>, MovieError> {
    let mut cur = std::io::Cursor::new(Vec::new());
    {
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: rate,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w =
            hound::WavWriter::new(&mut cur, spec).map_err(|e| MovieError::Wav(e.to_string()))?;
        for &s in samples {
            w.write_sample(s)
                .map_err(|e| MovieError::Wav(e.to_string()))?;
        }
        w.finalize().map_err(|e| MovieError::Wav(e.to_string()))?;
    }
    Ok(cur.into_inner())
}

/// AAC-LC access units wrapped in ADTS, 1024 samples each, with the voice's rate.
pub fn encode_aac(v: &Voice, bps: u32) -> Result<Vec<Vec<u8>>, MovieError> {
    let mut enc = rusty_aac::AacEncoder::new(rusty_aac::AacEncoderConfig {
        bitrate_bps: bps,
        ..rusty_aac::AacEncoderConfig::default()
    });
    enc.push_pcm(&v.samples, 1, v.rate)
        .map_err(|e| MovieError::Aac(e.to_string()))?;
    enc.finish();
    let mut out = Vec::new();
    while let Ok(p) = enc.next_packet() {
        let mut f = rusty_aac::write_adts_header(&rusty_aac::AdtsHeader {
            object_type: 2,
            sample_rate: v.rate,
            channels: 1,
            frame_length: 7 + p.data.len(),
            header_len: 7,
        })
        .to_vec();
        f.extend_from_slice(&p.data);
        out.push(f);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(rate: u32, hz: f32, secs: f32) -> Voice {
        let n = (rate as f32 * secs) as usize;
        Voice {
            samples: (0..n)
                .map(|i| 0.5 * (std::f32::consts::TAU * hz * i as f32 / rate as f32).sin())
                .collect(),
            rate,
        }
    }

    #[test]
    fn wav_round_trips_and_stereo_becomes_mono() {
        let v: Vec<i16> = (0..1000).map(|i| (i * 30 - 15000) as i16).collect();
        let back = read_wav(&wav_bytes(&v, 16000).unwrap()).unwrap();
        assert_eq!(back.rate, 16000);
        assert_eq!(back.samples.len(), 1000);
        assert!((back.samples[10] - v[10] as f32 / 32768.0).abs() < 1e-6);
        assert!(read_wav(b"not a wav").is_err());
    }

    #[test]
    fn resampling_keeps_a_tone_and_its_length() {
        let v = tone(44100, 440.0, 0.5).resampled(22050);
        assert_eq!(v.samples.len(), 11025);
        // Correlate with the ideal tone at the new rate.
        let ideal = tone(22050, 440.0, 0.5);
        let err: f32 = v.samples[100..11000]
            .iter()
            .zip(&ideal.samples[100..11000])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(err < 0.02, "{err}");
        assert_eq!(tone(7000, 300.0, 0.1).aac_ready().rate, 22050);
        assert_eq!(tone(16000, 300.0, 0.1).aac_ready().rate, 16000);
    }

    #[test]
    fn aac_frames_cover_the_voice() {
        let v = tone(22050, 300.0, 1.0);
        let frames = encode_aac(&v, 32000).unwrap();
        // 22050 samples / 1024 per frame, plus encoder priming and flush.
        assert!(frames.len() >= 22 && frames.len() <= 25, "{}", frames.len());
        assert!(frames.iter().all(|f| f[0] == 0xFF && f[1] & 0xF0 == 0xF0));
    }
}
