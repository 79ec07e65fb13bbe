//! The admin's catalogue (issue 14): categories (`/admin/categories`), messages
//! (`/admin/messages`: the list and the "from text" form), a speech request's progress, and a
//! message's review page (voice, the phoneme and expression plot, the key-frame editor with
//! presets, a preview movie through the render queue, publish and retire). The same as JSON
//! under `/api/v1/admin/`.

use super::admin::Signed;
use super::limits::ClientIp;
use super::AppState;
use crate::app::characters::Who;
use crate::app::editorial::{self, KeyAsk, SpeechAsk, VoiceChoice};
use crate::domain::MessageState;
use crate::store::editorial::{CategoryAdminRow, MessageAdminRow};
use crate::web::error::AppError;
use askama::Template;
use axum::extract::rejection::FormRejection;
use axum::extract::{Path, Query, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{Html, IntoResponse, Redirect, Response};
use axum::{Extension, Form, Json};
use serde::Deserialize;

pub(super) fn who(s: &Signed, ip: std::net::IpAddr) -> Who {
    Who {
        actor: s.admin.email.clone(),
        address: ip.to_string(),
    }
}

fn form<T>(f: Result<Form<T>, FormRejection>) -> Result<T, AppError> {
    f.map(|Form(v)| v)
        .map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))
}

#[derive(Template)]
#[template(path = "admin/categories.html")]
struct CategoriesPage {
    who: String,
    csrf: String,
    categories: Vec<CategoryAdminRow>,
    /// (id, category slug, text) of every message, for the thumbnail choice.
    messages: Vec<(i64, String, String)>,
    characters: Vec<(i64, String)>,
    error: String,
}

pub(super) async fn categories_page(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
) -> Result<Response, AppError> {
    categories_with(&s, &signed, String::new(), StatusCode::OK).await
}

pub(super) async fn categories_with(
    s: &AppState,
    signed: &Signed,
    error: String,
    status: StatusCode,
) -> Result<Response, AppError> {
    let page = CategoriesPage {
        who: signed.admin.email.clone(),
        csrf: signed.csrf(s),
        categories: s.ctx.store.all_categories().await?,
        messages: s
            .ctx
            .store
            .all_messages()
            .await?
            .into_iter()
            .map(|m| (m.id, m.category, m.text.chars().take(50).collect()))
            .collect(),
        characters: s
            .ctx
            .store
            .characters()
            .await?
            .into_iter()
            .map(|c| (c.id, c.name))
            .collect(),
        error,
    };
    Ok((status, Html(page.render()?)).into_response())
}

#[derive(Deserialize)]
pub(super) struct CategoryForm {
    csrf: String,
    slug: String,
    title: String,
    #[serde(default)]
    blurb: String,
}

pub(super) async fn category_create(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    headers: HeaderMap,
    f: Result<Form<CategoryForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    match editorial::create_category(&s.ctx.store, &who(&signed, ip), &f.slug, &f.title, &f.blurb)
        .await
    {
        Ok(_) => {
            s.pages.clear();
            Ok(Redirect::to("/admin/categories").into_response())
        }
        Err(e @ (crate::app::Error::Invalid(_) | crate::app::Error::Conflict(_))) => {
            categories_with(&s, &signed, e.to_string(), StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

pub(super) async fn category_update(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    f: Result<Form<CategoryForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    match editorial::update_category(
        &s.ctx.store,
        &who(&signed, ip),
        id,
        &f.slug,
        &f.title,
        &f.blurb,
    )
    .await
    {
        Ok(()) => {
            s.pages.clear();
            Ok(Redirect::to("/admin/categories").into_response())
        }
        Err(e @ (crate::app::Error::Invalid(_) | crate::app::Error::Conflict(_))) => {
            categories_with(&s, &signed, e.to_string(), StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

#[derive(Deserialize)]
pub(super) struct ThumbForm {
    csrf: String,
    message: i64,
    character: i64,
}

pub(super) async fn category_thumb(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    f: Result<Form<ThumbForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    match editorial::category_thumb(
        &s.ctx.store,
        &s.ctx.jobs,
        &who(&signed, ip),
        id,
        f.message,
        f.character,
    )
    .await
    {
        Ok(_) => {
            s.pages.clear();
            Ok(Redirect::to("/admin/categories").into_response())
        }
        Err(e @ crate::app::Error::Invalid(_)) => {
            categories_with(&s, &signed, e.to_string(), StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

#[derive(Deserialize)]
pub(super) struct CsrfForm {
    csrf: String,
}

#[derive(Deserialize)]
pub(super) struct IdAction {
    id: i64,
    action: String,
}

pub(super) async fn category_action(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(p): Path<IdAction>,
    headers: HeaderMap,
    f: Result<Form<CsrfForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    editorial::category_action(&s.ctx.store, &who(&signed, ip), p.id, &p.action).await?;
    s.pages.clear();
    Ok(Redirect::to("/admin/categories").into_response())
}

#[derive(Template)]
#[template(path = "admin/messages.html")]
struct MessagesPage {
    who: String,
    csrf: String,
    messages: Vec<MessageAdminRow>,
    categories: Vec<CategoryAdminRow>,
    voices: Vec<VoiceChoice>,
    error: String,
}

pub(super) async fn messages_page(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
) -> Result<Response, AppError> {
    messages_with(&s, &signed, String::new(), StatusCode::OK).await
}

pub(super) async fn messages_with(
    s: &AppState,
    signed: &Signed,
    error: String,
    status: StatusCode,
) -> Result<Response, AppError> {
    let voices = tokio::task::spawn_blocking(editorial::voices)
        .await
        .map_err(anyhow::Error::from)?;
    let page = MessagesPage {
        who: signed.admin.email.clone(),
        csrf: signed.csrf(s),
        messages: s.ctx.store.all_messages().await?,
        categories: s.ctx.store.all_categories().await?,
        voices,
        error,
    };
    Ok((status, Html(page.render()?)).into_response())
}

/// The form's fields as text (a flattened struct loses the numbers' types in form decoding).
#[derive(Deserialize)]
pub(super) struct SpeechForm {
    csrf: String,
    #[serde(default)]
    category: String,
    #[serde(default)]
    text: String,
    #[serde(default)]
    voice: String,
    #[serde(default)]
    rate: String,
    #[serde(default)]
    pitch: String,
}

pub(super) async fn message_from_text(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    headers: HeaderMap,
    f: Result<Form<SpeechForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    let number = |v: &str, what: &str| -> Result<Option<u32>, AppError> {
        let v = v.trim();
        if v.is_empty() {
            return Ok(None);
        }
        v.parse().map(Some).map_err(|_| {
            AppError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                format!("The {what} is a whole number."),
            )
        })
    };
    let ask = SpeechAsk {
        category: f.category,
        text: f.text,
        voice: f.voice,
        rate: number(&f.rate, "rate")?,
        pitch: number(&f.pitch, "pitch")?,
    };
    match editorial::message_from_text(&s.ctx.store, &s.ctx.jobs, &who(&signed, ip), &ask).await {
        Ok(id) => Ok(Redirect::to(&format!("/admin/speech/{id}")).into_response()),
        Err(e @ (crate::app::Error::Invalid(_) | crate::app::Error::Conflict(_))) => {
            messages_with(&s, &signed, e.to_string(), StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

#[derive(Template)]
#[template(path = "admin/speech.html")]
struct SpeechPage {
    who: String,
    csrf: String,
    text: String,
    state: String,
    error: String,
    source: String,
    progress: u32,
}

/// A speech request: its progress until the job makes the message, then its review page.
pub(super) async fn speech_page(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
) -> Result<Response, AppError> {
    let r = s
        .ctx
        .store
        .tts_request(id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("There is no speech request {id}.")))?;
    if let Some(m) = r.message_id {
        return Ok(Redirect::to(&format!("/admin/messages/{m}")).into_response());
    }
    let job = s.ctx.store.job(r.job_id).await?;
    let page = SpeechPage {
        who: signed.admin.email.clone(),
        csrf: signed.csrf(&s),
        text: r.text,
        state: job
            .as_ref()
            .map(|j| j.state.to_string())
            .unwrap_or_default(),
        progress: job
            .as_ref()
            .map_or(0, |j| (j.progress * 100.0).round() as u32),
        error: job.and_then(|j| j.error).unwrap_or_default(),
        source: r.source,
    };
    Ok(Html(page.render()?).into_response())
}

/// A preview render as the review page shows it.
pub(super) struct PreviewView {
    id: i64,
    state: String,
    progress: u32,
    mp4: String,
    poster: String,
    error: String,
}

#[derive(Template)]
#[template(path = "admin/message.html")]
struct MessagePage {
    who: String,
    csrf: String,
    m: MessageAdminRow,
    state: &'static str,
    keys: Vec<KeyAsk>,
    blank_keys: usize,
    plot: String,
    characters: Vec<(i64, String)>,
    preview: Option<PreviewView>,
    /// Messages in other languages it could be grouped with: (id, lang, text).
    others: Vec<(i64, String, String)>,
    /// Its group now: (id, lang).
    group: Vec<(i64, String)>,
    error: String,
}

#[derive(Deserialize)]
pub(super) struct RenderQuery {
    render: Option<i64>,
    error: Option<String>,
}

pub(super) async fn message_page(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    Query(q): Query<RenderQuery>,
) -> Result<Response, AppError> {
    let m = editorial::message(&s.ctx.store, id).await?;
    let preview = match q.render {
        Some(r) => s
            .ctx
            .store
            .render(r)
            .await?
            .filter(|r| r.message_id == id)
            .map(|r| PreviewView {
                id: r.id,
                state: r.state.to_string(),
                progress: (r.progress * 100.0).round() as u32,
                mp4: r.mp4_key.unwrap_or_default(),
                poster: r.poster_key.unwrap_or_default(),
                error: r.error.unwrap_or_default(),
            }),
        None => None,
    };
    let characters = s
        .ctx
        .store
        .all_characters()
        .await?
        .into_iter()
        .filter(|c| {
            matches!(
                c.state,
                crate::domain::CharacterState::Published | crate::domain::CharacterState::Ready
            )
        })
        .map(|c| (c.id, c.name))
        .collect();
    let all = s.ctx.store.all_messages().await?;
    let others = all
        .iter()
        .filter(|o| o.lang != m.lang && o.id != m.id)
        .map(|o| (o.id, o.lang.clone(), o.text.chars().take(60).collect()))
        .collect();
    let group = all
        .iter()
        .filter(|o| o.id != m.id && o.group_id.is_some() && o.group_id == m.group_id)
        .map(|o| (o.id, o.lang.clone()))
        .collect();
    let page = MessagePage {
        others,
        group,
        who: signed.admin.email.clone(),
        csrf: signed.csrf(&s),
        state: m.state.as_str(),
        keys: editorial::keys_of(&m),
        blank_keys: 2,
        plot: super::plots::message_svg(&m),
        characters,
        preview,
        error: q.error.unwrap_or_default(),
        m,
    };
    Ok(Html(page.render()?).into_response())
}

#[derive(Deserialize)]
pub(super) struct KeysForm {
    csrf: String,
    #[serde(default)]
    t: Vec<String>,
    #[serde(default)]
    expression: Vec<String>,
    #[serde(default)]
    intensity: Vec<String>,
    #[serde(default)]
    ease: Vec<String>,
}

/// The key-frame editor: rows of time, expression, intensity, ease (blank rows are skipped).
pub(super) async fn keys_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    body: axum::body::Bytes,
) -> Result<Response, AppError> {
    // Repeated fields (t=…&t=…) need the multi-value parser.
    let f: KeysForm = serde_html_form::from_bytes(&body).map_err(|e| {
        AppError::new(
            StatusCode::BAD_REQUEST,
            format!("The form does not parse: {e}."),
        )
    })?;
    signed.check(&s, &f.csrf, &headers)?;
    let mut keys = Vec::new();
    for i in 0..f.t.len() {
        let t = f.t[i].trim();
        if t.is_empty() {
            continue;
        }
        let t: f64 = t.parse().map_err(|_| {
            AppError::new(
                StatusCode::UNPROCESSABLE_ENTITY,
                format!("`{t}` is not a time in seconds."),
            )
        })?;
        let intensity: f64 = f
            .intensity
            .get(i)
            .map(|s| s.trim())
            .filter(|s| !s.is_empty())
            .unwrap_or("0.8")
            .parse()
            .map_err(|_| {
                AppError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "The intensity is a number from 0 to 1.",
                )
            })?;
        keys.push(KeyAsk {
            t,
            expression: f.expression.get(i).cloned().unwrap_or_default(),
            intensity,
            ease: f.ease.get(i).cloned().unwrap_or_default(),
        });
    }
    match editorial::set_keys(&s.ctx.store, &who(&signed, ip), id, &keys).await {
        Ok(_) => Ok(Redirect::to(&format!("/admin/messages/{id}#timeline")).into_response()),
        Err(crate::app::Error::Invalid(e)) => Ok(Redirect::to(&format!(
            "/admin/messages/{id}?error={}#timeline",
            urlencode(&e)
        ))
        .into_response()),
        Err(e) => Err(e.into()),
    }
}

fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

#[derive(Deserialize)]
pub(super) struct GroupForm {
    csrf: String,
    with: i64,
}

/// "The same greeting as …": the translation group.
pub(super) async fn group_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    f: Result<Form<GroupForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    match editorial::group(&s.ctx.store, &who(&signed, ip), id, f.with).await {
        Ok(()) => {
            // The category pages list "Also in".
            s.pages.clear();
            Ok(Redirect::to(&format!("/admin/messages/{id}#translations")).into_response())
        }
        Err(crate::app::Error::Invalid(e)) => Ok(Redirect::to(&format!(
            "/admin/messages/{id}?error={}",
            urlencode(&e)
        ))
        .into_response()),
        Err(e) => Err(e.into()),
    }
}

#[derive(Deserialize)]
pub(super) struct PreviewForm {
    csrf: String,
    character: i64,
}

pub(super) async fn preview_form(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    f: Result<Form<PreviewForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    let r = editorial::preview(&s.ctx.store, &s.ctx.jobs, id, f.character).await?;
    Ok(Redirect::to(&format!("/admin/messages/{id}?render={r}#preview")).into_response())
}

pub(super) async fn message_action(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(p): Path<IdAction>,
    headers: HeaderMap,
    f: Result<Form<CsrfForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    let w = who(&signed, ip);
    act(&s, &w, p.id, &p.action).await?;
    Ok(Redirect::to(&format!("/admin/messages/{}", p.id)).into_response())
}

async fn act(s: &AppState, w: &Who, id: i64, action: &str) -> Result<serde_json::Value, AppError> {
    let store = &s.ctx.store;
    if let Some(name) = action.strip_prefix("preset-") {
        let m = editorial::message(store, id).await?;
        let keys = editorial::preset(name, m.duration)
            .ok_or_else(|| AppError::not_found("No such preset."))?;
        let v = editorial::set_keys(store, w, id, &keys).await?;
        return Ok(serde_json::json!({"version": v}));
    }
    let to = match action {
        "publish" => MessageState::Published,
        "retire" => MessageState::Retired,
        "draft" => MessageState::Draft,
        _ => return Err(AppError::not_found("No such action.")),
    };
    editorial::set_state(store, w, id, to).await?;
    s.pages.clear();
    Ok(serde_json::json!({"state": to}))
}

/// `POST /api/v1/admin/messages` `{"category", "text", "voice", "rate", "pitch"}`.
pub(super) async fn speak_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    body: Result<Json<SpeechAsk>, axum::extract::rejection::JsonRejection>,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    let Json(ask) = body.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    let id =
        editorial::message_from_text(&s.ctx.store, &s.ctx.jobs, &who(&signed, ip), &ask).await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(
            serde_json::json!({"speech": id, "status_url": format!("{}/api/v1/admin/speech/{id}", s.ctx.public_url)}),
        ),
    ))
}

pub(super) async fn speech_api(
    State(s): State<AppState>,
    Path(id): Path<i64>,
) -> Result<Json<serde_json::Value>, AppError> {
    let r = s
        .ctx
        .store
        .tts_request(id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("There is no speech request {id}.")))?;
    let job = s.ctx.store.job(r.job_id).await?;
    Ok(Json(serde_json::json!({
        "speech": id,
        "state": job.as_ref().map(|j| j.state.to_string()),
        "error": job.and_then(|j| j.error),
        "message": r.message_id,
    })))
}

pub(super) async fn message_api(
    State(s): State<AppState>,
    Path(id): Path<i64>,
) -> Result<Json<serde_json::Value>, AppError> {
    let m = editorial::message(&s.ctx.store, id).await?;
    let tracks: serde_json::Value = serde_json::from_str(&m.tracks).unwrap_or_default();
    Ok(Json(serde_json::json!({
        "id": m.id, "slug": m.slug, "category": m.category, "lang": m.lang, "text": m.text,
        "duration": m.duration, "state": m.state, "version": m.version, "origin": m.origin,
        "voice": format!("{}/media/{}", s.ctx.public_url, m.voice_key),
        "keys": editorial::keys_of(&m), "tracks": tracks, "note": m.note,
        "overlay": m.overlay_key.as_ref().map(|k| format!("{}/media/{k}", s.ctx.public_url)),
        "plot": m.plot_key.as_ref().map(|k| format!("{}/media/{k}", s.ctx.public_url)),
    })))
}

pub(super) async fn keys_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    body: Result<Json<Vec<KeyAsk>>, axum::extract::rejection::JsonRejection>,
) -> Result<Json<serde_json::Value>, AppError> {
    let Json(keys) = body.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    let v = editorial::set_keys(&s.ctx.store, &who(&signed, ip), id, &keys).await?;
    Ok(Json(serde_json::json!({"version": v})))
}

pub(super) async fn message_action_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(p): Path<IdAction>,
) -> Result<Json<serde_json::Value>, AppError> {
    Ok(Json(act(&s, &who(&signed, ip), p.id, &p.action).await?))
}

#[derive(Deserialize)]
pub(super) struct CategoryJson {
    slug: String,
    title: String,
    #[serde(default)]
    blurb: String,
}

pub(super) async fn category_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    body: Result<Json<CategoryJson>, axum::extract::rejection::JsonRejection>,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    let Json(b) = body.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    let id =
        editorial::create_category(&s.ctx.store, &who(&signed, ip), &b.slug, &b.title, &b.blurb)
            .await?;
    s.pages.clear();
    Ok((
        StatusCode::CREATED,
        Json(serde_json::json!({"id": id, "slug": b.slug})),
    ))
}
