//! SAMP in Rust: the feature codec ([`features`]: MotionNet's 647-D state and the 2048-D
//! interaction cuboid, exactly SAMP's layout) and the open training-data composer
//! ([`dataset`]).
//!
//! MotionNet/GoalNet inference and the controller arrive with the SAMP runtime issue.

pub mod dataset;
pub mod error;
pub mod features;

pub use error::{MotionNetError, Result};

/// Control rate of the kinematic controller.
pub const CONTROL_HZ: u32 = 30;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
