//! Indexed triangle meshes, the geometry every object carries.

use crate::error::{HsiError, Result};
use crate::geometry::{Aabb, Transform};
use glam::Vec3;

/// An indexed triangle mesh in its object's frame. Normals are per vertex.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
}

impl TriMesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len()
    }

    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// The corners of triangle `i`. Panics only if the mesh was not validated and `i` is
    /// out of range; all meshes built or loaded by `hsi-core` are validated.
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.indices[i];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// Iterates over all triangles as corner positions.
    pub fn triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        (0..self.indices.len()).map(|i| self.triangle(i))
    }

    pub fn aabb(&self) -> Aabb {
        Aabb::from_points(self.positions.iter().copied())
    }

    /// Checks what a loader cannot trust: finite coordinates, indices in range and normals
    /// matching the positions. `name` is used in the error message.
    pub fn validate(&self, name: &str) -> Result<()> {
        let err = |reason: String| HsiError::InvalidMesh {
            name: name.to_string(),
            reason,
        };
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(err(format!("vertex {i} has a non-finite coordinate")));
        }
        if self.normals.len() != self.positions.len() {
            return Err(err(format!(
                "{} normals for {} vertices",
                self.normals.len(),
                self.positions.len()
            )));
        }
        if let Some(i) = self.normals.iter().position(|n| !n.is_finite()) {
            return Err(err(format!("normal {i} has a non-finite component")));
        }
        let n = self.positions.len();
        for (t, tri) in self.indices.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&v| v as usize >= n) {
                return Err(err(format!(
                    "triangle {t} uses vertex {bad}, but there are only {n} vertices"
                )));
            }
        }
        Ok(())
    }

    /// Area-weighted vertex normals from the triangles (used when a file has none).
    pub fn recompute_normals(&mut self) {
        let mut normals = vec![Vec3::ZERO; self.positions.len()];
        for tri in &self.indices {
            let [a, b, c] = tri.map(|v| self.positions[v as usize]);
            let n = (b - a).cross(c - a);
            for &v in tri {
                normals[v as usize] += n;
            }
        }
        for n in &mut normals {
            *n = n.try_normalize().unwrap_or(Vec3::Y);
        }
        self.normals = normals;
    }

    /// Appends `other` carried by `transform`.
    pub fn append_transformed(&mut self, other: &TriMesh, transform: &Transform) {
        let base = self.positions.len() as u32;
        self.positions.extend(
            other
                .positions
                .iter()
                .map(|&p| transform.transform_point(p)),
        );
        self.normals
            .extend(other.normals.iter().map(|&n| transform.transform_normal(n)));
        self.indices
            .extend(other.indices.iter().map(|t| t.map(|v| v + base)));
        // A mirroring transform flips the winding; restore it so normals stay outward.
        let s = transform.scale;
        if s.x * s.y * s.z < 0.0 {
            let start = self.indices.len() - other.indices.len();
            for t in &mut self.indices[start..] {
                t.swap(1, 2);
            }
        }
    }

    /// An axis-aligned cuboid from `min` to `max` with flat, outward normals (24 vertices).
    pub fn cuboid(min: Vec3, max: Vec3) -> TriMesh {
        let mut mesh = TriMesh::default();
        mesh.push_cuboid(min, max);
        mesh
    }

    /// Appends an axis-aligned cuboid (see [`TriMesh::cuboid`]).
    pub fn push_cuboid(&mut self, min: Vec3, max: Vec3) {
        // Each face: outward normal and its four corners counter-clockwise seen from outside.
        let (a, b) = (min, max);
        let faces: [(Vec3, [Vec3; 4]); 6] = [
            (
                Vec3::X,
                [
                    Vec3::new(b.x, a.y, b.z),
                    Vec3::new(b.x, a.y, a.z),
                    Vec3::new(b.x, b.y, a.z),
                    Vec3::new(b.x, b.y, b.z),
                ],
            ),
            (
                Vec3::NEG_X,
                [
                    Vec3::new(a.x, a.y, a.z),
                    Vec3::new(a.x, a.y, b.z),
                    Vec3::new(a.x, b.y, b.z),
                    Vec3::new(a.x, b.y, a.z),
                ],
            ),
            (
                Vec3::Y,
                [
                    Vec3::new(a.x, b.y, b.z),
                    Vec3::new(b.x, b.y, b.z),
                    Vec3::new(b.x, b.y, a.z),
                    Vec3::new(a.x, b.y, a.z),
                ],
            ),
            (
                Vec3::NEG_Y,
                [
                    Vec3::new(a.x, a.y, a.z),
                    Vec3::new(b.x, a.y, a.z),
                    Vec3::new(b.x, a.y, b.z),
                    Vec3::new(a.x, a.y, b.z),
                ],
            ),
            (
                Vec3::Z,
                [
                    Vec3::new(a.x, a.y, b.z),
                    Vec3::new(b.x, a.y, b.z),
                    Vec3::new(b.x, b.y, b.z),
                    Vec3::new(a.x, b.y, b.z),
                ],
            ),
            (
                Vec3::NEG_Z,
                [
                    Vec3::new(b.x, a.y, a.z),
                    Vec3::new(a.x, a.y, a.z),
                    Vec3::new(a.x, b.y, a.z),
                    Vec3::new(b.x, b.y, a.z),
                ],
            ),
        ];
        for (normal, quad) in faces {
            let base = self.positions.len() as u32;
            self.positions.extend_from_slice(&quad);
            self.normals.extend_from_slice(&[normal; 4]);
            self.indices.push([base, base + 1, base + 2]);
            self.indices.push([base, base + 2, base + 3]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuboid_winding_matches_normals() {
        let m = TriMesh::cuboid(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        m.validate("cuboid").unwrap();
        assert_eq!(m.triangle_count(), 12);
        for (i, tri) in m.triangles().enumerate() {
            let geometric = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
            let stored = m.normals[m.indices[i][0] as usize];
            assert!(geometric.dot(stored) > 0.999, "triangle {i}");
        }
        // Divergence theorem: the enclosed volume is 6 m^3.
        let volume: f32 = m.triangles().map(|[a, b, c]| a.dot(b.cross(c)) / 6.0).sum();
        assert!((volume - 6.0).abs() < 1e-4);
    }

    #[test]
    fn validate_rejects_bad_meshes() {
        let mut m = TriMesh::cuboid(Vec3::ZERO, Vec3::ONE);
        m.indices.push([0, 1, 99]);
        assert!(
            m.validate("x")
                .unwrap_err()
                .to_string()
                .contains("vertex 99")
        );
        let mut m = TriMesh::cuboid(Vec3::ZERO, Vec3::ONE);
        m.positions[3].y = f32::NAN;
        assert!(
            m.validate("x")
                .unwrap_err()
                .to_string()
                .contains("non-finite")
        );
    }
}
