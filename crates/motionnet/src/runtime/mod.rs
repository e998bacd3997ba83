//! Inference: the ONNX Runtime library (from `hsi-onnx`), and SAMP's two networks with their
//! normalisation ([`models`]), in SAMP's file layout so SAMP-trained models drop in.

pub mod models;

pub use hsi_onnx::{OrtLibrary, find_onnxruntime, find_or_fetch_onnxruntime};
pub use models::{GoalNet, MotionNet, Norm, SampModels};
