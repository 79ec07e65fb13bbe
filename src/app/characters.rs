//! Characters admins bring (issue 11): an upload is taken in whole (`studio::intake`) before
//! anything is stored; landmarks are moved by a click cast onto the mesh; the fit is a job;
//! publish, unpublish, retire. Every change is a new version and is in the audit log.

use super::{Error, Result};
use crate::domain::{CharacterState, HeadSource};
use crate::jobs::Jobs;
use crate::store::uploads::{NewUpload, UploadRow};
use crate::store::Store;
use crate::tempfiles::TempFile;
use facerig::Landmarks;
use std::path::PathBuf;
use studio::intake::{self, Corrections, Kind, Limits, Refusal, View};

/// Who did it, for the audit log.
#[derive(Debug, Clone)]
pub struct Who {
    /// The admin's address, or `cli`.
    pub actor: String,
    /// Client address.
    pub address: String,
}

/// What the admin says about an upload.
#[derive(Debug, Clone, Default, serde::Deserialize)]
pub struct UploadMeta {
    /// Display name.
    #[serde(default)]
    pub name: String,
    /// Licence (required), e.g. `CC BY 4.0`.
    #[serde(default)]
    pub licence: String,
    /// Attribution (required), e.g. `Lee Perry-Smith`.
    #[serde(default)]
    pub attribution: String,
}

fn field(v: &str, what: &str, max: usize) -> Result<String> {
    let t: String = v
        .trim()
        .chars()
        .filter(|c| crate::domain::kept(*c))
        .collect();
    if t.is_empty() {
        return Err(Error::Invalid(format!("The {what} is required.")));
    }
    if t.chars().count() > max {
        return Err(Error::Invalid(format!(
            "The {what} is at most {max} characters."
        )));
    }
    Ok(t)
}

/// The outcome of an upload: the new character and the report.
#[derive(Debug)]
pub struct Uploaded {
    /// Character id.
    pub id: i64,
    /// The validation report (JSON).
    pub report: serde_json::Value,
}

/// Why a file was refused, as the report shows it.
pub fn refusal_message(e: &Refusal) -> String {
    let mut s = e.to_string();
    if let Some(c) = s.get(..1) {
        s = c.to_uppercase() + &s[1..];
    }
    if !s.ends_with('.') {
        s.push('.');
    }
    s
}

/// Take in a new file (on the blocking pool); a refusal removes it, is audited against
/// `subject` and answers 422 with the reason.
async fn take_in(
    store: &Store,
    who: &Who,
    tmp: &std::path::Path,
    max_bytes: u64,
    subject: &str,
) -> Result<intake::Intake> {
    let path = tmp.to_path_buf();
    let limits = Limits {
        max_bytes,
        ..Limits::default()
    };
    let taken = tokio::task::spawn_blocking(move || {
        intake::inspect_file(&path, &limits, &Corrections::default())
    })
    .await
    .map_err(|e| Error::Internal(e.into()))?;
    match taken {
        Ok(i) => Ok(i),
        Err(e) => {
            let msg = refusal_message(&e);
            store
                .audit(&who.actor, "character.refused", subject, &msg, &who.address)
                .await?;
            Err(Error::Invalid(msg))
        }
    }
}

/// Take in an uploaded file already streamed to `tmp` (removed in every case) and record a
/// draft character with its guessed landmarks.
pub async fn upload(
    store: &Store,
    who: &Who,
    tmp: TempFile,
    meta: UploadMeta,
    max_bytes: u64,
) -> Result<Uploaded> {
    let checked = (|| {
        Ok::<_, Error>((
            field(&meta.name, "name", 80)?,
            field(&meta.licence, "licence", 200)?,
            field(&meta.attribution, "attribution", 300)?,
        ))
    })();
    let (name, licence, attribution) = match checked {
        Ok(v) => v,
        Err(e) => return Err(e),
    };
    let intake = take_in(store, who, tmp.path(), max_bytes, &name).await?;
    let key = store
        .put_media_file(tmp.path().to_path_buf(), "model/gltf-binary")
        .await?;
    let report = serde_json::to_value(&intake.report).map_err(anyhow::Error::from)?;
    let id = store
        .add_upload(&NewUpload {
            name: &name,
            licence: &licence,
            attribution: &attribution,
            head: HeadSource::Upload(key),
            landmarks: &intake.landmarks.to_json(),
            report: &report.to_string(),
            triangles: intake.mesh.triangle_count() as i64,
        })
        .await?;
    store
        .audit(
            &who.actor,
            "character.upload",
            &id.to_string(),
            &format!("{name} ({} triangles)", intake.mesh.triangle_count()),
            &who.address,
        )
        .await?;
    Ok(Uploaded { id, report })
}

/// A new file for an uploaded character (version n+1): taken in whole first (a refusal changes
/// nothing); the points the admin placed are kept, everything else is guessed again.
pub async fn replace_file(
    store: &Store,
    who: &Who,
    id: i64,
    tmp: TempFile,
    max_bytes: u64,
) -> Result<i64> {
    let row = get(store, id).await?;
    uploaded_file(store, &row)?;
    let intake = take_in(store, who, tmp.path(), max_bytes, &id.to_string()).await?;
    let mut points = intake.landmarks.points().clone();
    if let Some(old) = row
        .landmarks
        .as_deref()
        .and_then(|l| Landmarks::from_json(l).ok())
    {
        for n in placed(&row) {
            if let Some(p) = old.points().get(&n) {
                points.insert(n, *p);
            }
        }
    }
    let lm = Landmarks::new(intake.landmarks.source().to_string(), points)
        .map_err(|e| Error::Invalid(format!("{e}.")))?;
    let key = store
        .put_media_file(tmp.path().to_path_buf(), "model/gltf-binary")
        .await?;
    let report = serde_json::to_string(&intake.report).map_err(anyhow::Error::from)?;
    let version = store
        .replace_upload(
            id,
            &HeadSource::Upload(key),
            &lm.to_json(),
            &report,
            intake.mesh.triangle_count() as i64,
        )
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no character {id}.")))?;
    store
        .audit(
            &who.actor,
            "character.file",
            &id.to_string(),
            &format!("new file → version {version}"),
            &who.address,
        )
        .await?;
    Ok(version)
}

/// A character with its admin columns.
pub async fn get(store: &Store, id: i64) -> Result<UploadRow> {
    store
        .upload(id)
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no character {id}.")))
}

fn uploaded_file(store: &Store, row: &UploadRow) -> Result<PathBuf> {
    match &row.head_source {
        HeadSource::Upload(key) => Ok(store.media_path(key)),
        _ => Err(Error::Conflict(
            "This is a built-in character; only uploaded ones are edited here.".into(),
        )),
    }
}

/// Names placed by hand.
pub fn placed(row: &UploadRow) -> Vec<String> {
    row.placed_names()
}

/// A click on a landmark view.
#[derive(Debug, Clone, Copy)]
pub struct Click<'a> {
    /// `front` or `side`.
    pub view: &'a str,
    /// Picture pixels.
    pub px: f32,
    /// Picture pixels.
    pub py: f32,
    /// The width the picture was shown at, when not its own.
    pub shown: Option<f32>,
}

/// Move one landmark to the surface point under a click on a view; a new version. The fresh
/// preview is made by [`preview`].
pub async fn move_landmark(
    store: &Store,
    who: &Who,
    id: i64,
    name: &str,
    click: Click<'_>,
) -> Result<i64> {
    let Click {
        view,
        px,
        py,
        shown,
    } = click;
    let row = get(store, id).await?;
    let file = uploaded_file(store, &row)?;
    if !facerig::landmarks::REQUIRED.contains(&name) {
        return Err(Error::Invalid(format!(
            "`{name}` is not a landmark the rig uses."
        )));
    }
    let v = intake::views::view_named(view)
        .ok_or_else(|| Error::Invalid(format!("`{view}` is not a view (front or side).")))?;
    if !(px.is_finite() && py.is_finite()) {
        return Err(Error::Invalid("The click has no position.".into()));
    }
    let fix = Corrections::from_json(&row.corrections);
    let current = row.landmarks.clone().unwrap_or_default();
    let lm_name = name.to_string();
    let moved = tokio::task::spawn_blocking(move || -> Result<String> {
        let i = intake::inspect_file(&file, &Limits::stored(), &fix)
            .map_err(|e| Error::Invalid(refusal_message(&e)))?;
        let views = intake::views::Views::new(&i.mesh)
            .ok_or_else(|| Error::Invalid("The head has no surface to click on.".into()))?;
        // A click on a picture shown at another width (the page's script says which) is
        // scaled to the view's own pixels.
        let k = match shown {
            Some(w) if w > 0.0 => views.size(v).0 as f32 / w,
            _ => 1.0,
        };
        let p = views.pick(v, px * k, py * k).ok_or_else(|| {
            Error::Invalid("That click is off the head: click on the surface.".into())
        })?;
        let lm = Landmarks::from_json(&current).map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut points = lm.points().clone();
        let mut p = [f64::from(p.x), f64::from(p.y), f64::from(p.z)];
        if v == View::Left && lm_name.ends_with("_r") {
            // The side view shows the left; a right-side point is its mirror.
            p[0] = 2.0 * lm.midline_x() - p[0];
        }
        points.insert(lm_name.clone(), p);
        let moved = Landmarks::new(lm.source().to_string(), points)
            .map_err(|e| Error::Invalid(format!("{e}.")))?;
        Ok(moved.to_json())
    })
    .await
    .map_err(|e| Error::Internal(e.into()))??;
    let mut names = placed(&row);
    if !names.iter().any(|n| n == name) {
        names.push(name.to_string());
    }
    let version = store
        .set_landmarks(
            id,
            &moved,
            &serde_json::to_string(&names).map_err(anyhow::Error::from)?,
        )
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no character {id}.")))?;
    store
        .audit(
            &who.actor,
            "character.landmark",
            &id.to_string(),
            &format!("{name} on the {view} view → version {version}"),
            &who.address,
        )
        .await?;
    Ok(version)
}

/// Correct what a part is; the guesses are made again, but never over a placed landmark.
pub async fn set_part(store: &Store, who: &Who, id: i64, part: usize, kind: &str) -> Result<i64> {
    let row = get(store, id).await?;
    let file = uploaded_file(store, &row)?;
    let k =
        Kind::parse(kind).ok_or_else(|| Error::Invalid(format!("`{kind}` is not a part kind.")))?;
    let mut fix = Corrections::from_json(&row.corrections);
    fix.set(part, k);
    let keep = placed(&row);
    let current = row.landmarks.clone().unwrap_or_default();
    let f2 = fix.clone();
    let (landmarks, report) = tokio::task::spawn_blocking(move || -> Result<(String, String)> {
        let i = intake::inspect_file(&file, &Limits::stored(), &f2)
            .map_err(|e| Error::Invalid(refusal_message(&e)))?;
        let old = Landmarks::from_json(&current).ok();
        let mut points = i.landmarks.points().clone();
        if let Some(old) = old {
            for n in &keep {
                if let Some(p) = old.points().get(n) {
                    points.insert(n.clone(), *p);
                }
            }
        }
        let lm = Landmarks::new(i.landmarks.source().to_string(), points)
            .map_err(|e| Error::Invalid(format!("{e}.")))?;
        let report = serde_json::to_string(&i.report).map_err(anyhow::Error::from)?;
        Ok((lm.to_json(), report))
    })
    .await
    .map_err(|e| Error::Internal(e.into()))??;
    let version = store
        .set_corrections(id, &fix.to_json(), &landmarks, &report)
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no character {id}.")))?;
    store
        .audit(
            &who.actor,
            "character.part",
            &id.to_string(),
            &format!("part {part} is {kind} → version {version}"),
            &who.address,
        )
        .await?;
    Ok(version)
}

/// Queue the fit of the current version.
pub async fn fit(store: &Store, jobs: &Jobs, who: &Who, id: i64) -> Result<i64> {
    let row = get(store, id).await?;
    uploaded_file(store, &row)?;
    if row.state == CharacterState::Retired {
        return Err(Error::Conflict(
            "A retired character is not fitted again.".into(),
        ));
    }
    // The same version again: a failed fit is run again, a done one stands (and the
    // character is ready again at once: the job's end already recorded its fit).
    let key = format!("fit:{id}:v{}", row.version);
    let job = store.queue_fit(id, &key).await?;
    if row.fit.is_some() {
        store
            .set_character_state(id, CharacterState::Ready, &[CharacterState::Fitting])
            .await?;
    }
    jobs.kick();
    store
        .audit(
            &who.actor,
            "character.fit",
            &id.to_string(),
            &format!("version {}", row.version),
            &who.address,
        )
        .await?;
    Ok(job)
}

/// Publish (ready → published), unpublish (published → ready) or retire.
pub async fn set_state(store: &Store, who: &Who, id: i64, to: CharacterState) -> Result<()> {
    let row = get(store, id).await?;
    let from: &[CharacterState] = match to {
        CharacterState::Published => &[CharacterState::Ready],
        CharacterState::Ready => &[CharacterState::Published, CharacterState::Retired],
        CharacterState::Retired => &[
            CharacterState::Draft,
            CharacterState::Ready,
            CharacterState::Published,
            CharacterState::Fitting,
        ],
        _ => &[],
    };
    if to == CharacterState::Ready && row.state == CharacterState::Retired && row.fit.is_none() {
        return Err(Error::Conflict(
            "Fit it again before bringing it back.".into(),
        ));
    }
    if !store.set_character_state(id, to, from).await? {
        let why = match (to, row.state) {
            (CharacterState::Published, CharacterState::Draft | CharacterState::Fitting) => {
                "It has to be fitted and approved first: press Fit, look at the sheet, then publish.".to_string()
            }
            (_, s) => format!("It is {s}; that cannot become {to}."),
        };
        return Err(Error::Conflict(why));
    }
    store
        .audit(
            &who.actor,
            &format!("character.{to}"),
            &id.to_string(),
            &row.name,
            &who.address,
        )
        .await?;
    Ok(())
}

/// Delete a character nobody has made a greeting with; one with greetings is retired.
pub async fn delete(store: &Store, who: &Who, id: i64) -> Result<bool> {
    let row = get(store, id).await?;
    uploaded_file(store, &row)?;
    let deleted = store.delete_character(id).await?;
    if !deleted {
        set_state(store, who, id, CharacterState::Retired).await?;
        return Ok(false);
    }
    store
        .audit(
            &who.actor,
            "character.delete",
            &id.to_string(),
            &row.name,
            &who.address,
        )
        .await?;
    Ok(true)
}
