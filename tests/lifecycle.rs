//! The service as processes: two servers sharing one database, SIGTERM in the middle of a long
//! movie, a client that sends half a request, connection timeouts.

mod common;

use common::{client, create, json, wait_done, PortHold};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The tests that time a process's exit run one at a time: on a 2-core CI machine the 30-greeting
/// test beside them would eat the margin they measure.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

fn spawn(dir: &Path, port: u16, env: &[(&str, &str)]) -> Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_facegreet"));
    c.args([
        "serve",
        "--addr",
        &format!("127.0.0.1:{port}"),
        "--data-dir",
    ])
    .arg(dir)
    .env("FACEGREET_WORKERS", "1")
    .stdout(Stdio::null())
    .stderr(Stdio::null());
    for (k, v) in env {
        c.env(k, v);
    }
    c.spawn().unwrap()
}

async fn up(base: &str) {
    let c = client();
    for _ in 0..300 {
        if c.get(format!("{base}/healthz")).send().await.is_ok() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("server at {base} did not come up");
}

fn sigterm(child: &Child) {
    let ok = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
}

/// Wait for a process to exit; how long it took.
fn exits_within(child: &mut Child, limit: Duration) -> Duration {
    let t = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "exit status {status}");
            return t.elapsed();
        }
        if t.elapsed() > limit {
            let _ = child.kill();
            panic!("still running {limit:?} after the signal");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

async fn db(dir: &Path) -> sqlx::SqlitePool {
    sqlx::SqlitePool::connect(&format!("sqlite://{}", dir.join("facegreet.db").display()))
        .await
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_servers_on_one_database_render_each_greeting_once() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().unwrap();
    let (ha, hb) = (PortHold::new(), PortHold::new());
    let (pa, pb) = (ha.port(), hb.port());
    let (a, b) = (
        format!("http://127.0.0.1:{pa}"),
        format!("http://127.0.0.1:{pb}"),
    );
    let mut first = spawn(dir.path(), pa, &[]);
    up(&a).await;
    let mut second = spawn(dir.path(), pb, &[]);
    up(&b).await;
    let c = client();
    let mut status = Vec::new();
    for i in 0..30 {
        let base = if i % 2 == 0 { &a } else { &b };
        let (s, v) = create(
            &c,
            base,
            serde_json::json!({"message_id": 1 + i / 3, "character_id": 1 + i % 3, "format": "mobile"}),
        )
        .await;
        assert_eq!(s, 202, "{v}");
        status.push(v["status_url"].as_str().unwrap().to_string());
    }
    for url in &status {
        let v = wait_done(&c, url, 300).await;
        assert_eq!(v["state"], "done", "{v}");
    }
    let pool = db(dir.path()).await;
    let jobs: Vec<(i64, String, i64, Option<String>)> = sqlx::query_as(
        "SELECT j.id, j.state, j.attempts, j.lease_owner FROM jobs j JOIN renders r ON r.job_id = j.id WHERE r.format = 'mobile'",
    )
    .fetch_all(&pool)
    .await
    .unwrap();
    assert_eq!(jobs.len(), 30);
    for (id, state, attempts, owner) in &jobs {
        assert_eq!(
            (state.as_str(), *attempts),
            ("done", 1),
            "job {id} was rendered {attempts} times"
        );
        assert!(owner.is_none());
    }
    for p in [&mut first, &mut second] {
        sigterm(p);
        exits_within(p, Duration::from_secs(10));
    }
}

/// A message as long as `secs`, made from a demo message's tracks and voice.
async fn long_message(dir: &Path, secs: f64) -> i64 {
    let pool = db(dir).await;
    let (slug, cat, lang, text, voice, tracks): (String, i64, String, String, String, String) =
        sqlx::query_as("SELECT slug, category_id, lang, text, voice_key, tracks FROM messages ORDER BY id LIMIT 1")
            .fetch_one(&pool)
            .await
            .unwrap();
    let mut t: serde_json::Value = serde_json::from_str(&tracks).unwrap();
    t["duration"] = serde_json::json!(secs);
    sqlx::query_scalar(
        "INSERT INTO messages (slug, category_id, lang, text, duration, voice_key, tracks, created_at)
         VALUES (?, ?, ?, ?, ?, ?, ?, 0) RETURNING id",
    )
    .bind(format!("{slug}-long"))
    .bind(cat)
    .bind(lang)
    .bind(text)
    .bind(secs)
    .bind(voice)
    .bind(t.to_string())
    .fetch_one(&pool)
    .await
    .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_during_a_long_movie_exits_within_two_seconds_and_the_job_resumes() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().unwrap();
    let hold = PortHold::new();
    let port = hold.port();
    let base = format!("http://127.0.0.1:{port}");
    // Thumbnails off the queue: our movie is the only job.
    let env = [("FACEGREET_WORKERS", "1")];
    let mut srv = spawn(dir.path(), port, &env);
    up(&base).await;
    let c = client();
    let t = Instant::now();
    while json(&c, &format!("{base}/healthz")).await.1["renders_pending"] != 0 {
        assert!(
            t.elapsed() < Duration::from_secs(300),
            "thumbnails never finished"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let mid = long_message(dir.path(), 30.0).await;
    let (s, v) = create(
        &c,
        &base,
        serde_json::json!({"message_id": mid, "character_id": 1, "format": "pc"}),
    )
    .await;
    assert_eq!(s, 202, "{v}");
    let url = v["status_url"].as_str().unwrap().to_string();
    loop {
        let (_, s) = json(&c, &url).await;
        if s["state"] == "rendering" && s["progress"].as_f64().unwrap() > 0.03 {
            break;
        }
        assert_ne!(s["state"], "done", "finished before the signal: {s}");
        assert!(t.elapsed() < Duration::from_secs(300), "{s}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    sigterm(&srv);
    let took = exits_within(&mut srv, Duration::from_secs(5));
    assert!(took < Duration::from_secs(2), "took {took:?} to exit");
    // Handed back, not failed, and no temp file left.
    let pool = db(dir.path()).await;
    let (state, owner): (String, Option<String>) = sqlx::query_as(
        "SELECT j.state, j.lease_owner FROM jobs j JOIN renders r ON r.job_id = j.id JOIN greetings g ON g.render_id = r.id WHERE g.id = ?",
    )
    .bind(v["id"].as_str().unwrap())
    .fetch_one(&pool)
    .await
    .unwrap();
    assert_eq!((state.as_str(), owner), ("queued", None));
    let left: Vec<_> = std::fs::read_dir(dir.path().join("tmp")).unwrap().collect();
    assert!(left.is_empty(), "temp files left: {left:?}");
    let mut srv = spawn(dir.path(), port, &env);
    up(&base).await;
    let done = wait_done(&c, &url, 300).await;
    assert_eq!(done["state"], "done", "{done}");
    sigterm(&srv);
    exits_within(&mut srv, Duration::from_secs(10));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_half_sent_request_does_not_hold_up_shutdown() {
    let _turn = ONE_AT_A_TIME.lock().await;
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let hold = PortHold::new();
    let port = hold.port();
    let base = format!("http://127.0.0.1:{port}");
    let mut srv = spawn(dir.path(), port, &[("FACEGREET_SHUTDOWN_SECS", "1")]);
    up(&base).await;
    let mut s = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n")
        .unwrap();
    std::thread::sleep(Duration::from_millis(200));
    sigterm(&srv);
    let took = exits_within(&mut srv, Duration::from_secs(8));
    assert!(took < Duration::from_secs(4), "took {took:?}");
    drop(s);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_client_that_stops_mid_headers_or_goes_quiet_is_disconnected() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = facegreet::config::Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.path().to_path_buf(),
        workers: 1,
        demo: false,
        ..facegreet::config::Config::default()
    };
    cfg.timeouts.header = Duration::from_millis(300);
    cfg.timeouts.idle = Duration::from_millis(600);
    let srv = facegreet::serve::start(cfg).await.unwrap();
    for (what, bytes) in [
        (
            "half a request",
            &b"GET /healthz HTTP/1.1\r\nHost: x\r\n"[..],
        ),
        ("nothing at all", &b""[..]),
    ] {
        let mut s = tokio::net::TcpStream::connect(srv.addr).await.unwrap();
        s.write_all(bytes).await.unwrap();
        let t = Instant::now();
        let mut buf = Vec::new();
        let r = tokio::time::timeout(Duration::from_secs(5), s.read_to_end(&mut buf)).await;
        assert!(r.is_ok(), "{what}: still connected after 5 s");
        assert!(
            t.elapsed() < Duration::from_secs(3),
            "{what}: {:?}",
            t.elapsed()
        );
    }
    // A complete request on a kept-alive connection is answered, then the quiet connection closes.
    let mut s = tokio::net::TcpStream::connect(srv.addr).await.unwrap();
    s.write_all(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        .await
        .unwrap();
    let mut buf = vec![0u8; 4096];
    let n = s.read(&mut buf).await.unwrap();
    assert!(String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 200"));
    let mut rest = Vec::new();
    let r = tokio::time::timeout(Duration::from_secs(5), s.read_to_end(&mut rest)).await;
    assert!(r.is_ok(), "an idle keep-alive connection stays open");
    srv.shutdown().await.unwrap();
}
