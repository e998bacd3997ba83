//! Rest-aligned retargeting onto the canonical skeleton, shared by the importers.
//!
//! Each mapped bone keeps its world direction: the source joint's world rotation relative to
//! its own rest (`src_world(t) * src_rest^-1`) times a rest alignment `A_j` (the shortest
//! rotation taking the target's rest bone direction to the source's) is the target's world
//! rotation; local rotations follow from the parents. Source joints between mapped ones (CMU's
//! `LowerBack`, Rigify's twist bones) fold into the next mapped joint because only world
//! rotations are read. The root path is scaled by the ratio of hip heights so the feet stay on
//! the ground.

use super::Pose;
use crate::skeleton::{JOINT_COUNT, JOINT_NAMES, PARENTS};
use glam::{Quat, Vec3};

/// The child whose direction defines joint `j`'s bone: the midline child where there is one
/// (spine3 -> neck, not a collar), else the first.
pub(crate) fn bone_child(j: usize) -> Option<usize> {
    let children = || (0..JOINT_COUNT).filter(move |&c| PARENTS[c] == j as i8);
    children()
        .find(|&c| super::mirror_joint(c) == c)
        .or_else(|| children().next())
}

/// A source skeleton's rest, on the canonical joints, and what retargeting needs from it.
pub(crate) struct Retargeter {
    align: [Quat; JOINT_COUNT],
    src_rest_inv: [Quat; JOINT_COUNT],
    scale: f32,
    ground_y: f32,
    rest_pelvis: Vec3,
}

impl Retargeter {
    /// `rest`: the target's rest joints (feet at `ground_y`). `src_rest_pos` and
    /// `src_rest_rot`: world rest positions and rotations of the source joint mapped to each
    /// canonical joint, metres, Y up, +Z forward. `src_hip_height_m`: the source pelvis height
    /// above its floor at rest.
    pub(crate) fn new(
        rest: &[Vec3; JOINT_COUNT],
        ground_y: f32,
        src_rest_pos: &[Vec3; JOINT_COUNT],
        src_rest_rot: &[Quat; JOINT_COUNT],
        src_hip_height_m: f32,
    ) -> Retargeter {
        let mut align = [Quat::IDENTITY; JOINT_COUNT];
        for (j, a) in align.iter_mut().enumerate() {
            if JOINT_NAMES[j] == "pelvis" {
                continue;
            }
            let Some(c) = bone_child(j) else { continue };
            let dt = (rest[c] - rest[j]).normalize_or_zero();
            let ds = (src_rest_pos[c] - src_rest_pos[j]).normalize_or_zero();
            if dt != Vec3::ZERO && ds != Vec3::ZERO {
                *a = Quat::from_rotation_arc(dt, ds);
            }
        }
        let scale = if src_hip_height_m > 1e-6 {
            (rest[0].y - ground_y) / src_hip_height_m
        } else {
            1.0
        };
        Retargeter {
            align,
            src_rest_inv: src_rest_rot.map(|q| q.normalize().inverse()),
            scale,
            ground_y,
            rest_pelvis: rest[0],
        }
    }

    /// One frame: source world rotations of the mapped joints and the source pelvis position
    /// (metres above the source floor, which is `y = 0`).
    pub(crate) fn pose(&self, src_world_rot: &[Quat; JOINT_COUNT], src_pelvis: Vec3) -> Pose {
        self.pose_from_world(&self.world_rotations(src_world_rot), src_pelvis)
    }

    /// The target's world rotations for source world rotations.
    pub(crate) fn world_rotations(
        &self,
        src_world_rot: &[Quat; JOINT_COUNT],
    ) -> [Quat; JOINT_COUNT] {
        let mut target = [Quat::IDENTITY; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            target[j] = (src_world_rot[j] * self.src_rest_inv[j] * self.align[j]).normalize();
        }
        target
    }

    /// The source world rotations that give target world rotations `world` (the inverse of
    /// [`Self::world_rotations`]).
    pub(crate) fn source_rotations(&self, world: &[Quat; JOINT_COUNT]) -> [Quat; JOINT_COUNT] {
        let mut src = [Quat::IDENTITY; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            src[j] =
                (world[j] * self.align[j].inverse() * self.src_rest_inv[j].inverse()).normalize();
        }
        src
    }

    /// The source pelvis position (above its floor) for a target pose's root.
    pub(crate) fn source_pelvis(&self, pose: &Pose) -> Vec3 {
        let p = pose.root_translation + self.rest_pelvis;
        Vec3::new(p.x, p.y - self.ground_y, p.z) / self.scale
    }

    /// A pose from target world rotations and the source pelvis position.
    pub(crate) fn pose_from_world(&self, world: &[Quat; JOINT_COUNT], src_pelvis: Vec3) -> Pose {
        let mut pose = Pose {
            rotations: locals_from_world(world),
            ..Pose::default()
        };
        let hips = src_pelvis * self.scale;
        pose.root_translation =
            Vec3::new(hips.x, hips.y + self.ground_y, hips.z) - self.rest_pelvis;
        pose
    }
}

/// Local rotations (relative to the parent) from world rotations.
pub(crate) fn locals_from_world(world: &[Quat; JOINT_COUNT]) -> [Quat; JOINT_COUNT] {
    let mut local = [Quat::IDENTITY; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        local[j] = match PARENTS[j] {
            p if p < 0 => world[j],
            p => (world[p as usize].inverse() * world[j]).normalize(),
        };
    }
    local
}

/// Spreads spine3's world rotation relative to the pelvis evenly over spine1-3, for sources
/// with one chest joint (DeepMimic's chest, the physics humanoid's torso).
pub(crate) fn spread_spine(world: &mut [Quat; JOINT_COUNT]) {
    let (s1, s2, s3) = (9, 10, 11);
    debug_assert_eq!(JOINT_NAMES[s1], "spine1");
    debug_assert_eq!(JOINT_NAMES[s3], "spine3");
    let chest = world[0].inverse() * world[s3];
    let step = Quat::IDENTITY.slerp(chest, 1.0 / 3.0);
    world[s1] = (world[0] * step).normalize();
    world[s2] = (world[s1] * step).normalize();
    world[s3] = (world[s2] * step).normalize();
}

/// World rotations of a pose (FK of the local rotations).
pub(crate) fn world_rotations(pose: &Pose) -> [Quat; JOINT_COUNT] {
    let mut w = [Quat::IDENTITY; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        w[j] = match PARENTS[j] {
            p if p < 0 => pose.rotations[j],
            p => (w[p as usize] * pose.rotations[j]).normalize(),
        };
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::joint_index;

    #[test]
    fn spine3_follows_the_neck_and_the_pelvis_the_spine() {
        let spine3 = joint_index("spine3").unwrap();
        assert_eq!(bone_child(spine3), joint_index("neck"));
        assert_eq!(bone_child(0), joint_index("spine1"));
        assert_eq!(bone_child(joint_index("left_wrist").unwrap()), None);
    }

    #[test]
    fn a_source_at_rest_gives_the_aligned_bone_directions() {
        // Source = the target with its arms raised sideways: at rest the target's arm
        // bones take the source's directions.
        let mut rest = [Vec3::ZERO; JOINT_COUNT];
        for (j, r) in rest.iter_mut().enumerate() {
            *r = Vec3::new(j as f32 * 0.01, 1.0 - 0.02 * j as f32, 0.005 * j as f32);
        }
        let mut src = rest;
        let le = joint_index("left_elbow").unwrap();
        let ls = joint_index("left_shoulder").unwrap();
        src[le] = src[ls] + Vec3::new(0.3, 0.0, 0.0);
        src[le + 1] = src[le] + Vec3::new(0.25, 0.0, 0.0);
        let r = Retargeter::new(&rest, 0.0, &src, &[Quat::IDENTITY; JOINT_COUNT], 1.0);
        let pose = r.pose(&[Quat::IDENTITY; JOINT_COUNT], Vec3::new(0.0, 1.0, 0.0));
        let pos = super::super::joint_positions(&rest, &pose);
        let d = (pos[le] - pos[ls]).normalize();
        assert!((d - Vec3::X).length() < 1e-5, "{d}");
        // Bone lengths are the target's.
        let len = (rest[le] - rest[ls]).length();
        assert!(((pos[le] - pos[ls]).length() - len).abs() < 1e-6);
    }
}
