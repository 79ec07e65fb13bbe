//! Messages: the list, a message from text (a speech job) and its progress page, and the
//! same by API.

use super::*;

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

pub(in crate::web) async fn messages_page(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
) -> Result<Response, AppError> {
    messages_with(&s, &signed, String::new(), StatusCode::OK).await
}

pub(in crate::web) async fn messages_with(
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
pub(in crate::web) struct SpeechForm {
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

pub(in crate::web) async fn message_from_text(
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
pub(in crate::web) async fn speech_page(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
) -> Result<Response, AppError> {
    let r = tts_request(&s, id).await?;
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

/// `POST /api/v1/admin/messages` `{"category", "text", "voice", "rate", "pitch"}`.
pub(in crate::web) async fn speak_api(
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

pub(in crate::web) async fn speech_api(
    State(s): State<AppState>,
    Path(id): Path<i64>,
) -> Result<Json<serde_json::Value>, AppError> {
    let r = tts_request(&s, id).await?;
    let job = s.ctx.store.job(r.job_id).await?;
    Ok(Json(serde_json::json!({
        "speech": id,
        "state": job.as_ref().map(|j| j.state.to_string()),
        "error": job.and_then(|j| j.error),
        "message": r.message_id,
    })))
}

pub(in crate::web) async fn message_api(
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

/// A speech request, or a 404 that names it.
async fn tts_request(s: &AppState, id: i64) -> Result<crate::store::editorial::TtsRow, AppError> {
    s.ctx
        .store
        .tts_request(id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("There is no speech request {id}.")))
}
