//! A character changed by its admin: a landmark moved on a view, a part's kind, and the
//! actions (fit, approve, publish, retire), by form and by API.

use super::*;

#[derive(Deserialize)]
pub(in crate::web) struct ViewQuery {
    view: Option<String>,
}

#[derive(Deserialize)]
pub(in crate::web) struct LandmarkForm {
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
pub(in crate::web) async fn landmark_form(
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
pub(in crate::web) struct PartForm {
    csrf: String,
    part: usize,
    kind: String,
}

pub(in crate::web) async fn part_form(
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
pub(in crate::web) struct ActionPath {
    id: i64,
    action: String,
}

#[derive(Deserialize)]
pub(in crate::web) struct CsrfForm {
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

pub(in crate::web) async fn action_form(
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

pub(in crate::web) async fn action_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(p): Path<ActionPath>,
) -> Result<Json<serde_json::Value>, AppError> {
    Ok(Json(act(&s, &who(&signed, ip), p.id, &p.action).await?))
}

#[derive(Deserialize)]
pub(in crate::web) struct LandmarkJson {
    name: String,
    view: String,
    x: f32,
    y: f32,
}

/// `{"name", "view": "front"|"side", "x", "y"}` in view pixels (`GET …/views/front.png`).
pub(in crate::web) async fn landmark_api(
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
