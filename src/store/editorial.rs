//! The catalogue as admins edit it (issue 14): every category (hidden ones too) with renames
//! that keep old links working, the order, and messages in any state with their versions;
//! speech requests waiting for their `tts` job.

use super::{now, Store};
use crate::domain::{JobKind, MessageState};
use serde::Serialize;

/// A category as the admin list shows it.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct CategoryAdminRow {
    /// Row id.
    pub id: i64,
    /// URL slug.
    pub slug: String,
    /// Title.
    pub title: String,
    /// Blurb.
    pub blurb: String,
    /// Order.
    pub position: i64,
    /// Out of the public list.
    pub hidden: bool,
    /// Messages in it (any state).
    pub messages: i64,
    /// Published ones.
    pub published: i64,
}

/// A message as the admin pages show it.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct MessageAdminRow {
    /// Row id.
    pub id: i64,
    /// Slug.
    pub slug: String,
    /// Category slug.
    pub category: String,
    /// Language code.
    pub lang: String,
    /// Text.
    pub text: String,
    /// Seconds.
    pub duration: f64,
    /// Voice media key.
    pub voice_key: String,
    /// The message file JSON.
    #[serde(skip)]
    pub tracks: String,
    /// Life cycle.
    #[sqlx(try_from = "String")]
    pub state: MessageState,
    /// Version.
    pub version: i64,
    /// demo, text, voice, video.
    pub origin: String,
    /// Translation group.
    pub group_id: Option<i64>,
    /// How it was made, for the review page (alignment, audio-only lips, analysis).
    pub note: String,
    /// The uploaded recording or clip it was made from.
    pub source_key: Option<String>,
    /// The analysis overlay video (from a clip).
    pub overlay_key: Option<String>,
    /// The analysis track plot (from a clip).
    pub plot_key: Option<String>,
}

/// A speech request and, once its job is done, its message.
#[derive(Debug, Clone, Serialize, sqlx::FromRow)]
pub struct TtsRow {
    /// Row id.
    pub id: i64,
    /// The job.
    pub job_id: i64,
    /// Category.
    pub category_id: i64,
    /// Text.
    pub text: String,
    /// Language code.
    pub lang: String,
    /// eSpeak voice identifier.
    pub voice: String,
    /// Words per minute.
    pub rate: i64,
    /// 0–100.
    pub pitch: i64,
    /// Who asked.
    pub actor: String,
    /// The message made.
    pub message_id: Option<i64>,
    /// text, voice, video.
    pub source: String,
    /// The uploaded recording or clip.
    pub upload_key: Option<String>,
    /// Its extension as sent.
    pub upload_ext: String,
}

/// A text to speak.
#[derive(Debug, Clone, Copy)]
pub struct NewTts<'a> {
    /// Category.
    pub category_id: i64,
    /// Text.
    pub text: &'a str,
    /// Catalogue language code.
    pub lang: &'a str,
    /// eSpeak voice identifier.
    pub voice: &'a str,
    /// Words per minute.
    pub rate: i64,
    /// 0–100.
    pub pitch: i64,
    /// Who asked.
    pub actor: &'a str,
    /// text, voice, video.
    pub source: &'a str,
    /// The uploaded file's media key and extension (voice, video).
    pub upload: Option<(&'a str, &'a str)>,
}

/// Text shown for a message that was uploaded without its words.
pub const NO_TEXT: &str = "(a spoken greeting)";

/// What a tts job made, to record with its end.
pub struct TtsDone<'a> {
    /// The request.
    pub request: i64,
    /// Category slug (for the message slug).
    pub slug: String,
    /// Language (code, display name).
    pub lang: (&'a str, &'a str),
    /// Text.
    pub text: &'a str,
    /// Seconds.
    pub duration: f64,
    /// Voice media key.
    pub voice_key: &'a str,
    /// Message file JSON.
    pub tracks: &'a str,
    /// text, voice, video.
    pub origin: &'a str,
    /// How it was made.
    pub note: &'a str,
    /// The analysis overlay and plot (video).
    pub overlay_key: Option<&'a str>,
    /// See `overlay_key`.
    pub plot_key: Option<&'a str>,
}

const MSG_COLS: &str = "m.id, m.slug, c.slug AS category, m.lang, m.text, m.duration, m.voice_key,
    m.tracks, m.state, m.version, m.origin, m.group_id, m.note, m.source_key, m.overlay_key, m.plot_key";

impl Store {
    /// Every category in order, hidden ones too.
    pub async fn all_categories(&self) -> anyhow::Result<Vec<CategoryAdminRow>> {
        Ok(sqlx::query_as(
            "SELECT c.id, c.slug, c.title, c.blurb, c.position, c.hidden,
                (SELECT COUNT(*) FROM messages m WHERE m.category_id = c.id) AS messages,
                (SELECT COUNT(*) FROM messages m WHERE m.category_id = c.id AND m.state = 'published') AS published
             FROM categories c ORDER BY c.position, c.id",
        )
        .fetch_all(&self.pool)
        .await?)
    }

    /// A new category at the end; false when the slug is taken (or was one, and redirects).
    pub async fn create_category(
        &self,
        slug: &str,
        title: &str,
        blurb: &str,
    ) -> anyhow::Result<Option<i64>> {
        let mut tx = self.write_tx().await?;
        let taken: i64 = sqlx::query_scalar(
            "SELECT (SELECT COUNT(*) FROM categories WHERE slug = ?1) + (SELECT COUNT(*) FROM category_redirects WHERE old_slug = ?1)",
        )
        .bind(slug)
        .fetch_one(&mut *tx)
        .await?;
        if taken > 0 {
            return Ok(None);
        }
        let id = sqlx::query_scalar(
            "INSERT INTO categories (slug, title, blurb, position)
             VALUES (?, ?, ?, (SELECT COALESCE(MAX(position), 0) + 1 FROM categories)) RETURNING id",
        )
        .bind(slug)
        .bind(title)
        .bind(blurb)
        .fetch_one(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(Some(id))
    }

    /// Change a category's title, blurb and slug; a changed slug leaves a redirect from the
    /// old one. False when the new slug is someone else's.
    pub async fn update_category(
        &self,
        id: i64,
        slug: &str,
        title: &str,
        blurb: &str,
    ) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        let old: Option<String> = sqlx::query_scalar("SELECT slug FROM categories WHERE id = ?")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
        let Some(old) = old else { return Ok(false) };
        if old != slug {
            let taken: i64 = sqlx::query_scalar(
                "SELECT (SELECT COUNT(*) FROM categories WHERE slug = ?1 AND id != ?2)
                      + (SELECT COUNT(*) FROM category_redirects WHERE old_slug = ?1 AND category_id != ?2)",
            )
            .bind(slug)
            .bind(id)
            .fetch_one(&mut *tx)
            .await?;
            if taken > 0 {
                return Ok(false);
            }
            // Coming back to an old name: that redirect is no longer needed.
            sqlx::query("DELETE FROM category_redirects WHERE old_slug = ?")
                .bind(slug)
                .execute(&mut *tx)
                .await?;
            sqlx::query(
                "INSERT OR REPLACE INTO category_redirects (old_slug, category_id) VALUES (?, ?)",
            )
            .bind(&old)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        }
        sqlx::query("UPDATE categories SET slug = ?, title = ?, blurb = ? WHERE id = ?")
            .bind(slug)
            .bind(title)
            .bind(blurb)
            .bind(id)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Use an uploaded picture (a media key) as a category's thumbnail.
    pub async fn set_category_thumb_upload(&self, id: i64, key: &str) -> anyhow::Result<bool> {
        Ok(sqlx::query(
            "UPDATE categories SET thumb_upload_key = ?, thumb_render_id = NULL WHERE id = ?",
        )
        .bind(key)
        .bind(id)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Use a render (thumb format) as a category's thumbnail.
    pub async fn set_category_thumb(&self, id: i64, render: i64) -> anyhow::Result<bool> {
        Ok(sqlx::query(
            "UPDATE categories SET thumb_render_id = ?, thumb_upload_key = NULL WHERE id = ?",
        )
        .bind(render)
        .bind(id)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Where an old slug points now.
    pub async fn category_redirect(&self, old: &str) -> anyhow::Result<Option<String>> {
        Ok(sqlx::query_scalar(
            "SELECT c.slug FROM category_redirects r JOIN categories c ON c.id = r.category_id
             WHERE r.old_slug = ? AND c.hidden = 0",
        )
        .bind(old)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Hide or show a category.
    pub async fn set_category_hidden(&self, id: i64, hidden: bool) -> anyhow::Result<bool> {
        Ok(sqlx::query("UPDATE categories SET hidden = ? WHERE id = ?")
            .bind(hidden)
            .bind(id)
            .execute(&self.pool)
            .await?
            .rows_affected()
            == 1)
    }

    /// Swap a category with its neighbour (`up`: earlier).
    pub async fn move_category(&self, id: i64, up: bool) -> anyhow::Result<()> {
        let mut tx = self.write_tx().await?;
        // Positions made distinct and dense first, so a swap is always one step.
        let ids: Vec<i64> = sqlx::query_scalar("SELECT id FROM categories ORDER BY position, id")
            .fetch_all(&mut *tx)
            .await?;
        let Some(i) = ids.iter().position(|&x| x == id) else {
            return Ok(());
        };
        let mut order = ids.clone();
        let j = if up {
            i.checked_sub(1)
        } else {
            Some(i + 1).filter(|&j| j < ids.len())
        };
        if let Some(j) = j {
            order.swap(i, j);
        }
        for (pos, cid) in order.iter().enumerate() {
            sqlx::query("UPDATE categories SET position = ? WHERE id = ?")
                .bind(pos as i64)
                .bind(cid)
                .execute(&mut *tx)
                .await?;
        }
        tx.commit().await?;
        Ok(())
    }

    /// Every message, newest first, optionally of one state.
    pub async fn all_messages(&self) -> anyhow::Result<Vec<MessageAdminRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {MSG_COLS} FROM messages m JOIN categories c ON c.id = m.category_id ORDER BY m.id DESC"
        ))
        .fetch_all(&self.pool)
        .await?)
    }

    /// One message with its admin columns.
    pub async fn message_admin(&self, id: i64) -> anyhow::Result<Option<MessageAdminRow>> {
        Ok(sqlx::query_as(&format!(
            "SELECT {MSG_COLS} FROM messages m JOIN categories c ON c.id = m.category_id WHERE m.id = ?"
        ))
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// New tracks for a message (its expression timeline): a version up.
    pub async fn set_message_tracks(&self, id: i64, tracks: &str) -> anyhow::Result<Option<i64>> {
        Ok(sqlx::query_scalar(
            "UPDATE messages SET tracks = ?, version = version + 1 WHERE id = ? RETURNING version",
        )
        .bind(tracks)
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Change a message's state from one of `from`.
    pub async fn set_message_state(
        &self,
        id: i64,
        to: MessageState,
        from: &[MessageState],
    ) -> anyhow::Result<bool> {
        let list = from
            .iter()
            .map(|s| format!("'{}'", s.as_str()))
            .collect::<Vec<_>>()
            .join(",");
        Ok(sqlx::query(&format!(
            "UPDATE messages SET state = ? WHERE id = ? AND state IN ({list})"
        ))
        .bind(to.as_str())
        .bind(id)
        .execute(&self.pool)
        .await?
        .rows_affected()
            == 1)
    }

    /// Group a message with another as the same greeting in another language.
    pub async fn group_messages(&self, id: i64, with: i64) -> anyhow::Result<bool> {
        let mut tx = self.write_tx().await?;
        let g: Option<Option<i64>> =
            sqlx::query_scalar("SELECT group_id FROM messages WHERE id = ?")
                .bind(with)
                .fetch_optional(&mut *tx)
                .await?;
        let Some(g) = g else { return Ok(false) };
        let group = g.unwrap_or(with);
        sqlx::query("UPDATE messages SET group_id = ? WHERE id IN (?, ?)")
            .bind(group)
            .bind(id)
            .bind(with)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// The other languages of a message's greeting (published ones).
    pub async fn translations(&self, id: i64) -> anyhow::Result<Vec<(i64, String)>> {
        Ok(sqlx::query_as(
            "SELECT m.id, m.lang FROM messages m
             WHERE m.group_id = (SELECT group_id FROM messages WHERE id = ?1) AND m.group_id IS NOT NULL
               AND m.id != ?1 AND m.state = 'published' ORDER BY m.lang",
        )
        .bind(id)
        .fetch_all(&self.pool)
        .await?)
    }

    /// Queue speech for a text: the request and its `tts` job in one transaction.
    pub async fn queue_tts(&self, r: &NewTts<'_>) -> anyhow::Result<(i64, i64)> {
        let NewTts {
            category_id,
            text,
            lang,
            voice,
            rate,
            pitch,
            actor,
            source,
            upload,
        } = *r;
        let mut tx = self.write_tx().await?;
        let key = format!("tts:{}", super::random_hex(8));
        let (job, _) = super::jobs::enqueue_in(&mut tx, JobKind::Tts, &key, 5).await?;
        let id = sqlx::query_scalar(
            "INSERT INTO tts_requests (job_id, category_id, text, lang, voice, rate, pitch, actor, created_at, source, upload_key, upload_ext)
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING id",
        )
        .bind(job)
        .bind(category_id)
        .bind(text)
        .bind(lang)
        .bind(voice)
        .bind(rate)
        .bind(pitch)
        .bind(actor)
        .bind(now())
        .bind(source)
        .bind(upload.map(|u| u.0))
        .bind(upload.map_or("", |u| u.1))
        .fetch_one(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok((id, job))
    }

    /// A speech request.
    pub async fn tts_request(&self, id: i64) -> anyhow::Result<Option<TtsRow>> {
        Ok(sqlx::query_as(
            "SELECT id, job_id, category_id, text, lang, voice, rate, pitch, actor, message_id, source, upload_key, upload_ext FROM tts_requests WHERE id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// The speech request of a job.
    pub async fn tts_of_job(&self, job: i64) -> anyhow::Result<Option<TtsRow>> {
        Ok(sqlx::query_as(
            "SELECT id, job_id, category_id, text, lang, voice, rate, pitch, actor, message_id, source, upload_key, upload_ext FROM tts_requests WHERE job_id = ?",
        )
        .bind(job)
        .fetch_optional(&self.pool)
        .await?)
    }

    /// Record the message a `tts` job made (a draft) with the job's end, under its lease.
    pub async fn finish_tts(
        &self,
        job: i64,
        owner: &str,
        d: &TtsDone<'_>,
    ) -> anyhow::Result<Option<i64>> {
        let mut tx = self.write_tx().await?;
        if !super::jobs::complete_job(&mut tx, job, owner).await? {
            tx.rollback().await?;
            return Ok(None);
        }
        sqlx::query("INSERT OR IGNORE INTO languages (code, name) VALUES (?, ?)")
            .bind(d.lang.0)
            .bind(d.lang.1)
            .execute(&mut *tx)
            .await?;
        let slug = format!("{}-{}-{}", d.slug, d.lang.0, super::random_hex(3));
        let id: i64 = sqlx::query_scalar(
            "INSERT INTO messages (slug, category_id, lang, text, duration, voice_key, tracks, state, version, origin, created_at,
                                   note, source_key, overlay_key, plot_key)
             VALUES (?, (SELECT category_id FROM tts_requests WHERE id = ?), ?, ?, ?, ?, ?, 'draft', 1, ?, ?,
                     ?, (SELECT upload_key FROM tts_requests WHERE id = ?), ?, ?) RETURNING id",
        )
        .bind(&slug)
        .bind(d.request)
        .bind(d.lang.0)
        .bind(d.text)
        .bind(d.duration)
        .bind(d.voice_key)
        .bind(d.tracks)
        .bind(d.origin)
        .bind(now())
        .bind(d.note)
        .bind(d.request)
        .bind(d.overlay_key)
        .bind(d.plot_key)
        .fetch_one(&mut *tx)
        .await?;
        sqlx::query("UPDATE tts_requests SET message_id = ? WHERE id = ?")
            .bind(id)
            .bind(d.request)
            .execute(&mut *tx)
            .await?;
        tx.commit().await?;
        Ok(Some(id))
    }
}
