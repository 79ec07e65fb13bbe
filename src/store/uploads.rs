//! Characters admins bring: the row of an uploaded character beside its report, the landmarks
//! the admin placed, the fit's outputs and its `fit` job; life-cycle changes.

use super::{now, Store};
use crate::domain::{CharacterState, HeadSource};
use serde::Serialize;

/// An uploaded character as the admin pages show it.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct UploadRow {
    /// Row id.
    pub id: i64,
    /// Slug.
    pub slug: String,
    /// Display name.
    pub name: String,
    /// Version (bumped by every change of head or landmarks).
    pub version: i64,
    /// Triangles.
    pub triangles: i64,
    /// Where the head comes from.
    #[sqlx(try_from = "String")]
    #[serde(skip)]
    pub head_source: HeadSource,
    /// Landmarks JSON.
    #[serde(skip)]
    pub landmarks: Option<String>,
    /// Life cycle.
    #[sqlx(try_from = "String")]
    pub state: CharacterState,
    /// Licence.
    pub licence: String,
    /// Attribution.
    pub attribution: String,
    /// The validation report JSON.
    #[serde(skip)]
    pub report: Option<String>,
    /// Landmark names placed by hand (JSON list).
    #[serde(skip)]
    pub placed: String,
    /// Part kinds corrected by hand (JSON).
    #[serde(skip)]
    pub corrections: String,
    /// The fit's outputs JSON.
    #[serde(skip)]
    pub fit: Option<String>,
    /// The fit job.
    pub fit_job_id: Option<i64>,
    /// Portrait.
    pub poster_key: Option<String>,
    /// Greetings made with it.
    pub greetings: i64,
}

impl UploadRow {
    /// Landmark names placed by hand.
    pub fn placed_names(&self) -> Vec<String> {
        serde_json::from_str(&self.placed).unwrap_or_default()
    }
}

const COLS: &str = "c.id, c.slug, c.name, c.version, c.triangles, c.head_source, c.landmarks, c.state,
    c.licence, c.attribution, c.report, c.placed, c.corrections, c.fit, c.fit_job_id, c.poster_key,
    (SELECT COUNT(*) FROM greetings g JOIN renders r ON r.id = g.render_id WHERE r.character_id = c.id) AS greetings";

/// A finished fit.
pub struct FitDone<'a> {
    /// Character.
    pub id: i64,
    /// The version fitted.
    pub version: i64,
    /// The outputs JSON.
    pub fit: &'a str,
    /// Portrait media key.
    pub poster: &'a str,
    /// Triangles.
    pub triangles: i64,
}

/// A new uploaded character.
pub struct NewUpload<'a> {
    /// Display name.
    pub name: &'a str,
    /// Licence.
    pub licence: &'a str,
    /// Attribution.
    pub attribution: &'a str,
    /// The original file (`upload:<media key>`).
    pub head: HeadSource,
    /// Guessed landmarks JSON.
    pub landmarks: &'a str,
    /// The report JSON.
    pub report: &'a str,
    /// Triangles of the head.
    pub triangles: i64,
}

impl Store {
    /// Record an uploaded character (a draft); its id.
    pub async fn add_upload(&self, u: &NewUpload<'_>) -> anyhow::Result<i64> {
        let mut tx = self.write_tx().await?;
        let n: i64 = sqlx::query_scalar("SELECT COALESCE(MAX(id), 0) + 1 FROM characters")
            .fetch_one(&mut *tx)
            .await?;
        let base: String = u
            .name
            .to_lowercase()
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
            .collect::<String>()
            .split('-')
            .filter(|s| !s.is_empty())
            .collect::<Vec<_>>()
            .join("-");
        let slug = format!("{}-{n}", if base.is_empty() { "character" } else { &base });
        let id = sqlx::query_scalar(
            "INSERT INTO characters (slug, name, version, triangles, head_source, landmarks, state,
                 licence, attribution, report, created_at)
             VALUES (?, ?, 1, ?, ?, ?, 'draft', ?, ?, ?, ?) RETURNING id",
        )
        .bind(&slug)
        .bind(u.name)
        .bind(u.triangles)
        .bind(u.head.to_string())
        .bind(u.landmarks)
        .bind(u.licence)
        .bind(u.attribution)
        .bind(u.report)
        .bind(now())
        .fetch_one(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(id)
    }

    /// Every character, any state, newest first (the admin list).
    pub async fn all_characters(&self) -> anyhow::Result<Vec<UploadRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {COLS} FROM characters c ORDER BY c.id DESC"
        ))
        .fetch_all(&self.pool)
        .await?)
    }

    /// One character with its admin columns.
    pub async fn upload(&self, id: i64) -> anyhow::Result<Option<UploadRow>> {
        Ok(
            sqlx::query_as(&format!("SELECT {COLS} FROM characters c WHERE c.id = ?"))
                .bind(id)
                .fetch_optional(&self.pool)
                .await?,
        )
    }

    /// New landmarks (a version up, the fit cleared, back to draft); the new version.
    pub async fn set_landmarks(
        &self,
        id: i64,
        landmarks: &str,
        placed: &str,
    ) -> anyhow::Result<Option<i64>> {
        Ok(sqlx::query_scalar(
            "UPDATE characters SET landmarks = ?, placed = ?, version = version + 1, fit = NULL,
                 state = CASE WHEN state = 'retired' THEN 'retired' ELSE 'draft' END
             WHERE id = ? RETURNING version",
        )
        .bind(landmarks)
        .bind(placed)
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// A new file for a character (re-upload): head, landmarks, report and triangles replaced,
    /// corrections and the fit cleared, a version up, back to draft. The new version.
    pub async fn replace_upload(
        &self,
        id: i64,
        head: &HeadSource,
        landmarks: &str,
        report: &str,
        triangles: i64,
    ) -> anyhow::Result<Option<i64>> {
        Ok(sqlx::query_scalar(
            "UPDATE characters SET head_source = ?, landmarks = ?, report = ?, triangles = ?,
                 corrections = '[]', fit = NULL, version = version + 1,
                 state = CASE WHEN state = 'retired' THEN 'retired' ELSE 'draft' END
             WHERE id = ? RETURNING version",
        )
        .bind(head.to_string())
        .bind(landmarks)
        .bind(report)
        .bind(triangles)
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Queue the fit of a character under `key` (a failed one again), the character pointed at
    /// it in the same transaction (a worker claiming it at once finds what it fits). The job.
    pub async fn queue_fit(&self, id: i64, key: &str) -> anyhow::Result<i64> {
        let mut tx = self.write_tx().await?;
        let (job, _) =
            super::jobs::enqueue_in(&mut tx, crate::domain::JobKind::Fit, key, 5).await?;
        sqlx::query(
            "UPDATE jobs SET state = 'queued', error = NULL, progress = 0, attempts = 0, updated_at = ?
             WHERE id = ? AND state = 'failed'",
        )
        .bind(now())
        .bind(job)
        .execute(&mut *tx)
        .await?;
        sqlx::query("UPDATE characters SET state = 'fitting', fit_job_id = ? WHERE id = ?")
            .bind(job)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(job)
    }

    /// Record a fit of `version` and finish its job, only while `owner` holds the lease; the
    /// character becomes ready unless its landmarks moved meanwhile (a newer version).
    pub async fn finish_fit(&self, job: i64, owner: &str, f: &FitDone<'_>) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        if !super::jobs::complete_job(&mut tx, job, owner).await? {
            tx.rollback().await?;
            return Ok(false);
        }
        sqlx::query(
            "UPDATE characters SET fit = ?, poster_key = ?, triangles = ?,
                 state = CASE WHEN state IN ('fitting', 'draft') THEN 'ready' ELSE state END
             WHERE id = ? AND version = ?",
        )
        .bind(f.fit)
        .bind(f.poster)
        .bind(f.triangles)
        .bind(f.id)
        .bind(f.version)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Set a fit's outputs directly (tests of what refers to media).
    #[doc(hidden)]
    pub async fn test_set_fit(&self, id: i64, fit: &str) -> anyhow::Result<()> {
        sqlx::query("UPDATE characters SET fit = ? WHERE id = ?")
            .bind(fit)
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// The character a fit job is for.
    pub async fn upload_of_fit_job(&self, job: i64) -> anyhow::Result<Option<UploadRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {COLS} FROM characters c WHERE c.fit_job_id = ?"
        ))
        .bind(job)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// New part corrections and the landmarks that go with them (a version up, back to draft).
    pub async fn set_corrections(
        &self,
        id: i64,
        corrections: &str,
        landmarks: &str,
        report: &str,
    ) -> anyhow::Result<Option<i64>> {
        Ok(sqlx::query_scalar(
            "UPDATE characters SET corrections = ?, landmarks = ?, report = ?, version = version + 1, fit = NULL,
                 state = CASE WHEN state = 'retired' THEN 'retired' ELSE 'draft' END
             WHERE id = ? RETURNING version",
        )
        .bind(corrections)
        .bind(landmarks)
        .bind(report)
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Change the life-cycle state from one of `from`; false when it was in none of them.
    pub async fn set_character_state(
        &self,
        id: i64,
        to: CharacterState,
        from: &[CharacterState],
    ) -> anyhow::Result<bool> {
        let list = from
            .iter()
            .map(|s| format!("'{}'", s.as_str()))
            .collect::<Vec<_>>()
            .join(",");
        Ok(sqlx::query(&format!(
            "UPDATE characters SET state = ? WHERE id = ? AND state IN ({list})"
        ))
        .bind(to.as_str())
        .bind(id)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Delete a character nobody made a greeting with (its renders first); false when it has
    /// greetings (retire it instead).
    pub async fn delete_character(&self, id: i64) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        let used: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM greetings g JOIN renders r ON r.id = g.render_id WHERE r.character_id = ?",
        )
        .bind(id)
        .fetch_one(&mut *tx)
        .await?;
        if used > 0 {
            return Ok(false);
        }
        sqlx::query("DELETE FROM renders WHERE character_id = ?")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        sqlx::query("DELETE FROM characters WHERE id = ?")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(true)
    }
}
