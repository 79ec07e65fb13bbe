//! Admins write the catalogue (issue 14) on a running server: categories made, renamed (the old
//! link redirects), hidden and shown; a Cantonese message spoken from text by a job, given two
//! expression key frames, published, and used by a visitor; versions keep old greetings' movies.

mod common;

use common::{authed, client, csrf_of, json};
use facegreet::config::Config;
use facegreet::serve::start;
use std::time::{Duration, Instant};

fn config(dir: &std::path::Path) -> Config {
    Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.to_path_buf(),
        workers: 1,
        ..Config::default()
    }
}

/// A browser-like session: sign in through the form, keep the cookie.
async fn session(base: &str, cfg: &Config) -> (reqwest::Client, String) {
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    let _ = facegreet::app::admin::add(&store, "ed@example.com", "a long enough password").await;
    let c = client();
    let page = c
        .get(format!("{base}/admin/login"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let r = c
        .post(format!("{base}/admin/login"))
        .form(&[
            ("email", "ed@example.com"),
            ("password", "a long enough password"),
            ("csrf", &csrf_of(&page)),
        ])
        .send()
        .await
        .unwrap();
    let cookie = r.headers()["set-cookie"]
        .to_str()
        .unwrap()
        .split(';')
        .next()
        .unwrap()
        .to_string();
    (c, cookie)
}

async fn page(c: &reqwest::Client, cookie: &str, url: &str) -> String {
    c.get(url)
        .header("cookie", cookie)
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap()
}

async fn post_form(
    c: &reqwest::Client,
    cookie: &str,
    url: &str,
    fields: &[(&str, &str)],
) -> reqwest::Response {
    c.post(url)
        .header("cookie", cookie)
        .form(fields)
        .send()
        .await
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn categories_are_made_renamed_with_redirects_and_hidden() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let (c, cookie) = session(&base, &cfg).await;
    let list = page(&c, &cookie, &format!("{base}/admin/categories")).await;
    let csrf = csrf_of(&list);
    let r = post_form(
        &c,
        &cookie,
        &format!("{base}/admin/categories/new"),
        &[
            ("csrf", &csrf),
            ("slug", "graduation"),
            ("title", "Graduation"),
            ("blurb", "For the ones who made it"),
        ],
    )
    .await;
    assert_eq!(r.status(), 303);
    // A taken slug and a bad one are refused with the reason.
    let r = post_form(
        &c,
        &cookie,
        &format!("{base}/admin/categories/new"),
        &[("csrf", &csrf), ("slug", "graduation"), ("title", "Again")],
    )
    .await;
    assert_eq!(r.status(), 422);
    assert!(r.text().await.unwrap().contains("is taken"));
    let r = post_form(
        &c,
        &cookie,
        &format!("{base}/admin/categories/new"),
        &[("csrf", &csrf), ("slug", "No Spaces!"), ("title", "x")],
    )
    .await;
    assert_eq!(r.status(), 422);
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    let id = store
        .all_categories()
        .await
        .unwrap()
        .into_iter()
        .find(|c| c.slug == "graduation")
        .map(|c| c.id)
        .expect("graduation made");
    // Rename the slug: the old link redirects.
    let r = post_form(
        &c,
        &cookie,
        &format!("{base}/admin/categories/{id}/edit"),
        &[
            ("csrf", &csrf),
            ("slug", "grads"),
            ("title", "Graduation"),
            ("blurb", "Caps in the air"),
        ],
    )
    .await;
    assert_eq!(r.status(), 303);
    let r = client()
        .get(format!("{base}/categories/graduation?lang=en"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 308, "a permanent redirect");
    assert_eq!(r.headers()["location"], "/categories/grads?lang=en");
    assert_eq!(
        client()
            .get(format!("{base}/categories/grads"))
            .send()
            .await
            .unwrap()
            .status(),
        200
    );
    // Hidden: gone from the public list and its page; shown again.
    let r = post_form(
        &c,
        &cookie,
        &format!("{base}/admin/categories/{id}/hide"),
        &[("csrf", &csrf)],
    )
    .await;
    assert_eq!(r.status(), 303);
    // Gone from the public list within the page cache's second.
    let t = Instant::now();
    loop {
        let (_, cats) = json(&client(), &format!("{base}/api/v1/categories")).await;
        if !cats.to_string().contains("grads") {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(5), "still listed: {cats}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    assert_eq!(
        client()
            .get(format!("{base}/categories/grads"))
            .send()
            .await
            .unwrap()
            .status(),
        404
    );
    post_form(
        &c,
        &cookie,
        &format!("{base}/admin/categories/{id}/show"),
        &[("csrf", &csrf)],
    )
    .await;
    // Moving up puts it before the one above.
    post_form(
        &c,
        &cookie,
        &format!("{base}/admin/categories/{id}/up"),
        &[("csrf", &csrf)],
    )
    .await;
    // The public list follows within the page cache's second.
    let t = Instant::now();
    loop {
        let (_, cats) = json(&client(), &format!("{base}/api/v1/categories")).await;
        let slugs: Vec<String> = cats["categories"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["slug"].as_str().unwrap().to_string())
            .collect();
        let at = slugs.iter().position(|s| s == "grads").unwrap();
        if at == slugs.len() - 2 {
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "not moved up: {slugs:?}"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    // The pages' own forms: a message from text (numbers typed as text), then its key frames
    // as repeated rows (one blank row skipped).
    if espeak::available() {
        let r = post_form(
            &c,
            &cookie,
            &format!("{base}/admin/messages/text"),
            &[
                ("csrf", &csrf),
                ("category", "grads"),
                ("text", "Well done!"),
                ("voice", "gmw/en"),
                ("rate", "150"),
                ("pitch", "50"),
            ],
        )
        .await;
        assert_eq!(r.status(), 303);
        let speech = r.headers()["location"].to_str().unwrap().to_string();
        assert!(speech.starts_with("/admin/speech/"), "{speech}");
        let t = Instant::now();
        let msg = loop {
            let r = c
                .get(format!("{base}{speech}"))
                .header("cookie", &cookie)
                .send()
                .await
                .unwrap();
            if r.status() == 303 {
                break r.headers()["location"].to_str().unwrap().to_string();
            }
            assert!(t.elapsed() < Duration::from_secs(60));
            tokio::time::sleep(Duration::from_millis(200)).await;
        };
        let review = page(&c, &cookie, &format!("{base}{msg}")).await;
        assert!(
            review.contains("Well done!") && review.contains("<svg"),
            "{review}"
        );
        let body = format!(
            "csrf={csrf}&t=0&expression=surprise&intensity=0.6&ease=smooth&t=&expression=neutral&intensity=0.8&ease=smooth&t=1.0&expression=happiness&intensity=0.9&ease=hold"
        );
        let r = c
            .post(format!("{base}{msg}/keys"))
            .header("cookie", &cookie)
            .header("content-type", "application/x-www-form-urlencoded")
            .body(body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 303);
        let review = page(&c, &cookie, &format!("{base}{msg}")).await;
        assert!(review.contains("version 2"), "{review}");
        assert!(
            review.contains("value=\"1.00\""),
            "the second key is listed"
        );
        // A thumbnail for the category from this message and the first character.
        let mid = msg.trim_start_matches("/admin/messages/").to_string();
        let r = post_form(
            &c,
            &cookie,
            &format!("{base}/admin/categories/{id}/thumb"),
            &[("csrf", &csrf), ("message", &mid), ("character", "1")],
        )
        .await;
        assert_eq!(r.status(), 303);
        let t = Instant::now();
        loop {
            let (_, cats) = json(&client(), &format!("{base}/api/v1/categories")).await;
            let g = cats["categories"]
                .as_array()
                .unwrap()
                .iter()
                .find(|c| c["slug"] == "grads")
                .cloned()
                .unwrap();
            if g["thumbnail"].is_string() {
                break;
            }
            assert!(t.elapsed() < Duration::from_secs(120), "no thumbnail: {g}");
            tokio::time::sleep(Duration::from_millis(300)).await;
        }
    }
    let (_, audit) = json(
        &authed(&common::admin_token(&cfg, "ed@example.com").await),
        &format!("{base}/api/v1/admin/audit"),
    )
    .await;
    for a in [
        "category.create",
        "category.update",
        "category.hide",
        "category.show",
        "category.up",
    ] {
        assert!(audit.to_string().contains(a), "{a}");
    }
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cantonese_text_becomes_a_message_with_key_frames_and_versions_keep_old_movies() {
    if !espeak::available() {
        assert!(
            std::env::var_os("FACEGREET_REQUIRE_ESPEAK").is_none(),
            "eSpeak NG is required"
        );
        eprintln!("SKIPPED: eSpeak NG is not installed");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let c = authed(&common::admin_token(&cfg, "ed@example.com").await);
    let post = |url: String, body: serde_json::Value| {
        let c = c.clone();
        async move {
            let r = c.post(url).json(&body).send().await.unwrap();
            (
                r.status().as_u16(),
                r.json::<serde_json::Value>().await.unwrap_or_default(),
            )
        }
    };
    // Refusals first.
    for (body, why) in [
        (
            serde_json::json!({"category": "birthday", "text": "", "voice": "yue"}),
            "text",
        ),
        (
            serde_json::json!({"category": "birthday", "text": "hi", "voice": "klingon-ish"}),
            "not an eSpeak NG voice",
        ),
        (
            serde_json::json!({"category": "nope", "text": "hi", "voice": "yue"}),
            "no category",
        ),
        (
            serde_json::json!({"category": "birthday", "text": "hi", "voice": "yue", "rate": 1000}),
            "rate",
        ),
    ] {
        let (s, v) = post(format!("{base}/api/v1/admin/messages"), body).await;
        assert_eq!(s, 422, "{v}");
        assert!(v["error"].as_str().unwrap().contains(why), "{why}: {v}");
    }
    let (s, v) = post(
        format!("{base}/api/v1/admin/categories"),
        serde_json::json!({"slug": "graduation", "title": "Graduation"}),
    )
    .await;
    assert_eq!(s, 201, "{v}");
    let (s, v) = post(
        format!("{base}/api/v1/admin/messages"),
        serde_json::json!({"category": "graduation", "text": "恭喜你畢業！前程似錦！", "voice": "yue", "rate": 140, "pitch": 60}),
    )
    .await;
    assert_eq!(s, 202, "{v}");
    let status = v["status_url"].as_str().unwrap().to_string();
    let t = Instant::now();
    let id = loop {
        let (_, v) = json(&c, &status).await;
        if let Some(m) = v["message"].as_i64() {
            break m;
        }
        assert_ne!(v["state"], "failed", "{v}");
        assert!(t.elapsed() < Duration::from_secs(60), "{v}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let (_, m) = json(&c, &format!("{base}/api/v1/admin/messages/{id}")).await;
    assert_eq!(m["state"], "draft");
    assert_eq!(m["lang"], "yue");
    assert_eq!(m["origin"], "text");
    assert!(
        m["tracks"]["phonemes"]["phonemes"]
            .as_array()
            .unwrap()
            .len()
            > 10,
        "{m}"
    );
    assert_eq!(
        client()
            .get(m["voice"].as_str().unwrap())
            .send()
            .await
            .unwrap()
            .status(),
        200
    );
    // A draft is not on the public site.
    let (_, pub_msgs) = json(
        &client(),
        &format!("{base}/api/v1/messages?category=graduation"),
    )
    .await;
    assert_eq!(
        pub_msgs["messages"].as_array().unwrap().len(),
        0,
        "{pub_msgs}"
    );
    // Two key frames; a bad one is refused with its number.
    let (s, v) = post(
        format!("{base}/api/v1/admin/messages/{id}/keys"),
        serde_json::json!([{"t": 0.0, "expression": "surprise", "intensity": 0.7}, {"t": 99.0, "expression": "happiness", "intensity": 0.9}]),
    )
    .await;
    assert_eq!(s, 422, "{v}");
    assert!(v["error"].as_str().unwrap().contains("Key 2"), "{v}");
    let (s, v) = post(
        format!("{base}/api/v1/admin/messages/{id}/keys"),
        serde_json::json!([{"t": 0.0, "expression": "surprise", "intensity": 0.7}, {"t": 1.5, "expression": "happiness", "intensity": 0.9, "ease": "smooth"}]),
    )
    .await;
    assert_eq!(s, 200, "{v}");
    assert_eq!(v["version"], 2);
    let (_, m) = json(&c, &format!("{base}/api/v1/admin/messages/{id}")).await;
    assert_eq!(m["keys"].as_array().unwrap().len(), 2, "{m}");
    assert_eq!(m["tracks"]["expression"]["kind"], "keys");
    // Publish; a visitor finds it and makes a greeting.
    let (s, _) = post(
        format!("{base}/api/v1/admin/messages/{id}/publish"),
        serde_json::json!({}),
    )
    .await;
    assert_eq!(s, 200);
    let t = Instant::now();
    loop {
        let (_, pub_msgs) = json(
            &client(),
            &format!("{base}/api/v1/messages?category=graduation&lang=yue"),
        )
        .await;
        if pub_msgs["messages"][0]["id"] == id {
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "not listed: {pub_msgs}"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let (s, g1) = common::create(
        &client(),
        &base,
        serde_json::json!({"message_id": id, "character_id": 1, "format": "mobile"}),
    )
    .await;
    assert_eq!(s, 202, "{g1}");
    let g1 = common::wait_done(&client(), g1["status_url"].as_str().unwrap(), 180).await;
    assert_eq!(g1["state"], "done", "{g1}");
    // An edit (a preset) is version 3: the old greeting keeps its movie, a new one is new.
    let (s, v) = post(
        format!("{base}/api/v1/admin/messages/{id}/preset-smile-at-the-end"),
        serde_json::json!({}),
    )
    .await;
    assert_eq!(s, 200, "{v}");
    assert_eq!(v["version"], 3);
    let (s, g2) = common::create(
        &client(),
        &base,
        serde_json::json!({"message_id": id, "character_id": 1, "format": "mobile"}),
    )
    .await;
    assert_eq!(s, 202, "{g2}");
    let g2 = common::wait_done(&client(), g2["status_url"].as_str().unwrap(), 180).await;
    assert_eq!(g2["state"], "done", "{g2}");
    assert_ne!(
        g1["media"]["mp4"], g2["media"]["mp4"],
        "the new version is a new movie"
    );
    let (_, again) = json(
        &client(),
        &format!("{base}/api/v1/greetings/{}", g1["id"].as_str().unwrap()),
    )
    .await;
    assert_eq!(
        again["media"]["mp4"], g1["media"]["mp4"],
        "the old greeting keeps its movie"
    );
    assert_eq!(
        client()
            .get(again["media"]["mp4"].as_str().unwrap())
            .send()
            .await
            .unwrap()
            .status(),
        200
    );
    // The same greeting in English, grouped from the review page's form: visitors of either
    // are offered the other language; grouping two of one language is refused.
    let (_, v) = post(
        format!("{base}/api/v1/admin/messages"),
        serde_json::json!({"category": "graduation", "text": "Congratulations on graduating!", "voice": "en"}),
    )
    .await;
    let status = v["status_url"].as_str().unwrap().to_string();
    let en = loop {
        let (_, v) = json(&c, &status).await;
        if let Some(m) = v["message"].as_i64() {
            break m;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    post(
        format!("{base}/api/v1/admin/messages/{en}/publish"),
        serde_json::json!({}),
    )
    .await;
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    let who = facegreet::app::characters::Who {
        actor: "t".into(),
        address: String::new(),
    };
    facegreet::app::editorial::group(&store, &who, en, id)
        .await
        .unwrap();
    assert!(facegreet::app::editorial::group(&store, &who, en, en)
        .await
        .is_err());
    let page = common::text(&client(), &format!("{base}/greetings/new?message={id}")).await;
    assert!(
        page.contains(&format!("/greetings/new?message={en}")) && page.contains("Also in"),
        "{page}"
    );
    let page = common::text(&client(), &format!("{base}/greetings/new?message={en}")).await;
    assert!(
        page.contains(&format!("/greetings/new?message={id}")),
        "{page}"
    );
    // The category page filtered to English offers the Cantonese one beside it (the page
    // cache holds for a second).
    let t = Instant::now();
    loop {
        let page = common::text(&client(), &format!("{base}/categories/graduation?lang=en")).await;
        if page.contains("Also in")
            && page.contains(&format!("/greetings/new?message={id}\" lang=\"yue\""))
        {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(5), "{page}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    srv.shutdown().await.unwrap();

    // The CLI adds one too (published), straight on the data directory.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_facegreet"))
        .args([
            "message",
            "add",
            "--text",
            "Congratulations, graduate!",
            "--lang",
            "en",
            "--category",
            "graduation",
            "--publish",
            "--data-dir",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["state"], "published", "{v}");
    assert_eq!(v["lang"], "en");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_facegreet"))
        .args([
            "message",
            "add",
            "--text",
            "x",
            "--lang",
            "en",
            "--category",
            "nowhere",
            "--data-dir",
        ])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
