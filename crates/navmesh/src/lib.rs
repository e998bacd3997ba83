//! Navigation meshes and paths (see README: filled by the navmesh issue).
//!
//! Nothing is implemented yet; until then `hsi_core::checks::WalkGrid` answers the coarse
//! "can a 0.3 m agent get there" question the room generator needs.

pub use hsi_core::checks::{AgentSpec, WalkGrid};
