//! Email against a real SMTP server on loopback (aiosmtpd, `tests/smtp_server.py`), parsed with
//! a real MIME parser (mail-parser), the attachment decoded with ffprobe.

mod common;

use common::{colours, json, post, text, PortHold};
use facegreet::config::Config;
use facegreet::mail::MailConfig;
use facegreet::serve::{start, Running};
use mail_parser::MimeHeaders;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The SMTP server process; killed on drop.
struct Smtp(Child);

impl Smtp {
    fn start(hold: &PortHold, maildir: &Path) -> Smtp {
        let port = hold.port();
        let py = ["/usr/bin/python3", "python3"]
            .into_iter()
            .find(|p| {
                Command::new(p)
                    .args(["-c", "import aiosmtpd"])
                    .output()
                    .is_ok_and(|o| o.status.success())
            })
            .expect("python3 with aiosmtpd (apt-get install python3-aiosmtpd)");
        let mut child = Command::new(py)
            .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/smtp_server.py"))
            .arg(port.to_string())
            .arg(maildir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        std::io::BufRead::read_line(
            &mut std::io::BufReader::new(child.stdout.as_mut().unwrap()),
            &mut line,
        )
        .unwrap();
        if line.trim() != "ready" {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "the SMTP server did not start on port {port}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        Smtp(child)
    }
}

impl Drop for Smtp {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn mails(maildir: &Path) -> Vec<Vec<u8>> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(maildir.join("new")) {
        for e in rd {
            v.push(std::fs::read(e.unwrap().path()).unwrap());
        }
    }
    v
}

fn mail_cfg(smtp_port: Option<u16>) -> MailConfig {
    MailConfig {
        smtp_url: smtp_port.map(|p| format!("smtp://127.0.0.1:{p}")),
        from: "facegreet <greetings@facegreet.test>".parse().unwrap(),
        attach_limit: 2 * 1024 * 1024,
        per_ip_day: 50,
        per_recipient_day: 50,
        backoff: Duration::from_millis(300),
        max_attempts: 20,
    }
}

async fn server(dir: &Path, mail: MailConfig) -> (Running, String) {
    let cfg = Config {
        addr: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.to_path_buf(),
        workers: 2,
        create_per_minute: 1000,
        mail: Some(mail),
        ..Config::default()
    };
    common::trace();
    let r = start(cfg).await.unwrap();
    let base = format!("http://{}", r.addr);
    (r, base)
}

async fn get(c: &reqwest::Client, url: &str) -> Value {
    json(c, url).await.1
}

/// A mobile greeting of the Cantonese birthday message; returns (greeting id, status url).
async fn greeting(c: &reqwest::Client, base: &str, format: &str) -> (String, String) {
    let m = get(
        c,
        &format!("{base}/api/v1/messages?category=birthday&lang=yue"),
    )
    .await;
    let mid = m["messages"][0]["id"].as_i64().unwrap();
    let (s, v) = post(
        c,
        &format!("{base}/api/v1/greetings"),
        serde_json::json!({"message_id": mid, "character_id": 2, "format": format}),
        None,
    )
    .await;
    assert_eq!(s, 202, "{v}");
    (
        v["id"].as_str().unwrap().into(),
        v["status_url"].as_str().unwrap().into(),
    )
}

async fn wait_state(c: &reqwest::Client, base: &str, id: &str, want: &str, secs: u64) -> Value {
    let t = Instant::now();
    loop {
        let d = get(c, &format!("{base}/api/v1/deliveries/{id}")).await;
        if d["state"] == want {
            return d;
        }
        assert!(
            t.elapsed() < Duration::from_secs(secs),
            "delivery never became {want}: {d}"
        );
        tokio::time::sleep(Duration::from_millis(150)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_greeting_arrives_as_a_proper_mail_with_poster_link_and_attachment() {
    let dir = tempfile::tempdir().unwrap();
    let maildir = dir.path().join("maildir");
    let hold = PortHold::new();
    let port = hold.port();
    let _smtp = Smtp::start(&hold, &maildir);
    let (srv, base) = server(&dir.path().join("data"), mail_cfg(Some(port))).await;
    let c = reqwest::Client::new();
    let (gid, _) = greeting(&c, &base, "mobile").await;
    let (s, v) = post(
        &c,
        &format!("{base}/api/v1/greetings/{gid}/send"),
        serde_json::json!({"to": ["Mei <mei@example.org>", "sam@example.org"], "from_name": "陳大文", "note": "Happy birthday! <3\nSee you soon."}),
        None,
    )
    .await;
    assert_eq!(s, 202, "{v}");
    let ids: Vec<String> = v["delivery_ids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i.as_str().unwrap().to_string())
        .collect();
    assert_eq!(ids.len(), 2);
    for id in &ids {
        wait_state(&c, &base, id, "sent", 120).await;
    }
    let got = mails(&maildir);
    assert_eq!(got.len(), 2);
    for raw in &got {
        let m = mail_parser::MessageParser::default()
            .parse(&raw[..])
            .unwrap();
        assert_eq!(m.subject(), Some("陳大文 sent you a greeting"));
        let from = m.from().unwrap().first().unwrap();
        assert_eq!(from.name(), Some("陳大文 via facegreet"));
        assert_eq!(from.address(), Some("greetings@facegreet.test"));
        assert!(m.message_id().unwrap().ends_with("@facegreet.test"));
        assert!(m.date().is_some());
        let html = m.body_html(0).unwrap();
        let text = m.body_text(0).unwrap();
        assert!(text.contains("生日快樂") && text.contains("Happy birthday! <3"));
        assert!(html.contains("生日快樂") && html.contains("cid:poster"));
        assert!(
            (html.contains("Happy birthday! &lt;3") || html.contains("Happy birthday! &#60;3"))
                && !html.contains("<3"),
            "{html}"
        );
        assert!(
            !html.to_lowercase().contains("<img src=\"http"),
            "no remote images (no tracking pixels)"
        );
        // The share link works.
        let link = text.split_whitespace().find(|w| w.contains("/g/")).unwrap();
        let page = c.get(link).send().await.unwrap();
        assert_eq!(page.status(), 200);
        assert!(page.text().await.unwrap().contains("<video"));
        // Inline poster and the MP4 attachment.
        let parts: Vec<_> = m.attachments().collect();
        assert_eq!(parts.len(), 2, "poster + mp4");
        let poster = parts
            .iter()
            .find(|p| p.content_id() == Some("poster"))
            .expect("inline poster");
        assert_eq!(&poster.contents()[1..4], b"PNG");
        let mp4 = parts
            .iter()
            .find(|p| p.attachment_name() == Some("greeting.mp4"))
            .expect("attachment");
        let f = dir.path().join("att.mp4");
        std::fs::write(&f, mp4.contents()).unwrap();
        let out = Command::new("ffprobe")
            .args([
                "-v",
                "error",
                "-show_entries",
                "stream=codec_name",
                "-of",
                "csv=p=0",
            ])
            .arg(&f)
            .output()
            .expect("ffprobe");
        let codecs = String::from_utf8_lossy(&out.stdout);
        assert!(
            codecs.contains("h264") && codecs.contains("aac"),
            "{codecs}"
        );
    }
    // Look at it as a mail client would: the HTML part in headless Chromium, with the inline
    // poster resolved (kept as FACEGREET_KEEP_MAIL when set).
    let m = mail_parser::MessageParser::default()
        .parse(&got[0][..])
        .unwrap();
    let poster = m
        .attachments()
        .find(|p| p.content_id() == Some("poster"))
        .unwrap();
    std::fs::write(dir.path().join("poster.png"), poster.contents()).unwrap();
    let html = m.body_html(0).unwrap().replace("cid:poster", "poster.png");
    let page = dir.path().join("mail.html");
    std::fs::write(&page, html).unwrap();
    if Command::new("chromium")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
    {
        let shot = dir.path().join("mail.png");
        Command::new("chromium")
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--hide-scrollbars",
                "--window-size=640,900",
            ])
            .arg(format!("--screenshot={}", shot.display()))
            .arg(format!("file://{}", page.display()))
            .output()
            .unwrap();
        let f = studio::png_io::read(&shot).unwrap();
        assert!(
            colours(&f) > 300,
            "the mail renders as a picture, not a log line"
        );
        if let Ok(keep) = std::env::var("FACEGREET_KEEP_MAIL") {
            std::fs::copy(&shot, keep).unwrap();
        }
    }
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_down_mail_server_delays_but_never_loses_or_doubles_a_mail() {
    let dir = tempfile::tempdir().unwrap();
    let maildir = dir.path().join("maildir");
    let hold = PortHold::new();
    let port = hold.port();
    // The mail server is up, then goes down before anything is sent.
    drop(Smtp::start(&hold, &maildir));
    let (srv, base) = server(&dir.path().join("data"), mail_cfg(Some(port))).await;
    let c = reqwest::Client::new();
    let (gid, _) = greeting(&c, &base, "pc").await;
    let url = format!("{base}/api/v1/greetings/{gid}/send");
    let body = serde_json::json!({"to": ["mei@example.org"], "from_name": "Sam"});
    let (s, a) = post(&c, &url, body.clone(), Some("click-1")).await;
    assert_eq!(s, 202);
    // A double submit with the same key is the same delivery.
    let (_, b) = post(&c, &url, body.clone(), Some("click-1")).await;
    assert_eq!(a["delivery_ids"], b["delivery_ids"]);
    let id = a["delivery_ids"][0].as_str().unwrap().to_string();
    // Connection refused: it waits and retries.
    let t = Instant::now();
    loop {
        let d = get(&c, &format!("{base}/api/v1/deliveries/{id}")).await;
        if d["attempts"].as_i64().unwrap() >= 2 {
            // Between attempts it is queued; a poll can land while the next
            // attempt holds it (sending). Either way it is not given up.
            let state = d["state"].as_str().unwrap();
            assert!(state == "queued" || state == "sending", "{d}");
            assert!(d["error"].as_str().unwrap().contains("retry"), "{d}");
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "{d}");
        tokio::time::sleep(Duration::from_millis(150)).await;
    }
    let _smtp = Smtp::start(&hold, &maildir);
    wait_state(&c, &base, &id, "sent", 60).await;
    tokio::time::sleep(Duration::from_secs(2)).await;
    assert_eq!(mails(&maildir).len(), 1, "exactly one mail");
    // A permanent refusal (550) is given up with the reason.
    let (_, v) = post(
        &c,
        &url,
        serde_json::json!({"to": ["nobody@reject.test"]}),
        None,
    )
    .await;
    let id = v["delivery_ids"][0].as_str().unwrap().to_string();
    let d = wait_state(&c, &base, &id, "failed", 60).await;
    assert!(d["error"].as_str().unwrap().contains("refused"), "{d}");
    assert_eq!(d["attempts"], 1);
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn limits_answer_429_and_survive_a_restart_and_bad_input_is_explained() {
    let dir = tempfile::tempdir().unwrap();
    let data: PathBuf = dir.path().join("data");
    let mut cfg = mail_cfg(None);
    cfg.per_recipient_day = 2;
    cfg.per_ip_day = 5;
    let (srv, base) = server(&data, cfg.clone()).await;
    let c = reqwest::Client::new();
    let (gid, _) = greeting(&c, &base, "pc").await;
    let url = format!("{base}/api/v1/greetings/{gid}/send");
    let send = |to: &'static str| serde_json::json!({"to": [to]});
    assert_eq!(post(&c, &url, send("a@example.org"), None).await.0, 202);
    assert_eq!(post(&c, &url, send("a@example.org"), None).await.0, 202);
    let (s, e) = post(&c, &url, send("a@example.org"), None).await;
    assert_eq!(s, 429);
    assert!(
        e["error"].as_str().unwrap().contains("a@example.org"),
        "{e}"
    );
    // Bad input, one field at a time.
    let (s, e) = post(
        &c,
        &url,
        serde_json::json!({"to": ["not an address"]}),
        None,
    )
    .await;
    assert_eq!(s, 422);
    assert!(e["error"].as_str().unwrap().starts_with("to[0]"), "{e}");
    let (s, _) = post(
        &c,
        &url,
        serde_json::json!({"to": ["a@b.c", "b@b.c", "c@b.c", "d@b.c", "e@b.c", "f@b.c"]}),
        None,
    )
    .await;
    assert_eq!(s, 422);
    let (s, e) = post(
        &c,
        &url,
        serde_json::json!({"to": ["x@example.org"], "note": "x".repeat(501)}),
        None,
    )
    .await;
    assert_eq!(s, 422);
    assert!(e["error"].as_str().unwrap().starts_with("note"));
    // No SMTP configured: the mail is an .eml file in data/outbox.
    let eml = data.join("outbox");
    let t = Instant::now();
    while std::fs::read_dir(&eml).map(|d| d.count()).unwrap_or(0) < 2 {
        assert!(t.elapsed() < Duration::from_secs(120), "no .eml files");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    // The preview page says so, and has a CSRF-protected form.
    let page = text(&c, &format!("{base}/greetings/{gid}")).await;
    assert!(page.contains("data/outbox/") && page.contains("name=\"csrf\""));
    let forged = c
        .post(format!("{base}/greetings/{gid}/send"))
        .form(&[("to", "z@example.org"), ("csrf", "0000")])
        .send()
        .await
        .unwrap();
    assert_eq!(forged.status(), 403);
    // A mistake in the form comes back beside the form, with what was typed kept.
    let csrf = page
        .split("name=\"csrf\" value=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .to_string();
    let r = c
        .post(format!("{base}/greetings/{gid}/send"))
        .form(&[
            ("to", "mei@example.org, not-an-address"),
            ("csrf", csrf.as_str()),
            ("note", "hi <b>"),
        ])
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    let again = r.text().await.unwrap();
    assert!(
        again.contains("role=\"alert\"") && again.contains("not-an-address"),
        "{again}"
    );
    assert!(
        again.contains("hi &#60;b&#62;") || again.contains("hi &lt;b&gt;"),
        "{again}"
    );
    srv.shutdown().await.unwrap();
    // The counters are in the database: still 429 after a restart.
    let (srv, base) = server(&data, cfg).await;
    let url = format!("{base}/api/v1/greetings/{gid}/send");
    assert_eq!(post(&c, &url, send("a@example.org"), None).await.0, 429);
    assert_eq!(post(&c, &url, send("b@example.org"), None).await.0, 202);
    // Five mails per client address per day: only queued mails count (a refused request
    // queues nothing): a@ ×2, b@, c@, d@, then no more.
    assert_eq!(post(&c, &url, send("c@example.org"), None).await.0, 202);
    assert_eq!(post(&c, &url, send("d@example.org"), None).await.0, 202);
    let (s, e) = post(&c, &url, send("e@example.org"), None).await;
    assert_eq!(s, 429, "{e}");
    srv.shutdown().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mail_queued_before_a_restart_is_sent_after_it() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let maildir = dir.path().join("maildir");
    let hold = PortHold::new();
    let port = hold.port();
    let c = reqwest::Client::new();
    // SMTP down: the mail waits in the outbox.
    let (srv, base) = server(&data, mail_cfg(Some(port))).await;
    let (gid, _) = greeting(&c, &base, "mobile").await;
    let (_, v) = post(
        &c,
        &format!("{base}/api/v1/greetings/{gid}/send"),
        serde_json::json!({"to": ["mei@example.org"]}),
        None,
    )
    .await;
    let id = v["delivery_ids"][0].as_str().unwrap().to_string();
    let t = Instant::now();
    while get(&c, &format!("{base}/api/v1/deliveries/{id}")).await["attempts"]
        .as_i64()
        .unwrap()
        < 1
    {
        assert!(t.elapsed() < Duration::from_secs(120));
        tokio::time::sleep(Duration::from_millis(150)).await;
    }
    srv.shutdown().await.unwrap();
    let _smtp = Smtp::start(&hold, &maildir);
    let (srv, base) = server(&data, mail_cfg(Some(port))).await;
    wait_state(&c, &base, &id, "sent", 60).await;
    assert_eq!(mails(&maildir).len(), 1);
    srv.shutdown().await.unwrap();
}
