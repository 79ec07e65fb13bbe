//! Analysing a performer's clip (issue 13): the upload is checked whole before anything is
//! queued, stored under its hash, and handed to an `analyse` job.

use super::{Ctx, Error, Result};
use crate::store::analyses::AnalysisRow;
use crate::tempfiles::TempFile;

/// Largest upload (a 60 s 1080p clip at a generous 25 Mbit/s is 190 MB).
pub const MAX_VIDEO_BYTES: u64 = 256 << 20;

/// What is said in the clip, when known.
#[derive(Debug, Clone, Default, serde::Deserialize)]
pub struct Said {
    /// The words.
    #[serde(default)]
    pub text: String,
    /// Their language (`en`, `yue`…).
    #[serde(default)]
    pub lang: String,
    /// Track 43 blue markers too (`markers=true`).
    #[serde(default)]
    pub markers: bool,
}

/// Queue the analysis of an uploaded clip already streamed to `tmp` (removed in any case
/// when the guard drops). A refusal is audited with its reason, like an accepted clip.
pub async fn create(
    ctx: &Ctx,
    actor: &str,
    address: &str,
    tmp: TempFile,
    said: Said,
) -> Result<String> {
    let refuse = |why: String| async move {
        ctx.store
            .audit(actor, "analysis.refused", "", &why, address)
            .await?;
        Err::<String, Error>(Error::Invalid(why))
    };
    if said.text.chars().count() > 500 {
        return refuse("The text is over 500 characters.".into()).await;
    }
    let lang_ok = said.lang.is_empty()
        || (said.lang.len() <= 12
            && said
                .lang
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-'));
    if !lang_ok {
        let why = format!(
            "`{}` is not a language code (en, yue, cmn-latn-pinyin…).",
            said.lang.chars().take(40).collect::<String>()
        );
        return refuse(why).await;
    }
    // Parse it now (tables only; no decoding): a bad file is refused with its reason.
    let check = tmp.path().to_path_buf();
    let verdict = tokio::task::spawn_blocking(move || -> std::result::Result<(), String> {
        let f = std::fs::File::open(&check).map_err(|e| e.to_string())?;
        vision::VideoReader::open(std::io::BufReader::new(f))
            .map(|_| ())
            .map_err(|e| e.to_string())
    })
    .await
    .map_err(|e| Error::Internal(anyhow::anyhow!("checking the upload: {e}")))?;
    if let Err(why) = verdict {
        return refuse(format!("This clip cannot be analysed: {why}.")).await;
    }
    let key = ctx
        .store
        .put_media_file(tmp.path().to_path_buf(), "video/mp4")
        .await?;
    let id = ctx
        .store
        .create_analysis(&key, said.text.trim(), said.lang.trim(), said.markers)
        .await?;
    ctx.store
        .audit(actor, "analysis.create", &id, said.text.trim(), address)
        .await?;
    ctx.jobs.kick();
    Ok(id)
}

/// One analysis.
pub async fn by_id(ctx: &Ctx, id: &str) -> Result<AnalysisRow> {
    ctx.store
        .analysis(id)
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no analysis {id}.")))
}
