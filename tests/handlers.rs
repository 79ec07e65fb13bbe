//! Routing, validation and errors through the real router with `tower::ServiceExt::oneshot`:
//! no socket, no render workers (jobs stay queued unless a test finishes them by hand).

use axum::body::Body;
use axum::http::{header, Request, StatusCode};
use axum::Router;
use facegreet::config::Config;
use facegreet::jobs::{Jobs, JobsConfig};
use facegreet::mail::{MailConfig, Outbox, Transport};
use facegreet::store::jobs::ClaimPolicy;
use facegreet::store::Store;
use facegreet::web::{self, AppState};
use serde_json::Value;
use std::sync::Arc;
use std::time::Duration;
use tower::ServiceExt;

struct TestApp {
    router: Router,
    store: Store,
    _dir: tempfile::TempDir,
}

async fn spawn_app(tune: impl FnOnce(&mut Config, &mut MailConfig)) -> TestApp {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = Config {
        data_dir: dir.path().to_path_buf(),
        ..Config::default()
    };
    let mut mail = MailConfig::from_env(&|_| None).unwrap();
    tune(&mut cfg, &mut mail);
    let store = Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    facegreet::demo::load(&store).await.unwrap();
    let jobs = Jobs::new(
        store.clone(),
        JobsConfig {
            lease: Duration::from_secs(10),
            max_attempts: 5,
            tmp: dir.path().join("tmp"),
            kinds: facegreet::jobs::SERVICE_KINDS.to_vec(),
        },
    );
    let transport = Transport::new(&mail, dir.path().join("outbox")).unwrap();
    let outbox = Outbox::new(store.clone(), mail, transport, "http://t".into());
    let (_stop, stopped) = tokio::sync::watch::channel(false);
    std::mem::forget(_stop);
    let state = AppState::new(
        store.clone(),
        jobs,
        outbox,
        "http://t".into(),
        &cfg,
        stopped,
    )
    .await
    .unwrap();
    TestApp {
        router: web::router(state),
        store,
        _dir: dir,
    }
}

struct Answer {
    status: StatusCode,
    headers: axum::http::HeaderMap,
    body: String,
    len: usize,
}

impl Answer {
    fn json(&self) -> Value {
        serde_json::from_str(&self.body).unwrap_or_else(|_| panic!("not JSON: {}", self.body))
    }
}

impl TestApp {
    async fn call(&self, req: Request<Body>) -> Answer {
        let r = self.router.clone().oneshot(req).await.unwrap();
        let status = r.status();
        let headers = r.headers().clone();
        let bytes = tokio::time::timeout(
            Duration::from_secs(10),
            axum::body::to_bytes(r.into_body(), usize::MAX),
        )
        .await
        .expect("the body ends")
        .unwrap();
        Answer {
            status,
            headers,
            body: String::from_utf8_lossy(&bytes).into_owned(),
            len: bytes.len(),
        }
    }

    async fn get(&self, uri: &str) -> Answer {
        self.call(Request::get(uri).body(Body::empty()).unwrap())
            .await
    }

    async fn post_json(&self, uri: &str, v: Value, key: Option<&str>) -> Answer {
        let mut b = Request::post(uri).header(header::CONTENT_TYPE, "application/json");
        if let Some(k) = key {
            b = b.header("idempotency-key", k);
        }
        self.call(b.body(Body::from(v.to_string())).unwrap()).await
    }

    async fn post_form(&self, uri: &str, form: &str, extra: &[(&str, &str)]) -> Answer {
        let mut b =
            Request::post(uri).header(header::CONTENT_TYPE, "application/x-www-form-urlencoded");
        for (k, v) in extra {
            b = b.header(*k, *v);
        }
        self.call(b.body(Body::from(form.to_string())).unwrap())
            .await
    }

    /// A greeting (its render stays queued: no workers here).
    async fn greeting(&self) -> String {
        let a = self
            .post_json(
                "/api/v1/greetings",
                serde_json::json!({"message_id": 1, "character_id": 1, "format": "mobile"}),
                None,
            )
            .await;
        assert_eq!(a.status, 202, "{}", a.body);
        a.json()["id"].as_str().unwrap().to_string()
    }

    async fn deliveries(&self, greeting: &str) -> usize {
        self.store.deliveries_of(greeting).await.unwrap().len()
    }
}

fn form_field(html: &str, name: &str) -> String {
    let at = html
        .find(&format!("name=\"{name}\" value=\""))
        .unwrap_or_else(|| panic!("no {name} field"));
    let rest = &html[at + name.len() + 15..];
    rest[..rest.find('"').unwrap()].to_string()
}

#[tokio::test]
async fn every_answer_carries_the_security_headers_and_pages_have_no_inline_script() {
    let app = spawn_app(|_, _| {}).await;
    for uri in [
        "/",
        "/api/v1/categories",
        "/nothing/here",
        "/api/v1/nothing",
    ] {
        let a = app.get(uri).await;
        let csp = a.headers[header::CONTENT_SECURITY_POLICY].to_str().unwrap();
        assert!(
            csp.contains("script-src 'self'") && !csp.contains("unsafe-inline"),
            "{csp}"
        );
        assert!(csp.contains("frame-ancestors 'none'"));
        assert_eq!(a.headers[header::X_CONTENT_TYPE_OPTIONS], "nosniff");
        assert!(a.headers.contains_key(header::REFERRER_POLICY));
    }
    let id = app.greeting().await;
    let page = app.get(&format!("/greetings/{id}")).await.body;
    assert!(
        !page.contains("onclick") && !page.contains("<script>"),
        "{page}"
    );
}

#[tokio::test]
async fn errors_are_html_on_pages_and_json_on_the_api_whatever_their_origin() {
    let app = spawn_app(|_, _| {}).await;
    let a = app.get("/api/v1/greetings/nope").await;
    assert_eq!(a.status, 404);
    assert!(a.json()["error"].as_str().unwrap().contains("nope"));
    let a = app.get("/greetings/nope").await;
    assert_eq!(a.status, 404);
    assert!(a.body.contains("<html") && a.body.contains("nope"));
    // A rejection from axum itself (bad JSON) is restyled too.
    let a = app
        .call(
            Request::post("/api/v1/greetings")
                .header(header::CONTENT_TYPE, "application/json")
                .body(Body::from("{nope"))
                .unwrap(),
        )
        .await;
    assert_eq!(a.status, 400);
    assert!(a.json()["error"].is_string());
}

#[tokio::test]
async fn oversize_bodies_answer_413_for_forms_and_json() {
    let app = spawn_app(|_, _| {}).await;
    let big = format!(
        "message_id=1&character_id=1&sender_name={}",
        "x".repeat(40_000)
    );
    let a = app.post_form("/greetings", &big, &[]).await;
    assert_eq!(a.status, 413, "{}", a.body);
    assert!(a.body.contains("<html"));
    // The unread rest of the body is still on the wire: the connection is not reused.
    assert_eq!(a.headers[header::CONNECTION], "close");
    let a = app
        .post_json(
            "/api/v1/greetings",
            serde_json::json!({"pad": "x".repeat(40_000)}),
            None,
        )
        .await;
    assert_eq!(a.status, 413);
    assert!(a.json()["error"].is_string());
    assert_eq!(a.headers[header::CONNECTION], "close");
}

#[tokio::test]
async fn the_page_cache_keys_on_decoded_values() {
    let app = spawn_app(|_, _| {}).await;
    // `x&` (encoded) is a language nobody speaks; `x` followed by another parameter is too,
    // but the two must not share a cache entry with each other or with the real filter.
    let a = app.get("/categories/birthday?lang=yue%26").await;
    let b = app.get("/categories/birthday?lang=yue&").await;
    assert!(!a.body.contains("生日快樂"), "{}", a.body);
    assert!(b.body.contains("生日快樂"));
    let a = app
        .get("/api/v1/messages?category=birthday%26lang%3Dyue")
        .await;
    assert_eq!(a.status, 404);
    let b = app.get("/api/v1/messages?category=birthday&lang=yue").await;
    assert_eq!(b.json()["messages"].as_array().unwrap().len(), 1);
}

#[tokio::test]
async fn media_ignores_invalid_ranges_and_honours_if_range() {
    let app = spawn_app(|_, _| {}).await;
    let m = app.store.message(1).await.unwrap().unwrap();
    let uri = format!("/media/{}", m.voice_key);
    let etag = format!("\"{}\"", m.voice_key);
    let range = |v: &'static str| Request::get(&uri).header(header::RANGE, v);
    let a = app
        .call(range("bytes=0-9").body(Body::empty()).unwrap())
        .await;
    assert_eq!(a.status, 206);
    assert_eq!(a.headers[header::ETAG], etag.as_str());
    for bad in ["bytes=abc", "items=0-5", "bytes=9-1"] {
        let a = app.call(range(bad).body(Body::empty()).unwrap()).await;
        assert_eq!(a.status, 200, "{bad}");
    }
    let a = app
        .call(
            range("bytes=0-9")
                .header(header::IF_RANGE, "\"stale\"")
                .body(Body::empty())
                .unwrap(),
        )
        .await;
    assert_eq!(a.status, 200, "a stale If-Range gets the whole file");
    let a = app
        .call(
            range("bytes=0-9")
                .header(header::IF_RANGE, etag.as_str())
                .body(Body::empty())
                .unwrap(),
        )
        .await;
    assert_eq!(a.status, 206);
    assert_eq!(a.len, 10);
}

#[tokio::test]
async fn names_that_pose_as_a_sender_are_refused() {
    let app = spawn_app(|_, _| {}).await;
    let id = app.greeting().await;
    for bad in [
        "PayPal <security@paypal.com>",
        "=?utf-8?q?Sam=0D=0ABcc:_x@y.z?=",
        "a@b.c",
    ] {
        let a = app
            .post_json(
                &format!("/api/v1/greetings/{id}/send"),
                serde_json::json!({"to": ["mei@example.org"], "from_name": bad}),
                None,
            )
            .await;
        assert_eq!(a.status, 422, "{bad}: {}", a.body);
    }
    assert_eq!(app.deliveries(&id).await, 0);
    let a = app
        .post_json(
            "/api/v1/greetings",
            serde_json::json!({"message_id": 1, "character_id": 1, "sender_name": "x <y@z.w>"}),
            None,
        )
        .await;
    assert_eq!(a.status, 422);
}

#[tokio::test]
async fn a_send_over_the_daily_limit_queues_nothing_and_its_repeat_is_not_accepted() {
    let app = spawn_app(|_, m| m.per_ip_day = 3).await;
    let id = app.greeting().await;
    let url = format!("/api/v1/greetings/{id}/send");
    let a = app
        .post_json(
            &url,
            serde_json::json!({"to": ["a@x.org", "b@x.org"]}),
            Some("k1"),
        )
        .await;
    assert_eq!(a.status, 202);
    // Two more would make four: none is queued.
    let body = serde_json::json!({"to": ["c@x.org", "d@x.org"]});
    let a = app.post_json(&url, body.clone(), Some("k2")).await;
    assert_eq!(a.status, 429, "{}", a.body);
    assert!(a.json()["error"]
        .as_str()
        .unwrap()
        .contains("nothing was sent"));
    assert_eq!(app.deliveries(&id).await, 2);
    // The same refused request again: still refused, never 202.
    let a = app.post_json(&url, body, Some("k2")).await;
    assert_eq!(a.status, 429);
    // The accepted one again: the same deliveries, nothing new.
    let a = app
        .post_json(
            &url,
            serde_json::json!({"to": ["a@x.org", "b@x.org"]}),
            Some("k1"),
        )
        .await;
    assert_eq!(a.status, 202);
    assert_eq!(a.json()["delivery_ids"].as_array().unwrap().len(), 2);
    assert_eq!(app.deliveries(&id).await, 2);
    // Its key with another body is a mistake the client should hear about.
    let a = app
        .post_json(&url, serde_json::json!({"to": ["e@x.org"]}), Some("k1"))
        .await;
    assert_eq!(a.status, 422);
}

#[tokio::test]
async fn recipients_are_deduplicated_and_long_idempotency_keys_refused() {
    let app = spawn_app(|_, _| {}).await;
    let id = app.greeting().await;
    let url = format!("/api/v1/greetings/{id}/send");
    let a = app
        .post_json(
            &url,
            serde_json::json!({"to": ["a@x.org", "b@x.org", "A@X.org"]}),
            None,
        )
        .await;
    assert_eq!(a.status, 202);
    assert_eq!(a.json()["delivery_ids"].as_array().unwrap().len(), 2);
    let long = "k".repeat(101);
    for _ in 0..3 {
        let a = app
            .post_json(&url, serde_json::json!({"to": ["z@x.org"]}), Some(&long))
            .await;
        assert_eq!(a.status, 400, "{}", a.body);
    }
    assert_eq!(app.deliveries(&id).await, 2);
}

#[tokio::test]
async fn a_refused_form_keeps_its_nonce_so_a_resubmit_mails_nobody_twice() {
    let app = spawn_app(|_, m| m.per_recipient_day = 1).await;
    let id = app.greeting().await;
    let page = app.get(&format!("/greetings/{id}")).await.body;
    let (csrf, nonce) = (form_field(&page, "csrf"), form_field(&page, "nonce"));
    let send = |to: &str| format!("to={to}&from_name=Sam&csrf={csrf}&nonce={nonce}");
    let url = format!("/greetings/{id}/send");
    let a = app.post_form(&url, &send("a%40x.org"), &[]).await;
    assert_eq!(a.status, 303, "{}", a.body);
    // A second greeting to the same address today is over the limit: the page again, same nonce.
    let id2 = app.greeting().await;
    let page2 = app.get(&format!("/greetings/{id2}")).await.body;
    let (csrf2, nonce2) = (form_field(&page2, "csrf"), form_field(&page2, "nonce"));
    let body = format!("to=a%40x.org%2C+b%40x.org&csrf={csrf2}&nonce={nonce2}");
    let a = app
        .post_form(&format!("/greetings/{id2}/send"), &body, &[])
        .await;
    assert_eq!(a.status, 429);
    assert_eq!(form_field(&a.body, "nonce"), nonce2);
    assert_eq!(app.deliveries(&id2).await, 0, "all or nothing");
    // Resubmitting the first form does not mail again.
    let a = app.post_form(&url, &send("a%40x.org"), &[]).await;
    assert_eq!(a.status, 303);
    assert_eq!(app.deliveries(&id).await, 1);
}

#[tokio::test]
async fn forms_need_a_fresh_token_from_this_site() {
    let app = spawn_app(|_, _| {}).await;
    let id = app.greeting().await;
    let page = app.get(&format!("/greetings/{id}")).await.body;
    let csrf = form_field(&page, "csrf");
    let url = format!("/greetings/{id}/send");
    let a = app.post_form(&url, "to=a%40x.org&csrf=1.abc", &[]).await;
    assert_eq!(a.status, 403);
    let body = format!("to=a%40x.org&csrf={csrf}");
    let a = app
        .post_form(
            &url,
            &body,
            &[("origin", "https://evil.example"), ("host", "t")],
        )
        .await;
    assert_eq!(a.status, 403);
    // Retry needs its token as well.
    let a = app
        .post_form(&format!("/greetings/{id}/retry"), "", &[])
        .await;
    assert_eq!(a.status, 400);
    let a = app
        .post_form(&format!("/greetings/{id}/retry"), "csrf=0.x", &[])
        .await;
    assert_eq!(a.status, 403);
}

/// Finish a greeting's render by hand (no workers here).
async fn finish(app: &TestApp) {
    let policy = ClaimPolicy {
        kinds: vec![facegreet::domain::JobKind::Render],
        lease: Duration::from_secs(10),
        max_attempts: 5,
    };
    while let Some(j) = app.store.claim("test:1:x", &policy).await.unwrap() {
        assert!(app
            .store
            .finish_render(j.id, "test:1:x", None, None, None)
            .await
            .unwrap());
    }
}

#[tokio::test]
async fn an_event_stream_ends_after_the_final_state_and_streams_are_capped() {
    let app = spawn_app(|_, _| {}).await;
    let id = app.greeting().await;
    finish(&app).await;
    let a = app.get(&format!("/greetings/{id}/events")).await;
    assert_eq!(a.status, 200);
    assert!(a.body.contains("\"state\":\"done\""), "{}", a.body);
    // Open streams count against the client: the ninth is refused.
    let id2 = app.greeting().await;
    let mut open = Vec::new();
    for _ in 0..facegreet::web::limits::STREAMS_PER_CLIENT {
        let r = app
            .router
            .clone()
            .oneshot(
                Request::get(format!("/greetings/{id2}/events"))
                    .body(Body::empty())
                    .unwrap(),
            )
            .await
            .unwrap();
        assert_eq!(r.status(), 200);
        open.push(r);
    }
    let a = app.get(&format!("/greetings/{id2}/events")).await;
    assert_eq!(a.status, 429);
    drop(open);
    let r = app
        .router
        .clone()
        .oneshot(
            Request::get(format!("/greetings/{id2}/events"))
                .body(Body::empty())
                .unwrap(),
        )
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
}

#[tokio::test]
async fn forwarded_for_counts_only_behind_a_trusted_proxy() {
    use axum::extract::ConnectInfo;
    let create = |ip: &str| {
        let mut r = Request::post("/api/v1/greetings")
            .header(header::CONTENT_TYPE, "application/json")
            .header("x-forwarded-for", ip)
            .body(Body::from(
                serde_json::json!({"message_id": 1, "character_id": 1}).to_string(),
            ))
            .unwrap();
        r.extensions_mut()
            .insert(ConnectInfo(std::net::SocketAddr::from((
                [10, 0, 0, 2],
                999,
            ))));
        r
    };
    // Untrusted: every client behind the proxy shares its limit.
    let app = spawn_app(|c, _| c.create_per_minute = 2).await;
    let codes: Vec<u16> = futures(&app, (0..3).map(|i| create(&format!("198.51.100.{i}")))).await;
    assert_eq!(codes, [202, 202, 429]);
    // Trusted: each client has its own.
    let app = spawn_app(|c, _| {
        c.create_per_minute = 2;
        c.trusted_proxies = facegreet::config::parse_proxies("10.0.0.0/8").unwrap();
    })
    .await;
    let codes: Vec<u16> = futures(&app, (0..3).map(|i| create(&format!("198.51.100.{i}")))).await;
    assert_eq!(codes, [202, 202, 202]);
}

async fn futures(app: &TestApp, reqs: impl Iterator<Item = Request<Body>>) -> Vec<u16> {
    let mut out = Vec::new();
    for r in reqs {
        out.push(app.call(r).await.status.as_u16());
    }
    out
}

#[tokio::test]
async fn a_new_character_version_is_picked_up_without_a_restart() {
    let app = spawn_app(|_, _| {}).await;
    let c = app.store.character(1).await.unwrap().unwrap();
    let heads = facegreet::jobs::HeadCache::new(app.store.clone(), 4);
    let a = heads.get(&c).await.unwrap();
    assert_eq!(heads.cached_versions(1), vec![c.version]);
    let v = app
        .store
        .update_character_head(1, &c.head_source, None, c.triangles)
        .await
        .unwrap();
    let c2 = app.store.character(1).await.unwrap().unwrap();
    assert_eq!(c2.version, v);
    let b = heads.get(&c2).await.unwrap();
    assert!(!Arc::ptr_eq(&a, &b), "a new version loads a new head");
    assert_eq!(heads.cached_versions(1), vec![v]);
    // And its renders are new work, not the old movie.
    let m = app.store.message(1).await.unwrap().unwrap();
    let f = facegreet::domain::RenderFormat::Pc;
    assert_ne!(
        Store::content_key(&c, &m, f),
        Store::content_key(&c2, &m, f)
    );
}

#[tokio::test]
async fn unreferenced_media_is_collected_and_referenced_media_never() {
    let app = spawn_app(|_, _| {}).await;
    let orphan = app
        .store
        .put_media(b"left by a failed job".to_vec(), "image/png")
        .await
        .unwrap();
    let voice = app.store.message(1).await.unwrap().unwrap().voice_key;
    // Inside the grace period nothing goes.
    assert_eq!(
        app.store
            .collect_garbage(Duration::from_secs(3600))
            .await
            .unwrap(),
        0
    );
    tokio::time::sleep(Duration::from_millis(1100)).await;
    let n = app.store.collect_garbage(Duration::ZERO).await.unwrap();
    assert_eq!(n, 1);
    assert!(!app.store.media_path(&orphan).exists());
    assert!(app.store.media_path(&voice).exists());
    assert!(app.get(&format!("/media/{voice}")).await.status == 200);
}

/// Files that only JSON columns or prefixed sources point at (an uploaded character's file
/// and its fit, an analysis's clip and results) are never collected.
#[tokio::test]
async fn referenced_media_of_every_kind_survives_collection() {
    let app = spawn_app(|_, _| {}).await;
    let put = |b: &'static [u8], mime: &'static str| {
        let st = app.store.clone();
        async move { st.put_media(b.to_vec(), mime).await.unwrap() }
    };
    let file = put(b"an uploaded head", "model/gltf-binary").await;
    let sheet = put(b"a contact sheet", "image/png").await;
    let clip = put(b"a performer clip", "video/mp4").await;
    let overlay = put(b"an overlay", "video/mp4").await;
    let orphan = put(b"nobody's", "image/png").await;
    let id = app
        .store
        .add_upload(&facegreet::store::uploads::NewUpload {
            name: "Up",
            licence: "CC0",
            attribution: "x",
            head: facegreet::domain::HeadSource::Upload(file.clone()),
            landmarks: "{}",
            report: "{}",
            triangles: 1,
        })
        .await
        .unwrap();
    let job = app.store.queue_fit(id, "fit:test").await.unwrap();
    let _ = job;
    app.store
        .test_set_fit(id, &serde_json::json!({"sheet": sheet}).to_string())
        .await
        .unwrap();
    let a = app
        .store
        .create_analysis(&clip, "", "", false)
        .await
        .unwrap();
    app.store
        .test_set_analysis_result(
            &a,
            &serde_json::json!({"overlay": overlay, "frames": 3}).to_string(),
        )
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(1100)).await;
    let n = app.store.collect_garbage(Duration::ZERO).await.unwrap();
    assert_eq!(n, 1, "only the orphan goes");
    assert!(!app.store.media_path(&orphan).exists());
    for k in [&file, &sheet, &clip, &overlay] {
        assert!(app.store.media_path(k).exists(), "{k} was collected");
    }
}
