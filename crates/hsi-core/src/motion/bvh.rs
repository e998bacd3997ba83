//! BVH motion capture (CMU-style: Y up, ZYX Euler channels, offsets in the file's units),
//! retargeted onto the canonical skeleton by name.
//!
//! Retargeting is [`super::retarget`]'s, with the BVH rest (all channels zero) as the source
//! rest.

use super::MotionClip;
use super::retarget::Retargeter;
use crate::error::{HsiError, Result};
use crate::skeleton::{JOINT_COUNT, joint_index};
use glam::{Quat, Vec3};
use std::path::Path;

/// Canonical joint -> CMU BVH joint name.
pub const CMU_NAMES: [(&str, &str); 22] = [
    ("pelvis", "Hips"),
    ("left_hip", "LeftUpLeg"),
    ("left_knee", "LeftLeg"),
    ("left_ankle", "LeftFoot"),
    ("left_foot", "LeftToeBase"),
    ("right_hip", "RightUpLeg"),
    ("right_knee", "RightLeg"),
    ("right_ankle", "RightFoot"),
    ("right_foot", "RightToeBase"),
    ("spine1", "LowerBack"),
    ("spine2", "Spine"),
    ("spine3", "Spine1"),
    ("left_collar", "LeftShoulder"),
    ("left_shoulder", "LeftArm"),
    ("left_elbow", "LeftForeArm"),
    ("left_wrist", "LeftHand"),
    ("neck", "Neck"),
    ("head", "Head"),
    ("right_collar", "RightShoulder"),
    ("right_shoulder", "RightArm"),
    ("right_elbow", "RightForeArm"),
    ("right_wrist", "RightHand"),
];

/// CMU's BVH unit (the ASF length unit) in metres.
pub const CMU_SCALE_M: f32 = 0.056444;

struct Joint {
    name: String,
    parent: Option<usize>,
    offset: Vec3,
    channels: Vec<String>,
}

fn clip_name(path: &Path) -> String {
    path.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("clip")
        .to_string()
}

fn bad(path: &Path, reason: impl Into<String>) -> HsiError {
    HsiError::MotionFile {
        path: path.to_path_buf(),
        clip: clip_name(path),
        reason: reason.into(),
    }
}

fn bad_joint(path: &Path, joint: &str, reason: impl Into<String>) -> HsiError {
    HsiError::MotionJoint {
        path: path.to_path_buf(),
        clip: clip_name(path),
        joint: joint.to_string(),
        reason: reason.into(),
    }
}

fn parse(path: &Path, text: &str) -> Result<(Vec<Joint>, f32, Vec<Vec<f32>>)> {
    let mut tokens = text.split_whitespace().peekable();
    let mut joints: Vec<Joint> = Vec::new();
    let mut stack: Vec<Option<usize>> = Vec::new();
    let mut current: Option<usize> = None;
    let num = |t: Option<&str>, what: &str| -> Result<f32> {
        t.and_then(|s| s.parse::<f32>().ok())
            .filter(|x| x.is_finite())
            .ok_or_else(|| bad(path, format!("expected a number for {what}")))
    };
    if tokens.next() != Some("HIERARCHY") {
        return Err(bad(path, "does not start with HIERARCHY"));
    }
    loop {
        let Some(t) = tokens.next() else {
            return Err(bad(path, "no MOTION section"));
        };
        match t {
            "ROOT" | "JOINT" => {
                let name = tokens
                    .next()
                    .ok_or_else(|| bad(path, "joint without a name"))?
                    .to_string();
                joints.push(Joint {
                    name,
                    parent: current,
                    offset: Vec3::ZERO,
                    channels: Vec::new(),
                });
                current = Some(joints.len() - 1);
            }
            "End" => {
                // `End Site { OFFSET x y z }`: a leaf without channels; skip it.
                let _ = tokens.next();
                if tokens.next() != Some("{") {
                    return Err(bad(path, "malformed End Site"));
                }
                for t in tokens.by_ref() {
                    if t == "}" {
                        break;
                    }
                }
            }
            "{" => stack.push(current),
            "}" => {
                stack.pop();
                current = current.and_then(|c| joints[c].parent);
            }
            "OFFSET" => {
                let c = current.ok_or_else(|| bad(path, "OFFSET outside a joint"))?;
                let name = joints[c].name.clone();
                let x = num(tokens.next(), &format!("{name} OFFSET"))?;
                let y = num(tokens.next(), &format!("{name} OFFSET"))?;
                let z = num(tokens.next(), &format!("{name} OFFSET"))?;
                joints[c].offset = Vec3::new(x, y, z);
            }
            "CHANNELS" => {
                let c = current.ok_or_else(|| bad(path, "CHANNELS outside a joint"))?;
                let n = tokens
                    .next()
                    .and_then(|s| s.parse::<usize>().ok())
                    .ok_or_else(|| bad_joint(path, &joints[c].name, "bad channel count"))?;
                let root = joints[c].parent.is_none();
                if (root && n != 6) || (!root && n != 3) {
                    return Err(bad_joint(
                        path,
                        &joints[c].name,
                        format!(
                            "{n} channels; expected {} (6 for the root, 3 for others)",
                            if root { 6 } else { 3 }
                        ),
                    ));
                }
                for _ in 0..n {
                    let ch = tokens
                        .next()
                        .ok_or_else(|| bad(path, "truncated CHANNELS"))?;
                    if !matches!(
                        ch,
                        "Xposition"
                            | "Yposition"
                            | "Zposition"
                            | "Xrotation"
                            | "Yrotation"
                            | "Zrotation"
                    ) {
                        return Err(bad_joint(
                            path,
                            &joints[c].name,
                            format!("unknown channel {ch}"),
                        ));
                    }
                    joints[c].channels.push(ch.to_string());
                }
            }
            "MOTION" => break,
            other => return Err(bad(path, format!("unexpected `{other}` in HIERARCHY"))),
        }
    }
    if joints.is_empty() {
        return Err(bad(path, "no joints"));
    }
    if tokens.next() != Some("Frames:") {
        return Err(bad(path, "MOTION without `Frames:`"));
    }
    let frames = tokens
        .next()
        .and_then(|s| s.parse::<usize>().ok())
        .ok_or_else(|| bad(path, "bad frame count"))?;
    if (tokens.next(), tokens.next()) != (Some("Frame"), Some("Time:")) {
        return Err(bad(path, "no `Frame Time:`"));
    }
    let dt = num(tokens.next(), "Frame Time")?;
    if dt <= 0.0 {
        return Err(bad(path, "Frame Time must be positive"));
    }
    let width: usize = joints.iter().map(|j| j.channels.len()).sum();
    let values: Vec<f32> = tokens
        .map(|t| {
            t.parse::<f32>()
                .map_err(|_| bad(path, format!("`{t}` in MOTION is not a number")))
        })
        .collect::<Result<_>>()?;
    if values.len() != frames * width {
        return Err(bad(
            path,
            format!(
                "{} motion values; {frames} frames x {width} channels need {}",
                values.len(),
                frames * width
            ),
        ));
    }
    let rows = values.chunks_exact(width).map(<[f32]>::to_vec).collect();
    Ok((joints, 1.0 / dt, rows))
}

/// Loads a BVH file with CMU joint names and retargets it onto rest joints `rest` (feet at
/// `ground_y`). `unit_m` converts the file's units to metres ([`CMU_SCALE_M`] for CMU).
pub fn load_bvh(
    path: &Path,
    rest: &[Vec3; JOINT_COUNT],
    ground_y: f32,
    unit_m: f32,
) -> Result<MotionClip> {
    let text = std::fs::read_to_string(path).map_err(|e| HsiError::io(path, e))?;
    let (joints, fps, rows) = parse(path, &text)?;
    let find = |name: &str| joints.iter().position(|j| j.name == name);
    let mut src_of = [0usize; JOINT_COUNT];
    for (t, s) in CMU_NAMES {
        let j = joint_index(t).unwrap_or(0);
        src_of[j] = find(s).ok_or_else(|| {
            bad_joint(
                path,
                s,
                format!(
                    "not in the file (needed for {t}); joints are {}",
                    joints
                        .iter()
                        .map(|j| j.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        })?;
    }
    // Source rest positions (all rotations zero), metres.
    let mut src_rest = vec![Vec3::ZERO; joints.len()];
    for (i, j) in joints.iter().enumerate() {
        src_rest[i] = j.parent.map_or(Vec3::ZERO, |p| src_rest[p]) + j.offset * unit_m;
    }
    let src_ground = src_rest.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let src_mapped = src_of.map(|s| src_rest[s]);
    let retarget = Retargeter::new(
        rest,
        ground_y,
        &src_mapped,
        &[Quat::IDENTITY; JOINT_COUNT],
        src_rest[src_of[0]].y - src_ground,
    );
    let mut poses = Vec::with_capacity(rows.len());
    for row in &rows {
        let mut world = vec![Quat::IDENTITY; joints.len()];
        let mut root = Vec3::ZERO;
        let mut at = 0;
        for (i, j) in joints.iter().enumerate() {
            let mut local = Quat::IDENTITY;
            for ch in &j.channels {
                let v = row[at];
                at += 1;
                match ch.as_str() {
                    "Xposition" => root.x = v,
                    "Yposition" => root.y = v,
                    "Zposition" => root.z = v,
                    "Xrotation" => local *= Quat::from_rotation_x(v.to_radians()),
                    "Yrotation" => local *= Quat::from_rotation_y(v.to_radians()),
                    _ => local *= Quat::from_rotation_z(v.to_radians()),
                }
            }
            world[i] = j.parent.map_or(local, |p| world[p] * local).normalize();
        }
        // The root channels are measured from the floor.
        let pose = retarget.pose(&src_of.map(|s| world[s]), root * unit_m);
        poses.push(pose);
    }
    let name = clip_name(path);
    let mut clip = MotionClip {
        labels: Vec::new(),
        name,
        fps,
        contacts: vec![0; poses.len()],
        poses,
        looping: false,
    };
    super::label_contacts(&mut clip, rest, ground_y);
    Ok(clip)
}
