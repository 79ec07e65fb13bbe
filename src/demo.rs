//! The demo catalogue loaded into an empty database: the built-in cast, the demo messages of
//! `assets/messages/` (with their voices) and the categories, plus thumbnail renders.

use crate::store::Store;
use anyhow::Context;
use facerig::tracks::Message;
use std::path::PathBuf;

/// (slug, title, blurb) in display order.
pub const CATEGORIES: [(&str, &str, &str); 7] = [
    ("birthday", "Birthday", "Another trip around the sun"),
    ("new-year", "New Year", "Fresh starts and fireworks"),
    ("thanks", "Thank you", "Say it with a smile"),
    ("love", "Love", "For the one you miss"),
    ("get-well", "Get well", "Warm wishes for a quick recovery"),
    (
        "congratulations",
        "Congratulations",
        "Big news deserves a big cheer",
    ),
    ("festive", "Festive", "Season's greetings"),
];

/// Language names for our codes.
pub fn language_name(code: &str) -> &str {
    match code {
        "en" => "English",
        "yue" => "Cantonese 粵語",
        "cmn" => "Mandarin 普通话",
        "es" => "Español",
        "fr" => "Français",
        "de" => "Deutsch",
        other => other,
    }
}

/// Where the demo assets are: `$FACEGREET_ASSETS`, `./assets`, the source tree, or the
/// Docker image's `/usr/local/share/facegreet/assets`.
pub fn assets_dir() -> Option<PathBuf> {
    let mut c = Vec::new();
    if let Ok(p) = std::env::var("FACEGREET_ASSETS") {
        c.push(PathBuf::from(p));
    }
    c.push(PathBuf::from("assets"));
    c.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets"));
    c.push(PathBuf::from("/usr/local/share/facegreet/assets"));
    c.into_iter().find(|p| p.join("messages").is_dir())
}

/// Load everything; returns the number of messages.
pub async fn load(store: &Store) -> anyhow::Result<usize> {
    for (i, (slug, title, blurb)) in CATEGORIES.iter().enumerate() {
        store.add_category(slug, title, blurb, i as i64).await?;
    }
    let mut chars = Vec::new();
    for c in facerig::characters::cast() {
        let mesh = facerig::characters::generate(&c).mesh;
        let id = store
            .add_character(c.id, c.name, mesh.triangle_count() as i64)
            .await?;
        chars.push(id);
    }
    let dir =
        assets_dir().context("demo assets (assets/messages) not found; set FACEGREET_ASSETS")?;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir.join("messages"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("message.json").exists())
        .collect();
    entries.sort();
    let cats = store.categories().await?;
    let mut n = 0;
    for p in entries {
        let text = std::fs::read_to_string(p.join("message.json"))?;
        let m = Message::from_json(&text).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
        let Some(cat) = cats.iter().find(|c| c.slug == m.category) else {
            tracing::warn!(
                "{}: unknown category `{}`, skipped",
                p.display(),
                m.category
            );
            continue;
        };
        let wav = std::fs::read(p.join(&m.voice))?;
        let voice = store.put_media(&wav, "audio/wav").await?;
        store.add_language(&m.lang, language_name(&m.lang)).await?;
        store
            .add_message(&m.id, cat.id, &m.lang, &m.text, m.duration, &voice, &text)
            .await?;
        n += 1;
    }
    Ok(n)
}

/// Queue thumbnails: one per category (first message, first character) and one portrait per
/// character. Low priority: visitors' greetings go first.
pub async fn queue_thumbnails(store: &Store) -> anyhow::Result<()> {
    let chars = store.characters().await?;
    let Some(first) = chars.first() else {
        return Ok(());
    };
    for c in store.categories().await? {
        if let Some(m) = store
            .messages(Some(&c.slug), Some("en"))
            .await?
            .into_iter()
            .next()
            .or(store
                .messages(Some(&c.slug), None)
                .await?
                .into_iter()
                .next())
        {
            store.ensure_render(first, &m, "thumb", 0).await?;
        }
    }
    if let Some(m) = store
        .messages(Some("birthday"), Some("en"))
        .await?
        .into_iter()
        .next()
    {
        for c in &chars {
            store.ensure_render(c, &m, "thumb", 1).await?;
        }
    }
    Ok(())
}
