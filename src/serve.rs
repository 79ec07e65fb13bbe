//! `facegreet serve`: data directory, database, demo catalogue, render workers, HTTP, and a
//! graceful shutdown that puts interrupted renders back in the queue.

use crate::config::Config;
use crate::queue::Queue;
use crate::store::Store;
use crate::web::{self, AppState, Limiter};
use anyhow::Context;
use std::net::SocketAddr;
use std::sync::Arc;

/// A running service (for tests: the bound address and a stop handle).
pub struct Running {
    /// Where it listens.
    pub addr: SocketAddr,
    stop: tokio::sync::watch::Sender<bool>,
    done: tokio::task::JoinHandle<anyhow::Result<()>>,
}

impl Running {
    /// Shut down gracefully and wait.
    pub async fn shutdown(self) -> anyhow::Result<()> {
        let _ = self.stop.send(true);
        self.done.await.context("server task")?
    }
}

/// Start everything; returns once listening.
pub async fn start(cfg: Config) -> anyhow::Result<Running> {
    let store = Store::open(&cfg.database_url(), &cfg.data_dir).await?;
    if cfg.demo && store.is_empty().await? {
        let n = crate::demo::load(&store).await?;
        tracing::info!("loaded the demo catalogue: {n} messages");
    }
    if cfg.demo {
        crate::demo::queue_thumbnails(&store).await?;
    }
    let resumed = store.requeue_interrupted().await?;
    if resumed > 0 {
        tracing::info!("{resumed} interrupted renders queued again");
    }
    let queue = Queue::new(store.clone(), cfg.data_dir.join("tmp"));
    let workers = queue.start(cfg.workers);
    let listener = tokio::net::TcpListener::bind(cfg.addr)
        .await
        .with_context(|| format!("binding {}", cfg.addr))?;
    let addr = listener.local_addr()?;
    let public_url = cfg
        .public_url
        .clone()
        .unwrap_or_else(|| format!("http://{addr}"));
    let (stop, mut stopped) = tokio::sync::watch::channel(false);
    let env = |k: &str| std::env::var(k).ok();
    let mail_cfg = match cfg.mail.clone() {
        Some(m) => m,
        None => crate::mail::MailConfig::from_env(&env)?,
    };
    let transport = crate::mail::Transport::new(&mail_cfg, cfg.data_dir.join("outbox"))?;
    match transport.outbox() {
        Some(dir) => tracing::info!(
            "no FACEGREET_SMTP_URL: mail is written to {}",
            dir.display()
        ),
        None => tracing::info!("mail goes through SMTP"),
    }
    let outbox = crate::mail::Outbox::new(store.clone(), mail_cfg, transport, public_url.clone());
    let sender = tokio::spawn(Arc::clone(&outbox).run(stopped.clone()));
    let csrf_secret = store.secret("csrf").await?;
    let state = AppState {
        outbox,
        csrf_secret,
        store,
        queue: Arc::clone(&queue),
        public_url,
        limiter: Arc::new(Limiter::new(cfg.create_per_minute)),
        pages: Arc::default(),
        shutdown: stopped.clone(),
    };
    let app = web::router(state).into_make_service_with_connect_info::<SocketAddr>();
    let done = tokio::spawn(async move {
        let signal = async move {
            let _ = stopped.wait_for(|s| *s).await;
        };
        axum::serve(listener, app)
            .with_graceful_shutdown(signal)
            .await
            .context("serving")?;
        queue.stop();
        for w in workers {
            let _ = w.await;
        }
        let _ = sender.await;
        Ok(())
    });
    Ok(Running { addr, stop, done })
}

/// Run until Ctrl-C or SIGTERM.
pub async fn run(cfg: Config) -> anyhow::Result<()> {
    let running = start(cfg).await?;
    println!("facegreet is listening on http://{}", running.addr);
    shutdown_signal().await;
    tracing::info!("shutting down: finishing requests, re-queueing running renders");
    running.shutdown().await
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}
