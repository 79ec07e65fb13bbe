//! The analysis API on a running server: a performer's clip goes in as the request body, a
//! job analyses it, and the message files come out as media. Only an admin (a token) may.

mod common;

use common::{json, wait_done};
use facegreet::config::Config;
use facegreet::serve::start;
use std::path::PathBuf;

fn clip(name: &str) -> Option<PathBuf> {
    studio::cast::test_clip(name)
}

async fn server(dir: &std::path::Path) -> (facegreet::serve::Running, String, Config) {
    let cfg = Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.to_path_buf(),
        workers: 1,
        // Loopback is a trusted proxy here, so a forwarded address can stand for a visitor
        // from elsewhere.
        trusted_proxies: vec!["127.0.0.1/32".parse().unwrap()],
        ..Config::default()
    };
    common::trace();
    let r = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", r.addr);
    (r, base, cfg)
}

async fn upload(
    c: &reqwest::Client,
    url: &str,
    body: Vec<u8>,
    from: Option<&str>,
) -> (u16, serde_json::Value) {
    let mut r = c.post(url).header("content-type", "video/mp4").body(body);
    if let Some(ip) = from {
        r = r.header("x-forwarded-for", ip);
    }
    let r = r.send().await.unwrap();
    (r.status().as_u16(), r.json().await.unwrap())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_clip_becomes_a_message_and_bad_uploads_are_explained() {
    let dir = tempfile::tempdir().unwrap();
    let (srv, base, cfg) = server(dir.path()).await;
    let url = format!("{base}/api/v1/analyses?text=hello&lang=en");

    // Without a token: refused before the body is read, even from this machine.
    let (s, v) = upload(&common::client(), &url, b"anything".to_vec(), None).await;
    assert_eq!(s, 401, "{v}");
    assert!(v["error"].as_str().unwrap().contains("admin token"), "{v}");
    let (s, _) = json(&common::client(), &format!("{base}/api/v1/analyses/0000")).await;
    assert_eq!(s, 401);
    let c = common::authed(&common::admin_token(&cfg, "ops@example.com").await);
    // Not a clip: 422 with the reason, nothing queued.
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10\0\0\0\x10\x08\x02\0\0\0".to_vec();
    let (s, v) = upload(&c, &url, png, None).await;
    assert_eq!(s, 422, "{v}");
    assert!(v["error"].as_str().unwrap().contains("not an MP4"), "{v}");
    // No body.
    let (s, v) = upload(&c, &url, Vec::new(), None).await;
    assert_eq!(s, 400, "{v}");
    // A bad language code.
    let (s, v) = upload(
        &c,
        &format!("{base}/api/v1/analyses?lang=en%20gb"),
        b"x".to_vec(),
        None,
    )
    .await;
    assert_eq!(s, 422, "{v}");
    // Nothing of the refused uploads is left in the temp directory.
    let tmp = dir.path().join("tmp");
    let left: Vec<_> = std::fs::read_dir(&tmp)
        .map(|d| d.flatten().map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(
        left.iter().all(|n| !n.to_string_lossy().contains("upload")),
        "{left:?}"
    );
    let (s, _) = json(&c, &format!("{base}/api/v1/analyses/0000")).await;
    assert_eq!(s, 404);

    if let Some(path) = clip("d20.mp4") {
        let (s, v) = upload(&c, &url, std::fs::read(path).unwrap(), None).await;
        assert_eq!(s, 202, "{v}");
        let status = v["status_url"].as_str().unwrap().to_string();
        let v = wait_done(&c, &status, 300).await;
        assert_eq!(v["state"], "done", "{v}");
        assert_eq!(v["frames"], 175, "{v}");
        assert_eq!(v["text"], "hello");
        for (k, ty) in [
            ("message", "application/json"),
            ("voice", "audio/"),
            ("overlay", "video/mp4"),
            ("tracks_png", "image/png"),
            ("tracks_csv", "text/csv"),
        ] {
            let u = v["media"][k].as_str().unwrap();
            let r = c.get(u).send().await.unwrap();
            assert_eq!(r.status(), 200, "{k}");
            let ct = r.headers()["content-type"].to_str().unwrap().to_string();
            assert!(ct.starts_with(ty), "{k}: {ct}");
        }
        let m: serde_json::Value = c
            .get(v["media"]["message"].as_str().unwrap())
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        assert_eq!(m["format"], "facegreet-message");
        assert_eq!(m["lips"]["frames"].as_array().unwrap().len(), 175);
        assert_eq!(m["text"], "hello");
        assert!(
            m["expression"].is_null(),
            "no markers asked for, no expression track"
        );

        // Markers asked for on a clip without any: the job fails and says what it saw.
        let (s, v) = upload(
            &c,
            &format!("{base}/api/v1/analyses?markers=true"),
            std::fs::read(clip("d20.mp4").unwrap()).unwrap(),
            None,
        )
        .await;
        assert_eq!(s, 202, "{v}");
        let v = wait_done(&c, v["status_url"].as_str().unwrap(), 300).await;
        assert_eq!(v["state"], "failed", "{v}");
        assert_eq!(v["markers"], true);
        let why = v["error"].as_str().unwrap();
        assert!(why.contains("of the 43 blue markers"), "{why}");
    }
    srv.shutdown().await.unwrap();
}
