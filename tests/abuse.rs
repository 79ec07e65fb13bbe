//! The server under concurrency and deliberate abuse (issue 32), on a running server:
//! overlapping uploads each land whole under their own hash (or are refused) and leave no temp
//! file, a parallel burst of wrong passwords is slowed like a serial one and cannot lock out
//! the right password from elsewhere, slow bodies are cut off while the site keeps answering,
//! and the small holes (WWW-Authenticate, thumbnails that lie, multi-range, query errors).

mod common;

use common::{authed, client, csrf_of};
use facegreet::config::Config;
use facegreet::serve::start;
use sha2::{Digest, Sha256};
use std::path::Path;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

const EMAIL: &str = "ops@example.com";

/// One test of this file at a time: the sign-in burst's argon2 checks would otherwise share
/// the two cores with the test that times `/healthz`, and its figure would be theirs.
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());
const PASSWORD: &str = "a long enough password";

fn config(dir: &Path) -> Config {
    Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.to_path_buf(),
        workers: 1,
        demo: false,
        ..Config::default()
    }
}

fn sha(b: &[u8]) -> String {
    Sha256::digest(b)
        .iter()
        .map(|x| format!("{x:02x}"))
        .collect()
}

/// Temp files of uploads left in `data/tmp`.
fn upload_temps(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir.join("tmp"))
        .map(|rd| {
            rd.flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default()
}

/// A PNG of `w`×`h` whose pixels come from `seed` (noise: it does not compress, so a big one
/// takes a while to send).
fn png(w: u32, h: u32, seed: u64) -> Vec<u8> {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let img = image::RgbImage::from_fn(w, h, |_, _| {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let v = (x >> 33) as u32;
        image::Rgb([v as u8, (v >> 8) as u8, (v >> 16) as u8])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// Sign in through the form as a browser does; the cookie header value.
async fn session(base: &str) -> String {
    let r = sign_in_request(base, None, PASSWORD).await;
    assert_eq!(r.status(), 303, "signed in");
    r.headers()["set-cookie"]
        .to_str()
        .unwrap()
        .split(';')
        .next()
        .unwrap()
        .to_string()
}

/// A raw HTTP/1.1 request on its own connection, so that a test can stop half-way.
async fn raw_conn(addr: std::net::SocketAddr) -> tokio::net::TcpStream {
    tokio::net::TcpStream::connect(addr).await.unwrap()
}

async fn read_answer(s: &mut tokio::net::TcpStream, within: Duration) -> String {
    let mut buf = Vec::new();
    let _ = tokio::time::timeout(within, s.read_to_end(&mut buf)).await;
    String::from_utf8_lossy(&buf).to_string()
}

fn json_body(answer: &str) -> serde_json::Value {
    let body = answer.split("\r\n\r\n").nth(1).unwrap_or("");
    serde_json::from_str(body.trim()).unwrap_or(serde_json::Value::Null)
}

/// The stored media file of a key is the sent file, byte for byte, and hashes to its name.
fn assert_stored_whole(dir: &Path, key: &str, sent: &[u8]) {
    let path = dir.join("media").join(&key[..2]).join(key);
    let stored = std::fs::read(&path).unwrap_or_else(|e| panic!("{key}: {e}"));
    assert_eq!(stored.len(), sent.len(), "{key}: the stored file's size");
    let h = sha(&stored);
    assert!(key.starts_with(&h), "{key} holds bytes hashing to {h}");
    assert_eq!(h, sha(sent), "{key} is not the file sent");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn overlapping_uploads_are_each_stored_whole_or_refused_and_leave_no_temp_file() {
    let _one = SERIAL.lock().await;
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let token = common::admin_token(&cfg, EMAIL).await;
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    facegreet::app::admin::passwd(&store, EMAIL, PASSWORD)
        .await
        .unwrap();
    let cat = store
        .create_category("thanks", "Thanks", "")
        .await
        .unwrap()
        .unwrap();
    let api = authed(&token);
    let cookie = session(&base).await;
    let cats_page = client()
        .get(format!("{base}/admin/categories"))
        .header("cookie", &cookie)
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let csrf = csrf_of(&cats_page);

    // 1. The interleaved upload: half of a big picture, then a whole second one, then the rest.
    let big = png(1100, 1000, 99);
    assert!(
        big.len() > 3_000_000 && big.len() < 4 << 20,
        "{}",
        big.len()
    );
    let mut first = raw_conn(srv.addr).await;
    let head = format!(
        "POST /api/v1/admin/categories/{cat}/thumb HTTP/1.1\r\nhost: x\r\nauthorization: Bearer {token}\r\ncontent-type: image/png\r\ncontent-length: {}\r\nconnection: close\r\n\r\n",
        big.len()
    );
    first.write_all(head.as_bytes()).await.unwrap();
    let half = big.len() / 2;
    first.write_all(&big[..half]).await.unwrap();
    first.flush().await.unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let second = png(300, 200, 7);
    let r = api
        .post(format!("{base}/api/v1/admin/categories/{cat}/thumb"))
        .body(second.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let v: serde_json::Value = r.json().await.unwrap();
    assert_stored_whole(dir.path(), v["thumbnail"].as_str().unwrap(), &second);
    first.write_all(&big[half..]).await.unwrap();
    let answer = read_answer(&mut first, Duration::from_secs(30)).await;
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    let v = json_body(&answer);
    assert_stored_whole(dir.path(), v["thumbnail"].as_str().unwrap(), &big);

    // 2. Eight different pictures at once, four through the API and four through the form,
    // and four broken GLBs at once (each refused with its reason, not a 500).
    let mut tasks = Vec::new();
    for i in 0..8u64 {
        let body = png(200 + 40 * i as u32, 150 + 10 * i as u32, i);
        let (base, api, cookie, csrf) = (base.clone(), api.clone(), cookie.clone(), csrf.clone());
        tasks.push(tokio::spawn(async move {
            let r = if i % 2 == 0 {
                api.post(format!("{base}/api/v1/admin/categories/{cat}/thumb"))
                    .body(body.clone())
                    .send()
                    .await
                    .unwrap()
            } else {
                let part = reqwest::multipart::Part::bytes(body.clone())
                    .file_name(format!("t{i}.png"))
                    .mime_str("image/png")
                    .unwrap();
                client()
                    .post(format!(
                        "{base}/admin/categories/{cat}/thumb-upload?csrf={csrf}"
                    ))
                    .header("cookie", cookie)
                    .multipart(reqwest::multipart::Form::new().part("file", part))
                    .send()
                    .await
                    .unwrap()
            };
            (i, r.status().as_u16(), body)
        }));
    }
    let mut glbs = Vec::new();
    for i in 0..4 {
        let api = api.clone();
        let base = base.clone();
        glbs.push(tokio::spawn(async move {
            // A GLB header and a JSON chunk that describes no mesh.
            let json = format!("{{\"asset\":{{\"version\":\"2.0\"}},\"extras\":{i}}}    ");
            let json = &json[..json.len() / 4 * 4];
            let mut b = Vec::new();
            b.extend_from_slice(b"glTF");
            b.extend_from_slice(&2u32.to_le_bytes());
            b.extend_from_slice(&((12 + 8 + json.len()) as u32).to_le_bytes());
            b.extend_from_slice(&(json.len() as u32).to_le_bytes());
            b.extend_from_slice(b"JSON");
            b.extend_from_slice(json.as_bytes());
            let r = api
                .post(format!("{base}/api/v1/admin/characters?name=Head{i}"))
                .body(b)
                .send()
                .await
                .unwrap();
            let s = r.status().as_u16();
            (s, r.text().await.unwrap())
        }));
    }
    for t in tasks {
        let (i, status, body) = t.await.unwrap();
        // The API answers 200; the form redirects to the category list.
        assert!(status == 200 || status == 303, "upload {i}: {status}");
        let key = format!("{}.png", sha(&body));
        assert_stored_whole(dir.path(), &key, &body);
    }
    for g in glbs {
        let (s, text) = g.await.unwrap();
        assert_eq!(s, 422, "a broken GLB: {text}");
        assert!(
            !text.contains("No such file") && !text.contains("empty"),
            "{text}"
        );
    }

    // A text part of an upload form over 8 KB is refused (413) without being held: a 300 MB
    // `name` once added 595 MB to the server.
    let form = reqwest::multipart::Form::new()
        .text("name", "n".repeat(64 << 10))
        .part(
            "file",
            reqwest::multipart::Part::bytes(vec![0u8; 100]).file_name("x.glb"),
        );
    let r = client()
        .post(format!("{base}/admin/characters?csrf={csrf}"))
        .header("cookie", &cookie)
        .multipart(form)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 413);
    let page = r.text().await.unwrap();
    assert!(page.contains("over 8 KB"), "{page}");

    // 3. An upload cut off half-way, and one dropped while it is being checked.
    let mut cut = raw_conn(srv.addr).await;
    cut.write_all(head.as_bytes()).await.unwrap();
    cut.write_all(&big[..half]).await.unwrap();
    drop(cut);
    let mut dropped = raw_conn(srv.addr).await;
    dropped.write_all(head.as_bytes()).await.unwrap();
    dropped.write_all(&big).await.unwrap();
    drop(dropped);
    let t = Instant::now();
    loop {
        let left = upload_temps(dir.path());
        if left.is_empty() {
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "temp files left: {left:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    srv.shutdown().await.unwrap();
}

/// This process's resident memory (the server runs in it).
fn rss_mb() -> f64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap();
    let kb: f64 = s
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap();
    kb / 1024.0
}

/// The sign-in form posted from `from` (an `X-Forwarded-For` address behind the trusted
/// loopback proxy) with password `pw`.
async fn sign_in_request(base: &str, from: Option<&str>, pw: &str) -> reqwest::Response {
    let mut h = reqwest::header::HeaderMap::new();
    if let Some(ip) = from {
        h.insert("x-forwarded-for", ip.parse().unwrap());
    }
    let c = reqwest::Client::builder()
        .redirect(reqwest::redirect::Policy::none())
        .default_headers(h)
        .build()
        .unwrap();
    let page = common::text(&c, &format!("{base}/admin/login")).await;
    c.post(format!("{base}/admin/login"))
        .form(&[
            ("email", EMAIL),
            ("password", pw),
            ("csrf", &csrf_of(&page)),
        ])
        .send()
        .await
        .unwrap()
}

async fn sign_in_from(base: &str, from: Option<&str>, pw: &str) -> u16 {
    sign_in_request(base, from, pw).await.status().as_u16()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_parallel_burst_of_wrong_passwords_is_slowed_and_never_locks_out_the_right_one() {
    let _one = SERIAL.lock().await;
    let dir = tempfile::tempdir().unwrap();
    let cfg = Config {
        // Loopback is a trusted proxy, so a forwarded address stands for another visitor.
        trusted_proxies: vec!["127.0.0.1/32".parse().unwrap()],
        ..config(dir.path())
    };
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    facegreet::app::admin::add(&store, EMAIL, PASSWORD)
        .await
        .unwrap();
    // One right sign-in first: argon2's first allocations and the pages' are behind us.
    assert_eq!(sign_in_from(&base, Some("192.0.2.1"), PASSWORD).await, 303);
    let before = rss_mb();

    let attacker = "203.0.113.66";
    let burst: Vec<_> = (0..40)
        .map(|_| {
            let base = base.clone();
            tokio::spawn(
                async move { sign_in_from(&base, Some(attacker), "wrong password!").await },
            )
        })
        .collect();
    let mut statuses = Vec::new();
    for t in burst {
        statuses.push(t.await.unwrap());
    }
    let after = rss_mb();
    let states: std::collections::HashMap<String, i64> = store
        .login_states_for(EMAIL)
        .await
        .unwrap()
        .into_iter()
        .collect();
    let checked =
        states.get("failed").copied().unwrap_or(0) + states.get("pending").copied().unwrap_or(0);
    eprintln!("burst: {statuses:?}; states {states:?}; memory {before:.0} -> {after:.0} MB");
    assert!(checked <= 5, "{checked} password checks in the burst");
    assert_eq!(
        statuses.iter().filter(|s| **s == 401).count() as i64,
        checked
    );
    assert!(statuses.iter().filter(|s| **s == 429).count() >= 35);
    assert!(
        after - before < 100.0,
        "memory {before:.0} -> {after:.0} MB"
    );

    // Forty addresses at once (each new, so each gets a check): still two checks at a time,
    // in the same two blocks of memory; those that wait too long are told to try again.
    let spread: Vec<_> = (0..40)
        .map(|i| {
            let base = base.clone();
            tokio::spawn(async move {
                sign_in_from(&base, Some(&format!("198.18.0.{i}")), "wrong password!").await
            })
        })
        .collect();
    for t in spread {
        let s = t.await.unwrap();
        assert!(s == 401 || s == 429, "{s}");
    }
    let spread_after = rss_mb();
    assert!(
        spread_after - before < 100.0,
        "memory {before:.0} -> {spread_after:.0} MB after 40 addresses"
    );

    // The account's admin, from an address that has not failed, gets in at once.
    assert_eq!(
        sign_in_from(&base, Some("198.51.100.8"), PASSWORD).await,
        303
    );
    // The attacker's address waits out one delay (1 s after five failures): the 35 throttled
    // tries did not re-arm it (they counted as failures before, and it was 60 s).
    tokio::time::sleep(Duration::from_millis(2100)).await;
    assert_eq!(sign_in_from(&base, Some(attacker), PASSWORD).await, 303);

    // Failures spaced past each delay grow it (1, 2, 4 s); `facegreet admin unlock` forgives
    // them, and the right password gets in at once.
    for _ in 0..5 {
        assert_eq!(
            sign_in_from(&base, Some(attacker), "wrong again!!!").await,
            401
        );
    }
    for wait in [1100, 2100] {
        tokio::time::sleep(Duration::from_millis(wait)).await;
        assert_eq!(
            sign_in_from(&base, Some(attacker), "wrong again!!!").await,
            401
        );
    }
    assert_eq!(sign_in_from(&base, Some(attacker), PASSWORD).await, 429);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_facegreet"))
        .args(["admin", "unlock", EMAIL, "--data-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(sign_in_from(&base, Some(attacker), PASSWORD).await, 303);
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fifty_slow_bodies_are_cut_off_while_the_site_keeps_answering() {
    let _one = SERIAL.lock().await;
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(dir.path());
    cfg.timeouts.body_grace = Duration::from_secs(2);
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let c = client();
    // 50 clients: headers, then 1 byte every second of a 1000-byte form.
    let mut slow = Vec::new();
    for _ in 0..50 {
        let mut s = raw_conn(srv.addr).await;
        s.write_all(
            b"POST /admin/login HTTP/1.1\r\nhost: x\r\ncontent-type: application/x-www-form-urlencoded\r\ncontent-length: 1000\r\n\r\n",
        )
        .await
        .unwrap();
        slow.push(tokio::spawn(async move {
            let t = Instant::now();
            let mut buf = [0u8; 4096];
            let mut answer = Vec::new();
            loop {
                if s.write_all(b"a").await.is_err() {
                    break;
                }
                match tokio::time::timeout(Duration::from_secs(1), s.read(&mut buf)).await {
                    Ok(Ok(0)) | Ok(Err(_)) => break,
                    Ok(Ok(n)) => answer.extend_from_slice(&buf[..n]),
                    Err(_) => {}
                }
                if t.elapsed() > Duration::from_secs(30) {
                    break;
                }
            }
            (t.elapsed(), String::from_utf8_lossy(&answer).to_string())
        }));
    }
    let mut worst = Duration::ZERO;
    for _ in 0..20 {
        let t = Instant::now();
        let r = c.get(format!("{base}/healthz")).send().await.unwrap();
        assert_eq!(r.status(), 200);
        worst = worst.max(t.elapsed());
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    for s in slow {
        let (took, answer) = s.await.unwrap();
        assert!(
            took < Duration::from_secs(10),
            "a slow body held on for {took:?}"
        );
        assert!(
            answer.is_empty() || answer.starts_with("HTTP/1.1 400"),
            "{answer}"
        );
    }
    eprintln!("/healthz under 50 slow clients: worst {worst:?}");
    assert!(worst < Duration::from_millis(50), "healthz took {worst:?}");

    // Over the per-address cap: 503 at once, without reading the request.
    srv.shutdown().await.unwrap();
    let mut cfg = config(dir.path());
    cfg.timeouts.max_connections_per_ip = 3;
    let srv = start(cfg).await.unwrap();
    let mut held = Vec::new();
    for _ in 0..3 {
        held.push(raw_conn(srv.addr).await);
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    let mut over = raw_conn(srv.addr).await;
    let answer = read_answer(&mut over, Duration::from_secs(5)).await;
    assert!(answer.starts_with("HTTP/1.1 503"), "{answer}");
    drop(held);
    tokio::time::sleep(Duration::from_millis(200)).await;
    let r = client()
        .get(format!("http://{}/healthz", srv.addr))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200, "places are given back");
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_small_holes_are_closed() {
    let _one = SERIAL.lock().await;
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let c = client();

    // A 401 says how to authenticate.
    let r = c
        .get(format!("{base}/api/v1/admin/characters"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 401);
    assert_eq!(
        r.headers()["www-authenticate"],
        "Bearer realm=\"facegreet admin\""
    );
    assert!(r.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("application/json"));

    // An admin query string that does not parse is answered in JSON.
    let token = common::admin_token(&cfg, EMAIL).await;
    let api = authed(&token);
    let r = api
        .post(format!("{base}/api/v1/analyses?markers=maybe"))
        .body("x")
        .send()
        .await
        .unwrap();
    let ct = r.headers()["content-type"].to_str().unwrap().to_string();
    let s = r.status().as_u16();
    let text = r.text().await.unwrap();
    assert!((400..500).contains(&s), "{s} {text}");
    assert!(ct.starts_with("application/json"), "{ct}: {text}");

    // Thumbnails: each kind decoded whole; a good header before garbage is refused, and a
    // real JPEG and WebP are kept with their type.
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    let cat = store
        .create_category("thanks", "Thanks", "")
        .await
        .unwrap()
        .unwrap();
    let url = format!("{base}/api/v1/admin/categories/{cat}/thumb");
    let img = image::RgbImage::from_fn(240, 180, |x, y| image::Rgb([x as u8, y as u8, 90]));
    for (format, mime) in [
        (image::ImageFormat::Jpeg, "image/jpeg"),
        (image::ImageFormat::WebP, "image/webp"),
        (image::ImageFormat::Gif, "image/gif"),
        (image::ImageFormat::Png, "image/png"),
    ] {
        let mut good = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb8(img.clone())
            .write_to(&mut good, format)
            .unwrap();
        let good = good.into_inner();
        let mut lying = good[..good.len().min(64)].to_vec();
        lying.extend(std::iter::repeat_n(0x5a, 4000));
        let r = api.post(&url).body(lying).send().await.unwrap();
        let s = r.status().as_u16();
        assert_eq!(
            s,
            422,
            "{mime} header before garbage: {}",
            r.text().await.unwrap()
        );
        let r = api.post(&url).body(good.clone()).send().await.unwrap();
        assert_eq!(r.status(), 200, "{mime}");
        let v: serde_json::Value = r.json().await.unwrap();
        let key = v["thumbnail"].as_str().unwrap().to_string();
        assert!(!key.ends_with(".bin"), "{key}");
        let got = c.get(format!("{base}/media/{key}")).send().await.unwrap();
        assert_eq!(got.headers()["content-type"], mime, "{key}");
        // Several ranges: the whole file, 200 (it was 416).
        let r = c
            .get(format!("{base}/media/{key}"))
            .header("range", "bytes=0-9,20-29")
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        assert_eq!(r.bytes().await.unwrap().len(), good.len());
    }
    // A sign-in with a forged form token, and an analysis refused: both on record, with the
    // address they came from.
    let r = c
        .post(format!("{base}/admin/login"))
        .form(&[
            ("email", EMAIL),
            ("password", "whatever it is"),
            ("csrf", "1.forged"),
        ])
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 403);
    let r = api
        .post(format!("{base}/api/v1/analyses?lang=en"))
        .body(b"not an mp4 at all".to_vec())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    let audit = store.audit_log(None, 200).await.unwrap();
    for action in ["login.refused", "analysis.refused"] {
        let a = audit
            .iter()
            .find(|a| a.action == action)
            .unwrap_or_else(|| panic!("{action} is not in the audit log"));
        assert_eq!(a.address, "127.0.0.1", "{action}");
    }
    let refused = audit
        .iter()
        .filter(|a| a.action == "category.thumb_refused")
        .count();
    assert_eq!(refused, 4, "each refused picture is in the audit log");
    srv.shutdown().await.unwrap();
}
