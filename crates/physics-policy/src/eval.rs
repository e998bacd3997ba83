//! Closed-loop evaluation in the form of the dissertation's Tables 6.1 and 6.2: success rate,
//! execution time (to the first success) and precision (final goal distance of successful
//! trials), over trials that each run one episode of up to 20 s on held-out objects.

use crate::env::{EnvConfig, StartKind, mix};
use crate::error::Result;
use crate::humanoid::DOF_COUNT;
use crate::policy::Policy;
use crate::reference::ReferenceMotion;
use crate::vec_env::VecEnv;
use glam::Vec3;
use serde::Serialize;
use std::sync::Arc;

/// Trials stepped together.
pub const EVAL_BATCH: usize = 256;
/// Time limit of a trial (the dissertation's 20 s).
pub const EVAL_EPISODE_S: f32 = 20.0;

/// One trial's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trial {
    pub success: bool,
    pub execution_time_s: Option<f32>,
    pub final_distance_m: f32,
    pub fell: bool,
    /// How long the trial ran: the time of the fall, or the time limit.
    pub episode_s: f32,
    /// Horizontal distance from the pelvis to the object (furniture box centre, or the box) at
    /// the start: success against distance, from `hsi eval interphys --output`.
    pub start_distance_m: f32,
    /// How the trial started (the rest pose or a reference frame, half each by default).
    pub start: StartKind,
    /// The object's name: the procedural kind (`chair`, `sofa`, ...), the mesh's file stem, or
    /// `box` for the carry tasks.
    pub object: String,
    /// How far the sit target lies behind the seat's front edge, metres (sit only; see
    /// [`crate::objects::ObjectAsset::seat_depth_m`]).
    pub seat_depth_m: Option<f32>,
    /// Sit: where the pelvis ended against the target, metres, `[left, up, forward]` in the
    /// seat's frame ([`crate::env::StepInfo::seat_offset_m`]): a near miss on the seat's
    /// front edge has `forward` > 0 and `up` near 0, one standing `up` of 0.2-0.4.
    pub final_seat_offset_m: Option<[f32; 3]>,
}

/// The report (`hsi eval interphys --json` prints it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    pub task: String,
    pub trials: usize,
    pub seed: u64,
    pub perturb: bool,
    pub objects: String,
    /// Range of the object's distance from the character's start, metres.
    pub distance_m: (f32, f32),
    /// Objects observed within this range ([`EnvConfig::observe_within_m`]; none: as they are).
    pub observe_within_m: Option<f32>,
    /// Sit targets capped at this depth behind the seat's front edge
    /// ([`EnvConfig::sit_depth_max_m`]; none: as anchored, the benchmark).
    pub sit_depth_max_m: Option<f32>,
    pub success_rate: f64,
    /// Mean time to the first success over successful trials, seconds.
    pub execution_time_s: Option<f64>,
    /// Mean final goal distance over successful trials, centimetres.
    pub precision_cm: Option<f64>,
    /// Mean final goal distance over all trials, centimetres.
    pub final_distance_cm: f64,
    pub fall_rate: f64,
    /// Mean trial length, seconds: how long the character stays up (the time limit when it
    /// never falls).
    pub mean_episode_s: f64,
    pub control_steps: u64,
    pub wall_s: f64,
    /// The same rates per start kind (only the kinds that occurred), in [`StartKind`] order.
    pub by_start: Vec<StartSummary>,
    /// The same rates per object name, sorted by name: where success is lost (a deep sofa
    /// asks for more than a chair).
    pub by_object: Vec<ObjectSummary>,
}

/// Success and falls of the trials that started one way.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StartSummary {
    pub start: StartKind,
    pub trials: usize,
    pub success_rate: f64,
    pub fall_rate: f64,
}

/// Success, falls and the mean final distance of the trials on one kind of object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectSummary {
    pub object: String,
    pub trials: usize,
    pub success_rate: f64,
    pub fall_rate: f64,
    /// Mean final goal distance over these trials, centimetres.
    pub final_distance_cm: f64,
    /// Mean depth of the sit target behind the seat's front edge, metres (sit only).
    pub seat_depth_m: Option<f64>,
}

/// Shares of `of` (not empty) that succeeded and that fell.
fn rates(of: &[&Trial]) -> (f64, f64) {
    let n = of.len() as f64;
    let share = |f: fn(&Trial) -> bool| of.iter().filter(|t| f(t)).count() as f64 / n;
    (share(|t| t.success), share(|t| t.fell))
}

/// Per object name, sorted by name.
fn by_object(results: &[Trial]) -> Vec<ObjectSummary> {
    let mut groups: std::collections::BTreeMap<&str, Vec<&Trial>> = Default::default();
    for t in results {
        groups.entry(t.object.as_str()).or_default().push(t);
    }
    groups
        .into_iter()
        .map(|(name, of)| {
            let n = of.len() as f64;
            let (success_rate, fall_rate) = rates(&of);
            ObjectSummary {
                object: name.to_string(),
                trials: of.len(),
                success_rate,
                fall_rate,
                final_distance_cm: of
                    .iter()
                    .map(|t| 100.0 * f64::from(t.final_distance_m))
                    .sum::<f64>()
                    / n,
                seat_depth_m: {
                    let d: Vec<f64> = of
                        .iter()
                        .filter_map(|t| t.seat_depth_m.map(f64::from))
                        .collect();
                    (!d.is_empty()).then(|| d.iter().sum::<f64>() / d.len() as f64)
                },
            }
        })
        .collect()
}

/// Per start kind, in [`StartKind`] order, the kinds with no trial left out.
fn by_start(results: &[Trial]) -> Vec<StartSummary> {
    StartKind::ALL
        .into_iter()
        .filter_map(|k| {
            let of: Vec<&Trial> = results.iter().filter(|t| t.start == k).collect();
            (!of.is_empty()).then(|| {
                let (success_rate, fall_rate) = rates(&of);
                StartSummary {
                    start: k,
                    trials: of.len(),
                    success_rate,
                    fall_rate,
                }
            })
        })
        .collect()
}

/// Runs `trials` episodes of `config` (its episode length is set to [`EVAL_EPISODE_S`]) with
/// `policy`; `progress(done, total)` after each batch.
pub fn evaluate(
    config: &EnvConfig,
    policy: &mut dyn Policy,
    trials: usize,
    threads: usize,
    reference: Arc<ReferenceMotion>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(EvalReport, Vec<Trial>)> {
    let t0 = std::time::Instant::now();
    let mut cfg = config.clone();
    cfg.episode_s = EVAL_EPISODE_S;
    let mut results = Vec::with_capacity(trials);
    let mut steps = 0u64;
    let mut chunk = 0u64;
    while results.len() < trials {
        let n = (trials - results.len()).min(EVAL_BATCH);
        let mut c = cfg.clone();
        c.seed = mix(config.seed, chunk);
        chunk += 1;
        let mut v = VecEnv::new(&c, n, threads, reference.clone())?;
        // Each trial as it starts; the outcome is filled in when its episode ends.
        let start: Vec<Trial> = v
            .envs()
            .iter()
            .map(|e| {
                let d = e.object().0 - e.states().position[0];
                Trial {
                    success: false,
                    execution_time_s: None,
                    final_distance_m: f32::NAN,
                    fell: false,
                    episode_s: 0.0,
                    start_distance_m: Vec3::new(d.x, 0.0, d.z).length(),
                    start: e.start_kind(),
                    object: e
                        .furniture()
                        .map_or_else(|| "box".to_string(), |(a, _)| a.name.clone()),
                    seat_depth_m: e.seat_depth_m(),
                    final_seat_offset_m: None,
                }
            })
            .collect();
        let mut done: Vec<Option<Trial>> = vec![None; n];
        let mut actions = vec![0.0f32; n * DOF_COUNT];
        while done.iter().any(Option::is_none) {
            policy.act(&v.obs, n, &mut actions)?;
            v.step(&actions)?;
            steps += n as u64;
            for (i, info) in v.info.iter().enumerate() {
                if info.done && done[i].is_none() {
                    done[i] = Some(Trial {
                        success: info.first_success_s.is_some(),
                        execution_time_s: info.first_success_s,
                        final_distance_m: info.goal_distance_m,
                        fell: !info.truncated,
                        episode_s: info.episode_s,
                        final_seat_offset_m: info.seat_offset_m.map(|o| o.to_array()),
                        ..start[i].clone()
                    });
                }
            }
        }
        results.extend(done.into_iter().flatten());
        progress(results.len(), trials);
    }
    let n = results.len().max(1) as f64;
    let ok: Vec<&Trial> = results.iter().filter(|t| t.success).collect();
    let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let report = EvalReport {
        task: config.task.name().to_string(),
        trials: results.len(),
        seed: config.seed,
        perturb: config.perturb,
        objects: match &config.objects {
            crate::objects::ObjectSource::Procedural { held_out: true } => {
                "procedural-heldout".into()
            }
            crate::objects::ObjectSource::Procedural { held_out: false } => {
                "procedural-train".into()
            }
            crate::objects::ObjectSource::Assets(a) => format!("{} meshes", a.len()),
        },
        distance_m: config.distance_m,
        observe_within_m: Some(config.observe_within_m).filter(|m| m.is_finite()),
        sit_depth_max_m: Some(config.sit_depth_max_m).filter(|m| m.is_finite()),
        success_rate: ok.len() as f64 / n,
        execution_time_s: mean(
            ok.iter()
                .filter_map(|t| t.execution_time_s.map(f64::from))
                .collect(),
        ),
        precision_cm: mean(
            ok.iter()
                .map(|t| 100.0 * t.final_distance_m as f64)
                .collect(),
        ),
        final_distance_cm: results
            .iter()
            .map(|t| 100.0 * t.final_distance_m as f64)
            .sum::<f64>()
            / n,
        fall_rate: results.iter().filter(|t| t.fell).count() as f64 / n,
        mean_episode_s: results.iter().map(|t| f64::from(t.episode_s)).sum::<f64>() / n,
        control_steps: steps,
        wall_s: t0.elapsed().as_secs_f64(),
        by_start: by_start(&results),
        by_object: by_object(&results),
    };
    Ok((report, results))
}
