//! InterPhys on rapier (see README: filled by the InterPhys issue).
//!
//! Nothing is implemented yet.

/// Control rate of the policy.
pub const CONTROL_HZ: u32 = 30;
/// Physics rate: four substeps per control step.
pub const PHYSICS_HZ: u32 = 120;
