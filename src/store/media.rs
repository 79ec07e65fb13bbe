//! Media files named by the SHA-256 of their bytes, behind one interface so that a shared
//! store can replace the local directory later. Writes are temp file + fsync + rename: a
//! half-written file is never served. Unreferenced files (from failed or replaced jobs) are
//! collected after a grace period; referenced ones never.

use super::{now, Store};
use anyhow::Context;
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Where media bytes live. Blocking: call it from the blocking pool.
pub trait MediaStore: Send + Sync + 'static {
    /// Store `bytes` as `<sha256>.<ext>`; returns the key and the length.
    fn put_bytes(&self, bytes: &[u8], ext: &str) -> std::io::Result<(String, u64)>;
    /// Move the finished file `tmp` in (hashed while read); returns the key and the length.
    fn put_file(&self, tmp: &Path, ext: &str) -> std::io::Result<(String, u64)>;
    /// The local path of a key (for serving with `Range`).
    fn path(&self, key: &str) -> PathBuf;
    /// Every stored key and its modification time.
    fn list(&self) -> std::io::Result<Vec<(String, SystemTime)>>;
    /// Remove a key (absent is fine).
    fn delete(&self, key: &str) -> std::io::Result<()>;
}

pub use crate::domain::valid_media_key as valid_key;

/// The file extension for a MIME type.
pub fn ext_of(mime: &str) -> &'static str {
    match mime {
        "video/mp4" => "mp4",
        "image/gif" => "gif",
        "image/png" => "png",
        "image/jpeg" => "jpg",
        "image/webp" => "webp",
        "audio/wav" => "wav",
        "model/gltf-binary" => "glb",
        "application/json" => "json",
        "text/csv" => "csv",
        _ => "bin",
    }
}

/// The content-addressed directory `media/<first two>/<key>`.
pub struct LocalMedia {
    dir: PathBuf,
    tmp: PathBuf,
}

impl LocalMedia {
    /// Open (creating) `dir`; temp files go to `tmp` (same file system).
    pub fn open(dir: PathBuf, tmp: PathBuf) -> anyhow::Result<Self> {
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
        Ok(Self { dir, tmp })
    }

    fn install(&self, tmp: &Path, key: &str) -> std::io::Result<()> {
        let path = self.path(key);
        if path.exists() {
            // Same name, same bytes.
            return std::fs::remove_file(tmp);
        }
        if let Some(d) = path.parent() {
            std::fs::create_dir_all(d)?;
        }
        std::fs::rename(tmp, &path)?;
        if let Some(d) = path.parent() {
            // The rename itself survives a power cut.
            std::fs::File::open(d)?.sync_all()?;
        }
        Ok(())
    }
}

impl MediaStore for LocalMedia {
    fn put_bytes(&self, bytes: &[u8], ext: &str) -> std::io::Result<(String, u64)> {
        let key = format!("{}.{ext}", super::sha256_hex(bytes));
        if self.path(&key).exists() {
            return Ok((key, bytes.len() as u64));
        }
        let tmp = self.tmp.join(crate::tempfiles::temp_name(&format!(
            "media-{}.part",
            super::random_hex(8)
        )));
        let res = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(bytes)?;
            f.sync_all()?;
            self.install(&tmp, &key)
        })();
        if res.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        res.map(|()| (key, bytes.len() as u64))
    }

    fn put_file(&self, tmp: &Path, ext: &str) -> std::io::Result<(String, u64)> {
        let res = (|| {
            let mut f = std::fs::File::open(tmp)?;
            let mut h = Sha256::new();
            let mut buf = vec![0u8; 1 << 16];
            let mut len = 0u64;
            loop {
                let n = f.read(&mut buf)?;
                if n == 0 {
                    break;
                }
                h.update(&buf[..n]);
                len += n as u64;
            }
            std::fs::OpenOptions::new()
                .write(true)
                .open(tmp)?
                .sync_all()?;
            let key = format!("{}.{ext}", super::hex(&h.finalize()));
            self.install(tmp, &key)?;
            Ok((key, len))
        })();
        if res.is_err() {
            let _ = std::fs::remove_file(tmp);
        }
        res
    }

    fn path(&self, key: &str) -> PathBuf {
        self.dir.join(&key[..2.min(key.len())]).join(key)
    }

    fn list(&self) -> std::io::Result<Vec<(String, SystemTime)>> {
        let mut out = Vec::new();
        for sub in std::fs::read_dir(&self.dir)? {
            let sub = sub?.path();
            if !sub.is_dir() {
                continue;
            }
            for f in std::fs::read_dir(&sub)? {
                let f = f?;
                let name = f.file_name().to_string_lossy().to_string();
                if valid_key(&name) {
                    out.push((name, f.metadata()?.modified()?));
                }
            }
        }
        Ok(out)
    }

    fn delete(&self, key: &str) -> std::io::Result<()> {
        match std::fs::remove_file(self.path(key)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
            _ => Ok(()),
        }
    }
}

/// Every key some row points at: columns, and the media keys inside JSON columns (an
/// uploaded character's file and its fit, an analysis's clip and outputs). A table that keeps
/// media keys must be named here, or its files are collected an hour after they are made
/// (`referenced_media_of_every_kind_survives_collection`).
const REFERENCED: &str = "SELECT voice_key FROM messages
    UNION SELECT mp4_key FROM renders WHERE mp4_key IS NOT NULL
    UNION SELECT gif_key FROM renders WHERE gif_key IS NOT NULL
    UNION SELECT poster_key FROM renders WHERE poster_key IS NOT NULL
    UNION SELECT poster_key FROM characters WHERE poster_key IS NOT NULL
    UNION SELECT substr(head_source, 5) FROM characters WHERE head_source LIKE 'glb:%'
    UNION SELECT substr(head_source, 8) FROM characters WHERE head_source LIKE 'upload:%'
    UNION SELECT j.value FROM characters c, json_each(c.fit) j
          WHERE c.fit IS NOT NULL AND json_valid(c.fit) AND j.key IN ('sheet', 'poster', 'front', 'side', 'movie')
    UNION SELECT source_key FROM messages WHERE source_key IS NOT NULL
    UNION SELECT overlay_key FROM messages WHERE overlay_key IS NOT NULL
    UNION SELECT plot_key FROM messages WHERE plot_key IS NOT NULL
    UNION SELECT upload_key FROM tts_requests WHERE upload_key IS NOT NULL
    UNION SELECT thumb_upload_key FROM categories WHERE thumb_upload_key IS NOT NULL
    UNION SELECT source_key FROM analyses
    UNION SELECT j.value FROM analyses a, json_each(a.result) j
          WHERE a.result IS NOT NULL AND json_valid(a.result)
            AND j.key IN ('message', 'voice', 'overlay', 'tracks_png', 'tracks_csv')";

impl Store {
    /// Remove media nothing refers to and that is older than `grace` (rows and files, and
    /// files whose row was never written because the process died in between). Returns how
    /// many files went.
    pub async fn collect_garbage(&self, grace: Duration) -> anyhow::Result<usize> {
        let cutoff = now() - grace.as_secs() as i64;
        let gone: Vec<String> = sqlx::query_scalar(&format!(
            "DELETE FROM media WHERE created_at < ? AND key NOT IN ({REFERENCED}) RETURNING key"
        ))
        .bind(cutoff)
        .fetch_all(&self.pool)
        .await?;
        let known: std::collections::HashSet<String> = sqlx::query_scalar("SELECT key FROM media")
            .fetch_all(&self.pool)
            .await?
            .into_iter()
            .collect();
        let referenced: std::collections::HashSet<String> = sqlx::query_scalar(REFERENCED)
            .fetch_all(&self.pool)
            .await?
            .into_iter()
            .collect();
        let m = std::sync::Arc::clone(&self.media);
        let n = tokio::task::spawn_blocking(move || -> std::io::Result<usize> {
            let old = SystemTime::now() - grace;
            let mut n = 0;
            for k in &gone {
                m.delete(k)?;
                n += 1;
            }
            for (k, t) in m.list()? {
                if !known.contains(&k) && !referenced.contains(&k) && t < old {
                    m.delete(&k)?;
                    n += 1;
                }
            }
            Ok(n)
        })
        .await??;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_lowercase_sha256_with_a_known_extension() {
        let k = format!("{}.mp4", "ab".repeat(32));
        assert!(valid_key(&k));
        assert!(!valid_key(&k.to_uppercase()));
        assert!(!valid_key("../../etc/passwd"));
        assert!(!valid_key(&format!("{}.exe", "ab".repeat(32))));
    }

    #[test]
    fn a_file_is_moved_in_under_its_hash_and_a_repeat_is_a_no_op() {
        let d = tempfile::tempdir().unwrap();
        let m = LocalMedia::open(d.path().join("media"), d.path().join("tmp")).unwrap();
        let tmp = d.path().join("tmp/x.part");
        std::fs::write(&tmp, b"hello").unwrap();
        let (k, n) = m.put_file(&tmp, "bin").unwrap();
        assert_eq!(n, 5);
        assert_eq!(k, format!("{}.bin", super::super::sha256_hex(b"hello")));
        assert!(!tmp.exists());
        assert_eq!(std::fs::read(m.path(&k)).unwrap(), b"hello");
        let (k2, _) = m.put_bytes(b"hello", "bin").unwrap();
        assert_eq!(k, k2);
        assert_eq!(m.list().unwrap().len(), 1);
    }
}
