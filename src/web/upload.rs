//! Uploads streamed to a temp file under a cap, for every form and API that takes a file:
//! nothing is held in memory, and nothing is left behind on any error.

use super::AppState;
use crate::app::Error;
use crate::web::error::AppError;
use axum::body::Body;
use futures_util::StreamExt;
use tokio::io::AsyncWriteExt;

/// Write a stream to `path`, at most `cap` bytes; how many were written.
pub(super) async fn stream_to<S, E>(
    path: &std::path::Path,
    mut stream: S,
    cap: u64,
) -> Result<u64, AppError>
where
    S: futures_util::Stream<Item = Result<axum::body::Bytes, E>> + Unpin,
    E: std::fmt::Display,
{
    let mut f = tokio::fs::File::create(path)
        .await
        .map_err(|e| anyhow::anyhow!("temp file: {e}"))?;
    let mut n = 0u64;
    while let Some(chunk) = stream.next().await {
        let chunk = chunk.map_err(|e| Error::BadRequest(format!("The upload broke off: {e}.")))?;
        n += chunk.len() as u64;
        if n > cap {
            drain(&mut stream).await;
            return Err(Error::TooLarge(format!(
                "The file is over the limit of {} MB.",
                cap >> 20
            ))
            .into());
        }
        f.write_all(&chunk)
            .await
            .map_err(|e| anyhow::anyhow!("writing the upload: {e}"))?;
    }
    f.sync_all()
        .await
        .map_err(|e| anyhow::anyhow!("writing the upload: {e}"))?;
    Ok(n)
}

/// How much of a refused upload is still read (and thrown away) before the 413 goes out, and
/// for how long at most.
const DRAIN: (u64, std::time::Duration) = (16 << 20, std::time::Duration::from_secs(5));

/// Read on past the cap for a while. A server that stops reading and closes leaves the
/// client's unsent bytes to be answered by a reset, so the client reports a broken pipe and
/// never reads the 413 (one test run in about twenty did, on a 33 MB file against 32 MB).
/// A body far over the cap still gets cut off, after [`DRAIN`].
async fn drain<S, E>(stream: &mut S)
where
    S: futures_util::Stream<Item = Result<axum::body::Bytes, E>> + Unpin,
{
    let _ = tokio::time::timeout(DRAIN.1, async {
        let mut n = 0u64;
        while let Some(Ok(chunk)) = stream.next().await {
            n += chunk.len() as u64;
            if n > DRAIN.0 {
                break;
            }
        }
    })
    .await;
}

/// A fresh temp path in the jobs' temp directory, ending in `suffix`.
pub(super) fn temp_path(s: &AppState, suffix: &str) -> std::path::PathBuf {
    s.ctx
        .jobs
        .tmp_dir()
        .join(crate::tempfiles::temp_name(suffix))
}

/// Make sure the temp file's directory exists.
pub(super) async fn ensure_tmp(p: &std::path::Path) -> Result<(), AppError> {
    if let Some(d) = p.parent() {
        tokio::fs::create_dir_all(d)
            .await
            .map_err(|e| anyhow::anyhow!("temp dir: {e}"))?;
    }
    Ok(())
}

/// A request body (the file itself) streamed to a temp file under `cap`; an empty body is
/// `empty` (400).
pub(super) async fn body_to_temp(
    s: &AppState,
    body: Body,
    empty: &str,
    cap: u64,
    suffix: &str,
) -> Result<std::path::PathBuf, AppError> {
    let tmp = temp_path(s, suffix);
    ensure_tmp(&tmp).await?;
    match stream_to(&tmp, body.into_data_stream(), cap).await {
        Ok(n) if n > 0 => Ok(tmp),
        Ok(_) => {
            let _ = tokio::fs::remove_file(&tmp).await;
            Err(Error::BadRequest(empty.to_string()).into())
        }
        Err(e) => {
            let _ = tokio::fs::remove_file(&tmp).await;
            Err(e)
        }
    }
}
