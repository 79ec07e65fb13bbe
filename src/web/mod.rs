//! HTTP, split by what it serves: `pages` (askama HTML), `api` (JSON), `media` (files with
//! Range), `events` (server-sent progress), `cache` (the one-second page cache), `limits`
//! (client address, stream caps), `csrf` (form tokens), `error` (one `AppError`, rendered as
//! HTML or JSON by the layer of the router part that answered).

mod admin;
mod admin_catalogue;
mod admin_characters;
mod admin_sources;
pub use admin::when;
mod analyses;
mod api;
pub mod cache;
pub mod csrf;
pub mod error;
mod events;
pub mod limits;
mod media;
mod pages;
mod plots;
mod upload;

use crate::app::{Ctx, Limiter};
use crate::config::Config;
use crate::jobs::Jobs;
use axum::extract::{DefaultBodyLimit, Request};
use axum::http::{header, HeaderValue};
use axum::response::Response;
use axum::routing::{get, post};
use axum::Router;
use error::AppError;
use std::sync::Arc;
use tower::util::MapResponseLayer;

/// Shared by every handler: one `Arc`, so the per-request clone axum makes is a counter bump
/// (cloning the fields, two `String`s among them, was 5 % of a catalogue request).
#[derive(Clone)]
pub struct AppState(Arc<Shared>);

impl std::ops::Deref for AppState {
    type Target = Shared;
    fn deref(&self) -> &Shared {
        &self.0
    }
}

/// What [`AppState`] holds.
pub struct Shared {
    /// What the use cases need.
    pub ctx: Ctx,
    /// Secret for form tokens (CSRF).
    pub csrf_secret: String,
    /// Rendered catalogue pages, kept for a second.
    pub pages: Arc<cache::PageCache>,
    /// Becomes true on shutdown (ends long-lived event streams).
    pub shutdown: tokio::sync::watch::Receiver<bool>,
    /// Proxies whose `X-Forwarded-For` is believed.
    pub trusted_proxies: Arc<Vec<ipnet::IpNet>>,
    /// Open event streams.
    pub streams: Arc<limits::StreamCaps>,
    /// A request's body must arrive within this.
    pub body_timeout: std::time::Duration,
    /// Admin session lifetimes.
    pub admin_sessions: crate::store::admins::SessionTimes,
    /// Mark the admin cookie `Secure` (the public URL is https).
    pub secure_cookies: bool,
    /// Largest character upload.
    pub max_character_bytes: u64,
}

impl AppState {
    /// State for a running service.
    pub async fn new(
        store: crate::store::Store,
        jobs: Arc<Jobs>,
        outbox: Arc<crate::mail::Outbox>,
        public_url: String,
        cfg: &Config,
        shutdown: tokio::sync::watch::Receiver<bool>,
    ) -> anyhow::Result<Self> {
        let csrf_secret = store.secret("csrf").await?;
        let secure_cookies = public_url.starts_with("https://");
        Ok(Self(Arc::new(Shared {
            ctx: Ctx {
                store,
                jobs,
                outbox,
                public_url,
                creations: Arc::new(Limiter::new(cfg.create_per_minute)),
                retries: Arc::new(Limiter::new(cfg.create_per_minute)),
            },
            csrf_secret,
            pages: Arc::default(),
            shutdown,
            trusted_proxies: Arc::new(cfg.trusted_proxies.clone()),
            streams: Arc::default(),
            body_timeout: cfg.timeouts.body,
            admin_sessions: cfg.admin_sessions,
            secure_cookies,
            max_character_bytes: cfg.max_character_bytes,
        })))
    }
}

/// Bodies: JSON and forms are small.
const FORM_LIMIT: usize = 16 * 1024;

/// The router.
pub fn router(state: AppState) -> Router {
    let pages = Router::new()
        .route("/", get(pages::index))
        .route("/categories/{slug}", get(pages::category))
        .route("/greetings/new", get(pages::new_greeting))
        .route("/greetings", post(pages::create_form))
        .route("/greetings/{id}", get(pages::greeting_page))
        .route("/greetings/{id}/events", get(events::greeting_events))
        .route("/greetings/{id}/retry", post(pages::retry_form))
        .route("/greetings/{id}/send", post(pages::send_form))
        .route("/g/{token}", get(pages::share_page))
        .route("/media/{key}", get(media::media))
        .route("/static/{file}", get(media::static_file))
        .fallback(not_found)
        .layer(DefaultBodyLimit::max(FORM_LIMIT))
        .layer(MapResponseLayer::new(error::render_html));
    let api = Router::new()
        .route("/healthz", get(api::healthz))
        .route("/api/v1/categories", get(api::categories))
        .route("/api/v1/messages", get(api::messages))
        .route("/api/v1/characters", get(api::characters))
        .route("/api/v1/greetings", post(api::create))
        .route("/api/v1/greetings/{id}", get(api::greeting))
        .route("/api/v1/greetings/{id}/retry", post(api::retry))
        .route("/api/v1/greetings/{id}/send", post(api::send))
        .route("/api/v1/deliveries/{id}", get(api::delivery))
        .route("/api/{*rest}", axum::routing::any(not_found))
        .layer(DefaultBodyLimit::max(FORM_LIMIT))
        .layer(MapResponseLayer::new(error::render_json));
    // The admin area: sign-in outside, everything else behind one middleware.
    let admin_pages = Router::new()
        .route("/admin", get(admin_characters::home))
        .route(
            "/admin/characters/{id}",
            get(admin_characters::character_page),
        )
        .route(
            "/admin/characters/{id}/preview.png",
            get(admin_characters::preview_png),
        )
        .route(
            "/admin/characters/{id}/views/{view}",
            get(admin_characters::view_png),
        )
        .route(
            "/admin/characters/{id}/landmarks",
            post(admin_characters::landmark_form),
        )
        .route(
            "/admin/characters/{id}/parts",
            post(admin_characters::part_form),
        )
        .route(
            "/admin/characters/{id}/{action}",
            post(admin_characters::action_form),
        )
        .route("/admin/audit", get(admin::audit_page))
        .route("/admin/categories", get(admin_catalogue::categories_page))
        .route(
            "/admin/categories/new",
            post(admin_catalogue::category_create),
        )
        .route(
            "/admin/categories/{id}/edit",
            post(admin_catalogue::category_update),
        )
        .route(
            "/admin/categories/{id}/{action}",
            post(admin_catalogue::category_action),
        )
        .route("/admin/messages", get(admin_catalogue::messages_page))
        .route(
            "/admin/messages/text",
            post(admin_catalogue::message_from_text),
        )
        .route("/admin/messages/{id}", get(admin_catalogue::message_page))
        .route(
            "/admin/messages/{id}/keys",
            post(admin_catalogue::keys_form),
        )
        .route(
            "/admin/messages/{id}/preview",
            post(admin_catalogue::preview_form),
        )
        .route(
            "/admin/messages/{id}/group",
            post(admin_catalogue::group_form),
        )
        .route(
            "/admin/categories/{id}/thumb",
            post(admin_catalogue::category_thumb),
        )
        .route(
            "/admin/messages/{id}/{action}",
            post(admin_catalogue::message_action),
        )
        .route("/admin/speech/{id}", get(admin_catalogue::speech_page))
        .route("/admin/logout", post(admin::logout))
        .route("/admin/logout-everywhere", post(admin::logout_everywhere))
        .route("/admin/{*rest}", axum::routing::any(not_found))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            admin::require_session,
        ))
        .route("/admin/login", get(admin::login_page).post(admin::login))
        .layer(DefaultBodyLimit::max(FORM_LIMIT))
        .layer(MapResponseLayer::new(error::render_html));
    let admin_api = Router::new()
        .route("/api/v1/admin/audit", get(admin::audit_json))
        .route("/api/v1/analyses/{id}", get(analyses::get))
        .route(
            "/api/v1/admin/categories",
            post(admin_catalogue::category_api),
        )
        .route("/api/v1/admin/messages", post(admin_catalogue::speak_api))
        .route(
            "/api/v1/admin/speech/{id}",
            get(admin_catalogue::speech_api),
        )
        .route(
            "/api/v1/admin/messages/{id}",
            get(admin_catalogue::message_api),
        )
        .route(
            "/api/v1/admin/messages/{id}/keys",
            post(admin_catalogue::keys_api),
        )
        .route(
            "/api/v1/admin/messages/{id}/{action}",
            post(admin_catalogue::message_action_api),
        )
        .route("/api/v1/admin/characters", get(admin_characters::list_api))
        .route(
            "/api/v1/admin/characters/{id}",
            get(admin_characters::get_api),
        )
        .route(
            "/api/v1/admin/characters/{id}/landmarks",
            post(admin_characters::landmark_api),
        )
        .route(
            "/api/v1/admin/characters/{id}/views/{view}",
            get(admin_characters::view_png),
        )
        .route(
            "/api/v1/admin/characters/{id}/{action}",
            post(admin_characters::action_api),
        )
        .route("/api/v1/admin/{*rest}", axum::routing::any(not_found))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            admin::require_token,
        ))
        .layer(DefaultBodyLimit::max(FORM_LIMIT))
        .layer(MapResponseLayer::new(error::render_json));
    // Uploads stream their body themselves under their own cap (no body extractor, so the
    // form limit above does not apply).
    let uploads = Router::new()
        .route(
            "/api/v1/analyses",
            post(analyses::create).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_token,
            )),
        )
        .route(
            "/api/v1/admin/characters",
            post(admin_characters::upload_api).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_token,
            )),
        )
        .route(
            "/api/v1/admin/characters/{id}/file",
            post(admin_characters::replace_api).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_token,
            )),
        )
        .route(
            "/api/v1/admin/categories/{id}/thumb",
            post(admin_sources::thumb_api).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_token,
            )),
        )
        .route(
            "/api/v1/admin/messages/voice",
            post(admin_sources::voice_api).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_token,
            )),
        )
        .route(
            "/api/v1/admin/messages/video",
            post(admin_sources::video_api).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_token,
            )),
        )
        .layer(DefaultBodyLimit::disable())
        .layer(MapResponseLayer::new(error::render_json));
    let upload_page = Router::new()
        .route(
            "/admin/characters/{id}/file",
            post(admin_characters::replace_form).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_session,
            )),
        )
        .route(
            "/admin/characters",
            post(admin_characters::upload_form).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_session,
            )),
        )
        .route(
            "/admin/categories/{id}/thumb-upload",
            post(admin_sources::thumb_form).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_session,
            )),
        )
        .route(
            "/admin/messages/voice",
            post(admin_sources::voice_form).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_session,
            )),
        )
        .route(
            "/admin/messages/video",
            post(admin_sources::video_form).layer(axum::middleware::from_fn_with_state(
                state.clone(),
                admin::require_session,
            )),
        )
        .layer(DefaultBodyLimit::disable())
        .layer(MapResponseLayer::new(error::render_html));
    uploads
        .merge(upload_page)
        .merge(admin_pages)
        .merge(admin_api)
        .merge(api)
        .merge(pages)
        .layer(tower_http::timeout::RequestBodyTimeoutLayer::new(
            state.body_timeout,
        ))
        .layer(MapResponseLayer::new(security_headers))
        .layer(tower_http::trace::TraceLayer::new_for_http())
        .with_state(state)
}

async fn not_found(req: Request) -> AppError {
    AppError::not_found(format!("There is nothing at {}.", req.uri().path()))
}

/// On every answer: no inline script, no framing by other sites, no MIME sniffing, no full
/// URLs in Referer to other sites (pages that want stricter keep their own).
fn security_headers(mut resp: Response) -> Response {
    let h = resp.headers_mut();
    let set = |h: &mut axum::http::HeaderMap, k: header::HeaderName, v: &'static str| {
        if !h.contains_key(&k) {
            h.insert(k, HeaderValue::from_static(v));
        }
    };
    set(
        h,
        header::CONTENT_SECURITY_POLICY,
        "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; media-src 'self'; object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'",
    );
    set(h, header::X_CONTENT_TYPE_OPTIONS, "nosniff");
    set(h, header::X_FRAME_OPTIONS, "DENY");
    set(
        h,
        header::REFERRER_POLICY,
        "strict-origin-when-cross-origin",
    );
    resp
}
