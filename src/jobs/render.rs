//! The `render` job: a greeting movie and its GIF and poster, each encoded straight into a
//! temp file, then moved into the media store and recorded in one transaction.

use super::{Jobs, Outcome, Progress};
use crate::domain::{RenderFormat, RenderState};
use crate::store::JobRow;
use movie::Format;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use studio::greeting::{self, Cancelled, LoadedMessage};
use tracks::Message;

/// (output, MIME type, share of the progress bar) per render format.
fn plan(f: RenderFormat) -> Vec<(Format, &'static str, f64)> {
    match f {
        RenderFormat::Pc => vec![
            (Format::Pc, "video/mp4", 0.75),
            (Format::Gif, "image/gif", 0.2),
            (Format::Poster, "image/png", 0.05),
        ],
        RenderFormat::Mobile => vec![
            (Format::Mobile, "video/mp4", 0.6),
            (Format::Gif, "image/gif", 0.3),
            (Format::Poster, "image/png", 0.1),
        ],
        RenderFormat::Thumb => vec![
            (Format::Gif, "image/gif", 0.9),
            (Format::Poster, "image/png", 0.1),
        ],
    }
}

pub(super) async fn run(q: &Arc<Jobs>, job: &JobRow) -> anyhow::Result<Outcome> {
    let s = &q.store;
    let r = s
        .render_of_job(job.id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("job {} has no render", job.id))?;
    let rid = r.id;
    let send = |state: RenderState, progress: f64| {
        let _ = q.events.send(Progress {
            render: rid,
            state,
            progress,
        });
    };
    send(RenderState::Rendering, 0.0);
    tracing::info!(render = rid, format = %r.format, "render started");
    let m = s
        .message(r.message_id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("message {} is gone", r.message_id))?;
    let c = s
        .character(r.character_id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("character {} is gone", r.character_id))?;
    let head = q.heads.get(&c).await?;
    // Parsing tracks and decoding the voice are CPU work: the blocking pool.
    let wav_path = s.media_path(&m.voice_key);
    let tracks = m.tracks.clone();
    let msg = tokio::task::spawn_blocking(move || -> anyhow::Result<LoadedMessage> {
        let message = Message::from_json(&tracks).map_err(|e| anyhow::anyhow!("{e}"))?;
        let wav = std::fs::read(&wav_path)?;
        let voice = movie::read_wav(&wav)?;
        Ok(LoadedMessage { message, voice })
    })
    .await??;
    let tmp = q.cfg.tmp.clone();
    let format = r.format;
    let id = job.id;
    let (result, lost) = q
        .supervise(
            id,
            |p| send(RenderState::Rendering, p),
            move |progress, cancel| render_files(&head, &msg, format, id, &tmp, progress, cancel),
        )
        .await;
    let files = match result {
        Ok(files) => files,
        Err(_) if lost => return Ok(Outcome::LostLease),
        Err(e) if e.downcast_ref::<Cancelled>().is_some() && q.is_stopping() => {
            send(RenderState::Queued, 0.0);
            return Ok(Outcome::Interrupted);
        }
        Err(e) => {
            send(RenderState::Failed, 0.0);
            return Ok(Outcome::Failed(format!("{e:#}")));
        }
    };
    let mut keys: [Option<String>; 3] = Default::default();
    let mut pending = files.into_iter();
    while let Some((mime, path)) = pending.next() {
        match s.put_media_file(path, mime).await {
            Ok(key) => {
                let slot = match mime {
                    "video/mp4" => 0,
                    "image/gif" => 1,
                    _ => 2,
                };
                keys[slot] = Some(key);
            }
            Err(e) => {
                for (_, p) in pending {
                    let _ = tokio::fs::remove_file(p).await;
                }
                return Err(e);
            }
        }
    }
    let [mp4, gif, poster] = keys;
    if !s
        .finish_render(
            id,
            &q.owner,
            mp4.as_deref(),
            gif.as_deref(),
            poster.as_deref(),
        )
        .await?
    {
        // The media stays unreferenced and is collected later.
        return Ok(Outcome::LostLease);
    }
    send(RenderState::Done, 1.0);
    Ok(Outcome::Done)
}

/// Render every output of the plan into temp files; on any error (or cancellation) the
/// files made so far are removed.
fn render_files(
    head: &studio::cast::Head,
    msg: &LoadedMessage,
    format: RenderFormat,
    id: i64,
    tmp: &std::path::Path,
    progress: &AtomicU64,
    cancel: &AtomicBool,
) -> anyhow::Result<Vec<(&'static str, PathBuf)>> {
    std::fs::create_dir_all(tmp)?;
    let mut out: Vec<(&'static str, PathBuf)> = Vec::new();
    let mut base = 0.0;
    for (f, mime, share) in plan(format) {
        let path = tmp.join(crate::tempfiles::temp_name(&format!(
            "render-{id}-{}.{}",
            f.name(),
            f.extension()
        )));
        let cb = |done: usize, total: usize| {
            let p = base + share * done as f64 / total.max(1) as f64;
            progress.store(p.to_bits(), Ordering::Relaxed);
            !cancel.load(Ordering::SeqCst)
        };
        if let Err(e) = greeting::render(head, msg, None, f, &path, 1, &cb) {
            for (_, p) in &out {
                let _ = std::fs::remove_file(p);
            }
            return Err(e);
        }
        base += share;
        out.push((mime, path));
    }
    Ok(out)
}
