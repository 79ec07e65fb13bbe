//! Names people type and slugs the catalogue uses.

use super::Invalid;
use std::fmt;

/// A person's name as shown in a greeting and a mail's subject: plain text, 1–60 characters.
/// It can never pose as an address or a header: no `@`, no angle brackets, no RFC 2047
/// encoded words (`=?utf-8?q?…?=`, which a mail reader would decode, CR/LF included), no URLs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PersonName(String);

impl PersonName {
    /// Longest name.
    pub const MAX_CHARS: usize = 60;

    /// Parse a name; blank gives `None`. `field` names the form field in the message.
    pub fn parse(s: &str, field: &str) -> Result<Option<Self>, Invalid> {
        let t: String = s.trim().chars().filter(|c| super::kept(*c)).collect();
        let t = t.split_whitespace().collect::<Vec<_>>().join(" ");
        if t.is_empty() {
            return Ok(None);
        }
        if t.chars().count() > Self::MAX_CHARS {
            return Err(Invalid(format!(
                "{field}: at most {} characters",
                Self::MAX_CHARS
            )));
        }
        let lower = t.to_lowercase();
        if t.contains(['<', '>', '@', '"']) || lower.contains("=?") || lower.contains("?=") {
            return Err(Invalid(format!(
                "{field}: just a name, please (no email addresses, angle brackets or quotes)"
            )));
        }
        if lower.contains("://") || lower.contains("www.") {
            return Err(Invalid(format!("{field}: just a name, please (no links)")));
        }
        Ok(Some(Self(t)))
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for PersonName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// A URL slug: 1–64 of `a-z 0-9 -`, not starting or ending with `-`.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Slug(String);

impl Slug {
    /// Parse a slug.
    pub fn parse(s: &str) -> Result<Self, Invalid> {
        let ok = !s.is_empty()
            && s.len() <= 64
            && s.bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
            && !s.starts_with('-')
            && !s.ends_with('-');
        if ok {
            Ok(Self(s.to_string()))
        } else {
            Err(Invalid(format!(
                "`{}` is not a slug (a-z, 0-9 and -, at most 64)",
                s.chars().take(80).collect::<String>()
            )))
        }
    }

    /// The slug.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for Slug {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// A message's text as shown: 1–500 characters, no control characters but line breaks.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MessageText(String);

impl MessageText {
    /// Longest text.
    pub const MAX_CHARS: usize = 500;

    /// Parse a message text.
    pub fn parse(s: &str) -> Result<Self, Invalid> {
        let t = super::plain_text(s);
        if t.is_empty() {
            return Err(Invalid("text: say something".into()));
        }
        if t.chars().count() > Self::MAX_CHARS {
            return Err(Invalid(format!(
                "text: at most {} characters",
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

#[cfg(test)]
mod tests {
    use super::*;

    fn check(input: &str, ok: Option<&str>) {
        let got = PersonName::parse(input, "from_name");
        match ok {
            Some(want) => assert_eq!(got.unwrap().unwrap().as_str(), want, "{input:?}"),
            None => assert!(got.is_err(), "{input:?} was accepted"),
        }
    }

    #[test]
    fn names_are_plain_text_and_cannot_pose_as_a_sender() {
        check("  Sam   Lee ", Some("Sam Lee"));
        check("Zoë 陳", Some("Zoë 陳"));
        // Bidi controls are dropped: "\u{202E}gpj.exe" would show as "exe.jpg".
        check("Sam\u{202E}gpj.exe", Some("Samgpj.exe"));
        check("\u{2067}Ana\u{2069}\u{200F}", Some("Ana"));
        check("نرگس\u{200C}ها", Some("نرگس\u{200C}ها"));
        check("PayPal <security@paypal.com>", None);
        check("security@paypal.com", None);
        check("=?utf-8?q?Sam=0D=0ABcc:_x@y.z?=", None);
        check("=?UTF-8?B?U2Ft?=", None);
        check("see https://evil.example", None);
        check(&"x".repeat(61), None);
        assert_eq!(PersonName::parse("  \u{7} ", "f"), Ok(None));
    }

    #[test]
    fn slugs_are_lowercase_words_with_dashes() {
        assert!(Slug::parse("new-year").is_ok());
        for bad in ["", "-x", "x-", "New", "a/b", "a b"] {
            assert!(Slug::parse(bad).is_err(), "{bad}");
        }
    }
}
