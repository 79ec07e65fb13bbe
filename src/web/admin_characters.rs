//! The admin's characters: the list and the upload form (`/admin`), one character's page
//! (report, parts, landmark views, fit, approval, publish), the views and the preview as
//! pictures, and the same as JSON under `/api/v1/admin/characters`.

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

/// A row as the list shows it.
pub(super) struct ListItem {
    row: UploadRow,
    uploaded: bool,
}

#[derive(Template)]
#[template(path = "admin/home.html")]
struct HomePage {
    who: String,
    csrf: String,
    items: Vec<ListItem>,
    max_mb: u64,
    error: String,
}

pub(super) async fn home(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
) -> Result<Response, AppError> {
    home_with(&s, &signed, String::new(), StatusCode::OK).await
}

async fn home_with(
    s: &AppState,
    signed: &Signed,
    error: String,
    status: StatusCode,
) -> Result<Response, AppError> {
    let items = s
        .ctx
        .store
        .all_characters()
        .await?
        .into_iter()
        .map(|row| ListItem {
            uploaded: matches!(row.head_source, crate::domain::HeadSource::Upload(_)),
            row,
        })
        .collect();
    let page = HomePage {
        who: signed.admin.email.clone(),
        csrf: signed.csrf(s),
        items,
        max_mb: s.max_character_bytes >> 20,
        error,
    };
    Ok((status, Html(page.render()?)).into_response())
}

fn temp_upload(s: &AppState) -> std::path::PathBuf {
    upload::temp_path(s, "character.glb")
}

async fn body_to_temp(
    s: &AppState,
    body: Body,
    empty: &str,
) -> Result<std::path::PathBuf, AppError> {
    upload::body_to_temp(s, body, empty, s.max_character_bytes, "character.glb").await
}

#[derive(Deserialize)]
pub(super) struct CsrfQuery {
    #[serde(default)]
    csrf: String,
}

/// The upload form (multipart: name, licence, attribution, file), CSRF in the query.
pub(super) async fn upload_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    headers: HeaderMap,
    Query(q): Query<CsrfQuery>,
    mut form: Multipart,
) -> Result<Response, AppError> {
    signed.check(&s, &q.csrf, &headers)?;
    let mut meta = UploadMeta::default();
    let tmp = temp_upload(&s);
    upload::ensure_tmp(&tmp).await?;
    let mut got_file = 0u64;
    let result: Result<(), AppError> = async {
        while let Some(field) = form
            .next_field()
            .await
            .map_err(|e| Error::BadRequest(format!("The form did not arrive whole: {e}.")))?
        {
            match field.name().unwrap_or("") {
                "file" => {
                    got_file = upload::stream_to(&tmp, field, s.max_character_bytes).await?;
                }
                name @ ("name" | "licence" | "attribution") => {
                    let name = name.to_string();
                    let v = field.text().await.map_err(|e| {
                        Error::BadRequest(format!("The form did not arrive whole: {e}."))
                    })?;
                    let v: String = v.chars().take(1000).collect();
                    match name.as_str() {
                        "name" => meta.name = v,
                        "licence" => meta.licence = v,
                        _ => meta.attribution = v,
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }
    .await;
    if let Err(e) = result {
        let _ = tokio::fs::remove_file(&tmp).await;
        if e.status == StatusCode::PAYLOAD_TOO_LARGE {
            return home_with(&s, &signed, e.message, e.status).await;
        }
        return Err(e);
    }
    if got_file == 0 {
        let _ = tokio::fs::remove_file(&tmp).await;
        return home_with(
            &s,
            &signed,
            "Choose a .glb, .gltf or .vrm file to upload.".into(),
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
    }
    match characters::upload(
        &s.ctx.store,
        &who(&signed, ip),
        tmp,
        meta,
        s.max_character_bytes,
    )
    .await
    {
        Ok(u) => Ok(Redirect::to(&format!("/admin/characters/{}", u.id)).into_response()),
        Err(Error::Invalid(m)) => home_with(&s, &signed, m, StatusCode::UNPROCESSABLE_ENTITY).await,
        Err(e) => Err(e.into()),
    }
}

/// A new file for a character from its page (multipart `file`, CSRF in the query).
pub(super) async fn replace_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    Query(q): Query<CsrfQuery>,
    mut form: Multipart,
) -> Result<Response, AppError> {
    signed.check(&s, &q.csrf, &headers)?;
    let tmp = temp_upload(&s);
    upload::ensure_tmp(&tmp).await?;
    let mut n = 0;
    let got: Result<(), AppError> = async {
        while let Some(field) = form
            .next_field()
            .await
            .map_err(|e| Error::BadRequest(format!("The form did not arrive whole: {e}.")))?
        {
            if field.name() == Some("file") {
                n = upload::stream_to(&tmp, field, s.max_character_bytes).await?;
            }
        }
        Ok(())
    }
    .await;
    if let Err(e) = got {
        let _ = tokio::fs::remove_file(&tmp).await;
        return Err(e);
    }
    if n == 0 {
        let _ = tokio::fs::remove_file(&tmp).await;
        return Err(AppError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "Choose a .glb, .gltf or .vrm file to upload.",
        ));
    }
    characters::replace_file(
        &s.ctx.store,
        &who(&signed, ip),
        id,
        tmp,
        s.max_character_bytes,
    )
    .await?;
    Ok(Redirect::to(&format!("/admin/characters/{id}")).into_response())
}

/// A new file for a character through the API (the body, like the first upload).
pub(super) async fn replace_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    body: Body,
) -> Result<Json<serde_json::Value>, AppError> {
    let tmp = body_to_temp(&s, body, "The request has no body: send the file itself.").await?;
    characters::replace_file(
        &s.ctx.store,
        &who(&signed, ip),
        id,
        tmp,
        s.max_character_bytes,
    )
    .await?;
    let c = characters::get(&s.ctx.store, id).await?;
    Ok(Json(detail(&s, &c)))
}

/// The JSON upload: the file as the body, the rest in the query.
pub(super) async fn upload_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Query(meta): Query<UploadMeta>,
    body: Body,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    let tmp = body_to_temp(
        &s,
        body,
        "The request has no body: send the .glb, .gltf or .vrm file itself.",
    )
    .await?;
    let u = characters::upload(
        &s.ctx.store,
        &who(&signed, ip),
        tmp,
        meta,
        s.max_character_bytes,
    )
    .await?;
    Ok((
        StatusCode::CREATED,
        Json(serde_json::json!({
            "id": u.id,
            "state": "draft",
            "report": u.report,
            "url": format!("{}/api/v1/admin/characters/{}", s.ctx.public_url, u.id),
        })),
    ))
}

/// A guess as the page lists it.
pub(super) struct LandmarkLine {
    name: String,
    confidence: String,
    colour: &'static str,
    how: String,
    front: (String, String),
    side: Option<(String, String)>,
}

/// A part as the page lists it.
pub(super) struct PartLine {
    index: usize,
    name: String,
    kind: &'static str,
    triangles: usize,
    why: String,
}

#[derive(Template)]
#[template(path = "admin/character.html")]
struct CharacterPage {
    who: String,
    csrf: String,
    c: UploadRow,
    state: &'static str,
    facts: Vec<(String, String)>,
    landmarks: Vec<LandmarkLine>,
    parts: Vec<PartLine>,
    kinds: Vec<&'static str>,
    fit_sheet: String,
    fit_movie: String,
    fit_poster: String,
    fit_seconds: String,
    lod: (String, String),
    job_state: String,
    job_progress: u32,
    job_error: String,
    front_size: (usize, usize),
    side_size: (usize, usize),
    vrm: Vec<(String, String)>,
    changes: Vec<String>,
    warnings: Vec<String>,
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

/// The views of an uploaded character's head, on the blocking pool.
async fn head_views(
    s: &AppState,
    row: &UploadRow,
) -> Result<(Views, facerig::Landmarks), AppError> {
    let crate::domain::HeadSource::Upload(key) = &row.head_source else {
        return Err(AppError::new(
            StatusCode::CONFLICT,
            "This is a built-in character; only uploaded ones are edited here.",
        ));
    };
    let path = s.ctx.store.media_path(key);
    let fix = Corrections::from_json(&row.corrections);
    let lm = row.landmarks.clone().unwrap_or_default();
    tokio::task::spawn_blocking(move || -> anyhow::Result<(Views, facerig::Landmarks)> {
        let i = studio::intake::inspect_file(&path, &Limits::stored(), &fix)?;
        let v = Views::new(&i.mesh).ok_or_else(|| anyhow::anyhow!("no surface"))?;
        let lm = facerig::Landmarks::from_json(&lm).unwrap_or(i.landmarks);
        Ok((v, lm))
    })
    .await
    .map_err(anyhow::Error::from)?
    .map_err(AppError::from)
}

pub(super) async fn character_page(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
) -> Result<Response, AppError> {
    let c = characters::get(&s.ctx.store, id).await?;
    let report: serde_json::Value = c
        .report
        .as_deref()
        .and_then(|r| serde_json::from_str(r).ok())
        .unwrap_or_default();
    let fit: serde_json::Value = c
        .fit
        .as_deref()
        .and_then(|r| serde_json::from_str(r).ok())
        .unwrap_or_default();
    let (views, lm) = head_views(&s, &c).await?;
    let placed = characters::placed(&c);
    let guesses: Vec<serde_json::Value> = report
        .get("guesses")
        .and_then(|g| g.as_array())
        .cloned()
        .unwrap_or_default();
    let (fw, fh) = views.size(View::Front);
    let (sw, sh) = views.size(View::Left);
    let pct = |x: f32, total: usize| format!("{:.2}", 100.0 * x / total as f32);
    let landmarks = lm
        .points()
        .iter()
        .map(|(name, p)| {
            let g = guesses
                .iter()
                .find(|g| g.get("name").and_then(|n| n.as_str()) == Some(name.as_str()));
            let conf = g
                .and_then(|g| g.get("confidence"))
                .and_then(|c| c.as_f64())
                .unwrap_or(0.5) as f32;
            let is_placed = placed.iter().any(|n| n == name);
            let dot = views::Dot {
                name: name.clone(),
                point: glam::Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32),
                confidence: conf,
                placed: is_placed,
            };
            let colour = if is_placed {
                "placed"
            } else if conf >= 0.7 {
                "sure"
            } else if conf >= 0.45 {
                "unsure"
            } else {
                "check"
            };
            let (fx, fy) = views.pixel(View::Front, dot.point);
            let side = (!name.ends_with("_r")).then(|| {
                let (x, y) = views.pixel(View::Left, dot.point);
                (pct(x, sw), pct(y, sh))
            });
            LandmarkLine {
                name: name.clone(),
                confidence: format!("{:.0} %", 100.0 * conf),
                colour,
                how: if is_placed {
                    "placed by hand".into()
                } else {
                    g.and_then(|g| g.get("how"))
                        .and_then(|h| h.as_str())
                        .unwrap_or("")
                        .to_string()
                },
                front: (pct(fx, fw), pct(fy, fh)),
                side,
            }
        })
        .collect();
    let parts = report
        .get("parts")
        .and_then(|p| p.as_array())
        .map(|a| {
            a.iter()
                .enumerate()
                .map(|(index, p)| PartLine {
                    index,
                    name: json_str(p, "name"),
                    kind: Kind::parse(&json_str(p, "kind")).map_or("skin", Kind::as_str),
                    triangles: p.get("triangles").and_then(|t| t.as_u64()).unwrap_or(0) as usize,
                    why: json_str(p, "why"),
                })
                .collect()
        })
        .unwrap_or_default();
    let (job_state, job_progress, job_error) = match c.fit_job_id {
        Some(j) => match s.ctx.store.job(j).await? {
            Some(job) => (
                job.state.to_string(),
                (job.progress * 100.0).round() as u32,
                job.error.clone().unwrap_or_default(),
            ),
            None => (String::new(), 0, String::new()),
        },
        None => (String::new(), 0, String::new()),
    };
    let vrm = report
        .get("vrm")
        .filter(|v| !v.is_null())
        .map(|v| {
            let mut out = vec![
                ("VRM".to_string(), json_str(v, "version")),
                ("Title".to_string(), json_str(v, "title")),
                ("Author".to_string(), json_str(v, "author")),
                ("Licence".to_string(), json_str(v, "licence")),
            ];
            for n in string_list(v, "notes") {
                out.push(("Permission".into(), n));
            }
            out
        })
        .unwrap_or_default();
    let n = |k: &str| json_str(&report, k);
    let generator = n("generator");
    let facts = vec![
        (
            "Format".to_string(),
            if generator.is_empty() {
                n("format")
            } else {
                format!("{}, made with {generator}", n("format"))
            },
        ),
        ("Size".into(), format!("{} bytes", n("bytes"))),
        (
            "Meshes".into(),
            format!(
                "{}; {} triangles in the file, {} kept",
                n("meshes"),
                n("triangles_in_file"),
                n("triangles")
            ),
        ),
        (
            "Skinned".into(),
            format!(
                "{}; {} morph targets (at zero)",
                if report
                    .get("skinned")
                    .and_then(|v| v.as_bool())
                    .unwrap_or(false)
                {
                    "yes (taken in its rest pose)"
                } else {
                    "no"
                },
                n("morph_targets")
            ),
        ),
        (
            "Extensions".into(),
            string_list(&report, "extensions").join(", "),
        ),
    ];
    let lod_n = |i: usize| {
        fit.get("lod_triangles")
            .and_then(|v| v.get(i))
            .map(|v| v.to_string())
            .unwrap_or_default()
    };
    let secs = fit.get("seconds");
    let sec = |k: &str| {
        secs.and_then(|s| s.get(k))
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0)
    };
    let page = CharacterPage {
        who: signed.admin.email.clone(),
        csrf: signed.csrf(&s),
        changes: string_list(&report, "changes"),
        warnings: string_list(&report, "warnings"),
        state: c.state.as_str(),
        c,
        facts,
        landmarks,
        parts,
        kinds: Kind::ALL.iter().map(|k| k.as_str()).collect(),
        fit_sheet: json_str(&fit, "sheet"),
        fit_movie: json_str(&fit, "movie"),
        fit_poster: json_str(&fit, "poster"),
        fit_seconds: format!(
            "{:.2} s (rig {:.2} s, levels of detail {:.2} s), pictures {:.1} s, test movie {:.1} s",
            sec("rig") + sec("lod"),
            sec("rig"),
            sec("lod"),
            sec("pictures"),
            sec("movie")
        ),
        lod: (lod_n(0), lod_n(1)),
        job_state,
        job_progress,
        job_error,
        front_size: (fw, fh),
        side_size: (sw, sh),
        vrm,
    };
    Ok(Html(page.render()?).into_response())
}

#[derive(Deserialize)]
pub(super) struct ViewPath {
    id: i64,
    view: String,
}

#[derive(Deserialize)]
pub(super) struct DotsQuery {
    dots: Option<u8>,
}

/// The first guess's confidence of each landmark, from the report.
fn confidences(row: &UploadRow) -> std::collections::HashMap<String, f32> {
    row.report
        .as_deref()
        .and_then(|r| serde_json::from_str::<serde_json::Value>(r).ok())
        .and_then(|r| r.get("guesses").and_then(|g| g.as_array()).cloned())
        .unwrap_or_default()
        .iter()
        .filter_map(|g| {
            Some((
                g.get("name")?.as_str()?.to_string(),
                g.get("confidence")?.as_f64()? as f32,
            ))
        })
        .collect()
}

/// A landmark view as PNG (`front.png` or `side.png`), dots drawn in (`?dots=0`: without,
/// for the page's script, which draws its own).
pub(super) async fn view_png(
    State(s): State<AppState>,
    Path(p): Path<ViewPath>,
    Query(q): Query<DotsQuery>,
) -> Result<Response, AppError> {
    let view = match p.view.as_str() {
        "front.png" => View::Front,
        "side.png" => View::Left,
        _ => return Err(AppError::not_found("No such view.")),
    };
    let c = characters::get(&s.ctx.store, p.id).await?;
    let (views, lm) = head_views(&s, &c).await?;
    let placed = characters::placed(&c);
    let conf = confidences(&c);
    let with_dots = q.dots != Some(0);
    let png = tokio::task::spawn_blocking(move || {
        let dots = if with_dots {
            studio::fitting::dots(&lm, &|n| conf.get(n).copied().unwrap_or(0.5), &placed)
        } else {
            Vec::new()
        };
        studio::png_io::encode(&views.picture(view, &dots))
    })
    .await
    .map_err(anyhow::Error::from)??;
    Ok((
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "private, max-age=3600"),
        ],
        png,
    )
        .into_response())
}

/// The six expressions (and neutral) of the current version, rendered now: what a landmark
/// move looks like before the fit.
pub(super) async fn preview_png(
    State(s): State<AppState>,
    Path(id): Path<i64>,
) -> Result<Response, AppError> {
    let c = s
        .ctx
        .store
        .character(id)
        .await?
        .ok_or_else(|| AppError::not_found(format!("There is no character {id}.")))?;
    let path = match &c.head_source {
        crate::domain::HeadSource::Upload(k) => s.ctx.store.media_path(k),
        _ => {
            return Err(AppError::not_found(
                "Only uploaded characters have previews.",
            ))
        }
    };
    let (lm, fix, name) = (c.landmarks.clone(), c.corrections.clone(), c.name.clone());
    let png = tokio::task::spawn_blocking(move || -> anyhow::Result<Vec<u8>> {
        let head = studio::cast::load_source(
            &name,
            studio::cast::HeadFile::Upload(&path, &fix),
            lm.as_deref(),
        )?;
        let sheet = studio::contact_sheet(&head, 200, 190)?;
        studio::png_io::encode(&sheet)
    })
    .await
    .map_err(anyhow::Error::from)??;
    Ok((
        [
            (header::CONTENT_TYPE, "image/png"),
            (header::CACHE_CONTROL, "private, max-age=3600"),
        ],
        png,
    )
        .into_response())
}

#[derive(Deserialize)]
pub(super) struct ViewQuery {
    view: Option<String>,
}

#[derive(Deserialize)]
pub(super) struct LandmarkForm {
    csrf: String,
    name: String,
    view: Option<String>,
    #[serde(rename = "at.x")]
    x: Option<f32>,
    #[serde(rename = "at.y")]
    y: Option<f32>,
    /// The dragging script sends the picture's displayed width, so its clicks are scaled.
    shown: Option<f32>,
    px: Option<f32>,
    py: Option<f32>,
}

/// A click on a view (the no-script image button, or the dragging script): the landmark goes
/// to the surface point under it.
pub(super) async fn landmark_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    Query(q): Query<ViewQuery>,
    headers: HeaderMap,
    form: Result<Form<LandmarkForm>, FormRejection>,
) -> Result<Response, AppError> {
    let Form(f) = form.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    signed.check(&s, &f.csrf, &headers)?;
    let view = f.view.or(q.view).unwrap_or_else(|| "front".into());
    let (px, py) = match (f.px.or(f.x), f.py.or(f.y)) {
        (Some(x), Some(y)) => (x, y),
        _ => {
            return Err(AppError::new(
                StatusCode::BAD_REQUEST,
                "The click has no position.",
            ))
        }
    };
    characters::move_landmark(
        &s.ctx.store,
        &who(&signed, ip),
        id,
        &f.name,
        characters::Click {
            view: &view,
            px,
            py,
            shown: f.shown,
        },
    )
    .await?;
    Ok(Redirect::to(&format!("/admin/characters/{id}#landmarks")).into_response())
}

#[derive(Deserialize)]
pub(super) struct PartForm {
    csrf: String,
    part: usize,
    kind: String,
}

pub(super) async fn part_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    form: Result<Form<PartForm>, FormRejection>,
) -> Result<Response, AppError> {
    let Form(f) = form.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    signed.check(&s, &f.csrf, &headers)?;
    characters::set_part(&s.ctx.store, &who(&signed, ip), id, f.part, &f.kind).await?;
    Ok(Redirect::to(&format!("/admin/characters/{id}#parts")).into_response())
}

#[derive(Deserialize)]
pub(super) struct ActionPath {
    id: i64,
    action: String,
}

#[derive(Deserialize)]
pub(super) struct CsrfForm {
    csrf: String,
}

async fn act(
    s: &AppState,
    who: &Who,
    id: i64,
    action: &str,
) -> Result<serde_json::Value, AppError> {
    Ok(match action {
        "fit" => {
            let job = characters::fit(&s.ctx.store, &s.ctx.jobs, who, id).await?;
            serde_json::json!({"job": job, "state": "fitting"})
        }
        "publish" => {
            characters::set_state(&s.ctx.store, who, id, CharacterState::Published).await?;
            s.pages.clear();
            serde_json::json!({"state": "published"})
        }
        "unpublish" => {
            characters::set_state(&s.ctx.store, who, id, CharacterState::Ready).await?;
            s.pages.clear();
            serde_json::json!({"state": "ready"})
        }
        "retire" => {
            characters::set_state(&s.ctx.store, who, id, CharacterState::Retired).await?;
            s.pages.clear();
            serde_json::json!({"state": "retired"})
        }
        "delete" => {
            let deleted = characters::delete(&s.ctx.store, who, id).await?;
            s.pages.clear();
            serde_json::json!({"deleted": deleted, "state": if deleted { "deleted" } else { "retired" }})
        }
        _ => return Err(AppError::not_found("No such action.")),
    })
}

pub(super) async fn action_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(p): Path<ActionPath>,
    headers: HeaderMap,
    form: Result<Form<CsrfForm>, FormRejection>,
) -> Result<Response, AppError> {
    let Form(f) = form.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    signed.check(&s, &f.csrf, &headers)?;
    let v = act(&s, &who(&signed, ip), p.id, &p.action).await?;
    if v.get("state").and_then(|s| s.as_str()) == Some("deleted") {
        return Ok(Redirect::to("/admin").into_response());
    }
    Ok(Redirect::to(&format!("/admin/characters/{}", p.id)).into_response())
}

pub(super) async fn action_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(p): Path<ActionPath>,
) -> Result<Json<serde_json::Value>, AppError> {
    Ok(Json(act(&s, &who(&signed, ip), p.id, &p.action).await?))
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

pub(super) async fn list_api(
    State(s): State<AppState>,
) -> Result<Json<serde_json::Value>, AppError> {
    let rows = s.ctx.store.all_characters().await?;
    let list: Vec<serde_json::Value> = rows
        .iter()
        .map(|c| {
            serde_json::json!({
                "id": c.id, "slug": c.slug, "name": c.name, "state": c.state,
                "version": c.version, "triangles": c.triangles, "greetings": c.greetings,
            })
        })
        .collect();
    Ok(Json(serde_json::json!({ "characters": list })))
}

pub(super) async fn get_api(
    State(s): State<AppState>,
    Path(id): Path<i64>,
) -> Result<Json<serde_json::Value>, AppError> {
    let c = characters::get(&s.ctx.store, id).await?;
    Ok(Json(detail(&s, &c)))
}

#[derive(Deserialize)]
pub(super) struct LandmarkJson {
    name: String,
    view: String,
    x: f32,
    y: f32,
}

/// `{"name", "view": "front"|"side", "x", "y"}` in view pixels (`GET …/views/front.png`).
pub(super) async fn landmark_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    body: Result<Json<LandmarkJson>, axum::extract::rejection::JsonRejection>,
) -> Result<Json<serde_json::Value>, AppError> {
    let Json(b) = body.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    let v = characters::move_landmark(
        &s.ctx.store,
        &who(&signed, ip),
        id,
        &b.name,
        characters::Click {
            view: &b.view,
            px: b.x,
            py: b.y,
            shown: None,
        },
    )
    .await?;
    let c = characters::get(&s.ctx.store, id).await?;
    let mut d = detail(&s, &c);
    d["version"] = v.into();
    Ok(Json(d))
}
