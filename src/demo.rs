//! The demo catalogue loaded into an empty database: the built-in cast, the demo messages of
//! `assets/messages/` (with their voices) and the categories, plus thumbnail renders.

use crate::domain::{HeadSource, RenderFormat};
use crate::store::catalogue::{NewCharacter, NewMessage, Seed};
use crate::store::Store;
use anyhow::Context;
use std::path::PathBuf;
use tracks::Message;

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

/// Load the demo catalogue into an empty database, in one transaction (a crash half-way
/// leaves nothing). The cast is generated and the voices stored on the blocking pool. Returns
/// the number of messages, or `None` when the catalogue was already there.
pub async fn load(store: &Store) -> anyhow::Result<Option<usize>> {
    if !store.categories().await?.is_empty() {
        return Ok(None);
    }
    let media = std::sync::Arc::clone(store.media());
    let (seed, voices) = tokio::task::spawn_blocking(move || -> anyhow::Result<_> {
        let mut seed = Seed {
            categories: CATEGORIES
                .iter()
                .map(|(a, b, c)| (a.to_string(), b.to_string(), c.to_string()))
                .collect(),
            ..Seed::default()
        };
        // The human cast (MakeHuman-made, issue 12). The generated heads (ada, kofi, mei) are
        // retired from the demo: they stay for the CLI, the tests and databases that have them.
        for (id, name, _, _) in studio::cast::HUMANS {
            let (_, mesh, _) = studio::cast::load_mesh(id)?;
            seed.characters.push(NewCharacter {
                slug: id.to_string(),
                name: name.to_string(),
                head_source: HeadSource::Builtin(id.to_string()),
                landmarks: None,
                triangles: mesh.triangle_count() as i64,
            });
        }
        let dir = assets_dir()
            .context("demo assets (assets/messages) not found; set FACEGREET_ASSETS")?;
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir.join("messages"))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("message.json").exists())
            .collect();
        entries.sort();
        let mut voices = Vec::new();
        for p in entries {
            let text = std::fs::read_to_string(p.join("message.json"))?;
            let m =
                Message::from_json(&text).map_err(|e| anyhow::anyhow!("{}: {e}", p.display()))?;
            if !CATEGORIES.iter().any(|c| c.0 == m.category) {
                tracing::warn!(
                    "{}: unknown category `{}`, skipped",
                    p.display(),
                    m.category
                );
                continue;
            }
            let wav = std::fs::read(p.join(&m.voice))?;
            let (voice_key, len) = media.put_bytes(&wav, "wav")?;
            voices.push((voice_key.clone(), len));
            seed.messages.push(NewMessage {
                slug: m.id.clone(),
                category: m.category.clone(),
                lang: (m.lang.clone(), language_name(&m.lang).to_string()),
                text: m.text.clone(),
                duration: m.duration,
                voice_key,
                tracks: text,
            });
        }
        Ok((seed, voices))
    })
    .await??;
    store.record_media(&voices, "audio/wav").await?;
    let n = seed.messages.len();
    Ok(store.seed_catalogue(&seed).await?.then_some(n))
}

/// Queue thumbnails: one per category (first message, first character) and one portrait per
/// character. Low priority: visitors' greetings go first.
pub async fn queue_thumbnails(store: &Store) -> anyhow::Result<()> {
    let chars = store.characters().await?;
    if chars.is_empty() {
        return Ok(());
    }
    // Each category its own face, in turn.
    for (i, c) in store.categories().await?.into_iter().enumerate() {
        let who = &chars[i % chars.len()];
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
            store.ensure_render(who, &m, RenderFormat::Thumb, 0).await?;
        }
    }
    if let Some(m) = store
        .messages(Some("birthday"), Some("en"))
        .await?
        .into_iter()
        .next()
    {
        for c in &chars {
            store.ensure_render(c, &m, RenderFormat::Thumb, 1).await?;
        }
    }
    Ok(())
}
