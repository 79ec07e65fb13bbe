//! Analyses of performers' clips: a row per upload, done by an `analyse` job.

use super::{now, random_hex, Store};
use crate::domain::{JobKind, JobState};
use serde::Serialize;

/// An analysis and where its job is.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct AnalysisRow {
    /// Public id.
    pub id: String,
    /// The job doing it.
    pub job_id: i64,
    /// The uploaded clip (media key).
    pub source_key: String,
    /// What is said (may be empty).
    pub text: String,
    /// Its language (may be empty).
    pub lang: String,
    /// Whether markers are tracked too.
    pub markers: bool,
    /// Unix seconds.
    pub created_at: i64,
    /// The result (JSON), once done.
    pub result: Option<String>,
    /// The job's state.
    #[sqlx(try_from = "String")]
    pub state: JobState,
    /// 0..1.
    pub progress: f64,
    /// Why it failed.
    pub error: Option<String>,
    /// Claims so far.
    pub attempts: i64,
}

impl Store {
    /// Queue the analysis of an uploaded clip.
    pub async fn create_analysis(
        &self,
        source_key: &str,
        text: &str,
        lang: &str,
        markers: bool,
    ) -> anyhow::Result<String> {
        let id = random_hex(8);
        let mut tx = self.write_tx().await?;
        let t = now();
        let job: i64 = sqlx::query_scalar(
            "INSERT INTO jobs (kind, content_key, state, priority, created_at, updated_at)
             VALUES (?, ?, 'queued', 5, ?, ?) RETURNING id",
        )
        .bind(JobKind::Analyse.as_str())
        .bind(format!("analyse:{id}"))
        .bind(t)
        .bind(t)
        .fetch_one(&mut *tx)
        .await?;
        sqlx::query(
            "INSERT INTO analyses (id, job_id, source_key, text, lang, markers, created_at) VALUES (?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(&id)
        .bind(job)
        .bind(source_key)
        .bind(text)
        .bind(lang)
        .bind(markers)
        .bind(t)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(id)
    }

    /// One analysis with its job's state.
    pub async fn analysis(&self, id: &str) -> anyhow::Result<Option<AnalysisRow>> {
        Ok(sqlx::query_as(
            "SELECT a.id, a.job_id, a.source_key, a.text, a.lang, a.markers, a.created_at, a.result,
                    j.state, j.progress, j.error, j.attempts
             FROM analyses a JOIN jobs j ON j.id = a.job_id WHERE a.id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// The analysis a job does.
    pub async fn analysis_of_job(&self, job: i64) -> anyhow::Result<Option<AnalysisRow>> {
        let id: Option<String> = sqlx::query_scalar("SELECT id FROM analyses WHERE job_id = ?")
            .bind(job)
            .fetch_optional(&self.pool)
            .await?;
        match id {
            Some(id) => self.analysis(&id).await,
            None => Ok(None),
        }
    }

    /// Set an analysis's result directly (tests of what refers to media).
    #[doc(hidden)]
    pub async fn test_set_analysis_result(&self, id: &str, result: &str) -> anyhow::Result<()> {
        sqlx::query("UPDATE analyses SET result = ? WHERE id = ?")
            .bind(result)
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Record the result and finish the job, only while `owner` holds its lease.
    pub async fn finish_analysis(
        &self,
        job: i64,
        owner: &str,
        result: &serde_json::Value,
    ) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        if !super::jobs::complete_job(&mut tx, job, owner).await? {
            tx.rollback().await?;
            return Ok(false);
        }
        sqlx::query("UPDATE analyses SET result = ? WHERE job_id = ?")
            .bind(result.to_string())
            .bind(job)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(true)
    }
}
