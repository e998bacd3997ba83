//! The ONNX Runtime library shared by every hsi crate that runs a model (SAMP's networks in
//! `hsi-motionnet`, the InterPhys policy in `hsi-physics-policy`): found through
//! `ORT_DYLIB_PATH` or the cache folder, provisioned from the PyPI wheel on first use, loaded
//! once per process.

pub mod library;
pub mod session;

pub use library::{ORT_VERSION, OrtLibrary, find_onnxruntime, find_or_fetch_onnxruntime};
pub use ort;
pub use session::{input_width, open_session, run_into};

/// Why the runtime could not be found or loaded.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct OnnxError(pub String);

pub type Result<T> = std::result::Result<T, OnnxError>;
