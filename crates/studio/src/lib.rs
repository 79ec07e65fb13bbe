//! studio: movie production, synchronous and free of the service. Heads come from the cast
//! (`cast.rs`: built-in generators or glTF, rig placed from landmarks, levels of detail); the
//! stage (`stage.rs`: framing, lights, one head drawn per call, contact sheets) draws them;
//! `greeting.rs` turns a message into an MP4, GIF or poster, frames in parallel and in order,
//! written atomically (`atomic.rs`, `png_io.rs`). `gltf_io.rs` is the one glTF loader.
//!
//! Errors are `anyhow` here for now: every failure is reported to a person (a job's error
//! column, the command line), none is matched on. Typed errors are a later step.

pub mod analysis;
pub mod atomic;
pub mod cast;
pub mod fitting;
pub mod font;
pub mod gltf_io;
pub mod greeting;
pub mod intake;
pub mod makehuman;
pub mod markers;
pub mod png_io;
pub mod recorded;
pub mod stage;

pub use stage::{contact_sheet, default_background, default_threads, HeadMotion, Studio};
