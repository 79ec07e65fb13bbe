//! The admin's catalogue (issue 14): categories (`/admin/categories`), messages
//! (`/admin/messages`: the list and the "from text" form), a speech request's progress, and a
//! message's review page (voice, the phoneme and expression plot, the key-frame editor with
//! presets, a preview movie through the render queue, publish and retire). The same as JSON
//! under `/api/v1/admin/`.
//!
//! `categories.rs` the categories · `messages.rs` the list, a message from text and its
//! progress · `review.rs` one message's review page and its forms.

mod categories;
mod messages;
mod review;

pub(super) use categories::{
    categories_page, categories_with, category_action, category_api, category_create,
    category_thumb, category_update,
};
pub(super) use messages::{
    message_api, message_from_text, messages_page, messages_with, speak_api, speech_api,
    speech_page,
};
pub(super) use review::{
    group_form, keys_api, keys_form, message_action, message_action_api, message_page, preview_form,
};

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

#[derive(Deserialize)]
pub(super) struct CsrfForm {
    csrf: String,
}

#[derive(Deserialize)]
pub(super) struct IdAction {
    id: i64,
    action: String,
}
