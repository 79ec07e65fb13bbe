//! Messages from a recorded voice and from a performer's video (issue 14) on a running server:
//! every lying file is refused with its reason and leaves nothing behind; a recording with its
//! text is aligned, one without gets lips from the sound and says so; a clip becomes a message
//! with its overlay and plot; a visitor's greeting is rendered from the recorded one.

mod common;

use common::{authed, client, json};
use facegreet::config::Config;
use facegreet::serve::start;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

const TEXT: &str = "Happy birthday to you, my dear friend. I hope this year brings you joy.";

fn config(dir: &Path) -> Config {
    Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.to_path_buf(),
        workers: 1,
        ..Config::default()
    }
}

fn tools_here() -> bool {
    let ffmpeg = Command::new("ffmpeg").arg("-version").output().is_ok();
    if espeak::available() && ffmpeg {
        return true;
    }
    assert!(
        std::env::var_os("FACEGREET_REQUIRE_ESPEAK").is_none(),
        "eSpeak NG and ffmpeg are required (FACEGREET_REQUIRE_ESPEAK is set)"
    );
    eprintln!("SKIPPED: eSpeak NG or ffmpeg missing");
    false
}

/// A "recording": eSpeak at another rate and pitch than the aligner's, encoded by ffmpeg.
fn recording(dir: &Path, name: &str, codec: &[&str]) -> Vec<u8> {
    let s = espeak::speak_with(TEXT, "en", 130, 75).unwrap();
    let mut pcm = vec![0i16; s.sample_rate as usize / 2];
    pcm.extend(&s.samples);
    let wav = dir.join("take.wav");
    std::fs::write(&wav, movie::audio::wav_bytes(&pcm, s.sample_rate).unwrap()).unwrap();
    let out = dir.join(name);
    let ok = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-i"])
        .arg(&wav)
        .args(codec)
        .arg(&out)
        .status()
        .unwrap()
        .success();
    assert!(ok, "ffmpeg {codec:?}");
    std::fs::read(out).unwrap()
}

/// Every file under `dir` (media and temp files) but the renders', for "nothing left behind".
fn files(dir: &Path) -> Vec<String> {
    let mut out = vec![];
    for sub in ["media", "tmp"] {
        let mut stack = vec![dir.join(sub)];
        while let Some(d) = stack.pop() {
            let Ok(rd) = std::fs::read_dir(&d) else {
                continue;
            };
            for e in rd.flatten() {
                if e.path().is_dir() {
                    stack.push(e.path());
                } else {
                    // The demo's thumbnails render meanwhile: their files are not ours.
                    let p = e.path().display().to_string();
                    let render = p.contains("render-")
                        || [".gif", ".png", ".mp4"].iter().any(|x| p.ends_with(x));
                    if !render {
                        out.push(p);
                    }
                }
            }
        }
    }
    out.sort();
    out
}

async fn send(c: &reqwest::Client, url: &str, body: Vec<u8>) -> (u16, serde_json::Value) {
    let r = c.post(url).body(body).send().await.unwrap();
    (
        r.status().as_u16(),
        r.json::<serde_json::Value>().await.unwrap_or_default(),
    )
}

/// Wait for a request's message; its admin JSON.
async fn made(c: &reqwest::Client, base: &str, status: &str, secs: u64) -> serde_json::Value {
    let t = Instant::now();
    let id = loop {
        let (_, v) = json(c, status).await;
        if let Some(m) = v["message"].as_i64() {
            break m;
        }
        assert_ne!(v["state"], "failed", "{v}");
        assert!(t.elapsed() < Duration::from_secs(secs), "{v}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    json(c, &format!("{base}/api/v1/admin/messages/{id}"))
        .await
        .1
}

fn wav_header(rate: u32, data_bytes: u32) -> Vec<u8> {
    let mut h = Vec::new();
    h.extend(b"RIFF");
    h.extend(36u32.wrapping_add(data_bytes).to_le_bytes());
    h.extend(b"WAVEfmt ");
    h.extend(16u32.to_le_bytes());
    h.extend(1u16.to_le_bytes());
    h.extend(1u16.to_le_bytes());
    h.extend(rate.to_le_bytes());
    h.extend((rate * 2).to_le_bytes());
    h.extend(2u16.to_le_bytes());
    h.extend(16u16.to_le_bytes());
    h.extend(b"data");
    h.extend(data_bytes.to_le_bytes());
    h
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn recorded_voices_are_aligned_refusals_leave_nothing_and_visitors_can_send_them() {
    if !tools_here() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let c = authed(&common::admin_token(&cfg, "ed@example.com").await);
    let url =
        |q: &str| format!("{base}/api/v1/admin/messages/voice?category=birthday&voice=en&{q}");
    let mp3 = recording(
        dir.path(),
        "take.mp3",
        &["-c:a", "libmp3lame", "-b:a", "64k"],
    );

    // Without a token nothing is read.
    let (s, _) = send(&client(), &url("name=a.mp3"), mp3.clone()).await;
    assert_eq!(s, 401);

    // Every lie, each with its reason; nothing is kept.
    let before = files(dir.path());
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    png.extend([0u8; 200]);
    let mut ten_hours = wav_header(16_000, 10 * 3600 * 16_000 * 2);
    ten_hours.extend(vec![0u8; 16_000]);
    let cases: Vec<(&str, Vec<u8>, u16, &str)> = vec![
        ("name=empty.wav", vec![], 400, "zero-length"),
        ("name=photo.wav", png, 422, "a PNG image"),
        (
            "name=cut.mp3",
            mp3[..mp3.len() / 2].to_vec(),
            422,
            "cut off",
        ),
        ("name=long.wav", ten_hours, 422, "at most 60 s"),
        (
            "name=noise.mp3",
            (0..20_000u32)
                .map(|i| (i.wrapping_mul(2_654_435_761) >> 11) as u8)
                .collect(),
            422,
            "cannot be used",
        ),
        (
            "name=silent.wav",
            {
                let mut b = wav_header(16_000, 64_000);
                b.extend(vec![0u8; 64_000]);
                b
            },
            422,
            "silent",
        ),
    ];
    for (q, body, want, why) in cases {
        let (s, v) = send(&c, &url(q), body).await;
        assert_eq!(s, want, "{q}: {v}");
        assert!(
            v["error"].as_str().unwrap_or("").contains(why),
            "{q}: {why}: {v}"
        );
    }
    // Over the 32 MB cap: 413 while streaming.
    let (s, v) = send(&c, &url("name=huge.wav"), vec![0u8; 33 << 20]).await;
    assert_eq!(s, 413, "{v}");
    // A bad category or language is refused before the file is looked at.
    let (s, v) = send(
        &c,
        &format!("{base}/api/v1/admin/messages/voice?category=nowhere&voice=en"),
        mp3.clone(),
    )
    .await;
    assert_eq!(s, 422, "{v}");
    let (s, v) = send(
        &c,
        &format!("{base}/api/v1/admin/messages/voice?category=birthday&voice=klingon"),
        mp3.clone(),
    )
    .await;
    assert_eq!(s, 422, "{v}");
    assert_eq!(files(dir.path()), before, "a refusal left a file behind");
    let (_, audit) = json(&c, &format!("{base}/api/v1/admin/audit")).await;
    let refused = audit
        .as_array()
        .or_else(|| audit["entries"].as_array())
        .map_or(0, |a| {
            a.iter()
                .filter(|e| e["action"] == "message.refused")
                .count()
        });
    assert!(refused >= 4, "{audit}");

    // With its text: aligned phonemes.
    let (s, v) = send(
        &c,
        &url(&format!("name=take.mp3&text={}", TEXT.replace(' ', "%20"))),
        mp3.clone(),
    )
    .await;
    assert_eq!(s, 202, "{v}");
    let m = made(&c, &base, v["status_url"].as_str().unwrap(), 60).await;
    assert_eq!(m["origin"], "voice", "{m}");
    assert_eq!(m["text"], TEXT);
    assert!(m["note"].as_str().unwrap().contains("were aligned"), "{m}");
    assert!(m["note"].as_str().unwrap().contains("LUFS"), "{m}");
    let track = &m["tracks"]["phonemes"];
    assert_eq!(track["symbols"], "espeak:en");
    assert!(track["phonemes"].as_array().unwrap().len() > 30, "{m}");
    // Trimmed: the half second of lead silence is gone (80 ms kept).
    let d = m["duration"].as_f64().unwrap();
    let spoken = espeak::speak_with(TEXT, "en", 130, 75).unwrap();
    let len = spoken.samples.len() as f64 / spoken.sample_rate as f64;
    assert!(d < len + 0.3 && d > len - 1.0, "{d} vs {len}");
    let voice = client()
        .get(m["voice"].as_str().unwrap())
        .send()
        .await
        .unwrap();
    assert_eq!(voice.status(), 200);
    let voiced_id = m["id"].as_i64().unwrap();

    // Without text: visemes from the sound, and the note says so.
    let ogg = recording(dir.path(), "take.ogg", &["-c:a", "libvorbis"]);
    let (s, v) = send(&c, &url("name=take.ogg"), ogg).await;
    assert_eq!(s, 202, "{v}");
    let m = made(&c, &base, v["status_url"].as_str().unwrap(), 60).await;
    assert_eq!(m["tracks"]["phonemes"]["symbols"], "viseme", "{m}");
    assert!(
        m["note"].as_str().unwrap().contains("No text was given"),
        "{m}"
    );
    assert_eq!(m["text"], "(a spoken greeting)");

    // Published, a visitor makes a greeting of it and its movie is rendered.
    let (s, v) = common::post(
        &c,
        &format!("{base}/api/v1/admin/messages/{voiced_id}/publish"),
        serde_json::json!({}),
        None,
    )
    .await;
    assert_eq!(s, 200, "{v}");
    let (s, g) = common::create(
        &client(),
        &base,
        serde_json::json!({"message_id": voiced_id, "character_id": 1, "format": "mobile"}),
    )
    .await;
    assert_eq!(s, 202, "{g}");
    let status = g["status_url"].as_str().unwrap().to_string();
    let done = common::wait_done(&client(), &status, 120).await;
    assert_eq!(done["state"], "done", "{done}");
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_performer_video_becomes_a_message_with_its_overlay_and_plot() {
    let Some(clip) = studio::cast::test_clip("d11.mp4") else {
        return;
    };
    if !espeak::available() {
        assert!(std::env::var_os("FACEGREET_REQUIRE_ESPEAK").is_none());
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let c = authed(&common::admin_token(&cfg, "ed@example.com").await);
    let url = format!("{base}/api/v1/admin/messages/video?category=birthday&voice=en");
    // A recording is not a clip.
    let (s, v) = send(&c, &url, wav_header(16_000, 0)).await;
    assert_eq!(s, 422, "{v}");
    assert!(
        v["error"].as_str().unwrap().contains("cannot be analysed"),
        "{v}"
    );
    let (s, v) = send(&c, &url, std::fs::read(&clip).unwrap()).await;
    assert_eq!(s, 202, "{v}");
    let m = made(&c, &base, v["status_url"].as_str().unwrap(), 240).await;
    assert_eq!(m["origin"], "video", "{m}");
    let lips = m["tracks"]["lips"]["frames"].as_array().unwrap();
    assert!(lips.len() > 100, "{}", lips.len());
    assert!(
        m["note"].as_str().unwrap().contains("performer's clip"),
        "{m}"
    );
    for (key, mime) in [
        ("overlay", "video/mp4"),
        ("plot", "image/png"),
        ("voice", "audio/wav"),
    ] {
        let r = client().get(m[key].as_str().unwrap()).send().await.unwrap();
        assert_eq!(r.status(), 200, "{key}");
        assert_eq!(r.headers()["content-type"], mime, "{key}");
    }
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_uploaded_picture_becomes_a_categorys_thumbnail_and_bad_ones_are_explained() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let c = authed(&common::admin_token(&cfg, "ed@example.com").await);
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    let id = store
        .all_categories()
        .await
        .unwrap()
        .into_iter()
        .find(|c| c.slug == "thanks")
        .unwrap()
        .id;
    let url = format!("{base}/api/v1/admin/categories/{id}/thumb");
    let mut f = raster::Frame {
        width: 240,
        height: 180,
        rgba: vec![0; 240 * 180 * 4],
    };
    for (i, p) in f.rgba.chunks_mut(4).enumerate() {
        p.copy_from_slice(&[(i % 240) as u8, (i / 240) as u8, 120, 255]);
    }
    let png_path = dir.path().join("thumb.png");
    studio::png_io::write(&f, &png_path).unwrap();
    let png = std::fs::read(&png_path).unwrap();
    let png_len = png.len();
    let before = files(dir.path());
    for (body, why) in [
        (b"hello, not a picture".to_vec(), "not a PNG"),
        (png[..60].to_vec(), "PNG"),
        (vec![], "no body"),
    ] {
        let (s, v) = send(&c, &url, body).await;
        assert!(s == 422 || s == 400, "{s} {v}");
        assert!(
            v["error"].as_str().unwrap_or("").contains(why),
            "{why}: {v}"
        );
    }
    assert_eq!(files(dir.path()), before, "a refused picture was kept");
    let (s, v) = send(&c, &url, png).await;
    assert_eq!(s, 200, "{v}");
    let key = v["thumbnail"].as_str().unwrap().to_string();
    let got = c.get(format!("{base}/media/{key}")).send().await.unwrap();
    assert_eq!(got.status(), 200);
    assert_eq!(got.headers()["content-type"], "image/png");
    assert_eq!(got.bytes().await.unwrap().len(), png_len);
    // The public list shows it (its cache holds for a second).
    let t = Instant::now();
    loop {
        let home = common::text(&client(), &format!("{base}/")).await;
        if home.contains(&format!("<img src=\"/media/{key}\"")) {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(5), "{home}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    srv.shutdown().await.unwrap();
}
