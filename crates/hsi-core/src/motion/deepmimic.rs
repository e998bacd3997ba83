//! DeepMimic motion files (`humanoid3d_*.txt`: JSON `{"Loop", "Frames"}`, each frame `[dt,
//! root position 3, root quaternion 4 (w first), chest 4, neck 4, right hip 4, right knee 1,
//! right ankle 4, right shoulder 4, right elbow 1, left hip 4, left knee 1, left ankle 4, left
//! shoulder 4, left elbow 1]`), retargeted onto the canonical skeleton.
//!
//! DeepMimic's humanoid is Y up, faces +X, has its right side at +Z and stands with its arms
//! down at rest. Retargeting keeps each bone's world direction: the target's world rotation is
//! the source's times a rest alignment `A_j` (the rotation taking the target's rest bone
//! direction to the source's), and local rotations follow. The chest rotation is shared evenly
//! by spine1-3; collars, wrists, feet and the head stay at rest. The root path is scaled by the
//! ratio of hip heights so the feet stay on the ground.

use super::retarget::{locals_from_world, spread_spine};
use super::{MotionClip, Pose};
use crate::error::{HsiError, Result};
use crate::skeleton::{JOINT_COUNT, joint_index};
use glam::{Mat3, Quat, Vec3};
use std::path::Path;

/// hsi from DeepMimic axes: x = -z, y = y, z = x.
fn to_hsi(v: Vec3) -> Vec3 {
    Vec3::new(-v.z, v.y, v.x)
}

fn rot_to_hsi(q: Quat) -> Quat {
    let c = Mat3::from_cols(Vec3::new(0.0, 0.0, 1.0), Vec3::Y, Vec3::new(-1.0, 0.0, 0.0));
    Quat::from_mat3(&(c * Mat3::from_quat(q) * c.transpose())).normalize()
}

/// Source joints in file order with their canonical targets and DeepMimic rest bone
/// directions (to the child, in DeepMimic axes).
const SOURCE: [(&str, &str, usize, [f32; 3]); 13] = [
    ("root", "pelvis", 4, [0.0, 1.0, 0.0]),
    ("chest", "spine3", 4, [0.0, 1.0, 0.0]),
    ("neck", "neck", 4, [0.0, 1.0, 0.0]),
    ("right_hip", "right_hip", 4, [0.0, -1.0, 0.0]),
    ("right_knee", "right_knee", 1, [0.0, -1.0, 0.0]),
    ("right_ankle", "right_ankle", 4, [1.0, 0.0, 0.0]),
    ("right_shoulder", "right_shoulder", 4, [0.0, -1.0, 0.0]),
    ("right_elbow", "right_elbow", 1, [0.0, -1.0, 0.0]),
    ("left_hip", "left_hip", 4, [0.0, -1.0, 0.0]),
    ("left_knee", "left_knee", 1, [0.0, -1.0, 0.0]),
    ("left_ankle", "left_ankle", 4, [1.0, 0.0, 0.0]),
    ("left_shoulder", "left_shoulder", 4, [0.0, -1.0, 0.0]),
    ("left_elbow", "left_elbow", 1, [0.0, -1.0, 0.0]),
];

/// DeepMimic's standing hip height (root above the ground), metres.
const SOURCE_HIP_HEIGHT_M: f32 = 0.85;

fn bad(path: &Path, reason: impl Into<String>) -> HsiError {
    HsiError::MotionFile {
        path: path.to_path_buf(),
        clip: path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("clip")
            .to_string(),
        reason: reason.into(),
    }
}

/// The canonical rest direction of the bone from joint `j` to the child the source bone
/// points at.
fn target_child(j: usize) -> Option<usize> {
    let name = crate::skeleton::JOINT_NAMES[j];
    let child = match name {
        "right_hip" => "right_knee",
        "right_knee" => "right_ankle",
        "right_ankle" => "right_foot",
        "left_hip" => "left_knee",
        "left_knee" => "left_ankle",
        "left_ankle" => "left_foot",
        "right_shoulder" => "right_elbow",
        "right_elbow" => "right_wrist",
        "left_shoulder" => "left_elbow",
        "left_elbow" => "left_wrist",
        _ => return None,
    };
    joint_index(child)
}

/// Loads a DeepMimic clip and retargets it onto a skeleton with rest joints `rest` (e.g.
/// [`crate::body::BodyShape::rest_joints`]); `ground_y` is the rest feet height there.
pub fn load_deepmimic(
    path: &Path,
    rest: &[Vec3; JOINT_COUNT],
    ground_y: f32,
) -> Result<MotionClip> {
    let text = std::fs::read_to_string(path).map_err(|e| HsiError::io(path, e))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(path, format!("not JSON: {e}")))?;
    let frames = json["Frames"]
        .as_array()
        .ok_or_else(|| bad(path, "no `Frames` array"))?;
    if frames.is_empty() {
        return Err(bad(path, "no frames"));
    }
    let looping = json["Loop"].as_str().is_some_and(|s| s == "wrap");
    let width = 1 + 3 + SOURCE.iter().map(|s| s.2).sum::<usize>();
    // Rest alignment per target joint: rotation taking the target rest bone to the source's.
    let mut align = [Quat::IDENTITY; JOINT_COUNT];
    for &(_, target, _, dir) in &SOURCE {
        let Some(j) = joint_index(target) else {
            continue;
        };
        if let Some(c) = target_child(j) {
            let dt = (rest[c] - rest[j]).normalize_or_zero();
            let ds = to_hsi(Vec3::from_array(dir));
            if dt != Vec3::ZERO {
                align[j] = Quat::from_rotation_arc(dt, ds);
            }
        }
    }
    let hip_height = rest[0].y - ground_y;
    let scale = hip_height / SOURCE_HIP_HEIGHT_M;
    let mut poses = Vec::with_capacity(frames.len());
    let mut dt_sum = 0.0f64;
    for (fi, f) in frames.iter().enumerate() {
        let v: Vec<f32> = f
            .as_array()
            .ok_or_else(|| bad(path, format!("frame {fi} is not an array")))?
            .iter()
            .map(|x| x.as_f64().map(|x| x as f32))
            .collect::<Option<_>>()
            .ok_or_else(|| bad(path, format!("frame {fi} has a non-number")))?;
        if v.len() != width {
            return Err(bad(
                path,
                format!(
                    "frame {fi} has {} values, a humanoid3d frame has {width}",
                    v.len()
                ),
            ));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad(path, format!("frame {fi} has a non-finite value")));
        }
        if fi + 1 < frames.len() {
            dt_sum += v[0] as f64;
        }
        // Source world rotations (relative to its rest), in hsi axes.
        let mut world = [Quat::IDENTITY; JOINT_COUNT];
        let mut src_world = [Quat::IDENTITY; 13];
        let mut at = 4;
        let root_pos = to_hsi(Vec3::new(v[1], v[2], v[3]));
        for (si, &(name, target, n, _)) in SOURCE.iter().enumerate() {
            let local = if n == 4 {
                Quat::from_xyzw(v[at + 1], v[at + 2], v[at + 3], v[at]).normalize()
            } else {
                // Knees and elbows bend about DeepMimic's +Z.
                Quat::from_rotation_z(v[at])
            };
            at += n;
            let parent = match name {
                "root" => None,
                "chest" | "right_hip" | "left_hip" => Some(0),
                "neck" | "right_shoulder" | "left_shoulder" => Some(1),
                "right_knee" => Some(3),
                "right_ankle" => Some(4),
                "right_elbow" => Some(6),
                "left_knee" => Some(8),
                "left_ankle" => Some(9),
                "left_elbow" => Some(11),
                _ => None,
            };
            let w = rot_to_hsi(local);
            src_world[si] = match parent {
                Some(p) => (src_world[p] * w).normalize(),
                None => w,
            };
            if let Some(j) = joint_index(target) {
                world[j] = (src_world[si] * align[j]).normalize();
            }
        }
        spread_spine(&mut world);
        // Joints the source lacks follow their parent rigidly.
        for (name, parent) in [
            ("left_foot", 3usize),
            ("right_foot", 7),
            ("head", 16),
            ("left_collar", 11),
            ("right_collar", 11),
            ("left_wrist", 14),
            ("right_wrist", 20),
        ] {
            if let Some(j) = joint_index(name) {
                world[j] = world[parent];
            }
        }
        let mut pose = Pose {
            rotations: locals_from_world(&world),
            ..Pose::default()
        };
        let pelvis_world = Vec3::new(
            root_pos.x * scale,
            root_pos.y * scale + ground_y,
            root_pos.z * scale,
        );
        pose.root_translation = pelvis_world - rest[0];
        poses.push(pose);
    }
    let fps = if frames.len() > 1 && dt_sum > 0.0 {
        ((frames.len() - 1) as f64 / dt_sum) as f32
    } else {
        30.0
    };
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("clip")
        .trim_start_matches("humanoid3d_")
        .to_string();
    let mut clip = MotionClip {
        labels: vec![name.clone()],
        name,
        fps,
        contacts: vec![0; poses.len()],
        poses,
        looping,
    };
    super::label_contacts(&mut clip, rest, ground_y);
    Ok(clip)
}
