//! The HTML pages (askama templates in `templates/`). Each handler parses the request, calls
//! one use case and renders its answer.

use super::limits::ClientIp;
use super::{csrf, AppState};
use crate::app::{self, catalogue, greetings, sending};
use crate::domain::RenderState;
use crate::store::deliveries::DeliveryRow;
use crate::store::{Category, CharacterRow, GreetingRow, Language, MessageRow, RenderRow};
use crate::web::error::AppError;
use askama::Template;
use axum::body::Bytes;
use axum::extract::rejection::FormRejection;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{Html, IntoResponse, Redirect, Response};
use axum::Form;
use serde::Deserialize;

#[derive(Template)]
#[template(path = "index.html")]
struct IndexPage {
    categories: Vec<Category>,
}

pub(super) async fn index(State(s): State<AppState>) -> Result<Response, AppError> {
    let body = s
        .pages
        .get_or(super::cache::key("/", &[]), async {
            let categories = catalogue::categories(&s.ctx).await?;
            Ok::<_, AppError>(Bytes::from(IndexPage { categories }.render()?))
        })
        .await?;
    Ok(Html(body).into_response())
}

#[derive(Deserialize)]
pub(super) struct LangQuery {
    lang: Option<String>,
}

#[derive(Template)]
#[template(path = "category.html")]
struct CategoryPage {
    category: Category,
    languages: Vec<Language>,
    lang: String,
    /// Each message with the same greeting's other languages: (message id, language code).
    messages: Vec<(MessageRow, Vec<(i64, String)>)>,
}

pub(super) async fn category(
    State(s): State<AppState>,
    Path(slug): Path<String>,
    Query(q): Query<LangQuery>,
) -> Result<Response, AppError> {
    // A renamed category's old slug redirects (permanently) to its new one.
    if s.ctx.store.category(&slug).await?.is_none() {
        if let Some(to) = s.ctx.store.category_redirect(&slug).await? {
            // Only a plain language code is carried over (the Location header takes no more).
            let q = q
                .lang
                .as_deref()
                .filter(|l| {
                    l.len() <= 20 && l.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-')
                })
                .map(|l| format!("?lang={l}"))
                .unwrap_or_default();
            return Ok(Redirect::permanent(&format!("/categories/{to}{q}")).into_response());
        }
    }
    let key = super::cache::key("/categories", &[Some(&slug), q.lang.as_deref()]);
    let body = s
        .pages
        .get_or(key, async {
            let v = catalogue::category(&s.ctx, &slug, q.lang.as_deref()).await?;
            let page = CategoryPage {
                category: v.category,
                languages: v.languages,
                lang: v.lang,
                messages: v.messages.into_iter().zip(v.also).collect(),
            };
            Ok::<_, AppError>(Bytes::from(page.render()?))
        })
        .await?;
    Ok(Html(body).into_response())
}

#[derive(Deserialize)]
pub(super) struct NewQuery {
    message: Option<String>,
}

#[derive(Template)]
#[template(path = "new.html")]
struct NewPage {
    message: MessageRow,
    characters: Vec<CharacterRow>,
    /// The same greeting in other languages: (message id, language code).
    translations: Vec<(i64, String)>,
}

pub(super) async fn new_greeting(
    State(s): State<AppState>,
    Query(q): Query<NewQuery>,
) -> Result<Html<String>, AppError> {
    let (message, characters) = catalogue::new_greeting(&s.ctx, q.message.as_deref()).await?;
    let translations = s.ctx.store.translations(message.id).await?;
    Ok(Html(
        NewPage {
            message,
            characters,
            translations,
        }
        .render()?,
    ))
}

fn form<T>(f: Result<Form<T>, FormRejection>) -> Result<T, AppError> {
    f.map(|Form(t)| t).map_err(|e| {
        let status = if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
            StatusCode::PAYLOAD_TOO_LARGE
        } else {
            StatusCode::BAD_REQUEST
        };
        AppError::new(status, e.body_text())
    })
}

pub(super) async fn create_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    f: Result<Form<greetings::CreateRequest>, FormRejection>,
) -> Result<Redirect, AppError> {
    let (g, _) = greetings::create(&s.ctx, ip, form(f)?).await?;
    Ok(Redirect::to(&format!("/greetings/{}", g.id)))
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
    deliveries: Vec<DeliveryRow>,
    csrf: String,
    nonce: String,
    outbox_note: bool,
    send_error: Option<String>,
    form_to: String,
    form_from: String,
    form_note: String,
}

/// What the send form shows again after a refused submit: what was typed, and the same nonce
/// (a resubmit of the same request is then recognised, never mailed twice).
#[derive(Default)]
struct FormState {
    error: Option<String>,
    to: String,
    from_name: String,
    note: String,
    nonce: Option<String>,
}

pub(super) async fn greeting_page(
    State(s): State<AppState>,
    Path(id): Path<String>,
) -> Result<Html<String>, AppError> {
    Ok(Html(preview(&s, &id, FormState::default()).await?))
}

async fn preview(s: &AppState, id: &str, form: FormState) -> Result<String, AppError> {
    let v = greetings::by_id(&s.ctx, id).await?;
    let (width, height) = v.greeting.format.size();
    let from_name = if form.from_name.is_empty() {
        v.greeting.sender_name.clone().unwrap_or_default()
    } else {
        form.from_name
    };
    let deliveries = s.ctx.store.deliveries_of(&v.greeting.id).await?;
    let page = GreetingPage {
        share_url: format!("{}/g/{}", s.ctx.public_url, v.greeting.token),
        done: v.render.state == RenderState::Done,
        failed: v.render.state == RenderState::Failed,
        percent: (v.render.progress * 100.0).round() as u32,
        deliveries,
        csrf: csrf::token(
            &s.csrf_secret,
            "greeting",
            &v.greeting.id,
            crate::store::now(),
        ),
        nonce: form.nonce.unwrap_or_else(|| crate::store::random_hex(12)),
        outbox_note: s.ctx.outbox.outbox_dir().is_some(),
        send_error: form.error,
        form_to: form.to,
        form_from: from_name,
        form_note: form.note,
        greeting: v.greeting,
        render: v.render,
        message: v.message,
        width,
        height,
    };
    Ok(page.render()?)
}

#[derive(Debug, Deserialize)]
pub(super) struct SendForm {
    to: String,
    from_name: Option<String>,
    note: Option<String>,
    csrf: String,
    nonce: Option<String>,
}

pub(super) async fn send_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Path(id): Path<String>,
    headers: HeaderMap,
    f: Result<Form<SendForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    csrf::check(
        &s.csrf_secret,
        "greeting",
        &id,
        &f.csrf,
        &headers,
        crate::store::now(),
    )?;
    let to = f.to.split([',', ';', '\n']).map(str::to_string).collect();
    let req = sending::SendRequest {
        to: Some(to),
        from_name: f.from_name.clone(),
        note: f.note.clone(),
        idempotency_key: f.nonce.clone(),
    };
    match sending::send(&s.ctx, ip, &id, req)
        .await
        .map_err(AppError::from)
    {
        Ok(_) => Ok(Redirect::to(&format!("/greetings/{id}#sent")).into_response()),
        // A refusal the visitor can fix: the page again, the message beside the form, what
        // they typed and the nonce kept.
        Err(e) if e.status.is_client_error() && e.status != StatusCode::NOT_FOUND => {
            let html = preview(
                &s,
                &id,
                FormState {
                    error: Some(e.message),
                    to: f.to,
                    from_name: f.from_name.unwrap_or_default(),
                    note: f.note.unwrap_or_default(),
                    nonce: f.nonce,
                },
            )
            .await?;
            Ok((e.status, Html(html)).into_response())
        }
        Err(e) => Err(e),
    }
}

#[derive(Debug, Deserialize)]
pub(super) struct RetryForm {
    csrf: String,
}

pub(super) async fn retry_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Path(id): Path<String>,
    headers: HeaderMap,
    f: Result<Form<RetryForm>, FormRejection>,
) -> Result<Redirect, AppError> {
    let f = form(f)?;
    csrf::check(
        &s.csrf_secret,
        "greeting",
        &id,
        &f.csrf,
        &headers,
        crate::store::now(),
    )?;
    match greetings::retry(&s.ctx, ip, &id).await {
        // Already queued again (a double click): the page shows where it is.
        Ok(()) | Err(app::Error::Conflict(_)) => Ok(Redirect::to(&format!("/greetings/{id}"))),
        Err(e) => Err(e.into()),
    }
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

pub(super) async fn share_page(
    State(s): State<AppState>,
    Path(token): Path<String>,
) -> Result<Response, AppError> {
    let v = greetings::by_token(&s.ctx, &token).await?;
    let (width, height) = v.greeting.format.size();
    let page = SharePage {
        done: v.render.state == RenderState::Done,
        greeting: v.greeting,
        render: v.render,
        message: v.message,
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
