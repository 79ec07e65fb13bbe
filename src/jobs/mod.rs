//! The job queue's workers. Jobs are rows (`store::jobs`); `workers` tasks claim them under a
//! lease and run them on the blocking pool, never on the async runtime. While a job runs its
//! task renews the lease and records progress every 250 ms; if the lease is lost (another
//! process took it after a stall) the work is cancelled between frames and nothing of it is
//! written. On shutdown claiming stops at once and running jobs are cancelled and handed back.

mod analyse;
mod fit;
mod heads;
mod render;
mod tts;

pub use heads::HeadCache;

use crate::domain::{JobKind, RenderState};
use crate::store::jobs::ClaimPolicy;
use crate::store::{JobRow, Store};
use serde::Serialize;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::{broadcast, Notify};

/// A render's progress, for server-sent events.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Progress {
    /// Render id.
    pub render: i64,
    /// queued, rendering, done, failed.
    pub state: RenderState,
    /// 0..1.
    pub progress: f64,
}

/// How the workers behave.
#[derive(Debug, Clone)]
pub struct JobsConfig {
    /// Lease length (renewed every [`HEARTBEAT`]).
    pub lease: Duration,
    /// Crashes tolerated per job before it is failed.
    pub max_attempts: i64,
    /// Temp files.
    pub tmp: PathBuf,
    /// The kinds these workers run (the CLI's fit runs only fits).
    pub kinds: Vec<JobKind>,
}

/// Every kind the service runs.
pub const SERVICE_KINDS: [JobKind; 4] = [
    JobKind::Render,
    JobKind::Analyse,
    JobKind::Fit,
    JobKind::Tts,
];

/// Heartbeat and progress interval.
pub const HEARTBEAT: Duration = Duration::from_millis(250);

/// The queue and its workers.
pub struct Jobs {
    store: Store,
    wake: Notify,
    events: broadcast::Sender<Progress>,
    heads: HeadCache,
    /// No new claims.
    stopping: AtomicBool,
    owner: String,
    cfg: JobsConfig,
}

/// This process's lease owner id: `host:pid:nonce`.
pub fn owner_id() -> String {
    format!(
        "{}:{}:{}",
        host_name(),
        std::process::id(),
        crate::store::random_hex(4)
    )
}

/// This machine's name (leases of dead local processes are released at start).
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty() && !s.contains(':'))
        .unwrap_or_else(|| "localhost".into())
}

pub use crate::tempfiles::{process_alive, temp_name};

/// What one job's run came to.
enum Outcome {
    Done,
    /// Shutdown: handed back.
    Interrupted,
    /// Someone else holds the lease now.
    LostLease,
    Failed(String),
}

impl Jobs {
    /// A queue over a store.
    pub fn new(store: Store, cfg: JobsConfig) -> Arc<Self> {
        let (events, _) = broadcast::channel(256);
        Arc::new(Self {
            heads: HeadCache::new(store.clone(), 8),
            store,
            wake: Notify::new(),
            events,
            stopping: AtomicBool::new(false),
            owner: owner_id(),
            cfg,
        })
    }

    /// Subscribe to progress events.
    pub fn subscribe(&self) -> broadcast::Receiver<Progress> {
        self.events.subscribe()
    }

    /// A job was queued: wake a worker.
    pub fn kick(&self) {
        self.wake.notify_one();
    }

    /// Start `n` workers.
    pub fn start(self: &Arc<Self>, n: usize) -> Vec<tokio::task::JoinHandle<()>> {
        (0..n.max(1))
            .map(|_| {
                let q = Arc::clone(self);
                tokio::spawn(async move { q.worker().await })
            })
            .collect()
    }

    /// Stop claiming and cancel running jobs between frames (they go back to the queue).
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::SeqCst);
        self.wake.notify_waiters();
    }

    fn policy(&self) -> ClaimPolicy {
        ClaimPolicy {
            kinds: self.cfg.kinds.clone(),
            lease: self.cfg.lease,
            max_attempts: self.cfg.max_attempts,
        }
    }

    async fn worker(self: Arc<Self>) {
        let policy = self.policy();
        while !self.stopping.load(Ordering::SeqCst) {
            match self.store.claim(&self.owner, &policy).await {
                Ok(Some(job)) => self.run(job).await,
                Ok(None) => {
                    let _ =
                        tokio::time::timeout(Duration::from_secs(1), self.wake.notified()).await;
                }
                Err(e) => {
                    tracing::error!("claiming a job: {e:#}");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
            }
        }
    }

    async fn run(self: &Arc<Self>, job: JobRow) {
        let id = job.id;
        let outcome = match job.kind {
            JobKind::Render => render::run(self, &job).await,
            JobKind::Analyse => analyse::run(self, &job).await,
            JobKind::Fit => fit::run(self, &job).await,
            JobKind::Tts => tts::run(self, &job).await,
        }
        .unwrap_or_else(|e| Outcome::Failed(format!("{e:#}")));
        match outcome {
            Outcome::Done => tracing::info!(job = id, "job done"),
            Outcome::Interrupted => {
                tracing::info!(job = id, "job interrupted by shutdown; queued again");
                if let Err(e) = self.store.release(id, &self.owner).await {
                    tracing::error!(job = id, "handing the job back: {e:#}");
                }
            }
            Outcome::LostLease => {
                tracing::warn!(job = id, "lease lost (another worker has the job); stopped")
            }
            Outcome::Failed(why) => {
                tracing::error!(job = id, "job failed: {why}");
                if let Err(e) = self.store.fail_job(id, &self.owner, &why).await {
                    tracing::error!(job = id, "recording the failure: {e:#}");
                }
            }
        }
    }

    /// Run `work` on the blocking pool, renewing the lease and reporting progress until it
    /// ends. `work` gets the progress cell and the cancel flag (set on shutdown or when the
    /// lease is lost). Returns its result and whether the lease was lost.
    async fn supervise<T: Send + 'static>(
        &self,
        job: i64,
        on_progress: impl Fn(f64),
        work: impl FnOnce(&AtomicU64, &AtomicBool) -> anyhow::Result<T> + Send + 'static,
    ) -> (anyhow::Result<T>, bool) {
        let progress = Arc::new(AtomicU64::new(0f64.to_bits()));
        let cancel = Arc::new(AtomicBool::new(false));
        let (p2, c2) = (Arc::clone(&progress), Arc::clone(&cancel));
        let mut task = tokio::task::spawn_blocking(move || work(&p2, &c2));
        let mut tick = tokio::time::interval(HEARTBEAT);
        let mut lost = false;
        loop {
            tokio::select! {
                r = &mut task => {
                    let r = r.unwrap_or_else(|e| Err(anyhow::anyhow!("the job panicked: {e}")));
                    return (r, lost);
                }
                _ = tick.tick() => {
                    if self.stopping.load(Ordering::SeqCst) {
                        cancel.store(true, Ordering::SeqCst);
                    }
                    let p = f64::from_bits(progress.load(Ordering::Relaxed));
                    match self.store.heartbeat(job, &self.owner, p, self.cfg.lease).await {
                        Ok(true) => on_progress(p),
                        Ok(false) => {
                            lost = true;
                            cancel.store(true, Ordering::SeqCst);
                        }
                        // A busy database: the lease has margin; try again next tick.
                        Err(e) => tracing::warn!(job, "heartbeat: {e:#}"),
                    }
                }
            }
        }
    }

    /// Where temp files go (same file system as the media store).
    pub fn tmp_dir(&self) -> &std::path::Path {
        &self.cfg.tmp
    }

    fn is_stopping(&self) -> bool {
        self.stopping.load(Ordering::SeqCst)
    }
}
