//! Scene signed distance fields (see README: filled by the sdf issue).
//!
//! Nothing is implemented yet; the crate exists so the workspace layout and the dependency
//! direction (`hsi-core` <- `hsi-sdf`) are fixed from the start.

pub use hsi_core::{Scene, WorldTriangle};
