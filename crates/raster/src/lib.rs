//! raster: a deterministic, tiled CPU rasterizer for lit, vertex-coloured triangle meshes.
//!
//! Coordinates: world space is right-handed, y up; the camera looks down its −z. Clip space
//! follows OpenGL (−w ≤ z ≤ w). Screen space has y down, origin at the top-left pixel corner,
//! sample positions in 8-bit sub-pixel fixed point so edges are exact and watertight.
//!
//! The frame is cut into horizontal strips; each strip is rasterized independently (in order
//! of triangle submission), so the result does not depend on the number of threads.

mod color;
mod pipeline;
mod texture;

pub use color::{linear_to_srgb8, srgb8_to_linear};
pub use pipeline::{
    Background, Camera, Frame, Light, Lights, MeshRef, RenderError, RenderStats, Renderer, Shading,
};
pub use texture::Texture;
