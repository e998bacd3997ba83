//! Typed errors of `hsi-core`. Every variant that comes from a file names the file, so a
//! binary can print the error on one line and the user knows what to fix.

use std::path::PathBuf;

/// Result alias used throughout `hsi-core`.
pub type Result<T, E = HsiError> = std::result::Result<T, E>;

/// Everything that can go wrong when building, loading or saving a scene.
#[derive(Debug, thiserror::Error)]
pub enum HsiError {
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: file is empty")]
    EmptyFile { path: PathBuf },
    #[error("{path}: not a valid OBJ file: {reason}")]
    Obj { path: PathBuf, reason: String },
    #[error("{path}: not a valid glTF file: {reason}")]
    Gltf { path: PathBuf, reason: String },
    #[error("{path}: invalid scene description: {reason}")]
    SceneFile { path: PathBuf, reason: String },
    #[error("{path}: invalid sidecar: {reason}")]
    Sidecar { path: PathBuf, reason: String },
    #[error("{path}: unsupported file extension (expected .json, .obj, .gltf or .glb)")]
    UnsupportedFormat { path: PathBuf },
    #[error("mesh `{name}`: {reason}")]
    InvalidMesh { name: String, reason: String },
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: String,
        reason: String,
    },
    #[error("unknown {what} `{value}` (expected one of: {expected})")]
    Unknown {
        what: &'static str,
        value: String,
        expected: String,
    },
    #[error("room generation failed: {0}")]
    Generation(String),
    #[error("{path}: invalid body model: {reason}")]
    BodyFile { path: PathBuf, reason: String },
    #[error("body parameters: {0}")]
    BodyParams(String),
    #[error("{path}: clip `{clip}`: {reason}")]
    MotionFile {
        path: PathBuf,
        clip: String,
        reason: String,
    },
    #[error("{path}: clip `{clip}`, joint `{joint}`: {reason}")]
    MotionJoint {
        path: PathBuf,
        clip: String,
        joint: String,
        reason: String,
    },
}

impl HsiError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        HsiError::Io {
            path: path.into(),
            error: source,
        }
    }

    pub(crate) fn invalid_param(name: &'static str, value: impl ToString, reason: &str) -> Self {
        HsiError::InvalidParameter {
            name,
            value: value.to_string(),
            reason: reason.to_string(),
        }
    }
}
