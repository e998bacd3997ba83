//! Skeletal animations from glTF 2.0 (`.glb`, `.gltf`), retargeted onto the canonical
//! skeleton through a joint-name map.
//!
//! Both Mesh2Motion rigs have maps here ([`MESH2MOTION_RIGIFY_NAMES`] for the 53-joint
//! `DEF-*` rig of the base animations, [`MESH2MOTION_UE_NAMES`] for the 66-joint UE-style rig
//! of the add-on animations); [`load_gltf`] picks the first map whose names are all in the
//! file, or takes the caller's. Every node's animated translation and rotation is sampled at
//! the clip's key rate (linear and step interpolation; cubic-spline keys are read at their
//! values), world transforms come from the whole node hierarchy (Mesh2Motion's `root` node
//! turns the Z-up armature Y-up), and the nodes' own transforms are the source rest.
//! Scale channels are read as part of the hierarchy only. Retargeting is
//! [`super::retarget`]'s; locomotion clips (labelled `walk` or `run`) that were authored in
//! place get their root motion back from [`super::reconstruct_root_motion`].

use super::retarget::Retargeter;
use super::{MotionClip, Pose};
use crate::error::{HsiError, Result};
use crate::skeleton::{JOINT_COUNT, joint_index};
use glam::{Affine3A, Quat, Vec3};
use std::path::Path;

/// Canonical joint -> Mesh2Motion Rigify (`human-base-animations.glb`) joint.
pub const MESH2MOTION_RIGIFY_NAMES: [(&str, &str); 22] = [
    ("pelvis", "DEF-hips"),
    ("left_hip", "DEF-thigh.L"),
    ("left_knee", "DEF-shin.L"),
    ("left_ankle", "DEF-foot.L"),
    ("left_foot", "DEF-toe.L"),
    ("right_hip", "DEF-thigh.R"),
    ("right_knee", "DEF-shin.R"),
    ("right_ankle", "DEF-foot.R"),
    ("right_foot", "DEF-toe.R"),
    ("spine1", "DEF-spine.001"),
    ("spine2", "DEF-spine.002"),
    ("spine3", "DEF-spine.003"),
    ("left_collar", "DEF-shoulder.L"),
    ("left_shoulder", "DEF-upper_arm.L"),
    ("left_elbow", "DEF-forearm.L"),
    ("left_wrist", "DEF-hand.L"),
    ("neck", "DEF-neck"),
    ("head", "DEF-head"),
    ("right_collar", "DEF-shoulder.R"),
    ("right_shoulder", "DEF-upper_arm.R"),
    ("right_elbow", "DEF-forearm.R"),
    ("right_wrist", "DEF-hand.R"),
];

/// Canonical joint -> Mesh2Motion UE-style (`human-addon-animations.glb`) joint.
pub const MESH2MOTION_UE_NAMES: [(&str, &str); 22] = [
    ("pelvis", "pelvis"),
    ("left_hip", "thigh_l"),
    ("left_knee", "calf_l"),
    ("left_ankle", "foot_l"),
    ("left_foot", "ball_l"),
    ("right_hip", "thigh_r"),
    ("right_knee", "calf_r"),
    ("right_ankle", "foot_r"),
    ("right_foot", "ball_r"),
    ("spine1", "spine_01"),
    ("spine2", "spine_02"),
    ("spine3", "spine_03"),
    ("left_collar", "clavicle_l"),
    ("left_shoulder", "upperarm_l"),
    ("left_elbow", "lowerarm_l"),
    ("left_wrist", "hand_l"),
    ("neck", "neck_01"),
    ("head", "head"),
    ("right_collar", "clavicle_r"),
    ("right_shoulder", "upperarm_r"),
    ("right_elbow", "lowerarm_r"),
    ("right_wrist", "hand_r"),
];

/// The name maps [`load_gltf`] tries when the caller gives none.
pub const GLTF_NAME_MAPS: [&[(&str, &str); 22]; 2] =
    [&MESH2MOTION_RIGIFY_NAMES, &MESH2MOTION_UE_NAMES];

/// Action labels from a clip's name (`Walk_Loop` -> `walk`, `Sitting_Enter` -> `sit`...).
pub fn labels_from_name(name: &str) -> Vec<String> {
    let n = name.to_ascii_lowercase();
    // Words of the name (`Sitting_Enter` -> `sitting`, `enter`); a label matches a word's
    // start, so `Flying` is not `lying`.
    let words: Vec<&str> = n
        .split(|c: char| !c.is_ascii_alphabetic())
        .filter(|w| !w.is_empty())
        .collect();
    let has = |prefixes: &[&str]| {
        prefixes
            .iter()
            .any(|p| words.iter().any(|w| w.starts_with(p)))
    };
    let mut labels = Vec::new();
    if has(&["sleep", "lying", "lie"]) {
        labels.push("liedown");
    } else if has(&["sit"]) {
        labels.push("sit");
    } else if has(&["jog", "run", "sprint"]) {
        labels.push("run");
    } else if has(&["walk"]) {
        labels.push("walk");
    } else if has(&["idle"]) {
        labels.push("idle");
    }
    labels.into_iter().map(String::from).collect()
}

#[derive(Clone, Copy, PartialEq)]
enum Interp {
    Linear,
    Step,
}

struct Track<T> {
    times: Vec<f32>,
    values: Vec<T>,
    interp: Interp,
}

impl<T: Copy> Track<T> {
    fn sample(&self, t: f32, lerp: impl Fn(T, T, f32) -> T) -> T {
        let i = self.times.partition_point(|&x| x <= t);
        if i == 0 {
            return self.values[0];
        }
        if i >= self.times.len() {
            return self.values[self.values.len() - 1];
        }
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        if self.interp == Interp::Step || t1 <= t0 {
            return self.values[i - 1];
        }
        lerp(self.values[i - 1], self.values[i], (t - t0) / (t1 - t0))
    }
}

#[derive(Default)]
struct NodeTracks {
    translation: Option<Track<Vec3>>,
    rotation: Option<Track<Quat>>,
    scale: Option<Track<Vec3>>,
}

struct Rig {
    /// Nodes in an order where parents come first, with their parents.
    order: Vec<usize>,
    parent: Vec<Option<usize>>,
    rest: Vec<(Vec3, Quat, Vec3)>,
    /// Node of each canonical joint.
    mapped: [usize; JOINT_COUNT],
}

impl Rig {
    /// World (transform, rotation) of every node for local transforms `local`.
    fn world(&self, local: &[(Vec3, Quat, Vec3)], out: &mut Vec<(Affine3A, Quat)>) {
        out.clear();
        out.resize(local.len(), (Affine3A::IDENTITY, Quat::IDENTITY));
        for &n in &self.order {
            let (t, r, s) = local[n];
            let m = Affine3A::from_scale_rotation_translation(s, r, t);
            out[n] = match self.parent[n] {
                Some(p) => (out[p].0 * m, (out[p].1 * r).normalize()),
                None => (m, r),
            };
        }
    }
}

fn clip_error(path: &Path, clip: &str, reason: impl Into<String>) -> HsiError {
    HsiError::MotionFile {
        path: path.to_path_buf(),
        clip: clip.to_string(),
        reason: reason.into(),
    }
}

/// Names of the animations in a glTF file, in file order.
pub fn gltf_animation_names(path: &Path) -> Result<Vec<String>> {
    let bytes = crate::io::read_nonempty(path)?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| HsiError::Gltf {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    Ok(gltf
        .document
        .animations()
        .map(|a| a.name().unwrap_or("").to_string())
        .collect())
}

/// Loads every animation of a glTF file, retargeted onto rest joints `rest` (feet at
/// `ground_y`). `names` maps canonical joints to the file's node names; `None` tries
/// [`GLTF_NAME_MAPS`].
pub fn load_gltf(
    path: &Path,
    rest: &[Vec3; JOINT_COUNT],
    ground_y: f32,
    names: Option<&[(&str, &str); 22]>,
) -> Result<Vec<MotionClip>> {
    let gerr = |reason: String| HsiError::Gltf {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = crate::io::read_nonempty(path)?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| gerr(e.to_string()))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = crate::io::load_buffers(&gltf.document, gltf.blob.clone(), base).map_err(gerr)?;
    let doc = &gltf.document;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("clip")
        .to_string();
    if doc.animations().len() == 0 {
        return Err(clip_error(path, &stem, "the file has no animations"));
    }
    let rig = rig(path, &stem, doc, names)?;

    // Source rest, on the canonical joints.
    let mut world = Vec::new();
    rig.world(&rig.rest, &mut world);
    let src_pos = rig.mapped.map(|n| Vec3::from(world[n].0.translation));
    let src_rot = rig.mapped.map(|n| world[n].1);
    let retarget = Retargeter::new(rest, ground_y, &src_pos, &src_rot, src_pos[0].y);

    let mut clips = Vec::new();
    for anim in doc.animations() {
        let name = anim
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("animation{}", anim.index()));
        let tracks = read_tracks(path, &name, &anim, &buffers, rig.parent.len())?;
        let (fps, duration) = key_rate(&tracks);
        let frames = (duration * fps).round() as usize + 1;
        let mut local = rig.rest.clone();
        let mut poses: Vec<Pose> = Vec::with_capacity(frames);
        for f in 0..frames {
            let t = f as f32 / fps;
            for (n, tr) in tracks.iter().enumerate() {
                if let Some(k) = &tr.translation {
                    local[n].0 = k.sample(t, Vec3::lerp);
                }
                if let Some(k) = &tr.rotation {
                    local[n].1 = k.sample(t, Quat::slerp);
                }
                if let Some(k) = &tr.scale {
                    local[n].2 = k.sample(t, Vec3::lerp);
                }
            }
            rig.world(&local, &mut world);
            let rot = rig.mapped.map(|n| world[n].1);
            let pelvis = Vec3::from(world[rig.mapped[0]].0.translation);
            let pose = retarget.pose(&rot, pelvis);
            if !(pose.root_translation.is_finite() && pose.rotations.iter().all(|q| q.is_finite()))
            {
                return Err(clip_error(path, &name, format!("frame {f} is not finite")));
            }
            poses.push(pose);
        }
        let labels = labels_from_name(&name);
        let mut clip = MotionClip {
            looping: name.to_ascii_lowercase().ends_with("loop"),
            name,
            fps,
            contacts: vec![0; poses.len()],
            poses,
            labels,
        };
        if clip.labels.iter().any(|l| l == "walk" || l == "run") {
            super::reconstruct_root_motion(&mut clip, rest);
        }
        super::label_contacts(&mut clip, rest, ground_y);
        clips.push(clip);
    }
    Ok(clips)
}

/// The node hierarchy, its rest, and the node of each canonical joint.
fn rig(
    path: &Path,
    stem: &str,
    doc: &gltf::Document,
    names: Option<&[(&str, &str); 22]>,
) -> Result<Rig> {
    let count = doc.nodes().len();
    let mut parent = vec![None; count];
    for node in doc.nodes() {
        for child in node.children() {
            parent[child.index()] = Some(node.index());
        }
    }
    // Parents first: breadth-first from the roots; nodes in a cycle never appear.
    let mut order: Vec<usize> = (0..count).filter(|&n| parent[n].is_none()).collect();
    let mut at = 0;
    while at < order.len() {
        let n = order[at];
        at += 1;
        if let Some(node) = doc.nodes().nth(n) {
            order.extend(node.children().map(|c| c.index()));
        }
        if order.len() > count {
            return Err(clip_error(path, stem, "the node hierarchy has a cycle"));
        }
    }
    let rest = doc
        .nodes()
        .map(|n| {
            let (t, r, s) = n.transform().decomposed();
            (
                Vec3::from(t),
                Quat::from_array(r).normalize(),
                Vec3::from(s),
            )
        })
        .collect();
    let node_names: Vec<&str> = doc.nodes().map(|n| n.name().unwrap_or("")).collect();
    let find = |s: &str| node_names.iter().position(|&n| n == s);
    let candidates: Vec<&[(&str, &str); 22]> = match names {
        Some(m) => vec![m],
        None => GLTF_NAME_MAPS.to_vec(),
    };
    // The first map with the fewest names missing; none may be.
    let best = candidates
        .iter()
        .min_by_key(|m| m.iter().filter(|(_, s)| find(s).is_none()).count())
        .copied()
        .unwrap_or(&MESH2MOTION_RIGIFY_NAMES);
    let mut mapped = [0usize; JOINT_COUNT];
    for (t, s) in best {
        let j = joint_index(t).unwrap_or(0);
        mapped[j] = find(s).ok_or_else(|| HsiError::MotionJoint {
            path: path.to_path_buf(),
            clip: stem.to_string(),
            joint: s.to_string(),
            reason: format!("no node of that name (needed for {t}); no name map fits this rig"),
        })?;
        if !order.contains(&mapped[j]) {
            return Err(HsiError::MotionJoint {
                path: path.to_path_buf(),
                clip: stem.to_string(),
                joint: s.to_string(),
                reason: "the node is in a cycle of the hierarchy".into(),
            });
        }
    }
    Ok(Rig {
        order,
        parent,
        rest,
        mapped,
    })
}

fn read_tracks(
    path: &Path,
    clip: &str,
    anim: &gltf::Animation,
    buffers: &[Vec<u8>],
    nodes: usize,
) -> Result<Vec<NodeTracks>> {
    use gltf::animation::util::ReadOutputs;
    let mut tracks: Vec<NodeTracks> = (0..nodes).map(|_| NodeTracks::default()).collect();
    for channel in anim.channels() {
        let node = channel.target().node().index();
        let sampler = channel.sampler();
        let (interp, stride, pick) = match sampler.interpolation() {
            gltf::animation::Interpolation::Linear => (Interp::Linear, 1, 0),
            gltf::animation::Interpolation::Step => (Interp::Step, 1, 0),
            // In-tangent, value, out-tangent per key: keep the value.
            gltf::animation::Interpolation::CubicSpline => (Interp::Linear, 3, 1),
        };
        let reader = channel.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
        let times: Vec<f32> = reader
            .read_inputs()
            .ok_or_else(|| clip_error(path, clip, "a channel has no key times"))?
            .collect();
        if times.is_empty()
            || times.iter().any(|t| !t.is_finite())
            || times.windows(2).any(|w| w[1] < w[0])
        {
            return Err(clip_error(
                path,
                clip,
                "key times are empty, not finite or not increasing",
            ));
        }
        let keep = |i: usize| i % stride == pick;
        let check = |len: usize| {
            if len == times.len() {
                Ok(())
            } else {
                Err(clip_error(
                    path,
                    clip,
                    format!("{} key times but {len} values", times.len()),
                ))
            }
        };
        let outputs = reader
            .read_outputs()
            .ok_or_else(|| clip_error(path, clip, "a channel has no values"))?;
        match outputs {
            ReadOutputs::Translations(v) | ReadOutputs::Scales(v) => {
                let is_scale = matches!(
                    channel.target().property(),
                    gltf::animation::Property::Scale
                );
                let values: Vec<Vec3> = v
                    .enumerate()
                    .filter(|(i, _)| keep(*i))
                    .map(|(_, x)| Vec3::from(x))
                    .collect();
                check(values.len())?;
                if values.iter().any(|v| !v.is_finite()) {
                    return Err(clip_error(path, clip, "a key value is not finite"));
                }
                let track = Some(Track {
                    times: times.clone(),
                    values,
                    interp,
                });
                if is_scale {
                    tracks[node].scale = track;
                } else {
                    tracks[node].translation = track;
                }
            }
            ReadOutputs::Rotations(r) => {
                let values: Vec<Quat> = r
                    .into_f32()
                    .enumerate()
                    .filter(|(i, _)| keep(*i))
                    .map(|(_, x)| Quat::from_array(x).normalize())
                    .collect();
                check(values.len())?;
                if values.iter().any(|q| !q.is_finite()) {
                    return Err(clip_error(path, clip, "a rotation key is not finite"));
                }
                tracks[node].rotation = Some(Track {
                    times,
                    values,
                    interp,
                });
            }
            ReadOutputs::MorphTargetWeights(_) => {}
        }
    }
    Ok(tracks)
}

/// The clip's key rate (from the shortest key interval, rounded to whole frames per second;
/// 30 for a pose held by keys further apart than 0.1 s) and its duration.
fn key_rate(tracks: &[NodeTracks]) -> (f32, f32) {
    let mut dt_min = f32::INFINITY;
    let mut end = 0.0f32;
    let mut visit = |times: &[f32]| {
        for w in times.windows(2) {
            if w[1] - w[0] > 1e-4 {
                dt_min = dt_min.min(w[1] - w[0]);
            }
        }
        if let Some(&t) = times.last() {
            end = end.max(t);
        }
    };
    for t in tracks {
        if let Some(k) = &t.translation {
            visit(&k.times);
        }
        if let Some(k) = &t.rotation {
            visit(&k.times);
        }
        if let Some(k) = &t.scale {
            visit(&k.times);
        }
    }
    let fps = if dt_min < 0.1 {
        (1.0 / dt_min).round().clamp(1.0, 240.0)
    } else {
        30.0
    };
    (fps, end)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_come_from_whole_words() {
        assert_eq!(labels_from_name("Walk_Loop"), ["walk"]);
        assert_eq!(labels_from_name("Jog_Fwd_Loop"), ["run"]);
        assert_eq!(labels_from_name("Sitting_Enter"), ["sit"]);
        assert_eq!(labels_from_name("Sleeping"), ["liedown"]);
        assert!(labels_from_name("Flying Forward").is_empty());
        assert_eq!(labels_from_name("Idle Listening"), ["idle"]);
    }

    #[test]
    fn tracks_interpolate_and_clamp() {
        let t = Track {
            times: vec![0.0, 1.0, 2.0],
            values: vec![0.0f32, 10.0, 30.0],
            interp: Interp::Linear,
        };
        let lerp = |a: f32, b: f32, s: f32| a + (b - a) * s;
        assert_eq!(t.sample(-1.0, lerp), 0.0);
        assert_eq!(t.sample(0.5, lerp), 5.0);
        assert_eq!(t.sample(1.5, lerp), 20.0);
        assert_eq!(t.sample(9.0, lerp), 30.0);
        let s = Track {
            interp: Interp::Step,
            ..t
        };
        assert_eq!(s.sample(1.9, lerp), 10.0);
    }
}
