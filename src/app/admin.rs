//! Admin accounts (issue 11): passwords (argon2id, hashed on the blocking pool), sign-in with
//! growing delays per address and per account, sessions and API tokens (256-bit random, stored
//! as SHA-256), and the audit log. No default password exists: with no admin, the admin area
//! says how to make one (`facegreet admin add EMAIL`).

use super::{Error, Result};
use crate::domain::EmailAddress;
use crate::store::admins::{AdminId, SessionTimes};
use crate::store::{random_hex, sha256_hex, Store};
use anyhow::Context;
use argon2::password_hash::{rand_core::OsRng, PasswordHash, PasswordHasher, SaltString};
use argon2::Argon2;

/// Shortest password accepted.
pub const MIN_PASSWORD: usize = 12;
/// Failures allowed in [`WINDOW`] before delays start.
pub const FREE_FAILURES: i64 = 5;
/// Failures older than this are forgotten (seconds).
pub const WINDOW: i64 = 15 * 60;
/// The longest delay (seconds).
pub const MAX_DELAY: i64 = 60;

/// Cookie that carries the session id.
pub const COOKIE: &str = "fg_admin";

/// How long after the last failure the next attempt must wait: nothing for the first
/// [`FREE_FAILURES`], then 1, 2, 4 … seconds up to [`MAX_DELAY`].
pub fn delay_after(failures: i64) -> i64 {
    if failures < FREE_FAILURES {
        0
    } else {
        let n = (failures - FREE_FAILURES).min(16) as u32;
        (1i64 << n).min(MAX_DELAY)
    }
}

/// A checked sign-in address.
pub fn parse_email(s: &str) -> Result<String> {
    let e = EmailAddress::parse(s).map_err(|e| Error::Invalid(e.0))?;
    Ok(e.key())
}

/// Check a new password against the policy.
pub fn check_password(pw: &str) -> Result<()> {
    if pw.chars().count() < MIN_PASSWORD {
        return Err(Error::Invalid(format!(
            "A password needs at least {MIN_PASSWORD} characters."
        )));
    }
    if pw.len() > 1024 {
        return Err(Error::Invalid("A password is at most 1024 bytes.".into()));
    }
    Ok(())
}

/// argon2id with the crate's defaults (19 MiB, 2 passes, 1 lane: OWASP's minimum), on the
/// blocking pool.
pub async fn hash_password(pw: String) -> anyhow::Result<String> {
    tokio::task::spawn_blocking(move || {
        let salt = SaltString::generate(&mut OsRng);
        Argon2::default()
            .hash_password(pw.as_bytes(), &salt)
            .map(|h| h.to_string())
            .map_err(|e| anyhow::anyhow!("hashing the password: {e}"))
    })
    .await?
}

async fn verify_password(pw: String, hash: String) -> anyhow::Result<bool> {
    tokio::task::spawn_blocking(move || verify_with_pool(pw.as_bytes(), &hash)).await?
}

/// argon2's working memory (19 MiB a check), kept and reused: allocated per check on whichever
/// blocking thread ran it, each thread's malloc arena kept its own 19 MiB after the check, and
/// five checks raised the server by 80 MB even two at a time (issue 32). At most
/// [`CONCURRENT_CHECKS`] blocks are ever made.
static MEMORY: std::sync::Mutex<Vec<Vec<argon2::Block>>> = std::sync::Mutex::new(Vec::new());

/// Check `pw` against a PHC string, in a pooled block of memory.
fn verify_with_pool(pw: &[u8], phc: &str) -> anyhow::Result<bool> {
    let parsed = PasswordHash::new(phc).map_err(|e| anyhow::anyhow!("stored hash: {e}"))?;
    let params =
        argon2::Params::try_from(&parsed).map_err(|e| anyhow::anyhow!("stored hash: {e}"))?;
    let algorithm = argon2::Algorithm::try_from(parsed.algorithm)
        .map_err(|e| anyhow::anyhow!("stored hash: {e}"))?;
    let version = parsed
        .version
        .map(argon2::Version::try_from)
        .transpose()
        .map_err(|e| anyhow::anyhow!("stored hash: {e}"))?
        .unwrap_or_default();
    let (Some(salt), Some(want)) = (parsed.salt, parsed.hash) else {
        anyhow::bail!("stored hash: no salt or no hash");
    };
    let mut salt_buf = [0u8; 64];
    let salt = salt
        .decode_b64(&mut salt_buf)
        .map_err(|e| anyhow::anyhow!("stored hash: {e}"))?;
    let blocks = params.block_count();
    let mut memory = {
        let mut pool = MEMORY.lock().unwrap_or_else(|p| p.into_inner());
        pool.iter()
            .position(|m| m.len() == blocks)
            .map(|i| pool.swap_remove(i))
    }
    .unwrap_or_else(|| vec![argon2::Block::default(); blocks]);
    let mut out = vec![0u8; want.len()];
    let res = Argon2::new(algorithm, version, params).hash_password_into_with_memory(
        pw,
        salt,
        &mut out,
        &mut memory[..],
    );
    {
        let mut pool = MEMORY.lock().unwrap_or_else(|p| p.into_inner());
        if pool.len() < CONCURRENT_CHECKS {
            pool.push(memory);
        }
    }
    res.map_err(|e| anyhow::anyhow!("checking the password: {e}"))?;
    // `Output`'s equality is constant-time.
    let got = argon2::password_hash::Output::new(&out)
        .map_err(|e| anyhow::anyhow!("checking the password: {e}"))?;
    Ok(got == want)
}

/// A hash of a password nobody has, checked when the account does not exist so that a wrong
/// address takes as long as a wrong password.
async fn dummy_hash() -> &'static str {
    static H: tokio::sync::OnceCell<String> = tokio::sync::OnceCell::const_new();
    H.get_or_init(|| async {
        hash_password(random_hex(16))
            .await
            .unwrap_or_else(|_| String::new())
    })
    .await
}

/// A signed-in session: the cookie value (shown once, to the browser) and who.
#[derive(Debug)]
pub struct Session {
    /// The secret the cookie carries.
    pub id: String,
    /// Who signed in.
    pub admin: AdminId,
}

/// Password checks at once, across all sign-ins: argon2id takes 19 MiB a check, and 40 parallel
/// wrong passwords raised the server by 640 MB that it never gave back (issue 32).
pub const CONCURRENT_CHECKS: usize = 2;
/// How long a sign-in waits for a free check before it is answered 429.
pub const CHECK_WAIT: std::time::Duration = std::time::Duration::from_secs(3);
static CHECKS: tokio::sync::Semaphore = tokio::sync::Semaphore::const_new(CONCURRENT_CHECKS);

/// How long this attempt must wait, from what came before it. The address's own failures
/// always count. The account's count only against an address that has failed itself: an
/// attacker elsewhere can slow the account down for every address that guesses, but never
/// lock its admin out of a right password from an address that has not failed.
fn wait_for(a: &crate::store::admins::LoginAttempt, t: i64) -> i64 {
    let ((na, la), (ne, le)) = (a.by_address, a.by_account);
    let by_address = la + delay_after(na) - t;
    let by_account = if na > 0 { le + delay_after(ne) - t } else { 0 };
    by_address.max(by_account)
}

/// Sign in: refused with a delay after repeated failures, from this address or for this
/// account. Every attempt is recorded before its password is checked, so a parallel burst is
/// slowed like a serial one; at most [`CONCURRENT_CHECKS`] checks run at once. A new random
/// session id each time (nothing from before sign-in is ever promoted).
pub async fn login(
    store: &Store,
    email: &str,
    password: &str,
    address: &str,
    times: SessionTimes,
) -> Result<Session> {
    let key = email.trim().to_lowercase();
    let t = crate::store::now();
    let attempt = store.begin_login(address, &key, t - WINDOW).await?;
    let wait = wait_for(&attempt, t);
    if wait > 0 {
        // Not a failure: it checked nothing, and must not push the delay further out.
        store.settle_login(attempt.id, "throttled").await?;
        store
            .audit(
                &key,
                "login.throttled",
                "",
                &format!("wait {wait} s"),
                address,
            )
            .await?;
        return Err(Error::TooMany(format!(
            "Too many failed sign-ins; wait {wait} s and try again."
        )));
    }
    let permit = match tokio::time::timeout(CHECK_WAIT, CHECKS.acquire()).await {
        Ok(Ok(p)) => p,
        _ => {
            store.settle_login(attempt.id, "busy").await?;
            store
                .audit(&key, "login.busy", "", "no free password check", address)
                .await?;
            return Err(Error::TooMany(
                "Too many sign-ins at once; try again in a few seconds.".into(),
            ));
        }
    };
    let found = store.admin_credentials(&key).await?;
    let ok = match &found {
        Some((_, hash)) => verify_password(password.to_string(), hash.clone()).await?,
        None => {
            let _ = verify_password(password.to_string(), dummy_hash().await.to_string()).await;
            false
        }
    };
    drop(permit);
    store
        .settle_login(attempt.id, if ok { "ok" } else { "failed" })
        .await?;
    let admin = match (ok, found) {
        (true, Some((admin, _))) => admin,
        _ => {
            store.audit(&key, "login.failed", "", "", address).await?;
            return Err(Error::Unauthorized(
                "That address and password do not match an admin.".into(),
            ));
        }
    };
    let id = random_hex(32);
    store
        .create_session(admin.id, &sha256_hex(id.as_bytes()), times, address)
        .await?;
    store.audit(&admin.email, "login", "", "", address).await?;
    Ok(Session { id, admin })
}

/// Forgive an account's failed sign-ins, from the machine that runs facegreet (`facegreet
/// admin unlock EMAIL`): its admin can sign in at once from anywhere. How many were cleared.
pub async fn unlock(store: &Store, email: &str) -> Result<u64> {
    let key = parse_email(email)?;
    if store.admin_credentials(&key).await?.is_none() {
        return Err(Error::NotFound(format!("There is no admin {key}.")));
    }
    let n = store.clear_login_failures(&key).await?;
    store
        .audit(
            "cli",
            "admin.unlock",
            &key,
            &format!("{n} failures cleared"),
            "",
        )
        .await?;
    Ok(n)
}

/// The admin of a session cookie value, if the session is live.
pub async fn session_admin(
    store: &Store,
    cookie: &str,
    times: SessionTimes,
) -> anyhow::Result<Option<AdminId>> {
    if cookie.len() != 64 || !cookie.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Ok(None);
    }
    store
        .session_admin(&sha256_hex(cookie.as_bytes()), times)
        .await
}

/// The CSRF subject of a session: its hash (stable for the session, secret to others).
pub fn csrf_subject(cookie: &str) -> String {
    sha256_hex(format!("csrf-subject:{cookie}").as_bytes())
}

/// Sign out this session.
pub async fn logout(store: &Store, cookie: &str, admin: &AdminId, address: &str) -> Result<()> {
    store.end_session(&sha256_hex(cookie.as_bytes())).await?;
    store.audit(&admin.email, "logout", "", "", address).await?;
    Ok(())
}

/// Sign out every session of this admin.
pub async fn logout_everywhere(store: &Store, admin: &AdminId, address: &str) -> Result<u64> {
    let n = store.end_sessions_of(admin.id).await?;
    store
        .audit(
            &admin.email,
            "logout.everywhere",
            "",
            &format!("{n} sessions"),
            address,
        )
        .await?;
    Ok(n)
}

/// The admin of a bearer token not revoked.
pub async fn token_admin(store: &Store, token: &str) -> anyhow::Result<Option<AdminId>> {
    let t = token.trim();
    let Some(secret) = t.strip_prefix("fgt_") else {
        return Ok(None);
    };
    if secret.len() != 64 || !secret.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Ok(None);
    }
    store.token_admin(&sha256_hex(t.as_bytes())).await
}

/// Add an admin (the CLI).
pub async fn add(store: &Store, email: &str, password: &str) -> Result<String> {
    let key = parse_email(email)?;
    check_password(password)?;
    let hash = hash_password(password.to_string()).await?;
    if !store.add_admin(&key, &hash).await? {
        return Err(Error::Conflict(format!("{key} is already an admin.")));
    }
    store.audit("cli", "admin.add", &key, "", "").await?;
    Ok(key)
}

/// Change a password (the CLI); every session of the admin ends.
pub async fn passwd(store: &Store, email: &str, password: &str) -> Result<()> {
    let key = parse_email(email)?;
    check_password(password)?;
    let hash = hash_password(password.to_string()).await?;
    if !store.set_admin_password(&key, &hash).await? {
        return Err(Error::NotFound(format!("{key} is not an admin.")));
    }
    store.audit("cli", "admin.passwd", &key, "", "").await?;
    Ok(())
}

/// Remove an admin (the CLI).
pub async fn remove(store: &Store, email: &str) -> Result<()> {
    let key = parse_email(email)?;
    if !store.remove_admin(&key).await? {
        return Err(Error::NotFound(format!("{key} is not an admin.")));
    }
    store.audit("cli", "admin.remove", &key, "", "").await?;
    Ok(())
}

/// A new API token for an admin (the CLI): shown once, stored hashed.
pub async fn new_token(store: &Store, email: &str, label: &str) -> Result<(i64, String)> {
    let key = parse_email(email)?;
    let (admin, _) = store
        .admin_credentials(&key)
        .await?
        .ok_or_else(|| Error::NotFound(format!("{key} is not an admin.")))?;
    let token = format!("fgt_{}", random_hex(32));
    let id = store
        .create_token(admin.id, &sha256_hex(token.as_bytes()), label)
        .await
        .context("storing the token")?;
    store
        .audit(
            "cli",
            "token.create",
            &key,
            &format!("token {id} {label}"),
            "",
        )
        .await?;
    Ok((id, token))
}

/// Revoke a token by id (the CLI).
pub async fn revoke_token(store: &Store, id: i64) -> Result<()> {
    if !store.revoke_token(id).await? {
        return Err(Error::NotFound(format!("There is no live token {id}.")));
    }
    store
        .audit("cli", "token.revoke", &id.to_string(), "", "")
        .await?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_start_after_five_failures_and_grow_to_a_minute() {
        let d: Vec<i64> = (0..14).map(delay_after).collect();
        assert_eq!(d, [0, 0, 0, 0, 0, 1, 2, 4, 8, 16, 32, 60, 60, 60]);
        assert_eq!(delay_after(1000), MAX_DELAY);
    }

    #[test]
    fn passwords_shorter_than_twelve_are_refused() {
        assert!(check_password("short").is_err());
        assert!(check_password("twelve chars").is_ok());
    }

    #[tokio::test]
    async fn a_hash_verifies_its_password_only() {
        let h = hash_password("correct horse battery".into()).await.unwrap();
        assert!(h.starts_with("$argon2id$"), "{h}");
        assert!(verify_password("correct horse battery".into(), h.clone())
            .await
            .unwrap());
        assert!(!verify_password("wrong horse battery".into(), h)
            .await
            .unwrap());
    }
}
