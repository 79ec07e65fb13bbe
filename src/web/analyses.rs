//! `POST /api/v1/analyses` (the clip as the request body, streamed to a temp file under a
//! size cap) and `GET /api/v1/analyses/{id}`, behind an admin token like `/api/v1/admin`.

use super::AppState;
use crate::app::analyses::{self, Said, MAX_VIDEO_BYTES};
use crate::web::error::AppError;
use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::Json;

pub(super) async fn create(
    State(s): State<AppState>,
    super::limits::ClientIp(ip): super::limits::ClientIp,
    axum::Extension(who): axum::Extension<super::admin::Signed>,
    Query(said): Query<Said>,
    body: Body,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    let tmp = super::upload::body_to_temp(
        &s,
        body,
        "The request has no body: send the MP4 itself (Content-Type: video/mp4).",
        MAX_VIDEO_BYTES,
        "upload.mp4",
    )
    .await?;
    let id = analyses::create(&s.ctx, &who.admin.email, &ip.to_string(), tmp, said).await?;
    let base = &s.ctx.public_url;
    Ok((
        StatusCode::ACCEPTED,
        Json(serde_json::json!({
            "id": id,
            "state": "queued",
            "status_url": format!("{base}/api/v1/analyses/{id}"),
        })),
    ))
}

pub(super) async fn get(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<serde_json::Value>, AppError> {
    let a = analyses::by_id(&s.ctx, &id).await?;
    let base = &s.ctx.public_url;
    let result: Option<serde_json::Value> = a
        .result
        .as_deref()
        .and_then(|r| serde_json::from_str(r).ok());
    let media = result.as_ref().map(|r| {
        let url = |k: &str| {
            r.get(k)
                .and_then(|v| v.as_str())
                .map(|key| format!("{base}/media/{key}"))
        };
        serde_json::json!({
            "message": url("message"),
            "voice": url("voice"),
            "overlay": url("overlay"),
            "tracks_png": url("tracks_png"),
            "tracks_csv": url("tracks_csv"),
        })
    });
    Ok(Json(serde_json::json!({
        "id": a.id,
        "state": a.state,
        "progress": a.progress,
        "attempts": a.attempts,
        "error": a.error,
        "text": a.text,
        "lang": a.lang,
        "markers": a.markers,
        "markers_found": result.as_ref().and_then(|r| r.get("markers_found")).cloned(),
        "source": format!("{base}/media/{}", a.source_key),
        "frames": result.as_ref().and_then(|r| r.get("frames")).cloned(),
        "fps": result.as_ref().and_then(|r| r.get("fps")).cloned(),
        "bridged": result.as_ref().and_then(|r| r.get("bridged")).cloned(),
        "duration": result.as_ref().and_then(|r| r.get("duration")).cloned(),
        "media": media,
    })))
}
