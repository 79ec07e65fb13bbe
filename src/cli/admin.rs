//! `admin …` and `character …`: accounts and scripted character imports, straight on the data
//! directory (the service may be running: SQLite in WAL mode takes both).

use crate::app::{admin, characters};
use crate::config::Config;
use crate::jobs::{Jobs, JobsConfig};
use crate::store::Store;
use anyhow::Context;
use std::io::{BufRead, IsTerminal};
use std::path::{Path, PathBuf};
use std::time::Duration;

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")
}

async fn open(data_dir: Option<PathBuf>) -> anyhow::Result<(Store, Config)> {
    let env = |k: &str| std::env::var(k).ok();
    let cfg = Config::load(None, &env, None, data_dir)?;
    let store = Store::open(&cfg.database_url(), &cfg.data_dir).await?;
    Ok((store, cfg))
}

/// A password from the terminal (asked twice, not echoed) or the first line of stdin.
fn read_password(prompt: &str) -> anyhow::Result<String> {
    if std::io::stdin().is_terminal() {
        let a = rpassword::prompt_password(prompt)?;
        let b = rpassword::prompt_password("Again: ")?;
        anyhow::ensure!(a == b, "the two passwords differ");
        Ok(a)
    } else {
        let mut line = String::new();
        std::io::stdin().lock().read_line(&mut line)?;
        Ok(line.trim_end_matches(['\r', '\n']).to_string())
    }
}

fn app_err(e: crate::app::Error) -> anyhow::Error {
    anyhow::anyhow!("{e}")
}

/// What `admin` does.
pub(super) enum AdminOp {
    Add(String),
    Passwd(String),
    Unlock(String),
    List,
    Remove(String),
    Token(String, String),
    Revoke(i64),
    Tokens,
}

pub(super) fn admin(op: AdminOp, data_dir: Option<PathBuf>) -> anyhow::Result<()> {
    let password = match &op {
        AdminOp::Add(_) | AdminOp::Passwd(_) => {
            Some(read_password("Password (12 characters or more): ")?)
        }
        _ => None,
    };
    runtime()?.block_on(async move {
        let (store, _) = open(data_dir).await?;
        match op {
            AdminOp::Add(email) => {
                let key = admin::add(&store, &email, &password.unwrap_or_default())
                    .await
                    .map_err(app_err)?;
                println!("{key} is an admin; sign in at /admin/login");
            }
            AdminOp::Passwd(email) => {
                admin::passwd(&store, &email, &password.unwrap_or_default())
                    .await
                    .map_err(app_err)?;
                println!("password changed; every session of {email} has ended");
            }
            AdminOp::Unlock(email) => {
                let n = admin::unlock(&store, &email).await.map_err(app_err)?;
                println!("{email}: {n} failed sign-ins forgiven; the account can sign in now");
            }
            AdminOp::List => {
                let list = store.admins().await?;
                if list.is_empty() {
                    println!("no admins yet: facegreet admin add EMAIL");
                }
                for a in list {
                    println!(
                        "{}\tsince {}\t{} sessions\t{} tokens",
                        a.email,
                        crate::web::when(a.created_at),
                        a.sessions,
                        a.tokens
                    );
                }
            }
            AdminOp::Remove(email) => {
                admin::remove(&store, &email).await.map_err(app_err)?;
                println!("{email} is no longer an admin");
            }
            AdminOp::Token(email, label) => {
                let (id, token) = admin::new_token(&store, &email, &label)
                    .await
                    .map_err(app_err)?;
                eprintln!("token {id} for {email} (shown once; revoke with `facegreet admin revoke {id}`):");
                println!("{token}");
            }
            AdminOp::Revoke(id) => {
                admin::revoke_token(&store, id).await.map_err(app_err)?;
                println!("token {id} revoked");
            }
            AdminOp::Tokens => {
                for t in store.tokens().await? {
                    let state = match t.revoked_at {
                        Some(at) => format!("revoked {}", crate::web::when(at)),
                        None => "live".into(),
                    };
                    println!("{}\t{}\t{}\t{state}", t.id, t.email, t.label);
                }
            }
        }
        Ok(())
    })
}

/// `character add`: take the file in (exit 2 with the reasons when refused), record it, fit it
/// here and now, and print the report and the new id as JSON.
pub(super) fn character_add(
    file: &Path,
    name: Option<String>,
    licence: Option<String>,
    attribution: Option<String>,
    data_dir: Option<PathBuf>,
) -> anyhow::Result<std::process::ExitCode> {
    let file = file.to_path_buf();
    runtime()?.block_on(async move {
        let (store, cfg) = open(data_dir).await?;
        let tmp_dir = cfg.data_dir.join("tmp");
        tokio::fs::create_dir_all(&tmp_dir).await?;
        // The intake takes the file as its own (it is moved into the media store).
        let tmp = crate::tempfiles::TempFile::new_in(&tmp_dir, "character.glb")?;
        tokio::fs::copy(&file, tmp.path())
            .await
            .with_context(|| format!("reading {}", file.display()))?;
        let stem = file
            .file_stem()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        let meta = characters::UploadMeta {
            name: name.unwrap_or(stem),
            licence: licence.unwrap_or_default(),
            attribution: attribution.unwrap_or_else(|| "unknown".into()),
        };
        let who = characters::Who {
            actor: "cli".into(),
            address: String::new(),
        };
        let up = match characters::upload(&store, &who, tmp, meta, cfg.max_character_bytes).await {
            Ok(u) => u,
            Err(crate::app::Error::Invalid(why)) => {
                println!("{}", serde_json::json!({"refused": true, "reasons": [why]}));
                return Ok(std::process::ExitCode::from(2));
            }
            Err(e) => return Err(app_err(e)),
        };
        // The fit, by a worker of our own that runs only fits.
        let jobs = Jobs::new(
            store.clone(),
            JobsConfig {
                lease: Duration::from_secs(10),
                max_attempts: 2,
                tmp: tmp_dir,
                kinds: vec![crate::domain::JobKind::Fit],
            },
        );
        let job = characters::fit(&store, &jobs, &who, up.id)
            .await
            .map_err(app_err)?;
        let workers = jobs.start(1);
        let t = std::time::Instant::now();
        let state = loop {
            tokio::time::sleep(Duration::from_millis(100)).await;
            let j = store.job(job).await?.context("the fit job vanished")?;
            match j.state {
                crate::domain::JobState::Done => break "ready".to_string(),
                crate::domain::JobState::Failed => {
                    break format!("fit failed: {}", j.error.unwrap_or_default())
                }
                _ => {}
            }
            if t.elapsed() > Duration::from_secs(600) {
                break "fitting (the fit is still running)".into();
            }
        };
        jobs.stop();
        for w in workers {
            let _ = w.await;
        }
        let row = store
            .upload(up.id)
            .await?
            .context("the character vanished")?;
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "id": up.id,
                "state": row.state,
                "fit": state,
                "version": row.version,
                "report": up.report,
            }))?
        );
        Ok(std::process::ExitCode::SUCCESS)
    })
}

/// `character publish ID`.
pub(super) fn character_publish(id: i64, data_dir: Option<PathBuf>) -> anyhow::Result<()> {
    runtime()?.block_on(async move {
        let (store, _) = open(data_dir).await?;
        let who = characters::Who {
            actor: "cli".into(),
            address: String::new(),
        };
        characters::set_state(&store, &who, id, crate::domain::CharacterState::Published)
            .await
            .map_err(app_err)?;
        println!("{}", serde_json::json!({"id": id, "state": "published"}));
        Ok(())
    })
}

/// `character inspect FILE --out DIR`: the report and the views, nothing stored.
pub(super) fn character_inspect(file: &Path, out: &Path) -> anyhow::Result<std::process::ExitCode> {
    let limits = studio::intake::Limits::default();
    let t = std::time::Instant::now();
    let i = match studio::intake::inspect_file(file, &limits, &Default::default()) {
        Ok(i) => i,
        Err(e) => {
            println!(
                "{}",
                serde_json::json!({"refused": true, "reasons": [characters::refusal_message(&e)]})
            );
            return Ok(std::process::ExitCode::from(2));
        }
    };
    let took = t.elapsed().as_secs_f64();
    std::fs::create_dir_all(out)?;
    let conf: std::collections::HashMap<String, f32> = i
        .report
        .guesses
        .iter()
        .map(|g| (g.name.clone(), g.confidence))
        .collect();
    let (head, fit) = studio::fitting::place("upload", "upload", i.mesh, i.landmarks)?;
    let dots = studio::fitting::dots(
        &head.landmarks,
        &|n| conf.get(n).copied().unwrap_or(0.5),
        &[],
    );
    let pictures = studio::fitting::pictures(&head, &dots, out)?;
    std::fs::write(
        out.join("report.json"),
        serde_json::to_string_pretty(&i.report)?,
    )?;
    std::fs::write(out.join("landmarks.json"), head.landmarks.to_json())?;
    println!(
        "{}",
        serde_json::json!({"intake_seconds": took, "fit": fit, "pictures_seconds": pictures, "out": out})
    );
    Ok(std::process::ExitCode::SUCCESS)
}

/// `message add --text T --lang L`: spoken by a `tts` worker of our own, printed as JSON.
/// Where `message add` takes its message from.
pub(super) struct MessageSource {
    pub(super) text: Option<String>,
    pub(super) lang: Option<String>,
    pub(super) voice: Option<PathBuf>,
    pub(super) video: Option<PathBuf>,
}

pub(super) fn message_add(
    src: MessageSource,
    category: String,
    publish: bool,
    data_dir: Option<PathBuf>,
) -> anyhow::Result<std::process::ExitCode> {
    runtime()?.block_on(async move {
        let (store, cfg) = open(data_dir).await?;
        let tmp_dir = cfg.data_dir.join("tmp");
        tokio::fs::create_dir_all(&tmp_dir).await?;
        let who = characters::Who {
            actor: "cli".into(),
            address: String::new(),
        };
        let jobs = Jobs::new(
            store.clone(),
            JobsConfig {
                lease: Duration::from_secs(10),
                max_attempts: 2,
                tmp: tmp_dir.clone(),
                kinds: vec![crate::domain::JobKind::Tts],
            },
        );
        let upload = match (&src.voice, &src.video) {
            (Some(f), _) => Some((
                f.clone(),
                crate::app::sources::Upload::Voice {
                    ext: crate::app::sources::extension_of(&f.to_string_lossy()),
                },
            )),
            (None, Some(f)) => Some((f.clone(), crate::app::sources::Upload::Video)),
            (None, None) => None,
        };
        let asked = match upload {
            Some((file, kind)) => {
                // The use case moves or removes its file: it gets a copy.
                let tmp = crate::tempfiles::TempFile::new_in(&tmp_dir, "message-upload")?;
                tokio::fs::copy(&file, tmp.path())
                    .await
                    .with_context(|| format!("reading {}", file.display()))?;
                let ask = crate::app::sources::SourceAsk {
                    category,
                    text: src.text.unwrap_or_default(),
                    voice: src.lang.unwrap_or_else(|| "en".into()),
                };
                crate::app::sources::message_from_upload(&store, &jobs, &who, &ask, kind, tmp).await
            }
            None => {
                let (Some(text), Some(lang)) = (src.text, src.lang) else {
                    println!(
                        "{}",
                        serde_json::json!({"refused": true, "reasons": ["give --text and --lang, or --voice FILE, or --video FILE"]})
                    );
                    return Ok(std::process::ExitCode::from(2));
                };
                let ask = crate::app::editorial::SpeechAsk {
                    category,
                    text,
                    voice: lang,
                    rate: None,
                    pitch: None,
                };
                crate::app::editorial::message_from_text(&store, &jobs, &who, &ask).await
            }
        };
        let req = match asked {
            Ok(r) => r,
            Err(e @ (crate::app::Error::Invalid(_) | crate::app::Error::Conflict(_))) => {
                println!(
                    "{}",
                    serde_json::json!({"refused": true, "reasons": [e.to_string()]})
                );
                return Ok(std::process::ExitCode::from(2));
            }
            Err(e) => return Err(app_err(e)),
        };
        let workers = jobs.start(1);
        let t = std::time::Instant::now();
        let message = loop {
            tokio::time::sleep(Duration::from_millis(100)).await;
            let r = store
                .tts_request(req)
                .await?
                .context("the request vanished")?;
            if let Some(m) = r.message_id {
                break Ok(m);
            }
            let j = store.job(r.job_id).await?.context("the job vanished")?;
            if j.state == crate::domain::JobState::Failed {
                break Err(j.error.unwrap_or_default());
            }
            if t.elapsed() > Duration::from_secs(600) {
                break Err("not made within 10 minutes".into());
            }
        };
        jobs.stop();
        for w in workers {
            let _ = w.await;
        }
        let id = message.map_err(|e| anyhow::anyhow!("making the message failed: {e}"))?;
        if publish {
            crate::app::editorial::set_state(
                &store,
                &who,
                id,
                crate::domain::MessageState::Published,
            )
            .await
            .map_err(app_err)?;
        }
        let m = store
            .message_admin(id)
            .await?
            .context("the message vanished")?;
        println!(
            "{}",
            serde_json::json!({"id": m.id, "state": m.state, "version": m.version, "lang": m.lang,
                "category": m.category, "duration": m.duration})
        );
        Ok(std::process::ExitCode::SUCCESS)
    })
}
