//! Small test scenes built from triangles.
#![allow(dead_code)]

use hsi_core::glam::Vec3;

/// Two triangles of an axis-aligned rectangle at height `y` facing up.
pub fn quad(min_x: f32, min_z: f32, max_x: f32, max_z: f32, y: f32) -> [[Vec3; 3]; 2] {
    let a = Vec3::new(min_x, y, min_z);
    let b = Vec3::new(max_x, y, min_z);
    let c = Vec3::new(max_x, y, max_z);
    let d = Vec3::new(min_x, y, max_z);
    [[a, c, b], [a, d, c]]
}

/// The 12 triangles of a box (outward winding is irrelevant to the bake).
pub fn cuboid(min: Vec3, max: Vec3) -> Vec<[Vec3; 3]> {
    let m = hsi_core::TriMesh::cuboid(min, max);
    m.triangles().collect()
}

/// A 6 m x 6 m floor with a 2 m x 2 m, 1 m tall block in its middle.
pub fn floor_with_block() -> Vec<[Vec3; 3]> {
    let mut t: Vec<[Vec3; 3]> = quad(-3.0, -3.0, 3.0, 3.0, 0.0).to_vec();
    t.extend(cuboid(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 1.0, 1.0)));
    t
}

/// Distance in x-z from `p` to the block's footprint `[-1, 1]^2`.
pub fn block_distance(p: Vec3) -> f32 {
    let dx = (p.x.abs() - 1.0).max(0.0);
    let dz = (p.z.abs() - 1.0).max(0.0);
    (dx * dx + dz * dz).sqrt()
}
