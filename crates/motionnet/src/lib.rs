//! SAMP runtime (see README: filled by the SAMP data and runtime issues).
//!
//! Nothing is implemented yet.

/// Control rate of the kinematic controller.
pub const CONTROL_HZ: u32 = 30;
