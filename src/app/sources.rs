//! Messages from an uploaded recording or a performer's clip (issue 14). The upload, already
//! streamed to a temp file under its cap, is decoded or parsed whole before anything is kept: a
//! file that is not what it claims is refused with its reason and removed. A good one goes into
//! the media store and a `tts` job makes the draft from it.

use super::characters::Who;
use super::editorial::voices;
use super::{Error, Result};
use crate::domain::MessageText;
use crate::jobs::Jobs;
use crate::store::editorial::NewTts;
use crate::store::Store;
use std::path::PathBuf;

/// Largest recording upload (a minute of 48 kHz 24-bit stereo WAV is 17 MB).
pub const MAX_VOICE_BYTES: u64 = 32 << 20;
/// Text shown for a message that was uploaded without its words.
pub const NO_TEXT: &str = "(a spoken greeting)";

/// What was uploaded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Upload {
    /// A recording, with the extension it was sent with (a hint for the decoder).
    Voice {
        /// `mp3`, `ogg`, `wav`, `flac`, `m4a`…
        ext: String,
    },
    /// A performer's MP4.
    Video,
}

/// The form beside the file.
#[derive(Debug, Clone, Default, serde::Deserialize)]
pub struct SourceAsk {
    /// Category slug.
    #[serde(default)]
    pub category: String,
    /// What is said (optional).
    #[serde(default)]
    pub text: String,
    /// The eSpeak voice or language of the words (their language, and the aligner's reading).
    #[serde(default)]
    pub voice: String,
}

/// The extension of an uploaded file name, lowercased, if it is one we name.
pub fn extension_of(name: &str) -> String {
    name.rsplit_once('.')
        .map(|(_, e)| e.to_ascii_lowercase())
        .filter(|e| e.len() <= 5 && e.bytes().all(|b| b.is_ascii_alphanumeric()))
        .unwrap_or_default()
}

/// Queue a message from an upload at `tmp` (moved into the store, or removed); the request id.
pub async fn message_from_upload(
    store: &Store,
    jobs: &Jobs,
    who: &Who,
    ask: &SourceAsk,
    upload: Upload,
    tmp: PathBuf,
) -> Result<i64> {
    let checked = check_ask(store, ask).await;
    let (category, text, voice) = match checked {
        Ok(v) => v,
        Err(e) => {
            let _ = tokio::fs::remove_file(&tmp).await;
            return Err(e);
        }
    };
    let (check, kind) = (tmp.clone(), upload.clone());
    let verdict = tokio::task::spawn_blocking(move || -> std::result::Result<String, String> {
        match kind {
            Upload::Voice { ext } => {
                let ext = Some(ext.as_str()).filter(|e| !e.is_empty());
                studio::recorded::check(&check, ext)
                    .map(|a| format!("{} {:.1} s", a.format, a.duration()))
                    .map_err(|e| format!("This recording cannot be used: {e}."))
            }
            Upload::Video => {
                let f = std::fs::File::open(&check).map_err(|e| e.to_string())?;
                let (reader, movie) = vision::VideoReader::open(std::io::BufReader::new(f))
                    .map_err(|e| format!("This clip cannot be analysed: {e}."))?;
                if movie.audio().is_none() {
                    return Err(
                        "This clip has no sound: a message needs the performer's voice.".into(),
                    );
                }
                let i = reader.info();
                Ok(format!("{}×{} {:.1} s", i.width, i.height, i.duration))
            }
        }
    })
    .await
    .map_err(|e| Error::Internal(anyhow::anyhow!("checking the upload: {e}")))?;
    let what = match verdict {
        Ok(w) => w,
        Err(why) => {
            let _ = tokio::fs::remove_file(&tmp).await;
            store
                .audit(&who.actor, "message.refused", "", &why, &who.address)
                .await?;
            return Err(Error::Invalid(why));
        }
    };
    let (source, mime, ext) = match &upload {
        Upload::Voice { ext } => ("voice", "application/octet-stream", ext.as_str()),
        Upload::Video => ("video", "video/mp4", "mp4"),
    };
    let key = store.put_media_file(tmp, mime).await?;
    let (id, _) = store
        .queue_tts(&NewTts {
            category_id: category,
            text: text.as_deref().unwrap_or(""),
            lang: &voice.lang,
            voice: &voice.identifier,
            rate: i64::from(studio::greeting::WPM),
            pitch: 50,
            actor: &who.actor,
            source,
            upload: Some((&key, ext)),
        })
        .await?;
    jobs.kick();
    store
        .audit(
            &who.actor,
            &format!("message.{source}"),
            &id.to_string(),
            &format!("{what}; {}", text.as_deref().unwrap_or(NO_TEXT)),
            &who.address,
        )
        .await?;
    Ok(id)
}

/// The category id, the text if any, and the voice of a request.
async fn check_ask(
    store: &Store,
    ask: &SourceAsk,
) -> Result<(i64, Option<String>, super::editorial::VoiceChoice)> {
    let text = if ask.text.trim().is_empty() {
        None
    } else {
        Some(MessageText::parse(&ask.text)?.as_str().to_string())
    };
    let category = store
        .all_categories()
        .await?
        .into_iter()
        .find(|c| c.slug == ask.category.trim())
        .ok_or_else(|| {
            Error::Invalid(format!("There is no category `{}`.", ask.category.trim()))
        })?;
    let all = voices();
    if all.is_empty() {
        return Err(Error::Conflict(
            "eSpeak NG is not installed here (apt-get install libespeak-ng1): it reads the text to align it.".into(),
        ));
    }
    let want = ask.voice.trim();
    let voice = all
        .iter()
        .find(|v| v.identifier == want)
        .or_else(|| all.iter().find(|v| v.lang == want.to_lowercase()))
        .cloned()
        .ok_or_else(|| {
            Error::Invalid(format!(
                "`{want}` is not an eSpeak NG voice or language here (see the list on the page)."
            ))
        })?;
    Ok((category.id, text, voice))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extensions_are_taken_from_the_name_lowercased() {
        assert_eq!(extension_of("Take 1.MP3"), "mp3");
        assert_eq!(extension_of("voice.ogg"), "ogg");
        assert_eq!(extension_of("noext"), "");
        assert_eq!(extension_of("x.tar.gz"), "gz");
        assert_eq!(extension_of("evil.m4a/../x"), "");
    }
}
