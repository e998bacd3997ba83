//! The hsi viewer as a library: the renderer (window and offscreen share it), the orbit
//! camera, the character-controller trait with the SAMP controller, the InterPhys physics character and the clip-playback fallback, and the world
//! the viewer steps. `src/main.rs` is the application.

pub mod camera;
pub mod controller;
pub mod interphys;
pub mod render;
pub mod samp;
pub mod world;
