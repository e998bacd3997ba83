//! The 15-body physics humanoid of AMP/InterPhys (`amp_humanoid.xml`) and the mapping between
//! it and the canonical skeleton, both ways: physics clips (AMP's poselib `.npy`) become
//! canonical clips, and canonical poses become physics reference states (InterPhys's
//! reference state initialisation and its discriminator data).
//!
//! The humanoid is Z up and faces +X in its files; here it is converted to hsi axes
//! (`x = y_mjcf`, `y = z_mjcf`, `z = x_mjcf`: a proper rotation). Its rest (all rotations
//! identity) stands with arms and legs straight down. Bodies map onto canonical joints:
//! pelvis, torso -> spine1-3 (its rotation spread evenly, as DeepMimic's chest), head -> neck
//! (head follows), upper/lower arm and hand -> shoulder/elbow/wrist, thigh/shin/foot ->
//! hip/knee/ankle (toe follows). Collars have no body: a canonical pose's collar rotation ends
//! up in the upper arm's. Going back, each body takes the world rotation of its canonical
//! joint (spine3 for the torso, head for the head), so physics -> canonical -> physics is the
//! identity and canonical -> physics keeps every mapped bone's direction.

use super::retarget::{Retargeter, spread_spine, world_rotations};
use super::{MotionClip, Pose};
use crate::error::{HsiError, Result};
use crate::io::npy::{NdArray, PyValue, parse_npy};
use crate::skeleton::{JOINT_COUNT, joint_index};
use glam::{Quat, Vec3};
use std::path::Path;

/// Bodies in AMP's order (`skeleton_tree.node_names`).
pub const PHYS_BODY_NAMES: [&str; 15] = [
    "pelvis",
    "torso",
    "head",
    "right_upper_arm",
    "right_lower_arm",
    "right_hand",
    "left_upper_arm",
    "left_lower_arm",
    "left_hand",
    "right_thigh",
    "right_shin",
    "right_foot",
    "left_thigh",
    "left_shin",
    "left_foot",
];

/// Parent body of each body (-1: the root).
pub const PHYS_PARENTS: [i8; 15] = [-1, 0, 1, 1, 3, 4, 1, 6, 7, 0, 9, 10, 0, 12, 13];

/// The canonical joint whose world rotation each body takes in [`PhysMapping::phys_from_canonical`].
pub const PHYS_CANONICAL: [&str; 15] = [
    "pelvis",
    "spine3",
    "head",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
];

/// Pelvis height above the soles at rest, from the MJCF (shin 0.4215 + foot 0.4099 + half
/// the foot box 0.05), metres.
pub const AMP_HIP_HEIGHT_M: f32 = 0.8814;

fn mjcf_to_hsi(v: Vec3) -> Vec3 {
    Vec3::new(v.y, v.z, v.x)
}

fn mjcf_quat_to_hsi(q: [f32; 4]) -> Quat {
    // xyzw with the same axis permutation as positions.
    Quat::from_xyzw(q[1], q[2], q[0], q[3]).normalize()
}

/// Body offsets from the parent at rest, hsi axes, metres.
#[derive(Debug, Clone, PartialEq)]
pub struct PhysSkeleton {
    pub local_translation: [Vec3; 15],
}

impl PhysSkeleton {
    /// The AMP humanoid of `amp_humanoid.xml`.
    pub fn amp() -> PhysSkeleton {
        let mj = [
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.236151],
            [0.0, 0.0, 0.223894],
            [-0.02405, -0.18311, 0.2435],
            [0.0, 0.0, -0.274788],
            [0.0, 0.0, -0.258947],
            [-0.02405, 0.18311, 0.2435],
            [0.0, 0.0, -0.274788],
            [0.0, 0.0, -0.258947],
            [0.0, -0.084887, 0.0],
            [0.0, 0.0, -0.421546],
            [0.0, 0.0, -0.40987],
            [0.0, 0.084887, 0.0],
            [0.0, 0.0, -0.421546],
            [0.0, 0.0, -0.40987],
        ];
        PhysSkeleton {
            local_translation: mj.map(|v| mjcf_to_hsi(Vec3::from_array(v))),
        }
    }

    /// World positions of the bodies at rest with the pelvis at the origin.
    pub fn rest_positions(&self) -> [Vec3; 15] {
        let mut p = [Vec3::ZERO; 15];
        for b in 1..15 {
            p[b] = p[PHYS_PARENTS[b] as usize] + self.local_translation[b];
        }
        p
    }

    /// World positions of the bodies in `pose`.
    pub fn positions(&self, pose: &PhysPose) -> [Vec3; 15] {
        let w = pose.world_rotations();
        let mut p = [Vec3::ZERO; 15];
        p[0] = pose.root_translation;
        for b in 1..15 {
            let par = PHYS_PARENTS[b] as usize;
            p[b] = p[par] + w[par] * self.local_translation[b];
        }
        p
    }
}

/// A physics humanoid state: the pelvis position (hsi axes, metres above the floor) and each
/// body's rotation relative to its parent (identity = rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysPose {
    pub root_translation: Vec3,
    pub rotations: [Quat; 15],
}

impl PhysPose {
    /// Each body's world rotation.
    pub fn world_rotations(&self) -> [Quat; 15] {
        let mut w = [Quat::IDENTITY; 15];
        for b in 0..15 {
            w[b] = match PHYS_PARENTS[b] {
                p if p < 0 => self.rotations[b],
                p => (w[p as usize] * self.rotations[b]).normalize(),
            };
        }
        w
    }
}

/// A clip on the physics humanoid.
#[derive(Debug, Clone, PartialEq)]
pub struct PhysClip {
    pub name: String,
    pub fps: f32,
    pub skeleton: PhysSkeleton,
    pub poses: Vec<PhysPose>,
}

/// The mapping between one physics humanoid and one canonical rest skeleton.
pub struct PhysMapping {
    retarget: Retargeter,
    body_of: [usize; JOINT_COUNT],
    joint_of: [usize; 15],
}

impl PhysMapping {
    /// `rest`: canonical rest joints with the feet at `ground_y`.
    pub fn new(skeleton: &PhysSkeleton, rest: &[Vec3; JOINT_COUNT], ground_y: f32) -> PhysMapping {
        let bp = skeleton.rest_positions();
        let body = |n: &str| PHYS_BODY_NAMES.iter().position(|&b| b == n).unwrap_or(0);
        let (torso, head) = (body("torso"), body("head"));
        let up = Vec3::Y;
        // Body each canonical joint follows, and the source point standing for the joint (for
        // the rest bone directions; joints the humanoid lacks get points on their body).
        let mut body_of = [0usize; JOINT_COUNT];
        let mut src_pos = [Vec3::ZERO; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            let name = crate::skeleton::JOINT_NAMES[j];
            let side = |s: &str| {
                if name.starts_with("left") {
                    format!("left_{s}")
                } else {
                    format!("right_{s}")
                }
            };
            let (b, p) = match name {
                "pelvis" => (0, bp[0]),
                "spine1" => (torso, bp[0] + up * 0.08),
                "spine2" => (torso, bp[torso]),
                "spine3" => (torso, bp[torso] + up * 0.12),
                "neck" => (head, bp[head]),
                "head" => (head, bp[head] + up * 0.1),
                n if n.ends_with("collar") => {
                    let arm = bp[body(&side("upper_arm"))];
                    (torso, Vec3::new(arm.x * 0.2, arm.y, arm.z))
                }
                n if n.ends_with("shoulder") => {
                    (body(&side("upper_arm")), bp[body(&side("upper_arm"))])
                }
                n if n.ends_with("elbow") => {
                    (body(&side("lower_arm")), bp[body(&side("lower_arm"))])
                }
                n if n.ends_with("wrist") => (body(&side("hand")), bp[body(&side("hand"))]),
                n if n.ends_with("hip") => (body(&side("thigh")), bp[body(&side("thigh"))]),
                n if n.ends_with("knee") => (body(&side("shin")), bp[body(&side("shin"))]),
                n if n.ends_with("ankle") => (body(&side("foot")), bp[body(&side("foot"))]),
                // The toe: the front of the foot box, near the sole.
                _ => {
                    let f = body(&side("foot"));
                    (f, bp[f] + Vec3::new(0.0, -0.045, 0.13))
                }
            };
            body_of[j] = b;
            src_pos[j] = p;
        }
        // Source heights above the floor: soles at rest are AMP_HIP_HEIGHT_M below the pelvis.
        let src_pos = src_pos.map(|p| p + Vec3::Y * AMP_HIP_HEIGHT_M);
        let retarget = Retargeter::new(
            rest,
            ground_y,
            &src_pos,
            &[Quat::IDENTITY; JOINT_COUNT],
            AMP_HIP_HEIGHT_M,
        );
        let joint_of = PHYS_CANONICAL.map(|n| joint_index(n).unwrap_or(0));
        PhysMapping {
            retarget,
            body_of,
            joint_of,
        }
    }

    /// The canonical pose of a physics state.
    pub fn canonical_from_phys(&self, p: &PhysPose) -> Pose {
        let bw = p.world_rotations();
        let src = self.body_of.map(|b| bw[b]);
        let mut world = self.retarget.world_rotations(&src);
        spread_spine(&mut world);
        self.retarget.pose_from_world(&world, p.root_translation)
    }

    /// The physics state of a canonical pose.
    pub fn phys_from_canonical(&self, pose: &Pose) -> PhysPose {
        let src = self.retarget.source_rotations(&world_rotations(pose));
        let mut bw = [Quat::IDENTITY; 15];
        for b in 0..15 {
            bw[b] = src[self.joint_of[b]];
        }
        let mut rotations = [Quat::IDENTITY; 15];
        for b in 0..15 {
            rotations[b] = match PHYS_PARENTS[b] {
                p if p < 0 => bw[b],
                p => (bw[p as usize].inverse() * bw[b]).normalize(),
            };
        }
        PhysPose {
            root_translation: self.retarget.source_pelvis(pose),
            rotations,
        }
    }
}

fn bad(path: &Path, clip: &str, reason: impl Into<String>) -> HsiError {
    HsiError::MotionFile {
        path: path.to_path_buf(),
        clip: clip.to_string(),
        reason: reason.into(),
    }
}

/// `value` or `value["arr"]` (poselib wraps arrays in `{"arr", "context"}`) as an array.
fn array(value: Option<&PyValue>) -> Option<&NdArray> {
    match value? {
        PyValue::Array(a) => Some(a),
        d @ PyValue::Dict(_) => match d.get("arr")? {
            PyValue::Array(a) => Some(a),
            _ => None,
        },
        _ => None,
    }
}

/// Reads an AMP/poselib `SkeletonMotion` `.npy` (local rotations, root translation, skeleton
/// tree, fps) on the 15-body humanoid.
pub fn load_amp_npy(path: &Path) -> Result<PhysClip> {
    let clip = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("clip")
        .to_string();
    let bytes = crate::io::read_nonempty(path)?;
    let v = parse_npy(&bytes).map_err(|e| bad(path, &clip, e))?;
    let tree = v.get("skeleton_tree").ok_or_else(|| {
        bad(
            path,
            &clip,
            "no skeleton_tree (not a poselib SkeletonMotion)",
        )
    })?;
    let names: Vec<&str> = match tree.get("node_names") {
        Some(PyValue::List(items)) => items.iter().filter_map(PyValue::as_str).collect(),
        _ => return Err(bad(path, &clip, "skeleton_tree has no node_names list")),
    };
    if names.len() != 15 {
        return Err(bad(
            path,
            &clip,
            format!("{} bodies; the physics humanoid has 15", names.len()),
        ));
    }
    for (got, want) in names.iter().zip(PHYS_BODY_NAMES) {
        if *got != want {
            return Err(HsiError::MotionJoint {
                path: path.to_path_buf(),
                clip,
                joint: got.to_string(),
                reason: format!("expected body `{want}` here (AMP humanoid order)"),
            });
        }
    }
    if let Some(parents) = array(tree.get("parent_indices")) {
        let p = parents.to_i64().map_err(|e| bad(path, &clip, e))?;
        if p.iter().zip(PHYS_PARENTS).any(|(a, b)| *a != b as i64) {
            return Err(bad(
                path,
                &clip,
                format!("parent_indices {p:?} differ from the AMP humanoid"),
            ));
        }
    }
    let lt = array(tree.get("local_translation"))
        .ok_or_else(|| bad(path, &clip, "skeleton_tree has no local_translation"))?;
    let lt = lt.to_f32().map_err(|e| bad(path, &clip, e))?;
    if lt.len() != 45 {
        return Err(bad(path, &clip, "local_translation is not 15 x 3"));
    }
    let mut skeleton = PhysSkeleton::amp();
    for b in 0..15 {
        skeleton.local_translation[b] =
            mjcf_to_hsi(Vec3::new(lt[3 * b], lt[3 * b + 1], lt[3 * b + 2]));
    }
    let rot = array(v.get("rotation")).ok_or_else(|| bad(path, &clip, "no rotation array"))?;
    let root = array(v.get("root_translation"))
        .ok_or_else(|| bad(path, &clip, "no root_translation array"))?;
    let (rot_shape, root_shape) = (rot.shape.clone(), root.shape.clone());
    let rot = rot.to_f32().map_err(|e| bad(path, &clip, e))?;
    let root = root.to_f32().map_err(|e| bad(path, &clip, e))?;
    let frames = rot_shape.first().copied().unwrap_or(0);
    if rot_shape != [frames, 15, 4] || root_shape != [frames, 3] || frames == 0 {
        return Err(bad(
            path,
            &clip,
            format!(
                "rotation {rot_shape:?} and root_translation {root_shape:?} are not (T, 15, 4) and (T, 3)"
            ),
        ));
    }
    if rot.iter().chain(&root).any(|x| !x.is_finite()) {
        return Err(bad(path, &clip, "a rotation or translation is not finite"));
    }
    if matches!(v.get("is_local"), Some(PyValue::Bool(false))) {
        return Err(bad(
            path,
            &clip,
            "rotations are global (is_local = False); expected local",
        ));
    }
    let fps = match v.get("fps") {
        Some(PyValue::Int(n)) => *n as f32,
        Some(PyValue::Float(x)) => *x as f32,
        other => array(other)
            .and_then(|a| {
                a.to_i64()
                    .ok()
                    .and_then(|v| v.first().map(|&n| n as f32))
                    .or_else(|| a.to_f32().ok().and_then(|v| v.first().copied()))
            })
            .unwrap_or(30.0),
    };
    if !(fps.is_finite() && fps > 0.0) {
        return Err(bad(path, &clip, format!("fps {fps} is not positive")));
    }
    let poses = (0..frames)
        .map(|f| {
            let mut rotations = [Quat::IDENTITY; 15];
            for (b, r) in rotations.iter_mut().enumerate() {
                let o = (f * 15 + b) * 4;
                *r = mjcf_quat_to_hsi([rot[o], rot[o + 1], rot[o + 2], rot[o + 3]]);
            }
            PhysPose {
                root_translation: mjcf_to_hsi(Vec3::new(
                    root[3 * f],
                    root[3 * f + 1],
                    root[3 * f + 2],
                )),
                rotations,
            }
        })
        .collect();
    Ok(PhysClip {
        name: clip.trim_start_matches("amp_humanoid_").to_string(),
        fps,
        skeleton,
        poses,
    })
}

/// Loads an AMP `.npy` clip and retargets it onto rest joints `rest` (feet at `ground_y`).
pub fn load_amp(path: &Path, rest: &[Vec3; JOINT_COUNT], ground_y: f32) -> Result<MotionClip> {
    let phys = load_amp_npy(path)?;
    let map = PhysMapping::new(&phys.skeleton, rest, ground_y);
    let poses: Vec<Pose> = phys
        .poses
        .iter()
        .map(|p| map.canonical_from_phys(p))
        .collect();
    let mut clip = MotionClip {
        labels: super::labels_from_name(&phys.name),
        name: phys.name,
        fps: phys.fps,
        contacts: vec![0; poses.len()],
        poses,
        looping: false,
    };
    super::label_contacts(&mut clip, rest, ground_y);
    Ok(clip)
}
