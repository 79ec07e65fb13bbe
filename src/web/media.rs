//! Media files with `Range` (video seeking) and static assets. Keys are content hashes: the
//! bytes behind a URL never change, so they are immutable to caches and their ETag is the key.

use super::AppState;
use crate::store::media::valid_key;
use crate::web::error::AppError;
use axum::extract::{Path, Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use tower::ServiceExt;

/// Whether a `Range` value is one we understand: `bytes=` and ranges of digits. Anything else
/// is ignored (RFC 9110 §14.2: a server may ignore Range), answering the whole file with 200.
pub(super) fn range_is_valid(v: &str) -> bool {
    let Some(spec) = v.trim().strip_prefix("bytes=") else {
        return false;
    };
    spec.split(',').all(|r| {
        let r = r.trim();
        match r.split_once('-') {
            Some((a, b)) => {
                let digits = |s: &str| s.bytes().all(|c| c.is_ascii_digit());
                (!a.is_empty() || !b.is_empty())
                    && digits(a)
                    && digits(b)
                    && (a.is_empty()
                        || b.is_empty()
                        || a.parse::<u64>().ok() <= b.parse::<u64>().ok())
            }
            None => false,
        }
    })
}

pub(super) async fn media(
    State(s): State<AppState>,
    Path(key): Path<String>,
    mut req: Request,
) -> Result<Response, AppError> {
    if !valid_key(&key) {
        return Err(AppError::not_found("No such file."));
    }
    let etag = format!("\"{key}\"");
    let h = req.headers_mut();
    let range_ok = h
        .get(header::RANGE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(range_is_valid);
    // If-Range: the range only applies to this very representation; our ETag is the content
    // hash, so a different validator means "send it all".
    let if_range_ok = h
        .get(header::IF_RANGE)
        .is_none_or(|v| v.to_str().is_ok_and(|v| v == etag));
    // Several ranges: the whole file with 200 (RFC 9110 §14.2 lets a server ignore Range;
    // ServeFile would answer a satisfiable multi-range 416).
    let several = h
        .get(header::RANGE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.contains(','));
    if !range_ok || !if_range_ok || several {
        h.remove(header::RANGE);
    }
    h.remove(header::IF_RANGE);
    let path = s.ctx.store.media_path(&key);
    let resp = tower_http::services::ServeFile::new(path)
        .oneshot(req)
        .await
        .map_err(|e| anyhow::anyhow!("serving media: {e}"))?;
    if resp.status() == StatusCode::NOT_FOUND {
        return Err(AppError::not_found("No such file."));
    }
    let mut resp = resp.map(axum::body::Body::new);
    let h = resp.headers_mut();
    h.insert(
        header::CACHE_CONTROL,
        HeaderValue::from_static("public, max-age=31536000, immutable"),
    );
    if let Ok(v) = HeaderValue::from_str(&etag) {
        h.insert(header::ETAG, v);
    }
    Ok(resp)
}

pub(super) async fn static_file(Path(file): Path<String>) -> Result<Response, AppError> {
    let (body, mime) = match file.as_str() {
        "style.css" => (
            include_str!("../../static/style.css"),
            "text/css; charset=utf-8",
        ),
        "app.js" => (
            include_str!("../../static/app.js"),
            "text/javascript; charset=utf-8",
        ),
        "admin.css" => (
            include_str!("../../static/admin.css"),
            "text/css; charset=utf-8",
        ),
        "admin.js" => (
            include_str!("../../static/admin.js"),
            "text/javascript; charset=utf-8",
        ),
        _ => return Err(AppError::not_found("No such file.")),
    };
    Ok((
        [
            (header::CONTENT_TYPE, mime),
            (header::CACHE_CONTROL, "public, max-age=3600"),
        ],
        body,
    )
        .into_response())
}

#[cfg(test)]
mod tests {
    use super::range_is_valid;

    #[test]
    fn only_well_formed_byte_ranges_are_honoured() {
        for ok in ["bytes=0-99", "bytes=100-", "bytes=-500", "bytes=0-1, 5-9"] {
            assert!(range_is_valid(ok), "{ok}");
        }
        for bad in [
            "bytes=abc",
            "items=0-1",
            "bytes=9-1",
            "bytes=-",
            "bytes=0-1;x",
            "0-1",
        ] {
            assert!(!range_is_valid(bad), "{bad}");
        }
    }
}
