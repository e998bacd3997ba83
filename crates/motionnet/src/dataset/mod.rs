//! The open SAMP training set: sequences composed in generated rooms from CC0 clips
//! ([`compose`]), augmented by rescaling furniture ([`rooms`]), labelled and checked against
//! the furniture's SDF ([`quality`]) and exported in SAMP's layout ([`export`]).

pub mod compose;
pub mod export;
pub mod generate;
pub mod ik;
pub mod library;
pub mod rooms;
pub mod safetensors;

pub use compose::{BodyRig, Composer, Goal, LieTarget, Phase, SeatTarget, Track};
pub use library::{ClipLibrary, SourceClip};
