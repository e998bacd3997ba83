//! Walkable navigation meshes for a cylinder agent, A* paths over them and a path follower.
//!
//! Bake with [`build_navmesh`] (a Recast-style pipeline of timed stages, see [`build`]), ask
//! a [`NavQuery`] for paths, steer with a [`PathFollower`]. Where things are defined:
//! agent and voxel settings in [`config`], stage code in [`build`], the runtime mesh in
//! [`navmesh`], searches in [`query`], the file format in [`io`].
//!
//! ```
//! use hsi_navmesh::{NavConfig, NavQuery, Path, build_navmesh};
//! use hsi_core::glam::Vec3;
//! // A 4 m x 4 m floor.
//! let (a, b, c, d) = (Vec3::new(0., 0., 0.), Vec3::new(4., 0., 0.), Vec3::new(4., 0., 4.), Vec3::new(0., 0., 4.));
//! let (mesh, report) = build_navmesh(&[[a, c, b], [a, d, c]], &NavConfig::default()).unwrap();
//! assert!(mesh.poly_count() >= 1 && report.stages.len() == 8);
//! let mut query = NavQuery::new();
//! let mut path = Path::default();
//! let len = query.find_path(&mesh, Vec3::new(0.5, 0., 0.5), Vec3::new(3.5, 0., 3.5), &mut path).unwrap();
//! assert!((len - 3.0 * 2f32.sqrt()).abs() < 0.01);
//! ```

// Voxel stages index parallel arrays by span; ranges read clearer than zipped iterators.
#[allow(clippy::needless_range_loop)]
pub mod build;
pub mod config;
pub mod error;
pub mod follower;
pub mod io;
pub mod navmesh;
pub mod query;
pub mod search;

pub use build::{BuildReport, StageTime, build_navmesh, build_navmesh_with_intermediates};
pub use config::{ConfigError, NavConfig, VoxelConfig};
pub use error::NavError;
pub use follower::{FollowStep, PathFollower};
pub use navmesh::{NO_POLY, NavMesh, PolyId};
pub use query::{NavQuery, Path, PathError, PathMode, RayHit};

/// The coarse reachability grid the room generator uses (kept in hsi-core so the core
/// stays free of this crate).
pub use hsi_core::checks::{AgentSpec, WalkGrid};

/// The README's example, compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctest;

use hsi_core::Scene;

/// World triangles of a scene, in the form [`build_navmesh`] takes.
pub fn scene_triangles(scene: &Scene) -> Vec<[glam::Vec3; 3]> {
    scene.world_triangles().map(|t| t.positions).collect()
}
