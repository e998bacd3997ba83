//! Closed-loop evaluation of the SAMP controller in generated rooms it never saw: goal mode
//! to a sit or lie target (or a walk to a point), many trials stepped as one batch, with
//! success, time, goal errors (dissertation Tables 5.5/5.6), body-scene penetration, foot
//! skating and diversity (APD, eq. 5.6).
//!
//! Definitions (all in the report's doc strings):
//! - success: within `max_seconds`, the pelvis comes within `success_radius_m` (horizontal)
//!   of the goal with the task's style >= 0.5, and stays so for `hold_s`;
//! - position/rotation error: pelvis-to-goal distance (3D) and the angle between the goal's
//!   forward and the root's facing (seated) or the pelvis-to-head direction (lying), at the
//!   end of the hold, over successful trials;
//! - sit targets are seats (chairs, armchairs, stools, sofas); beds are lie targets, as in the
//!   training data;
//! - penetration: the posed Anny body's deepest vertex inside the room's furniture and walls
//!   (floor excluded), every `penetration_every` frames; a frame counts when deeper than
//!   `penetration_threshold_m`;
//! - foot skating: horizontal ankle travel per frame while the ankle is within 5 cm of its
//!   standing height;
//! - APD: for `apd_starts` trials, `apd_runs` runs from the same start to the same goal;
//!   mean over run pairs of the mean over frames of the 66-D joint-position distance (m).

use crate::controller::{Character, Interaction, InteractionTarget, SampController};
use crate::dataset::generate::{mix_seed, object_sdf};
use crate::dataset::rooms::{FloorSampler, FurniturePool, swap_furniture};
use crate::error::{MotionNetError, Result};
use crate::features::voxel::InteractionCuboid;
use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::glam::{Quat, Vec3};
use hsi_core::procedural::{RoomKind, generate_room};
use hsi_core::skeleton::{JOINT_COUNT, PARENTS};
use hsi_core::{Anchor, Category, Scene};
use hsi_navmesh::NavMesh;
use hsi_sdf::{BakeConfig, SdfGrid};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::sync::Arc;

/// Seeds of evaluation rooms are salted so they never coincide with dataset rooms of the
/// same seed.
const EVAL_SALT: u64 = 0xe7a1_5eed_0000_0001;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Task {
    Sit,
    Lie,
    Locomotion,
}

/// Every setting of an evaluation run.
#[derive(Debug, Clone, Serialize)]
pub struct EvalConfig {
    pub task: Task,
    pub trials: usize,
    pub seed: u64,
    pub trials_per_room: usize,
    pub max_seconds: f32,
    pub hold_s: f32,
    pub success_radius_m: f32,
    pub min_start_distance_m: f32,
    pub penetration_every: usize,
    pub penetration_threshold_m: f32,
    pub penetration_voxel_m: f32,
    pub apd_starts: usize,
    pub apd_runs: usize,
    pub apd_seconds: f32,
    pub goal_samples: usize,
    /// Chance that a seat, sofa or bed is replaced by a pool model (user objects).
    pub swap_probability: f64,
}

impl Default for EvalConfig {
    fn default() -> EvalConfig {
        EvalConfig {
            task: Task::Sit,
            trials: 100,
            seed: 0,
            trials_per_room: 4,
            max_seconds: 30.0,
            hold_s: 1.0,
            success_radius_m: 0.3,
            min_start_distance_m: 2.0,
            penetration_every: 3,
            penetration_threshold_m: 0.02,
            penetration_voxel_m: 0.04,
            apd_starts: 8,
            apd_runs: 5,
            apd_seconds: 8.0,
            goal_samples: 10,
            swap_probability: 1.0,
        }
    }
}

/// One trial's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct TrialReport {
    /// The [`eval_room`] index of the trial's room.
    pub room: usize,
    pub target: String,
    pub success: bool,
    pub execution_time_s: Option<f32>,
    pub position_error_cm: Option<f32>,
    pub rotation_error_deg: Option<f32>,
    /// Horizontal pelvis-to-goal distance at the end of the trial (success or time-out).
    pub final_distance_cm: f32,
    /// Style weights (idle, walk, run, sit, liedown) at the end.
    pub final_style: [f32; 5],
    /// Root positions (x, z) every 5 frames.
    pub trajectory: Vec<[f32; 2]>,
    pub goal: [f32; 3],
}

/// The whole run: the JSON keys plus details.
#[derive(Debug, Clone, Serialize)]
pub struct EvalReport {
    pub task: Task,
    pub trials: usize,
    pub seed: u64,
    /// Fraction of trials that succeeded (0-1).
    pub success_rate: f32,
    /// Mean time to the start of the successful hold, seconds (successful trials).
    pub execution_time_s: Option<f32>,
    pub position_error_cm: Option<f32>,
    pub rotation_error_deg: Option<f32>,
    pub penetration_frames_pct: f32,
    pub penetration_mean_cm: f32,
    pub foot_skating_cm: f32,
    pub apd: f32,
    pub goal_apd_position_cm: Option<f32>,
    pub goal_apd_rotation_deg: Option<f32>,
    pub rooms: usize,
    pub frames_stepped: u64,
    pub step_ms_per_character: f32,
    pub config: EvalConfig,
    pub per_trial: Vec<TrialReport>,
}

/// A generated evaluation room with what the trials need.
pub struct EvalRoom {
    pub scene: Scene,
    pub navmesh: NavMesh,
    floor: FloorSampler,
    sdf: SdfGrid,
}

/// Room `index` of an evaluation with `seed` (deterministic).
pub fn eval_room(
    seed: u64,
    index: usize,
    pool: &FurniturePool,
    swap_probability: f64,
    voxel_m: f32,
) -> Result<EvalRoom> {
    let room_seed = mix_seed(seed ^ EVAL_SALT, &[index as u64]);
    let kind = RoomKind::ALL[index % RoomKind::ALL.len()];
    let mut scene = generate_room(kind, room_seed)?;
    let mut rng = ChaCha8Rng::seed_from_u64(room_seed ^ 0x5a);
    swap_furniture(&mut scene, pool, swap_probability, |_| true, &mut rng);
    let tris = hsi_navmesh::scene_triangles(&scene);
    let (navmesh, _) = hsi_navmesh::build_navmesh(&tris, &hsi_navmesh::NavConfig::default())?;
    let floor = FloorSampler::new(&navmesh);
    let mut solid = Scene::new("solid");
    for o in scene
        .objects()
        .iter()
        .filter(|o| o.category != Category::Floor)
    {
        solid.add_copy(o);
    }
    let size = solid.world_aabb().size() + Vec3::splat(0.2);
    let dims = size
        .to_array()
        .map(|s| ((s / voxel_m).ceil() as usize + 1).clamp(8, 256));
    let config = BakeConfig {
        dims,
        padding_m: 0.1,
        labels: false,
        ..Default::default()
    };
    let (sdf, _) = hsi_sdf::bake(&solid, &config, &|_| {})?;
    Ok(EvalRoom {
        scene,
        navmesh,
        floor,
        sdf,
    })
}

fn flat(v: Vec3) -> Vec3 {
    Vec3::new(v.x, 0.0, v.z)
}

/// The interaction cuboid of object `index` (box and soft occupancy, as the dataset's).
pub fn object_cuboid(scene: &Scene, index: usize) -> Result<InteractionCuboid> {
    let o = &scene.objects()[index];
    let sdf = object_sdf(scene, index, 0.02)?;
    let local = o.local_aabb();
    let center = o
        .world_from_object
        .to_mat4()
        .transform_point3(local.center());
    let size = local.size() * o.world_from_object.scale;
    Ok(InteractionCuboid::new(
        center,
        o.world_from_object.rotation,
        size,
        |p| sdf.distance(p),
    ))
}

/// World rotations and positions of a character as Anny pose parameters.
pub fn body_pose(c: &Character, rest: &[Vec3; JOINT_COUNT]) -> BodyPose {
    let mut rotations = [Vec3::ZERO; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        let local = match PARENTS[j] {
            p if p < 0 => c.rotations[j],
            p => c.rotations[p as usize].inverse() * c.rotations[j],
        };
        rotations[j] = Quat::normalize(local).to_scaled_axis();
    }
    BodyPose {
        rotations,
        translation: c.positions[0] - rest[0],
    }
}

struct Trial {
    /// Index into this run's rooms.
    room: usize,
    /// The [`eval_room`] index.
    room_index: usize,
    target_name: String,
    start: Vec3,
    facing: Vec3,
    target: Option<InteractionTarget>,
    point: Vec3,
}

struct Running {
    trial: usize,
    character: Character,
    hold: usize,
    done: bool,
    outcome: Option<(f32, f32, Option<f32>)>,
    trajectory: Vec<[f32; 2]>,
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    let (a, b) = (flat(a).normalize_or(Vec3::Z), flat(b).normalize_or(Vec3::Z));
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Accumulates penetration and foot skating over stepped characters.
#[derive(Default)]
struct BodyMetrics {
    frames: u64,
    penetrating: u64,
    depth_sum: f64,
    skate_sum: f64,
    skate_n: u64,
}

impl BodyMetrics {
    fn penetration(
        &mut self,
        model: &BodyModel,
        shape: &BodyShape,
        sdf: &SdfGrid,
        c: &Character,
        body: &mut BodyOutput,
        threshold: f32,
    ) {
        if model
            .pose(shape, &body_pose(c, &shape.rest_joints), body)
            .is_err()
        {
            return;
        }
        let deepest = body
            .vertices
            .iter()
            .map(|&v| sdf.distance(v))
            .fold(f32::INFINITY, f32::min);
        let depth = (-deepest).max(0.0);
        self.frames += 1;
        self.depth_sum += depth as f64;
        if depth > threshold {
            self.penetrating += 1;
        }
    }

    fn skating(
        &mut self,
        before: &[Vec3; JOINT_COUNT],
        after: &[Vec3; JOINT_COUNT],
        ankle_rest_y: [f32; 2],
    ) {
        for (k, j) in [3usize, 7].into_iter().enumerate() {
            if after[j].y < ankle_rest_y[k] + 0.05 {
                self.skate_sum += flat(after[j] - before[j]).length() as f64;
                self.skate_n += 1;
            }
        }
    }
}

fn mean(v: impl Iterator<Item = f32>) -> Option<f32> {
    let (s, n) = v.fold((0.0f64, 0usize), |(s, n), x| (s + x as f64, n + 1));
    (n > 0).then(|| (s / n as f64) as f32)
}

/// Runs the evaluation. `progress(done, total)` is called as trials finish.
pub fn evaluate(
    ctrl: &mut SampController,
    model: &BodyModel,
    shape: &BodyShape,
    pool: &FurniturePool,
    config: &EvalConfig,
    progress: &dyn Fn(usize, usize),
) -> Result<EvalReport> {
    if config.trials == 0 || config.trials_per_room == 0 {
        return Err(MotionNetError::Config {
            name: "trials",
            value: config.trials.to_string(),
            reason: "needs at least one trial".into(),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(mix_seed(config.seed ^ EVAL_SALT, &[0xa11]));
    let mut rooms: Vec<EvalRoom> = Vec::new();
    let mut trials: Vec<Trial> = Vec::new();
    let mut goal_apd = (Vec::new(), Vec::new());
    let mut room_index = 0;
    // Rooms until there are enough trials (rooms without a usable target are skipped).
    while trials.len() < config.trials {
        if room_index > config.trials * 4 + 16 {
            return Err(MotionNetError::Controller(format!(
                "could not set up {} {:?} trials",
                config.trials, config.task
            )));
        }
        let room = eval_room(
            config.seed,
            room_index,
            pool,
            config.swap_probability,
            config.penetration_voxel_m,
        )?;
        let targets: Vec<usize> = room
            .scene
            .objects()
            .iter()
            .enumerate()
            .filter(|(_, o)| match config.task {
                // Seats; beds are lying targets, as in the training data.
                Task::Sit => {
                    o.category != Category::Bed
                        && o.anchors.iter().any(|a| matches!(a, Anchor::Sit { .. }))
                }
                Task::Lie => o.anchors.iter().any(|a| matches!(a, Anchor::Lie { .. })),
                Task::Locomotion => false,
            })
            .map(|(i, _)| i)
            .collect();
        if config.task != Task::Locomotion && targets.is_empty() || room.floor.is_empty() {
            room_index += 1;
            continue;
        }
        let r = rooms.len();
        let mut cuboids: Vec<Option<Arc<InteractionCuboid>>> =
            vec![None; room.scene.objects().len()];
        for _ in 0..config.trials_per_room {
            if trials.len() >= config.trials {
                break;
            }
            let facing = {
                let a: f32 = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
                Vec3::new(a.sin(), 0.0, a.cos())
            };
            let (target, point, name, away_from) = if config.task == Task::Locomotion {
                let Some(p) = room.floor.sample(&mut rng) else {
                    continue;
                };
                (None, p, "point".to_string(), p)
            } else {
                let i = targets[rng.random_range(0..targets.len())];
                let cuboid = match &cuboids[i] {
                    Some(c) => c.clone(),
                    None => {
                        let c = Arc::new(object_cuboid(&room.scene, i)?);
                        cuboids[i] = Some(c.clone());
                        let goals = ctrl.sample_goals(&c, config.goal_samples, &mut rng)?;
                        let mut pos = Vec::new();
                        let mut rot = Vec::new();
                        for a in 0..goals.len() {
                            for b in a + 1..goals.len() {
                                pos.push(goals[a].0.distance(goals[b].0) * 100.0);
                                rot.push(angle_deg(goals[a].1, goals[b].1));
                            }
                        }
                        goal_apd.0.extend(pos);
                        goal_apd.1.extend(rot);
                        c
                    }
                };
                let (gp, gf) = ctrl.sample_goals(&cuboid, 1, &mut rng)?[0];
                let interaction = if config.task == Task::Lie {
                    Interaction::Lie
                } else {
                    Interaction::Sit
                };
                let t = InteractionTarget {
                    cuboid: cuboid.clone(),
                    interaction,
                    goal_position: gp,
                    goal_forward: gf,
                };
                (
                    Some(t),
                    gp,
                    room.scene.objects()[i].name.clone(),
                    cuboid.center,
                )
            };
            let start = (0..60)
                .filter_map(|_| room.floor.sample(&mut rng))
                .find(|p| flat(*p - away_from).length() >= config.min_start_distance_m);
            let Some(start) = start else { continue };
            trials.push(Trial {
                room: r,
                room_index,
                target_name: name,
                start,
                facing,
                target,
                point,
            });
        }
        rooms.push(room);
        room_index += 1;
    }

    let fps = ctrl.config.blend.fps;
    let max_frames = (config.max_seconds * fps) as usize;
    let hold_frames = ((config.hold_s * fps) as usize).max(1);
    let ankle_rest_y = [
        shape.rest_joints[3].y - shape.ground_y(),
        shape.rest_joints[7].y - shape.ground_y(),
    ];
    let mut running: Vec<Running> = Vec::with_capacity(trials.len());
    for (t, trial) in trials.iter().enumerate() {
        let mut c = ctrl.spawn(
            trial.start,
            trial.facing,
            mix_seed(config.seed, &[t as u64, 0xc4a]),
        );
        let nav = &rooms[trial.room].navmesh;
        let planned = match &trial.target {
            Some(target) => ctrl.interact_with(&mut c, target.clone(), Some(nav)),
            None => ctrl.go_to(&mut c, trial.point, false, Some(nav)),
        };
        let done = planned.is_err();
        running.push(Running {
            trial: t,
            character: c,
            hold: 0,
            done,
            outcome: None,
            trajectory: Vec::new(),
        });
    }
    let mut metrics = BodyMetrics::default();
    let mut body = BodyOutput::default();
    let mut frames_stepped = 0u64;
    let mut step_time = 0.0f64;
    let mut finished = 0;
    let mut batch: Vec<Character> = Vec::new();
    for frame in 0..max_frames {
        let active: Vec<usize> = (0..running.len()).filter(|&i| !running[i].done).collect();
        if active.is_empty() {
            break;
        }
        batch.clear();
        batch.extend(active.iter().map(|&i| running[i].character.clone()));
        let before: Vec<[Vec3; JOINT_COUNT]> = batch.iter().map(|c| c.positions).collect();
        let t0 = std::time::Instant::now();
        ctrl.step(&mut batch)?;
        step_time += t0.elapsed().as_secs_f64();
        frames_stepped += batch.len() as u64;
        for (k, &i) in active.iter().enumerate() {
            let r = &mut running[i];
            r.character = batch[k].clone();
            let c = &r.character;
            let trial = &trials[r.trial];
            metrics.skating(&before[k], &c.positions, ankle_rest_y);
            if frame % config.penetration_every == 0 {
                metrics.penetration(
                    model,
                    shape,
                    &rooms[trial.room].sdf,
                    c,
                    &mut body,
                    config.penetration_threshold_m,
                );
            }
            if frame % 5 == 0 {
                r.trajectory.push([c.root.position.x, c.root.position.z]);
            }
            let (goal, style_ok, facing) = match &trial.target {
                Some(t) => (
                    t.goal_position,
                    c.style()[t.interaction.action()] >= 0.5,
                    Some(t.goal_forward),
                ),
                None => (trial.point, true, None),
            };
            let near = flat(c.pelvis() - goal).length() <= config.success_radius_m;
            r.hold = if near && style_ok { r.hold + 1 } else { 0 };
            if r.hold >= hold_frames {
                let time = (frame + 1 - hold_frames) as f32 / fps;
                let pe = match trial.target {
                    Some(_) => c.pelvis().distance(goal),
                    None => flat(c.pelvis() - goal).length(),
                } * 100.0;
                // Seated: the root's facing; lying: the pelvis-to-head direction (the goal's
                // forward for a lie target).
                let body = match trial.target.as_ref().map(|t| t.interaction) {
                    Some(Interaction::Lie) => c.positions[17] - c.positions[0],
                    _ => c.root.forward,
                };
                r.outcome = Some((time, pe, facing.map(|f| angle_deg(body, f))));
                r.done = true;
            }
            if r.done {
                finished += 1;
                progress(finished, running.len());
            }
        }
    }

    let apd = diversity(ctrl, &trials, &rooms, config)?;

    let per_trial: Vec<TrialReport> = running
        .iter()
        .map(|r| {
            let trial = &trials[r.trial];
            TrialReport {
                room: trial.room_index,
                target: trial.target_name.clone(),
                success: r.outcome.is_some(),
                execution_time_s: r.outcome.map(|o| o.0),
                position_error_cm: r.outcome.map(|o| o.1),
                rotation_error_deg: r.outcome.and_then(|o| o.2),
                final_distance_cm: flat(r.character.pelvis() - trial.point).length() * 100.0,
                final_style: r.character.style(),
                trajectory: r.trajectory.clone(),
                goal: trial.point.to_array(),
            }
        })
        .collect();
    let ok: Vec<&TrialReport> = per_trial.iter().filter(|t| t.success).collect();
    Ok(EvalReport {
        task: config.task,
        trials: per_trial.len(),
        seed: config.seed,
        success_rate: ok.len() as f32 / per_trial.len().max(1) as f32,
        execution_time_s: mean(ok.iter().filter_map(|t| t.execution_time_s)),
        position_error_cm: mean(ok.iter().filter_map(|t| t.position_error_cm)),
        rotation_error_deg: mean(ok.iter().filter_map(|t| t.rotation_error_deg)),
        penetration_frames_pct: 100.0 * metrics.penetrating as f32 / metrics.frames.max(1) as f32,
        penetration_mean_cm: 100.0 * (metrics.depth_sum / metrics.frames.max(1) as f64) as f32,
        foot_skating_cm: 100.0 * (metrics.skate_sum / metrics.skate_n.max(1) as f64) as f32,
        apd,
        goal_apd_position_cm: mean(goal_apd.0.into_iter()),
        goal_apd_rotation_deg: mean(goal_apd.1.into_iter()),
        rooms: rooms.len(),
        frames_stepped,
        step_ms_per_character: (step_time * 1e3 / frames_stepped.max(1) as f64) as f32,
        config: config.clone(),
        per_trial,
    })
}

/// APD (eq. 5.6): `apd_runs` runs from each of the first `apd_starts` trials' starts to the
/// same goal; the mean over run pairs and frames of the 66-D joint-position distance (m).
fn diversity(
    ctrl: &mut SampController,
    trials: &[Trial],
    rooms: &[EvalRoom],
    config: &EvalConfig,
) -> Result<f32> {
    let fps = ctrl.config.blend.fps;
    let apd_frames = (config.apd_seconds * fps) as usize;
    let starts: Vec<usize> = (0..trials.len().min(config.apd_starts)).collect();
    let mut runs: Vec<Character> = Vec::new();
    for &t in &starts {
        let trial = &trials[t];
        for k in 0..config.apd_runs {
            let mut c = ctrl.spawn(
                trial.start,
                trial.facing,
                mix_seed(config.seed, &[t as u64, k as u64, 0xa9d]),
            );
            let nav = &rooms[trial.room].navmesh;
            let _ = match &trial.target {
                Some(target) => ctrl.interact_with(&mut c, target.clone(), Some(nav)),
                None => ctrl.go_to(&mut c, trial.point, false, Some(nav)),
            };
            runs.push(c);
        }
    }
    let mut apd_sum = vec![0.0f64; starts.len()];
    for _ in 0..apd_frames {
        if runs.is_empty() {
            break;
        }
        ctrl.step(&mut runs)?;
        for (s, group) in runs.chunks(config.apd_runs).enumerate() {
            let mut sum = 0.0f64;
            let mut pairs = 0;
            for a in 0..group.len() {
                for b in a + 1..group.len() {
                    let d: f32 = (0..JOINT_COUNT)
                        .map(|j| (group[a].positions[j] - group[b].positions[j]).length_squared())
                        .sum::<f32>()
                        .sqrt();
                    sum += d as f64;
                    pairs += 1;
                }
            }
            if pairs > 0 {
                apd_sum[s] += sum / pairs as f64;
            }
        }
    }
    Ok(if apd_frames > 0 && !apd_sum.is_empty() {
        (apd_sum.iter().sum::<f64>() / (apd_sum.len() * apd_frames) as f64) as f32
    } else {
        0.0
    })
}
