//! The admin area on a running server (issue 11): the door (sign-in, sessions, CSRF, delays,
//! the audit log, tokens) and a character's way from a third-party file to the gallery.

mod common;

use common::{authed, client, csrf_of, json};
use facegreet::config::Config;
use facegreet::serve::start;
use std::io::Write;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const PASSWORD: &str = "correct horse battery staple";

fn config(dir: &std::path::Path) -> Config {
    Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.to_path_buf(),
        workers: 1,
        demo: true,
        // Loopback is a trusted proxy, so a forwarded address stands for another visitor.
        trusted_proxies: vec!["127.0.0.1/32".parse().unwrap()],
        ..Config::default()
    }
}

/// `facegreet admin add EMAIL` with the password on stdin, as a script would.
fn cli_add(dir: &std::path::Path, email: &str, password: &str) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_facegreet"))
        .args(["admin", "add", email, "--data-dir"])
        .arg(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    writeln!(child.stdin.take().unwrap(), "{password}").unwrap();
    child.wait_with_output().unwrap()
}

fn session_cookie(r: &reqwest::Response) -> Option<String> {
    r.headers()
        .get_all("set-cookie")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .find(|v| v.starts_with("fg_admin="))
        .map(str::to_string)
}

/// Sign in through the form; the session cookie's value.
async fn sign_in(c: &reqwest::Client, base: &str, email: &str, pw: &str) -> (u16, Option<String>) {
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
            ("email", email),
            ("password", pw),
            ("csrf", &csrf_of(&page)),
            ("next", "/admin"),
        ])
        .send()
        .await
        .unwrap();
    let status = r.status().as_u16();
    let cookie = session_cookie(&r).map(|c| {
        c.trim_start_matches("fg_admin=")
            .split(';')
            .next()
            .unwrap_or("")
            .to_string()
    });
    (status, cookie)
}

fn with_cookie(c: &reqwest::Client, url: &str, cookie: &str) -> reqwest::RequestBuilder {
    c.get(url).header("cookie", format!("fg_admin={cookie}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_admin_area_is_shut_without_a_session_and_signing_in_is_guarded() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = config(dir.path());
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let c = client();

    // No admin yet: the area says how to make one; there is no default password.
    let r = c.get(format!("{base}/admin")).send().await.unwrap();
    assert_eq!(r.status(), 303);
    assert_eq!(r.headers()["location"], "/admin/login?next=/admin");
    let page = c
        .get(format!("{base}/admin/login"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(page.contains("facegreet admin add"), "{page}");
    for pw in ["admin", "password", "facegreet", ""] {
        assert_eq!(sign_in(&c, &base, "admin@localhost", pw).await.0, 401);
    }

    // Every admin page without a session → the sign-in page; every JSON route → 401.
    for path in [
        "/admin",
        "/admin/audit",
        "/admin/characters/1",
        "/admin/characters/1/preview.png",
        "/admin/characters/1/views/front.png",
        "/admin/anything",
    ] {
        let r = c.get(format!("{base}{path}")).send().await.unwrap();
        assert_eq!(r.status(), 303, "{path}");
        assert!(r.headers()["location"]
            .to_str()
            .unwrap()
            .starts_with("/admin/login"));
    }
    for path in [
        "/admin/logout",
        "/admin/characters",
        "/admin/characters/1/fit",
    ] {
        let r = c.post(format!("{base}{path}")).send().await.unwrap();
        assert_eq!(r.status(), 303, "POST {path}");
    }
    for path in [
        "/api/v1/admin/characters",
        "/api/v1/admin/audit",
        "/api/v1/admin/characters/1",
        "/api/v1/analyses/x",
    ] {
        let (s, v) = json(&c, &format!("{base}{path}")).await;
        assert_eq!(s, 401, "{path}: {v}");
    }
    let r = c
        .get(format!("{base}/api/v1/admin/characters"))
        .header(
            "authorization",
            "Bearer fgt_0000000000000000000000000000000000000000000000000000000000000000",
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 401, "a made-up token");

    // The first admin, by the CLI; a short password is refused.
    let out = cli_add(dir.path(), "ops@example.com", "short");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("12 characters"));
    let out = cli_add(dir.path(), "ops@example.com", PASSWORD);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // A session id planted before sign-in is never promoted.
    let planted = "ab".repeat(32);
    let (s, cookie) = sign_in(&c, &base, "OPS@example.com", PASSWORD).await;
    assert_eq!(s, 303);
    let cookie = cookie.expect("a session cookie");
    assert_ne!(cookie, planted);
    let r = with_cookie(&c, &format!("{base}/admin"), &planted)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 303, "the planted id is not a session");
    let r = with_cookie(&c, &format!("{base}/admin"), &cookie)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert_eq!(r.headers()["cache-control"], "no-store");
    let home = r.text().await.unwrap();
    assert!(home.contains("Add a character"), "{home}");

    // The cookie: HttpOnly, SameSite=Lax, not Secure on plain http.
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
            ("email", "ops@example.com"),
            ("password", PASSWORD),
            ("csrf", &csrf_of(&page)),
        ])
        .send()
        .await
        .unwrap();
    let set = session_cookie(&r).unwrap();
    assert!(
        set.contains("HttpOnly") && set.contains("SameSite=Lax"),
        "{set}"
    );
    assert!(!set.contains("Secure"), "{set}");
    let second = set
        .trim_start_matches("fg_admin=")
        .split(';')
        .next()
        .unwrap()
        .to_string();
    assert_ne!(second, cookie, "a new id at every sign-in");

    // A forged CSRF token → 403, and nothing happens.
    let r = c
        .post(format!("{base}/admin/logout"))
        .header("cookie", format!("fg_admin={cookie}"))
        .form(&[("csrf", "9999999999.forged")])
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 403);
    // A token from another session does not work for this one either.
    let other_page = with_cookie(&c, &format!("{base}/admin"), &second)
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let r = c
        .post(format!("{base}/admin/logout"))
        .header("cookie", format!("fg_admin={cookie}"))
        .form(&[("csrf", csrf_of(&other_page).as_str())])
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 403);
    assert_eq!(
        with_cookie(&c, &format!("{base}/admin"), &cookie)
            .send()
            .await
            .unwrap()
            .status(),
        200
    );

    // Sign out everywhere ends both sessions.
    let r = c
        .post(format!("{base}/admin/logout-everywhere"))
        .header("cookie", format!("fg_admin={cookie}"))
        .form(&[("csrf", csrf_of(&home).as_str())])
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 303);
    for k in [&cookie, &second] {
        let r = with_cookie(&c, &format!("{base}/admin"), k)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 303, "ended");
    }

    // 50 wrong passwords from one address: slowed down (429) after five, and all recorded.
    let t = Instant::now();
    let mut statuses = Vec::new();
    for _ in 0..50 {
        statuses.push(
            sign_in(&c, &base, "ops@example.com", "wrong password 123")
                .await
                .0,
        );
    }
    assert!(statuses[..5].iter().all(|s| *s == 401), "{statuses:?}");
    let throttled = statuses.iter().filter(|s| **s == 429).count();
    assert!(throttled >= 40, "{throttled} of 50 slowed: {statuses:?}");
    // The right password is refused too while the delay runs.
    assert_eq!(sign_in(&c, &base, "ops@example.com", PASSWORD).await.0, 429);
    eprintln!("50 wrong passwords took {:?}", t.elapsed());
    let store = facegreet::store::Store::open(&cfg.database_url(), &cfg.data_dir)
        .await
        .unwrap();
    let (attempts, ok) = store.login_attempts_for("ops@example.com").await.unwrap();
    assert!(attempts >= 53, "{attempts} attempts recorded");
    assert_eq!(ok, 2);

    // The audit log shows it, to a signed-in admin (from another address: the delay is per
    // address and per account, so a second admin signs in).
    let out = cli_add(dir.path(), "second@example.com", PASSWORD);
    assert!(out.status.success());
    let mut h = reqwest::header::HeaderMap::new();
    h.insert("x-forwarded-for", "198.51.100.4".parse().unwrap());
    let elsewhere = reqwest::Client::builder()
        .redirect(reqwest::redirect::Policy::none())
        .default_headers(h)
        .build()
        .unwrap();
    let (s, k) = sign_in(&elsewhere, &base, "second@example.com", PASSWORD).await;
    assert_eq!(s, 303);
    let audit = with_cookie(&c, &format!("{base}/admin/audit"), &k.unwrap())
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    for what in [
        "login.failed",
        "login.throttled",
        "logout.everywhere",
        "admin.add",
        "login",
    ] {
        assert!(audit.contains(what), "{what} in the audit log");
    }
    // The password is nowhere in the database.
    drop(store);
    srv.shutdown().await.unwrap();
    for f in std::fs::read_dir(dir.path()).unwrap().flatten() {
        if f.path().is_file() {
            let bytes = std::fs::read(f.path()).unwrap();
            assert!(
                !bytes
                    .windows(PASSWORD.len())
                    .any(|w| w == PASSWORD.as_bytes()),
                "the password is in {}",
                f.path().display()
            );
        }
    }
}

/// The service's own log, at debug level, through a sign-in flow: the password never appears.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_password_never_reaches_the_log() {
    let dir = tempfile::tempdir().unwrap();
    assert!(cli_add(dir.path(), "ops@example.com", PASSWORD)
        .status
        .success());
    let hold = common::PortHold::new();
    let port = hold.port();
    let log = dir.path().join("log.txt");
    let mut child = Command::new(env!("CARGO_BIN_EXE_facegreet"))
        .args([
            "serve",
            "--addr",
            &format!("127.0.0.1:{port}"),
            "--data-dir",
        ])
        .arg(dir.path())
        .env("RUST_LOG", "debug")
        .env("FACEGREET_WORKERS", "1")
        .env("FACEGREET_DEMO", "0")
        .stdout(std::fs::File::create(&log).unwrap())
        .stderr(std::fs::File::create(dir.path().join("err.txt")).unwrap())
        .spawn()
        .unwrap();
    let base = format!("http://127.0.0.1:{port}");
    let c = client();
    let t = Instant::now();
    while c.get(format!("{base}/healthz")).send().await.is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "server did not start"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    assert_eq!(
        sign_in(&c, &base, "ops@example.com", "wrong horse battery staple")
            .await
            .0,
        401
    );
    assert_eq!(sign_in(&c, &base, "ops@example.com", PASSWORD).await.0, 303);
    let _ = Command::new("kill").arg(child.id().to_string()).status();
    let _ = child.wait();
    let mut text = std::fs::read_to_string(&log).unwrap();
    text.push_str(&std::fs::read_to_string(dir.path().join("err.txt")).unwrap());
    assert!(
        text.contains("/admin/login"),
        "the log saw the requests: {text}"
    );
    assert!(
        !text.contains(PASSWORD) && !text.contains("horse"),
        "{text}"
    );
}

/// A third-party head from file to gallery through the JSON API with a token: upload, the
/// report and the guessed landmarks, a landmark moved, the fit, publish, a greeting made.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_third_party_head_goes_from_file_to_greeting_through_the_api() {
    let Some(lee) = studio::cast::testdata_dir().map(|d| d.join("heads/LeePerrySmith.glb")) else {
        assert!(std::env::var_os("FACEGREET_REQUIRE_TESTDATA").is_none());
        eprintln!("SKIPPED: ../shared/testdata is not beside the checkout");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(dir.path());
    cfg.max_character_bytes = 4 << 20;
    common::trace();
    let srv = start(cfg.clone()).await.unwrap();
    let base = format!("http://{}", srv.addr);
    let c = authed(&common::admin_token(&cfg, "ops@example.com").await);
    let up = |body: Vec<u8>, q: &str| {
        let c = c.clone();
        let url = format!("{base}/api/v1/admin/characters?{q}");
        async move {
            let r = c.post(url).body(body).send().await.unwrap();
            (
                r.status().as_u16(),
                r.json::<serde_json::Value>().await.unwrap(),
            )
        }
    };
    let q = "name=Lee&licence=CC%20BY%203.0&attribution=Lee%20Perry-Smith";

    // Refusals: each with its reason, nothing left behind.
    let (s, v) = up(Vec::new(), q).await;
    assert_eq!(s, 400, "{v}");
    let (s, v) = up(b"\x89PNG\r\n\x1a\nnot a model".to_vec(), q).await;
    assert_eq!(s, 422, "{v}");
    assert!(v["error"].as_str().unwrap().contains("PNG"), "{v}");
    let (s, v) = up(std::fs::read(&lee).unwrap(), "name=Lee").await;
    assert_eq!(s, 422, "{v}");
    assert!(v["error"].as_str().unwrap().contains("licence"), "{v}");
    let (s, v) = up(vec![0u8; 5 << 20], q).await;
    assert_eq!(s, 413, "{v}");
    assert!(v["error"].as_str().unwrap().contains("4 MB"), "{v}");
    if let Some(sphere) = studio::cast::testdata_dir().map(|d| d.join("heads/sphere.vrm")) {
        let (s, v) = up(std::fs::read(sphere).unwrap(), q).await;
        assert_eq!(s, 422, "{v}");
        assert!(
            v["error"]
                .as_str()
                .unwrap()
                .contains("does not look like a face"),
            "{v}"
        );
    }
    let left: Vec<_> = std::fs::read_dir(dir.path().join("tmp"))
        .map(|d| d.flatten().map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(
        left.iter()
            .all(|n| !n.to_string_lossy().contains("character")),
        "left behind: {left:?}"
    );

    // The real file.
    let (s, v) = up(std::fs::read(&lee).unwrap(), q).await;
    assert_eq!(s, 201, "{v}");
    let id = v["id"].as_i64().unwrap();
    assert_eq!(v["report"]["guesses"].as_array().unwrap().len(), 32);
    assert!(v["report"]["changes"].to_string().contains("scaled"), "{v}");
    let (s, d) = json(&c, &format!("{base}/api/v1/admin/characters/{id}")).await;
    assert_eq!(s, 200, "{d}");
    assert_eq!(d["state"], "draft");
    assert_eq!(d["version"], 1);

    // Move the nose tip by a click on the front view (in the view's pixels).
    let front = c
        .get(format!(
            "{base}/api/v1/admin/characters/{id}/views/front.png"
        ))
        .send()
        .await
        .unwrap();
    assert_eq!(front.status(), 200);
    let png = studio::png_io::decode(&front.bytes().await.unwrap()).unwrap();
    let (w, h) = (png.width as f64, png.height as f64);
    let r = c
        .post(format!("{base}/api/v1/admin/characters/{id}/landmarks"))
        .json(
            &serde_json::json!({"name": "nose_tip", "view": "front", "x": w / 2.0, "y": 0.36 * h}),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let d: serde_json::Value = r.json().await.unwrap();
    assert_eq!(d["version"], 2);
    assert_eq!(d["placed"], serde_json::json!(["nose_tip"]));
    // A click off the head is refused with a reason.
    let r = c
        .post(format!("{base}/api/v1/admin/characters/{id}/landmarks"))
        .json(&serde_json::json!({"name": "chin", "view": "front", "x": 1.0, "y": 1.0}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);

    // A new file (here the same scan again) is version 3, back to draft, the placed nose kept.
    let r = c
        .post(format!("{base}/api/v1/admin/characters/{id}/file"))
        .body(std::fs::read(&lee).unwrap())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let d3: serde_json::Value = r.json().await.unwrap();
    assert_eq!(d3["version"], 3);
    assert_eq!(
        d3["landmarks"]["nose_tip"], d["landmarks"]["nose_tip"],
        "the placed point stays"
    );
    let r = c
        .post(format!("{base}/api/v1/admin/characters/{id}/file"))
        .body(b"not a model at all".to_vec())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422, "a bad new file changes nothing");
    let (_, still) = json(&c, &format!("{base}/api/v1/admin/characters/{id}")).await;
    assert_eq!(still["version"], 3);

    // Publishing before the fit is refused with what to do.
    let r = c
        .post(format!("{base}/api/v1/admin/characters/{id}/publish"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 409);

    // The fit, then the approval material, then publish.
    let r = c
        .post(format!("{base}/api/v1/admin/characters/{id}/fit"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let t = Instant::now();
    let d = loop {
        let (_, d) = json(&c, &format!("{base}/api/v1/admin/characters/{id}")).await;
        if d["state"] == "ready" {
            break d;
        }
        assert!(t.elapsed() < Duration::from_secs(240), "not fitted: {d}");
        tokio::time::sleep(Duration::from_millis(300)).await;
    };
    for k in [
        "sheet_url",
        "poster_url",
        "front_url",
        "side_url",
        "movie_url",
    ] {
        let u = d["fit"][k].as_str().unwrap_or_else(|| panic!("{k}: {d}"));
        assert_eq!(client().get(u).send().await.unwrap().status(), 200, "{k}");
    }
    assert_eq!(d["fit"]["version"], 3);
    let r = c
        .post(format!("{base}/api/v1/admin/characters/{id}/publish"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);

    // The public gallery has it; a visitor's greeting with it renders.
    gallery_has(&base, true).await;
    let m = common::message_id(&client(), &base, "birthday", "en").await;
    let (s, g) = common::create(
        &client(),
        &base,
        serde_json::json!({"message_id": m, "character_id": id, "format": "mobile"}),
    )
    .await;
    assert_eq!(s, 202, "{g}");
    let done = common::wait_done(&client(), g["status_url"].as_str().unwrap(), 240).await;
    assert_eq!(done["state"], "done", "{done}");

    // A character with greetings is retired, not deleted.
    let r = c
        .post(format!("{base}/api/v1/admin/characters/{id}/delete"))
        .send()
        .await
        .unwrap();
    let v: serde_json::Value = r.json().await.unwrap();
    assert_eq!(v["state"], "retired", "{v}");
    gallery_has(&base, false).await;
    let (_, audit) = json(&c, &format!("{base}/api/v1/admin/audit")).await;
    for a in [
        "character.upload",
        "character.landmark",
        "character.fit",
        "character.published",
        "character.retired",
        "character.refused",
    ] {
        assert!(audit.to_string().contains(a), "{a} in {audit}");
    }
    srv.shutdown().await.unwrap();
}

/// The public gallery lists Lee (or not) within a few seconds (its answers are cached for one).
async fn gallery_has(base: &str, lee: bool) {
    let t = Instant::now();
    loop {
        let (_, list) = json(&client(), &format!("{base}/api/v1/characters")).await;
        if list.to_string().contains("\"Lee\"") == lee {
            return;
        }
        assert!(
            t.elapsed() < Duration::from_secs(5),
            "Lee listed: {}: {list}",
            !lee
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}
