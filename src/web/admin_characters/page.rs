//! The list (`/admin`), one character's page, its landmark views and expression preview as
//! pictures, and the same as JSON.

use super::*;

/// A row as the list shows it.
pub(in crate::web) struct ListItem {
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

pub(in crate::web) async fn home(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
) -> Result<Response, AppError> {
    home_with(&s, &signed, String::new(), StatusCode::OK).await
}

pub(super) async fn home_with(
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

/// A guess as the page lists it.
pub(in crate::web) struct LandmarkLine {
    name: String,
    confidence: String,
    colour: &'static str,
    how: String,
    front: (String, String),
    side: Option<(String, String)>,
}

/// A part as the page lists it.
pub(in crate::web) struct PartLine {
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

pub(in crate::web) async fn character_page(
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
        // The upload's, then the fitted rig's.
        warnings: string_list(&report, "warnings")
            .into_iter()
            .chain(string_list(&fit, "warnings"))
            .collect(),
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
pub(in crate::web) struct ViewPath {
    id: i64,
    view: String,
}

#[derive(Deserialize)]
pub(in crate::web) struct DotsQuery {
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
pub(in crate::web) async fn view_png(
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
pub(in crate::web) async fn preview_png(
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

pub(in crate::web) async fn list_api(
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

pub(in crate::web) async fn get_api(
    State(s): State<AppState>,
    Path(id): Path<i64>,
) -> Result<Json<serde_json::Value>, AppError> {
    let c = characters::get(&s.ctx.store, id).await?;
    Ok(Json(detail(&s, &c)))
}
