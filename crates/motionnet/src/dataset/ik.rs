//! Analytic two-bone IK on the canonical skeleton: legs (hip, knee, ankle) and arms
//! (shoulder, elbow, wrist). Both chains have two bones, so the law-of-cosines solution is
//! exact where CCD or FABRIK would iterate towards it.

use crate::features::world_joints;
use hsi_core::glam::{Quat, Vec3};
use hsi_core::motion::Pose;
use hsi_core::skeleton::{JOINT_COUNT, PARENTS};

/// Chains as (root, middle, end) joint indices.
pub const LEFT_LEG: [usize; 3] = [1, 2, 3];
pub const RIGHT_LEG: [usize; 3] = [5, 6, 7];
pub const LEFT_ARM: [usize; 3] = [13, 14, 15];
pub const RIGHT_ARM: [usize; 3] = [19, 20, 21];

/// Moves `chain`'s end joint to `target` (or as near as the bone lengths allow) by rotating
/// its root and middle joints; the end joint keeps its world orientation, so a planted foot
/// stays flat. Returns the remaining distance to the target.
pub fn solve_two_bone(
    rest: &[Vec3; JOINT_COUNT],
    pose: &mut Pose,
    chain: [usize; 3],
    target: Vec3,
) -> f32 {
    let [r, m, e] = chain;
    let (pos, rot) = world_joints(rest, pose);
    let (h, k, a) = (pos[r], pos[m], pos[e]);
    let (l1, l2) = ((k - h).length(), (a - k).length());
    if l1 < 1e-6 || l2 < 1e-6 || !target.is_finite() {
        return (a - target).length();
    }
    let reach = (target - h)
        .length()
        .clamp((l1 - l2).abs() + 1e-4, l1 + l2 - 1e-4);
    let interior = |u: Vec3, v: Vec3| u.normalize().dot(v.normalize()).clamp(-1.0, 1.0).acos();
    let current = interior(h - k, a - k);
    let desired = ((l1 * l1 + l2 * l2 - reach * reach) / (2.0 * l1 * l2))
        .clamp(-1.0, 1.0)
        .acos();
    let mut axis = (k - h).cross(a - k);
    if axis.length_squared() < 1e-10 {
        // Straight chain: bend about the root's own sideways axis.
        axis = rot[r] * Vec3::X;
    }
    let bend = Quat::from_axis_angle(axis.normalize(), current - desired);
    let a_bent = k + bend * (a - k);
    let swing = Quat::from_rotation_arc(
        (a_bent - h).normalize_or(Vec3::NEG_Y),
        (target - h).normalize_or(Vec3::NEG_Y),
    );
    let world_root = swing * rot[r];
    let world_mid = swing * bend * rot[m];
    let parent = match PARENTS[r] {
        p if p < 0 => Quat::IDENTITY,
        p => rot[p as usize],
    };
    pose.rotations[r] = (parent.inverse() * world_root).normalize();
    pose.rotations[m] = (world_root.inverse() * world_mid).normalize();
    pose.rotations[e] = (world_mid.inverse() * rot[e]).normalize();
    let (after, _) = world_joints(rest, pose);
    (after[e] - target).length()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rest() -> [Vec3; JOINT_COUNT] {
        let mut r = [Vec3::ZERO; JOINT_COUNT];
        r[0] = Vec3::new(0.0, 0.95, 0.0);
        r[1] = Vec3::new(0.09, 0.87, 0.0);
        r[2] = Vec3::new(0.09, 0.47, 0.0);
        r[3] = Vec3::new(0.09, 0.07, -0.03);
        r[4] = Vec3::new(0.09, 0.01, 0.1);
        r
    }

    #[test]
    fn a_reachable_target_is_met_and_the_foot_keeps_its_orientation() {
        let rest = rest();
        let mut pose = Pose::default();
        pose.rotations[1] = Quat::from_rotation_x(-0.3);
        let (_, before) = world_joints(&rest, &pose);
        for target in [
            Vec3::new(0.1, 0.25, 0.2),
            Vec3::new(0.2, 0.5, -0.2),
            Vec3::new(0.05, 0.15, 0.0),
        ] {
            let mut p = pose;
            let miss = solve_two_bone(&rest, &mut p, LEFT_LEG, target);
            assert!(miss < 1e-4, "{target}: {miss}");
            let (pos, rot) = world_joints(&rest, &p);
            assert!((pos[3] - target).length() < 1e-4);
            assert!(rot[3].angle_between(before[3]) < 1e-3);
            // Bone lengths are rigid by construction; the hip did not move.
            assert!((pos[1] - Vec3::new(0.09, 0.87, 0.0)).length() < 1e-5);
        }
    }

    #[test]
    fn an_unreachable_target_stretches_towards_it() {
        let rest = rest();
        let mut p = Pose::default();
        let target = Vec3::new(0.09, -1.0, 0.0);
        let miss = solve_two_bone(&rest, &mut p, LEFT_LEG, target);
        let (pos, _) = world_joints(&rest, &p);
        assert!((miss - (target - pos[3]).length()).abs() < 1e-5);
        assert!(pos[3].y < 0.1 && miss > 1.0);
    }
}
