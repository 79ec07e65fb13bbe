//! facegreet: greeting movies of a talking 3D face, rendered on the CPU.
//!
//! This crate is the edge: the command line and (later) the web service. The pure core lives
//! in `crates/` (`facerig` for the face, `raster` for pixels).

pub mod atomic;
pub mod cast;
pub mod cli;
pub mod config;
pub mod demo;
pub mod font;
pub mod gltf_io;
pub mod greeting;
pub mod mail;
pub mod png_io;
pub mod queue;
pub mod serve;
pub mod store;
pub mod studio;
pub mod web;
