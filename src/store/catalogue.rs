//! Categories, languages, messages and characters: the catalogue visitors browse. Only
//! `published` messages and characters are listed; greetings keep whatever they were made with.

use super::{now, Store};
use crate::domain::{CharacterState, HeadSource, MessageState};
use serde::Serialize;

/// A greeting category.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct Category {
    /// Row id.
    pub id: i64,
    /// URL slug.
    pub slug: String,
    /// Display title.
    pub title: String,
    /// One line about it.
    pub blurb: String,
    /// Published messages in it.
    pub messages: i64,
    /// Animated thumbnail, when rendered.
    pub thumb_key: Option<String>,
}

/// A language with messages.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct Language {
    /// Code (`en`, `yue`, …).
    pub code: String,
    /// Display name.
    pub name: String,
}

/// A character: a row that points at its head.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct CharacterRow {
    /// Row id.
    pub id: i64,
    /// Cast id (`ada`).
    pub slug: String,
    /// Display name.
    pub name: String,
    /// Bumped whenever the head or its landmarks change.
    pub version: i64,
    /// Triangles.
    pub triangles: i64,
    /// Portrait, when rendered.
    pub poster_key: Option<String>,
    /// Where the head comes from.
    #[serde(skip)]
    #[sqlx(try_from = "String")]
    pub head_source: HeadSource,
    /// Landmarks JSON (none: a built-in head's own).
    #[serde(skip)]
    pub landmarks: Option<String>,
    /// Life cycle.
    #[sqlx(try_from = "String")]
    pub state: CharacterState,
    /// Part kinds corrected by an admin (JSON; uploaded heads only).
    #[serde(skip)]
    pub corrections: String,
}

/// A message.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct MessageRow {
    /// Row id.
    pub id: i64,
    /// Slug.
    pub slug: String,
    /// Category slug.
    pub category: String,
    /// Language code.
    pub lang: String,
    /// Text as shown.
    pub text: String,
    /// Seconds.
    pub duration: f64,
    /// Voice WAV media key.
    #[serde(skip)]
    pub voice_key: String,
    /// Message file JSON.
    #[serde(skip)]
    pub tracks: String,
    /// Life cycle.
    #[sqlx(try_from = "String")]
    pub state: MessageState,
    /// Bumped on every edit.
    pub version: i64,
}

/// One message to insert.
#[derive(Debug, Clone)]
pub struct NewMessage {
    /// Slug.
    pub slug: String,
    /// Category slug.
    pub category: String,
    /// Language code and its display name.
    pub lang: (String, String),
    /// Text.
    pub text: String,
    /// Seconds.
    pub duration: f64,
    /// Voice media key (already stored).
    pub voice_key: String,
    /// The message file JSON.
    pub tracks: String,
}

/// One character to insert.
#[derive(Debug, Clone)]
pub struct NewCharacter {
    /// Slug.
    pub slug: String,
    /// Display name.
    pub name: String,
    /// Its head.
    pub head_source: HeadSource,
    /// Landmarks JSON, if not the generator's own.
    pub landmarks: Option<String>,
    /// Triangles.
    pub triangles: i64,
}

/// A whole catalogue, inserted in one transaction.
#[derive(Debug, Clone, Default)]
pub struct Seed {
    /// (slug, title, blurb) in display order.
    pub categories: Vec<(String, String, String)>,
    /// The cast.
    pub characters: Vec<NewCharacter>,
    /// The messages.
    pub messages: Vec<NewMessage>,
}

const MESSAGE_COLS: &str = "m.id, m.slug, c.slug AS category, m.lang, m.text, m.duration, m.voice_key, m.tracks, m.state, m.version";
const CHARACTER_COLS: &str = "c.id, c.slug, c.name, c.version, c.triangles, c.head_source, c.landmarks, c.state, c.corrections,
    COALESCE(c.poster_key, (SELECT r.poster_key FROM renders r JOIN jobs j ON j.id = r.job_id
      WHERE r.character_id = c.id AND r.format = 'thumb' AND j.state = 'done' ORDER BY r.id LIMIT 1)) AS poster_key";

impl Store {
    /// Insert a seed catalogue into an empty database, all or nothing. Returns false (and
    /// changes nothing) when the catalogue is not empty, e.g. another process loaded it first.
    pub async fn seed_catalogue(&self, seed: &Seed) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        // A write first: it takes SQLite's write lock, so two processes starting on one
        // empty file cannot both see it empty.
        sqlx::query(
            "INSERT OR IGNORE INTO settings (key, value) VALUES ('catalogue_seeded_at', ?)",
        )
        .bind(now().to_string())
        .execute(&mut *tx)
        .await?;
        let n: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM categories")
            .fetch_one(&mut *tx)
            .await?;
        if n > 0 {
            tx.rollback().await?;
            return Ok(false);
        }
        for (i, (slug, title, blurb)) in seed.categories.iter().enumerate() {
            sqlx::query(
                "INSERT INTO categories (slug, title, blurb, position) VALUES (?, ?, ?, ?)",
            )
            .bind(slug)
            .bind(title)
            .bind(blurb)
            .bind(i as i64)
            .execute(&mut *tx)
            .await?;
        }
        for c in &seed.characters {
            sqlx::query(
                "INSERT INTO characters (slug, name, triangles, head_source, landmarks, state, created_at)
                 VALUES (?, ?, ?, ?, ?, 'published', ?)",
            )
            .bind(&c.slug)
            .bind(&c.name)
            .bind(c.triangles)
            .bind(c.head_source.to_string())
            .bind(&c.landmarks)
            .bind(now())
            .execute(&mut *tx)
            .await?;
        }
        for m in &seed.messages {
            insert_message(&mut tx, m).await?;
        }
        tx.commit().await?;
        Ok(true)
    }

    /// Add a published message (its language too, if new).
    pub async fn add_message(&self, m: &NewMessage) -> anyhow::Result<i64> {
        let mut tx = self.write_tx().await?;
        let id = insert_message(&mut tx, m).await?;
        tx.commit().await?;
        Ok(id)
    }

    /// Categories in order, with message counts and thumbnails.
    pub async fn categories(&self) -> anyhow::Result<Vec<Category>> {
        self.categories_where(None).await
    }

    /// One category.
    pub async fn category(&self, slug: &str) -> anyhow::Result<Option<Category>> {
        Ok(self.categories_where(Some(slug)).await?.into_iter().next())
    }

    async fn categories_where(&self, slug: Option<&str>) -> anyhow::Result<Vec<Category>> {
        Ok(sqlx::query_as(
            "SELECT c.id, c.slug, c.title, c.blurb,
                    (SELECT COUNT(*) FROM messages m WHERE m.category_id = c.id AND m.state = 'published') AS messages,
                    COALESCE(
                      c.thumb_upload_key,
                      (SELECT r.gif_key FROM renders r JOIN jobs j ON j.id = r.job_id
                        WHERE r.id = c.thumb_render_id AND j.state = 'done'),
                      (SELECT r.gif_key FROM renders r JOIN jobs j ON j.id = r.job_id JOIN messages m ON m.id = r.message_id
                        WHERE m.category_id = c.id AND r.format = 'thumb' AND j.state = 'done'
                        ORDER BY r.id LIMIT 1)) AS thumb_key
             FROM categories c WHERE c.hidden = 0 AND (?1 IS NULL OR c.slug = ?1) ORDER BY c.position, c.id",
        )
        .bind(slug)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Languages that have published messages.
    pub async fn languages(&self) -> anyhow::Result<Vec<Language>> {
        Ok(sqlx::query_as(
            "SELECT code, name FROM languages
             WHERE code IN (SELECT lang FROM messages WHERE state = 'published') ORDER BY name",
        )
        .fetch_all(&self.pool)
        .await?)
    }

    /// Published messages, optionally of one category and/or language.
    pub async fn messages(
        &self,
        category: Option<&str>,
        lang: Option<&str>,
    ) -> anyhow::Result<Vec<MessageRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {MESSAGE_COLS}
             FROM messages m JOIN categories c ON c.id = m.category_id
             WHERE m.state = 'published' AND c.hidden = 0 AND (?1 IS NULL OR c.slug = ?1) AND (?2 IS NULL OR m.lang = ?2)
             ORDER BY c.position, m.id"
        ))
        .bind(category)
        .bind(lang)
        .fetch_all(&self.pool)
        .await?)
    }

    /// One message, in any state.
    pub async fn message(&self, id: i64) -> anyhow::Result<Option<MessageRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {MESSAGE_COLS} FROM messages m JOIN categories c ON c.id = m.category_id WHERE m.id = ?"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// The gallery: published characters.
    pub async fn characters(&self) -> anyhow::Result<Vec<CharacterRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {CHARACTER_COLS} FROM characters c WHERE c.state = 'published' ORDER BY c.id"
        ))
        .fetch_all(&self.pool)
        .await?)
    }

    /// One character, in any state.
    pub async fn character(&self, id: i64) -> anyhow::Result<Option<CharacterRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {CHARACTER_COLS} FROM characters c WHERE c.id = ?"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Point a character at a new head or new landmarks: its version goes up, so renders
    /// made from the old head are not reused and cached heads are reloaded.
    pub async fn update_character_head(
        &self,
        id: i64,
        head: &HeadSource,
        landmarks: Option<&str>,
        triangles: i64,
    ) -> anyhow::Result<i64> {
        Ok(sqlx::query_scalar(
            "UPDATE characters SET head_source = ?, landmarks = ?, triangles = ?, version = version + 1
             WHERE id = ? RETURNING version",
        )
        .bind(head.to_string())
        .bind(landmarks)
        .bind(triangles)
        .bind(id)
        .fetch_one(&self.pool)
        .await?)
    }
}

/// A published message and its language (if new), inside the caller's transaction.
async fn insert_message(conn: &mut sqlx::SqliteConnection, m: &NewMessage) -> anyhow::Result<i64> {
    sqlx::query("INSERT OR IGNORE INTO languages (code, name) VALUES (?, ?)")
        .bind(&m.lang.0)
        .bind(&m.lang.1)
        .execute(&mut *conn)
        .await?;
    Ok(sqlx::query_scalar(
        "INSERT INTO messages (slug, category_id, lang, text, duration, voice_key, tracks, state, version, created_at)
         VALUES (?, (SELECT id FROM categories WHERE slug = ?), ?, ?, ?, ?, ?, 'published', 1, ?) RETURNING id",
    )
    .bind(&m.slug)
    .bind(&m.category)
    .bind(&m.lang.0)
    .bind(&m.text)
    .bind(m.duration)
    .bind(&m.voice_key)
    .bind(&m.tracks)
    .bind(now())
    .fetch_one(&mut *conn)
    .await?)
}
