//! Uploads streamed to a temp file under a cap, for every form and API that takes a file:
//! nothing is held in memory, and nothing is left behind on any error.

use super::AppState;
use crate::app::Error;
pub(super) use crate::tempfiles::TempFile;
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

/// A fresh temp file of this request in the jobs' temp directory, ending in `suffix`; gone
/// when the request ends, whichever way it ends.
pub(super) async fn temp_file(s: &AppState, suffix: &str) -> Result<TempFile, AppError> {
    let dir = s.ctx.jobs.tmp_dir().to_path_buf();
    let suffix = suffix.to_string();
    tokio::task::spawn_blocking(move || TempFile::new_in(&dir, &suffix))
        .await
        .map_err(|e| anyhow::anyhow!("temp file: {e}"))?
        .map_err(|e| anyhow::anyhow!("temp file: {e}").into())
}

/// A request body (the file itself) streamed to a temp file under `cap`; an empty body is
/// `empty` (400).
pub(super) async fn body_to_temp(
    s: &AppState,
    body: Body,
    empty: &str,
    cap: u64,
    suffix: &str,
) -> Result<TempFile, AppError> {
    let tmp = temp_file(s, suffix).await?;
    match stream_to(tmp.path(), body.into_data_stream(), cap).await? {
        0 => Err(Error::BadRequest(empty.to_string()).into()),
        _ => Ok(tmp),
    }
}

/// The most a text part of an upload form may hold (its name, licence, a message's text):
/// such forms take no body limit (the file streams under its own cap), so without this a
/// 300 MB `name` was held whole in memory.
pub(super) const MAX_FORM_TEXT: usize = 8 << 10;

/// A text part of a multipart form, read up to [`MAX_FORM_TEXT`] bytes; a longer one is
/// refused (413) without reading the rest into memory.
pub(super) async fn small_text(
    mut field: axum::extract::multipart::Field<'_>,
) -> Result<String, AppError> {
    let name = field.name().unwrap_or("").to_string();
    let mut buf = Vec::new();
    while let Some(chunk) = field
        .chunk()
        .await
        .map_err(|e| Error::BadRequest(format!("The form did not arrive whole: {e}.")))?
    {
        if buf.len() + chunk.len() > MAX_FORM_TEXT {
            return Err(Error::TooLarge(format!(
                "The field `{name}` is over {} KB.",
                MAX_FORM_TEXT >> 10
            ))
            .into());
        }
        buf.extend_from_slice(&chunk);
    }
    String::from_utf8(buf)
        .map_err(|_| Error::BadRequest(format!("The field `{name}` is not UTF-8 text.")).into())
}
