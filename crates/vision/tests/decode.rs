//! Our decoding of the real clips against ffmpeg's: the same frames, in the same order, at
//! the same times, and the same voice.

mod common;

use std::fs::File;
use std::io::BufReader;
use std::process::Command;
use vision::VideoReader;

fn ffmpeg_yuv(path: &std::path::Path) -> Vec<u8> {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(path)
        .args(["-f", "rawvideo", "-pix_fmt", "yuv420p", "-"])
        .output()
        .expect("ffmpeg is installed (.ci/run installs it)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn psnr(a: &[u8], b: &[u8]) -> f64 {
    let mse = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum::<f64>()
        / a.len() as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

fn check_clip(name: &str) {
    let Some(path) = common::clip(name) else {
        return;
    };
    let reference = ffmpeg_yuv(&path);
    let (reader, _) = VideoReader::open(BufReader::new(File::open(&path).unwrap())).unwrap();
    let info = reader.info().clone();
    let (w, h) = (info.width as usize, info.height as usize);
    let size = w * h * 3 / 2;
    assert_eq!(reference.len() % size, 0);
    let want = reference.len() / size;
    assert_eq!(info.frames, want, "{name}: frame count from the tables");
    let mut n = 0;
    let mut worst = f64::INFINITY;
    let mut last_t = -1.0;
    for (k, f) in reader.enumerate() {
        let f = f.unwrap();
        assert_eq!(f.index, k);
        assert!(
            f.t > last_t,
            "{name}: times increase ({last_t} then {})",
            f.t
        );
        assert!(
            (f.t - k as f64 / info.fps).abs() < 1e-3,
            "{name}: frame {k} at {}",
            f.t
        );
        last_t = f.t;
        let r = &reference[k * size..(k + 1) * size];
        let mut ours = f.y.clone();
        ours.extend_from_slice(&f.u);
        ours.extend_from_slice(&f.v);
        let p = psnr(&ours, r);
        worst = worst.min(p);
        assert!(
            p >= 40.0,
            "{name}: frame {k} PSNR {p:.1} dB against ffmpeg's frame {k}"
        );
        n += 1;
    }
    assert_eq!(n, want, "{name}: every frame, none lost at the end");
    eprintln!("{name}: {n} frames, worst PSNR {worst:.1} dB");
}

#[test]
fn d11_frames_match_ffmpeg_in_presentation_order() {
    check_clip("d11.mp4");
}

#[test]
fn d20_frames_match_ffmpeg_in_presentation_order() {
    check_clip("d20.mp4");
}

#[test]
fn the_voice_matches_ffmpegs_decoding() {
    let Some(path) = common::clip("d11.mp4") else {
        return;
    };
    let mut f = BufReader::new(File::open(&path).unwrap());
    let movie = vision::mp4::Movie::read(&mut f).unwrap();
    let voice = vision::audio::read_voice(&mut f, &movie).unwrap().unwrap();
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(&path)
        .args(["-vn", "-ac", "1", "-f", "f32le", "-"])
        .output()
        .unwrap();
    let theirs: Vec<f32> = out
        .stdout
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(voice.rate, 44100);
    let d = voice.samples.len() as i64 - theirs.len() as i64;
    assert!(
        d.abs() <= 1024,
        "ours {} samples, ffmpeg {}",
        voice.samples.len(),
        theirs.len()
    );
    // ffmpeg's stereo-to-mono downmix is (L+R)/√2, ours (L+R)/2: compare after a gain.
    let n = voice.samples.len().min(theirs.len());
    let (mut ab, mut bb) = (0.0, 0.0);
    for (&a, &b) in voice.samples[..n].iter().zip(&theirs[..n]) {
        ab += a as f64 * b as f64;
        bb += (b as f64).powi(2);
    }
    let g = ab / bb;
    assert!(
        (g - std::f64::consts::FRAC_1_SQRT_2).abs() < 0.01,
        "gain {g}"
    );
    let err: f64 = (0..n)
        .map(|i| voice.samples[i] as f64 - g * theirs[i] as f64)
        .map(|e| e * e)
        .sum::<f64>();
    let snr = 10.0 * (g * g * bb / err.max(1e-20)).log10();
    assert!(snr > 40.0, "voice SNR against ffmpeg {snr:.1} dB (sample for sample, so the edit list is applied alike)");
}
