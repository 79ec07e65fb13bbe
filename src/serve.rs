//! `facegreet serve`: data directory, database, demo catalogue, job workers, mail, HTTP, and a
//! bounded graceful shutdown. The accept loop is our own (hyper-util) so that every connection
//! has a header timeout, an idle timeout, and a deadline at shutdown: a client that sends half
//! a request and waits cannot hold the process.

mod conns;
mod idle;

use crate::config::Config;
use crate::jobs::{Jobs, JobsConfig};
use crate::store::Store;
use crate::web::{self, AppState};
use anyhow::Context;
use axum::extract::ConnectInfo;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;
use tower::Service;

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
    if !movie::h264_uses_simd() {
        tracing::warn!(
            "openh264 was built without its assembly (nasm was not on the PATH at build time): \
             H.264 encoding runs about 2x slower; install nasm, then \
             `cargo clean -p openh264-sys2` and rebuild"
        );
    }
    let tmp = cfg.data_dir.join("tmp");
    let t2 = tmp.clone();
    let cleaned = tokio::task::spawn_blocking(move || crate::tempfiles::clean(&t2)).await??;
    if cleaned > 0 {
        tracing::info!("removed {cleaned} temp files left by stopped processes");
    }
    if cfg.demo {
        if let Some(n) = crate::demo::load(&store).await? {
            tracing::info!("loaded the demo catalogue: {n} messages");
        }
        crate::demo::queue_thumbnails(&store).await?;
    }
    let host = crate::jobs::host_name();
    let resumed = store
        .release_dead_owners(&host, crate::tempfiles::process_alive)
        .await?;
    if resumed > 0 {
        tracing::info!("{resumed} jobs of stopped processes queued again");
    }
    let jobs = Jobs::new(
        store.clone(),
        JobsConfig {
            lease: Duration::from_secs(10),
            max_attempts: 5,
            tmp,
            kinds: crate::jobs::SERVICE_KINDS.to_vec(),
        },
    );
    let workers = jobs.start(cfg.workers);
    let listener = tokio::net::TcpListener::bind(cfg.addr)
        .await
        .with_context(|| format!("binding {}", cfg.addr))?;
    let addr = listener.local_addr()?;
    let public_url = cfg
        .public_url
        .clone()
        .unwrap_or_else(|| format!("http://{addr}"));
    let (stop, stopped) = tokio::sync::watch::channel(false);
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
    let gc = tokio::spawn(collect_garbage(store.clone(), stopped.clone()));
    let state = AppState::new(
        store.clone(),
        Arc::clone(&jobs),
        outbox,
        public_url,
        &cfg,
        stopped.clone(),
    )
    .await?;
    let app = web::router(state);
    let timeouts = cfg.timeouts;
    let trusted = cfg.trusted_proxies.clone();
    let done = tokio::spawn(async move {
        let mut signal = stopped.clone();
        let first = async move {
            let _ = signal.wait_for(|s| *s).await;
        };
        serve(listener, app, first, jobs.clone(), timeouts, trusted).await;
        // Workers were told to stop at the first signal; they hand their jobs back within a
        // heartbeat. Bounded all the same.
        let wait = async {
            for w in workers {
                let _ = w.await;
            }
            let _ = sender.await;
        };
        if tokio::time::timeout(timeouts.shutdown, wait).await.is_err() {
            tracing::warn!("workers did not stop within {:?}", timeouts.shutdown);
        }
        gc.abort();
        Ok(())
    });
    Ok(Running { addr, stop, done })
}

/// Accept connections until `stop`, then stop the workers at once, stop accepting, give open
/// connections `timeouts.shutdown` to finish, and close the rest.
async fn serve(
    listener: tokio::net::TcpListener,
    app: axum::Router,
    stop: impl std::future::Future<Output = ()>,
    jobs: Arc<Jobs>,
    timeouts: crate::config::Timeouts,
    trusted: Vec<ipnet::IpNet>,
) {
    let caps = conns::ConnCaps::new(
        timeouts.max_connections,
        timeouts.max_connections_per_ip,
        trusted,
    );
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let mut builder = hyper_util::server::conn::auto::Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(timeouts.header);
    builder.http2().timer(TokioTimer::new());
    tokio::pin!(stop);
    loop {
        let (stream, peer) = tokio::select! {
            conn = listener.accept() => match conn {
                Ok(c) => c,
                Err(e) => {
                    // Out of file descriptors and the like: wait a little, keep serving.
                    tracing::warn!("accept: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = &mut stop => break,
        };
        let Some(slot) = caps.admit(peer.ip()) else {
            // Over the cap: say so and close, without reading a byte of it.
            tokio::spawn(async move {
                use tokio::io::AsyncWriteExt;
                let mut stream = stream;
                let _ = tokio::time::timeout(Duration::from_secs(1), stream.write_all(conns::BUSY))
                    .await;
            });
            continue;
        };
        let app = app.clone();
        let (grace, rate) = (timeouts.body_grace, timeouts.min_body_rate);
        let svc =
            hyper::service::service_fn(move |mut req: hyper::Request<hyper::body::Incoming>| {
                req.extensions_mut().insert(ConnectInfo(peer));
                let mut app = app.clone();
                let req = req.map(|b| conns::MinRate::wrap(axum::body::Body::new(b), grace, rate));
                async move { app.call(req).await }
            });
        let io = TokioIo::new(idle::IdleTimeout::new(stream, timeouts.idle));
        let conn = builder.serve_connection_with_upgrades(io, svc).into_owned();
        let conn = graceful.watch(conn);
        tokio::spawn(async move {
            let _ = conn.await;
            drop(slot);
        });
    }
    jobs.stop();
    drop(listener);
    tokio::select! {
        _ = graceful.shutdown() => {},
        _ = tokio::time::sleep(timeouts.shutdown) => {
            tracing::warn!("connections still open after {:?}; closing them", timeouts.shutdown);
        }
    }
}

/// Every 10 minutes: media no row refers to, older than an hour, is removed.
async fn collect_garbage(store: Store, mut stop: tokio::sync::watch::Receiver<bool>) {
    loop {
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_secs(600)) => {},
            _ = stop.wait_for(|s| *s) => return,
        }
        match store.collect_garbage(Duration::from_secs(3600)).await {
            Ok(0) => {}
            Ok(n) => tracing::info!("removed {n} unreferenced media files"),
            Err(e) => tracing::warn!("media garbage collection: {e:#}"),
        }
    }
}

/// Run until Ctrl-C or SIGTERM.
pub async fn run(cfg: Config) -> anyhow::Result<()> {
    let running = start(cfg).await?;
    println!("facegreet is listening on http://{}", running.addr);
    shutdown_signal().await;
    tracing::info!("shutting down: no new jobs, running ones handed back, finishing requests");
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
