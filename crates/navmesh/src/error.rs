//! Typed errors of baking, querying and file IO.

use crate::config::ConfigError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum NavError {
    #[error("invalid navmesh config: {0}")]
    Config(#[from] ConfigError),
    #[error("the scene has no triangles")]
    EmptyScene,
    #[error("triangle {triangle} has a NaN or infinite vertex")]
    NonFiniteVertex { triangle: usize },
    #[error(
        "nothing in the scene is walkable for this agent (floor too small, too steep or too low)"
    )]
    NothingWalkable,
    #[error("the heightfield would be {width} x {depth} cells; use a larger cell size")]
    GridTooLarge { width: u64, depth: u64 },
    #[error(transparent)]
    Regions(#[from] crate::build::regions::RegionOverflow),
    #[error("{path}: {reason}")]
    File { path: PathBuf, reason: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}
