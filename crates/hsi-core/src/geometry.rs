//! Small geometric types: rigid-plus-scale transforms, axis-aligned and oriented boxes, and an
//! exact ray-triangle test (used by the anchor estimator and the scene checks; the accelerated
//! queries live in the `sdf` crate).

use glam::{Mat3, Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// Translation, rotation and (per-axis) scale, applied scale first. Stored as TRS rather than a
/// matrix so scene files stay readable and round-trip exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vec3,
    /// Unit quaternion, serialised as `[x, y, z, w]`.
    pub rotation: Quat,
    #[serde(default = "one")]
    pub scale: Vec3,
}

fn one() -> Vec3 {
    Vec3::ONE
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    /// A placement on the floor: translation plus a rotation about +Y by `yaw_rad`.
    pub fn from_translation_yaw(translation: Vec3, yaw_rad: f32) -> Self {
        Transform {
            translation,
            rotation: Quat::from_rotation_y(yaw_rad),
            scale: Vec3::ONE,
        }
    }

    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.rotation * (p * self.scale) + self.translation
    }

    pub fn transform_vector(&self, v: Vec3) -> Vec3 {
        self.rotation * (v * self.scale)
    }

    /// Normals transform by the inverse transpose; the result is re-normalised.
    pub fn transform_normal(&self, n: Vec3) -> Vec3 {
        (self.rotation * (n / self.scale)).normalize_or_zero()
    }

    /// Whether every component is finite and the rotation is (close to) unit length.
    pub fn is_valid(&self) -> bool {
        self.translation.is_finite()
            && self.rotation.is_finite()
            && self.scale.is_finite()
            && (self.rotation.length() - 1.0).abs() < 1e-3
            && self.scale.min_element() > 0.0
    }
}

/// An axis-aligned box. An empty box has `min > max`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Aabb {
        let mut b = Aabb::EMPTY;
        for p in points {
            b.grow(p);
        }
        b
    }

    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    pub fn size(&self) -> Vec3 {
        (self.max - self.min).max(Vec3::ZERO)
    }

    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    /// The eight corners.
    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }
}

/// A box with its own orientation: the tight local box of an object carried into the world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OrientedBox {
    pub center: Vec3,
    pub half_extents_m: Vec3,
    pub rotation: Quat,
}

impl OrientedBox {
    /// The oriented box of `local` (a box in the object frame) under `world_from_object`.
    pub fn from_local_aabb(local: &Aabb, world_from_object: &Transform) -> OrientedBox {
        let half = local.size() * 0.5 * world_from_object.scale.abs();
        OrientedBox {
            center: world_from_object.transform_point(local.center()),
            half_extents_m: half,
            rotation: world_from_object.rotation,
        }
    }

    /// The box axes (columns of the rotation).
    pub fn axes(&self) -> Mat3 {
        Mat3::from_quat(self.rotation)
    }

    pub fn corners(&self) -> [Vec3; 8] {
        let axes = self.axes();
        let h = self.half_extents_m;
        let mut out = [Vec3::ZERO; 8];
        for (i, c) in out.iter_mut().enumerate() {
            let s = Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            *c = self.center + axes * (s * h);
        }
        out
    }

    /// Whether `p` lies inside (or on) the box.
    pub fn contains(&self, p: Vec3) -> bool {
        let local = self.rotation.inverse() * (p - self.center);
        local
            .abs()
            .cmple(self.half_extents_m + Vec3::splat(1e-6))
            .all()
    }
}

/// A hit of a ray on a triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance along the (unit) ray direction.
    pub t: f32,
    /// Geometric normal of the triangle (unit, by winding).
    pub normal: Vec3,
}

/// Möller-Trumbore ray/triangle intersection, two-sided. `dir` need not be unit; `t` is in
/// units of `dir`. Returns `None` for parallel rays and hits behind the origin.
pub fn ray_triangle(origin: Vec3, dir: Vec3, tri: [Vec3; 3]) -> Option<RayHit> {
    let e1 = tri[1] - tri[0];
    let e2 = tri[2] - tri[0];
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - tri[0];
    let u = s.dot(p) * inv;
    if !(-1e-6..=1.0 + 1e-6).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv;
    if v < -1e-6 || u + v > 1.0 + 1e-6 {
        return None;
    }
    let t = e2.dot(q) * inv;
    if t < 0.0 {
        return None;
    }
    Some(RayHit {
        t,
        normal: e1.cross(e2).normalize_or_zero(),
    })
}

/// Area of a triangle.
pub fn triangle_area(tri: [Vec3; 3]) -> f32 {
    0.5 * (tri[1] - tri[0]).cross(tri[2] - tri[0]).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_triangle_from_above() {
        let tri = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ];
        let hit = ray_triangle(Vec3::new(0.2, 1.0, 0.2), Vec3::NEG_Y, tri).unwrap();
        assert!((hit.t - 1.0).abs() < 1e-6);
        assert!(ray_triangle(Vec3::new(0.8, 1.0, 0.8), Vec3::NEG_Y, tri).is_none());
        assert!(ray_triangle(Vec3::new(0.2, -1.0, 0.2), Vec3::NEG_Y, tri).is_none());
    }

    #[test]
    fn transform_roundtrips_points_and_normals() {
        let t = Transform {
            translation: Vec3::new(1.0, 2.0, 3.0),
            rotation: Quat::from_rotation_y(0.7),
            scale: Vec3::new(2.0, 1.0, 0.5),
        };
        let p = Vec3::new(0.3, -0.2, 0.9);
        let m = t.to_mat4();
        assert!((m.transform_point3(p) - t.transform_point(p)).length() < 1e-5);
        // A normal stays perpendicular to a transformed tangent.
        let tangent = Vec3::new(1.0, 1.0, 0.0);
        let normal = Vec3::new(1.0, -1.0, 0.0).normalize();
        let dot = t.transform_vector(tangent).dot(t.transform_normal(normal));
        assert!(dot.abs() < 1e-5);
    }

    #[test]
    fn oriented_box_contains_its_corners() {
        let local = Aabb {
            min: Vec3::new(-1.0, 0.0, -0.5),
            max: Vec3::new(1.0, 1.0, 0.5),
        };
        let t = Transform::from_translation_yaw(Vec3::new(3.0, 0.0, 1.0), 0.4);
        let obb = OrientedBox::from_local_aabb(&local, &t);
        for c in local.corners() {
            assert!(obb.contains(t.transform_point(c)));
        }
        assert!(!obb.contains(Vec3::new(3.0, 2.0, 1.0)));
    }
}
