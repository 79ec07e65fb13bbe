//! A message's review page: the voice, the plot of its tracks, the key-frame editor, the
//! translation group, a preview through the render queue, publish and retire.

use super::*;

/// A preview render as the review page shows it.
pub(in crate::web) struct PreviewView {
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
pub(in crate::web) struct RenderQuery {
    render: Option<i64>,
    error: Option<String>,
}

pub(in crate::web) async fn message_page(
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
        plot: crate::web::plots::message_svg(&m),
        characters,
        preview,
        error: q.error.unwrap_or_default(),
        m,
    };
    Ok(Html(page.render()?).into_response())
}

#[derive(Deserialize)]
pub(in crate::web) struct KeysForm {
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
pub(in crate::web) async fn keys_form(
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
pub(in crate::web) struct GroupForm {
    csrf: String,
    with: i64,
}

/// "The same greeting as …": the translation group.
pub(in crate::web) async fn group_form(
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
pub(in crate::web) struct PreviewForm {
    csrf: String,
    character: i64,
}

pub(in crate::web) async fn preview_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    f: Result<Form<PreviewForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    let r = editorial::preview(
        &s.ctx.store,
        &s.ctx.jobs,
        &who(&signed, ip),
        id,
        f.character,
    )
    .await?;
    Ok(Redirect::to(&format!("/admin/messages/{id}?render={r}#preview")).into_response())
}

pub(in crate::web) async fn message_action(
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

pub(in crate::web) async fn keys_api(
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

pub(in crate::web) async fn message_action_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(p): Path<IdAction>,
) -> Result<Json<serde_json::Value>, AppError> {
    Ok(Json(act(&s, &who(&signed, ip), p.id, &p.action).await?))
}
