//! The JSON API under `/api/v1` (documented in `docs/api.md`).

use super::limits::ClientIp;
use super::AppState;
use crate::app::{catalogue, greetings, sending};
use crate::web::error::AppError;
use axum::body::Bytes;
use axum::extract::rejection::JsonRejection;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::{Deserialize, Serialize};

/// A JSON body, or the API's answer for a bad one: 422 for well-formed JSON of the wrong
/// shape, 415 without the JSON content type, 413 too large, 400 otherwise.
fn json_body<T>(body: Result<Json<T>, JsonRejection>) -> Result<T, AppError> {
    body.map(|Json(t)| t).map_err(|e| {
        let status = match e {
            JsonRejection::JsonDataError(_) => StatusCode::UNPROCESSABLE_ENTITY,
            JsonRejection::MissingJsonContentType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            _ if e.status() == StatusCode::PAYLOAD_TOO_LARGE => StatusCode::PAYLOAD_TOO_LARGE,
            _ => StatusCode::BAD_REQUEST,
        };
        AppError::new(status, e.body_text())
    })
}

fn cached_json(b: Bytes) -> Response {
    ([(header::CONTENT_TYPE, "application/json")], b).into_response()
}

fn to_bytes(v: serde_json::Value) -> Result<Bytes, AppError> {
    Ok(Bytes::from(
        serde_json::to_vec(&v).map_err(anyhow::Error::from)?,
    ))
}

pub(super) async fn healthz(
    State(s): State<AppState>,
) -> Result<Json<serde_json::Value>, AppError> {
    let pending = s.ctx.store.pending_jobs().await?;
    Ok(Json(
        serde_json::json!({ "status": "ok", "renders_pending": pending }),
    ))
}

pub(super) async fn categories(State(s): State<AppState>) -> Result<Response, AppError> {
    let body = s
        .pages
        .get_or(super::cache::key("api:categories", &[]), async {
            let cats = catalogue::categories(&s.ctx).await?;
            let base = &s.ctx.public_url;
            let v: Vec<_> = cats
                .into_iter()
                .map(|c| {
                    serde_json::json!({
                        "slug": c.slug, "title": c.title, "blurb": c.blurb, "messages": c.messages,
                        "thumbnail": c.thumb_key.map(|k| format!("{base}/media/{k}")),
                        "url": format!("{base}/api/v1/messages?category={}", c.slug),
                    })
                })
                .collect();
            to_bytes(serde_json::json!({ "categories": v }))
        })
        .await?;
    Ok(cached_json(body))
}

#[derive(Deserialize)]
pub(super) struct MessagesQuery {
    category: Option<String>,
    lang: Option<String>,
}

pub(super) async fn messages(
    State(s): State<AppState>,
    Query(q): Query<MessagesQuery>,
) -> Result<Response, AppError> {
    let key = super::cache::key("api:messages", &[q.category.as_deref(), q.lang.as_deref()]);
    let body = s
        .pages
        .get_or(key, async {
            let msgs =
                catalogue::messages(&s.ctx, q.category.as_deref(), q.lang.as_deref()).await?;
            to_bytes(serde_json::json!({ "messages": msgs }))
        })
        .await?;
    Ok(cached_json(body))
}

pub(super) async fn characters(
    State(s): State<AppState>,
) -> Result<Json<serde_json::Value>, AppError> {
    let base = &s.ctx.public_url;
    let v: Vec<_> = catalogue::characters(&s.ctx)
        .await?
        .into_iter()
        .map(|c| {
            serde_json::json!({
                "id": c.id, "slug": c.slug, "name": c.name, "version": c.version, "triangles": c.triangles,
                "portrait": c.poster_key.map(|k| format!("{base}/media/{k}")),
            })
        })
        .collect();
    Ok(Json(serde_json::json!({ "characters": v })))
}

#[derive(Serialize)]
pub(super) struct Created {
    id: String,
    status_url: String,
    share_url: String,
}

pub(super) async fn create(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    body: Result<Json<greetings::CreateRequest>, JsonRejection>,
) -> Result<(StatusCode, Json<Created>), AppError> {
    let (g, _) = greetings::create(&s.ctx, ip, json_body(body)?).await?;
    let base = &s.ctx.public_url;
    Ok((
        StatusCode::ACCEPTED,
        Json(Created {
            status_url: format!("{base}/api/v1/greetings/{}", g.id),
            share_url: format!("{base}/g/{}", g.token),
            id: g.id,
        }),
    ))
}

pub(super) async fn greeting(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<serde_json::Value>, AppError> {
    let v = greetings::by_id(&s.ctx, &id).await?;
    let base = &s.ctx.public_url;
    let url = |k: &Option<String>| k.as_ref().map(|k| format!("{base}/media/{k}"));
    Ok(Json(serde_json::json!({
        "id": v.greeting.id,
        "state": v.render.state,
        "progress": v.render.progress,
        "format": v.greeting.format,
        "media": { "mp4": url(&v.render.mp4_key), "gif": url(&v.render.gif_key), "poster": url(&v.render.poster_key) },
        "error": v.render.error,
        "share_url": format!("{base}/g/{}", v.greeting.token),
    })))
}

pub(super) async fn retry(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Path(id): Path<String>,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    greetings::retry(&s.ctx, ip, &id).await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(serde_json::json!({ "state": "queued" })),
    ))
}

pub(super) async fn send(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Path(id): Path<String>,
    headers: HeaderMap,
    body: Result<Json<sending::SendRequest>, JsonRejection>,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    let mut req = json_body(body)?;
    if let Some(k) = headers.get("idempotency-key") {
        let k = k.to_str().map_err(|_| {
            AppError::new(
                StatusCode::BAD_REQUEST,
                "Idempotency-Key: visible ASCII only",
            )
        })?;
        req.idempotency_key = Some(k.to_string());
    }
    let ids = sending::send(&s.ctx, ip, &id, req).await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(serde_json::json!({ "delivery_ids": ids })),
    ))
}

pub(super) async fn delivery(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<serde_json::Value>, AppError> {
    let d = s
        .ctx
        .store
        .delivery(&id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("no delivery {id}")))?;
    Ok(Json(serde_json::json!({
        "id": d.id, "greeting_id": d.greeting_id, "to": d.recipient,
        "state": d.state, "attempts": d.attempts, "error": d.error,
    })))
}
