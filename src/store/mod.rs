//! Everything the service keeps: SQLite through sqlx (schema in `migrations/`, the pool private
//! to this module), and media files behind [`media::MediaStore`]. One module per table group:
//! `catalogue` (categories, languages, messages, characters), `greetings` (greetings and
//! renders), `jobs` (the queue with leases), `deliveries` (the outbox, limits, settings),
//! `media` (files and their garbage collection).

pub mod admins;
pub mod analyses;
pub mod catalogue;
pub mod deliveries;
pub mod editorial;
pub mod greetings;
pub mod jobs;
pub mod media;
pub mod uploads;

pub use catalogue::{Category, CharacterRow, Language, MessageRow};
pub use greetings::{GreetingRow, RenderRow};
pub use jobs::JobRow;

use anyhow::Context;
use media::{LocalMedia, MediaStore};
use sha2::{Digest, Sha256};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::SqlitePool;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;

/// Bumped when the renderer's output changes, so old cached renders are not reused.
/// 2: levels of detail by picture size and per-vertex lighting of matte surfaces.
pub const RENDERER_VERSION: u32 = 2;

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");

/// Seconds since the epoch.
pub fn now() -> i64 {
    now_ms() / 1000
}

/// Milliseconds since the epoch (leases).
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}

/// Hex SHA-256.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex(&Sha256::digest(bytes))
}

pub(crate) fn hex(d: &[u8]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// `bytes` random bytes as hex (v4 UUIDs: the OS's randomness).
pub fn random_hex(bytes: usize) -> String {
    let mut s = String::new();
    while s.len() < bytes * 2 {
        s.push_str(&uuid::Uuid::new_v4().simple().to_string());
    }
    s.truncate(bytes * 2);
    s
}

/// The database and the media files.
#[derive(Clone)]
pub struct Store {
    pool: SqlitePool,
    media: Arc<dyn MediaStore>,
}

impl std::fmt::Debug for Store {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Store").finish_non_exhaustive()
    }
}

impl Store {
    /// Open (creating) the database in WAL mode, run the migrations, media under
    /// `<data_dir>/media`.
    pub async fn open(url: &str, data_dir: &Path) -> anyhow::Result<Self> {
        let dir = data_dir.to_path_buf();
        let media = tokio::task::spawn_blocking(move || {
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("creating the data directory {}", dir.display()))?;
            LocalMedia::open(dir.join("media"), dir.join("tmp"))
        })
        .await??;
        let opts = SqliteConnectOptions::from_str(url)
            .with_context(|| format!("bad database URL `{url}`"))?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true);
        // Migrations that rebuild a table need foreign keys off (SQLite allows the switch only
        // outside a transaction, and sqlx runs each migration in one): a connection of their
        // own, and a full foreign key check afterwards.
        {
            use sqlx::Connection;
            let mut conn = sqlx::SqliteConnection::connect_with(&opts.clone().foreign_keys(false))
                .await
                .with_context(|| format!("opening the database {url}"))?;
            MIGRATOR
                .run(&mut conn)
                .await
                .context("running migrations")?;
            let broken: Vec<(String, i64, String)> =
                sqlx::query_as("SELECT \"table\", rowid, parent FROM pragma_foreign_key_check")
                    .fetch_all(&mut conn)
                    .await?;
            if let Some((t, row, parent)) = broken.first() {
                anyhow::bail!(
                    "after migrating, {} rows point nowhere (first: {t} row {row} -> {parent})",
                    broken.len()
                );
            }
            conn.close().await?;
        }
        let pool = SqlitePoolOptions::new()
            .max_connections(8)
            .connect_with(opts)
            .await
            .with_context(|| format!("opening the database {url}"))?;
        Ok(Self {
            pool,
            media: Arc::new(media),
        })
    }

    /// The media files.
    pub fn media(&self) -> &Arc<dyn MediaStore> {
        &self.media
    }

    /// Where a media file lives on this machine (served with `Range`).
    /// A transaction that writes, begun `IMMEDIATE`: it takes the write lock at its start
    /// and waits its turn under the busy timeout. A deferred one that reads first and then
    /// writes fails at once with SQLITE_BUSY_SNAPSHOT (517, "database is locked") when another
    /// connection wrote in between, which the busy timeout cannot help: a category rename
    /// answered 500 while a render's heartbeat wrote (CI on a loaded 2-core machine).
    pub(crate) async fn write_tx(&self) -> sqlx::Result<sqlx::Transaction<'static, sqlx::Sqlite>> {
        self.pool.begin_with("BEGIN IMMEDIATE").await
    }

    pub fn media_path(&self, key: &str) -> PathBuf {
        self.media.path(key)
    }

    /// Store bytes under their hash (idempotent); the hashing and writing run on the
    /// blocking pool.
    pub async fn put_media(&self, bytes: Vec<u8>, mime: &str) -> anyhow::Result<String> {
        let m = Arc::clone(&self.media);
        let ext = media::ext_of(mime);
        let (key, len) = tokio::task::spawn_blocking(move || m.put_bytes(&bytes, ext)).await??;
        self.media_row(&key, mime, len).await?;
        Ok(key)
    }

    /// Move a finished temp file into the media store (hashed as it is read, never whole in
    /// memory); blocking work on the blocking pool.
    pub async fn put_media_file(&self, tmp: PathBuf, mime: &str) -> anyhow::Result<String> {
        let m = Arc::clone(&self.media);
        let ext = media::ext_of(mime);
        let (key, len) = tokio::task::spawn_blocking(move || m.put_file(&tmp, ext)).await??;
        self.media_row(&key, mime, len).await?;
        Ok(key)
    }

    /// Record files already in the media store (demo loading).
    pub async fn record_media(&self, keys: &[(String, u64)], mime: &str) -> anyhow::Result<()> {
        for (k, len) in keys {
            self.media_row(k, mime, *len).await?;
        }
        Ok(())
    }

    async fn media_row(&self, key: &str, mime: &str, len: u64) -> anyhow::Result<()> {
        sqlx::query(
            "INSERT OR IGNORE INTO media (key, mime, bytes, created_at) VALUES (?, ?, ?, ?)",
        )
        .bind(key)
        .bind(mime)
        .bind(len as i64)
        .bind(now())
        .execute(&self.pool)
        .await?;
        Ok(())
    }

    /// Read a whole (small) media file, on the blocking pool.
    pub async fn read_media(&self, key: &str) -> anyhow::Result<Vec<u8>> {
        let p = self.media_path(key);
        tokio::task::spawn_blocking(move || std::fs::read(&p))
            .await?
            .with_context(|| format!("reading media {key}"))
    }
}
