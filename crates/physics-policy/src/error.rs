//! Errors of the physics crate.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error(transparent)]
    Core(#[from] hsi_core::error::HsiError),
    #[error("reference motion: {0}")]
    Reference(String),
    #[error("environment config: {0}")]
    Config(String),
    #[error("{path}: {reason}")]
    Model { path: PathBuf, reason: String },
    #[error("buffer size: {what} has {got} values, expected {want}")]
    Buffer {
        what: &'static str,
        got: usize,
        want: usize,
    },
}

pub type Result<T> = std::result::Result<T, PolicyError>;
