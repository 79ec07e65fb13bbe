//! AAC-LC encoders on our demo voices: rusty_aac (pure Rust) against fdk-aac (Fraunhofer's C++).
//! Quality: both streams are decoded with the same decoder (rusty_aac's, conformance-checked
//! against FFmpeg), aligned to the source by cross-correlation, and compared as SNR and
//! segmental SNR (20 ms frames, clamped to [-10, 35] dB, silent frames skipped).
//! Speed: encode time for all voices. Usage: `cargo bench -p facegreet-bench --features fdk --bench aac`.

use std::time::{Duration, Instant};

fn decode(adts: &[u8]) -> Vec<f32> {
    let mut dec = rusty_aac::AacDecoder::new();
    let mut pcm = Vec::new();
    let mut pos = 0;
    while pos + 7 <= adts.len() {
        let h = rusty_aac::parse_adts(&adts[pos..]).expect("adts");
        let f = dec
            .decode(&adts[pos..pos + h.frame_length], None)
            .expect("decode");
        pcm.extend_from_slice(&f.samples);
        pos += h.frame_length;
    }
    pcm
}

fn rusty(v: &movie::Voice, bps: u32) -> Vec<u8> {
    movie::audio::encode_aac(v, bps)
        .expect("rusty_aac")
        .concat()
}

fn fdk(v: &movie::Voice, bps: u32) -> Vec<u8> {
    use fdk_aac::enc::*;
    let enc = Encoder::new(EncoderParams {
        bit_rate: BitRate::Cbr(bps),
        sample_rate: v.rate,
        transport: Transport::Adts,
        channels: ChannelMode::Mono,
        audio_object_type: AudioObjectType::Mpeg4LowComplexity,
    })
    .expect("fdk");
    let mut pcm: Vec<i16> = v
        .samples
        .iter()
        .map(|&s| (s * 32767.0).clamp(-32768.0, 32767.0) as i16)
        .collect();
    // The crate cannot signal end-of-stream; trailing silence pushes the last frames out.
    pcm.extend(std::iter::repeat_n(0, 8192));
    let mut out = Vec::new();
    let mut buf = vec![0u8; 8192];
    let mut pos = 0;
    while pos < pcm.len() {
        let end = (pos + 1024).min(pcm.len());
        let info = enc.encode(&pcm[pos..end], &mut buf).expect("encode");
        out.extend_from_slice(&buf[..info.output_size]);
        pos += info.input_consumed.max(1);
    }
    out
}

/// Best alignment (decoder output lags the source by the codec delay).
fn align(src: &[f32], dec: &[f32]) -> usize {
    let n = src.len().min(20000);
    (0..4096)
        .max_by(|&a, &b| {
            let c = |d: usize| -> f64 {
                (0..n)
                    .filter(|i| i + d < dec.len())
                    .map(|i| src[i] as f64 * dec[i + d] as f64)
                    .sum()
            };
            c(a).total_cmp(&c(b))
        })
        .unwrap_or(0)
}

fn snr(src: &[f32], dec: &[f32]) -> (f64, f64) {
    let d = align(src, dec);
    let n = src.len().min(dec.len().saturating_sub(d));
    let (mut s2, mut e2) = (0.0, 0.0);
    let mut segs = Vec::new();
    let seg = 441;
    for c in 0..n / seg {
        let (mut a, mut b) = (0.0, 0.0);
        for i in c * seg..(c + 1) * seg {
            let s = src[i] as f64;
            let e = s - dec[i + d] as f64;
            a += s * s;
            b += e * e;
        }
        s2 += a;
        e2 += b;
        if a > 1e-4 * seg as f64 {
            segs.push((10.0 * (a / b.max(1e-12)).log10()).clamp(-10.0, 35.0));
        }
    }
    (
        10.0 * (s2 / e2.max(1e-12)).log10(),
        segs.iter().sum::<f64>() / segs.len().max(1) as f64,
    )
}

fn main() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/messages");
    let mut voices = Vec::new();
    for e in std::fs::read_dir(root).expect("assets/messages") {
        let p = e.expect("entry").path().join("voice.wav");
        if let Ok(b) = std::fs::read(&p) {
            voices.push(movie::read_wav(&b).expect("wav"));
        }
    }
    let secs: f64 = voices.iter().map(|v| v.duration()).sum();
    type Enc = fn(&movie::Voice, u32) -> Vec<u8>;
    for bps in [32_000u32, 64_000, 96_000] {
        for (name, f) in [
            ("rusty_aac-2.0.1", rusty as Enc),
            ("fdk-aac-0.8.0", fdk as Enc),
        ] {
            let mut t = Duration::ZERO;
            let (mut bytes, mut snr_sum, mut seg_sum) = (0usize, 0.0, 0.0);
            for v in &voices {
                let t0 = Instant::now();
                let adts = f(v, bps);
                t += t0.elapsed();
                bytes += adts.len();
                let (s, g) = snr(&v.samples, &decode(&adts));
                snr_sum += s;
                seg_sum += g;
            }
            let n = voices.len() as f64;
            println!(
            "{{\"encoder\":\"{name}\",\"voices\":{},\"seconds_of_audio\":{secs:.2},\"bitrate_target\":{bps},\"kbit_per_s\":{:.1},\"encode_s\":{:.4},\"x_realtime\":{:.0},\"snr_db\":{:.2},\"segmental_snr_db\":{:.2}}}",
            voices.len(),
            bytes as f64 * 8.0 / secs / 1000.0,
            t.as_secs_f64(),
            secs / t.as_secs_f64(),
            snr_sum / n,
            seg_sum / n
        );
        }
    }
}
