//! The admin area's door: sign-in and sign-out, the one middleware every `/admin` page sits
//! behind (a live session, else the sign-in page), the one every `/api/v1/admin` route sits
//! behind (a bearer token, else 401), CSRF on every admin form, and the audit log page.

use super::limits::ClientIp;
use super::{csrf, AppState};
use crate::app::{self, admin};
use crate::store::admins::{AdminId, AuditRow};
use crate::web::error::AppError;
use askama::Template;
use axum::extract::rejection::FormRejection;
use axum::extract::{Query, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::Next;
use axum::response::{Html, IntoResponse, Redirect, Response};
use axum::Form;
use serde::Deserialize;

/// The CSRF purpose of every admin form (the subject is the session).
const PURPOSE: &str = "admin";

/// Who is signed in, put on the request by [`require_session`] or [`require_token`].
#[derive(Debug, Clone)]
pub(super) struct Signed {
    /// The admin.
    pub(super) admin: AdminId,
    /// CSRF subject (derived from the session id); empty for a bearer token.
    pub(super) subject: String,
    /// The session cookie value (empty for a token).
    cookie: String,
}

impl Signed {
    /// A fresh form token for this session.
    pub(super) fn csrf(&self, s: &AppState) -> String {
        csrf::token(&s.csrf_secret, PURPOSE, &self.subject, crate::store::now())
    }

    /// Check a submitted form token (bearer-token requests carry none and need none: a token
    /// is never sent by a browser on its own).
    pub(super) fn check(
        &self,
        s: &AppState,
        given: &str,
        headers: &HeaderMap,
    ) -> Result<(), AppError> {
        if self.cookie.is_empty() {
            return Ok(());
        }
        csrf::check(
            &s.csrf_secret,
            PURPOSE,
            &self.subject,
            given,
            headers,
            crate::store::now(),
        )
    }
}

/// A cookie's value from the request headers.
pub(super) fn cookie(headers: &HeaderMap, name: &str) -> Option<String> {
    headers
        .get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|kv| kv.trim().split_once('='))
        .find(|(k, _)| *k == name)
        .map(|(_, v)| v.trim().to_string())
}

fn session_cookie(s: &AppState, value: &str, max_age: i64) -> HeaderValue {
    let secure = if s.secure_cookies { "; Secure" } else { "" };
    let v = format!(
        "{}={value}; Path=/; HttpOnly; SameSite=Lax; Max-Age={max_age}{secure}",
        admin::COOKIE
    );
    HeaderValue::from_str(&v).unwrap_or_else(|_| HeaderValue::from_static(""))
}

/// Every `/admin` page but sign-in: a live session, else a redirect to the sign-in page
/// (which comes back here afterwards).
pub(super) async fn require_session(
    State(s): State<AppState>,
    mut req: Request,
    next: Next,
) -> Response {
    let found = match cookie(req.headers(), admin::COOKIE) {
        Some(c) => match admin::session_admin(&s.ctx.store, &c, s.admin_sessions).await {
            Ok(a) => a.map(|a| (a, c)),
            Err(e) => return AppError::from(e).into_response(),
        },
        None => None,
    };
    match found {
        Some((admin, c)) => {
            req.extensions_mut().insert(Signed {
                admin,
                subject: admin::csrf_subject(&c),
                cookie: c,
            });
            let mut r = next.run(req).await;
            // Admin pages are never cached anywhere.
            r.headers_mut()
                .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
            r
        }
        None => {
            let path = req.uri().path();
            let next = if req.method() == axum::http::Method::GET {
                format!("?next={}", urlencode(path))
            } else {
                String::new()
            };
            Redirect::to(&format!("/admin/login{next}")).into_response()
        }
    }
}

/// Every `/api/v1/admin` route: `Authorization: Bearer fgt_…`, else 401.
pub(super) async fn require_token(
    State(s): State<AppState>,
    mut req: Request,
    next: Next,
) -> Response {
    let bearer = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::to_string);
    let admin = match bearer {
        Some(t) => match admin::token_admin(&s.ctx.store, &t).await {
            Ok(a) => a,
            Err(e) => return AppError::from(e).into_response(),
        },
        None => None,
    };
    match admin {
        Some(admin) => {
            req.extensions_mut().insert(Signed {
                admin,
                subject: String::new(),
                cookie: String::new(),
            });
            next.run(req).await
        }
        None => {
            let mut r = AppError::new(
                StatusCode::UNAUTHORIZED,
                "This needs an admin token: `Authorization: Bearer fgt_…` (make one with `facegreet admin token EMAIL`).",
            )
            .into_response();
            r.headers_mut().insert(
                header::WWW_AUTHENTICATE,
                HeaderValue::from_static("Bearer realm=\"facegreet admin\""),
            );
            r
        }
    }
}

fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'/' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// Only local paths under `/admin` are followed after sign-in (no open redirect).
fn safe_next(next: Option<&str>) -> String {
    match next {
        // Visible ASCII only: a CR/LF or a non-ASCII byte in a Location header was a 500.
        Some(n)
            if n.starts_with("/admin")
                && !n.contains("//")
                && !n.contains('\\')
                && n.bytes().all(|b| b.is_ascii_graphic()) =>
        {
            n.to_string()
        }
        _ => "/admin".to_string(),
    }
}

#[derive(Template)]
#[template(path = "admin/login.html")]
struct LoginPage {
    csrf: String,
    next: String,
    error: String,
    no_admin: bool,
}

#[derive(Deserialize)]
pub(super) struct NextQuery {
    next: Option<String>,
}

pub(super) async fn login_page(
    State(s): State<AppState>,
    Query(q): Query<NextQuery>,
) -> Result<Response, AppError> {
    login_form(
        &s,
        safe_next(q.next.as_deref()),
        String::new(),
        StatusCode::OK,
    )
    .await
}

async fn login_form(
    s: &AppState,
    next: String,
    error: String,
    status: StatusCode,
) -> Result<Response, AppError> {
    let page = LoginPage {
        csrf: csrf::token(&s.csrf_secret, "login", "", crate::store::now()),
        next,
        error,
        no_admin: s.ctx.store.admin_count().await? == 0,
    };
    let mut r = (status, Html(page.render()?)).into_response();
    r.headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    Ok(r)
}

#[derive(Deserialize)]
pub(super) struct LoginForm {
    email: String,
    password: String,
    csrf: String,
    next: Option<String>,
}

pub(super) async fn login(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    headers: HeaderMap,
    form: Result<Form<LoginForm>, FormRejection>,
) -> Result<Response, AppError> {
    let Form(f) = form.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    if let Err(e) = csrf::check(
        &s.csrf_secret,
        "login",
        "",
        &f.csrf,
        &headers,
        crate::store::now(),
    ) {
        // A forged or stale form, or another site's: no password is checked, but the try is
        // on record like every other sign-in.
        let origin = headers
            .get(header::ORIGIN)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("-");
        let detail: String = format!("{} (Origin {origin})", e.message)
            .chars()
            .filter(|c| crate::domain::kept(*c))
            .take(300)
            .collect();
        let email: String = f.email.trim().to_lowercase().chars().take(200).collect();
        s.ctx
            .store
            .audit(&email, "login.refused", "", &detail, &ip.to_string())
            .await?;
        return Err(e);
    }
    let next = safe_next(f.next.as_deref());
    match admin::login(
        &s.ctx.store,
        &f.email,
        &f.password,
        &ip.to_string(),
        s.admin_sessions,
    )
    .await
    {
        Ok(session) => {
            let mut r = Redirect::to(&next).into_response();
            r.headers_mut().insert(
                header::SET_COOKIE,
                session_cookie(&s, &session.id, s.admin_sessions.absolute),
            );
            Ok(r)
        }
        Err(e @ (app::Error::Unauthorized(_) | app::Error::TooMany(_))) => {
            let status = match e {
                app::Error::TooMany(_) => StatusCode::TOO_MANY_REQUESTS,
                _ => StatusCode::UNAUTHORIZED,
            };
            login_form(&s, next, e.to_string(), status).await
        }
        Err(e) => Err(e.into()),
    }
}

#[derive(Deserialize)]
pub(super) struct CsrfForm {
    csrf: String,
}

pub(super) async fn logout(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    axum::Extension(who): axum::Extension<Signed>,
    headers: HeaderMap,
    form: Result<Form<CsrfForm>, FormRejection>,
) -> Result<Response, AppError> {
    let Form(f) = form.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    who.check(&s, &f.csrf, &headers)?;
    admin::logout(&s.ctx.store, &who.cookie, &who.admin, &ip.to_string()).await?;
    let mut r = Redirect::to("/admin/login").into_response();
    r.headers_mut()
        .insert(header::SET_COOKIE, session_cookie(&s, "", 0));
    Ok(r)
}

pub(super) async fn logout_everywhere(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    axum::Extension(who): axum::Extension<Signed>,
    headers: HeaderMap,
    form: Result<Form<CsrfForm>, FormRejection>,
) -> Result<Response, AppError> {
    let Form(f) = form.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    who.check(&s, &f.csrf, &headers)?;
    admin::logout_everywhere(&s.ctx.store, &who.admin, &ip.to_string()).await?;
    let mut r = Redirect::to("/admin/login").into_response();
    r.headers_mut()
        .insert(header::SET_COOKIE, session_cookie(&s, "", 0));
    Ok(r)
}

/// A line of the audit log as shown.
pub(super) struct AuditLine {
    row: AuditRow,
    when: String,
}

#[derive(Template)]
#[template(path = "admin/audit.html")]
struct AuditPage {
    who: String,
    csrf: String,
    lines: Vec<AuditLine>,
    older: Option<i64>,
}

#[derive(Deserialize)]
pub(super) struct AuditQuery {
    before: Option<i64>,
}

/// UTC date and time of unix seconds (no time zone database on the server).
pub fn when(t: i64) -> String {
    let days = t.div_euclid(86_400);
    let secs = t.rem_euclid(86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

const AUDIT_PAGE: i64 = 100;

pub(super) async fn audit_page(
    State(s): State<AppState>,
    axum::Extension(who): axum::Extension<Signed>,
    Query(q): Query<AuditQuery>,
) -> Result<Response, AppError> {
    let rows = s.ctx.store.audit_log(q.before, AUDIT_PAGE).await?;
    let older = (rows.len() as i64 == AUDIT_PAGE)
        .then(|| rows.last().map(|r| r.id))
        .flatten();
    let page = AuditPage {
        who: who.admin.email.clone(),
        csrf: who.csrf(&s),
        lines: rows
            .into_iter()
            .map(|row| AuditLine {
                when: when(row.at),
                row,
            })
            .collect(),
        older,
    };
    Ok(Html(page.render()?).into_response())
}

pub(super) async fn audit_json(
    State(s): State<AppState>,
    Query(q): Query<AuditQuery>,
) -> Result<axum::Json<serde_json::Value>, AppError> {
    let rows = s.ctx.store.audit_log(q.before, AUDIT_PAGE).await?;
    Ok(axum::Json(serde_json::json!({ "entries": rows })))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_civil_utc() {
        assert_eq!(when(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(when(1_797_552_000), "2026-12-18 00:00:00 UTC");
        assert_eq!(when(951_782_400 + 3_661), "2000-02-29 01:01:01 UTC");
    }

    #[test]
    fn only_admin_paths_are_followed_after_sign_in() {
        assert_eq!(safe_next(Some("/admin/audit")), "/admin/audit");
        for bad in [
            "https://evil.example",
            "//evil.example",
            "/admin//x",
            "/",
            "/admin\r\nSet-Cookie: x=1",
            "/admin/é",
            "/admin x",
        ] {
            assert_eq!(safe_next(Some(bad)), "/admin", "{bad}");
        }
    }

    #[test]
    fn cookies_are_found_among_others() {
        let mut h = HeaderMap::new();
        h.insert(header::COOKIE, "a=1; fg_admin=abc ; b=2".parse().unwrap());
        assert_eq!(cookie(&h, "fg_admin").as_deref(), Some("abc"));
        assert_eq!(cookie(&h, "c"), None);
    }
}
