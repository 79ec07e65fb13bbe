//! The queue of background work: one `jobs` row per piece of work, shared by content key.
//! A worker claims a row by taking its lease (owner + expiry) and renews it with a heartbeat
//! while it runs; a row whose lease has expired (its worker died) can be claimed again, and a
//! live worker's row never is. Every write after the claim is conditional on still holding
//! the lease, so a worker that lost its lease cannot overwrite a newer owner's result.

use super::{now, now_ms, Store};
use crate::domain::{JobKind, JobState};
use serde::Serialize;
use std::time::Duration;

/// A job.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct JobRow {
    /// Row id.
    pub id: i64,
    /// What kind of work.
    #[sqlx(try_from = "String")]
    pub kind: JobKind,
    /// Identical work shares a row.
    pub content_key: String,
    /// Where it is.
    #[sqlx(try_from = "String")]
    pub state: JobState,
    /// 0..1.
    pub progress: f64,
    /// Claims so far (a crash counts; a shutdown that hands it back does not).
    pub attempts: i64,
    /// Why it failed.
    pub error: Option<String>,
    /// Who holds the lease.
    pub lease_owner: Option<String>,
}

const COLS: &str = "id, kind, content_key, state, progress, attempts, error, lease_owner";

/// How a claim is made.
#[derive(Debug, Clone)]
pub struct ClaimPolicy {
    /// Kinds this worker runs.
    pub kinds: Vec<JobKind>,
    /// Lease length; the heartbeat renews it well before.
    pub lease: Duration,
    /// A job whose worker died this many times is failed instead of claimed again.
    pub max_attempts: i64,
}

/// Mark a running job done inside `tx`, only while `owner` holds its lease; false when it
/// does not (the caller rolls back and records nothing).
pub(super) async fn complete_job(
    tx: &mut sqlx::Transaction<'_, sqlx::Sqlite>,
    job: i64,
    owner: &str,
) -> anyhow::Result<bool> {
    Ok(sqlx::query(
        "UPDATE jobs SET state = 'done', progress = 1, error = NULL, lease_owner = NULL, lease_expires_at = NULL, updated_at = ?
         WHERE id = ? AND lease_owner = ? AND state = 'running'",
    )
    .bind(now())
    .bind(job)
    .bind(owner)
    .execute(&mut **tx)
    .await?
    .rows_affected()
        == 1)
}

/// [`Store::enqueue`] on a connection (inside the caller's transaction, so that a job and the
/// row saying what it is for appear together: a worker never claims a job it cannot place).
pub(super) async fn enqueue_in(
    conn: &mut sqlx::SqliteConnection,
    kind: JobKind,
    content_key: &str,
    priority: i64,
) -> anyhow::Result<(i64, bool)> {
    let t = now();
    let created = sqlx::query(
        "INSERT OR IGNORE INTO jobs (kind, content_key, state, priority, created_at, updated_at)
         VALUES (?, ?, 'queued', ?, ?, ?)",
    )
    .bind(kind.as_str())
    .bind(content_key)
    .bind(priority)
    .bind(t)
    .bind(t)
    .execute(&mut *conn)
    .await?
    .rows_affected()
        == 1;
    let id = sqlx::query_scalar("SELECT id FROM jobs WHERE content_key = ?")
        .bind(content_key)
        .fetch_one(&mut *conn)
        .await?;
    Ok((id, created))
}

impl Store {
    /// The job for `content_key`, queued if new. Returns its id and whether it was created.
    pub async fn enqueue(
        &self,
        kind: JobKind,
        content_key: &str,
        priority: i64,
    ) -> anyhow::Result<(i64, bool)> {
        let mut conn = self.pool.acquire().await?;
        enqueue_in(&mut conn, kind, content_key, priority).await
    }

    /// One job.
    pub async fn job(&self, id: i64) -> anyhow::Result<Option<JobRow>> {
        Ok(
            sqlx::query_as(&format!("SELECT {COLS} FROM jobs WHERE id = ?"))
                .bind(id)
                .fetch_optional(&self.pool)
                .await?,
        )
    }

    /// Take the next job (highest priority, oldest first): a queued one, or one whose lease
    /// expired. Jobs whose workers died `max_attempts` times are failed first.
    pub async fn claim(&self, owner: &str, p: &ClaimPolicy) -> anyhow::Result<Option<JobRow>> {
        let t = now_ms();
        let kinds = p
            .kinds
            .iter()
            .map(|k| format!("'{}'", k.as_str()))
            .collect::<Vec<_>>()
            .join(", ");
        sqlx::query(&format!(
            "UPDATE jobs SET state = 'failed', lease_owner = NULL, lease_expires_at = NULL, updated_at = ?1,
                    error = 'gave up after ' || attempts || ' tries: the worker stopped each time'
             WHERE kind IN ({kinds}) AND attempts >= ?3
               AND (state = 'queued' OR (state = 'running' AND lease_expires_at < ?2))"
        ))
        .bind(t / 1000)
        .bind(t)
        .bind(p.max_attempts)
        .execute(&self.pool)
        .await?;
        Ok(sqlx::query_as(&format!(
            "UPDATE jobs SET state = 'running', attempts = attempts + 1, progress = 0, error = NULL,
                    lease_owner = ?1, lease_expires_at = ?2, updated_at = ?3
             WHERE id = (SELECT id FROM jobs WHERE kind IN ({kinds})
                           AND (state = 'queued' OR (state = 'running' AND lease_expires_at < ?4))
                         ORDER BY priority DESC, id LIMIT 1)
             RETURNING {COLS}"
        ))
        .bind(owner)
        .bind(t + p.lease.as_millis() as i64)
        .bind(t / 1000)
        .bind(t)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Renew the lease and record progress. False: the lease is no longer ours (expired
    /// and taken, or the job was changed) and the work should stop.
    pub async fn heartbeat(
        &self,
        id: i64,
        owner: &str,
        progress: f64,
        lease: Duration,
    ) -> anyhow::Result<bool> {
        let t = now_ms();
        Ok(sqlx::query(
            "UPDATE jobs SET progress = ?, lease_expires_at = ?, updated_at = ?
             WHERE id = ? AND lease_owner = ? AND state = 'running'",
        )
        .bind(progress.clamp(0.0, 1.0))
        .bind(t + lease.as_millis() as i64)
        .bind(t / 1000)
        .bind(id)
        .bind(owner)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Give up on a job, with the reason (if we still hold it).
    pub async fn fail_job(&self, id: i64, owner: &str, error: &str) -> anyhow::Result<bool> {
        Ok(sqlx::query(
            "UPDATE jobs SET state = 'failed', error = ?, lease_owner = NULL, lease_expires_at = NULL, updated_at = ?
             WHERE id = ? AND lease_owner = ? AND state = 'running'",
        )
        .bind(error)
        .bind(now())
        .bind(id)
        .bind(owner)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Hand a job back (shutdown): queued again, this attempt not counted.
    pub async fn release(&self, id: i64, owner: &str) -> anyhow::Result<bool> {
        Ok(sqlx::query(
            "UPDATE jobs SET state = 'queued', progress = 0, attempts = MAX(attempts - 1, 0),
                    lease_owner = NULL, lease_expires_at = NULL, updated_at = ?
             WHERE id = ? AND lease_owner = ? AND state = 'running'",
        )
        .bind(now())
        .bind(id)
        .bind(owner)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Leases held by processes of this host that no longer exist (a crash): their jobs are
    /// queued again at once instead of waiting for the lease to expire. `alive(pid)` says
    /// whether a process runs; owners are `host:pid:nonce`.
    pub async fn release_dead_owners(
        &self,
        host: &str,
        alive: impl Fn(u32) -> bool,
    ) -> anyhow::Result<u64> {
        let owners: Vec<String> = sqlx::query_scalar(
            "SELECT DISTINCT lease_owner FROM jobs WHERE state = 'running' AND lease_owner IS NOT NULL
             UNION SELECT DISTINCT lease_owner FROM deliveries WHERE state = 'sending' AND lease_owner IS NOT NULL",
        )
        .fetch_all(&self.pool)
        .await?;
        let mut n = 0;
        for o in owners {
            let mut parts = o.rsplitn(3, ':');
            let (_nonce, pid, h) = (parts.next(), parts.next(), parts.next());
            let dead =
                h == Some(host) && pid.and_then(|p| p.parse().ok()).is_some_and(|p| !alive(p));
            if !dead {
                continue;
            }
            // The lease ends now; the job stays `running` until it is claimed again, so the
            // claim fails it once its workers have died `max_attempts` times (requeued here,
            // one render that killed its worker was claimed 26 times).
            n += sqlx::query(
                "UPDATE jobs SET lease_expires_at = 0, updated_at = ?
                 WHERE state = 'running' AND lease_owner = ?",
            )
            .bind(now())
            .bind(&o)
            .execute(&self.pool)
            .await?
            .rows_affected();
            sqlx::query(
                "UPDATE deliveries SET lease_expires_at = 0, updated_at = ?
                 WHERE state = 'sending' AND lease_owner = ?",
            )
            .bind(now())
            .bind(&o)
            .execute(&self.pool)
            .await?;
        }
        Ok(n)
    }

    /// A failed job goes back to the queue with its tries reset. False if it is not failed.
    pub async fn retry_job(&self, id: i64) -> anyhow::Result<bool> {
        Ok(sqlx::query(
            "UPDATE jobs SET state = 'queued', error = NULL, progress = 0, attempts = 0, updated_at = ?
             WHERE id = ? AND state = 'failed'",
        )
        .bind(now())
        .bind(id)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Jobs waiting or running.
    pub async fn pending_jobs(&self) -> anyhow::Result<i64> {
        Ok(
            sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state IN ('queued', 'running')")
                .fetch_one(&self.pool)
                .await?,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A job whose worker is killed every time (SIGKILL: the lease is released as a dead
    /// owner's) is claimed `max_attempts` times, then failed with the reason, never looped.
    #[tokio::test]
    async fn a_job_that_keeps_killing_its_worker_ends_failed_after_its_attempts() {
        let d = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}", d.path().join("t.db").display());
        let store = Store::open(&url, d.path()).await.unwrap();
        let (id, _) = store.enqueue(JobKind::Render, "k1", 0).await.unwrap();
        let p = ClaimPolicy {
            kinds: vec![JobKind::Render],
            lease: Duration::from_secs(30),
            max_attempts: 5,
        };
        let mut claims = 0;
        for _ in 0..20 {
            match store.claim("h:4194999:x", &p).await.unwrap() {
                Some(j) => {
                    assert_eq!(j.id, id);
                    claims += 1;
                }
                None => break,
            }
            // The worker's process is gone: its lease is released at the next start.
            store.release_dead_owners("h", |_| false).await.unwrap();
        }
        assert_eq!(claims, 5);
        let j = store.job(id).await.unwrap().unwrap();
        assert_eq!(j.state, crate::domain::JobState::Failed);
        assert!(
            j.error
                .as_deref()
                .unwrap_or("")
                .contains("gave up after 5 tries"),
            "{:?}",
            j.error
        );
    }
}
