//! The admin's characters: the list and the upload form (`/admin`), one character's page
//! (report, parts, landmark views, fit, approval, publish), the views and the preview as
//! pictures, and the same as JSON under `/api/v1/admin/characters`.
//!
//! `page.rs` the list and a character's page with its pictures · `uploads.rs` a file in, by
//! form or API · `edit.rs` landmarks and parts moved, the fit, approval and publishing.

mod edit;
mod page;
mod uploads;

pub(super) use edit::{action_api, action_form, landmark_api, landmark_form, part_form};
pub(super) use page::{character_page, get_api, home, list_api, preview_png, view_png};
pub(super) use uploads::{replace_api, replace_form, upload_api, upload_form};

use super::admin::Signed;
use super::limits::ClientIp;
use super::{upload, AppState};
use crate::app::characters::{self, UploadMeta, Who};
use crate::app::Error;
use crate::domain::CharacterState;
use crate::store::uploads::UploadRow;
use crate::web::error::AppError;
use askama::Template;
use axum::body::Body;
use axum::extract::rejection::FormRejection;
use axum::extract::{Multipart, Path, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{Html, IntoResponse, Redirect, Response};
use axum::{Extension, Form, Json};
use serde::Deserialize;
use studio::intake::views::{self, Views};
use studio::intake::{Corrections, Kind, Limits, View};

fn who(s: &Signed, ip: std::net::IpAddr) -> Who {
    Who {
        actor: s.admin.email.clone(),
        address: ip.to_string(),
    }
}

async fn temp_upload(s: &AppState) -> Result<upload::TempFile, AppError> {
    upload::temp_file(s, "character.glb").await
}

async fn body_to_temp(s: &AppState, body: Body, empty: &str) -> Result<upload::TempFile, AppError> {
    upload::body_to_temp(s, body, empty, s.max_character_bytes, "character.glb").await
}

#[derive(Deserialize)]
pub(super) struct CsrfQuery {
    #[serde(default)]
    csrf: String,
}

fn json_str(v: &serde_json::Value, k: &str) -> String {
    v.get(k)
        .map(|x| match x {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        })
        .unwrap_or_default()
}

fn string_list(v: &serde_json::Value, k: &str) -> Vec<String> {
    v.get(k)
        .and_then(|a| a.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|x| x.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

fn detail(s: &AppState, c: &UploadRow) -> serde_json::Value {
    let base = &s.ctx.public_url;
    let parse = |o: &Option<String>| -> serde_json::Value {
        o.as_deref()
            .and_then(|r| serde_json::from_str(r).ok())
            .unwrap_or_default()
    };
    let mut fit = parse(&c.fit);
    if let Some(m) = fit.as_object_mut() {
        for k in ["sheet", "poster", "front", "side", "movie"] {
            if let Some(key) = m.get(k).and_then(|v| v.as_str()).map(str::to_string) {
                m.insert(format!("{k}_url"), format!("{base}/media/{key}").into());
            }
        }
    }
    serde_json::json!({
        "id": c.id,
        "slug": c.slug,
        "name": c.name,
        "state": c.state,
        "version": c.version,
        "triangles": c.triangles,
        "licence": c.licence,
        "attribution": c.attribution,
        "greetings": c.greetings,
        "fit_job": c.fit_job_id,
        "placed": characters::placed(c),
        "landmarks": parse(&c.landmarks).get("points").cloned().unwrap_or_default(),
        "report": parse(&c.report),
        "fit": fit,
    })
}
