//! Admins write the catalogue (issue 14): categories (create, rename with redirects, reorder,
//! hide), messages from text spoken by a `tts` job with any eSpeak NG voice, their expression
//! timelines (key frames, presets), previews through the render queue, publish and retire.
//! Every change is in the audit log; tracks changes are a new version.

use super::characters::Who;
use super::{Error, Result};
use crate::domain::{MessageState, MessageText, RenderFormat, Slug};
use crate::jobs::Jobs;
use crate::store::editorial::MessageAdminRow;
use crate::store::Store;
use std::collections::BTreeMap;
use tracks::{Ease, ExpressionKey, ExpressionTrack};

fn field(v: &str, what: &str, max: usize, required: bool) -> Result<String> {
    let t: String = v
        .trim()
        .chars()
        .filter(|c| crate::domain::kept(*c))
        .collect();
    if required && t.is_empty() {
        return Err(Error::Invalid(format!("The {what} is required.")));
    }
    if t.chars().count() > max {
        return Err(Error::Invalid(format!(
            "The {what} is at most {max} characters."
        )));
    }
    Ok(t)
}

/// A new category at the end of the list.
pub async fn create_category(
    store: &Store,
    who: &Who,
    slug: &str,
    title: &str,
    blurb: &str,
) -> Result<i64> {
    let slug = Slug::parse(slug.trim())?;
    let title = field(title, "title", 80, true)?;
    let blurb = field(blurb, "blurb", 300, false)?;
    let id = store
        .create_category(slug.as_str(), &title, &blurb)
        .await?
        .ok_or_else(|| {
            Error::Conflict(format!(
                "The slug `{}` is taken (or was, and redirects).",
                slug.as_str()
            ))
        })?;
    store
        .audit(
            &who.actor,
            "category.create",
            &id.to_string(),
            slug.as_str(),
            &who.address,
        )
        .await?;
    Ok(id)
}

/// Rename a category; an old slug keeps redirecting to it.
pub async fn update_category(
    store: &Store,
    who: &Who,
    id: i64,
    slug: &str,
    title: &str,
    blurb: &str,
) -> Result<()> {
    let slug = Slug::parse(slug.trim())?;
    let title = field(title, "title", 80, true)?;
    let blurb = field(blurb, "blurb", 300, false)?;
    if !store
        .update_category(id, slug.as_str(), &title, &blurb)
        .await?
    {
        return Err(Error::Conflict(format!(
            "There is no category {id}, or `{}` is another's.",
            slug.as_str()
        )));
    }
    store
        .audit(
            &who.actor,
            "category.update",
            &id.to_string(),
            slug.as_str(),
            &who.address,
        )
        .await?;
    Ok(())
}

/// Move up or down, hide or show.
pub async fn category_action(store: &Store, who: &Who, id: i64, action: &str) -> Result<()> {
    match action {
        "up" | "down" => store.move_category(id, action == "up").await?,
        "hide" | "show" => {
            if !store.set_category_hidden(id, action == "hide").await? {
                return Err(Error::NotFound(format!("There is no category {id}.")));
            }
        }
        _ => return Err(Error::NotFound("No such action.".into())),
    }
    store
        .audit(
            &who.actor,
            &format!("category.{action}"),
            &id.to_string(),
            "",
            &who.address,
        )
        .await?;
    Ok(())
}

/// An eSpeak NG voice as the form lists it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct VoiceChoice {
    /// What eSpeak takes (`gmw/en`).
    pub identifier: String,
    /// Display name (`English (Great Britain)`).
    pub name: String,
    /// Our catalogue language code (`en`, `yue`, `cmn`).
    pub lang: String,
}

/// The catalogue's language code of an eSpeak language: its primary subtag.
pub fn lang_of(code: &str) -> String {
    code.split('-').next().unwrap_or(code).to_lowercase()
}

/// Every voice of the installed eSpeak NG (empty when it is not installed).
pub fn voices() -> Vec<VoiceChoice> {
    espeak::voices()
        .unwrap_or_default()
        .into_iter()
        .map(|v| VoiceChoice {
            lang: lang_of(&v.code),
            identifier: v.identifier,
            name: v.name,
        })
        .collect()
}

/// What an admin asks to be spoken.
#[derive(Debug, Clone, Default, serde::Deserialize)]
pub struct SpeechAsk {
    /// Category slug.
    #[serde(default)]
    pub category: String,
    /// The words.
    #[serde(default)]
    pub text: String,
    /// eSpeak voice identifier (`gmw/en`), or a language code whose first voice is taken.
    #[serde(default)]
    pub voice: String,
    /// Words per minute (default 150).
    #[serde(default)]
    pub rate: Option<u32>,
    /// 0–100 (default 50).
    #[serde(default)]
    pub pitch: Option<u32>,
}

/// The id of the category with this slug, or why there is none.
pub(super) async fn category_named(store: &Store, slug: &str) -> Result<i64> {
    store
        .all_categories()
        .await?
        .into_iter()
        .find(|c| c.slug == slug.trim())
        .map(|c| c.id)
        .ok_or_else(|| Error::Invalid(format!("There is no category `{}`.", slug.trim())))
}

/// The eSpeak NG voice named (its identifier or its language), or why not; `purpose` says
/// what is lost without eSpeak (`so text cannot be spoken`).
pub(super) fn voice_named(want: &str, purpose: &str) -> Result<VoiceChoice> {
    let all = voices();
    if all.is_empty() {
        return Err(Error::Conflict(format!(
            "eSpeak NG is not installed here (apt-get install libespeak-ng1), {purpose}."
        )));
    }
    let want = want.trim();
    all.iter()
        .find(|v| v.identifier == want)
        .or_else(|| all.iter().find(|v| v.lang == want.to_lowercase()))
        .cloned()
        .ok_or_else(|| {
            Error::Invalid(format!(
                "`{want}` is not an eSpeak NG voice or language here (see the list on the page)."
            ))
        })
}

/// Queue a message spoken from text; the request id (its job makes the draft).
pub async fn message_from_text(
    store: &Store,
    jobs: &Jobs,
    who: &Who,
    ask: &SpeechAsk,
) -> Result<i64> {
    let text = MessageText::parse(&ask.text)?;
    let category_id = category_named(store, &ask.category).await?;
    let voice = voice_named(&ask.voice, "so text cannot be spoken")?;
    let rate = ask.rate.unwrap_or(studio::greeting::WPM);
    if !(80..=300).contains(&rate) {
        return Err(Error::Invalid(
            "The rate is 80 to 300 words a minute.".into(),
        ));
    }
    let pitch = ask.pitch.unwrap_or(50);
    if pitch > 100 {
        return Err(Error::Invalid("The pitch is 0 to 100.".into()));
    }
    let (id, _) = store
        .queue_tts(&crate::store::editorial::NewTts {
            category_id,
            text: text.as_str(),
            lang: &voice.lang,
            voice: &voice.identifier,
            rate: i64::from(rate),
            pitch: i64::from(pitch),
            actor: &who.actor,
            source: "text",
            upload: None,
        })
        .await?;
    jobs.kick();
    store
        .audit(
            &who.actor,
            "message.speak",
            &id.to_string(),
            text.as_str(),
            &who.address,
        )
        .await?;
    Ok(id)
}

/// A message in any state.
pub async fn message(store: &Store, id: i64) -> Result<MessageAdminRow> {
    store
        .message_admin(id)
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no message {id}.")))
}

/// One key frame as a form or JSON gives it.
#[derive(Debug, Clone, serde::Deserialize, serde::Serialize)]
pub struct KeyAsk {
    /// Seconds from the start.
    pub t: f64,
    /// neutral, happiness, sadness, surprise, fear, anger, disgust.
    pub expression: String,
    /// 0..1.
    pub intensity: f64,
    /// linear, smooth, hold.
    #[serde(default)]
    pub ease: String,
}

/// The message's expression timeline from key frames (none: the timeline is removed); a new
/// version.
pub async fn set_keys(store: &Store, who: &Who, id: i64, keys: &[KeyAsk]) -> Result<i64> {
    let m = message(store, id).await?;
    let mut file = tracks::Message::from_json(&m.tracks).map_err(|e| anyhow::anyhow!("{e}"))?;
    if keys.len() > 200 {
        return Err(Error::Invalid("At most 200 key frames.".into()));
    }
    let mut out = Vec::new();
    for (i, k) in keys.iter().enumerate() {
        let n = i + 1;
        if !(k.t.is_finite() && k.t >= 0.0 && k.t <= m.duration + 0.5) {
            return Err(Error::Invalid(format!(
                "Key {n}: the time must be between 0 and {:.1} s (the message's length).",
                m.duration
            )));
        }
        if !(k.intensity.is_finite() && (0.0..=1.0).contains(&k.intensity)) {
            return Err(Error::Invalid(format!("Key {n}: the intensity is 0 to 1.")));
        }
        let e: facerig::ExpressionSpec = format!("{}:{}", k.expression.trim(), k.intensity)
            .parse()
            .map_err(|e| Error::Invalid(format!("Key {n}: {e}")))?;
        let ease = match k.ease.trim() {
            "" | "smooth" => Ease::Smooth,
            "linear" => Ease::Linear,
            "hold" => Ease::Hold,
            other => {
                return Err(Error::Invalid(format!(
                    "Key {n}: `{other}` is not linear, smooth or hold."
                )))
            }
        };
        let mut mix = BTreeMap::new();
        if e.expression != facerig::Expression::Neutral && e.intensity > 0.0 {
            mix.insert(e.expression.name().to_lowercase(), e.intensity);
        }
        out.push(ExpressionKey { t: k.t, mix, ease });
    }
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    file.expression = (!out.is_empty()).then_some(ExpressionTrack::Keys { keys: out });
    file.check_size()
        .map_err(|e| Error::Invalid(e.to_string()))?;
    let json = serde_json::to_string_pretty(&file).map_err(anyhow::Error::from)?;
    let version = store
        .set_message_tracks(id, &json)
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no message {id}.")))?;
    store
        .audit(
            &who.actor,
            "message.keys",
            &id.to_string(),
            &format!("{} keys → version {version}", keys.len()),
            &who.address,
        )
        .await?;
    Ok(version)
}

/// The presets: "smile at the end", "surprised start".
pub fn preset(name: &str, duration: f64) -> Option<Vec<KeyAsk>> {
    let k = |t: f64, e: &str, i: f64| KeyAsk {
        t: t.clamp(0.0, duration),
        expression: e.into(),
        intensity: i,
        ease: "smooth".into(),
    };
    Some(match name {
        "smile-at-the-end" => vec![
            k(0.0, "neutral", 0.0),
            k((duration - 1.2).max(0.0), "neutral", 0.0),
            k((duration - 0.3).max(0.0), "happiness", 0.85),
        ],
        "surprised-start" => vec![
            k(0.0, "surprise", 0.9),
            k(0.5, "surprise", 0.9),
            k(1.3, "neutral", 0.0),
        ],
        _ => return None,
    })
}

/// The key frames of a message as the editor lists them.
pub fn keys_of(m: &MessageAdminRow) -> Vec<KeyAsk> {
    let Ok(file) = tracks::Message::from_json(&m.tracks) else {
        return Vec::new();
    };
    match file.expression {
        Some(ExpressionTrack::Keys { keys }) => keys
            .iter()
            .map(|k| {
                let (e, i) = k
                    .mix
                    .iter()
                    .max_by(|a, b| a.1.total_cmp(b.1))
                    .map_or(("neutral".to_string(), 0.0), |(e, i)| (e.clone(), *i));
                KeyAsk {
                    t: k.t,
                    expression: e,
                    intensity: i,
                    ease: match k.ease {
                        Ease::Linear => "linear",
                        Ease::Smooth => "smooth",
                        Ease::Hold => "hold",
                    }
                    .into(),
                }
            })
            .collect(),
        _ => Vec::new(),
    }
}

/// Publish (draft → published) or retire (any → retired), or back to draft.
pub async fn set_state(store: &Store, who: &Who, id: i64, to: MessageState) -> Result<()> {
    let m = message(store, id).await?;
    let from: &[MessageState] = match to {
        MessageState::Published => &[MessageState::Draft, MessageState::Retired],
        MessageState::Retired => &[MessageState::Draft, MessageState::Published],
        MessageState::Draft => &[MessageState::Published, MessageState::Retired],
    };
    if !store.set_message_state(id, to, from).await? {
        return Err(Error::Conflict(format!(
            "It is {}; that cannot become {to}.",
            m.state
        )));
    }
    store
        .audit(
            &who.actor,
            &format!("message.{to}"),
            &id.to_string(),
            &m.text,
            &who.address,
        )
        .await?;
    Ok(())
}

/// A preview movie of a message (any state) with a character: the render through the queue.
pub async fn preview(
    store: &Store,
    jobs: &Jobs,
    who: &Who,
    id: i64,
    character: i64,
) -> Result<i64> {
    let m = store
        .message(id)
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no message {id}.")))?;
    let c = store
        .character(character)
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no character {character}.")))?;
    let r = store.ensure_render(&c, &m, RenderFormat::Mobile, 8).await?;
    store
        .audit(
            &who.actor,
            "message.preview",
            &id.to_string(),
            &format!("with character {character}: render {}", r.id),
            &who.address,
        )
        .await?;
    jobs.kick();
    Ok(r.id)
}

/// Group a message with another as the same greeting in another language.
pub async fn group(store: &Store, who: &Who, id: i64, with: i64) -> Result<()> {
    let a = message(store, id).await?;
    let b = message(store, with).await?;
    if a.lang == b.lang {
        return Err(Error::Invalid(format!(
            "Both are in `{}`: a translation is in another language.",
            a.lang
        )));
    }
    store.group_messages(id, with).await?;
    store
        .audit(
            &who.actor,
            "message.group",
            &id.to_string(),
            &format!("with {with}"),
            &who.address,
        )
        .await?;
    Ok(())
}

/// A category's thumbnail rendered from one of its messages with a chosen character (through
/// the render queue; the public list shows it once it is done).
pub async fn category_thumb(
    store: &Store,
    jobs: &Jobs,
    who: &Who,
    category: i64,
    message_id: i64,
    character: i64,
) -> Result<i64> {
    let m = store
        .message(message_id)
        .await?
        .ok_or_else(|| Error::Invalid(format!("There is no message {message_id}.")))?;
    let in_it = store
        .all_categories()
        .await?
        .into_iter()
        .any(|c| c.id == category && c.slug == m.category);
    if !in_it {
        return Err(Error::Invalid(
            "That message is not in this category.".into(),
        ));
    }
    let c = store
        .character(character)
        .await?
        .ok_or_else(|| Error::Invalid(format!("There is no character {character}.")))?;
    let r = store.ensure_render(&c, &m, RenderFormat::Thumb, 6).await?;
    store.set_category_thumb(category, r.id).await?;
    jobs.kick();
    store
        .audit(
            &who.actor,
            "category.thumb",
            &category.to_string(),
            &format!("message {message_id}, character {character}"),
            &who.address,
        )
        .await?;
    Ok(r.id)
}
