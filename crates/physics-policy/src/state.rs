//! The observation layout. The character part is IsaacGymEnvs' 105-D AMP observation
//! (`compute_humanoid_observations`) in hsi axes; InterPhys adds the object's position and
//! 6-D orientation (114-D); the task's goal follows. Everything is in the character's heading
//! frame (yaw of the pelvis removed) relative to the pelvis.
//!
//! | offset | size | what |
//! |---|---|---|
//! | 0 | 1 | pelvis height above the floor |
//! | 1 | 6 | pelvis rotation, heading removed, as two columns (forward +Z, up +Y) |
//! | 7 | 3 | pelvis linear velocity |
//! | 10 | 3 | pelvis angular velocity |
//! | 13 | 52 | joint rotations: 8 ball joints x 6-D, then 4 hinge angles |
//! | 65 | 28 | joint velocities (action layout) |
//! | 93 | 12 | hands and feet positions |
//! | 105 | 3 | object position |
//! | 108 | 6 | object rotation (6-D) |
//! | 114 | goal | see [`crate::task`] |
//!
//! An object (and its goal points) farther than [`crate::EnvConfig::observe_within_m`] from the
//! pelvis is observed at that distance in its true direction ([`shift_within`]).

use crate::humanoid::{BODY_COUNT, DOF_OFFSETS, HumanoidSpec, JOINT_BODIES, JointKind, KEY_BODIES};
use crate::sim::BodyStates;
use glam::{Quat, Vec3};

/// Size of the character part.
pub const CHAR_OBS: usize = 105;
/// Size of the character and object parts.
pub const CHAR_OBJ_OBS: usize = 114;
pub const OFFSET_JOINT_ROT: usize = 13;
pub const OFFSET_JOINT_VEL: usize = 65;
pub const OFFSET_KEY_POS: usize = 93;
pub const OFFSET_OBJECT: usize = 105;

/// The rotation that removes the pelvis's heading (its yaw about +Y).
pub fn heading_inverse(root: Quat) -> Quat {
    Quat::from_rotation_y(-heading(root))
}

/// Yaw of a direction (radians about +Y, 0 = along +Z), from its horizontal part.
pub fn yaw_of(direction: Vec3) -> f32 {
    direction.x.atan2(direction.z)
}

/// Heading angle (radians about +Y, 0 = facing +Z; 0 when the forward axis is vertical).
pub fn heading(root: Quat) -> f32 {
    let f = root * Vec3::Z;
    if f.x.abs() + f.z.abs() < 1e-6 {
        0.0
    } else {
        yaw_of(f)
    }
}

/// Two columns of a rotation: where +Z (forward) and +Y (up) go.
pub fn six_d(q: Quat, out: &mut [f32]) {
    let f = q * Vec3::Z;
    let u = q * Vec3::Y;
    out[..6].copy_from_slice(&[f.x, f.y, f.z, u.x, u.y, u.z]);
}

/// Angle of a rotation about hsi X (hinges).
pub fn hinge_angle(q: Quat) -> f32 {
    let q = if q.w < 0.0 { -q } else { q };
    2.0 * q.x.atan2(q.w)
}

/// Writes the 105 character features of `s` into `out[..105]`.
pub fn character_features(spec: &HumanoidSpec, s: &BodyStates, out: &mut [f32]) {
    let root = s.rotation[0];
    let hinv = heading_inverse(root);
    out[0] = s.position[0].y;
    six_d(hinv * root, &mut out[1..7]);
    let v = hinv * s.linvel[0];
    let w = hinv * s.angvel[0];
    out[7..10].copy_from_slice(&v.to_array());
    out[10..13].copy_from_slice(&w.to_array());
    let mut ball = 0;
    let mut hinge = 0;
    for (j, &b) in JOINT_BODIES.iter().enumerate() {
        let parent = spec.bodies[b].parent.unwrap_or(0);
        let local = s.rotation[parent].inverse() * s.rotation[b];
        let rel_w = s.rotation[parent].inverse() * (s.angvel[b] - s.angvel[parent]);
        let o = DOF_OFFSETS[j];
        match spec.bodies[b].joint {
            JointKind::Ball { .. } => {
                six_d(local, &mut out[OFFSET_JOINT_ROT + 6 * ball..]);
                out[OFFSET_JOINT_VEL + o..OFFSET_JOINT_VEL + o + 3]
                    .copy_from_slice(&rel_w.to_array());
                ball += 1;
            }
            _ => {
                out[OFFSET_JOINT_ROT + 48 + hinge] = hinge_angle(local);
                out[OFFSET_JOINT_VEL + o] = rel_w.x;
                hinge += 1;
            }
        }
    }
    for (k, &b) in KEY_BODIES.iter().enumerate() {
        let p = hinv * (s.position[b] - s.position[0]);
        out[OFFSET_KEY_POS + 3 * k..OFFSET_KEY_POS + 3 * k + 3].copy_from_slice(&p.to_array());
    }
}

/// Writes an object's position and rotation relative to the character into `out[..9]`.
pub fn object_features(s: &BodyStates, position: Vec3, rotation: Quat, out: &mut [f32]) {
    let hinv = heading_inverse(s.rotation[0]);
    let p = hinv * (position - s.position[0]);
    out[..3].copy_from_slice(&p.to_array());
    six_d(hinv * rotation, &mut out[3..9]);
}

/// The horizontal shift that brings `p` to `max_m` from the pelvis when it lies farther, zero
/// otherwise (and for an infinite `max_m`). A policy trained on objects a few metres away met
/// farther ones with inputs it had never seen and fell within 1-2 s; shifted, it perceives a far
/// object at `max_m` in its true direction and walks on until the real one is in range.
pub fn shift_within(s: &BodyStates, p: Vec3, max_m: f32) -> Vec3 {
    let d = Vec3::new(p.x - s.position[0].x, 0.0, p.z - s.position[0].z);
    let len = d.length();
    if len > max_m {
        d * (max_m / len - 1.0)
    } else {
        Vec3::ZERO
    }
}

/// A world point in the character's heading frame, relative to the pelvis.
pub fn local_point(s: &BodyStates, p: Vec3) -> Vec3 {
    heading_inverse(s.rotation[0]) * (p - s.position[0])
}

/// World position of the head's centre (the head sphere, 0.175 m above the neck joint).
pub fn head_center(s: &BodyStates) -> Vec3 {
    s.position[crate::humanoid::HEAD]
        + s.rotation[crate::humanoid::HEAD] * Vec3::new(0.0, 0.175, 0.0)
}

/// True when every number of `s` is finite.
pub fn is_finite(s: &BodyStates) -> bool {
    (0..BODY_COUNT).all(|b| {
        s.position[b].is_finite()
            && s.rotation[b].is_finite()
            && s.linvel[b].is_finite()
            && s.angvel[b].is_finite()
    })
}
