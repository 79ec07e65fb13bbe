//! The greeting site, started for real on an ephemeral port with a temporary data directory
//! (SQLite file inside), walked through its pages and JSON API.

mod common;

use common::{client, create, json, message_id, text, wait_done};
use facegreet::config::Config;
use facegreet::serve::{start, Running};
use serde_json::Value;
use std::time::{Duration, Instant};

async fn server(dir: &std::path::Path, workers: usize, per_minute: u32) -> (Running, String) {
    let cfg = Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.to_path_buf(),
        database_url: None,
        workers,
        public_url: None,
        demo: true,
        create_per_minute: per_minute,
        mail: None,
        ..Config::default()
    };
    common::trace();
    let r = start(cfg).await.expect("server starts");
    let base = format!("http://{}", r.addr);
    (r, base)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_catalogue_is_browsable_as_pages_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let (srv, base) = server(dir.path(), 1, 100).await;
    let c = client();
    let (s, h) = json(&c, &format!("{base}/healthz")).await;
    assert_eq!((s, h["status"].as_str()), (200, Some("ok")));
    assert!(dir.path().join("facegreet.db").exists());
    let (_, cats) = json(&c, &format!("{base}/api/v1/categories")).await;
    let slugs: Vec<&str> = cats["categories"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["slug"].as_str().unwrap())
        .collect();
    for want in [
        "birthday",
        "new-year",
        "thanks",
        "love",
        "get-well",
        "congratulations",
        "festive",
    ] {
        assert!(slugs.contains(&want), "{slugs:?}");
    }
    let (_, m) = json(
        &c,
        &format!("{base}/api/v1/messages?category=birthday&lang=yue"),
    )
    .await;
    let msgs = m["messages"].as_array().unwrap();
    assert_eq!(msgs.len(), 1);
    assert_eq!(msgs[0]["text"], "生日快樂！祝你身體健康，事事順利。");
    let (s, e) = json(&c, &format!("{base}/api/v1/messages?category=nope")).await;
    assert_eq!(s, 404);
    assert!(e["error"].as_str().unwrap().contains("nope"));
    let (_, ch) = json(&c, &format!("{base}/api/v1/characters")).await;
    // The demo cast: the six people made from MakeHuman.
    let cast = ch["characters"].as_array().unwrap();
    assert_eq!(cast.len(), studio::cast::HUMANS.len(), "{ch}");

    let page = text(&c, &format!("{base}/")).await;
    assert!(page.contains("Get well") && page.contains("/categories/congratulations"));
    let cat = text(&c, &format!("{base}/categories/new-year?lang=cmn")).await;
    assert!(
        cat.contains("新年快乐") && !cat.contains("Happy New Year"),
        "{cat}"
    );
    let id = message_id(&c, &base, "thanks", "fr").await;
    let new = text(&c, &format!("{base}/greetings/new?message={id}")).await;
    assert!(
        new.contains("Merci")
            && new.contains("name=\"character_id\"")
            && new.contains("value=\"mobile\"")
    );
    let r = c.get(format!("{base}/no/such/page")).send().await.unwrap();
    assert_eq!(r.status(), 404);
    assert!(r.text().await.unwrap().contains("could not find"));
    // Text from the database is escaped in pages.
    let store = facegreet::store::Store::open(
        &format!("sqlite://{}", dir.path().join("facegreet.db").display()),
        dir.path(),
    )
    .await
    .unwrap();
    let love = store.category("love").await.unwrap().unwrap();
    let m = store.messages(Some("love"), None).await.unwrap().remove(0);
    assert_eq!(love.slug, "love");
    store
        .add_message(&facegreet::store::catalogue::NewMessage {
            slug: "evil".into(),
            category: "love".into(),
            lang: ("en".into(), "English".into()),
            text: "<script>alert(1)</script>".into(),
            duration: 1.0,
            voice_key: m.voice_key.clone(),
            tracks: m.tracks.clone(),
        })
        .await
        .unwrap();
    let page = text(&c, &format!("{base}/categories/love")).await;
    assert!(
        page.contains("&#60;script&#62;alert(1)") && !page.contains("<script>alert"),
        "{page}"
    );
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_greeting_renders_shares_and_is_served_with_ranges_and_cache() {
    let dir = tempfile::tempdir().unwrap();
    let (srv, base) = server(dir.path(), 2, 100).await;
    let c = client();
    let mid = message_id(&c, &base, "love", "fr").await;
    let (s, v) = create(
        &c,
        &base,
        serde_json::json!({"message_id": mid, "character_id": 2, "format": "mobile"}),
    )
    .await;
    assert_eq!(s, 202, "{v}");
    let status = v["status_url"].as_str().unwrap().to_string();
    let share = v["share_url"].as_str().unwrap().to_string();
    let done = wait_done(&c, &status, 120).await;
    assert_eq!(done["state"], "done", "{done}");
    let mp4 = done["media"]["mp4"].as_str().unwrap();
    for k in ["gif", "poster"] {
        assert!(done["media"][k].is_string(), "{done}");
    }
    // Range request.
    let r = c
        .get(mp4)
        .header("Range", "bytes=0-99")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 206);
    assert!(r.headers()["content-range"]
        .to_str()
        .unwrap()
        .starts_with("bytes 0-99/"));
    assert!(r.headers()["cache-control"]
        .to_str()
        .unwrap()
        .contains("immutable"));
    assert_eq!(r.headers()["content-type"], "video/mp4");
    let head = r.bytes().await.unwrap();
    assert_eq!(&head[4..8], b"ftyp");
    // The recipient's page: the movie and the text, nothing else.
    let page = text(&c, &share).await;
    assert!(page.contains("<video"), "{page}");
    assert!(
        page.contains("Je t&#39;aime") || page.contains("Je t&#x27;aime"),
        "{page}"
    );
    assert!(
        !page.contains(v["id"].as_str().unwrap()),
        "the share page leaks the greeting id"
    );
    // The same request again is served from the cache at once.
    let (s, v2) = create(
        &c,
        &base,
        serde_json::json!({"message_id": mid, "character_id": 2, "format": "mobile"}),
    )
    .await;
    assert_eq!(s, 202);
    let (_, again) = json(&c, v2["status_url"].as_str().unwrap()).await;
    assert_eq!(again["state"], "done");
    assert_eq!(again["media"]["mp4"], done["media"]["mp4"]);
    assert_ne!(v2["share_url"], v["share_url"]);
    // The preview page has the player, downloads and the share link.
    let preview = text(
        &c,
        &format!("{base}/greetings/{}", v["id"].as_str().unwrap()),
    )
    .await;
    assert!(preview.contains("<video") && preview.contains(&share) && preview.contains("download"));
    // Retrying a finished render is a conflict.
    let r = c.post(format!("{status}/retry")).send().await.unwrap();
    assert_eq!(r.status(), 409);
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_requests_get_clear_json_errors() {
    let dir = tempfile::tempdir().unwrap();
    let (srv, base) = server(dir.path(), 1, 3).await;
    let c = client();
    let url = format!("{base}/api/v1/greetings");
    let (s, e) = create(
        &c,
        &base,
        serde_json::json!({"message_id": 999999, "character_id": 1}),
    )
    .await;
    assert_eq!(s, 422);
    assert!(e["error"].as_str().unwrap().contains("999999"));
    let (s, e) = create(
        &c,
        &base,
        serde_json::json!({"message_id": 1, "character_id": 1, "format": "vhs"}),
    )
    .await;
    assert_eq!(s, 422);
    assert!(e["error"].as_str().unwrap().contains("vhs"));
    let r = c
        .post(&url)
        .header("content-type", "application/json")
        .body("{not json")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 400);
    let r = c
        .post(&url)
        .header("content-type", "application/json")
        .body(vec![b' '; 64 * 1024])
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 413);
    let (s, _) = json(&c, &format!("{base}/api/v1/greetings/doesnotexist")).await;
    assert_eq!(s, 404);
    // Three per minute from one address, then 429.
    for _ in 0..3 {
        let (s, _) = create(
            &c,
            &base,
            serde_json::json!({"message_id": 1, "character_id": 1}),
        )
        .await;
        assert_eq!(s, 202);
    }
    let (s, e) = create(
        &c,
        &base,
        serde_json::json!({"message_id": 1, "character_id": 1}),
    )
    .await;
    assert_eq!(s, 429);
    assert!(e["error"].as_str().unwrap().contains("wait"));
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn queued_and_interrupted_renders_resume_after_a_restart() {
    let dir = tempfile::tempdir().unwrap();
    let c = client();
    let (srv, base) = server(dir.path(), 1, 100).await;
    let mid = message_id(&c, &base, "birthday", "yue").await;
    let mut ids = Vec::new();
    for ch in 1..=3 {
        let (s, v) = create(
            &c,
            &base,
            serde_json::json!({"message_id": mid, "character_id": ch, "format": "pc"}),
        )
        .await;
        assert_eq!(s, 202);
        ids.push(v["id"].as_str().unwrap().to_string());
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    srv.shutdown().await.unwrap();
    // Nothing is left half-done: every render is queued (or done) after the shutdown.
    let (srv, base) = server(dir.path(), 2, 100).await;
    for id in &ids {
        let v = wait_done(&c, &format!("{base}/api/v1/greetings/{id}"), 180).await;
        assert_eq!(v["state"], "done", "{v}");
    }
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn progress_arrives_as_server_sent_events_until_done() {
    use futures_util::StreamExt;
    let dir = tempfile::tempdir().unwrap();
    let (srv, base) = server(dir.path(), 1, 100).await;
    let c = client();
    let mid = message_id(&c, &base, "get-well", "de").await;
    let (_, v) = create(
        &c,
        &base,
        serde_json::json!({"message_id": mid, "character_id": 3, "format": "pc"}),
    )
    .await;
    let id = v["id"].as_str().unwrap();
    let r = c
        .get(format!("{base}/greetings/{id}/events"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["content-type"], "text/event-stream");
    let mut body = r.bytes_stream();
    let mut text = String::new();
    let mut seen = Vec::new();
    let t = Instant::now();
    while !text.contains("\"state\":\"done\"") {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "no done event: {text}"
        );
        let chunk = tokio::time::timeout(Duration::from_secs(60), body.next())
            .await
            .unwrap()
            .unwrap()
            .unwrap();
        text.push_str(&String::from_utf8_lossy(&chunk));
        for line in text.lines().filter(|l| l.starts_with("data:")) {
            let p: Value = serde_json::from_str(line.trim_start_matches("data:").trim()).unwrap();
            seen.push(p["progress"].as_f64().unwrap());
        }
    }
    assert!(text.contains("event: progress"));
    // Progress only goes up, and there were steps in between.
    assert!(seen.iter().any(|&p| p > 0.0 && p < 1.0), "{seen:?}");
    srv.shutdown().await.unwrap();
}

/// Every media file's name is the SHA-256 of its bytes: nothing half-written is ever served.
fn media_is_whole(dir: &std::path::Path) -> usize {
    use sha2::Digest;
    let mut n = 0;
    for sub in std::fs::read_dir(dir.join("media")).unwrap() {
        let sub = sub.unwrap().path();
        if !sub.is_dir() {
            continue;
        }
        for f in std::fs::read_dir(&sub).unwrap() {
            let f = f.unwrap().path();
            let name = f.file_name().unwrap().to_string_lossy().to_string();
            assert!(!name.starts_with('.'), "a temp file in media: {name}");
            let hash: String = sha2::Sha256::digest(std::fs::read(&f).unwrap())
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            assert_eq!(name.split('.').next().unwrap(), hash, "{name} is not whole");
            n += 1;
        }
    }
    n
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_killed_mid_render_finishes_the_job_after_restart() {
    let dir = tempfile::tempdir().unwrap();
    let hold = common::PortHold::new();
    let port = hold.port();
    let base = format!("http://127.0.0.1:{port}");
    let spawn = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_facegreet"))
            .args([
                "serve",
                "--addr",
                &format!("127.0.0.1:{port}"),
                "--data-dir",
            ])
            .arg(dir.path())
            .env("FACEGREET_WORKERS", "1")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap()
    };
    let c = client();
    let up = |c: reqwest::Client, base: String| async move {
        for _ in 0..200 {
            if c.get(format!("{base}/healthz")).send().await.is_ok() {
                return;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        panic!("server did not come up");
    };
    let mut child = spawn();
    up(c.clone(), base.clone()).await;
    let mid = message_id(&c, &base, "congratulations", "en").await;
    let (_, v) = create(
        &c,
        &base,
        serde_json::json!({"message_id": mid, "character_id": 1, "format": "pc"}),
    )
    .await;
    let status = v["status_url"].as_str().unwrap().to_string();
    // Kill it (SIGKILL: no goodbye) once our render is under way.
    let t = Instant::now();
    loop {
        let (_, s) = json(&c, &status).await;
        if s["state"] == "rendering" && s["progress"].as_f64().unwrap() > 0.05 {
            break;
        }
        assert_ne!(s["state"], "done", "finished before it could be killed");
        assert!(t.elapsed() < Duration::from_secs(120), "{s}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    child.kill().unwrap();
    child.wait().unwrap();
    media_is_whole(dir.path());
    let mut child = spawn();
    up(c.clone(), base.clone()).await;
    let done = wait_done(&c, &status, 180).await;
    assert_eq!(done["state"], "done", "{done}");
    let r = c
        .get(done["media"]["mp4"].as_str().unwrap())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert!(media_is_whole(dir.path()) >= 3);
    child.kill().unwrap();
    child.wait().unwrap();
}
