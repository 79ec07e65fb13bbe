//! Helpers shared by the integration tests that talk to a running server.
#![allow(dead_code)]

use serde_json::Value;
use std::time::{Duration, Instant};

/// The server's log in the test's captured output, shown when a test fails: a 5xx logs its
/// cause there and nowhere else (a 500 on an upload once failed a run with no trace of why).
pub(crate) fn trace() {
    let _ = tracing_subscriber::fmt()
        .with_test_writer()
        .with_env_filter(tracing_subscriber::EnvFilter::new("warn,facegreet=info"))
        .try_init();
}

/// A loopback port held for the whole test by a bound socket that never listens. Connections
/// to it are refused (a server that is "down"), yet no other socket in the run can take it while
/// its server is stopped or not yet up. A port that was free when picked was once taken by
/// another test before a restarted SMTP server came up (CI, stop 23). Both this socket and the
/// server's (aiosmtpd's, tokio's) set SO_REUSEADDR, which Linux allows while only one listens.
pub(crate) struct PortHold(socket2::Socket);

impl PortHold {
    pub(crate) fn new() -> PortHold {
        use socket2::{Domain, Socket, Type};
        let s = Socket::new(Domain::IPV4, Type::STREAM, None).unwrap();
        s.set_reuse_address(true).unwrap();
        let any: std::net::SocketAddr = "127.0.0.1:0".parse().unwrap();
        s.bind(&any.into()).unwrap();
        PortHold(s)
    }

    pub(crate) fn port(&self) -> u16 {
        self.0.local_addr().unwrap().as_socket().unwrap().port()
    }
}

pub(crate) fn client() -> reqwest::Client {
    reqwest::Client::builder()
        .redirect(reqwest::redirect::Policy::none())
        .build()
        .unwrap()
}

pub(crate) async fn json(c: &reqwest::Client, url: &str) -> (u16, Value) {
    let r = c.get(url).send().await.unwrap();
    let s = r.status().as_u16();
    (s, r.json().await.unwrap())
}

/// POST JSON (with an optional `Idempotency-Key`); status and JSON answer.
pub(crate) async fn post(
    c: &reqwest::Client,
    url: &str,
    body: Value,
    key: Option<&str>,
) -> (u16, Value) {
    let mut r = c.post(url).json(&body);
    if let Some(k) = key {
        r = r.header("Idempotency-Key", k);
    }
    let r = r.send().await.unwrap();
    let s = r.status().as_u16();
    (s, r.json().await.unwrap())
}

/// Create a greeting through the API.
pub(crate) async fn create(c: &reqwest::Client, base: &str, body: Value) -> (u16, Value) {
    post(c, &format!("{base}/api/v1/greetings"), body, None).await
}

/// A page's HTML.
pub(crate) async fn text(c: &reqwest::Client, url: &str) -> String {
    c.get(url).send().await.unwrap().text().await.unwrap()
}

/// Distinct colours in a picture: a rendered page or mail is hundreds, a blank one a few.
pub(crate) fn colours(f: &raster::Frame) -> usize {
    let mut v: Vec<u32> = f
        .rgba
        .chunks(4)
        .map(|p| u32::from_le_bytes([p[0], p[1], p[2], 0]))
        .collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

pub(crate) async fn wait_done(c: &reqwest::Client, url: &str, secs: u64) -> Value {
    let t = Instant::now();
    loop {
        let (s, v) = json(c, url).await;
        assert_eq!(s, 200, "{v}");
        if v["state"] == "done" || v["state"] == "failed" {
            return v;
        }
        assert!(
            t.elapsed() < Duration::from_secs(secs),
            "not done after {secs} s: {v}"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

pub(crate) async fn message_id(c: &reqwest::Client, base: &str, category: &str, lang: &str) -> i64 {
    let (_, v) = json(
        c,
        &format!("{base}/api/v1/messages?category={category}&lang={lang}"),
    )
    .await;
    v["messages"][0]["id"].as_i64().expect("a message")
}

/// An admin and a token for the JSON admin API, made on the server's database (as the CLI
/// does).
pub(crate) async fn admin_token(cfg: &facegreet::config::Config, email: &str) -> String {
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    let _ = facegreet::app::admin::add(&store, email, "a long enough password").await;
    facegreet::app::admin::new_token(&store, email, "tests")
        .await
        .unwrap()
        .1
}

/// A client that sends `Authorization: Bearer token` with every request.
pub(crate) fn authed(token: &str) -> reqwest::Client {
    let mut h = reqwest::header::HeaderMap::new();
    h.insert(
        reqwest::header::AUTHORIZATION,
        format!("Bearer {token}").parse().unwrap(),
    );
    reqwest::Client::builder()
        .redirect(reqwest::redirect::Policy::none())
        .default_headers(h)
        .build()
        .unwrap()
}

/// The hidden CSRF token of the first form on a page.
pub(crate) fn csrf_of(html: &str) -> String {
    let at = html.find("name=\"csrf\" value=\"").expect("a csrf field");
    let rest = &html[at + 19..];
    rest[..rest.find('"').unwrap()].to_string()
}
