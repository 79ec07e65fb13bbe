//! Messages from a recorded voice or a performer's video (issue 14): the two upload forms on
//! `/admin/messages` and their API twins. The file is streamed to a temp file under its cap and
//! handed to `app::sources`, which decodes it whole before keeping anything.

use super::admin::Signed;
use super::admin_catalogue::{categories_with, messages_with, who};
use super::limits::ClientIp;
use super::{upload, AppState};
use crate::app::sources::{self, SourceAsk, Upload};
use crate::app::{analyses::MAX_VIDEO_BYTES, Error};
use crate::web::error::AppError;
use axum::body::Body;
use axum::extract::{Multipart, Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Redirect, Response};
use axum::{Extension, Json};
use serde::Deserialize;

#[derive(Deserialize)]
pub(super) struct CsrfQuery {
    #[serde(default)]
    csrf: String,
}

/// Which form: its kind, cap and the words of its refusals.
#[derive(Clone, Copy)]
enum Kind {
    Voice,
    Video,
}

impl Kind {
    fn cap(self) -> u64 {
        match self {
            Kind::Voice => sources::MAX_VOICE_BYTES,
            Kind::Video => MAX_VIDEO_BYTES,
        }
    }

    fn upload(self, name: &str) -> Upload {
        match self {
            Kind::Voice => Upload::Voice {
                ext: sources::extension_of(name),
            },
            Kind::Video => Upload::Video,
        }
    }

    fn choose(self) -> &'static str {
        match self {
            Kind::Voice => "Choose a recording (WAV, MP3, OGG, FLAC or M4A) to upload.",
            Kind::Video => "Choose the performer's MP4 clip to upload.",
        }
    }
}

/// `POST /admin/messages/voice` (multipart: category, voice, text, file; CSRF in the query).
pub(super) async fn voice_form(
    s: State<AppState>,
    ip: ClientIp,
    signed: Extension<Signed>,
    headers: HeaderMap,
    q: Query<CsrfQuery>,
    form: Multipart,
) -> Result<Response, AppError> {
    upload_form(Kind::Voice, s, ip, signed, headers, q, form).await
}

/// `POST /admin/messages/video` (multipart: category, voice, text, file; CSRF in the query).
pub(super) async fn video_form(
    s: State<AppState>,
    ip: ClientIp,
    signed: Extension<Signed>,
    headers: HeaderMap,
    q: Query<CsrfQuery>,
    form: Multipart,
) -> Result<Response, AppError> {
    upload_form(Kind::Video, s, ip, signed, headers, q, form).await
}

async fn upload_form(
    kind: Kind,
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    headers: HeaderMap,
    Query(q): Query<CsrfQuery>,
    mut form: Multipart,
) -> Result<Response, AppError> {
    signed.check(&s, &q.csrf, &headers)?;
    let tmp = upload::temp_file(&s, "message-upload").await?;
    let mut ask = SourceAsk::default();
    let (mut got, mut name) = (0u64, String::new());
    let read: Result<(), AppError> = async {
        while let Some(field) = form
            .next_field()
            .await
            .map_err(|e| Error::BadRequest(format!("The form did not arrive whole: {e}.")))?
        {
            match field.name().unwrap_or("") {
                "file" => {
                    name = field.file_name().unwrap_or("").to_string();
                    got = upload::stream_to(tmp.path(), field, kind.cap()).await?;
                }
                f @ ("category" | "voice" | "text") => {
                    let f = f.to_string();
                    let v = upload::small_text(field).await?;
                    let v: String = v.chars().take(2000).collect();
                    match f.as_str() {
                        "category" => ask.category = v,
                        "voice" => ask.voice = v,
                        _ => ask.text = v,
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }
    .await;
    if let Err(e) = read {
        if e.status == StatusCode::PAYLOAD_TOO_LARGE {
            return messages_with(&s, &signed, e.message, e.status).await;
        }
        return Err(e);
    }
    if got == 0 {
        let why = if name.is_empty() {
            kind.choose().to_string()
        } else {
            format!("`{name}` is empty (zero bytes): there is no sound in it.")
        };
        return messages_with(&s, &signed, why, StatusCode::UNPROCESSABLE_ENTITY).await;
    }
    let w = who(&signed, ip);
    match sources::message_from_upload(&s.ctx.store, &s.ctx.jobs, &w, &ask, kind.upload(&name), tmp)
        .await
    {
        Ok(id) => Ok(Redirect::to(&format!("/admin/speech/{id}")).into_response()),
        Err(e @ (Error::Invalid(_) | Error::Conflict(_))) => {
            messages_with(&s, &signed, e.to_string(), StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

/// The API's query: the form's fields, and the file's name for its extension.
#[derive(Deserialize)]
pub(super) struct SourceQuery {
    #[serde(flatten)]
    ask: SourceAsk,
    /// `take.mp3`: the extension helps the decoder (optional).
    #[serde(default)]
    name: String,
}

/// `POST /api/v1/admin/messages/voice?category=…&voice=…&text=…&name=take.mp3`, the file as
/// the body.
pub(super) async fn voice_api(
    s: State<AppState>,
    ip: ClientIp,
    signed: Extension<Signed>,
    q: Query<SourceQuery>,
    body: Body,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    upload_api(Kind::Voice, s, ip, signed, q, body).await
}

/// `POST /api/v1/admin/messages/video?category=…&voice=…&text=…`, the MP4 as the body.
pub(super) async fn video_api(
    s: State<AppState>,
    ip: ClientIp,
    signed: Extension<Signed>,
    q: Query<SourceQuery>,
    body: Body,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    upload_api(Kind::Video, s, ip, signed, q, body).await
}

async fn upload_api(
    kind: Kind,
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Query(q): Query<SourceQuery>,
    body: Body,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    let tmp = upload::body_to_temp(
        &s,
        body,
        "The request has no body (a zero-length file): send the file itself.",
        kind.cap(),
        "message-upload",
    )
    .await?;
    let id = sources::message_from_upload(
        &s.ctx.store,
        &s.ctx.jobs,
        &who(&signed, ip),
        &q.ask,
        kind.upload(&q.name),
        tmp,
    )
    .await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(serde_json::json!({
            "speech": id,
            "status_url": format!("{}/api/v1/admin/speech/{id}", s.ctx.public_url),
        })),
    ))
}

#[derive(Deserialize)]
pub(super) struct CategoryPath {
    id: i64,
}

/// `POST /admin/categories/{id}/thumb-upload` (multipart `file`; CSRF in the query).
pub(super) async fn thumb_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    headers: HeaderMap,
    Query(q): Query<CsrfQuery>,
    axum::extract::Path(p): axum::extract::Path<CategoryPath>,
    mut form: Multipart,
) -> Result<Response, AppError> {
    signed.check(&s, &q.csrf, &headers)?;
    let tmp = upload::temp_file(&s, "thumb-upload").await?;
    let mut got = 0u64;
    let read: Result<(), AppError> = async {
        while let Some(field) = form
            .next_field()
            .await
            .map_err(|e| Error::BadRequest(format!("The form did not arrive whole: {e}.")))?
        {
            if field.name() == Some("file") {
                got = upload::stream_to(tmp.path(), field, sources::MAX_THUMB_BYTES).await?;
            }
        }
        Ok(())
    }
    .await;
    if let Err(e) = read {
        return categories_with(&s, &signed, e.message, e.status).await;
    }
    if got == 0 {
        return categories_with(
            &s,
            &signed,
            "Choose a picture (PNG, JPEG, WebP or GIF) to upload.".into(),
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
    }
    match sources::category_thumb_upload(&s.ctx.store, &who(&signed, ip), p.id, tmp).await {
        Ok(_) => {
            s.pages.clear();
            Ok(Redirect::to("/admin/categories").into_response())
        }
        Err(Error::Invalid(e)) => {
            categories_with(&s, &signed, e, StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

/// `POST /api/v1/admin/categories/{id}/thumb`, the picture as the body.
pub(super) async fn thumb_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    axum::extract::Path(p): axum::extract::Path<CategoryPath>,
    body: Body,
) -> Result<Json<serde_json::Value>, AppError> {
    let tmp = upload::body_to_temp(
        &s,
        body,
        "The request has no body: send the picture itself.",
        sources::MAX_THUMB_BYTES,
        "thumb-upload",
    )
    .await?;
    let key = sources::category_thumb_upload(&s.ctx.store, &who(&signed, ip), p.id, tmp).await?;
    s.pages.clear();
    Ok(Json(
        serde_json::json!({"category": p.id, "thumbnail": key}),
    ))
}
