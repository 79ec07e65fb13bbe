//! Greeting movies checked with a real decoder (ffprobe/ffmpeg from Debian; `.ci/run` installs
//! them): codec, size, rate, frame count, audio, duration, size limits, PSNR against our own
//! frames, and lip sync against the voice.

use movie::Format;
use std::path::{Path, PathBuf};
use std::process::Command;
use studio::greeting::{self, LoadedMessage};
use tracks::{Message, Performance, Phoneme};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn demo(id: &str) -> LoadedMessage {
    greeting::load_message(&root().join("assets/messages").join(id)).expect("demo message")
}

/// Demo messages joined end to end until at least `secs` of voice.
fn joined(secs: f64) -> LoadedMessage {
    let ids = [
        "birthday-en",
        "newyear-en",
        "congrats-en",
        "getwell-en",
        "thanks-en",
    ];
    let first = demo(ids[0]);
    let mut msg: Message = first.message.clone();
    let mut voice = first.voice.clone();
    let mut phon: Vec<Phoneme> = msg.phonemes.clone().unwrap().phonemes;
    for id in ids.iter().cycle().skip(1) {
        if voice.duration() >= secs {
            break;
        }
        let m = demo(id);
        let off = voice.duration();
        for p in m.message.phonemes.unwrap().phonemes {
            phon.push(Phoneme {
                start: p.start + off,
                end: p.end + off,
                symbol: p.symbol,
            });
        }
        voice.samples.extend_from_slice(&m.voice.samples);
    }
    let cut = (secs * voice.rate as f64) as usize;
    voice.samples.truncate(cut);
    phon.retain(|p| p.start < secs);
    msg.duration = voice.duration();
    msg.phonemes.as_mut().unwrap().phonemes = phon;
    LoadedMessage {
        message: msg,
        voice,
    }
}

fn probe(path: &Path) -> serde_json::Value {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-count_frames",
            "-show_streams",
            "-show_format",
            "-of",
            "json",
        ])
        .arg(path)
        .output()
        .expect("ffprobe (apt-get install ffmpeg)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn stream<'a>(p: &'a serde_json::Value, kind: &str) -> &'a serde_json::Value {
    p["streams"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["codec_type"] == kind)
        .unwrap_or_else(|| panic!("no {kind} stream: {p}"))
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_str()
        .map_or_else(|| v.as_f64().unwrap(), |s| s.parse().unwrap())
}

fn render(msg: &LoadedMessage, character: &str, f: Format, dir: &Path) -> PathBuf {
    let head = studio::cast::load(character).unwrap();
    let out = dir.join(format!("{}.{}", f.name(), f.extension()));
    greeting::render(&head, msg, None, f, &out, 2, &|_, _| true).unwrap();
    out
}

#[test]
fn pc_and_mobile_mp4s_decode_with_the_right_streams_and_durations() {
    let dir = tempfile::tempdir().unwrap();
    let msg = demo("birthday-yue");
    let voice = msg.voice.duration();
    for (f, w, h, fps, profile) in [
        (Format::Pc, 640, 480, 25.0, None),
        (Format::Mobile, 320, 240, 15.0, Some("Constrained Baseline")),
    ] {
        let path = render(&msg, "mei", f, dir.path());
        let p = probe(&path);
        let v = stream(&p, "video");
        assert_eq!(v["codec_name"], "h264");
        assert_eq!(
            (v["width"].as_u64().unwrap(), v["height"].as_u64().unwrap()),
            (w, h)
        );
        assert_eq!(v["r_frame_rate"], format!("{}/1", fps as u32));
        if let Some(pr) = profile {
            assert_eq!(v["profile"], pr);
        }
        let frames = num(&v["nb_read_frames"]);
        assert!(
            (frames - (voice * fps).round()).abs() <= 1.0,
            "{f}: {frames} frames for {voice} s"
        );
        let a = stream(&p, "audio");
        assert_eq!(a["codec_name"], "aac");
        assert_eq!(a["profile"], "LC");
        assert_eq!(a["channels"], 1);
        let dur = num(&p["format"]["duration"]);
        assert!(
            (dur - voice).abs() <= 1.0 / fps + 0.05,
            "{f}: {dur} s vs voice {voice} s"
        );
        // Faststart: the index (moov) comes before the media (mdat).
        let bytes = std::fs::read(&path).unwrap();
        let find = |tag: &[u8]| bytes.windows(4).position(|w| w == tag).unwrap();
        assert!(find(b"moov") < find(b"mdat"), "{f}: moov after mdat");
    }
    // The encoded samples were spooled beside the output (an unlinked file): nothing is left.
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
}

/// The same greeting gives the same bytes however its two workers are scheduled. Each
/// renderer draws late what its last frame hid, so exact depth ties may resolve either way;
/// with frames taken first come first served, Lin's phone movie differed in one run of four
/// (4 pixels at a lid in frame 62, then every P-frame after). Four renders of it all agreed
/// in fewer than half of such runs.
#[test]
fn a_greeting_rendered_again_on_two_threads_is_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    let msg = demo("anniversary-en");
    let head = studio::cast::load("lin").unwrap();
    let files: Vec<Vec<u8>> = (0..4)
        .map(|k| {
            let out = dir.path().join(format!("{k}.mp4"));
            greeting::render(&head, &msg, None, Format::Mobile, &out, 2, &|_, _| true).unwrap();
            std::fs::read(&out).unwrap()
        })
        .collect();
    for (k, f) in files.iter().enumerate().skip(1) {
        assert!(
            f == &files[0],
            "render {k} differs from the first ({} and {} bytes)",
            f.len(),
            files[0].len()
        );
    }
}

#[test]
fn a_ten_second_mobile_greeting_fits_in_300_kb_and_a_five_second_gif_too() {
    let dir = tempfile::tempdir().unwrap();
    let ten = joined(10.0);
    assert!(ten.voice.duration() >= 9.9);
    let m = render(&ten, "kofi", Format::Mobile, dir.path());
    let size = std::fs::metadata(&m).unwrap().len();
    eprintln!("mobile 10 s: {size} bytes");
    assert!(size <= 300_000, "mobile 10 s is {size} bytes");
    let five = joined(5.0);
    let g = render(&five, "ada", Format::Gif, dir.path());
    let size = std::fs::metadata(&g).unwrap().len();
    eprintln!("gif 5 s: {size} bytes");
    assert!(size <= 300_000, "gif 5 s is {size} bytes");
    let p = probe(&g);
    let v = stream(&p, "video");
    assert_eq!(v["codec_name"], "gif");
    assert!(v["width"].as_u64().unwrap() <= 240 && v["height"].as_u64().unwrap() <= 180);
    let frames = num(&v["nb_read_frames"]);
    assert!((frames - 50.0).abs() <= 1.0, "{frames}");
    // It loops forever (NETSCAPE2.0 extension, loop count 0).
    let bytes = std::fs::read(&g).unwrap();
    let i = bytes
        .windows(11)
        .position(|w| w == b"NETSCAPE2.0")
        .expect("loop extension");
    assert_eq!(&bytes[i + 13..i + 15], &[0, 0]);
    // The poster is a PNG of the PC size.
    let png = render(&five, "ada", Format::Poster, dir.path());
    let f = studio::png_io::read(&png).unwrap();
    assert_eq!((f.width, f.height), (640, 480));
}

fn psnr(a: &[u8], b: &[u8]) -> f64 {
    let mse: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum::<f64>()
        / a.len() as f64;
    10.0 * (255.0f64 * 255.0 / mse.max(1e-12)).log10()
}

/// A movie's frames (the first `frames`, or all) decoded by ffmpeg, RGB24 one after another.
fn decoded_rgb(path: &Path, frames: Option<usize>) -> Vec<u8> {
    let mut cmd = Command::new("ffmpeg");
    cmd.args(["-v", "error", "-i"]).arg(path);
    if let Some(n) = frames {
        cmd.args(["-frames:v", &n.to_string()]);
    }
    let out = cmd
        .args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
        .output()
        .expect("ffmpeg");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

#[test]
fn decoded_pc_frames_match_our_rendered_frames_above_35_db() {
    let dir = tempfile::tempdir().unwrap();
    let msg = demo("thanks-en");
    let path = render(&msg, "ada", Format::Pc, dir.path());
    let rgb = decoded_rgb(&path, None);
    let fsz = 640 * 480 * 3;
    let decoded: Vec<&[u8]> = rgb.chunks_exact(fsz).collect();
    let head = studio::cast::load("ada").unwrap();
    let perf = Performance::new(&msg.message, None).unwrap();
    let n = perf.frames(25.0);
    assert_eq!(decoded.len(), n);
    let mut worst = f64::INFINITY;
    greeting::render_frames(&head, &perf, 640, 480, 25.0, n, 2, |i, f| {
        if i % 8 == 3 {
            let rgb: Vec<u8> = f
                .rgba
                .chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect();
            worst = worst.min(psnr(&rgb, decoded[i]));
        }
        Ok(())
    })
    .unwrap();
    assert!(worst >= 35.0, "worst PSNR {worst:.1} dB");
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn the_mouth_opens_with_the_voice() {
    // Measured on the lip parameters: h1 (lower-lip depth, the opening) per frame against the
    // voice's RMS per frame, both smoothed over 3 frames (~120 ms, a syllable's scale).
    let fps = 25.0;
    for id in [
        "birthday-en",
        "newyear-yue",
        "newyear-cmn",
        "thanks-fr",
        "getwell-de",
        "birthday-es",
    ] {
        let msg = demo(id);
        let perf = Performance::new(&msg.message, None).unwrap();
        let n = perf.frames(fps);
        let open: Vec<f64> = (0..n).map(|i| perf.at(i as f64 / fps).lips.0[1]).collect();
        let env = msg.voice.envelope(fps, n);
        let smooth = |v: &[f64]| -> Vec<f64> {
            (0..v.len())
                .map(|i| {
                    let s = &v[i.saturating_sub(1)..(i + 2).min(v.len())];
                    s.iter().sum::<f64>() / s.len() as f64
                })
                .collect()
        };
        let r = pearson(&smooth(&open), &smooth(&env));
        eprintln!("{id}: r = {r:.2}");
        assert!(r >= 0.5, "{id}: r = {r:.2}");
    }
}

/// Hue in degrees (HSV) of an sRGB colour.
fn hue(r: i32, g: i32, b: i32) -> f64 {
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    if max == min {
        return 0.0;
    }
    let c = (max - min) as f64;
    let h = if max == r {
        ((g - b) as f64 / c).rem_euclid(6.0)
    } else if max == g {
        (b - r) as f64 / c + 2.0
    } else {
        (r - g) as f64 / c + 4.0
    };
    60.0 * h
}

/// The share of a picture's face middle (forehead to mouth) that is coloured skin (not dark,
/// not grey, red above blue) of an olive hue (past 36 degrees): none in a rendered frame.
fn olive_share(rgb: &[u8], w: usize, h: usize, stride: usize) -> f64 {
    let (mut n, mut olive) = (0, 0);
    for y in h * 3 / 20..h * 3 / 5 {
        for x in w * 2 / 5..w * 3 / 5 {
            let p = &rgb[(y * w + x) * stride..];
            let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
            let (max, min) = (r.max(g).max(b), r.min(g).min(b));
            if max < 40 || (max - min) * 8 < max || r <= b {
                continue;
            }
            n += 1;
            if hue(r, g, b) > 36.0 {
                olive += 1;
            }
        }
    }
    olive as f64 / n.max(1) as f64
}

/// A dark face keeps its browns in a GIF. Its palette was learned from the first frame as it
/// is, where the backdrop's gradient and the shirt took most of the 255 entries: Kwame's skin
/// got 11, and his lit forehead and cheeks turned olive (14 % of them) on every category
/// thumbnail he drew.
#[test]
fn a_dark_face_keeps_its_browns_in_a_gif() {
    let head = studio::cast::load("kwame").unwrap();
    let (w, h) = (240, 180);
    let mut st = studio::stage::Studio::new(&head, w, h, 4, 2).unwrap();
    let still = st
        .still(
            &facerig::FacePose::default(),
            studio::stage::HeadMotion::default(),
        )
        .unwrap();
    assert_eq!(olive_share(&still.rgba, w, h, 4), 0.0, "the rendered skin");
    let dir = tempfile::tempdir().unwrap();
    let gif = greeting_gif(&head, dir.path());
    let first = decoded_rgb(&gif, Some(1));
    assert_eq!(first.len(), w * h * 3);
    let share = olive_share(&first, w, h, 3);
    assert!(share < 0.01, "{:.1} % of the skin is olive", share * 100.0);
}

fn greeting_gif(head: &studio::cast::Head, dir: &Path) -> PathBuf {
    let out = dir.join("greeting.gif");
    greeting::render(
        head,
        &demo("anniversary-en"),
        None,
        Format::Gif,
        &out,
        2,
        &|_, _| true,
    )
    .unwrap();
    out
}
