//! The use cases, one file each: what a visitor can do, independent of HTTP. Handlers parse
//! the request into these calls and map their answers; limits and idempotency live here.

pub mod admin;
pub mod analyses;
pub mod catalogue;
pub mod characters;
pub mod editorial;
pub mod greetings;
pub mod sending;
pub mod sources;

use crate::jobs::Jobs;
use crate::mail::Outbox;
use crate::store::Store;
use std::net::IpAddr;
use std::sync::{Arc, Mutex};

/// What the use cases work with.
#[derive(Clone)]
pub struct Ctx {
    /// Database and media.
    pub store: Store,
    /// The job queue.
    pub jobs: Arc<Jobs>,
    /// The email sender.
    pub outbox: Arc<Outbox>,
    /// Absolute base URL for share links.
    pub public_url: String,
    /// Greeting creations per client per minute.
    pub creations: Arc<Limiter>,
    /// Retries per client per minute.
    pub retries: Arc<Limiter>,
}

/// Why a use case said no.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The request is malformed (400).
    #[error("{0}")]
    BadRequest(String),
    /// Well-formed but not acceptable (422).
    #[error("{0}")]
    Invalid(String),
    /// Nothing there (404).
    #[error("{0}")]
    NotFound(String),
    /// Not in this state (409).
    #[error("{0}")]
    Conflict(String),
    /// A limit (429).
    #[error("{0}")]
    TooMany(String),
    /// Not signed in, or a wrong password (401).
    #[error("{0}")]
    Unauthorized(String),
    /// Not from here (403).
    #[error("{0}")]
    Forbidden(String),
    /// Too big (413).
    #[error("{0}")]
    TooLarge(String),
    /// Our fault (500, logged).
    #[error(transparent)]
    Internal(#[from] anyhow::Error),
}

impl From<crate::domain::Invalid> for Error {
    fn from(e: crate::domain::Invalid) -> Self {
        Error::Invalid(e.0)
    }
}

/// Use-case results.
pub type Result<T> = std::result::Result<T, Error>;

/// A fixed-window limit per client address.
pub struct Limiter {
    per_minute: u32,
    seen: Mutex<std::collections::HashMap<IpAddr, (i64, u32)>>,
}

impl Limiter {
    /// `per_minute` actions per address.
    pub fn new(per_minute: u32) -> Self {
        Self {
            per_minute,
            seen: Mutex::new(std::collections::HashMap::new()),
        }
    }

    /// Count one action; false when over the limit.
    pub fn allow(&self, ip: IpAddr) -> bool {
        let minute = crate::store::now() / 60;
        let Ok(mut m) = self.seen.lock() else {
            return true;
        };
        if m.len() > 100_000 {
            m.retain(|_, (w, _)| *w == minute);
        }
        let e = m.entry(ip).or_insert((minute, 0));
        if e.0 != minute {
            *e = (minute, 0);
        }
        e.1 += 1;
        e.1 <= self.per_minute
    }
}
