//! Who a greeting is mailed to, and what comes with it.

use super::Invalid;
use std::fmt;

/// One address, as lettre reads it (`mei@example.org`; a display name is dropped).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EmailAddress(String);

impl EmailAddress {
    /// Parse `a@b` or `Name <a@b>`; keeps only the address.
    pub fn parse(s: &str) -> Result<Self, Invalid> {
        let t = s.trim();
        match t.parse::<lettre::message::Mailbox>() {
            Ok(m) => Ok(Self(m.email.to_string())),
            Err(_) => Err(Invalid(format!("`{t}` is not an email address"))),
        }
    }

    /// The address.
    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The key limits and de-duplication use (domain parts are case-insensitive, and in
    /// practice so are local parts).
    pub fn key(&self) -> String {
        self.0.to_lowercase()
    }
}

impl fmt::Display for EmailAddress {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// 1–5 distinct addresses, in the order given.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recipients(Vec<EmailAddress>);

impl Recipients {
    /// At most this many addresses per send.
    pub const MAX: usize = 5;

    /// Parse a list; blanks are skipped, repeats (in any case, anywhere in the list) count once.
    pub fn parse<S: AsRef<str>>(items: &[S]) -> Result<Self, Invalid> {
        let given: Vec<&str> = items
            .iter()
            .map(|s| s.as_ref().trim())
            .filter(|s| !s.is_empty())
            .collect();
        if given.is_empty() {
            return Err(Invalid("to: give at least one email address".into()));
        }
        if given.len() > 4 * Self::MAX {
            return Err(Invalid(format!(
                "to: at most {} recipients, not {}",
                Self::MAX,
                given.len()
            )));
        }
        let mut out: Vec<EmailAddress> = Vec::new();
        for (i, t) in given.iter().enumerate() {
            let a = EmailAddress::parse(t).map_err(|e| Invalid(format!("to[{i}]: {}", e.0)))?;
            if !out.iter().any(|o| o.key() == a.key()) {
                out.push(a);
            }
        }
        if out.len() > Self::MAX {
            return Err(Invalid(format!(
                "to: at most {} recipients, not {}",
                Self::MAX,
                out.len()
            )));
        }
        Ok(Self(out))
    }

    /// The addresses.
    pub fn iter(&self) -> impl Iterator<Item = &EmailAddress> {
        self.0.iter()
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Never true (kept for clippy's `len_without_is_empty`).
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// A personal note: plain text, line breaks kept, at most 500 characters. It is shown as
/// text, never as HTML, and links in it are not made clickable by us.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Note(String);

impl Note {
    /// Longest note.
    pub const MAX_CHARS: usize = 500;

    /// Parse; control characters other than line breaks are dropped.
    pub fn parse(s: &str) -> Result<Self, Invalid> {
        let t = super::plain_text(s);
        if t.chars().count() > Self::MAX_CHARS {
            return Err(Invalid(format!(
                "note: at most {} characters",
                Self::MAX_CHARS
            )));
        }
        Ok(Self(t))
    }

    /// The text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

/// A client's `Idempotency-Key` (or a form's nonce): 1–100 visible ASCII characters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct IdempotencyKey(String);

impl IdempotencyKey {
    /// Longest key.
    pub const MAX_LEN: usize = 100;

    /// Parse; a key that is too long or has spaces or non-ASCII is refused, never replaced.
    pub fn parse(s: &str) -> Result<Self, Invalid> {
        if s.is_empty() || s.len() > Self::MAX_LEN || !s.bytes().all(|b| b.is_ascii_graphic()) {
            return Err(Invalid(format!(
                "Idempotency-Key: 1 to {} visible ASCII characters",
                Self::MAX_LEN
            )));
        }
        Ok(Self(s.to_string()))
    }

    /// A fresh random key.
    pub fn random() -> Self {
        Self(uuid::Uuid::new_v4().simple().to_string())
    }

    /// The key.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recipients_are_deduplicated_anywhere_in_the_list_and_bounded() {
        let r = Recipients::parse(&["a@x.org", "B@x.org", " A@X.org ", "", "b@x.org"]).unwrap();
        let got: Vec<&str> = r.iter().map(|a| a.as_str()).collect();
        assert_eq!(got, ["a@x.org", "B@x.org"]);
        assert!(Recipients::parse::<&str>(&[]).is_err());
        assert!(Recipients::parse(&["", " "]).is_err());
        let six: Vec<String> = (0..6).map(|i| format!("p{i}@x.org")).collect();
        assert!(Recipients::parse(&six).unwrap_err().0.contains("at most 5"));
        let e = Recipients::parse(&["a@x.org", "nope"]).unwrap_err().0;
        assert!(e.contains("to[1]") && e.contains("nope"), "{e}");
    }

    #[test]
    fn an_idempotency_key_over_100_characters_is_refused_not_replaced() {
        assert!(IdempotencyKey::parse(&"k".repeat(100)).is_ok());
        assert!(IdempotencyKey::parse(&"k".repeat(101)).is_err());
        assert!(IdempotencyKey::parse("").is_err());
        assert!(IdempotencyKey::parse("has space").is_err());
    }

    #[test]
    fn notes_keep_line_breaks_and_drop_other_control_characters() {
        assert_eq!(
            Note::parse(" hi\r\nthere\u{7} ").unwrap().as_str(),
            "hi\nthere"
        );
        assert!(Note::parse(&"x".repeat(501)).is_err());
    }
}
