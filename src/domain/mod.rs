//! Parsed types: a value of one of these is valid by construction, so handlers, use cases and
//! the store never check the same string twice. Each `parse` says what is wrong in words a
//! visitor can act on.

mod mail;
mod names;

pub use mail::{EmailAddress, IdempotencyKey, Note, Recipients};
pub use names::{MessageText, PersonName, Slug};

use std::fmt;

/// Text as people type it, made plain: trimmed, control characters dropped but line breaks.
fn plain_text(s: &str) -> String {
    s.trim()
        .chars()
        .filter(|c| *c == '\n' || kept(*c))
        .collect()
}

/// Whether a typed character is kept in plain text: not a control character, and not one of
/// the invisible bidirectional controls (U+202A–E, U+2066–9, the marks U+200E/F and U+061C)
/// or a byte-order mark, which can make a name read backwards in a mail's From and Subject
/// (a reversed file name in a sender's name). Joiners (U+200C/D) stay: scripts and emoji need them.
pub fn kept(c: char) -> bool {
    !c.is_control()
        && !matches!(
            c,
            '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}' | '\u{200E}' | '\u{200F}' | '\u{061C}' | '\u{FEFF}'
        )
}

/// Why a value was refused (shown to the visitor, prefixed by the field).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct Invalid(pub String);

macro_rules! text_enum {
    ($(#[$m:meta])* $name:ident { $($(#[$vm:meta])* $v:ident => $s:literal),+ $(,)? }) => {
        $(#[$m])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name { $($(#[$vm])* $v),+ }

        impl $name {
            /// Every value, in order.
            pub const ALL: &'static [$name] = &[$($name::$v),+];

            /// The stored and shown spelling.
            pub fn as_str(self) -> &'static str {
                match self { $($name::$v => $s),+ }
            }

            /// Parse the stored spelling.
            pub fn parse(s: &str) -> Result<Self, Invalid> {
                match s {
                    $($s => Ok($name::$v),)+
                    other => Err(Invalid(format!(
                        "{:?} is not one of {}",
                        other,
                        [$($s),+].map(|s| format!("\"{s}\"")).join(", ")
                    ))),
                }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl TryFrom<String> for $name {
            type Error = Invalid;
            fn try_from(s: String) -> Result<Self, Invalid> {
                Self::parse(&s)
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.as_str())
            }
        }
    };
}

text_enum!(
    /// What a visitor can order: a PC movie or a phone movie.
    Format {
        /// MP4 640×480 (+ GIF, poster).
        Pc => "pc",
        /// MP4 320×240 (+ GIF, poster).
        Mobile => "mobile",
    }
);

text_enum!(
    /// What a render makes: a visitor's format, or a catalogue thumbnail.
    RenderFormat {
        /// MP4 640×480, GIF, poster.
        Pc => "pc",
        /// MP4 320×240, GIF, poster.
        Mobile => "mobile",
        /// GIF and poster only (category and character thumbnails).
        Thumb => "thumb",
    }
);

impl From<Format> for RenderFormat {
    fn from(f: Format) -> Self {
        match f {
            Format::Pc => RenderFormat::Pc,
            Format::Mobile => RenderFormat::Mobile,
        }
    }
}

impl Format {
    /// Picture size shown on the pages.
    pub fn size(self) -> (u32, u32) {
        match self {
            Format::Pc => (640, 480),
            Format::Mobile => (320, 240),
        }
    }
}

text_enum!(
    /// A job's life: `queued` → `running` (under a lease) → `done` or `failed`.
    JobState {
        /// Waiting for a worker.
        Queued => "queued",
        /// A worker holds its lease.
        Running => "running",
        /// Finished.
        Done => "done",
        /// Gave up, with the reason kept.
        Failed => "failed",
    }
);

text_enum!(
    /// Kinds of background work; one `jobs` table holds them all.
    JobKind {
        /// A greeting movie (and its GIF and poster).
        Render => "render",
        /// Fitting a rig to an uploaded head.
        Fit => "fit",
        /// Analysing a performer's video.
        Analyse => "analyse",
        /// Speech from text.
        Tts => "tts",
    }
);

text_enum!(
    /// A render as visitors see it (the API's `state`): a running job is `rendering`.
    RenderState {
        /// Waiting.
        Queued => "queued",
        /// Being drawn.
        Rendering => "rendering",
        /// Ready to watch.
        Done => "done",
        /// Could not be made.
        Failed => "failed",
    }
);

impl From<JobState> for RenderState {
    fn from(s: JobState) -> Self {
        match s {
            JobState::Queued => RenderState::Queued,
            JobState::Running => RenderState::Rendering,
            JobState::Done => RenderState::Done,
            JobState::Failed => RenderState::Failed,
        }
    }
}

impl RenderState {
    /// No further change will come.
    pub fn is_final(self) -> bool {
        matches!(self, RenderState::Done | RenderState::Failed)
    }
}

text_enum!(
    /// Where a character is in its life; only `published` ones are in the gallery.
    CharacterState {
        /// Uploaded, not yet fitted.
        Draft => "draft",
        /// The rig is being fitted.
        Fitting => "fitting",
        /// Fitted, waiting for approval.
        Ready => "ready",
        /// In the gallery.
        Published => "published",
        /// Out of the gallery; old greetings keep it.
        Retired => "retired",
    }
);

text_enum!(
    /// Where a message is in its life; only `published` ones are in the catalogue.
    MessageState {
        /// Being written.
        Draft => "draft",
        /// In the catalogue.
        Published => "published",
        /// Out of the catalogue; old greetings keep it.
        Retired => "retired",
    }
);

/// A media key: 64 lowercase hex digits (the SHA-256 of the bytes), a dot and a known extension.
pub fn valid_media_key(k: &str) -> bool {
    let (hash, ext) = k.split_once('.').unwrap_or((k, ""));
    hash.len() == 64
        && hash
            .bytes()
            .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase())
        && matches!(
            ext,
            "mp4" | "gif" | "png" | "jpg" | "webp" | "wav" | "glb" | "json" | "csv" | "bin"
        )
}

/// Where a character's head comes from.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum HeadSource {
    /// One of the built-in generators (`ada`, `kofi`, `mei`).
    Builtin(String),
    /// A stored GLB, by media key.
    Glb(String),
    /// An uploaded file (GLB, glTF, VRM) taken in by `studio::intake` at every load, by
    /// media key.
    Upload(String),
}

impl HeadSource {
    /// `builtin:ada` or `glb:<key>`.
    pub fn parse(s: &str) -> Result<Self, Invalid> {
        match s.split_once(':') {
            Some(("builtin", id)) if !id.is_empty() => Ok(HeadSource::Builtin(id.to_string())),
            Some(("glb", key)) if valid_media_key(key) => Ok(HeadSource::Glb(key.to_string())),
            Some(("upload", key)) if valid_media_key(key) => {
                Ok(HeadSource::Upload(key.to_string()))
            }
            _ => Err(Invalid(format!(
                "head source {s:?} is neither builtin:<id> nor glb:<media key>"
            ))),
        }
    }
}

impl fmt::Display for HeadSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HeadSource::Builtin(id) => write!(f, "builtin:{id}"),
            HeadSource::Glb(key) => write!(f, "glb:{key}"),
            HeadSource::Upload(key) => write!(f, "upload:{key}"),
        }
    }
}

impl TryFrom<String> for HeadSource {
    type Error = Invalid;
    fn try_from(s: String) -> Result<Self, Invalid> {
        Self::parse(&s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enums_round_trip_their_spelling_and_name_the_valid_ones() {
        for f in RenderFormat::ALL {
            assert_eq!(RenderFormat::parse(f.as_str()), Ok(*f));
        }
        let e = Format::parse("vhs").unwrap_err().0;
        assert!(
            e.contains("\"vhs\"") && e.contains("\"pc\", \"mobile\""),
            "{e}"
        );
        assert_eq!(RenderState::from(JobState::Running), RenderState::Rendering);
    }

    #[test]
    fn head_sources_parse_builtin_ids_and_media_keys_only() {
        assert_eq!(
            HeadSource::parse("builtin:ada"),
            Ok(HeadSource::Builtin("ada".into()))
        );
        let key = format!("{}.glb", "a".repeat(64));
        assert_eq!(
            HeadSource::parse(&format!("glb:{key}")),
            Ok(HeadSource::Glb(key))
        );
        for bad in ["", "ada", "builtin:", "glb:../etc/passwd", "http://x"] {
            assert!(HeadSource::parse(bad).is_err(), "{bad}");
        }
    }
}
