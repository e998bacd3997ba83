//! PROX and POSA (see README: filled by the PROX and POSA issues).
//!
//! Nothing is implemented yet.

pub use hsi_core::Scene;
