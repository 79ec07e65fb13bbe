//! Form tokens: `expiry.mac` where mac = SHA-256(secret, purpose, subject, expiry). They expire
//! after a day; forms from another origin are refused whatever their token.

use super::error::AppError;
use axum::http::{HeaderMap, StatusCode};

/// How long a form stays valid (seconds).
pub const TTL: i64 = 24 * 3600;

fn mac(secret: &str, purpose: &str, subject: &str, expires: i64) -> String {
    crate::store::sha256_hex(format!("csrf:{secret}:{purpose}:{subject}:{expires}").as_bytes())
}

/// A token for a form about `subject`, valid until `now + TTL`.
pub fn token(secret: &str, purpose: &str, subject: &str, now: i64) -> String {
    let expires = now + TTL;
    format!("{expires}.{}", mac(secret, purpose, subject, expires))
}

/// Check a submitted token and the request's origin.
pub fn check(
    secret: &str,
    purpose: &str,
    subject: &str,
    given: &str,
    headers: &HeaderMap,
    now: i64,
) -> Result<(), AppError> {
    let expired = || {
        AppError::new(
            StatusCode::FORBIDDEN,
            "This form has expired; reload the page and try again.",
        )
    };
    if let Some(origin) = headers.get("origin").and_then(|v| v.to_str().ok()) {
        let host = headers
            .get("host")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        let same = origin
            .split_once("://")
            .is_some_and(|(_, h)| h.eq_ignore_ascii_case(host));
        // `Origin: null` (a sandboxed frame, a data: page, a privacy redirect) is no site
        // of ours either.
        if !same {
            return Err(AppError::new(
                StatusCode::FORBIDDEN,
                "This form was sent from another site; open the page here and try again.",
            ));
        }
    }
    let (exp, m) = given.split_once('.').ok_or_else(expired)?;
    let exp: i64 = exp.parse().map_err(|_| expired())?;
    if exp < now || exp > now + TTL || m != mac(secret, purpose, subject, exp) {
        return Err(expired());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_expire_are_bound_to_their_form_and_refuse_other_origins() {
        let h = HeaderMap::new();
        let t = token("s", "send", "g1", 1000);
        assert!(check("s", "send", "g1", &t, &h, 1000).is_ok());
        assert!(check("s", "send", "g2", &t, &h, 1000).is_err());
        assert!(check("s", "retry", "g1", &t, &h, 1000).is_err());
        assert!(check("s", "send", "g1", &t, &h, 1000 + TTL + 1).is_err());
        assert!(check("s", "send", "g1", "garbage", &h, 1000).is_err());
        let mut other = HeaderMap::new();
        other.insert("host", "greet.example".parse().unwrap());
        other.insert("origin", "https://evil.example".parse().unwrap());
        assert!(check("s", "send", "g1", &t, &other, 1000).is_err());
        other.insert("origin", "https://greet.example".parse().unwrap());
        assert!(check("s", "send", "g1", &t, &other, 1000).is_ok());
        other.insert("origin", "null".parse().unwrap());
        assert!(
            check("s", "send", "g1", &t, &other, 1000).is_err(),
            "Origin: null"
        );
    }
}
