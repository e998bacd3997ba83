//! One room's share of the dataset: the room, its rescaled variants, a navmesh and a target
//! SDF per variant, the composed sequences, their per-frame labels (styles, contacts, goals)
//! and the checks against the furniture (penetration of the body's vertices).

use super::compose::{BodyRig, FPS, Phase, Track};
use super::library::ClipLibrary;
use super::rooms::{
    Director, FloorSampler, FurniturePool, Interaction, rescale_objects, swap_furniture,
};
use crate::error::{MotionNetError, Result};
use crate::features::layout::ACTION_COUNT;
use crate::features::{CharacterFrame, InteractionCuboid, world_joints};
use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::glam::{Quat, Vec3};
use hsi_core::procedural::{RoomKind, generate_room};
use hsi_core::{Anchor, Category, Scene};
use hsi_sdf::{BakeConfig, SdfGrid};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// The dataset's settings, validated once.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DatasetConfig {
    pub rooms: usize,
    pub seed: u64,
    /// Rescaled copies of each room (SAMP's augmentation); every copy's objects are new
    /// instances.
    pub variants_per_room: usize,
    /// Legs of each free-locomotion sequence (one per variant).
    pub locomotion_legs: usize,
    /// Share of base objects (with all their rescaled copies) held out for testing.
    pub test_fraction: f32,
    /// Frames whose body goes deeper than this into the target object are not exported.
    pub max_penetration_m: f32,
    /// Voxel size of the per-object SDF used for penetration, contacts and occupancy.
    pub sdf_voxel_m: f32,
    /// Chance that a seat, sofa or bed is replaced by a pool model of its class (per variant).
    pub swap_probability: f32,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        DatasetConfig {
            rooms: 8,
            seed: 0,
            variants_per_room: 3,
            locomotion_legs: 4,
            test_fraction: 0.15,
            max_penetration_m: 0.02,
            sdf_voxel_m: 0.02,
            swap_probability: 0.35,
        }
    }
}

fn bad(name: &'static str, value: impl ToString, reason: &str) -> MotionNetError {
    MotionNetError::Config {
        name,
        value: value.to_string(),
        reason: reason.into(),
    }
}

impl DatasetConfig {
    pub fn validate(&self) -> Result<()> {
        if !(1..=100_000).contains(&self.rooms) {
            return Err(bad("rooms", self.rooms, "must lie in 1..=100000"));
        }
        if !(1..=32).contains(&self.variants_per_room) {
            return Err(bad(
                "variants_per_room",
                self.variants_per_room,
                "must lie in 1..=32",
            ));
        }
        if self.locomotion_legs > 64 {
            return Err(bad(
                "locomotion_legs",
                self.locomotion_legs,
                "must be at most 64",
            ));
        }
        if !(0.0..=0.9).contains(&self.test_fraction) {
            return Err(bad(
                "test_fraction",
                self.test_fraction,
                "must lie in [0, 0.9]",
            ));
        }
        if !(self.max_penetration_m.is_finite() && self.max_penetration_m > 0.0) {
            return Err(bad(
                "max_penetration_m",
                self.max_penetration_m,
                "must be positive",
            ));
        }
        if !(0.0..=1.0).contains(&self.swap_probability) {
            return Err(bad(
                "swap_probability",
                self.swap_probability,
                "must lie in [0, 1]",
            ));
        }
        if !(0.005..=0.1).contains(&self.sdf_voxel_m) {
            return Err(bad(
                "sdf_voxel_m",
                self.sdf_voxel_m,
                "must lie in [0.005, 0.1] m",
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SequenceKind {
    Locomotion,
    Sit,
    Lie,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    Train,
    Test,
}

/// One object instance (a base object in one rescaled variant).
#[derive(Debug, Clone, Serialize)]
pub struct ObjectInstance {
    /// Index in the dataset's object list (filled by the exporter).
    pub id: u32,
    pub room: u32,
    pub variant: u32,
    pub object_index: u32,
    pub name: String,
    pub category: String,
    pub scale: [f32; 3],
    pub box_size_m: [f32; 3],
    /// The pool model swapped into this slot (`None`: the room's procedural piece).
    pub model: Option<String>,
    pub split: Split,
}

/// A composed, labelled, checked sequence.
#[derive(Debug, Clone)]
pub struct Sequence {
    pub room: u32,
    pub variant: u32,
    pub kind: SequenceKind,
    pub split: Split,
    /// Index into the room's objects.
    pub object: Option<usize>,
    pub track: Track,
    pub frames: Vec<CharacterFrame>,
    /// Deepest body vertex inside the target object, per frame (0 without a target).
    pub penetration_m: Vec<f32>,
    /// Frames whose body was checked against the target (close enough to touch it).
    pub checked: Vec<bool>,
    pub cuboid: Option<InteractionCuboid>,
    pub interaction: Option<Interaction>,
    /// The target object as placed in its room variant (for pictures).
    pub target: Option<hsi_core::SceneObject>,
    /// GoalNet's label: pelvis target position and forward in the object-centre frame.
    pub goal_net: Option<[f32; 6]>,
}

/// What one room gave.
#[derive(Debug, Clone, Default)]
pub struct RoomOutput {
    pub objects: Vec<ObjectInstance>,
    pub sequences: Vec<Sequence>,
    /// Targets that could not be used, with why.
    pub skipped: Vec<String>,
}

/// A seed per (dataset seed, parts), independent of iteration order.
pub fn mix_seed(seed: u64, parts: &[u64]) -> u64 {
    let mut h = seed ^ 0x9e37_79b9_7f4a_7c15;
    for &p in parts {
        h ^= p
            .wrapping_add(0x9e37_79b9_7f4a_7c15)
            .wrapping_add(h << 6)
            .wrapping_add(h >> 2);
        h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 31;
    }
    h
}

fn split_of(config: &DatasetConfig, parts: &[u64]) -> Split {
    let u = (mix_seed(config.seed ^ 0x5117, parts) >> 11) as f64 / (1u64 << 53) as f64;
    if u < config.test_fraction as f64 {
        Split::Test
    } else {
        Split::Train
    }
}

/// The SDF of one object alone (over its box plus 0.15 m), at about `voxel_m`.
pub fn object_sdf(scene: &Scene, object: usize, voxel_m: f32) -> Result<SdfGrid> {
    let o = &scene.objects()[object];
    let mut only = Scene::new(o.name.clone());
    only.add(
        o.name.clone(),
        o.category,
        o.world_from_object,
        o.mesh.clone(),
        o.anchors.clone(),
        o.source.clone(),
    );
    let size = only.world_aabb().size() + Vec3::splat(0.3);
    let dims = size
        .to_array()
        .map(|s| ((s / voxel_m).ceil() as usize + 1).clamp(8, 256));
    let config = BakeConfig {
        dims,
        padding_m: 0.15,
        labels: false,
        ..Default::default()
    };
    Ok(hsi_sdf::bake(&only, &config, &|_| {})?.0)
}

/// Soft one-hot labels: a centred moving average over `half` frames each side.
fn smooth_labels(hard: &[usize], half: usize) -> Vec<[f32; ACTION_COUNT]> {
    let n = hard.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half).min(n - 1));
            let mut w = [0.0; ACTION_COUNT];
            for &h in &hard[a..=b] {
                w[h.min(ACTION_COUNT - 1)] += 1.0;
            }
            w.map(|x| x / (b - a + 1) as f32)
        })
        .collect()
}

/// Heights above the sole at which a joint rests on what is under it.
const ANKLE_CONTACT_SLACK_M: f32 = 0.05;
const WRIST_CONTACT_M: f32 = 0.06;
const CONTACT_SPEED_M_S: f32 = 0.3;

/// Per-frame labels and checks of one track.
fn label(
    track: &Track,
    rig: &BodyRig,
    ground_offset: [f32; 2],
    sdf: Option<&SdfGrid>,
) -> Vec<CharacterFrame> {
    let style = smooth_labels(&track.style, 7);
    let action = smooth_labels(&track.goal.iter().map(|g| g.action).collect::<Vec<_>>(), 7);
    let joints: Vec<_> = track
        .poses
        .iter()
        .map(|p| world_joints(&rig.rest, p))
        .collect();
    let n = joints.len();
    let surface = |p: Vec3| -> f32 {
        let floor = p.y;
        match sdf {
            Some(g) => floor.min(g.distance(p)),
            None => floor,
        }
    };
    (0..n)
        .map(|i| {
            let (pos, rot) = joints[i];
            let prev = joints[i.saturating_sub(1)].0;
            let next = joints[(i + 1).min(n - 1)].0;
            let speed = |j: usize| {
                (next[j] - prev[j]).length() * FPS
                    / ((i + 1).min(n - 1) - i.saturating_sub(1)).max(1) as f32
            };
            let seated = matches!(
                track.phase[i],
                Phase::Seated | Phase::Lying | Phase::LieDown | Phase::GetUp
            ) || (matches!(track.phase[i], Phase::SitEnter | Phase::SitExit)
                && sdf.is_some_and(|g| g.distance(pos[0]) < 0.16));
            let slow = |j: usize| speed(j) < CONTACT_SPEED_M_S;
            let ankle = |j: usize, k: usize| {
                surface(pos[j]) <= ground_offset[k] + ANKLE_CONTACT_SLACK_M && slow(j)
            };
            let wrist = |j: usize| surface(pos[j]) <= WRIST_CONTACT_M && slow(j);
            let f = |b: bool| if b { 1.0 } else { 0.0 };
            let g = track.goal[i];
            CharacterFrame {
                positions: pos,
                rotations: rot.map(Quat::normalize),
                style: style[i],
                contacts: [
                    f(seated),
                    f(wrist(21)),
                    f(wrist(15)),
                    f(ankle(7, 1)),
                    f(ankle(3, 0)),
                ],
                goal_position: g.position,
                goal_forward: g.forward,
                goal_action: action[i],
            }
        })
        .collect()
}

/// Deepest vertex of the posed body inside `sdf`, per frame; frames whose pelvis is farther
/// than `reach_m` from `center` are not checked (0, false).
fn penetration(
    model: &BodyModel,
    shape: &BodyShape,
    track: &Track,
    sdf: &SdfGrid,
    center: Vec3,
    reach_m: f32,
    rig: &BodyRig,
) -> Result<(Vec<f32>, Vec<bool>)> {
    let mut out = BodyOutput::default();
    let mut depth = Vec::with_capacity(track.len());
    let mut checked = Vec::with_capacity(track.len());
    for p in &track.poses {
        let pelvis = p.root_translation + rig.rest[0];
        if pelvis.distance(center) > reach_m {
            depth.push(0.0);
            checked.push(false);
            continue;
        }
        let bp = BodyPose {
            rotations: p.rotations.map(|q| q.to_scaled_axis()),
            translation: p.root_translation,
        };
        model.pose(shape, &bp, &mut out)?;
        let deepest = out
            .vertices
            .iter()
            .map(|&v| sdf.distance(v))
            .fold(f32::INFINITY, f32::min);
        depth.push((-deepest).max(0.0));
        checked.push(true);
    }
    Ok((depth, checked))
}

/// Everything one room contributes. Deterministic in (`config.seed`, `room`).
pub fn generate_room_sequences(
    lib: &ClipLibrary,
    model: &BodyModel,
    shape: &BodyShape,
    config: &DatasetConfig,
    pool: &FurniturePool,
    room: u32,
) -> Result<RoomOutput> {
    let kind = RoomKind::ALL[room as usize % RoomKind::ALL.len()];
    let base = generate_room(kind, mix_seed(config.seed, &[room as u64]))?;
    let ground = shape.ground_y();
    let rig = BodyRig {
        rest: shape.rest_joints,
        lift_m: -ground,
    };
    // Ankle joints' rest heights above the sole (left, right).
    let ground_offset = [
        shape.rest_joints[3].y - ground,
        shape.rest_joints[7].y - ground,
    ];
    let mut out = RoomOutput::default();
    for variant in 0..config.variants_per_room as u32 {
        let mut rng =
            ChaCha8Rng::seed_from_u64(mix_seed(config.seed, &[room as u64, variant as u64, 1]));
        let mut scene = base.clone();
        let swapped = swap_furniture(
            &mut scene,
            pool,
            config.swap_probability as f64,
            |i| split_of(config, &[room as u64, i as u64]) == Split::Test,
            &mut rng,
        );
        let scales = rescale_objects(&mut scene, &mut rng);
        let tris = hsi_navmesh::scene_triangles(&scene);
        let (navmesh, _) = hsi_navmesh::build_navmesh(&tris, &hsi_navmesh::NavConfig::default())?;
        let floor = FloorSampler::new(&navmesh);
        if floor.is_empty() {
            out.skipped
                .push(format!("room {room} variant {variant}: no walkable floor"));
            continue;
        }
        let mut director = Director {
            lib,
            rig,
            scene: &scene,
            navmesh: &navmesh,
            floor: &floor,
            query: hsi_navmesh::NavQuery::new(),
        };
        let loco_split = split_of(config, &[room as u64, variant as u64, 0x10c0]);
        if config.locomotion_legs > 0
            && let Some(track) = director.locomotion(&mut rng, config.locomotion_legs)
        {
            let frames = label(&track, &rig, ground_offset, None);
            let n = track.len();
            out.sequences.push(Sequence {
                room,
                variant,
                kind: SequenceKind::Locomotion,
                split: loco_split,
                object: None,
                track,
                frames,
                penetration_m: vec![0.0; n],
                checked: vec![false; n],
                cuboid: None,
                interaction: None,
                target: None,
                goal_net: None,
            });
        }
        for (index, o) in scene.objects().iter().enumerate() {
            let has_sit = o.anchors.iter().any(|a| matches!(a, Anchor::Sit { .. }));
            let has_lie = o.anchors.iter().any(|a| matches!(a, Anchor::Lie { .. }));
            if !has_sit {
                continue;
            }
            let lie = has_lie && (o.category == Category::Bed || rng.random_bool(0.6));
            let split = split_of(config, &[room as u64, index as u64]);
            let sdf = object_sdf(&scene, index, config.sdf_voxel_m)?;
            let mut body = BodyOutput::default();
            let body = std::cell::RefCell::new(&mut body);
            let distance = |p: Vec3| sdf.distance(p);
            let clearance = |p: &hsi_core::motion::Pose| -> f32 {
                let mut b = body.borrow_mut();
                let bp = BodyPose {
                    rotations: p.rotations.map(|q| q.to_scaled_axis()),
                    translation: p.root_translation,
                };
                if model.pose(shape, &bp, &mut b).is_err() {
                    return f32::NEG_INFINITY;
                }
                b.vertices
                    .iter()
                    .map(|&v| sdf.distance(v))
                    .fold(f32::INFINITY, f32::min)
            };
            let Some((track, interaction)) =
                director.interaction(&mut rng, index, lie, &distance, &clearance)
            else {
                out.skipped.push(format!(
                    "room {room} variant {variant} {}: no reachable stand point or path",
                    o.name
                ));
                continue;
            };
            let local = o.local_aabb();
            let s = o.world_from_object.scale;
            let center = o
                .world_from_object
                .to_mat4()
                .transform_point3(local.center());
            let size = local.size() * s;
            let cuboid = InteractionCuboid::new(center, o.world_from_object.rotation, size, |p| {
                sdf.distance(p)
            });
            let reach = 0.5 * size.length() + 1.3;
            let (penetration_m, checked) =
                penetration(model, shape, &track, &sdf, center, reach, &rig)?;
            let frames = label(&track, &rig, ground_offset, Some(&sdf));
            // GoalNet's label: where the pelvis rests, and the way the body faces.
            let rest_phase = if lie { Phase::Lying } else { Phase::Seated };
            let rest: Vec<usize> = (0..track.len())
                .filter(|&i| track.phase[i] == rest_phase)
                .collect();
            let goal_net = (!rest.is_empty()).then(|| {
                let mean =
                    rest.iter().map(|&i| frames[i].positions[0]).sum::<Vec3>() / rest.len() as f32;
                let fwd = frames[rest[0]].goal_forward;
                let p = cuboid.object_from_world(mean);
                let f = cuboid.rotation.inverse() * fwd;
                [p.x, p.y, p.z, f.x, f.y, f.z]
            });
            out.objects.push(ObjectInstance {
                id: 0,
                room,
                variant,
                object_index: index as u32,
                name: o.name.clone(),
                category: o.category.name().to_string(),
                scale: scales[index].to_array(),
                box_size_m: size.to_array(),
                model: swapped[index].clone(),
                split,
            });
            out.sequences.push(Sequence {
                room,
                variant,
                kind: if lie {
                    SequenceKind::Lie
                } else {
                    SequenceKind::Sit
                },
                split,
                object: Some(out.objects.len() - 1),
                track,
                frames,
                penetration_m,
                checked,
                cuboid: Some(cuboid),
                interaction: Some(interaction),
                target: Some(o.clone()),
                goal_net,
            });
        }
    }
    Ok(out)
}

/// Every room, in parallel (rayon), in room order. `progress` is called with the number of
/// rooms done.
pub fn generate_rooms(
    lib: &ClipLibrary,
    model: &BodyModel,
    shape: &BodyShape,
    config: &DatasetConfig,
    pool: &FurniturePool,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<RoomOutput>> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    config.validate()?;
    let done = AtomicUsize::new(0);
    (0..config.rooms as u32)
        .into_par_iter()
        .map(|room| {
            let out = generate_room_sequences(lib, model, shape, config, pool, room);
            progress(done.fetch_add(1, Ordering::Relaxed) + 1);
            out
        })
        .collect()
}
