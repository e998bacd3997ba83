//! Scene signed distance fields: exact BVH queries ([`SceneBvh`]), robust inside/outside signs
//! ([`SignMode`]), the parallel grid bake ([`bake()`]), trilinear queries with analytic
//! gradients ([`SdfGrid`]), the semantic label grid and file IO ([`io`]).
//!
//! Signs: [`SignMode::Winding`] (the default) uses the generalized winding number, which
//! degrades gracefully on open, holey or self-intersecting meshes such as scans and scenes made
//! of overlapping parts; [`SignMode::PseudoNormal`] uses the angle-weighted pseudo-normal of the
//! closest feature, which is exact and cheaper on a single closed, consistently oriented,
//! self-intersection-free mesh, and wrong near holes or where closed parts overlap.
//!
//! ```
//! use hsi_core::procedural::{RoomKind, generate_room};
//! use hsi_sdf::{BakeConfig, bake};
//! let room = generate_room(RoomKind::Living, 1).unwrap();
//! let config = BakeConfig { dims: [32; 3], ..Default::default() };
//! let (grid, _report) = bake(&room, &config, &|_| {}).unwrap();
//! // 1.5 m above the middle of the floor is free space.
//! assert!(grid.distance(hsi_core::glam::Vec3::new(0.0, 1.5, 0.0)) > 0.5);
//! ```

pub mod bake;
pub mod bvh;
pub mod error;
pub mod grid;
pub mod io;
pub mod triangle;

pub use bake::{BakeConfig, BakeReport, bake, bake_exact, bake_with_bvh};
pub use bvh::{Closest, SceneBvh};
pub use error::{Result, SdfError};
pub use grid::SdfGrid;

/// The README's example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

use glam::Vec3;

/// How the inside of a surface is decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SignMode {
    /// Generalized winding number >= 0.5 is inside.
    #[default]
    Winding,
    /// The pseudo-normal of the closest feature points away from outside points.
    PseudoNormal,
}

impl std::str::FromStr for SignMode {
    type Err = SdfError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "winding" => Ok(SignMode::Winding),
            "pseudonormal" | "pseudo_normal" => Ok(SignMode::PseudoNormal),
            _ => Err(SdfError::InvalidConfig {
                name: "sign",
                value: s.to_string(),
                reason: "expected `winding` or `pseudonormal`",
            }),
        }
    }
}

/// Exact signed distance at `p` (negative inside) from the BVH, and the closest point.
pub fn signed_distance(bvh: &SceneBvh, p: Vec3, sign: SignMode) -> (f32, Closest) {
    let c = bvh.closest(p);
    let inside = match sign {
        SignMode::Winding => bvh.winding_number(p) >= 0.5,
        SignMode::PseudoNormal => !bvh.outside_by_pseudo_normal(p, &c),
    };
    (if inside { -c.distance_m } else { c.distance_m }, c)
}
