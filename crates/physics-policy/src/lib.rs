//! InterPhys on rapier: the AMP humanoid driven through PD targets, its observations, the
//! sit / lie / carry tasks and vectorised environments for training.

pub mod character;
pub mod env;
pub mod error;
pub mod eval;
pub mod humanoid;
pub mod objects;
pub mod policy;
pub mod reference;
pub mod sim;
pub mod state;
pub mod task;
pub mod vec_env;

pub use character::PhysicsCharacter;
pub use env::{Env, EnvConfig, StartKind, StepInfo};
pub use error::{PolicyError, Result};
pub use task::TaskKind;
pub use vec_env::VecEnv;

/// Control rate of the policy.
pub const CONTROL_HZ: u32 = 30;
/// Physics rate: four substeps per control step.
pub const PHYSICS_HZ: u32 = 120;
