//! Typed errors of the fitting crate; each names the file or the input at fault.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {reason}")]
    Input { path: PathBuf, reason: String },
    #[error("{0}")]
    Invalid(String),
    #[error(transparent)]
    Body(#[from] hsi_core::HsiError),
    #[error(transparent)]
    Sdf(#[from] hsi_sdf::SdfError),
}

impl FitError {
    pub fn io(path: &std::path::Path, source: std::io::Error) -> FitError {
        FitError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    pub fn input(path: &std::path::Path, reason: impl Into<String>) -> FitError {
        FitError::Input {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, FitError>;
