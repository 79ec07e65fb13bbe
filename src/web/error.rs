//! The web layer's one error type. Converting it has no side effect: the response carries the
//! error in an extension, and the router layer of the part that answered renders it, as an HTML
//! page for pages and as `{"error": "..."}` for the API, and logs 5xx (the detail never reaches
//! the client).

use crate::app;
use askama::Template;
use axum::http::StatusCode;
use axum::response::{Html, IntoResponse, Response};
use axum::Json;

/// An error with its status and a message safe to show.
#[derive(Debug, Clone)]
pub struct AppError {
    /// HTTP status.
    pub status: StatusCode,
    /// What the user sees.
    pub message: String,
    /// What the log sees (5xx only).
    detail: Option<String>,
}

impl AppError {
    /// A client error.
    pub fn new(status: StatusCode, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
            detail: None,
        }
    }

    /// 404.
    pub fn not_found(what: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, what)
    }

    fn internal(detail: String) -> Self {
        Self {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: "Something went wrong on our side. It has been logged; please try again."
                .into(),
            detail: Some(detail),
        }
    }
}

impl From<anyhow::Error> for AppError {
    fn from(e: anyhow::Error) -> Self {
        Self::internal(format!("{e:#}"))
    }
}

impl From<askama::Error> for AppError {
    fn from(e: askama::Error) -> Self {
        Self::internal(format!("template: {e}"))
    }
}

impl From<app::Error> for AppError {
    fn from(e: app::Error) -> Self {
        let s = match &e {
            app::Error::BadRequest(_) => StatusCode::BAD_REQUEST,
            app::Error::Invalid(_) => StatusCode::UNPROCESSABLE_ENTITY,
            app::Error::NotFound(_) => StatusCode::NOT_FOUND,
            app::Error::Conflict(_) => StatusCode::CONFLICT,
            app::Error::TooMany(_) => StatusCode::TOO_MANY_REQUESTS,
            app::Error::Forbidden(_) => StatusCode::FORBIDDEN,
            app::Error::Unauthorized(_) => StatusCode::UNAUTHORIZED,
            app::Error::TooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            app::Error::Internal(e) => return Self::internal(format!("{e:#}")),
        };
        Self::new(s, e.to_string())
    }
}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        let mut r = (self.status, self.message.clone()).into_response();
        r.extensions_mut().insert(self);
        r
    }
}

/// How a part of the router shows its errors.
#[derive(Debug, Clone, Copy)]
pub enum Style {
    /// An HTML page.
    Html,
    /// `{"error": "..."}`.
    Json,
}

#[derive(Template)]
#[template(path = "error.html")]
struct ErrorPage<'a> {
    status: u16,
    title: &'a str,
    message: &'a str,
}

/// Render an error response in the style of its part of the router (a plain `map_response`:
/// no boxing, no body reads, so it costs nothing on the answers that are not errors). An error
/// without an `AppError` (a rejection axum answered itself) is given one first.
pub fn render_html(resp: Response) -> Response {
    render(Style::Html, resp)
}

/// An error axum answered itself (a query string or path that does not parse, a body over
/// its limit) as plain text, made an [`AppError`] with the same words, so that it is rendered
/// in its part's style: JSON for the API (it was `text/plain`), a page for pages. Its body is
/// whole already, so it is read without waiting; only error answers get here.
fn rejection_as_error(resp: Response) -> Response {
    use futures_util::FutureExt;
    let plain = resp
        .headers()
        .get(axum::http::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.starts_with("text/plain"));
    if !plain {
        return resp;
    }
    let status = resp.status();
    let (parts, body) = resp.into_parts();
    let text = match axum::body::to_bytes(body, 16 << 10).now_or_never() {
        Some(Ok(b)) => String::from_utf8_lossy(&b).trim().to_string(),
        _ => String::new(),
    };
    let message = if text.is_empty() {
        status.canonical_reason().unwrap_or("Error").to_string()
    } else {
        text
    };
    let mut out = if status.is_server_error() {
        AppError::internal(message)
    } else {
        AppError::new(status, message)
    }
    .into_response();
    keep_headers(&parts.headers, &mut out);
    out
}

/// Headers a handler set on its error (WWW-Authenticate on a 401, Retry-After, Allow) stay on
/// the rebuilt answer: only the body and its type are new.
fn keep_headers(from: &axum::http::HeaderMap, out: &mut Response) {
    for (k, v) in from {
        if k != axum::http::header::CONTENT_TYPE && k != axum::http::header::CONTENT_LENGTH {
            out.headers_mut().append(k.clone(), v.clone());
        }
    }
}

/// The JSON twin of [`render_html`].
pub fn render_json(resp: Response) -> Response {
    render(Style::Json, resp)
}

fn render(style: Style, resp: Response) -> Response {
    let status = resp.status();
    let resp = if (status.is_client_error() || status.is_server_error())
        && resp.extensions().get::<AppError>().is_none()
    {
        rejection_as_error(resp)
    } else {
        resp
    };
    let Some(err) = resp.extensions().get::<AppError>().cloned() else {
        return resp;
    };
    if let Some(d) = &err.detail {
        tracing::error!("internal error: {d}");
    }
    let mut out = match style {
        Style::Json => (
            err.status,
            Json(serde_json::json!({ "error": err.message })),
        )
            .into_response(),
        Style::Html => {
            let title = match err.status {
                StatusCode::NOT_FOUND => "We could not find that page",
                s if s.is_server_error() => "Sorry, something broke",
                _ => "That did not work",
            };
            let page = ErrorPage {
                status: err.status.as_u16(),
                title,
                message: &err.message,
            };
            match page.render() {
                Ok(html) => (err.status, Html(html)).into_response(),
                Err(_) => (err.status, err.message).into_response(),
            }
        }
    };
    keep_headers(resp.headers(), &mut out);
    // An upload refused for its size is answered before its body is read: the rest of it is
    // still on the wire, so the connection cannot carry another request. Saying so keeps a
    // client from sending its next request down it (under load, the test's next upload got
    // a broken pipe).
    if err.status == StatusCode::PAYLOAD_TOO_LARGE {
        out.headers_mut().insert(
            axum::http::header::CONNECTION,
            axum::http::HeaderValue::from_static("close"),
        );
    }
    out
}
