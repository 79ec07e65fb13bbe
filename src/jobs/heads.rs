//! Heads ready to animate, cached by (character id, version): a character whose head or
//! landmarks change gets a new version, and the next render loads the new head without a
//! restart. Loading (generation or GLB import, rig placement) runs on the blocking pool.

use crate::domain::HeadSource;
use crate::store::{CharacterRow, Store};
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use studio::cast::HeadFile;
use studio::cast::{self, Head};

/// (character id, version).
type HeadKey = (i64, i64);

/// A bounded cache of placed heads.
pub struct HeadCache {
    store: Store,
    cap: usize,
    map: Mutex<HashMap<HeadKey, (u64, Arc<Head>)>>,
    tick: std::sync::atomic::AtomicU64,
}

impl HeadCache {
    /// Keep at most `cap` heads (the least recently used go first).
    pub fn new(store: Store, cap: usize) -> Self {
        Self {
            store,
            cap: cap.max(1),
            map: Mutex::new(HashMap::new()),
            tick: Default::default(),
        }
    }

    /// The head of a character at its current version.
    pub async fn get(&self, c: &CharacterRow) -> anyhow::Result<Arc<Head>> {
        let key = (c.id, c.version);
        let t = self.tick.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if let Some(h) = self.map.lock().ok().and_then(|mut m| {
            m.get_mut(&key).map(|e| {
                e.0 = t;
                Arc::clone(&e.1)
            })
        }) {
            return Ok(h);
        }
        let store = self.store.clone();
        let (slug, source, lm) = (c.slug.clone(), c.head_source.clone(), c.landmarks.clone());
        let fix = c.corrections.clone();
        let head = tokio::task::spawn_blocking(move || {
            let glb;
            let file = match &source {
                HeadSource::Builtin(id) => HeadFile::Builtin(id),
                HeadSource::Glb(key) => {
                    glb = store.media_path(key);
                    HeadFile::Glb(&glb)
                }
                HeadSource::Upload(key) => {
                    glb = store.media_path(key);
                    HeadFile::Upload(&glb, &fix)
                }
            };
            cast::load_source(&slug, file, lm.as_deref())
        })
        .await??;
        let mut head = head;
        // An upload is shown by its display name (the file has none of its own).
        if matches!(c.head_source, HeadSource::Upload(_)) {
            head.name = c.name.clone();
        }
        let head = Arc::new(head);
        if let Ok(mut m) = self.map.lock() {
            // Older versions of this character are never asked for again.
            m.retain(|k, _| k.0 != c.id);
            while m.len() >= self.cap {
                let Some(oldest) = m.iter().min_by_key(|(_, v)| v.0).map(|(k, _)| *k) else {
                    break;
                };
                m.remove(&oldest);
            }
            m.insert(key, (t, Arc::clone(&head)));
        }
        Ok(head)
    }

    /// Versions cached for a character (tests).
    pub fn cached_versions(&self, id: i64) -> Vec<i64> {
        self.map
            .lock()
            .map(|m| m.keys().filter(|k| k.0 == id).map(|k| k.1).collect())
            .unwrap_or_default()
    }
}
