//! Poses and motion clips on the canonical 22-joint skeleton.
//!
//! A [`Pose`] holds per-joint rotations in the skeleton's convention (world-aligned axes about
//! the joint, identity = the body's rest A-pose, as in [`crate::body`]) and the root
//! translation. A [`MotionClip`] is a sequence of poses at a fixed rate with per-frame contact
//! flags and action labels. Importers and retargeting build clips; controllers and the viewer
//! read them.

mod bvh;
mod deepmimic;
mod gltf;
mod phys;
mod retarget;
mod root_motion;

pub use bvh::{CMU_NAMES, CMU_SCALE_M, load_bvh};
pub use deepmimic::load_deepmimic;
pub use gltf::{
    GLTF_NAME_MAPS, MESH2MOTION_RIGIFY_NAMES, MESH2MOTION_UE_NAMES, gltf_animation_names,
    labels_from_name, load_gltf,
};
pub use phys::{
    AMP_HIP_HEIGHT_M, PHYS_BODY_NAMES, PHYS_CANONICAL, PHYS_PARENTS, PhysClip, PhysMapping,
    PhysPose, PhysSkeleton, load_amp, load_amp_npy,
};
pub use root_motion::{
    CONTACT_HEIGHT_M, CONTACT_SPEED_M_S, FootSkating, RootMotion, foot_contacts, foot_skating,
    reconstruct_root_motion,
};

use crate::skeleton::{JOINT_COUNT, JOINT_NAMES, PARENTS};
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// One frame of the skeleton.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub root_translation: Vec3,
    pub rotations: [Quat; JOINT_COUNT],
}

impl Default for Pose {
    fn default() -> Self {
        Pose {
            root_translation: Vec3::ZERO,
            rotations: [Quat::IDENTITY; JOINT_COUNT],
        }
    }
}

/// Contact flags of the joints SAMP labels.
pub mod contact {
    pub const PELVIS: u8 = 1;
    pub const LEFT_WRIST: u8 = 2;
    pub const RIGHT_WRIST: u8 = 4;
    pub const LEFT_ANKLE: u8 = 8;
    pub const RIGHT_ANKLE: u8 = 16;
}

/// Swaps each flag with its mirror image.
fn mirror_contacts(c: u8) -> u8 {
    use contact::*;
    let swap = |c: u8, a: u8, b: u8| {
        let (ha, hb) = (c & a != 0, c & b != 0);
        (c & !(a | b)) | if ha { b } else { 0 } | if hb { a } else { 0 }
    };
    swap(swap(c, LEFT_WRIST, RIGHT_WRIST), LEFT_ANKLE, RIGHT_ANKLE)
}

/// Joint index of each joint's mirror image (left <-> right).
pub fn mirror_joint(j: usize) -> usize {
    let name = JOINT_NAMES[j];
    let other = if let Some(rest) = name.strip_prefix("left_") {
        format!("right_{rest}")
    } else if let Some(rest) = name.strip_prefix("right_") {
        format!("left_{rest}")
    } else {
        return j;
    };
    JOINT_NAMES.iter().position(|&n| n == other).unwrap_or(j)
}

impl Pose {
    /// Interpolates towards `other` (`t` in 0..=1): slerp per joint, lerp of the root.
    pub fn lerp(&self, other: &Pose, t: f32) -> Pose {
        let mut out = *self;
        out.root_translation = self.root_translation.lerp(other.root_translation, t);
        for (o, (a, b)) in out
            .rotations
            .iter_mut()
            .zip(self.rotations.iter().zip(&other.rotations))
        {
            *o = a.slerp(*b, t);
        }
        out
    }

    /// The mirror image across the body's sagittal plane (x -> -x): left and right swap, and
    /// each rotation is reflected (`(x, y, z, w) -> (x, -y, -z, w)`).
    pub fn mirrored(&self) -> Pose {
        let mut out = Pose {
            root_translation: self.root_translation * Vec3::new(-1.0, 1.0, 1.0),
            ..Pose::default()
        };
        for j in 0..JOINT_COUNT {
            let q = self.rotations[j];
            out.rotations[mirror_joint(j)] = Quat::from_xyzw(q.x, -q.y, -q.z, q.w);
        }
        out
    }
}

/// A clip of poses at `fps` frames per second.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionClip {
    pub name: String,
    pub fps: f32,
    pub poses: Vec<Pose>,
    /// Per frame, [`contact`] flags.
    pub contacts: Vec<u8>,
    /// Action labels (e.g. `walk`, `sit`), for the whole clip.
    pub labels: Vec<String>,
    /// The clip loops: frame `n` would equal frame 0.
    pub looping: bool,
}

impl MotionClip {
    pub fn frame_count(&self) -> usize {
        self.poses.len()
    }

    /// Time from the first to the last frame.
    pub fn duration_s(&self) -> f32 {
        self.poses.len().saturating_sub(1) as f32 / self.fps
    }

    /// The pose at time `t_s` (clamped, or wrapped when looping), interpolated between frames.
    /// Root translation is not offset per cycle: past the end of a loop the root starts over.
    pub fn sample(&self, t_s: f32) -> Pose {
        let n = self.poses.len();
        if n == 0 {
            return Pose::default();
        }
        if n == 1 || !t_s.is_finite() {
            return self.poses[0];
        }
        let d = self.duration_s();
        // A loop wraps only outside its span, so `sample(duration)` is the last frame (with
        // its root travel), not the first.
        let t = if self.looping && !(0.0..=d).contains(&t_s) {
            t_s.rem_euclid(d)
        } else {
            t_s.clamp(0.0, d)
        };
        let f = t * self.fps;
        let i = (f.floor() as usize).min(n - 2);
        self.poses[i].lerp(&self.poses[i + 1], f - i as f32)
    }

    /// The clip resampled to `fps` (same duration; contacts from the nearest source frame).
    pub fn resampled(&self, fps: f32) -> MotionClip {
        if self.poses.is_empty() || !(fps.is_finite() && fps > 0.0) {
            return self.clone();
        }
        let frames = (self.duration_s() * fps).round() as usize + 1;
        let poses = (0..frames).map(|k| self.sample(k as f32 / fps)).collect();
        let contacts = (0..frames)
            .map(|k| {
                let src = ((k as f32 / fps) * self.fps).round() as usize;
                self.contacts
                    .get(src.min(self.contacts.len().saturating_sub(1)))
                    .copied()
                    .unwrap_or(0)
            })
            .collect();
        MotionClip {
            name: self.name.clone(),
            fps,
            poses,
            contacts,
            labels: self.labels.clone(),
            looping: self.looping,
        }
    }

    /// World joint positions of every frame on rest joints `rest`.
    pub fn joint_positions(&self, rest: &[Vec3; JOINT_COUNT]) -> Vec<[Vec3; JOINT_COUNT]> {
        self.poses
            .iter()
            .map(|p| joint_positions(rest, p))
            .collect()
    }

    /// The mirrored clip (see [`Pose::mirrored`]).
    pub fn mirrored(&self) -> MotionClip {
        MotionClip {
            name: format!("{}_mirrored", self.name),
            fps: self.fps,
            poses: self.poses.iter().map(Pose::mirrored).collect(),
            contacts: self.contacts.iter().map(|&c| mirror_contacts(c)).collect(),
            labels: self.labels.clone(),
            looping: self.looping,
        }
    }
}

/// World joint positions of `pose` on a skeleton with rest joints `rest` (rigid FK).
pub fn joint_positions(rest: &[Vec3; JOINT_COUNT], pose: &Pose) -> [Vec3; JOINT_COUNT] {
    world_joints(rest, pose).0
}

/// World positions and rotations of every joint of `pose` on rest joints `rest` (rigid FK).
pub fn world_joints(
    rest: &[Vec3; JOINT_COUNT],
    pose: &Pose,
) -> ([Vec3; JOINT_COUNT], [Quat; JOINT_COUNT]) {
    let mut rot = [Quat::IDENTITY; JOINT_COUNT];
    let mut pos = [Vec3::ZERO; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        match PARENTS[j] {
            p if p < 0 => {
                rot[j] = pose.rotations[j];
                pos[j] = pose.root_translation + rest[j];
            }
            p => {
                let p = p as usize;
                rot[j] = rot[p] * pose.rotations[j];
                pos[j] = pos[p] + rot[p] * (rest[j] - rest[p]);
            }
        }
    }
    (pos, rot)
}

/// Contact flags from joint heights and speeds: a foot or hand is in contact when it is
/// within 6 cm (ankles: 6 cm above their rest height) of the ground and moving slower than
/// 0.3 m/s; the pelvis when it is lower than 60 % of its standing height.
pub fn label_contacts(clip: &mut MotionClip, rest: &[Vec3; JOINT_COUNT], ground_y: f32) {
    use crate::skeleton::joint_index;
    let pos = clip.joint_positions(rest);
    let n = pos.len();
    let dt = 1.0 / clip.fps.max(1e-3);
    let idx = |name: &str| joint_index(name).unwrap_or(0);
    let joints = [
        (
            idx("left_ankle"),
            contact::LEFT_ANKLE,
            rest[idx("left_ankle")].y - ground_y,
        ),
        (
            idx("right_ankle"),
            contact::RIGHT_ANKLE,
            rest[idx("right_ankle")].y - ground_y,
        ),
        (idx("left_wrist"), contact::LEFT_WRIST, 0.05),
        (idx("right_wrist"), contact::RIGHT_WRIST, 0.05),
    ];
    clip.contacts = (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
            let span = ((b - a) as f32 * dt).max(dt);
            let mut flags = 0u8;
            for &(j, flag, base) in &joints {
                let h = pos[f][j].y - ground_y - base;
                let speed = (pos[b][j] - pos[a][j]).length() / span;
                if h < 0.06 && speed < 0.3 {
                    flags |= flag;
                }
            }
            if pos[f][0].y - ground_y < 0.6 * (rest[0].y - ground_y) {
                flags |= contact::PELVIS;
            }
            flags
        })
        .collect();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::{BodyModel, BodyOutput, BodyPose, BodyShape};

    fn clip() -> MotionClip {
        let poses = (0..25)
            .map(|k| {
                let mut p = Pose::default();
                let t = k as f32 / 24.0;
                p.root_translation = Vec3::new(0.3 * t, 0.9, 1.2 * t);
                p.rotations[1] = Quat::from_rotation_x(-0.5 * (6.0 * t).sin());
                p.rotations[13] = Quat::from_euler(glam::EulerRot::XYZ, 0.2 * t, -0.4, 0.7 * t);
                p
            })
            .collect();
        MotionClip {
            name: "test".into(),
            fps: 24.0,
            poses,
            contacts: (0..25)
                .map(|k| {
                    if k < 12 {
                        contact::LEFT_ANKLE
                    } else {
                        contact::RIGHT_ANKLE | contact::LEFT_WRIST
                    }
                })
                .collect(),
            labels: vec!["walk".into()],
            looping: false,
        }
    }

    #[test]
    fn sampling_hits_frames_and_resampling_keeps_duration() {
        let c = clip();
        for k in [0usize, 7, 24] {
            let p = c.sample(k as f32 / 24.0);
            assert!((p.root_translation - c.poses[k].root_translation).length() < 1e-5);
            assert!(p.rotations[1].angle_between(c.poses[k].rotations[1]) < 1e-3);
        }
        let r = c.resampled(30.0);
        assert_eq!(r.frame_count(), 31);
        assert!((r.duration_s() - c.duration_s()).abs() < 1e-6);
        assert!((r.poses[30].root_translation - c.poses[24].root_translation).length() < 1e-5);
        assert_eq!(r.contacts[0], contact::LEFT_ANKLE);
    }

    #[test]
    fn mirroring_twice_is_identity_and_swaps_sides() {
        let c = clip();
        let m = c.mirrored();
        assert_eq!(m.contacts[0], contact::RIGHT_ANKLE);
        assert_eq!(m.contacts[20], contact::LEFT_ANKLE | contact::RIGHT_WRIST);
        let mm = m.mirrored();
        for (a, b) in mm.poses.iter().zip(&c.poses) {
            assert!((a.root_translation - b.root_translation).length() < 1e-6);
            for j in 0..JOINT_COUNT {
                // |dot| near 1: the same rotation (q and -q alike); acos is too coarse here.
                assert!(a.rotations[j].dot(b.rotations[j]).abs() > 1.0 - 1e-6);
            }
        }
        for j in 0..JOINT_COUNT {
            assert_eq!(mirror_joint(mirror_joint(j)), j);
        }
    }

    #[test]
    fn a_mirrored_pose_poses_the_body_as_the_mirror_image() {
        // On a symmetric rest skeleton the mirrored pose's joints are the reflected joints.
        let Ok(model) = BodyModel::load(&BodyModel::default_path()) else {
            return;
        };
        let mut shape = BodyShape::default();
        model.shape(&[], &mut shape).unwrap();
        for j in 0..JOINT_COUNT {
            let m = mirror_joint(j);
            let r = shape.rest_joints[j];
            shape.rest_joints[m] = Vec3::new(-r.x, r.y, r.z);
        }
        // Symmetrise x = 0 joints.
        for j in 0..JOINT_COUNT {
            if mirror_joint(j) == j {
                shape.rest_joints[j].x = 0.0;
            }
        }
        let c = clip();
        let p = c.poses[17];
        let to_body = |p: &Pose| BodyPose {
            rotations: p.rotations.map(|q| q.to_scaled_axis()),
            translation: p.root_translation,
        };
        let (mut a, mut b) = (BodyOutput::default(), BodyOutput::default());
        model.pose(&shape, &to_body(&p), &mut a).unwrap();
        model.pose(&shape, &to_body(&p.mirrored()), &mut b).unwrap();
        for j in 0..JOINT_COUNT {
            let r = a.joints[j];
            let expect = Vec3::new(-r.x, r.y, r.z);
            assert!(
                (b.joints[mirror_joint(j)] - expect).length() < 1e-4,
                "joint {j}"
            );
        }
    }
}
