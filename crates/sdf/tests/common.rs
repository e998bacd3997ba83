//! Test fixtures: meshes with analytic insides, and a small deterministic RNG.
#![allow(dead_code, clippy::unwrap_used)]

use hsi_core::glam::Vec3;
use hsi_core::{Category, ObjectId};
use hsi_sdf::SceneBvh;

/// xorshift64*: deterministic points without a dependency.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 40) as f32) / (1u64 << 24) as f32
    }
    pub fn in_box(&mut self, min: Vec3, max: Vec3) -> Vec3 {
        min + (max - min) * Vec3::new(self.next_f32(), self.next_f32(), self.next_f32())
    }
}

/// An icosphere of radius 1 (outward winding), `subdivisions` times refined.
pub fn icosphere(subdivisions: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let f = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = f.iter().map(|t| [v[t[0]], v[t[1]], v[t[2]]]).collect();
    for _ in 0..subdivisions {
        tris = tris
            .iter()
            .flat_map(|[a, b, c]| {
                let (ab, bc, ca) = (
                    ((*a + *b) * 0.5).normalize(),
                    ((*b + *c) * 0.5).normalize(),
                    ((*c + *a) * 0.5).normalize(),
                );
                [[*a, ab, ca], [ab, *b, bc], [ca, bc, *c], [ab, bc, ca]]
            })
            .collect();
    }
    tris
}

/// Inside the convex polyhedron (behind every face plane).
pub fn inside_convex(tris: &[[Vec3; 3]], p: Vec3) -> bool {
    tris.iter().all(|t| {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        n.dot(p - t[0]) < 0.0
    })
}

/// Twelve outward triangles of an axis-aligned box.
pub fn box_tris(min: Vec3, max: Vec3) -> Vec<[Vec3; 3]> {
    let m = hsi_core::TriMesh::cuboid(min, max);
    m.triangles().collect()
}

pub fn bvh_of(tris: &[[Vec3; 3]]) -> SceneBvh {
    let ids = vec![ObjectId(1); tris.len()];
    let cats = vec![Category::Misc; tris.len()];
    SceneBvh::from_triangles(tris, &ids, &cats).unwrap()
}
