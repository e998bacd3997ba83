//! SAMP in Rust: the feature codec ([`features`]: MotionNet's 647-D state and the 2048-D
//! interaction cuboid, exactly SAMP's layout), the open training-data composer
//! ([`dataset`]), MotionNet/GoalNet inference through ONNX Runtime ([`runtime`]) and the
//! character controller that drives many characters with them ([`controller`]).

pub mod controller;
pub mod dataset;
pub mod error;
pub mod eval;
pub mod features;
pub mod runtime;

pub use error::{MotionNetError, Result};

/// Control rate of the kinematic controller.
pub const CONTROL_HZ: u32 = 30;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
