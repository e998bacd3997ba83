//! Typed errors of the SAMP codec, dataset composer, exporter, models and controller.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum MotionNetError {
    #[error("{what}: expected {expected} values, got {got}")]
    Shape {
        what: String,
        expected: usize,
        got: usize,
    },
    #[error(
        "frame {frame} of a {frames}-frame sequence has no {needed} frames of context on both sides"
    )]
    Window {
        frame: usize,
        frames: usize,
        needed: usize,
    },
    #[error("invalid dataset setting `{name}` = {value}: {reason}")]
    Config {
        name: &'static str,
        value: String,
        reason: String,
    },
    #[error("motion library: {0}")]
    Library(String),
    #[error("{path}: {reason}")]
    File { path: PathBuf, reason: String },
    #[error("ONNX Runtime: {0}")]
    Runtime(String),
    #[error("model {model}: {reason}")]
    Model { model: String, reason: String },
    #[error("controller: {0}")]
    Controller(String),
    #[error(transparent)]
    Core(#[from] hsi_core::HsiError),
    #[error(transparent)]
    Sdf(#[from] hsi_sdf::SdfError),
    #[error(transparent)]
    Nav(#[from] hsi_navmesh::NavError),
}

pub type Result<T> = std::result::Result<T, MotionNetError>;
