//! SAMP's features, defined once: the layout, the world frame and root, the 647-D state codec
//! and the 2048-D interaction cuboid.

pub mod frame;
pub mod layout;
pub mod state;
pub mod voxel;

pub use frame::{CharacterFrame, RootFrame, world_joints};
pub use state::{
    GoalKey, JointFeatures, StateFeatures, TrajectoryKey, encodable, encode_output, encode_state,
    reroot_output, roots_of,
};
pub use voxel::{InteractionCuboid, encode_no_target};
