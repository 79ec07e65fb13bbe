//! facegreet: greeting movies of a talking 3D face, rendered on the CPU.
//!
//! This package is the edge: the command line and the web service, in layers. `domain`
//! (parsed types) ← `app` (use cases) ← `web` (HTTP); `store` holds all SQL and the media
//! files; `jobs` runs background work under leases; `mail` is the outbox. The pure core lives
//! in `crates/` (`facerig` for the face, `raster` for pixels, `movie` for files).

pub mod app;
pub mod cli;
pub mod config;
pub mod demo;
pub mod domain;
pub mod jobs;
pub mod mail;
pub mod serve;
pub mod store;
pub mod tempfiles;
pub mod web;
