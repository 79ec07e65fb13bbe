//! The `analyse` job: a performer's clip → a message directory (voice, lip track, overlay,
//! plots) made in a temp directory, then each file moved into the media store and recorded
//! with the job's end in one transaction.

use super::{Jobs, Outcome};
use crate::store::JobRow;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use studio::analysis::{analyze, AnalyzeOptions};
use studio::greeting::Cancelled;

/// The files of a message directory and their types.
const FILES: [(&str, &str, &str); 5] = [
    ("message", "message.json", "application/json"),
    ("voice", "voice.wav", "audio/wav"),
    ("overlay", "overlay.mp4", "video/mp4"),
    ("tracks_png", "tracks.png", "image/png"),
    ("tracks_csv", "tracks.csv", "text/csv"),
];

pub(super) async fn run(q: &Arc<Jobs>, job: &JobRow) -> anyhow::Result<Outcome> {
    let s = &q.store;
    let a = s
        .analysis_of_job(job.id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("job {} has no analysis", job.id))?;
    tracing::info!(analysis = %a.id, "analysis started");
    let video = s.media_path(&a.source_key);
    let out = q
        .cfg
        .tmp
        .join(crate::tempfiles::temp_name(&format!("analysis-{}", a.id)));
    let opts = AnalyzeOptions {
        text: (!a.text.is_empty()).then(|| a.text.clone()),
        lang: (!a.lang.is_empty()).then(|| a.lang.clone()),
        id: Some(format!("analysis-{}", a.id)),
        category: String::new(),
        overlay: true,
        markers: a.markers,
    };
    let dir = out.clone();
    let (result, lost) = q
        .supervise(
            job.id,
            |_| {},
            move |progress, cancel| {
                analyze(&video, &dir, &opts, &mut |done, total| {
                    let p = 0.95 * done as f64 / total.max(1) as f64;
                    progress.store(p.to_bits(), Ordering::Relaxed);
                    !cancel.load(Ordering::SeqCst)
                })
            },
        )
        .await;
    let report = match result {
        Ok(r) => r,
        Err(_) if lost => return Ok(Outcome::LostLease),
        Err(e) if e.downcast_ref::<Cancelled>().is_some() && q.is_stopping() => {
            return Ok(Outcome::Interrupted)
        }
        Err(e) => return Ok(Outcome::Failed(format!("{e:#}"))),
    };
    let mut keys = serde_json::Map::new();
    for (name, file, mime) in FILES {
        let key = s.put_media_file(out.join(file), mime).await?;
        keys.insert(name.into(), key.into());
    }
    // Only a marker analysis recognises expressions.
    if tokio::fs::try_exists(out.join("expressions.csv")).await? {
        let key = s
            .put_media_file(out.join("expressions.csv"), "text/csv")
            .await?;
        keys.insert("expressions_csv".into(), key.into());
    }
    let _ = tokio::fs::remove_dir_all(&out).await;
    let mut result = serde_json::json!({
        "frames": report.info.frames,
        "fps": report.info.fps,
        "width": report.info.width,
        "height": report.info.height,
        "duration": report.message.duration,
        "bridged": report.series.bridged(),
        "markers_found": report.markers,
        "expressions": report.expressions.iter().map(|e| serde_json::json!({
            "expression": e.expression.name(),
            "start": e.start,
            "end": e.end,
            "peak": e.peak,
        })).collect::<Vec<_>>(),
    });
    if let Some(m) = result.as_object_mut() {
        m.extend(keys);
    }
    if !s.finish_analysis(job.id, &q.owner, &result).await? {
        return Ok(Outcome::LostLease);
    }
    tracing::info!(analysis = %a.id, frames = report.info.frames, "analysis done");
    Ok(Outcome::Done)
}
