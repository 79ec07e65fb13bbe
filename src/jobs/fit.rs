//! The `fit` job (issue 11): an uploaded character's rig placed and calibrated, its levels of
//! detail built, and the approval pictures and the 3-second talking test made in a temp
//! directory; each file goes into the media store and the fit is recorded with the job's end
//! under its lease. A fit of an old version (the landmarks moved meanwhile) finishes its job
//! but does not make the character ready.

use super::{Jobs, Outcome};
use crate::store::uploads::FitDone;
use crate::store::JobRow;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use studio::greeting::Cancelled;

const FILES: [(&str, &str, &str); 5] = [
    ("sheet", "sheet.png", "image/png"),
    ("poster", "poster.png", "image/png"),
    ("front", "front.png", "image/png"),
    ("side", "side.png", "image/png"),
    ("movie", "talk.mp4", "video/mp4"),
];

pub(super) async fn run(q: &Arc<Jobs>, job: &JobRow) -> anyhow::Result<Outcome> {
    let s = &q.store;
    let row = s
        .upload_of_fit_job(job.id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("job {} fits no character", job.id))?;
    let c = s
        .character(row.id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("character {} is gone", row.id))?;
    let version = c.version;
    let t = std::time::Instant::now();
    // The head cache places the rig (the fit proper) on the blocking pool.
    let head = q.heads.get(&c).await?;
    let rig_seconds = t.elapsed().as_secs_f64();
    let out = q
        .cfg
        .tmp
        .join(crate::tempfiles::temp_name(&format!("fit-{}", row.id)));
    tokio::fs::create_dir_all(&out).await?;
    let confidences: std::collections::HashMap<String, f32> = row
        .report
        .as_deref()
        .and_then(|r| serde_json::from_str::<serde_json::Value>(r).ok())
        .and_then(|r| r.get("guesses").cloned())
        .and_then(|g| serde_json::from_value::<Vec<GuessConf>>(g).ok())
        .map(|v| v.into_iter().map(|g| (g.name, g.confidence)).collect())
        .unwrap_or_default();
    let placed = row.placed_names();
    let dir = out.clone();
    let (result, lost) = q
        .supervise(
            job.id,
            |_| {},
            move |progress, cancel| {
                let t = std::time::Instant::now();
                let lod = (
                    head.lod_for(480).indices.len() / 3,
                    head.lod_for(240).indices.len() / 3,
                );
                let lod_seconds = t.elapsed().as_secs_f64();
                progress.store(0.2f64.to_bits(), Ordering::Relaxed);
                let dots = studio::fitting::dots(
                    &head.landmarks,
                    &|n| confidences.get(n).copied().unwrap_or(0.5),
                    &placed,
                );
                let pictures = studio::fitting::pictures(&head, &dots, &dir)?;
                progress.store(0.4f64.to_bits(), Ordering::Relaxed);
                let movie = studio::fitting::test_movie(&head, &dir, 1, &|done, total| {
                    let p = 0.4 + 0.55 * done as f64 / total.max(1) as f64;
                    progress.store(p.to_bits(), Ordering::Relaxed);
                    !cancel.load(Ordering::SeqCst)
                })?;
                Ok((
                    head.mesh.triangle_count(),
                    lod,
                    lod_seconds,
                    pictures,
                    movie,
                    studio::fitting::rig_warnings(&head),
                ))
            },
        )
        .await;
    let (triangles, lod, lod_seconds, pictures, movie, warnings) = match result {
        Ok(r) => r,
        Err(_) if lost => return Ok(Outcome::LostLease),
        Err(e) if e.downcast_ref::<Cancelled>().is_some() && q.is_stopping() => {
            let _ = tokio::fs::remove_dir_all(&out).await;
            return Ok(Outcome::Interrupted);
        }
        Err(e) => {
            let _ = tokio::fs::remove_dir_all(&out).await;
            return Ok(Outcome::Failed(format!("{e:#}")));
        }
    };
    let mut fit = serde_json::json!({
        "version": version,
        "triangles": triangles,
        "lod_triangles": [lod.0, lod.1],
        "seconds": {"rig": rig_seconds, "lod": lod_seconds, "pictures": pictures, "movie": movie},
        "warnings": warnings,
    });
    let mut poster = String::new();
    for (name, file, mime) in FILES {
        let key = s.put_media_file(out.join(file), mime).await?;
        if name == "poster" {
            poster = key.clone();
        }
        fit[name] = key.into();
    }
    let _ = tokio::fs::remove_dir_all(&out).await;
    let done = FitDone {
        id: row.id,
        version,
        fit: &fit.to_string(),
        poster: &poster,
        triangles: triangles as i64,
    };
    if !s.finish_fit(job.id, &q.owner, &done).await? {
        return Ok(Outcome::LostLease);
    }
    tracing::info!(character = row.id, version, "fit done");
    Ok(Outcome::Done)
}

#[derive(serde::Deserialize)]
struct GuessConf {
    name: String,
    confidence: f32,
}
