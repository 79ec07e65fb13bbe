//! HTTP: pages (askama), the JSON API, media with Range requests, server-sent progress.

pub mod error;

use crate::queue::{Progress, Queue};
use crate::store::{CharacterRow, GreetingRow, MessageRow, RenderRow, Store};
use askama::Template;
use axum::extract::rejection::{FormRejection, JsonRejection};
use axum::extract::{ConnectInfo, Path, Query, Request, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{Html, IntoResponse, Redirect, Response};
use axum::routing::{get, post};
use axum::{Form, Json, Router};
use error::{ApiError, ApiResult, AppError};
use futures_util::StreamExt;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::convert::Infallible;
use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex};
use tower::ServiceExt;

/// Shared by every handler.
#[derive(Clone)]
pub struct AppState {
    /// Database and media.
    pub store: Store,
    /// Render queue.
    pub queue: Arc<Queue>,
    /// Absolute base URL for share links.
    pub public_url: String,
    /// Greeting creations per IP.
    pub limiter: Arc<Limiter>,
    /// The email sender.
    pub outbox: Arc<crate::mail::Outbox>,
    /// Secret for form tokens (CSRF).
    pub csrf_secret: String,
    /// Rendered catalogue pages, kept for a second.
    pub pages: Arc<PageCache>,
    /// Becomes true on shutdown (ends long-lived event streams so shutdown can finish).
    pub shutdown: tokio::sync::watch::Receiver<bool>,
}

/// Catalogue pages and API answers change rarely (a new thumbnail, an upload): each is built
/// at most once a second and served from memory otherwise. Bounded in size.
pub struct PageCache {
    ttl: std::time::Duration,
    map: Mutex<HashMap<String, (std::time::Instant, axum::body::Bytes)>>,
}

impl Default for PageCache {
    fn default() -> Self {
        Self {
            ttl: std::time::Duration::from_secs(1),
            map: Mutex::new(HashMap::new()),
        }
    }
}

impl PageCache {
    fn get(&self, key: &str) -> Option<axum::body::Bytes> {
        let m = self.map.lock().ok()?;
        let (t, b) = m.get(key)?;
        (t.elapsed() < self.ttl).then(|| b.clone())
    }

    fn put(&self, key: String, b: axum::body::Bytes) {
        if let Ok(mut m) = self.map.lock() {
            if m.len() >= 512 {
                m.clear();
            }
            m.insert(key, (std::time::Instant::now(), b));
        }
    }

    async fn html<F>(&self, key: String, build: F) -> Result<Response, AppError>
    where
        F: std::future::Future<Output = Result<String, AppError>>,
    {
        let body = match self.get(&key) {
            Some(b) => b,
            None => {
                let b = axum::body::Bytes::from(build.await?);
                self.put(key, b.clone());
                b
            }
        };
        Ok(Html(body).into_response())
    }

    async fn json<F>(&self, key: String, build: F) -> ApiResult<Response>
    where
        F: std::future::Future<Output = ApiResult<serde_json::Value>>,
    {
        let body = match self.get(&key) {
            Some(b) => b,
            None => {
                let v = build.await?;
                let b =
                    axum::body::Bytes::from(serde_json::to_vec(&v).map_err(anyhow::Error::from)?);
                self.put(key, b.clone());
                b
            }
        };
        Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response())
    }
}

/// A fixed-window limit per client address.
pub struct Limiter {
    per_minute: u32,
    seen: Mutex<HashMap<IpAddr, (i64, u32)>>,
}

impl Limiter {
    /// `per_minute` creations per address.
    pub fn new(per_minute: u32) -> Self {
        Self {
            per_minute,
            seen: Mutex::new(HashMap::new()),
        }
    }

    fn allow(&self, ip: IpAddr) -> bool {
        let minute = crate::store::now() / 60;
        let Ok(mut m) = self.seen.lock() else {
            return true;
        };
        if m.len() > 100_000 {
            m.retain(|_, (w, _)| *w == minute);
        }
        let e = m.entry(ip).or_insert((minute, 0));
        if e.0 != minute {
            *e = (minute, 0);
        }
        e.1 += 1;
        e.1 <= self.per_minute
    }
}

/// The router.
pub fn router(state: AppState) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/categories/{slug}", get(category))
        .route("/greetings/new", get(new_greeting))
        .route("/greetings", post(create_greeting_form))
        .route("/greetings/{id}", get(greeting_page))
        .route("/greetings/{id}/events", get(greeting_events))
        .route("/greetings/{id}/retry", post(retry_form))
        .route("/greetings/{id}/send", post(send_form))
        .route("/g/{token}", get(share_page))
        .route("/media/{key}", get(media))
        .route("/static/{file}", get(static_file))
        .route("/healthz", get(healthz))
        .route("/api/v1/categories", get(api_categories))
        .route("/api/v1/messages", get(api_messages))
        .route("/api/v1/characters", get(api_characters))
        .route("/api/v1/greetings", post(api_create))
        .route("/api/v1/greetings/{id}", get(api_greeting))
        .route("/api/v1/greetings/{id}/retry", post(api_retry))
        .route("/api/v1/greetings/{id}/send", post(api_send))
        .route("/api/v1/deliveries/{id}", get(api_delivery))
        .fallback(not_found)
        .layer(axum::extract::DefaultBodyLimit::max(16 * 1024))
        .layer(tower_http::trace::TraceLayer::new_for_http())
        .with_state(state)
}

async fn not_found(req: Request) -> AppError {
    let e = AppError::not_found(format!("There is nothing at {}.", req.uri().path()));
    if req.uri().path().starts_with("/api/") {
        e.api()
    } else {
        e
    }
}

#[derive(Template)]
#[template(path = "index.html")]
struct IndexPage {
    categories: Vec<crate::store::Category>,
}

async fn index(State(s): State<AppState>) -> Result<Response, AppError> {
    s.pages
        .html("/".into(), async {
            let categories = s.store.categories().await?;
            Ok(IndexPage { categories }.render()?)
        })
        .await
}

#[derive(Deserialize)]
struct LangQuery {
    lang: Option<String>,
}

#[derive(Template)]
#[template(path = "category.html")]
struct CategoryPage {
    category: crate::store::Category,
    languages: Vec<crate::store::Language>,
    lang: String,
    messages: Vec<MessageRow>,
}

async fn category(
    State(s): State<AppState>,
    Path(slug): Path<String>,
    Query(q): Query<LangQuery>,
) -> Result<Response, AppError> {
    let key = format!("/categories/{slug}?{}", q.lang.as_deref().unwrap_or(""));
    let st = s.clone();
    s.pages.html(key, category_page(st, slug, q)).await
}

async fn category_page(s: AppState, slug: String, q: LangQuery) -> Result<String, AppError> {
    let category = s
        .store
        .category(&slug)
        .await?
        .ok_or_else(|| AppError::not_found(format!("There is no category `{slug}`.")))?;
    let lang = q.lang.filter(|l| !l.is_empty());
    let messages = s.store.messages(Some(&slug), lang.as_deref()).await?;
    let languages = s.store.languages().await?;
    Ok(CategoryPage {
        category,
        languages,
        lang: lang.unwrap_or_default(),
        messages,
    }
    .render()?)
}

#[derive(Deserialize)]
struct NewQuery {
    message: Option<String>,
}

#[derive(Template)]
#[template(path = "new.html")]
struct NewPage {
    message: MessageRow,
    characters: Vec<CharacterRow>,
}

async fn new_greeting(
    State(s): State<AppState>,
    Query(q): Query<NewQuery>,
) -> Result<Html<String>, AppError> {
    let id: i64 = q
        .message
        .as_deref()
        .and_then(|m| m.parse().ok())
        .ok_or_else(|| {
            AppError::new(
                StatusCode::BAD_REQUEST,
                "Pick a message first (?message=ID).",
            )
        })?;
    let message = s
        .store
        .message(id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("There is no message {id}.")))?;
    let characters = s.store.characters().await?;
    Ok(Html(
        NewPage {
            message,
            characters,
        }
        .render()?,
    ))
}

/// What creating a greeting needs (form and JSON).
#[derive(Debug, Deserialize)]
struct CreateReq {
    message_id: Option<i64>,
    character_id: Option<i64>,
    format: Option<String>,
    sender_name: Option<String>,
    recipient_name: Option<String>,
}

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

fn clean_name(n: Option<String>, field: &str) -> Result<Option<String>, AppError> {
    let Some(n) = n else { return Ok(None) };
    let t: String = n.trim().chars().filter(|c| !c.is_control()).collect();
    if t.is_empty() {
        return Ok(None);
    }
    if t.chars().count() > 60 {
        return Err(AppError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!("{field}: at most 60 characters"),
        ));
    }
    Ok(Some(t))
}

async fn create(
    s: &AppState,
    ip: IpAddr,
    r: CreateReq,
) -> Result<(GreetingRow, RenderRow), AppError> {
    let unprocessable = |m: String| AppError::new(StatusCode::UNPROCESSABLE_ENTITY, m);
    let mid = r
        .message_id
        .ok_or_else(|| unprocessable("message_id is required".into()))?;
    let cid = r
        .character_id
        .ok_or_else(|| unprocessable("character_id is required".into()))?;
    let format = r.format.unwrap_or_else(|| "pc".into());
    if format != "pc" && format != "mobile" {
        return Err(unprocessable(format!(
            "format must be \"pc\" or \"mobile\", not {format:?}"
        )));
    }
    let sender = clean_name(r.sender_name, "sender_name")?;
    let recipient = clean_name(r.recipient_name, "recipient_name")?;
    let m = s
        .store
        .message(mid)
        .await?
        .ok_or_else(|| unprocessable(format!("message_id {mid} does not exist")))?;
    let c = s
        .store
        .character(cid)
        .await?
        .ok_or_else(|| unprocessable(format!("character_id {cid} does not exist")))?;
    if !s.limiter.allow(ip) {
        return Err(AppError::new(
            StatusCode::TOO_MANY_REQUESTS,
            "Too many greetings from your address in the last minute; please wait a little.",
        ));
    }
    let (g, r) = s
        .store
        .create_greeting(&c, &m, &format, sender.as_deref(), recipient.as_deref())
        .await?;
    if r.state == "queued" {
        s.queue.kick();
    }
    Ok((g, r))
}

async fn create_greeting_form(
    State(s): State<AppState>,
    ConnectInfo(addr): ConnectInfo<SocketAddr>,
    form: Result<Form<CreateReq>, FormRejection>,
) -> Result<Redirect, AppError> {
    let Form(req) = form.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    let (g, _) = create(&s, addr.ip(), req).await?;
    Ok(Redirect::to(&format!("/greetings/{}", g.id)))
}

struct Loaded {
    greeting: GreetingRow,
    render: RenderRow,
    message: MessageRow,
}

async fn load_greeting(
    s: &AppState,
    g: Option<GreetingRow>,
    what: &str,
) -> Result<Loaded, AppError> {
    let greeting = g.ok_or_else(|| AppError::not_found(format!("There is no greeting {what}.")))?;
    let render = s
        .store
        .render(greeting.render_id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("render {} missing", greeting.render_id))?;
    let message = s
        .store
        .message(greeting.message_id)
        .await?
        .ok_or_else(|| anyhow::anyhow!("message {} missing", greeting.message_id))?;
    Ok(Loaded {
        greeting,
        render,
        message,
    })
}

#[derive(Template)]
#[template(path = "greeting.html")]
struct GreetingPage {
    greeting: GreetingRow,
    render: RenderRow,
    message: MessageRow,
    done: bool,
    failed: bool,
    percent: u32,
    share_url: String,
    width: u32,
    height: u32,
    deliveries: Vec<crate::store::deliveries::DeliveryRow>,
    csrf: String,
    nonce: String,
    outbox_note: bool,
    send_error: Option<String>,
    form_to: String,
    form_from: String,
    form_note: String,
}

fn size_of(format: &str) -> (u32, u32) {
    if format == "mobile" {
        (320, 240)
    } else {
        (640, 480)
    }
}

async fn greeting_page(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Html<String>, AppError> {
    Ok(Html(preview(&s, &id, FormState::default()).await?))
}

/// What the send form shows again after a refused submit.
#[derive(Default)]
struct FormState {
    error: Option<String>,
    to: String,
    from_name: String,
    note: String,
}

async fn preview(s: &AppState, id: &str, form: FormState) -> Result<String, AppError> {
    let g = s.store.greeting(id).await?;
    let l = load_greeting(s, g, id).await?;
    let (width, height) = size_of(&l.greeting.format);
    let from_name = if form.from_name.is_empty() {
        l.greeting.sender_name.clone().unwrap_or_default()
    } else {
        form.from_name
    };
    let page = GreetingPage {
        share_url: format!("{}/g/{}", s.public_url, l.greeting.token),
        done: l.render.state == "done",
        failed: l.render.state == "failed",
        percent: (l.render.progress * 100.0).round() as u32,
        deliveries: s.store.deliveries_of(&l.greeting.id).await?,
        csrf: csrf_token(&s.csrf_secret, &l.greeting.id),
        nonce: crate::store::random_hex(12),
        outbox_note: s.outbox.outbox_dir().is_some(),
        send_error: form.error,
        form_to: form.to,
        form_from: from_name,
        form_note: form.note,
        greeting: l.greeting,
        render: l.render,
        message: l.message,
        width,
        height,
    };
    Ok(page.render()?)
}

fn csrf_token(secret: &str, greeting: &str) -> String {
    crate::store::sha256_hex(format!("csrf:{secret}:{greeting}").as_bytes())
}

/// A send request (form and JSON).
#[derive(Debug, Deserialize)]
struct SendReq {
    to: Option<Vec<String>>,
    from_name: Option<String>,
    note: Option<String>,
    idempotency_key: Option<String>,
}

/// Validate, apply the limits, queue one delivery per recipient; returns their ids.
async fn send(
    s: &AppState,
    ip: IpAddr,
    greeting_id: &str,
    req: SendReq,
) -> Result<Vec<String>, AppError> {
    let g = s
        .store
        .greeting(greeting_id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("no greeting {greeting_id}")))?;
    let bad = |m: String| AppError::new(StatusCode::UNPROCESSABLE_ENTITY, m);
    let to: Vec<String> = req
        .to
        .unwrap_or_default()
        .into_iter()
        .map(|t| t.trim().to_string())
        .filter(|t| !t.is_empty())
        .collect();
    if to.is_empty() {
        return Err(bad("to: give at least one email address".into()));
    }
    if to.len() > 5 {
        return Err(bad(format!("to: at most 5 recipients, not {}", to.len())));
    }
    let mut rcpts = Vec::new();
    for (i, t) in to.iter().enumerate() {
        match t.parse::<lettre::message::Mailbox>() {
            Ok(m) => rcpts.push(m.email.to_string()),
            Err(_) => return Err(bad(format!("to[{i}]: `{t}` is not an email address"))),
        }
    }
    rcpts.dedup();
    let from_name = clean_name(req.from_name, "from_name")?.unwrap_or_default();
    let note: String = req
        .note
        .unwrap_or_default()
        .trim()
        .chars()
        .filter(|c| *c == '\n' || !c.is_control())
        .collect();
    if note.chars().count() > 500 {
        return Err(bad("note: at most 500 characters".into()));
    }
    let cfg = s.outbox.config();
    let key = req
        .idempotency_key
        .filter(|k| !k.is_empty() && k.len() <= 100);
    let key = key.unwrap_or_else(|| crate::store::random_hex(12));
    let too_many = |m: String| AppError::new(StatusCode::TOO_MANY_REQUESTS, m);
    let ip_s = ip.to_string();
    let mut ids = Vec::new();
    for r in &rcpts {
        let (d, created) = s
            .store
            .ensure_delivery(&g.id, r, &from_name, &note, &key)
            .await?;
        if created {
            // Limits are counted when a mail is really queued; a retried request is free.
            if !s.store.count_today("ip", &ip_s, cfg.per_ip_day).await? {
                s.store
                    .fail_delivery(&d.id, "refused: daily limit for your address")
                    .await?;
                return Err(too_many(format!(
                    "You have sent {} greetings today, the daily limit; try again tomorrow.",
                    cfg.per_ip_day
                )));
            }
            if !s
                .store
                .count_today("rcpt", &r.to_lowercase(), cfg.per_recipient_day)
                .await?
            {
                s.store
                    .fail_delivery(&d.id, "refused: daily limit for this recipient")
                    .await?;
                return Err(too_many(format!(
                    "{r} has already received {} greetings today; try again tomorrow.",
                    cfg.per_recipient_day
                )));
            }
        }
        ids.push(d.id);
    }
    s.outbox.kick();
    Ok(ids)
}

#[derive(Debug, Deserialize)]
struct SendForm {
    to: String,
    from_name: Option<String>,
    note: Option<String>,
    csrf: String,
    nonce: Option<String>,
}

async fn send_form(
    State(s): State<AppState>,
    ConnectInfo(addr): ConnectInfo<SocketAddr>,
    Path(id): Path<String>,
    form: Result<Form<SendForm>, FormRejection>,
) -> Result<Response, AppError> {
    let Form(f) = form.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    if f.csrf != csrf_token(&s.csrf_secret, &id) {
        return Err(AppError::new(
            StatusCode::FORBIDDEN,
            "This form has expired; reload the page and try again.",
        ));
    }
    let to = f.to.split([',', ';', '\n']).map(str::to_string).collect();
    let req = SendReq {
        to: Some(to),
        from_name: f.from_name.clone(),
        note: f.note.clone(),
        idempotency_key: f.nonce,
    };
    match send(&s, addr.ip(), &id, req).await {
        Ok(_) => Ok(Redirect::to(&format!("/greetings/{id}#sent")).into_response()),
        // A refusal the visitor can fix: the page again, the message beside the form, what
        // they typed kept.
        Err(e) if e.status.is_client_error() && e.status != StatusCode::NOT_FOUND => {
            let html = preview(
                &s,
                &id,
                FormState {
                    error: Some(e.message),
                    to: f.to,
                    from_name: f.from_name.unwrap_or_default(),
                    note: f.note.unwrap_or_default(),
                },
            )
            .await?;
            Ok((e.status, Html(html)).into_response())
        }
        Err(e) => Err(e),
    }
}

async fn api_send(
    State(s): State<AppState>,
    ConnectInfo(addr): ConnectInfo<SocketAddr>,
    Path(id): Path<String>,
    headers: axum::http::HeaderMap,
    body: Result<Json<SendReq>, JsonRejection>,
) -> ApiResult<(StatusCode, Json<serde_json::Value>)> {
    let mut req = json_body(body)?;
    if let Some(k) = headers.get("idempotency-key").and_then(|v| v.to_str().ok()) {
        req.idempotency_key = Some(k.to_string());
    }
    let ids = send(&s, addr.ip(), &id, req).await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(serde_json::json!({ "delivery_ids": ids })),
    ))
}

async fn api_delivery(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<serde_json::Value>> {
    let d = s
        .store
        .delivery(&id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("no delivery {id}")))?;
    Ok(Json(serde_json::json!({
        "id": d.id, "greeting_id": d.greeting_id, "to": d.recipient,
        "state": d.state, "attempts": d.attempts, "error": d.error,
    })))
}

async fn greeting_events(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Sse<impl futures_util::Stream<Item = Result<Event, Infallible>>>, AppError> {
    let g = s
        .store
        .greeting(&id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("There is no greeting {id}.")))?;
    let rid = g.render_id;
    let rx = s.queue.subscribe();
    let now = s.store.render(rid).await?.map(|r| Progress {
        render: rid,
        state: r.state,
        progress: r.progress,
    });
    let first = futures_util::stream::iter(now);
    let live = tokio_stream::wrappers::BroadcastStream::new(rx)
        .filter_map(move |e| async move { e.ok().filter(|p| p.render == rid) });
    let mut stop = s.shutdown.clone();
    let stopping = async move {
        let _ = stop.wait_for(|s| *s).await;
    };
    // The stream ends after the final state, or when the server shuts down.
    let mut finished = false;
    let stream = first
        .chain(live)
        .take_while(move |p| {
            let go = !finished;
            finished = p.state == "done" || p.state == "failed";
            futures_util::future::ready(go)
        })
        .take_until(stopping)
        .map(|p| {
            Ok(Event::default()
                .event("progress")
                .data(serde_json::to_string(&p).unwrap_or_default()))
        });
    Ok(Sse::new(stream).keep_alive(KeepAlive::default()))
}

async fn retry_form(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Redirect, AppError> {
    let g = s
        .store
        .greeting(&id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("There is no greeting {id}.")))?;
    if s.store.retry(g.render_id).await? {
        s.queue.kick();
    }
    Ok(Redirect::to(&format!("/greetings/{id}")))
}

#[derive(Template)]
#[template(path = "share.html")]
struct SharePage {
    greeting: GreetingRow,
    render: RenderRow,
    message: MessageRow,
    done: bool,
    width: u32,
    height: u32,
}

async fn share_page(
    State(s): State<AppState>,
    Path(token): Path<String>,
) -> Result<Response, AppError> {
    let g = s.store.greeting_by_token(&token).await?;
    let l = load_greeting(&s, g, "with that link").await?;
    let (width, height) = size_of(&l.greeting.format);
    let page = SharePage {
        done: l.render.state == "done",
        greeting: l.greeting,
        render: l.render,
        message: l.message,
        width,
        height,
    };
    let mut resp = Html(page.render()?).into_response();
    // The recipient's page is private to whoever has the link.
    resp.headers_mut().insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    resp.headers_mut().insert(
        header::HeaderName::from_static("x-robots-tag"),
        HeaderValue::from_static("noindex"),
    );
    Ok(resp)
}

fn valid_key(k: &str) -> bool {
    let (hash, ext) = k.split_once('.').unwrap_or((k, ""));
    hash.len() == 64
        && hash
            .bytes()
            .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
        && matches!(ext, "mp4" | "gif" | "png" | "wav")
}

async fn media(
    State(s): State<AppState>,
    Path(key): Path<String>,
    req: Request,
) -> Result<Response, AppError> {
    if !valid_key(&key) {
        return Err(AppError::not_found("No such file."));
    }
    let path = s.store.media_path(&key);
    let resp = tower_http::services::ServeFile::new(path)
        .oneshot(req)
        .await
        .map_err(|e| anyhow::anyhow!("serving media: {e}"))?;
    if resp.status() == StatusCode::NOT_FOUND {
        return Err(AppError::not_found("No such file."));
    }
    let mut resp = resp.map(axum::body::Body::new);
    // Content-addressed: the bytes behind a URL never change.
    resp.headers_mut().insert(
        header::CACHE_CONTROL,
        HeaderValue::from_static("public, max-age=31536000, immutable"),
    );
    Ok(resp)
}

async fn static_file(Path(file): Path<String>) -> Result<Response, AppError> {
    let (body, mime) = match file.as_str() {
        "style.css" => (
            include_str!("../../static/style.css"),
            "text/css; charset=utf-8",
        ),
        "app.js" => (
            include_str!("../../static/app.js"),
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

async fn healthz(State(s): State<AppState>) -> ApiResult<Json<serde_json::Value>> {
    let queued: i64 =
        sqlx::query_scalar("SELECT COUNT(*) FROM renders WHERE state IN ('queued', 'rendering')")
            .fetch_one(&s.store.pool)
            .await
            .map_err(|e| ApiError::from(anyhow::Error::from(e)))?;
    Ok(Json(
        serde_json::json!({ "status": "ok", "renders_pending": queued }),
    ))
}

async fn api_categories(State(s): State<AppState>) -> ApiResult<Response> {
    let st = s.clone();
    s.pages
        .json("api:categories".into(), api_categories_json(st))
        .await
}

async fn api_categories_json(s: AppState) -> ApiResult<serde_json::Value> {
    let cats = s.store.categories().await?;
    let v: Vec<_> = cats
        .into_iter()
        .map(|c| {
            serde_json::json!({
                "slug": c.slug, "title": c.title, "blurb": c.blurb, "messages": c.messages,
                "thumbnail": c.thumb_key.map(|k| format!("{}/media/{k}", s.public_url)),
                "url": format!("{}/api/v1/messages?category={}", s.public_url, c.slug),
            })
        })
        .collect();
    Ok(serde_json::json!({ "categories": v }))
}

#[derive(Deserialize)]
struct MessagesQuery {
    category: Option<String>,
    lang: Option<String>,
}

async fn api_messages(
    State(s): State<AppState>,
    Query(q): Query<MessagesQuery>,
) -> ApiResult<Response> {
    let key = format!(
        "api:messages?{}&{}",
        q.category.as_deref().unwrap_or(""),
        q.lang.as_deref().unwrap_or("")
    );
    let st = s.clone();
    s.pages.json(key, api_messages_json(st, q)).await
}

async fn api_messages_json(s: AppState, q: MessagesQuery) -> ApiResult<serde_json::Value> {
    let cat = q.category.filter(|c| !c.is_empty());
    if let Some(c) = &cat {
        if s.store.category(c).await?.is_none() {
            return Err(AppError::not_found(format!("no category `{c}`")).into());
        }
    }
    let lang = q.lang.filter(|l| !l.is_empty());
    let msgs = s.store.messages(cat.as_deref(), lang.as_deref()).await?;
    Ok(serde_json::json!({ "messages": msgs }))
}

async fn api_characters(State(s): State<AppState>) -> ApiResult<Json<serde_json::Value>> {
    let cs = s.store.characters().await?;
    let v: Vec<_> = cs
        .into_iter()
        .map(|c| {
            serde_json::json!({
                "id": c.id, "slug": c.slug, "name": c.name, "version": c.version, "triangles": c.triangles,
                "portrait": c.poster_key.map(|k| format!("{}/media/{k}", s.public_url)),
            })
        })
        .collect();
    Ok(Json(serde_json::json!({ "characters": v })))
}

#[derive(Serialize)]
struct Created {
    id: String,
    status_url: String,
    share_url: String,
}

async fn api_create(
    State(s): State<AppState>,
    ConnectInfo(addr): ConnectInfo<SocketAddr>,
    body: Result<Json<CreateReq>, JsonRejection>,
) -> ApiResult<(StatusCode, Json<Created>)> {
    let req = json_body(body)?;
    let (g, _) = create(&s, addr.ip(), req).await?;
    Ok((
        StatusCode::ACCEPTED,
        Json(Created {
            status_url: format!("{}/api/v1/greetings/{}", s.public_url, g.id),
            share_url: format!("{}/g/{}", s.public_url, g.token),
            id: g.id,
        }),
    ))
}

async fn api_greeting(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<Json<serde_json::Value>> {
    let g = s.store.greeting(&id).await?;
    let l = load_greeting(&s, g, &id).await.map_err(AppError::api)?;
    let url = |k: &Option<String>| k.as_ref().map(|k| format!("{}/media/{k}", s.public_url));
    Ok(Json(serde_json::json!({
        "id": l.greeting.id,
        "state": l.render.state,
        "progress": l.render.progress,
        "format": l.greeting.format,
        "media": { "mp4": url(&l.render.mp4_key), "gif": url(&l.render.gif_key), "poster": url(&l.render.poster_key) },
        "error": l.render.error,
        "share_url": format!("{}/g/{}", s.public_url, l.greeting.token),
    })))
}

async fn api_retry(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> ApiResult<(StatusCode, Json<serde_json::Value>)> {
    let g = s
        .store
        .greeting(&id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("no greeting {id}")))?;
    if s.store.retry(g.render_id).await? {
        s.queue.kick();
        Ok((
            StatusCode::ACCEPTED,
            Json(serde_json::json!({ "state": "queued" })),
        ))
    } else {
        Err(AppError::new(StatusCode::CONFLICT, "only a failed render can be retried").into())
    }
}
