//! Inference: the ONNX Runtime library ([`library`]), and SAMP's two networks with their
//! normalisation ([`models`]), in SAMP's file layout so SAMP-trained models drop in.

pub mod library;
pub mod models;

pub use library::{OrtLibrary, find_onnxruntime, find_or_fetch_onnxruntime};
pub use models::{GoalNet, MotionNet, Norm, SampModels};
