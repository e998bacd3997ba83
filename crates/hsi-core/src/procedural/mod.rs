//! Seeded procedural content: parametric furniture with real proportions ([`furniture`]) and
//! furnished rooms ([`room`]). The same seed gives the same scene, bit for bit: all randomness
//! comes from a `ChaCha8Rng` seeded with the caller's seed.

pub mod furniture;
pub mod room;

pub use furniture::{Built, FurnitureKind, FurnitureSpec};
pub use room::{RoomKind, default_living_room, generate_room};
