//! Everything the service knows, in SQLite through sqlx (schema in `migrations/`), plus the
//! content-addressed media files under `<data>/media` (temp file + rename: a half-written file
//! is never served).

pub mod deliveries;

use anyhow::Context;
use serde::Serialize;
use sha2::{Digest, Sha256};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::SqlitePool;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

/// Bumped when the renderer's output changes, so old cached renders are not reused.
/// 2: levels of detail by picture size and per-vertex lighting of matte surfaces.
pub const RENDERER_VERSION: u32 = 2;

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");

/// Seconds since the epoch.
pub fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0)
}

/// Hex SHA-256.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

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
    /// Messages in it.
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

/// A character in the gallery.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct CharacterRow {
    /// Row id.
    pub id: i64,
    /// Cast id (`ada`).
    pub slug: String,
    /// Display name.
    pub name: String,
    /// Mesh version.
    pub version: i64,
    /// Triangles.
    pub triangles: i64,
    /// Portrait, when rendered.
    pub poster_key: Option<String>,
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
}

/// A render job and its outputs.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct RenderRow {
    /// Row id.
    pub id: i64,
    /// Content key.
    pub content_key: String,
    /// Message.
    pub message_id: i64,
    /// Character.
    pub character_id: i64,
    /// pc, mobile or thumb.
    pub format: String,
    /// queued, rendering, done, failed.
    pub state: String,
    /// 0..1.
    pub progress: f64,
    /// Tries so far.
    pub attempts: i64,
    /// Why it failed.
    pub error: Option<String>,
    /// MP4.
    pub mp4_key: Option<String>,
    /// GIF.
    pub gif_key: Option<String>,
    /// Poster PNG.
    pub poster_key: Option<String>,
}

/// A greeting.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct GreetingRow {
    /// Public id (random).
    pub id: String,
    /// Share token (random, 128 bits).
    pub token: String,
    /// Message.
    pub message_id: i64,
    /// Character.
    pub character_id: i64,
    /// pc or mobile.
    pub format: String,
    /// Its render.
    pub render_id: i64,
    /// From.
    pub sender_name: Option<String>,
    /// To.
    pub recipient_name: Option<String>,
}

const GREETING_COLS: &str =
    "id, token, message_id, character_id, format, render_id, sender_name, recipient_name";

/// The database and the media directory.
#[derive(Debug, Clone)]
pub struct Store {
    /// Connection pool.
    pub pool: SqlitePool,
    media_dir: PathBuf,
}

pub(crate) fn random_hex(bytes: usize) -> String {
    let mut s = String::new();
    while s.len() < bytes * 2 {
        s.push_str(&uuid::Uuid::new_v4().simple().to_string());
    }
    s.truncate(bytes * 2);
    s
}

impl Store {
    /// Open (creating) the database in WAL mode and run the migrations.
    pub async fn open(url: &str, data_dir: &Path) -> anyhow::Result<Self> {
        std::fs::create_dir_all(data_dir)
            .with_context(|| format!("creating the data directory {}", data_dir.display()))?;
        let media_dir = data_dir.join("media");
        std::fs::create_dir_all(&media_dir)?;
        let opts = SqliteConnectOptions::from_str(url)
            .with_context(|| format!("bad database URL `{url}`"))?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true);
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .connect_with(opts)
            .await
            .with_context(|| format!("opening the database {url}"))?;
        MIGRATOR.run(&pool).await.context("running migrations")?;
        Ok(Self { pool, media_dir })
    }

    /// Where a media file lives.
    pub fn media_path(&self, key: &str) -> PathBuf {
        self.media_dir.join(&key[..2.min(key.len())]).join(key)
    }

    /// Store bytes under their hash (idempotent).
    pub async fn put_media(&self, bytes: &[u8], mime: &str) -> anyhow::Result<String> {
        let key = format!("{}.{}", sha256_hex(bytes), ext_of(mime));
        let path = self.media_path(&key);
        if !path.exists() {
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir)?;
            }
            crate::atomic::write(&path, bytes)?;
        }
        sqlx::query(
            "INSERT OR IGNORE INTO media (key, mime, bytes, created_at) VALUES (?, ?, ?, ?)",
        )
        .bind(&key)
        .bind(mime)
        .bind(bytes.len() as i64)
        .bind(now())
        .execute(&self.pool)
        .await?;
        Ok(key)
    }

    /// Whether the catalogue is empty (a fresh database).
    pub async fn is_empty(&self) -> anyhow::Result<bool> {
        let n: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM categories")
            .fetch_one(&self.pool)
            .await?;
        Ok(n == 0)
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
                    (SELECT COUNT(*) FROM messages m WHERE m.category_id = c.id) AS messages,
                    (SELECT r.gif_key FROM renders r JOIN messages m ON m.id = r.message_id
                      WHERE m.category_id = c.id AND r.format = 'thumb' AND r.state = 'done'
                      ORDER BY r.id LIMIT 1) AS thumb_key
             FROM categories c WHERE (?1 IS NULL OR c.slug = ?1) ORDER BY c.position, c.id",
        )
        .bind(slug)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Languages that have messages.
    pub async fn languages(&self) -> anyhow::Result<Vec<Language>> {
        Ok(sqlx::query_as(
            "SELECT code, name FROM languages WHERE code IN (SELECT lang FROM messages) ORDER BY name",
        )
        .fetch_all(&self.pool)
        .await?)
    }

    /// Messages, optionally of one category and/or language.
    pub async fn messages(
        &self,
        category: Option<&str>,
        lang: Option<&str>,
    ) -> anyhow::Result<Vec<MessageRow>> {
        Ok(sqlx::query_as(
            "SELECT m.id, m.slug, c.slug AS category, m.lang, m.text, m.duration, m.voice_key, m.tracks
             FROM messages m JOIN categories c ON c.id = m.category_id
             WHERE (?1 IS NULL OR c.slug = ?1) AND (?2 IS NULL OR m.lang = ?2)
             ORDER BY c.position, m.id",
        )
        .bind(category)
        .bind(lang)
        .fetch_all(&self.pool)
        .await?)
    }

    /// One message.
    pub async fn message(&self, id: i64) -> anyhow::Result<Option<MessageRow>> {
        Ok(sqlx::query_as(
            "SELECT m.id, m.slug, c.slug AS category, m.lang, m.text, m.duration, m.voice_key, m.tracks
             FROM messages m JOIN categories c ON c.id = m.category_id WHERE m.id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// The gallery.
    pub async fn characters(&self) -> anyhow::Result<Vec<CharacterRow>> {
        self.characters_where(None).await
    }

    /// One character.
    pub async fn character(&self, id: i64) -> anyhow::Result<Option<CharacterRow>> {
        Ok(self.characters_where(Some(id)).await?.into_iter().next())
    }

    /// Characters with their portrait: the stored one, else the first finished thumbnail.
    async fn characters_where(&self, id: Option<i64>) -> anyhow::Result<Vec<CharacterRow>> {
        Ok(sqlx::query_as(
            "SELECT c.id, c.slug, c.name, c.version, c.triangles,
                    COALESCE(c.poster_key, (SELECT r.poster_key FROM renders r WHERE r.character_id = c.id
                      AND r.format = 'thumb' AND r.state = 'done' ORDER BY r.id LIMIT 1)) AS poster_key
             FROM characters c WHERE (?1 IS NULL OR c.id = ?1) ORDER BY c.id",
        )
        .bind(id)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Insert a category (demo loading).
    pub async fn add_category(
        &self,
        slug: &str,
        title: &str,
        blurb: &str,
        pos: i64,
    ) -> anyhow::Result<i64> {
        Ok(sqlx::query_scalar(
            "INSERT INTO categories (slug, title, blurb, position) VALUES (?, ?, ?, ?) RETURNING id",
        )
        .bind(slug)
        .bind(title)
        .bind(blurb)
        .bind(pos)
        .fetch_one(&self.pool)
        .await?)
    }

    /// Insert a language if new.
    pub async fn add_language(&self, code: &str, name: &str) -> anyhow::Result<()> {
        sqlx::query("INSERT OR IGNORE INTO languages (code, name) VALUES (?, ?)")
            .bind(code)
            .bind(name)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Insert a character.
    pub async fn add_character(
        &self,
        slug: &str,
        name: &str,
        triangles: i64,
    ) -> anyhow::Result<i64> {
        Ok(sqlx::query_scalar(
            "INSERT INTO characters (slug, name, triangles, created_at) VALUES (?, ?, ?, ?) RETURNING id",
        )
        .bind(slug)
        .bind(name)
        .bind(triangles)
        .bind(now())
        .fetch_one(&self.pool)
        .await?)
    }

    /// Insert a message.
    #[allow(clippy::too_many_arguments)]
    pub async fn add_message(
        &self,
        slug: &str,
        category_id: i64,
        lang: &str,
        text: &str,
        duration: f64,
        voice_key: &str,
        tracks: &str,
    ) -> anyhow::Result<i64> {
        Ok(sqlx::query_scalar(
            "INSERT INTO messages (slug, category_id, lang, text, duration, voice_key, tracks, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
        )
        .bind(slug)
        .bind(category_id)
        .bind(lang)
        .bind(text)
        .bind(duration)
        .bind(voice_key)
        .bind(tracks)
        .bind(now())
        .fetch_one(&self.pool)
        .await?)
    }

    /// The content key of a render: identical requests share one render.
    pub fn content_key(c: &CharacterRow, m: &MessageRow, format: &str) -> String {
        let tracks = sha256_hex(m.tracks.as_bytes());
        sha256_hex(
            format!(
                "facegreet-render/{RENDERER_VERSION}/{}/{}/{tracks}/{}/{format}",
                c.slug, c.version, m.voice_key
            )
            .as_bytes(),
        )
    }

    /// The render for (character, message, format): the existing one, or a new queued one.
    pub async fn ensure_render(
        &self,
        c: &CharacterRow,
        m: &MessageRow,
        format: &str,
        priority: i64,
    ) -> anyhow::Result<RenderRow> {
        let key = Self::content_key(c, m, format);
        let t = now();
        sqlx::query(
            "INSERT OR IGNORE INTO renders (content_key, message_id, character_id, format, state, priority, created_at, updated_at)
             VALUES (?, ?, ?, ?, 'queued', ?, ?, ?)",
        )
        .bind(&key)
        .bind(m.id)
        .bind(c.id)
        .bind(format)
        .bind(priority)
        .bind(t)
        .bind(t)
        .execute(&self.pool)
        .await?;
        Ok(
            sqlx::query_as("SELECT * FROM renders WHERE content_key = ?")
                .bind(&key)
                .fetch_one(&self.pool)
                .await?,
        )
    }

    /// Create a greeting (and its render if new).
    pub async fn create_greeting(
        &self,
        c: &CharacterRow,
        m: &MessageRow,
        format: &str,
        sender: Option<&str>,
        recipient: Option<&str>,
    ) -> anyhow::Result<(GreetingRow, RenderRow)> {
        let r = self.ensure_render(c, m, format, 10).await?;
        let id = random_hex(8);
        let token = random_hex(16);
        sqlx::query(
            "INSERT INTO greetings (id, token, message_id, character_id, format, render_id, sender_name, recipient_name, created_at)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(&id)
        .bind(&token)
        .bind(m.id)
        .bind(c.id)
        .bind(format)
        .bind(r.id)
        .bind(sender)
        .bind(recipient)
        .bind(now())
        .execute(&self.pool)
        .await?;
        let g = self.greeting(&id).await?.context("greeting vanished")?;
        Ok((g, r))
    }

    /// A greeting by id.
    pub async fn greeting(&self, id: &str) -> anyhow::Result<Option<GreetingRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {GREETING_COLS} FROM greetings WHERE id = ?"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// A greeting by share token.
    pub async fn greeting_by_token(&self, token: &str) -> anyhow::Result<Option<GreetingRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {GREETING_COLS} FROM greetings WHERE token = ?"
        ))
        .bind(token)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// A render by id.
    pub async fn render(&self, id: i64) -> anyhow::Result<Option<RenderRow>> {
        Ok(sqlx::query_as("SELECT * FROM renders WHERE id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?)
    }

    /// Take the next queued render (highest priority, oldest first) and mark it rendering.
    pub async fn claim(&self) -> anyhow::Result<Option<RenderRow>> {
        Ok(sqlx::query_as(
            "UPDATE renders SET state = 'rendering', attempts = attempts + 1, progress = 0, error = NULL, updated_at = ?
             WHERE id = (SELECT id FROM renders WHERE state = 'queued' ORDER BY priority DESC, id LIMIT 1)
             RETURNING *",
        )
        .bind(now())
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Record progress.
    pub async fn set_progress(&self, id: i64, p: f64) -> anyhow::Result<()> {
        sqlx::query(
            "UPDATE renders SET progress = ?, updated_at = ? WHERE id = ? AND state = 'rendering'",
        )
        .bind(p.clamp(0.0, 1.0))
        .bind(now())
        .bind(id)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Record outputs.
    pub async fn finish(
        &self,
        id: i64,
        mp4: Option<&str>,
        gif: Option<&str>,
        poster: Option<&str>,
    ) -> anyhow::Result<()> {
        sqlx::query("UPDATE renders SET state = 'done', progress = 1, mp4_key = ?, gif_key = ?, poster_key = ?, error = NULL, updated_at = ? WHERE id = ?")
            .bind(mp4)
            .bind(gif)
            .bind(poster)
            .bind(now())
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Record a failure with its reason.
    pub async fn fail(&self, id: i64, error: &str) -> anyhow::Result<()> {
        sqlx::query("UPDATE renders SET state = 'failed', error = ?, updated_at = ? WHERE id = ?")
            .bind(error)
            .bind(now())
            .bind(id)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    /// Put a render back in the queue (interrupted by shutdown).
    pub async fn requeue(&self, id: i64) -> anyhow::Result<()> {
        sqlx::query(
            "UPDATE renders SET state = 'queued', progress = 0, updated_at = ? WHERE id = ?",
        )
        .bind(now())
        .bind(id)
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// After a crash or restart: renders left `rendering` go back to the queue.
    pub async fn requeue_interrupted(&self) -> anyhow::Result<u64> {
        Ok(sqlx::query("UPDATE renders SET state = 'queued', progress = 0, updated_at = ? WHERE state = 'rendering'")
            .bind(now())
            .execute(&self.pool)
            .await?
            .rows_affected())
    }

    /// Retry a failed render. Returns false if it is not failed.
    pub async fn retry(&self, id: i64) -> anyhow::Result<bool> {
        Ok(sqlx::query("UPDATE renders SET state = 'queued', error = NULL, progress = 0, updated_at = ? WHERE id = ? AND state = 'failed'")
            .bind(now())
            .bind(id)
            .execute(&self.pool)
            .await?
            .rows_affected()
            == 1)
    }
}

fn ext_of(mime: &str) -> &'static str {
    match mime {
        "video/mp4" => "mp4",
        "image/gif" => "gif",
        "image/png" => "png",
        "audio/wav" => "wav",
        _ => "bin",
    }
}
