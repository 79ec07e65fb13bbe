//! Catalogue pages and API answers change rarely (a new thumbnail, an upload): each is built at
//! most once a second and served from memory otherwise. Keys are made from the decoded,
//! parsed query values (JSON-encoded, so `?lang=x%26` and `?lang=x&…` cannot collide).

use axum::body::Bytes;
use std::collections::HashMap;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// A bounded one-second cache.
pub struct PageCache {
    ttl: Duration,
    map: Mutex<HashMap<String, (Instant, Bytes)>>,
}

impl Default for PageCache {
    fn default() -> Self {
        Self {
            ttl: Duration::from_secs(1),
            map: Mutex::new(HashMap::new()),
        }
    }
}

/// The cache key of a route and its decoded parameters.
pub fn key(route: &str, params: &[Option<&str>]) -> String {
    serde_json::json!([route, params]).to_string()
}

impl PageCache {
    /// A fresh entry.
    pub fn get(&self, key: &str) -> Option<Bytes> {
        let m = self.map.lock().ok()?;
        let (t, b) = m.get(key)?;
        (t.elapsed() < self.ttl).then(|| b.clone())
    }

    /// Keep an entry (at most 512; then all go).
    pub fn put(&self, key: String, b: Bytes) {
        if let Ok(mut m) = self.map.lock() {
            if m.len() >= 512 {
                m.clear();
            }
            m.insert(key, (Instant::now(), b));
        }
    }

    /// Forget everything (the gallery changed: a character published or retired).
    pub fn clear(&self) {
        if let Ok(mut m) = self.map.lock() {
            m.clear();
        }
    }

    /// The cached bytes, or `build`'s (kept).
    pub async fn get_or<F, E>(&self, key: String, build: F) -> Result<Bytes, E>
    where
        F: std::future::Future<Output = Result<Bytes, E>>,
    {
        if let Some(b) = self.get(&key) {
            return Ok(b);
        }
        let b = build.await?;
        self.put(key, b.clone());
        Ok(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decoded_values_that_contain_separators_do_not_collide() {
        assert_ne!(
            key("/categories", &[Some("x&"), None]),
            key("/categories", &[Some("x"), Some("")])
        );
        assert_ne!(key("a", &[Some("b&c")]), key("a", &[Some("b"), Some("c")]));
    }
}
