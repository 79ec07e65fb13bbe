//! The pages in a real browser: headless Chromium (Debian `chromium`, installed by `.ci/run`)
//! renders them; we look at the screenshots' pixels and at the DOM after scripts ran.

mod common;

use common::{colours, create, json, message_id, wait_done};
use facegreet::config::Config;
use std::process::Command;
use std::time::{Duration, Instant};

fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| {
            Command::new(b)
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success())
        })
}

/// The full path of a program on PATH (Playwright wants a path).
fn which(bin: &str) -> std::path::PathBuf {
    std::env::var_os("PATH")
        .iter()
        .flat_map(std::env::split_paths)
        .map(|d| d.join(bin))
        .find(|p| p.exists())
        .unwrap_or_else(|| bin.into())
}

fn browse(bin: &str, args: &[&str], url: &str) -> std::process::Output {
    Command::new(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--no-first-run",
        ])
        .args(args)
        .arg(url)
        .output()
        .expect("run chromium")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pages_render_in_a_browser_and_the_preview_shows_the_movie() {
    let Some(bin) = chromium() else {
        assert!(
            std::env::var_os("FACEGREET_REQUIRE_BROWSER").is_none(),
            "chromium is required here"
        );
        eprintln!("chromium not installed: skipped");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let cfg = Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.path().to_path_buf(),
        workers: 2,
        ..Config::default()
    };
    let cfg2 = cfg.clone();
    let srv = facegreet::serve::start(cfg).await.unwrap();
    let base = format!("http://{}", srv.addr);
    // Wait for the thumbnails so the home page shows faces.
    let c = reqwest::Client::new();
    let t = Instant::now();
    loop {
        let (_, h) = json(&c, &format!("{base}/healthz")).await;
        if h["renders_pending"] == 0 || t.elapsed() > Duration::from_secs(60) {
            break;
        }
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    // Phone-sized and desktop-sized screenshots of the home page.
    for (w, h) in [(390, 844), (1280, 900)] {
        let shot = dir.path().join(format!("home-{w}.png"));
        let size = format!("--window-size={w},{h}");
        let arg = format!("--screenshot={}", shot.display());
        let out = tokio::task::spawn_blocking({
            let url = format!("{base}/");
            move || browse(bin, &[&size, &arg], &url)
        })
        .await
        .unwrap();
        assert!(shot.exists(), "{}", String::from_utf8_lossy(&out.stderr));
        let f = studio::png_io::read(&shot).unwrap();
        assert_eq!((f.width, f.height), (w, h));
        // A real page: many distinct colours (faces, text), not a blank or error screen.
        let n = colours(&f);
        assert!(n > 500, "{w}px home page has {n} colours");
    }
    // A finished greeting's preview in the browser: the video element with its poster.
    let mid = message_id(&c, &base, "festive", "en").await;
    let (_, v) = create(
        &c,
        &base,
        serde_json::json!({"message_id": mid, "character_id": 1, "format": "mobile"}),
    )
    .await;
    let id = v["id"].as_str().unwrap().to_string();
    let done = wait_done(&c, v["status_url"].as_str().unwrap(), 120).await;
    assert_eq!(done["state"], "done", "{done}");
    let url = format!("{base}/greetings/{id}");
    let dom = tokio::task::spawn_blocking(move || browse(bin, &["--dump-dom"], &url))
        .await
        .unwrap();
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains("<video") && dom.contains("poster=") && dom.contains("/g/"),
        "{dom}"
    );

    // The whole walk as a visitor, driven by Playwright (tests/e2e, `npm ci` in .ci/run).
    let e2e = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/e2e");
    if !e2e.join("node_modules/playwright-core").exists() {
        assert!(
            std::env::var_os("FACEGREET_REQUIRE_BROWSER").is_none(),
            "run `npm ci --prefix tests/e2e`"
        );
        eprintln!("playwright-core not installed: walk skipped");
    } else {
        let shot = dir.path().join("walk.png");
        let out = {
            let (e2e, shot, base) = (e2e.clone(), shot.clone(), base.clone());
            tokio::task::spawn_blocking(move || {
                Command::new("node")
                    .arg(e2e.join("walk.mjs"))
                    .arg(&base)
                    .arg(&shot)
                    .env("CHROMIUM", which(bin))
                    .output()
                    .expect("node")
            })
            .await
            .unwrap()
        };
        let log = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{log}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_str(log.trim()).unwrap();
        assert!(
            v["readyState"].as_u64().unwrap() >= 3 && v["t1"].as_f64() > v["t0"].as_f64(),
            "{v}"
        );
        assert_eq!((v["w"].as_u64(), v["h"].as_u64()), (Some(320), Some(240)));
        let f = studio::png_io::read(&shot).unwrap();
        assert!(f.width == 1000 && f.height >= 900);
        if let Ok(keep) = std::env::var("FACEGREET_KEEP_SCREENSHOT") {
            std::fs::copy(&shot, keep).unwrap();
        }

        // An editor's walk (issue 14): a category, a Cantonese message with two key frames,
        // preview, publish, and a visitor's greeting of it played and sent.
        if espeak::available() {
            let store = facegreet::store::Store::open(&cfg2.database_url(), &cfg2.data_dir)
                .await
                .unwrap();
            facegreet::app::admin::add(&store, "ed@example.com", "a long enough password")
                .await
                .unwrap();
            let shots = dir.path().join("catalogue");
            std::fs::create_dir_all(&shots).unwrap();
            // A "recorded" voice: eSpeak at another rate and pitch, through ffmpeg's MP3 encoder.
            let take = dir.path().join("take.mp3");
            let spoken = espeak::speak_with(
                "Happy birthday to you, my dear friend. I hope this year brings you joy.",
                "en",
                130,
                75,
            )
            .unwrap();
            let wav = dir.path().join("take.wav");
            std::fs::write(
                &wav,
                movie::audio::wav_bytes(&spoken.samples, spoken.sample_rate).unwrap(),
            )
            .unwrap();
            let encoded = Command::new("ffmpeg")
                .args(["-v", "error", "-y", "-i"])
                .arg(&wav)
                .args(["-c:a", "libmp3lame"])
                .arg(&take)
                .status()
                .is_ok_and(|s| s.success());
            let voice_arg = if encoded {
                take.display().to_string()
            } else {
                "-".to_string()
            };
            let clip_arg = studio::cast::test_clip("d11.mp4")
                .map_or("-".to_string(), |p| p.display().to_string());
            let out = {
                let (e2e, shots, base) = (e2e.clone(), shots.clone(), base.clone());
                let (voice_arg, clip_arg) = (voice_arg.clone(), clip_arg.clone());
                tokio::task::spawn_blocking(move || {
                    Command::new("node")
                        .arg(e2e.join("catalogue.mjs"))
                        .args([&base, "ed@example.com", "a long enough password"])
                        .arg(&shots)
                        .args([&voice_arg, &clip_arg])
                        .env("CHROMIUM", which(bin))
                        .output()
                        .expect("node")
                })
                .await
                .unwrap()
            };
            let log = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{log}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
            eprintln!("{log}");
            // The mail went to the outbox folder (no mail server here).
            let outbox = cfg2.data_dir.join("outbox");
            let mails = std::fs::read_dir(&outbox).map_or(0, |d| d.count());
            assert!(mails >= 1, "no mail in {}", outbox.display());
            let mut shots_made = vec!["catalogue-review.png", "catalogue-greeting.png"];
            if encoded {
                shots_made.push("catalogue-voice.png");
            }
            if clip_arg != "-" {
                shots_made.push("catalogue-video.png");
            }
            for f in shots_made {
                let shot = studio::png_io::read(&shots.join(f)).unwrap();
                assert!(colours(&shot) > 500, "{f} looks blank");
                if let Ok(keep) = std::env::var("FACEGREET_KEEP_SCREENSHOTS") {
                    std::fs::copy(shots.join(f), std::path::Path::new(&keep).join(f)).unwrap();
                }
            }
        } else {
            assert!(
                std::env::var_os("FACEGREET_REQUIRE_ESPEAK").is_none(),
                "eSpeak NG is required for the editor's walk"
            );
        }

        // An admin's walk (issue 11): sign in, upload the scan, drag a landmark, fit, approve,
        // publish, then a visitor's greeting with it plays.
        if let Some(lee) = studio::cast::testdata_dir().map(|d| d.join("heads/LeePerrySmith.glb")) {
            let store = facegreet::store::Store::open(&cfg2.database_url(), &cfg2.data_dir)
                .await
                .unwrap();
            facegreet::app::admin::add(&store, "ops@example.com", "correct horse battery staple")
                .await
                .unwrap();
            let shots = dir.path().join("admin");
            std::fs::create_dir_all(&shots).unwrap();
            let out = {
                let (e2e, shots, base) = (e2e.clone(), shots.clone(), base.clone());
                tokio::task::spawn_blocking(move || {
                    Command::new("node")
                        .arg(e2e.join("admin.mjs"))
                        .args([&base, "ops@example.com", "correct horse battery staple"])
                        .arg(&lee)
                        .arg(&shots)
                        .env("CHROMIUM", which(bin))
                        .output()
                        .expect("node")
                })
                .await
                .unwrap()
            };
            let log = String::from_utf8_lossy(&out.stdout);
            assert!(
                out.status.success(),
                "{log}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
            eprintln!("{log}");
            for f in [
                "admin-landmarks.png",
                "admin-approval.png",
                "admin-greeting.png",
            ] {
                let shot = studio::png_io::read(&shots.join(f)).unwrap();
                assert!(colours(&shot) > 500, "{f} looks blank");
                if let Ok(keep) = std::env::var("FACEGREET_KEEP_SCREENSHOTS") {
                    std::fs::copy(shots.join(f), std::path::Path::new(&keep).join(f)).unwrap();
                }
            }
        }
    }
    srv.shutdown().await.unwrap();
}
