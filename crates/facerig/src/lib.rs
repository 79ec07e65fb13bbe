//! facerig: the NURBS muscle face of Tang, Liew & Yan (2005), as read by
//! `shared/docs/muscle-model.md` ("the spec"). Pure, synchronous and deterministic.
//!
//! Model space (§0): right-handed, y up, the face looks down +z, the subject's left is +x.

pub mod characters;
pub mod curve;
pub mod expression;
pub mod facs;
pub mod inside;
pub mod landmarks;
pub mod linear;
pub mod lipgain;
pub mod lipmap;
pub mod lips;
pub mod lod;
pub mod mesh;
pub mod muscles;
pub mod optim;
mod place;
pub mod recognition;
pub mod rig;
mod slit;
pub mod sphincter;
pub mod surface;
pub mod viseme;

pub use expression::{Expression, ExpressionSpec, ExpressionTable};
pub use landmarks::Landmarks;
pub use mesh::{LipTag, Mesh, Part};
pub use muscles::{MuscleId, MuscleWeights};
pub use rig::{FacePose, Rig, RigError};
