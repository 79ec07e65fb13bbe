//! The outbox (issue 5): deliveries, persistent per-day counters, settings.

use super::{now, Store};
use serde::Serialize;

/// One email to one recipient.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct DeliveryRow {
    /// Public id.
    pub id: String,
    /// The greeting sent.
    pub greeting_id: String,
    /// Address.
    pub recipient: String,
    /// queued, sending, sent, failed.
    pub state: String,
    /// Tries so far.
    pub attempts: i64,
    /// Last error.
    pub error: Option<String>,
    /// Sender's name.
    pub from_name: String,
    /// Personal note (plain text).
    pub note: String,
    /// Not before (unix s).
    pub next_attempt_at: i64,
    /// Message-ID header once sent.
    pub message_id: Option<String>,
}

const COLS: &str = "id, greeting_id, recipient, state, attempts, error, from_name, note, next_attempt_at, message_id";

impl Store {
    /// A random secret kept in the database (created on first use).
    pub async fn secret(&self, name: &str) -> anyhow::Result<String> {
        let fresh = super::random_hex(32);
        sqlx::query("INSERT OR IGNORE INTO settings (key, value) VALUES (?, ?)")
            .bind(name)
            .bind(&fresh)
            .execute(&self.pool)
            .await?;
        Ok(
            sqlx::query_scalar("SELECT value FROM settings WHERE key = ?")
                .bind(name)
                .fetch_one(&self.pool)
                .await?,
        )
    }

    /// Count one use of (scope, subject) today; false when that goes over `limit`.
    pub async fn count_today(
        &self,
        scope: &str,
        subject: &str,
        limit: u32,
    ) -> anyhow::Result<bool> {
        let day = now() / 86_400;
        let n: i64 = sqlx::query_scalar(
            "INSERT INTO send_counts (scope, subject, day, count) VALUES (?, ?, ?, 1)
             ON CONFLICT (scope, subject, day) DO UPDATE SET count = count + 1
             RETURNING count",
        )
        .bind(scope)
        .bind(subject)
        .bind(day)
        .fetch_one(&self.pool)
        .await?;
        Ok(n <= limit as i64)
    }

    /// The delivery for (idempotency key, recipient), created if new. Returns it and whether it
    /// was created now.
    pub async fn ensure_delivery(
        &self,
        greeting_id: &str,
        recipient: &str,
        from_name: &str,
        note: &str,
        key: &str,
    ) -> anyhow::Result<(DeliveryRow, bool)> {
        let idem = format!("{greeting_id}:{key}:{}", recipient.to_lowercase());
        let t = now();
        let created = sqlx::query(
            "INSERT OR IGNORE INTO deliveries (id, greeting_id, recipient, state, from_name, note, idempotency_key, next_attempt_at, created_at, updated_at)
             VALUES (?, ?, ?, 'queued', ?, ?, ?, 0, ?, ?)",
        )
        .bind(super::random_hex(8))
        .bind(greeting_id)
        .bind(recipient)
        .bind(from_name)
        .bind(note)
        .bind(&idem)
        .bind(t)
        .bind(t)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1;
        let row = sqlx::query_as(&format!(
            "SELECT {COLS} FROM deliveries WHERE idempotency_key = ?"
        ))
        .bind(&idem)
        .fetch_one(&self.pool)
        .await?;
        Ok((row, created))
    }

    /// One delivery.
    pub async fn delivery(&self, id: &str) -> anyhow::Result<Option<DeliveryRow>> {
        Ok(
            sqlx::query_as(&format!("SELECT {COLS} FROM deliveries WHERE id = ?"))
                .bind(id)
                .fetch_optional(&self.pool)
                .await?,
        )
    }

    /// A greeting's deliveries, newest first.
    pub async fn deliveries_of(&self, greeting_id: &str) -> anyhow::Result<Vec<DeliveryRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {COLS} FROM deliveries WHERE greeting_id = ? ORDER BY created_at DESC, id"
        ))
        .bind(greeting_id)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Deliveries whose time has come.
    pub async fn due_deliveries(&self, limit: i64) -> anyhow::Result<Vec<DeliveryRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {COLS} FROM deliveries WHERE state = 'queued' AND next_attempt_at <= ? ORDER BY next_attempt_at, created_at LIMIT ?"
        ))
        .bind(now())
        .bind(limit)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Take a queued delivery for sending (false if someone else did).
    pub async fn start_sending(&self, id: &str) -> anyhow::Result<bool> {
        Ok(sqlx::query("UPDATE deliveries SET state = 'sending', attempts = attempts + 1, updated_at = ? WHERE id = ? AND state = 'queued'")
            .bind(now())
            .bind(id)
            .execute(&self.pool)
            .await?
            .rows_affected()
            == 1)
    }

    /// Sent.
    pub async fn delivered(&self, id: &str, message_id: &str) -> anyhow::Result<()> {
        sqlx::query("UPDATE deliveries SET state = 'sent', sent_at = ?, message_id = ?, error = NULL, updated_at = ? WHERE id = ?")
            .bind(now())
            .bind(message_id)
            .bind(now())
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Try again at `at` (transient failure), keeping the reason.
    pub async fn retry_delivery(&self, id: &str, error: &str, at: i64) -> anyhow::Result<()> {
        sqlx::query("UPDATE deliveries SET state = 'queued', error = ?, next_attempt_at = ?, updated_at = ? WHERE id = ?")
            .bind(error)
            .bind(at)
            .bind(now())
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Wait for the render (not an attempt).
    pub async fn postpone_delivery(&self, id: &str, at: i64) -> anyhow::Result<()> {
        sqlx::query("UPDATE deliveries SET state = 'queued', attempts = attempts - 1, next_attempt_at = ?, updated_at = ? WHERE id = ?")
            .bind(at)
            .bind(now())
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Give up, with the reason.
    pub async fn fail_delivery(&self, id: &str, error: &str) -> anyhow::Result<()> {
        sqlx::query(
            "UPDATE deliveries SET state = 'failed', error = ?, updated_at = ? WHERE id = ?",
        )
        .bind(error)
        .bind(now())
        .bind(id)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// After a crash: deliveries left `sending` are queued again.
    pub async fn requeue_sending(&self) -> anyhow::Result<u64> {
        Ok(sqlx::query(
            "UPDATE deliveries SET state = 'queued', updated_at = ? WHERE state = 'sending'",
        )
        .bind(now())
        .execute(&self.pool)
        .await?
        .rows_affected())
    }
}
