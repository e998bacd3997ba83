//! SAMP's interaction cuboid: 8x8x8 cells over the target object's box, each with its centre
//! (relative to the character's root, or to the object for GoalNet) and a soft occupancy.
//!
//! Occupancy follows SAMP's `CuboidMap`: `1 - d / max_step` where `d` is the distance from the
//! cell centre to the object surface (0 inside) and `max_step` the largest cell edge, and 0
//! when the surface does not come within half a cell diagonal (Unity's `OverlapBox` of half a
//! step, approximated by its circumscribed sphere).

use super::frame::RootFrame;
use super::layout::{VOXEL_CELL_FEATURES, VOXEL_CELLS, VOXEL_DIM};
use hsi_core::glam::{Quat, Vec3};

pub const CELL_COUNT: usize = VOXEL_CELLS * VOXEL_CELLS * VOXEL_CELLS;

/// The target object's box and the cells' occupancies (fixed while the object does not move).
#[derive(Debug, Clone, PartialEq)]
pub struct InteractionCuboid {
    /// World centre of the box and the box's rotation (object axes).
    pub center: Vec3,
    pub rotation: Quat,
    /// Full extents of the box, metres.
    pub size_m: Vec3,
    pub occupancy: Vec<f32>,
}

/// The object-frame centre of cell `idx` (index = y * 64 + x * 8 + z).
pub fn cell_offset(size_m: Vec3, idx: usize) -> Vec3 {
    let n = VOXEL_CELLS;
    let (y, x, z) = (idx / (n * n), (idx / n) % n, idx % n);
    let f = |i: usize| -0.5 + (i as f32 + 0.5) / n as f32;
    Vec3::new(f(x), f(y), f(z)) * size_m
}

impl InteractionCuboid {
    /// Occupancies from `signed_distance` (metres, negative inside the object) at world points.
    pub fn new(
        center: Vec3,
        rotation: Quat,
        size_m: Vec3,
        signed_distance: impl Fn(Vec3) -> f32,
    ) -> InteractionCuboid {
        let step = size_m / VOXEL_CELLS as f32;
        let max_step = step.max_element().max(1e-6);
        let reach = 0.5 * step.length();
        let occupancy = (0..CELL_COUNT)
            .map(|idx| {
                let d = signed_distance(center + rotation * cell_offset(size_m, idx)).max(0.0);
                if d > reach {
                    0.0
                } else {
                    (1.0 - d / max_step).clamp(0.0, 1.0)
                }
            })
            .collect();
        InteractionCuboid {
            center,
            rotation,
            size_m,
            occupancy,
        }
    }

    /// MotionNet's 2048-D input: cell centres in `root`'s frame and occupancies.
    pub fn encode_in_root(&self, root: &RootFrame, out: &mut [f32; VOXEL_DIM]) {
        for idx in 0..CELL_COUNT {
            let w = self.center + self.rotation * cell_offset(self.size_m, idx);
            let p = root.point_to_local(w);
            let o = &mut out[idx * VOXEL_CELL_FEATURES..(idx + 1) * VOXEL_CELL_FEATURES];
            o.copy_from_slice(&[p.x, p.y, p.z, self.occupancy[idx]]);
        }
    }

    /// GoalNet's 2048-D input: cell centres in the object-centre frame and occupancies.
    pub fn encode_in_object(&self, out: &mut [f32; VOXEL_DIM]) {
        for idx in 0..CELL_COUNT {
            let p = cell_offset(self.size_m, idx);
            let o = &mut out[idx * VOXEL_CELL_FEATURES..(idx + 1) * VOXEL_CELL_FEATURES];
            o.copy_from_slice(&[p.x, p.y, p.z, self.occupancy[idx]]);
        }
    }

    /// A world point in the object-centre frame (for GoalNet targets).
    pub fn object_from_world(&self, p: Vec3) -> Vec3 {
        self.rotation.inverse() * (p - self.center)
    }
}

/// The input when there is no target (free locomotion): every cell at the root, empty.
pub fn encode_no_target(out: &mut [f32; VOXEL_DIM]) {
    out.fill(0.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_tile_the_box_in_samps_order() {
        let size = Vec3::new(0.8, 1.6, 2.4);
        // Index = y * 64 + x * 8 + z.
        assert!((cell_offset(size, 0) - Vec3::new(-0.35, -0.7, -1.05)).length() < 1e-6);
        assert!((cell_offset(size, 1).z - (-0.75)).abs() < 1e-6);
        assert!((cell_offset(size, 8).x - (-0.25)).abs() < 1e-6);
        assert!((cell_offset(size, 64).y - (-0.5)).abs() < 1e-6);
        assert!((cell_offset(size, 511) - Vec3::new(0.35, 0.7, 1.05)).length() < 1e-6);
    }

    #[test]
    fn occupancy_is_one_inside_fading_at_the_surface_and_zero_far() {
        // A ball of radius 0.3 m in a 1 m box: cells of 0.125 m.
        let c = InteractionCuboid::new(Vec3::new(1.0, 0.5, 0.0), Quat::IDENTITY, Vec3::ONE, |p| {
            (p - Vec3::new(1.0, 0.5, 0.0)).length() - 0.3
        });
        let at = |idx: usize| c.occupancy[idx];
        // The cell nearest the centre (x, y, z = 3) is inside.
        assert_eq!(at(3 * 64 + 3 * 8 + 3), 1.0);
        // Corner cells are far outside.
        assert_eq!(at(0), 0.0);
        let partial = c.occupancy.iter().filter(|&&o| o > 0.0 && o < 1.0).count();
        assert!(partial > 0);
        let mut out = [0.0; VOXEL_DIM];
        let root = RootFrame::new(Vec3::new(1.0, 0.0, -2.0), Vec3::X);
        c.encode_in_root(&root, &mut out);
        // Cell 0's centre (0.5625, 0.0625, -0.4375) seen from a root at (1, 0, -2) facing +X.
        let w = Vec3::new(1.0 - 0.4375, 0.5 - 0.4375, -0.4375);
        let expect = root.point_to_local(w);
        assert!((Vec3::from_slice(&out[0..3]) - expect).length() < 1e-6);
    }
}
