//! Greetings and renders. A render is the output of a `render` job: the job row holds its
//! state and lease, the render row what it is of and what it made.

use super::{now, random_hex, sha256_hex, CharacterRow, MessageRow, Store, RENDERER_VERSION};
use crate::domain::{Format, JobKind, RenderFormat, RenderState};
use anyhow::Context;
use serde::Serialize;

/// A render and its outputs, with its job's state.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct RenderRow {
    /// Row id.
    pub id: i64,
    /// Its job.
    pub job_id: i64,
    /// Message.
    pub message_id: i64,
    /// Character.
    pub character_id: i64,
    /// Character version it is of.
    pub character_version: i64,
    /// pc, mobile or thumb.
    #[sqlx(try_from = "String")]
    pub format: RenderFormat,
    /// queued, rendering, done, failed.
    #[sqlx(try_from = "String")]
    pub state: RenderState,
    /// 0..1.
    pub progress: f64,
    /// Tries so far.
    pub attempts: i64,
    /// Why it failed.
    pub error: Option<String>,
    /// MP4.
    pub mp4_key: Option<String>,
    /// GIF.
    pub gif_key: Option<String>,
    /// Poster PNG.
    pub poster_key: Option<String>,
}

const RENDER_SELECT: &str =
    "SELECT r.id, r.job_id, r.message_id, r.character_id, r.character_version, r.format,
       CASE j.state WHEN 'running' THEN 'rendering' ELSE j.state END AS state,
       j.progress, j.attempts, j.error, r.mp4_key, r.gif_key, r.poster_key
  FROM renders r JOIN jobs j ON j.id = r.job_id";

/// A greeting.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct GreetingRow {
    /// Public id (random).
    pub id: String,
    /// Share token (random, 128 bits).
    pub token: String,
    /// Message.
    pub message_id: i64,
    /// Character.
    pub character_id: i64,
    /// pc or mobile.
    #[sqlx(try_from = "String")]
    pub format: Format,
    /// Its render.
    pub render_id: i64,
    /// From.
    pub sender_name: Option<String>,
    /// To.
    pub recipient_name: Option<String>,
}

const GREETING_COLS: &str =
    "id, token, message_id, character_id, format, render_id, sender_name, recipient_name";

impl Store {
    /// The content key of a render: identical requests share one render.
    pub fn content_key(c: &CharacterRow, m: &MessageRow, format: RenderFormat) -> String {
        let tracks = sha256_hex(m.tracks.as_bytes());
        sha256_hex(
            format!(
                "facegreet-render/{RENDERER_VERSION}/{}/{}/{tracks}/{}/{format}",
                c.slug, c.version, m.voice_key
            )
            .as_bytes(),
        )
    }

    /// The render for (character, message, format): the existing one, or a new queued one.
    pub async fn ensure_render(
        &self,
        c: &CharacterRow,
        m: &MessageRow,
        format: RenderFormat,
        priority: i64,
    ) -> anyhow::Result<RenderRow> {
        let key = Self::content_key(c, m, format);
        // The job and its render row in one transaction: a worker that claims the job at
        // once finds the row (it did not always: "job N has no render").
        let mut tx = self.write_tx().await?;
        let (job, _) = super::jobs::enqueue_in(&mut tx, JobKind::Render, &key, priority).await?;
        sqlx::query(
            "INSERT OR IGNORE INTO renders (job_id, message_id, message_version, character_id, character_version, format, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(job)
        .bind(m.id)
        .bind(m.version)
        .bind(c.id)
        .bind(c.version)
        .bind(format.as_str())
        .bind(now())
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        self.render_of_job(job)
            .await?
            .context("render row vanished")
    }

    /// A render by id.
    pub async fn render(&self, id: i64) -> anyhow::Result<Option<RenderRow>> {
        Ok(sqlx::query_as(&format!("{RENDER_SELECT} WHERE r.id = ?"))
            .bind(id)
            .fetch_optional(&self.pool)
            .await?)
    }

    /// The render a job makes.
    pub async fn render_of_job(&self, job: i64) -> anyhow::Result<Option<RenderRow>> {
        Ok(
            sqlx::query_as(&format!("{RENDER_SELECT} WHERE r.job_id = ?"))
                .bind(job)
                .fetch_optional(&self.pool)
                .await?,
        )
    }

    /// Record a render's outputs and finish its job, in one transaction, if `owner` still
    /// holds the lease. False: someone else has it now, nothing was written.
    pub async fn finish_render(
        &self,
        job: i64,
        owner: &str,
        mp4: Option<&str>,
        gif: Option<&str>,
        poster: Option<&str>,
    ) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        if !super::jobs::complete_job(&mut tx, job, owner).await? {
            tx.rollback().await?;
            return Ok(false);
        }
        sqlx::query("UPDATE renders SET mp4_key = ?, gif_key = ?, poster_key = ? WHERE job_id = ?")
            .bind(mp4)
            .bind(gif)
            .bind(poster)
            .bind(job)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Create a greeting (and its render if new).
    pub async fn create_greeting(
        &self,
        c: &CharacterRow,
        m: &MessageRow,
        format: Format,
        sender: Option<&str>,
        recipient: Option<&str>,
    ) -> anyhow::Result<(GreetingRow, RenderRow)> {
        let r = self.ensure_render(c, m, format.into(), 10).await?;
        let id = random_hex(8);
        let token = random_hex(16);
        sqlx::query(
            "INSERT INTO greetings (id, token, message_id, character_id, format, render_id, sender_name, recipient_name, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(&id)
        .bind(&token)
        .bind(m.id)
        .bind(c.id)
        .bind(format.as_str())
        .bind(r.id)
        .bind(sender)
        .bind(recipient)
        .bind(now())
        .execute(&self.pool)
        .await?;
        let g = self.greeting(&id).await?.context("greeting vanished")?;
        Ok((g, r))
    }

    /// A greeting by id.
    pub async fn greeting(&self, id: &str) -> anyhow::Result<Option<GreetingRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {GREETING_COLS} FROM greetings WHERE id = ?"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// A greeting by share token.
    pub async fn greeting_by_token(&self, token: &str) -> anyhow::Result<Option<GreetingRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {GREETING_COLS} FROM greetings WHERE token = ?"
        ))
        .bind(token)
        .fetch_optional(&self.pool)
        .await?)
    }
}
