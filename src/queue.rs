//! The durable render queue: jobs are rows (`renders`); a bounded pool of workers, one per core
//! by default, claims them and renders on the blocking pool, never on the async runtime.
//! Progress goes to the database (for polling) and to a broadcast channel (for server-sent
//! events). On shutdown running renders stop between frames and go back to the queue; on start
//! anything left `rendering` by a crash is queued again.

use crate::cast::{self, Head};
use crate::greeting::{self, Cancelled, LoadedMessage, Rigged};
use crate::store::{RenderRow, Store};
use facerig::tracks::Message;
use movie::Format;
use serde::Serialize;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::sync::{broadcast, Notify};

/// A progress event.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Progress {
    /// Render id.
    pub render: i64,
    /// queued, rendering, done, failed.
    pub state: String,
    /// 0..1.
    pub progress: f64,
}

/// The queue and its workers.
pub struct Queue {
    store: Store,
    wake: Notify,
    events: broadcast::Sender<Progress>,
    heads: Mutex<HashMap<String, Arc<(Head, RiggedParts)>>>,
    stopping: AtomicBool,
    tmp: std::path::PathBuf,
}

/// Lip calibration kept with a cached head.
pub struct RiggedParts {
    mouth: facerig::lipmap::MouthFrame,
    gains: facerig::lipmap::LipGains,
}

impl Queue {
    /// A queue over a store; temp files go to `tmp`.
    pub fn new(store: Store, tmp: std::path::PathBuf) -> Arc<Self> {
        let (events, _) = broadcast::channel(256);
        Arc::new(Self {
            store,
            wake: Notify::new(),
            events,
            heads: Mutex::new(HashMap::new()),
            stopping: AtomicBool::new(false),
            tmp,
        })
    }

    /// Subscribe to progress events.
    pub fn subscribe(&self) -> broadcast::Receiver<Progress> {
        self.events.subscribe()
    }

    /// A job was queued: wake a worker.
    pub fn kick(&self) {
        self.wake.notify_waiters();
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

    /// Stop taking jobs and interrupt running ones (they go back to the queue).
    pub fn stop(&self) {
        self.stopping.store(true, Ordering::SeqCst);
        self.wake.notify_waiters();
    }

    async fn worker(self: Arc<Self>) {
        while !self.stopping.load(Ordering::SeqCst) {
            match self.store.claim().await {
                Ok(Some(job)) => self.run(job).await,
                Ok(None) => {
                    let _ =
                        tokio::time::timeout(Duration::from_secs(2), self.wake.notified()).await;
                }
                Err(e) => {
                    tracing::error!("claiming a render: {e:#}");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
            }
        }
    }

    fn head(&self, slug: &str) -> anyhow::Result<Arc<(Head, RiggedParts)>> {
        if let Some(h) = self.heads.lock().ok().and_then(|m| m.get(slug).cloned()) {
            return Ok(h);
        }
        let head = cast::load(slug)?;
        let r = Rigged::new(&head);
        let parts = RiggedParts {
            mouth: r.mouth,
            gains: r.gains.clone(),
        };
        let h = Arc::new((head, parts));
        if let Ok(mut m) = self.heads.lock() {
            m.insert(slug.to_string(), Arc::clone(&h));
        }
        Ok(h)
    }

    async fn run(self: &Arc<Self>, job: RenderRow) {
        let id = job.id;
        tracing::info!(render = id, format = %job.format, "render started");
        let _ = self.events.send(Progress {
            render: id,
            state: "rendering".into(),
            progress: 0.0,
        });
        let prepared = self.prepare(&job).await;
        let result = match prepared {
            Err(e) => Err(e),
            Ok((slug, msg)) => {
                let progress = Arc::new(AtomicU64::new(0f64.to_bits()));
                let q = Arc::clone(self);
                let p2 = Arc::clone(&progress);
                let format = job.format.clone();
                let mut task = tokio::task::spawn_blocking(move || {
                    q.render_blocking(&slug, &msg, &format, id, &p2)
                });
                let mut tick = tokio::time::interval(Duration::from_millis(250));
                loop {
                    tokio::select! {
                        r = &mut task => break r.unwrap_or_else(|e| Err(anyhow::anyhow!("render panicked: {e}"))),
                        _ = tick.tick() => {
                            let p = f64::from_bits(progress.load(Ordering::Relaxed));
                            let _ = self.store.set_progress(id, p).await;
                            let _ = self.events.send(Progress { render: id, state: "rendering".into(), progress: p });
                        }
                    }
                }
            }
        };
        let outcome = match result {
            Ok(files) => self.store_outputs(id, files).await,
            Err(e) => Err(e),
        };
        match outcome {
            Ok(()) => {
                tracing::info!(render = id, "render done");
                let _ = self.events.send(Progress {
                    render: id,
                    state: "done".into(),
                    progress: 1.0,
                });
            }
            Err(e) if e.downcast_ref::<Cancelled>().is_some() => {
                tracing::info!(render = id, "render interrupted by shutdown; queued again");
                let _ = self.store.requeue(id).await;
            }
            Err(e) => {
                tracing::error!(render = id, "render failed: {e:#}");
                let _ = self.store.fail(id, &format!("{e:#}")).await;
                let _ = self.events.send(Progress {
                    render: id,
                    state: "failed".into(),
                    progress: 0.0,
                });
            }
        }
    }

    async fn prepare(&self, job: &RenderRow) -> anyhow::Result<(String, LoadedMessage)> {
        let m = self
            .store
            .message(job.message_id)
            .await?
            .ok_or_else(|| anyhow::anyhow!("message {} is gone", job.message_id))?;
        let c = self
            .store
            .character(job.character_id)
            .await?
            .ok_or_else(|| anyhow::anyhow!("character {} is gone", job.character_id))?;
        let message = Message::from_json(&m.tracks).map_err(|e| anyhow::anyhow!("{e}"))?;
        let wav = tokio::fs::read(self.store.media_path(&m.voice_key)).await?;
        let voice = movie::read_wav(&wav)?;
        Ok((c.slug, LoadedMessage { message, voice }))
    }

    /// The outputs of one job: (mime, temp file).
    fn render_blocking(
        &self,
        slug: &str,
        msg: &LoadedMessage,
        format: &str,
        id: i64,
        progress: &AtomicU64,
    ) -> anyhow::Result<Vec<(&'static str, std::path::PathBuf)>> {
        let h = self.head(slug)?;
        let rig = Rigged {
            head: &h.0,
            mouth: h.1.mouth,
            gains: h.1.gains.clone(),
        };
        // Share of the progress bar per output.
        let plan: Vec<(Format, &'static str, f64)> = match format {
            "pc" => vec![
                (Format::Pc, "video/mp4", 0.75),
                (Format::Gif, "image/gif", 0.2),
                (Format::Poster, "image/png", 0.05),
            ],
            "mobile" => vec![
                (Format::Mobile, "video/mp4", 0.6),
                (Format::Gif, "image/gif", 0.3),
                (Format::Poster, "image/png", 0.1),
            ],
            "thumb" => vec![
                (Format::Gif, "image/gif", 0.9),
                (Format::Poster, "image/png", 0.1),
            ],
            other => anyhow::bail!("unknown render format `{other}`"),
        };
        std::fs::create_dir_all(&self.tmp)?;
        let mut out = Vec::new();
        let mut base = 0.0;
        for (f, mime, share) in plan {
            let path = self
                .tmp
                .join(format!("render-{id}-{}.{}", f.name(), f.extension()));
            let stop = &self.stopping;
            let cb = |done: usize, total: usize| {
                let p = base + share * done as f64 / total.max(1) as f64;
                progress.store(p.to_bits(), Ordering::Relaxed);
                !stop.load(Ordering::SeqCst)
            };
            greeting::render(&rig, msg, None, f, &path, 1, &cb)?;
            base += share;
            out.push((mime, path));
        }
        Ok(out)
    }

    async fn store_outputs(
        &self,
        id: i64,
        files: Vec<(&'static str, std::path::PathBuf)>,
    ) -> anyhow::Result<()> {
        let (mut mp4, mut gif, mut poster) = (None, None, None);
        for (mime, path) in files {
            let bytes = tokio::fs::read(&path).await?;
            let key = self.store.put_media(&bytes, mime).await?;
            let _ = tokio::fs::remove_file(&path).await;
            match mime {
                "video/mp4" => mp4 = Some(key),
                "image/gif" => gif = Some(key),
                _ => poster = Some(key),
            }
        }
        self.store
            .finish(id, mp4.as_deref(), gif.as_deref(), poster.as_deref())
            .await
    }
}
