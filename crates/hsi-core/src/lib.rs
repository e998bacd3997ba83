//! Engine-free core of hsi.
//!
//! Everything the other crates share lives here: the [`Scene`] model with its semantic
//! [`Category`] labels and interaction [`Anchor`]s, triangle meshes, asset import and export
//! ([`io`]), and the seeded procedural furniture and room generator ([`procedural`]).
//! It never depends on rendering, ONNX or physics (CI checks this with `cargo tree`).
//!
//! Conventions: Y up, right-handed, metres, radians; an object (and a character) faces +Z in
//! its local frame; transforms are named `world_from_object`.
//!
//! ```
//! use hsi_core::procedural::{RoomKind, generate_room};
//! let scene = generate_room(RoomKind::Living, 7).unwrap();
//! assert!(scene.objects().iter().any(|o| !o.anchors.is_empty()));
//! ```

pub mod anchor;
pub mod body;
pub mod category;
pub mod checks;
pub mod error;
pub mod geometry;
pub mod io;
pub mod mesh;
pub mod motion;
pub mod procedural;
pub mod scene;
pub mod skeleton;

pub use anchor::Anchor;
pub use category::Category;
pub use error::{HsiError, Result};
pub use geometry::{Aabb, OrientedBox, Transform};
pub use glam;
pub use mesh::TriMesh;
pub use scene::{ObjectId, ObjectSource, Scene, SceneObject, WorldTriangle};

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
