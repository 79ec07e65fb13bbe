//! Messages from an uploaded recording or a performer's clip (issue 14). The upload, already
//! streamed to a temp file under its cap, is decoded or parsed whole before anything is kept: a
//! file that is not what it claims is refused with its reason and removed. A good one goes into
//! the media store and a `tts` job makes the draft from it.

use super::characters::Who;
use super::{Error, Result};
use crate::domain::MessageText;
use crate::jobs::Jobs;
use crate::store::editorial::NewTts;
use crate::store::Store;
use crate::tempfiles::TempFile;

/// Largest recording upload (a minute of 48 kHz 24-bit stereo WAV is 17 MB).
pub const MAX_VOICE_BYTES: u64 = 32 << 20;
pub use crate::store::editorial::NO_TEXT;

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
    tmp: TempFile,
) -> Result<i64> {
    let (category, text, voice) = check_ask(store, ask).await?;
    let (check, kind) = (tmp.path().to_path_buf(), upload.clone());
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
    let key = store.put_media_file(tmp.path().to_path_buf(), mime).await?;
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
    let category = super::editorial::category_named(store, &ask.category).await?;
    let voice = super::editorial::voice_named(&ask.voice, "and it reads the text to align it")?;
    Ok((category, text, voice))
}

/// Largest uploaded category thumbnail.
pub const MAX_THUMB_BYTES: u64 = 4 << 20;

/// The type and size of a thumbnail picture, from its header: PNG (decoded whole), JPEG, WebP
/// or GIF, 64×48 to 2048×2048.
pub fn thumbnail_kind(bytes: &[u8]) -> std::result::Result<(&'static str, u32, u32), String> {
    let gif = |b: &[u8]| -> Option<(u32, u32)> {
        (b.starts_with(b"GIF87a") || b.starts_with(b"GIF89a")).then_some(())?;
        let w = u16::from_le_bytes(b.get(6..8)?.try_into().ok()?);
        let h = u16::from_le_bytes(b.get(8..10)?.try_into().ok()?);
        Some((u32::from(w), u32::from(h)))
    };
    let (mime, size) = if let Some(s) = gif(bytes) {
        ("image/gif", Some(s))
    } else if bytes.starts_with(b"\x89PNG") {
        ("image/png", studio::intake::image_size(bytes))
    } else if bytes.starts_with(b"\xff\xd8") {
        ("image/jpeg", studio::intake::image_size(bytes))
    } else if bytes.starts_with(b"RIFF") && bytes.get(8..12) == Some(b"WEBP") {
        ("image/webp", studio::intake::image_size(bytes))
    } else if bytes.is_empty() {
        return Err("The file is empty.".into());
    } else {
        return Err("This is not a PNG, JPEG, WebP or GIF picture.".into());
    };
    let (w, h) = size.ok_or_else(|| format!("This {mime} picture's header is damaged."))?;
    if !(64..=2048).contains(&w) || !(48..=2048).contains(&h) {
        return Err(format!(
            "The picture is {w}×{h}; a thumbnail is 64×48 to 2048×2048 (shown at 240×180)."
        ));
    }
    // Decoded whole, whatever its kind: a plausible header before garbage is refused here,
    // not shown broken on the site.
    let format = match mime {
        "image/gif" => image::ImageFormat::Gif,
        "image/png" => image::ImageFormat::Png,
        "image/jpeg" => image::ImageFormat::Jpeg,
        _ => image::ImageFormat::WebP,
    };
    let kind = mime.trim_start_matches("image/").to_uppercase();
    let img = image::ImageReader::with_format(std::io::Cursor::new(bytes), format)
        .decode()
        .map_err(|e| format!("This {kind} picture cannot be read: {e}."))?;
    if (img.width(), img.height()) != (w, h) {
        return Err(format!(
            "This {kind} picture's header says {w}×{h} but its picture is {}×{}.",
            img.width(),
            img.height()
        ));
    }
    Ok((mime, w, h))
}

/// An uploaded picture (at `tmp`, moved into the store or removed) as a category's thumbnail;
/// returns its media key.
pub async fn category_thumb_upload(
    store: &Store,
    who: &Who,
    category: i64,
    tmp: TempFile,
) -> Result<String> {
    let exists = store
        .all_categories()
        .await?
        .into_iter()
        .any(|c| c.id == category);
    let bytes = tokio::fs::read(tmp.path())
        .await
        .map_err(|e| Error::Internal(anyhow::anyhow!("reading the upload: {e}")));
    let verdict = match (exists, bytes) {
        (false, _) => Err(Error::NotFound(format!("There is no category {category}."))),
        (true, Err(e)) => Err(e),
        (true, Ok(b)) => thumbnail_kind(&b).map_err(Error::Invalid),
    };
    let (mime, w, h) = match verdict {
        Ok(v) => v,
        Err(Error::Invalid(why)) => {
            store
                .audit(
                    &who.actor,
                    "category.thumb_refused",
                    &category.to_string(),
                    &why,
                    &who.address,
                )
                .await?;
            return Err(Error::Invalid(why));
        }
        Err(e) => return Err(e),
    };
    let key = store.put_media_file(tmp.path().to_path_buf(), mime).await?;
    store.set_category_thumb_upload(category, &key).await?;
    store
        .audit(
            &who.actor,
            "category.thumb_upload",
            &category.to_string(),
            &format!("{mime} {w}×{h}"),
            &who.address,
        )
        .await?;
    Ok(key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thumbnails_are_known_by_their_header_and_sized() {
        // A header alone is not a picture (issue 32: it was accepted and published).
        let mut gif = b"GIF89a".to_vec();
        gif.extend(240u16.to_le_bytes());
        gif.extend(180u16.to_le_bytes());
        assert!(thumbnail_kind(&gif)
            .unwrap_err()
            .contains("GIF picture cannot be read"));
        let img = image::RgbImage::from_fn(240, 180, |x, y| image::Rgb([x as u8, y as u8, 9]));
        let mut real = std::io::Cursor::new(Vec::new());
        img.write_to(&mut real, image::ImageFormat::Gif).unwrap();
        assert_eq!(
            thumbnail_kind(&real.into_inner()),
            Ok(("image/gif", 240, 180))
        );
        let mut tiny = b"GIF89a".to_vec();
        tiny.extend(8u16.to_le_bytes());
        tiny.extend(8u16.to_le_bytes());
        assert!(thumbnail_kind(&tiny).unwrap_err().contains("8×8"));
        assert!(thumbnail_kind(b"RIFF....WAVEfmt ")
            .unwrap_err()
            .contains("not a PNG"));
        // A PNG header with nothing behind it is damaged, not accepted.
        let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\x01\0\0\0\x01\0\x08\x02\0\0\0";
        assert!(thumbnail_kind(png).unwrap_err().contains("PNG"));
    }

    #[test]
    fn extensions_are_taken_from_the_name_lowercased() {
        assert_eq!(extension_of("Take 1.MP3"), "mp3");
        assert_eq!(extension_of("voice.ogg"), "ogg");
        assert_eq!(extension_of("noext"), "");
        assert_eq!(extension_of("x.tar.gz"), "gz");
        assert_eq!(extension_of("evil.m4a/../x"), "");
    }
}
