//! Admins, their sessions and API tokens, login attempts and the audit log. Secrets arrive
//! here already hashed (argon2id for passwords in `app::admin`; SHA-256 for the 256-bit random
//! session ids and tokens), so nothing in the database can be replayed.

use super::{now, Store};
use serde::Serialize;

/// An admin as the pages and the CLI list them.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct AdminRow {
    /// Row id.
    pub id: i64,
    /// Sign-in address.
    pub email: String,
    /// Unix seconds.
    pub created_at: i64,
    /// Live sessions.
    pub sessions: i64,
    /// Tokens not revoked.
    pub tokens: i64,
}

/// Who is signed in (a session or a token resolved).
#[derive(Debug, Clone, PartialEq, Eq, sqlx::FromRow)]
pub struct AdminId {
    /// Row id.
    pub id: i64,
    /// Sign-in address (the audit log's actor).
    pub email: String,
}

/// One line of the audit log.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct AuditRow {
    /// Row id.
    pub id: i64,
    /// Who (an admin's address, `cli`, or the address tried at login).
    pub actor: String,
    /// What (`login`, `login.failed`, `character.upload`, …).
    pub action: String,
    /// On what (a character id, …).
    pub subject: String,
    /// Free text.
    pub detail: String,
    /// Client address.
    pub address: String,
    /// Unix seconds.
    pub at: i64,
}

/// A token as listed (never the secret).
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct TokenRow {
    /// Row id (what `revoke` takes).
    pub id: i64,
    /// Owner.
    pub email: String,
    /// Free text.
    pub label: String,
    /// Unix seconds.
    pub created_at: i64,
    /// Unix seconds.
    pub last_used_at: Option<i64>,
    /// Unix seconds.
    pub revoked_at: Option<i64>,
}

/// Session lifetimes (seconds).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SessionTimes {
    /// Without a request for this long, a session ends.
    pub idle: i64,
    /// A session ends this long after sign-in whatever happens.
    pub absolute: i64,
}

impl Store {
    /// Add an admin; false when the address is taken.
    pub async fn add_admin(&self, email: &str, password_hash: &str) -> anyhow::Result<bool> {
        let t = now();
        let r = sqlx::query(
            "INSERT OR IGNORE INTO admins (email, password_hash, created_at, password_changed_at)
             VALUES (?, ?, ?, ?)",
        )
        .bind(email)
        .bind(password_hash)
        .bind(t)
        .bind(t)
        .execute(&self.pool)
        .await?;
        Ok(r.rows_affected() == 1)
    }

    /// A new password; every session of the admin ends. False when there is no such admin.
    pub async fn set_admin_password(&self, email: &str, hash: &str) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        let id: Option<i64> = sqlx::query_scalar(
            "UPDATE admins SET password_hash = ?, password_changed_at = ? WHERE email = ? RETURNING id",
        )
        .bind(hash)
        .bind(now())
        .bind(email)
        .fetch_optional(&mut *tx)
        .await?;
        let Some(id) = id else {
            return Ok(false);
        };
        sqlx::query("DELETE FROM admin_sessions WHERE admin_id = ?")
            .bind(id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Remove an admin with their sessions and tokens; false when there is none.
    pub async fn remove_admin(&self, email: &str) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        let id: Option<i64> = sqlx::query_scalar("SELECT id FROM admins WHERE email = ?")
            .bind(email)
            .fetch_optional(&mut *tx)
            .await?;
        let Some(id) = id else {
            return Ok(false);
        };
        for q in [
            "DELETE FROM admin_sessions WHERE admin_id = ?",
            "DELETE FROM admin_tokens WHERE admin_id = ?",
            "DELETE FROM admins WHERE id = ?",
        ] {
            sqlx::query(q).bind(id).execute(&mut *tx).await?;
        }
        tx.commit().await?;
        Ok(true)
    }

    /// Every admin.
    pub async fn admins(&self) -> anyhow::Result<Vec<AdminRow>> {
        Ok(sqlx::query_as(
            "SELECT a.id, a.email, a.created_at,
                (SELECT COUNT(*) FROM admin_sessions s WHERE s.admin_id = a.id AND s.expires_at > ?) AS sessions,
                (SELECT COUNT(*) FROM admin_tokens t WHERE t.admin_id = a.id AND t.revoked_at IS NULL) AS tokens
             FROM admins a ORDER BY a.email",
        )
        .bind(now())
        .fetch_all(&self.pool)
        .await?)
    }

    /// How many admins there are.
    pub async fn admin_count(&self) -> anyhow::Result<i64> {
        Ok(sqlx::query_scalar("SELECT COUNT(*) FROM admins")
            .fetch_one(&self.pool)
            .await?)
    }

    /// The admin and their password hash, for sign-in.
    pub async fn admin_credentials(
        &self,
        email: &str,
    ) -> anyhow::Result<Option<(AdminId, String)>> {
        let r: Option<(i64, String, String)> =
            sqlx::query_as("SELECT id, email, password_hash FROM admins WHERE email = ?")
                .bind(email)
                .fetch_optional(&self.pool)
                .await?;
        Ok(r.map(|(id, email, h)| (AdminId { id, email }, h)))
    }

    /// Start a session (the id is already hashed).
    pub async fn create_session(
        &self,
        admin: i64,
        id_hash: &str,
        times: SessionTimes,
        address: &str,
    ) -> anyhow::Result<()> {
        let t = now();
        sqlx::query(
            "INSERT INTO admin_sessions (id_hash, admin_id, created_at, last_seen_at, expires_at, address)
             VALUES (?, ?, ?, ?, ?, ?)",
        )
        .bind(id_hash)
        .bind(admin)
        .bind(t)
        .bind(t)
        .bind(t + times.absolute)
        .bind(address)
        .execute(&self.pool)
        .await?;
        // Old sessions go when new ones are made: the table stays the size of the live ones.
        sqlx::query("DELETE FROM admin_sessions WHERE expires_at <= ? OR last_seen_at <= ?")
            .bind(t)
            .bind(t - times.idle)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// The admin of a live session, which is touched (its idle clock restarts).
    pub async fn session_admin(
        &self,
        id_hash: &str,
        times: SessionTimes,
    ) -> anyhow::Result<Option<AdminId>> {
        let t = now();
        Ok(sqlx::query_as(
            "UPDATE admin_sessions SET last_seen_at = ?1
             WHERE id_hash = ?2 AND expires_at > ?1 AND last_seen_at > ?1 - ?3
             RETURNING admin_id AS id, (SELECT email FROM admins WHERE id = admin_id) AS email",
        )
        .bind(t)
        .bind(id_hash)
        .bind(times.idle)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// End one session.
    pub async fn end_session(&self, id_hash: &str) -> anyhow::Result<()> {
        sqlx::query("DELETE FROM admin_sessions WHERE id_hash = ?")
            .bind(id_hash)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// End every session of an admin; how many there were.
    pub async fn end_sessions_of(&self, admin: i64) -> anyhow::Result<u64> {
        Ok(sqlx::query("DELETE FROM admin_sessions WHERE admin_id = ?")
            .bind(admin)
            .execute(&self.pool)
            .await?
            .rows_affected())
    }

    /// Store a new token (hashed); its id.
    pub async fn create_token(&self, admin: i64, hash: &str, label: &str) -> anyhow::Result<i64> {
        Ok(sqlx::query_scalar(
            "INSERT INTO admin_tokens (admin_id, token_hash, label, created_at) VALUES (?, ?, ?, ?)
             RETURNING id",
        )
        .bind(admin)
        .bind(hash)
        .bind(label)
        .bind(now())
        .fetch_one(&self.pool)
        .await?)
    }

    /// The admin of a token not revoked (its last use is recorded).
    pub async fn token_admin(&self, hash: &str) -> anyhow::Result<Option<AdminId>> {
        Ok(sqlx::query_as(
            "UPDATE admin_tokens SET last_used_at = ? WHERE token_hash = ? AND revoked_at IS NULL
             RETURNING admin_id AS id, (SELECT email FROM admins WHERE id = admin_id) AS email",
        )
        .bind(now())
        .bind(hash)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Revoke a token by id; false when there is no live one.
    pub async fn revoke_token(&self, id: i64) -> anyhow::Result<bool> {
        Ok(sqlx::query(
            "UPDATE admin_tokens SET revoked_at = ? WHERE id = ? AND revoked_at IS NULL",
        )
        .bind(now())
        .bind(id)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Every token (never their secrets).
    pub async fn tokens(&self) -> anyhow::Result<Vec<TokenRow>> {
        Ok(sqlx::query_as(
            "SELECT t.id, a.email, t.label, t.created_at, t.last_used_at, t.revoked_at
             FROM admin_tokens t JOIN admins a ON a.id = t.admin_id ORDER BY t.id",
        )
        .fetch_all(&self.pool)
        .await?)
    }

    /// Record a sign-in attempt before its password is checked ('pending', counted as a
    /// failure until it is settled), and read what came before it: failures since `since` and
    /// since the last success, from this address and for this account, each with the time of
    /// the last one. Counting only rows with a smaller id makes a burst orderly: the sixth of
    /// forty parallel attempts sees five before it, whatever order they run in.
    pub async fn begin_login(
        &self,
        address: &str,
        email: &str,
        since: i64,
    ) -> anyhow::Result<LoginAttempt> {
        let id: i64 = sqlx::query_scalar(
            "INSERT INTO login_attempts (address, email, ok, state, at) VALUES (?, ?, 0, 'pending', ?) RETURNING id",
        )
        .bind(address)
        .bind(email)
        .bind(now())
        .fetch_one(&self.pool)
        .await?;
        let q = |col: &'static str| {
            format!(
                "SELECT COUNT(*), COALESCE(MAX(at), 0) FROM login_attempts
                 WHERE {col} = ?1 AND state IN ('pending', 'failed') AND at >= ?2 AND id < ?3
                   AND id > COALESCE((SELECT MAX(id) FROM login_attempts
                                      WHERE {col} = ?1 AND state = 'ok' AND id < ?3), 0)"
            )
        };
        let by_address: (i64, i64) = sqlx::query_as(&q("address"))
            .bind(address)
            .bind(since)
            .bind(id)
            .fetch_one(&self.pool)
            .await?;
        let by_account: (i64, i64) = sqlx::query_as(&q("email"))
            .bind(email)
            .bind(since)
            .bind(id)
            .fetch_one(&self.pool)
            .await?;
        Ok(LoginAttempt {
            id,
            by_address,
            by_account,
        })
    }

    /// Settle an attempt: `ok`, `failed`, `throttled` (no check ran) or `busy` (no check ran).
    pub async fn settle_login(&self, id: i64, state: &str) -> anyhow::Result<()> {
        sqlx::query("UPDATE login_attempts SET state = ?, ok = ? WHERE id = ?")
            .bind(state)
            .bind(state == "ok")
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Forgive an account's failed sign-ins (`facegreet admin unlock`); how many.
    pub async fn clear_login_failures(&self, email: &str) -> anyhow::Result<u64> {
        Ok(sqlx::query(
            "UPDATE login_attempts SET state = 'cleared' WHERE email = ? AND state IN ('pending', 'failed')",
        )
        .bind(email)
        .execute(&self.pool)
        .await?
        .rows_affected())
    }

    /// Attempts of an account by state (tests, the audit): (state, count).
    pub async fn login_states_for(&self, email: &str) -> anyhow::Result<Vec<(String, i64)>> {
        Ok(sqlx::query_as(
            "SELECT state, COUNT(*) FROM login_attempts WHERE email = ? GROUP BY state ORDER BY state",
        )
        .bind(email)
        .fetch_all(&self.pool)
        .await?)
    }

    /// How many sign-in attempts were recorded for an account (tests, the audit page).
    pub async fn login_attempts_for(&self, email: &str) -> anyhow::Result<(i64, i64)> {
        Ok(sqlx::query_as(
            "SELECT COUNT(*), COALESCE(SUM(ok), 0) FROM login_attempts WHERE email = ?",
        )
        .bind(email)
        .fetch_one(&self.pool)
        .await?)
    }

    /// Append to the audit log.
    pub async fn audit(
        &self,
        actor: &str,
        action: &str,
        subject: &str,
        detail: &str,
        address: &str,
    ) -> anyhow::Result<()> {
        sqlx::query(
            "INSERT INTO audit_log (actor, action, subject, detail, address, at) VALUES (?, ?, ?, ?, ?, ?)",
        )
        .bind(actor)
        .bind(action)
        .bind(subject)
        .bind(detail)
        .bind(address)
        .bind(now())
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// The audit log, newest first, `limit` lines before id `before` (paging).
    pub async fn audit_log(
        &self,
        before: Option<i64>,
        limit: i64,
    ) -> anyhow::Result<Vec<AuditRow>> {
        Ok(sqlx::query_as(
            "SELECT id, actor, action, subject, detail, address, at FROM audit_log
             WHERE id < ? ORDER BY id DESC LIMIT ?",
        )
        .bind(before.unwrap_or(i64::MAX))
        .bind(limit)
        .fetch_all(&self.pool)
        .await?)
    }
}

/// A sign-in attempt just recorded, and the failures before it.
#[derive(Debug, Clone, Copy)]
pub struct LoginAttempt {
    /// Its row.
    pub id: i64,
    /// (failures, time of the last) from the same address.
    pub by_address: (i64, i64),
    /// (failures, time of the last) for the same account.
    pub by_account: (i64, i64),
}
