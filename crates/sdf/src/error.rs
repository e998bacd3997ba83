//! Typed errors of `hsi-sdf`; file errors name the file.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SdfError {
    #[error("scene has no triangles: nothing to measure distance to")]
    EmptyScene,
    #[error("object `{object}` has a non-finite vertex coordinate")]
    NonFinite { object: String },
    #[error("grid dims {dims:?} are invalid: each must be between 2 and {max}", max = crate::grid::MAX_DIM)]
    InvalidDims { dims: [usize; 3] },
    #[error("invalid bake setting `{name}` = {value}: {reason}")]
    InvalidConfig {
        name: &'static str,
        value: String,
        reason: &'static str,
    },
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: not a valid SDF file: {reason}")]
    Format { path: PathBuf, reason: String },
    #[error("{0}")]
    Core(#[from] hsi_core::HsiError),
}

pub type Result<T, E = SdfError> = std::result::Result<T, E>;
