//! The `tts` job (issue 14): a text spoken by eSpeak NG with the voice, rate and pitch the
//! admin chose, in a temp directory; the voice goes into the media store and the draft message
//! is recorded with the job's end under its lease.

use super::{Jobs, Outcome};
use crate::store::editorial::TtsDone;
use crate::store::JobRow;
use std::sync::Arc;

pub(super) async fn run(q: &Arc<Jobs>, job: &JobRow) -> anyhow::Result<Outcome> {
    let s = &q.store;
    let r = s
        .tts_of_job(job.id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("job {} speaks no request", job.id))?;
    let category = s
        .all_categories()
        .await?
        .into_iter()
        .find(|c| c.id == r.category_id)
        .ok_or_else(|| anyhow::anyhow!("category {} is gone", r.category_id))?;
    let out = q
        .cfg
        .tmp
        .join(crate::tempfiles::temp_name(&format!("tts-{}", r.id)));
    let (dir, req, slug) = (out.clone(), r.clone(), category.slug.clone());
    let (result, lost) = q
        .supervise(
            job.id,
            |_| {},
            move |_, _| {
                let voice = studio::greeting::Speaker {
                    name: &req.voice,
                    wpm: req.rate as u32,
                    pitch: req.pitch as u32,
                };
                let id = format!("{slug}-{}-{}", req.lang, req.id);
                let m = studio::greeting::tts_with(
                    &req.text, None, &req.lang, voice, &id, &slug, &dir,
                )?;
                let json = serde_json::to_string_pretty(&m)?;
                Ok((m.duration, json))
            },
        )
        .await;
    let (duration, tracks) = match result {
        Ok(v) => v,
        Err(_) if lost => return Ok(Outcome::LostLease),
        Err(e) => {
            let _ = tokio::fs::remove_dir_all(&out).await;
            return Ok(Outcome::Failed(format!("{e:#}")));
        }
    };
    let voice_key = s.put_media_file(out.join("voice.wav"), "audio/wav").await?;
    let _ = tokio::fs::remove_dir_all(&out).await;
    let lang_name = espeak_name(&r.lang, &r.voice);
    let done = TtsDone {
        request: r.id,
        slug: category.slug,
        lang: (&r.lang, &lang_name),
        text: &r.text,
        duration,
        voice_key: &voice_key,
        tracks: &tracks,
    };
    match s.finish_tts(job.id, &q.owner, &done).await? {
        Some(m) => {
            tracing::info!(message = m, "message spoken");
            Ok(Outcome::Done)
        }
        None => Ok(Outcome::LostLease),
    }
}

/// The display name of a language: eSpeak's name of its voice, else the code.
fn espeak_name(code: &str, voice: &str) -> String {
    espeak::voices()
        .ok()
        .and_then(|v| {
            v.into_iter()
                .find(|x| x.identifier == voice || x.code == code)
        })
        .map(|v| v.name)
        .unwrap_or_else(|| code.to_string())
}
