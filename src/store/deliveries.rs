//! The outbox: deliveries (one mail to one recipient) under a lease like jobs, the record of
//! each send request (idempotency), persistent per-day counters, and settings.

use super::{now, now_ms, random_hex, Store};
use serde::Serialize;
use std::time::Duration;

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

/// A send request, checked and queued all or nothing.
#[derive(Debug, Clone)]
pub struct SendBatch<'a> {
    /// The greeting.
    pub greeting_id: &'a str,
    /// The client's key (scoped to the greeting here).
    pub key: &'a str,
    /// SHA-256 of what was asked.
    pub request_hash: &'a str,
    /// The client's address (limits).
    pub ip: &'a str,
    /// (address, limit key) per recipient, deduplicated.
    pub recipients: Vec<(String, String)>,
    /// Sender's name.
    pub from_name: &'a str,
    /// Note.
    pub note: &'a str,
    /// Mails per client address per day.
    pub per_ip_day: u32,
    /// Mails per recipient per day.
    pub per_recipient_day: u32,
}

/// What became of a send request.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SendOutcome {
    /// Queued (now or by an earlier request with the same key): the delivery ids.
    Accepted(Vec<String>),
    /// Refused by a limit (now or before, with the same key): nothing was queued.
    Refused {
        /// HTTP status.
        status: u16,
        /// Why.
        message: String,
    },
    /// The key was used for a different request that was accepted.
    KeyReused,
}

impl Store {
    /// A random secret kept in the database (created on first use).
    pub async fn secret(&self, name: &str) -> anyhow::Result<String> {
        sqlx::query("INSERT OR IGNORE INTO settings (key, value) VALUES (?, ?)")
            .bind(name)
            .bind(random_hex(32))
            .execute(&self.pool)
            .await?;
        Ok(
            sqlx::query_scalar("SELECT value FROM settings WHERE key = ?")
                .bind(name)
                .fetch_one(&self.pool)
                .await?,
        )
    }

    /// Check every limit, then queue every delivery, in one transaction: either all the
    /// recipients are mailed or none is. A repeated key answers what it answered before.
    pub async fn queue_send(&self, b: &SendBatch<'_>) -> anyhow::Result<SendOutcome> {
        let key = format!("{}:{}", b.greeting_id, b.key);
        let day = now() / 86_400;
        let mut tx = self.write_tx().await?;
        // A write first: it takes the write lock, so two identical requests serialise here.
        sqlx::query("UPDATE send_requests SET created_at = created_at WHERE idempotency_key = ?")
            .bind(&key)
            .execute(&mut *tx)
            .await?;
        let before: Option<(String, String, i64, String)> = sqlx::query_as(
            "SELECT request_hash, outcome, status, body FROM send_requests WHERE idempotency_key = ?",
        )
        .bind(&key)
        .fetch_optional(&mut *tx)
        .await?;
        if let Some((hash, outcome, status, body)) = before {
            match (outcome.as_str(), hash == b.request_hash) {
                ("accepted", true) => {
                    tx.rollback().await?;
                    return Ok(SendOutcome::Accepted(
                        serde_json::from_str(&body).unwrap_or_default(),
                    ));
                }
                ("accepted", false) => {
                    tx.rollback().await?;
                    return Ok(SendOutcome::KeyReused);
                }
                (_, true) => {
                    tx.rollback().await?;
                    return Ok(SendOutcome::Refused {
                        status: status as u16,
                        message: body,
                    });
                }
                // Refused before and now asked differently (the form was corrected): nothing
                // was sent under this key, so it is a new request.
                _ => {
                    sqlx::query("DELETE FROM send_requests WHERE idempotency_key = ?")
                        .bind(&key)
                        .execute(&mut *tx)
                        .await?;
                }
            }
        }
        let count = |scope: &'static str, subject: String| {
            sqlx::query_scalar::<_, i64>(
                "SELECT COALESCE((SELECT count FROM send_counts WHERE scope = ? AND subject = ? AND day = ?), 0)",
            )
            .bind(scope)
            .bind(subject)
            .bind(day)
        };
        let n = b.recipients.len() as i64;
        let mut refusal = None;
        let ip_used = count("ip", b.ip.to_string()).fetch_one(&mut *tx).await?;
        if ip_used + n > b.per_ip_day as i64 {
            let left = (b.per_ip_day as i64 - ip_used).max(0);
            refusal = Some(format!(
                "Your address may send {} greetings a day and has {left} left today; nothing was sent.",
                b.per_ip_day
            ));
        }
        if refusal.is_none() {
            for (addr, k) in &b.recipients {
                let used = count("rcpt", k.clone()).fetch_one(&mut *tx).await?;
                if used + 1 > b.per_recipient_day as i64 {
                    refusal = Some(format!(
                        "{addr} has already received {} greetings today; nothing was sent. Try again tomorrow.",
                        b.per_recipient_day
                    ));
                    break;
                }
            }
        }
        if let Some(message) = refusal {
            record_request(&mut tx, &key, b, "refused", 429, &message).await?;
            tx.commit().await?;
            return Ok(SendOutcome::Refused {
                status: 429,
                message,
            });
        }
        let bump = "INSERT INTO send_counts (scope, subject, day, count) VALUES (?, ?, ?, ?)
                    ON CONFLICT (scope, subject, day) DO UPDATE SET count = count + excluded.count";
        sqlx::query(bump)
            .bind("ip")
            .bind(b.ip)
            .bind(day)
            .bind(n)
            .execute(&mut *tx)
            .await?;
        let mut ids = Vec::new();
        let t = now();
        for (addr, k) in &b.recipients {
            sqlx::query(bump)
                .bind("rcpt")
                .bind(k)
                .bind(day)
                .bind(1)
                .execute(&mut *tx)
                .await?;
            let id = random_hex(8);
            sqlx::query(
                "INSERT INTO deliveries (id, greeting_id, recipient, state, from_name, note, idempotency_key, next_attempt_at, created_at, updated_at)
                 VALUES (?, ?, ?, 'queued', ?, ?, ?, 0, ?, ?)",
            )
            .bind(&id)
            .bind(b.greeting_id)
            .bind(addr)
            .bind(b.from_name)
            .bind(b.note)
            .bind(format!("{key}:{k}"))
            .bind(t)
            .bind(t)
            .execute(&mut *tx)
            .await?;
            ids.push(id);
        }
        record_request(
            &mut tx,
            &key,
            b,
            "accepted",
            202,
            &serde_json::to_string(&ids)?,
        )
        .await?;
        tx.commit().await?;
        Ok(SendOutcome::Accepted(ids))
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

    /// Take the next due delivery under a lease: a queued one whose time has come, or one
    /// left `sending` by a worker whose lease expired. One left `sending` after
    /// `max_attempts` tries is failed instead: its worker died each time (one mail was sent 9
    /// times against a limit of 8).
    pub async fn claim_delivery(
        &self,
        owner: &str,
        lease: Duration,
        max_attempts: i64,
    ) -> anyhow::Result<Option<DeliveryRow>> {
        let t = now_ms();
        sqlx::query(
            "UPDATE deliveries SET state = 'failed', lease_owner = NULL, lease_expires_at = NULL, updated_at = ?1,
                    error = 'gave up after ' || attempts || ' tries: the sender stopped each time'
             WHERE state = 'sending' AND lease_expires_at < ?2 AND attempts >= ?3",
        )
        .bind(t / 1000)
        .bind(t)
        .bind(max_attempts)
        .execute(&self.pool)
        .await?;
        Ok(sqlx::query_as(&format!(
            "UPDATE deliveries SET state = 'sending', attempts = attempts + 1, lease_owner = ?1,
                    lease_expires_at = ?2, updated_at = ?3
             WHERE id = (SELECT id FROM deliveries
                         WHERE (state = 'queued' AND next_attempt_at <= ?3)
                            OR (state = 'sending' AND lease_expires_at < ?4)
                         ORDER BY next_attempt_at, created_at LIMIT 1)
             RETURNING {COLS}"
        ))
        .bind(owner)
        .bind(t + lease.as_millis() as i64)
        .bind(t / 1000)
        .bind(t)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Sent.
    pub async fn delivered(&self, id: &str, owner: &str, message_id: &str) -> anyhow::Result<()> {
        sqlx::query(
            "UPDATE deliveries SET state = 'sent', sent_at = ?, message_id = ?, error = NULL,
                    lease_owner = NULL, lease_expires_at = NULL, updated_at = ?
             WHERE id = ? AND lease_owner = ?",
        )
        .bind(now())
        .bind(message_id)
        .bind(now())
        .bind(id)
        .bind(owner)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Try again at `at` (transient failure), keeping the reason.
    pub async fn retry_delivery(
        &self,
        id: &str,
        owner: &str,
        error: &str,
        at: i64,
    ) -> anyhow::Result<()> {
        sqlx::query(
            "UPDATE deliveries SET state = 'queued', error = ?, next_attempt_at = ?, lease_owner = NULL,
                    lease_expires_at = NULL, updated_at = ?
             WHERE id = ? AND lease_owner = ?",
        )
        .bind(error)
        .bind(at)
        .bind(now())
        .bind(id)
        .bind(owner)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Wait for the render (not an attempt).
    pub async fn postpone_delivery(&self, id: &str, owner: &str, at: i64) -> anyhow::Result<()> {
        sqlx::query(
            "UPDATE deliveries SET state = 'queued', attempts = attempts - 1, next_attempt_at = ?,
                    lease_owner = NULL, lease_expires_at = NULL, updated_at = ?
             WHERE id = ? AND lease_owner = ?",
        )
        .bind(at)
        .bind(now())
        .bind(id)
        .bind(owner)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Give up, with the reason.
    pub async fn fail_delivery(&self, id: &str, owner: &str, error: &str) -> anyhow::Result<()> {
        sqlx::query(
            "UPDATE deliveries SET state = 'failed', error = ?, lease_owner = NULL, lease_expires_at = NULL, updated_at = ?
             WHERE id = ? AND lease_owner = ?",
        )
        .bind(error)
        .bind(now())
        .bind(id)
        .bind(owner)
        .execute(&self.pool)
        .await?;
        Ok(())
    }
}

/// What a send request came to, kept under its key so that a repeat answers the same.
async fn record_request(
    conn: &mut sqlx::SqliteConnection,
    key: &str,
    b: &SendBatch<'_>,
    outcome: &str,
    status: u16,
    body: &str,
) -> anyhow::Result<()> {
    sqlx::query(
        "INSERT INTO send_requests (idempotency_key, greeting_id, request_hash, outcome, status, body, created_at)
         VALUES (?, ?, ?, ?, ?, ?, ?)",
    )
    .bind(key)
    .bind(b.greeting_id)
    .bind(b.request_hash)
    .bind(outcome)
    .bind(status as i64)
    .bind(body)
    .bind(now())
    .execute(&mut *conn)
    .await?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mail whose sender dies in every try (SIGKILL between the mail server's 250 and our
    /// record, again and again) is sent at most `max_attempts` times, then failed with the
    /// reason (one was sent 9 times against a limit of 8).
    #[tokio::test]
    async fn a_mail_whose_sender_keeps_dying_ends_failed_after_its_attempts() {
        let d = tempfile::tempdir().unwrap();
        let url = format!("sqlite://{}", d.path().join("t.db").display());
        let store = Store::open(&url, d.path()).await.unwrap();
        {
            // A delivery without its greeting: this test is about the queue alone.
            let mut c = store.pool.acquire().await.unwrap();
            sqlx::query("PRAGMA foreign_keys = OFF")
                .execute(&mut *c)
                .await
                .unwrap();
            sqlx::query(
                "INSERT INTO deliveries (id, greeting_id, recipient, created_at, updated_at)
                 VALUES ('d1', 'g1', 'a@b.test', 0, 0)",
            )
            .execute(&mut *c)
            .await
            .unwrap();
        }
        let mut claims = 0;
        for _ in 0..20 {
            match store
                .claim_delivery("h:4194999:x", Duration::from_secs(30), 8)
                .await
                .unwrap()
            {
                Some(r) => {
                    claims += 1;
                    assert_eq!(r.attempts, claims, "the claim counts the try");
                }
                None => break,
            }
            store.release_dead_owners("h", |_| false).await.unwrap();
        }
        assert_eq!(claims, 8);
        let r = store.delivery("d1").await.unwrap().unwrap();
        assert_eq!(r.state, "failed");
        assert!(
            r.error
                .as_deref()
                .unwrap_or("")
                .contains("gave up after 8 tries"),
            "{:?}",
            r.error
        );
    }
}
