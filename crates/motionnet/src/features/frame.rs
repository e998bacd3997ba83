//! A character's frame in world space (what the dataset composer and the runtime produce) and
//! the ground-projected root frame every feature is expressed in.

use super::layout::ACTION_COUNT;
use hsi_core::glam::{Quat, Vec2, Vec3};
use hsi_core::skeleton::JOINT_COUNT;

/// One frame of a character in world space, with its labels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CharacterFrame {
    pub positions: [Vec3; JOINT_COUNT],
    /// World rotation of each joint (identity = the rest A-pose, +Z forward, +Y up).
    pub rotations: [Quat; JOINT_COUNT],
    /// What the body is doing (idle, walk, run, sit, liedown), weights in 0..=1.
    pub style: [f32; ACTION_COUNT],
    /// pelvis, right_wrist, left_wrist, right_ankle, left_ankle, in 0..=1.
    pub contacts: [f32; 5],
    /// Where the character is going and what it will do there (world).
    pub goal_position: Vec3,
    pub goal_forward: Vec3,
    pub goal_action: [f32; ACTION_COUNT],
}

/// Rigid FK of a pose: world positions and rotations of every joint.
pub use hsi_core::motion::world_joints;

/// A yaw-only frame on the floor: origin and horizontal unit forward (+Z of the frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootFrame {
    pub position: Vec3,
    /// Unit, horizontal.
    pub forward: Vec3,
}

/// Joints SAMP's root uses: hips and shoulders (left, right).
const LEFT_HIP: usize = 1;
const RIGHT_HIP: usize = 5;
const LEFT_SHOULDER: usize = 13;
const RIGHT_SHOULDER: usize = 19;

impl RootFrame {
    /// SAMP's root: the pelvis projected to the floor at `floor_y`, facing the horizontal
    /// normal of the hip and shoulder lines (the body's left is +X when it faces +Z).
    pub fn from_joints(positions: &[Vec3; JOINT_COUNT], floor_y: f32) -> RootFrame {
        let across = (positions[LEFT_HIP] - positions[RIGHT_HIP])
            + (positions[LEFT_SHOULDER] - positions[RIGHT_SHOULDER]);
        let p = positions[0];
        RootFrame::new(
            Vec3::new(p.x, floor_y, p.z),
            Vec3::new(-across.z, 0.0, across.x),
        )
    }

    /// A frame at `position` facing `forward` projected to the floor plane (+Z if degenerate).
    pub fn new(position: Vec3, forward: Vec3) -> RootFrame {
        let f = Vec3::new(forward.x, 0.0, forward.z).normalize_or(Vec3::Z);
        RootFrame {
            position,
            forward: f,
        }
    }

    /// A frame from 2D features: position xz on the floor and direction xz.
    pub fn from_xz(position: Vec2, direction: Vec2) -> RootFrame {
        RootFrame::new(
            Vec3::new(position.x, 0.0, position.y),
            Vec3::new(direction.x, 0.0, direction.y),
        )
    }

    /// The frame's rotation (about +Y, taking +Z to `forward`).
    pub fn rotation(&self) -> Quat {
        Quat::from_rotation_y(self.forward.x.atan2(self.forward.z))
    }

    /// `local_from_world` applied to a direction.
    #[inline]
    pub fn vector_to_local(&self, v: Vec3) -> Vec3 {
        let (s, c) = (self.forward.x, self.forward.z);
        Vec3::new(v.x * c - v.z * s, v.y, v.x * s + v.z * c)
    }

    /// `local_from_world` applied to a point.
    #[inline]
    pub fn point_to_local(&self, p: Vec3) -> Vec3 {
        self.vector_to_local(p - self.position)
    }

    /// `world_from_local` applied to a direction.
    #[inline]
    pub fn vector_to_world(&self, v: Vec3) -> Vec3 {
        let (s, c) = (self.forward.x, self.forward.z);
        Vec3::new(v.x * c + v.z * s, v.y, -v.x * s + v.z * c)
    }

    /// `world_from_local` applied to a point.
    #[inline]
    pub fn point_to_world(&self, p: Vec3) -> Vec3 {
        self.vector_to_world(p) + self.position
    }

    /// This frame expressed in `other`'s local coordinates.
    pub fn relative_to(&self, other: &RootFrame) -> RootFrame {
        RootFrame {
            position: other.point_to_local(self.position),
            forward: other.vector_to_local(self.forward),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_and_world_are_inverse_and_match_the_quaternion() {
        let f = RootFrame::new(Vec3::new(1.0, 0.0, -2.0), Vec3::new(0.6, 0.3, 0.8));
        let p = Vec3::new(0.3, 1.2, -0.7);
        assert!((f.point_to_world(f.point_to_local(p)) - p).length() < 1e-6);
        let q = f.rotation();
        assert!((q * Vec3::Z - f.forward).length() < 1e-6);
        assert!((f.vector_to_world(p) - q * p).length() < 1e-6);
        assert!(f.vector_to_local(f.forward).distance(Vec3::Z) < 1e-6);
    }

    #[test]
    fn the_root_faces_where_the_body_faces() {
        let mut j = [Vec3::ZERO; JOINT_COUNT];
        // A body facing -X: its left (hips, shoulders) is towards +Z.
        j[0] = Vec3::new(2.0, 0.9, 3.0);
        j[LEFT_HIP] = Vec3::new(2.0, 0.9, 3.1);
        j[RIGHT_HIP] = Vec3::new(2.0, 0.9, 2.9);
        j[LEFT_SHOULDER] = Vec3::new(2.0, 1.4, 3.2);
        j[RIGHT_SHOULDER] = Vec3::new(2.0, 1.4, 2.8);
        let r = RootFrame::from_joints(&j, 0.0);
        assert!(r.forward.distance(-Vec3::X) < 1e-6, "{}", r.forward);
        assert_eq!(r.position, Vec3::new(2.0, 0.0, 3.0));
    }
}
