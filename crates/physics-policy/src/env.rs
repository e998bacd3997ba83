//! One training or evaluation environment: episode set-up (object randomisation, reference
//! state initialisation), 30 Hz control over four 120 Hz physics steps, rewards, early
//! termination, success bookkeeping and perturbations. Every episode draws from its own seeded
//! stream, so a run with the same seed replays exactly.

use crate::error::{PolicyError, Result};
use crate::humanoid::{DOF_COUNT, HumanoidSpec, pd_targets};
use crate::objects::{ObjectAsset, ObjectSource, Placement, procedural, seat_forward};
use crate::reference::{
    ClipAtStart, ClipOnObject, ReferenceMotion, ReferenceState, kinematic_states,
};
use crate::sim::{BodyStates, HumanoidSim, SimConfig};
use crate::state::{CHAR_OBJ_OBS, CHAR_OBS, character_features, object_features, shift_within};
use crate::task::{self, Goal, TaskKind};
use glam::{Quat, Vec3};
use hsi_core::anchor::{Anchor, AnchorKind};
use hsi_core::procedural::furniture::FurnitureKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Physics steps per control step.
pub const SUBSTEPS: usize = (crate::PHYSICS_HZ / crate::CONTROL_HZ) as usize;
/// Perturbations: projectiles per episode, their mass, radius and speed.
pub const PROJECTILES: usize = 20;
pub const PROJECTILE_KG: f32 = 1.2;
pub const PROJECTILE_RADIUS_M: f32 = 0.08;
pub const PROJECTILE_SPEED_M_S: f32 = 8.0;

/// Starts on the object may overlap it by this much (metres; rapier's allowed penetration).
const START_CLEARANCE_M: f32 = 0.005;
/// Such starts are tried moved forward by up to `START_SHIFTS` steps of this (metres), each
/// raised up to `START_LIFTS` times by the deepest overlap, at most `START_MAX_LIFT_M`.
const START_SHIFT_STEP_M: f32 = 0.04;
const START_SHIFTS: usize = 8;
const START_LIFTS: usize = 3;
const START_MAX_LIFT_M: f32 = 0.08;

/// How far from straight at the object an episode that starts in a gait may face, radians
/// (see [`EnvConfig::track_gait_starts`]).
pub const GAIT_AIM_RAD: f32 = 0.5;

/// Arrival starts ([`EnvConfig::arrival_probability`]) hold the tracking reference this long
/// per radian the character has to turn, seconds (180 degrees in about 1.6 s).
pub const ARRIVAL_S_PER_RAD: f32 = 0.5;

/// A cycle slower than this is a loop in place (an idle), not a gait to follow, m/s.
pub const MIN_GAIT_M_S: f32 = 0.3;
/// How far behind a seat's front edge the shipped seated clip (`sit_idle`) puts the pelvis
/// with its legs clear of the seat: seated starts on deeper targets are moved forward to about
/// here before the legs stop passing through the seat's front (0.35-0.37 m on sofas and
/// armchairs, `tests/env.rs`). [`EnvConfig::sit_depth_max_m`] can cap targets at it.
pub const SEATED_CLIP_DEPTH_M: f32 = 0.35;
/// [`EnvConfig::front_approach_m`]: a pelvis this far ahead of the sit target, along the
/// seat's facing, is in front of the seat (metres).
pub const FRONT_ZONE_M: f32 = 0.3;

/// What an episode's tracking reward follows.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Track {
    /// An interaction clip placed on the object.
    Object(ClipOnObject),
    /// The start's clip (a cycle) continued from where the episode started.
    Start(ClipAtStart),
}

/// The settings of an environment (validated by [`EnvConfig::validate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    pub task: TaskKind,
    pub seed: u64,
    /// Episode length, seconds (training: 10 s for sit and lie, 15 s for carry).
    pub episode_s: f32,
    /// Probability of starting from a reference state (else the rest pose, standing).
    pub rsi_probability: f32,
    /// Probability of starting on the object instead, from a frame of the task's interaction
    /// clips (sitting down, seated, lying) placed on the goal: a training aid that lets the
    /// policy meet the end of the task before it can walk there (0 when evaluating; no effect
    /// for carry). Drawn after [`EnvConfig::rsi_probability`]'s start is set aside.
    pub interaction_start_probability: f32,
    /// Name prefixes of the clips such starts draw from (empty: the task's
    /// [`crate::reference::interaction_clips`]).
    pub interaction_clips: Vec<String>,
    /// Share of the starts on the object that are arrivals instead: standing in the first
    /// frame of sitting down (`sit_enter`), turned about the pelvis by up to
    /// [`EnvConfig::arrival_turn_rad`] either way, the tracking reference holding that frame
    /// ([`ARRIVAL_S_PER_RAD`]) while the character turns into it. A walk arrives facing the
    /// seat, and no clip turns round to sit (a training aid, 0 when evaluating).
    pub arrival_probability: f32,
    /// The largest turn an arrival start needs, radians (0 to pi).
    pub arrival_turn_rad: f32,
    /// Report [`task::tracking_reward`] against the continuation of the start's clip in
    /// episodes that start on the object ([`StepInfo::tracking`]; a training aid).
    pub tracking: bool,
    /// Episodes that start in a frame of a gait (a cycle that travels, see
    /// [`MIN_GAIT_M_S`]: the walks) face the object
    /// (within [`GAIT_AIM_RAD`]) and, with [`EnvConfig::tracking`], are paid the tracking
    /// reward against the cycle continued from the start until its pelvis comes within the
    /// object's clearance radius or passes it: a gait to follow on the way (a training aid, off when
    /// evaluating).
    pub track_gait_starts: bool,
    /// Share of those gait starts that face the object and are tracked; the others place it in
    /// any direction, untracked, as an evaluation's reference starts do (a walk that has to turn
    /// round). Only read with [`EnvConfig::track_gait_starts`].
    pub gait_aim_probability: f32,
    /// Procedural kinds the episodes draw (empty: all of the task's
    /// [`crate::objects::procedural_kinds`]): a training choice, e.g. seats a sit-down clip
    /// can reach; evaluations keep them all.
    pub object_kinds: Vec<FurnitureKind>,
    /// Sit targets deeper than this behind their seat's front edge are moved forward, along
    /// the seat's facing, to this depth (infinite: where the furniture's anchor puts them, the
    /// default and the benchmark). [`SEATED_CLIP_DEPTH_M`] is where the shipped seated clip's
    /// legs fit: an alternative benchmark for deep sofas, reported beside the default.
    pub sit_depth_max_m: f32,
    /// Training shaping for sit, off (0) by default and in evaluations: while the pelvis is
    /// not in front of the seat, the reward's far term walks to a point this far (metres) in
    /// front of the target instead of to the object's centre. Without it a character that
    /// reaches a chair or sofa from behind stops at the backrest, where walking round pays no
    /// more than standing (`crates/physics-policy/README.md`).
    pub front_approach_m: f32,
    /// Object distance from the character's start, metres.
    pub distance_m: (f32, f32),
    /// Objects and carry targets farther than this from the pelvis are observed at this
    /// distance in their true direction ([`crate::state::shift_within`]; infinite: as they
    /// are). A policy's card names the range it was trained for
    /// ([`crate::policy::PolicyCard::observe_within_m`]).
    pub observe_within_m: f32,
    /// Uniform furniture scale.
    pub scale: (f32, f32),
    /// Box size factor per axis, of [`BOX_BASE_M`].
    pub box_scale: (f32, f32),
    pub box_mass_kg: (f32, f32),
    /// Projectiles and a moved object mid-task.
    pub perturb: bool,
    /// Strength of the training helper (see `HumanoidSim::set_assist`); 0 when evaluating.
    pub assist: f32,
    /// End the episode when the character falls.
    pub early_termination: bool,
    pub objects: ObjectSource,
    pub sim: SimConfig,
}

/// Carry box base size (50 x 35 x 30 cm: width, height, depth).
pub const BOX_BASE_M: Vec3 = Vec3::new(0.5, 0.30, 0.35);

impl EnvConfig {
    pub fn new(task: TaskKind, seed: u64) -> EnvConfig {
        EnvConfig {
            task,
            seed,
            episode_s: task.episode_s(),
            rsi_probability: 0.5,
            interaction_start_probability: 0.0,
            interaction_clips: Vec::new(),
            arrival_probability: 0.0,
            arrival_turn_rad: std::f32::consts::PI,
            tracking: false,
            track_gait_starts: false,
            gait_aim_probability: 1.0,
            object_kinds: Vec::new(),
            sit_depth_max_m: f32::INFINITY,
            front_approach_m: 0.0,
            distance_m: (1.0, 10.0),
            observe_within_m: f32::INFINITY,
            scale: (0.8, 1.2),
            box_scale: (0.5, 1.5),
            box_mass_kg: (5.0, 26.0),
            perturb: false,
            assist: 0.0,
            early_termination: true,
            objects: ObjectSource::Procedural { held_out: false },
            sim: SimConfig::default(),
        }
    }

    pub fn validate(&self) -> Result<()> {
        let range = |name: &str, r: (f32, f32), lo: f32| {
            if !(r.0.is_finite() && r.1.is_finite() && r.0 >= lo && r.0 <= r.1) {
                return Err(PolicyError::Config(format!(
                    "{name} {r:?} must be an ordered range >= {lo}"
                )));
            }
            Ok(())
        };
        range("distance_m", self.distance_m, 0.0)?;
        if self.observe_within_m.is_nan() || self.observe_within_m <= 0.0 {
            return Err(PolicyError::Config(format!(
                "observe_within_m {} must be positive (infinite: objects observed as they are)",
                self.observe_within_m
            )));
        }
        range("scale", self.scale, 0.05)?;
        range("box_scale", self.box_scale, 0.05)?;
        range("box_mass_kg", self.box_mass_kg, 0.1)?;
        if !(self.episode_s.is_finite() && self.episode_s > 0.0) {
            return Err(PolicyError::Config(format!(
                "episode_s {} must be positive",
                self.episode_s
            )));
        }
        if !(0.0..=1.0).contains(&self.interaction_start_probability) {
            return Err(PolicyError::Config(format!(
                "interaction_start_probability {} must lie in [0, 1]",
                self.interaction_start_probability
            )));
        }
        if !(0.0..=1.0).contains(&self.arrival_probability) {
            return Err(PolicyError::Config(format!(
                "arrival_probability {} must lie in [0, 1]",
                self.arrival_probability
            )));
        }
        if !(0.0..=std::f32::consts::PI).contains(&self.arrival_turn_rad) {
            return Err(PolicyError::Config(format!(
                "arrival_turn_rad {} must lie in [0, pi]",
                self.arrival_turn_rad
            )));
        }
        if !(0.0..=1.0).contains(&self.gait_aim_probability) {
            return Err(PolicyError::Config(format!(
                "gait_aim_probability {} must lie in [0, 1]",
                self.gait_aim_probability
            )));
        }
        if !(0.0..=1.0).contains(&self.rsi_probability) {
            return Err(PolicyError::Config(format!(
                "rsi_probability {} must lie in [0, 1]",
                self.rsi_probability
            )));
        }
        if self.sit_depth_max_m.is_nan() || self.sit_depth_max_m <= 0.0 {
            return Err(PolicyError::Config(format!(
                "sit_depth_max_m {} must be positive",
                self.sit_depth_max_m
            )));
        }
        if !(0.0..=3.0).contains(&self.front_approach_m) {
            return Err(PolicyError::Config(format!(
                "front_approach_m {} must lie in [0, 3] metres",
                self.front_approach_m
            )));
        }
        let allowed = crate::objects::procedural_kinds(anchor_kind(self.task));
        if let Some(k) = self.object_kinds.iter().find(|k| !allowed.contains(k)) {
            let names: Vec<&str> = allowed.iter().map(|k| k.name()).collect();
            return Err(PolicyError::Config(format!(
                "object kind {} is not one of the {} task's ({})",
                k.name(),
                self.task.name(),
                names.join(", ")
            )));
        }
        if let ObjectSource::Assets(a) = &self.objects {
            let kind = anchor_kind(self.task);
            if !self.task.is_carry() && !a.iter().any(|o| o.has(kind)) {
                return Err(PolicyError::Config(format!(
                    "no object has a {kind:?} anchor"
                )));
            }
        }
        Ok(())
    }
}

fn anchor_kind(task: TaskKind) -> AnchorKind {
    match task {
        TaskKind::Lie => AnchorKind::Lie,
        _ => AnchorKind::Sit,
    }
}

/// What one control step reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    pub reward: f32,
    /// The episode ended (fall, time-out or a non-finite state).
    pub done: bool,
    /// It ended by time-out (value bootstrapping should continue).
    pub truncated: bool,
    /// The goal is met at this step.
    pub success: bool,
    /// Time of the first success this episode, seconds.
    pub first_success_s: Option<f32>,
    /// Current goal distance (precision when the episode ends), metres.
    pub goal_distance_m: f32,
    /// Sit: the pelvis less the target in the seat's frame, metres: `x` to the sitter's
    /// left, `y` up, `z` forward (towards the seat's front edge). Where a near miss sits, stands
    /// or stops; `None` for the other tasks.
    pub seat_offset_m: Option<Vec3>,
    /// The physics state was not finite (the episode was reset).
    pub exploded: bool,
    /// Seconds into the episode at this step (before any reset): how long the character
    /// stayed up when `done` is set by a fall.
    pub episode_s: f32,
    /// This episode started on the object ([`EnvConfig::interaction_start_probability`]):
    /// its success says little about reaching the object.
    pub interaction_start: bool,
    /// [`task::tracking_reward`] of this step (0 unless [`EnvConfig::tracking`] and the
    /// episode started on the object or, with [`EnvConfig::track_gait_starts`], in a gait
    /// still short of the object).
    pub tracking: f32,
}

/// How an episode started: evaluations mix them (half rest pose, half reference frames), and
/// each falls in its own way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StartKind {
    /// The rest pose, standing.
    #[default]
    Rest,
    /// A frame of a reference clip that does not travel (idles, turns on the spot).
    Reference,
    /// A frame of a gait (a cycle faster than [`MIN_GAIT_M_S`]: the walks).
    Walk,
    /// On the object ([`EnvConfig::interaction_start_probability`]).
    OnObject,
}

impl StartKind {
    /// Every kind, in the order reports list them.
    pub const ALL: [StartKind; 4] = [
        StartKind::Rest,
        StartKind::Reference,
        StartKind::Walk,
        StartKind::OnObject,
    ];

    /// The name `--json` and `--output` print.
    pub fn name(self) -> &'static str {
        match self {
            StartKind::Rest => "rest",
            StartKind::Reference => "reference",
            StartKind::Walk => "walk",
            StartKind::OnObject => "on_object",
        }
    }
}

/// One environment.
pub struct Env {
    pub config: EnvConfig,
    sim: HumanoidSim,
    reference: Arc<ReferenceMotion>,
    /// The task's interaction clips, for starts on the object.
    interaction: Arc<ReferenceMotion>,
    start_kind: StartKind,
    /// Where the start's clip was placed (the tracking reference).
    track: Option<Track>,
    /// Tracking a cycle stops where its pelvis comes this close to the object (metres).
    clearance_m: f32,
    /// The goal's anchor in the world (furniture tasks).
    anchor: Option<Anchor>,
    /// How far the sit target lies behind the seat's front edge, metres, scaled
    /// ([`ObjectAsset::seat_depth_m`]).
    seat_depth_m: Option<f32>,
    offset: [f32; DOF_COUNT],
    scale: [f32; DOF_COUNT],
    states: BodyStates,
    episode: u64,
    rng: ChaCha8Rng,
    step_index: u32,
    max_steps: u32,
    goal: Goal,
    /// The furniture's (or box's) centre and rotation for the observation.
    object: (Vec3, Quat),
    asset: Option<(ObjectAsset, Placement)>,
    box_lifted: bool,
    first_success_s: Option<f32>,
    projectile_steps: Vec<u32>,
    move_step: Option<u32>,
    targets: [f32; DOF_COUNT],
}

impl Env {
    pub fn new(config: EnvConfig, reference: Arc<ReferenceMotion>) -> Result<Env> {
        config.validate()?;
        let spec = HumanoidSpec::amp();
        let (offset, scale) = spec.action_offset_scale();
        let sim = HumanoidSim::new(spec, config.sim);
        let interaction = if config.interaction_clips.is_empty() {
            reference.only(crate::reference::interaction_clips(config.task))
        } else {
            let p: Vec<&str> = config
                .interaction_clips
                .iter()
                .map(|s| s.as_str())
                .collect();
            reference.only(&p)
        };
        if config.interaction_start_probability > 0.0
            && interaction.is_empty()
            && !config.task.is_carry()
        {
            return Err(PolicyError::Config(format!(
                "no reference clip starts with any of {:?}",
                config.interaction_clips
            )));
        }
        let interaction = Arc::new(interaction);
        let reference = Arc::new(reference.only(&crate::reference::START_CLIPS));
        let max_steps = (config.episode_s * crate::CONTROL_HZ as f32)
            .round()
            .max(1.0) as u32;
        let mut env = Env {
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            config,
            sim,
            reference,
            interaction,
            start_kind: StartKind::Rest,
            track: None,
            clearance_m: 0.0,
            anchor: None,
            seat_depth_m: None,
            offset,
            scale,
            states: BodyStates::default(),
            episode: 0,
            step_index: 0,
            max_steps,
            goal: Goal::Carry { target: Vec3::ZERO },
            object: (Vec3::ZERO, Quat::IDENTITY),
            asset: None,
            box_lifted: false,
            first_success_s: None,
            projectile_steps: Vec::new(),
            move_step: None,
            targets: [0.0; DOF_COUNT],
        };
        env.reset();
        Ok(env)
    }

    pub fn obs_dim(&self) -> usize {
        self.config.task.obs_dim()
    }

    pub(crate) fn clear_assist(&mut self) {
        self.sim.set_assist(0.0);
    }

    /// The humanoid's body states now.
    pub fn states(&self) -> &BodyStates {
        &self.states
    }

    pub fn goal(&self) -> &Goal {
        &self.goal
    }

    /// Position and rotation of the object the observation describes (furniture's box
    /// centre, or the carried box).
    pub fn object(&self) -> (Vec3, Quat) {
        self.object
    }

    /// This episode started on the object (see [`EnvConfig::interaction_start_probability`]).
    pub fn started_on_object(&self) -> bool {
        self.start_kind == StartKind::OnObject
    }

    /// How this episode started.
    pub fn start_kind(&self) -> StartKind {
        self.start_kind
    }

    /// The action that drives the PD targets to the next frame of the clip this episode
    /// started in (episodes that start on the object; `false` otherwise): playback of the
    /// reference through the PD controllers, for the tracking bootstrap's baselines.
    pub fn reference_action(&self, out: &mut [f32; DOF_COUNT]) -> bool {
        let Some(r) = self.track_state(self.step_index as usize + 1) else {
            return false;
        };
        crate::humanoid::action_for_pose(
            &self.sim.spec,
            &self.offset,
            &self.scale,
            &r.pose.world_rotations(),
            out,
        );
        true
    }

    /// How far behind its seat's front edge this episode's sit target lies, metres (sit
    /// goals; see [`ObjectAsset::seat_depth_m`]).
    pub fn seat_depth_m(&self) -> Option<f32> {
        self.seat_depth_m
    }

    /// With [`EnvConfig::front_approach_m`], while the pelvis is not yet in front of the seat
    /// (less than [`FRONT_ZONE_M`] ahead of the target along the seat's facing), the point the
    /// sit reward's far term walks to: that far in front of the target. `None` otherwise (the
    /// far term walks to the object's centre, as specified).
    pub fn front_approach_point(&self) -> Option<Vec3> {
        let (Goal::Furniture { pelvis, .. }, Some(Anchor::Sit { facing, .. })) =
            (self.goal, self.anchor)
        else {
            return None;
        };
        let ahead = self.config.front_approach_m;
        if ahead <= 0.0 || self.seat_offset_m()?.z >= FRONT_ZONE_M {
            return None;
        }
        Some(pelvis + seat_forward(facing) * ahead)
    }

    /// [`StepInfo::seat_offset_m`] now.
    pub fn seat_offset_m(&self) -> Option<Vec3> {
        let (Goal::Furniture { pelvis, .. }, Some(Anchor::Sit { facing, .. })) =
            (self.goal, self.anchor)
        else {
            return None;
        };
        let forward = seat_forward(facing);
        let left = Vec3::Y.cross(forward);
        let d = self.states.position[0] - pelvis;
        Some(Vec3::new(d.dot(left), d.y, d.dot(forward)))
    }

    /// The furniture of this episode and where it stands (sit and lie).
    pub fn furniture(&self) -> Option<&(ObjectAsset, Placement)> {
        self.asset.as_ref()
    }

    pub fn sim(&self) -> &HumanoidSim {
        &self.sim
    }

    /// Episodes started so far (including the current one).
    pub fn episode(&self) -> u64 {
        self.episode
    }

    /// Seconds into the episode.
    pub fn time_s(&self) -> f32 {
        self.step_index as f32 / crate::CONTROL_HZ as f32
    }

    /// The tracking reference `steps` control steps after the start.
    fn track_state(&self, steps: usize) -> Option<ReferenceState> {
        match self.track? {
            Track::Object(t) => t.state(&self.interaction, steps),
            Track::Start(t) => t.state(&self.reference, steps),
        }
    }

    /// Starts a new episode (its randomness comes from the seed and the episode number).
    pub fn reset(&mut self) {
        self.episode += 1;
        self.rng = ChaCha8Rng::seed_from_u64(mix(self.config.seed, self.episode));
        self.step_index = 0;
        self.first_success_s = None;
        self.box_lifted = false;
        self.sim.clear_projectiles();
        self.sim.clear_furniture();
        self.sim.remove_box();
        self.asset = None;
        self.anchor = None;
        self.seat_depth_m = None;
        self.track = None;
        // The character: at the origin, random heading, rest pose or a reference state.
        let yaw = self
            .rng
            .random_range(-std::f32::consts::PI..std::f32::consts::PI);
        let rsi = self.rng.random::<f32>() < self.config.rsi_probability;
        let start = if rsi {
            self.reference.sample(&mut self.rng, Vec3::ZERO, yaw)
        } else {
            None
        };
        self.start_kind = match start.and_then(|c| c.state(&self.reference, 0)) {
            Some(r) => {
                self.sim.set_pose(&r.pose, Some((&r.prev, r.fps)));
                match start {
                    Some(c) if c.travel_m_s > MIN_GAIT_M_S => StartKind::Walk,
                    _ => StartKind::Reference,
                }
            }
            None => {
                self.sim.stand_at(Vec3::ZERO, yaw);
                StartKind::Rest
            }
        };
        let aim = (self.start_kind == StartKind::Walk && self.config.track_gait_starts && {
            // No draw at 1 (the default), so runs that predate the setting keep their draws.
            let p = self.config.gait_aim_probability;
            p >= 1.0 || self.rng.random::<f32>() < p
        })
        .then_some(yaw);
        self.targets = [0.0; DOF_COUNT];
        self.sim.set_pd_targets(&self.targets);
        self.sim.read(&mut self.states);
        // The object.
        if self.config.task.is_carry() {
            self.place_box(aim);
        } else {
            self.place_furniture(aim);
            let p = self.config.interaction_start_probability;
            if p > 0.0 && self.rng.random::<f32>() < p {
                self.start_on_object();
            }
        }
        if self.track.is_none() && aim.is_some() {
            self.track = start.map(Track::Start);
        }
        // Perturbations.
        self.projectile_steps.clear();
        self.move_step = None;
        if self.config.perturb {
            for _ in 0..PROJECTILES {
                self.projectile_steps
                    .push(self.rng.random_range(1..self.max_steps));
            }
            self.projectile_steps.sort_unstable();
            self.move_step = Some(
                self.rng
                    .random_range(self.max_steps / 5..self.max_steps / 2 + 1),
            );
        }
    }

    /// Puts the character on the goal in a frame of an interaction clip, or turned away from
    /// its first frame (an arrival, see [`EnvConfig::arrival_probability`]).
    fn start_on_object(&mut self) {
        let (pelvis, direction) = match (self.goal, self.anchor) {
            (
                Goal::Furniture {
                    pelvis, head: None, ..
                },
                Some(Anchor::Sit { facing, .. }),
            ) => (pelvis, facing),
            (
                Goal::Furniture {
                    pelvis,
                    head: Some(h),
                    ..
                },
                _,
            ) => (pelvis, h - pelvis),
            _ => return,
        };
        let p = self.config.arrival_probability;
        let arrival = p > 0.0 && self.rng.random::<f32>() < p;
        let placed = if arrival {
            self.interaction
                .first_on_object(&mut self.rng, pelvis, direction)
        } else {
            self.interaction
                .sample_on_object(&mut self.rng, pelvis, direction)
        };
        let Some(mut placed) = placed else {
            return;
        };
        let mut yaw = 0.0;
        if arrival {
            let t = self.config.arrival_turn_rad;
            yaw = self.rng.random_range(-t..=t);
            let hold_s = yaw.abs() * ARRIVAL_S_PER_RAD;
            placed.hold(1 + (hold_s * crate::CONTROL_HZ as f32).round() as usize);
        }
        let forward = Vec3::new(direction.x, 0.0, direction.z).normalize_or_zero();
        let placed = self.clear_of_furniture(placed, forward, yaw);
        if !self.set_placed_pose(&placed, Vec3::ZERO, yaw) {
            return;
        }
        self.track = Some(Track::Object(placed));
        self.sim.set_pd_targets(&self.targets);
        self.sim.read(&mut self.states);
        self.start_kind = StartKind::OnObject;
    }

    /// The clips' bodies are not the humanoid's capsules, nor every seat as deep as the
    /// clip's: a start that overlaps the furniture is thrown off it by the solver. Returns
    /// `placed` moved forward (along `forward`) and up until its start is clear, or as clear
    /// as it gets (the start turned by `yaw` about the pelvis).
    fn clear_of_furniture(
        &mut self,
        placed: ClipOnObject,
        forward: Vec3,
        yaw: f32,
    ) -> ClipOnObject {
        let mut best = (f32::INFINITY, Vec3::ZERO);
        'search: for k in 0..=START_SHIFTS {
            let mut by = forward * (k as f32 * START_SHIFT_STEP_M);
            for _ in 0..START_LIFTS {
                if !self.set_placed_pose(&placed, by, yaw) {
                    break 'search;
                }
                let depth = self.sim.furniture_penetration_m();
                if depth < best.0 {
                    best = (depth, by);
                }
                if depth <= START_CLEARANCE_M {
                    break 'search;
                }
                by.y += depth;
                if by.y > START_MAX_LIFT_M {
                    break;
                }
            }
        }
        let mut placed = placed;
        placed.shift(best.1);
        placed
    }

    /// Poses the humanoid in the start of `placed` moved by `by` and turned by `yaw` about the
    /// pelvis; `false` when the clip is not among this environment's interaction clips.
    fn set_placed_pose(&mut self, placed: &ClipOnObject, by: Vec3, yaw: f32) -> bool {
        let mut p = *placed;
        p.shift(by);
        let Some(mut r) = p.state(&self.interaction, 0) else {
            return false;
        };
        let turn = Quat::from_rotation_y(yaw);
        for q in [&mut r.pose, &mut r.prev] {
            q.rotations[0] = (turn * q.rotations[0]).normalize();
        }
        self.sim.set_pose(&r.pose, Some((&r.prev, r.fps)));
        true
    }

    /// A spot `distance_m` away, in a random direction or within [`GAIT_AIM_RAD`] of `aim`
    /// (a heading); `clearance_m` becomes `avoid_radius`.
    fn random_spot(&mut self, avoid_radius: f32, aim: Option<f32>) -> Vec3 {
        let root = self.states.position[0];
        let (lo, hi) = self.config.distance_m;
        let d = self.rng.random_range(lo..=hi).max(avoid_radius);
        self.clearance_m = avoid_radius;
        let a = match aim {
            Some(yaw) => yaw + self.rng.random_range(-GAIT_AIM_RAD..=GAIT_AIM_RAD),
            None => self
                .rng
                .random_range(-std::f32::consts::PI..std::f32::consts::PI),
        };
        Vec3::new(root.x + d * a.sin(), 0.0, root.z + d * a.cos())
    }

    fn place_furniture(&mut self, aim: Option<f32>) {
        let kind = anchor_kind(self.config.task);
        let asset = match &self.config.objects {
            ObjectSource::Procedural { held_out } => {
                let mut r = if *held_out {
                    ChaCha8Rng::seed_from_u64(mix(self.config.seed ^ 0x4e1d0, self.episode))
                } else {
                    ChaCha8Rng::seed_from_u64(mix(self.config.seed ^ 0x7a41, self.episode))
                };
                procedural(kind, &self.config.object_kinds, &mut r)
            }
            ObjectSource::Assets(list) => {
                let ok: Vec<&ObjectAsset> = list.iter().filter(|o| o.has(kind)).collect();
                (!ok.is_empty()).then(|| ok[self.rng.random_range(0..ok.len())].clone())
            }
        };
        let Some(asset) = asset else {
            // Nothing to sit on: an unreachable goal (never happens with validated configs).
            self.goal = Goal::Carry {
                target: Vec3::new(0.0, -10.0, 0.0),
            };
            return;
        };
        let scale = self
            .rng
            .random_range(self.config.scale.0..=self.config.scale.1);
        let (center, size) = asset.bounds();
        let radius = 0.5 * (size.x * size.x + size.z * size.z).sqrt() * scale + 0.4;
        let spot = self.random_spot(radius, aim);
        let yaw = self
            .rng
            .random_range(-std::f32::consts::PI..std::f32::consts::PI);
        let placement = Placement {
            translation: spot,
            rotation: Quat::from_rotation_y(yaw),
            scale,
        };
        self.set_furniture(asset, placement, center, size);
    }

    fn set_furniture(
        &mut self,
        asset: ObjectAsset,
        placement: Placement,
        center: Vec3,
        size: Vec3,
    ) {
        let kind = anchor_kind(self.config.task);
        let verts: Vec<Vec3> = asset
            .positions
            .iter()
            .map(|p| placement.apply(*p))
            .collect();
        self.sim.clear_furniture();
        self.sim.add_static_mesh(verts, asset.indices.clone());
        let anchors: Vec<&Anchor> = asset.anchors.iter().filter(|a| a.kind() == kind).collect();
        let Some(&&anchor) = anchors.get(self.rng.random_range(0..anchors.len().max(1))) else {
            return;
        };
        let mut world = anchor.transformed(&placement.matrix());
        let mut depth = asset.seat_depth_m(&anchor).map(|d| d * placement.scale);
        if let (Some(d), Anchor::Sit { pelvis, facing }) = (depth, &mut world) {
            let max = self.config.sit_depth_max_m;
            if d > max {
                *pelvis += seat_forward(*facing) * (d - max);
                depth = Some(max);
            }
        }
        let c = placement.apply(center);
        self.goal = task::goal_for_anchor(&world, c, size * placement.scale, placement.rotation);
        self.object = (c, placement.rotation);
        self.anchor = Some(world);
        self.seat_depth_m = depth;
        self.asset = Some((asset, placement));
    }

    fn place_box(&mut self, aim: Option<f32>) {
        let c = self.config.clone();
        let (s0, s1) = c.box_scale;
        let size = BOX_BASE_M
            * Vec3::new(
                self.rng.random_range(s0..=s1),
                self.rng.random_range(s0..=s1),
                self.rng.random_range(s0..=s1),
            );
        let mass = self.rng.random_range(c.box_mass_kg.0..=c.box_mass_kg.1);
        let spot = self.random_spot(0.8, aim);
        let yaw = self
            .rng
            .random_range(-std::f32::consts::PI..std::f32::consts::PI);
        let rot = Quat::from_rotation_y(yaw);
        let at = spot + Vec3::Y * (size.y * 0.5);
        self.sim.set_box(size, mass, at, rot);
        // The target: 1-10 m from the box.
        let (lo, hi) = c.distance_m;
        let d = self.rng.random_range(lo..=hi);
        let a = self
            .rng
            .random_range(-std::f32::consts::PI..std::f32::consts::PI);
        let target = at + Vec3::new(d * a.sin(), 0.0, d * a.cos());
        self.goal = Goal::Carry { target };
        self.object = (at, rot);
    }

    /// One control step: `action` (28 numbers, AMP's normalised PD targets) for 1/30 s. Writes
    /// the next observation to `obs` (after an automatic reset when the episode ended) and the
    /// discriminator features of the reached state (before any reset) to `amp`.
    pub fn step(&mut self, action: &[f32], obs: &mut [f32], amp: &mut [f32]) -> Result<StepInfo> {
        if action.len() != DOF_COUNT {
            return Err(PolicyError::Buffer {
                what: "action",
                got: action.len(),
                want: DOF_COUNT,
            });
        }
        if obs.len() != self.obs_dim() {
            return Err(PolicyError::Buffer {
                what: "observation",
                got: obs.len(),
                want: self.obs_dim(),
            });
        }
        if amp.len() != CHAR_OBJ_OBS {
            return Err(PolicyError::Buffer {
                what: "amp features",
                got: amp.len(),
                want: CHAR_OBJ_OBS,
            });
        }
        pd_targets(&self.offset, &self.scale, action, &mut self.targets);
        self.sim.set_pd_targets(&self.targets);
        self.perturb();
        for _ in 0..SUBSTEPS {
            if self.config.assist > 0.0 {
                self.sim.set_assist(self.config.assist);
            }
            self.sim.step();
        }
        self.step_index += 1;
        self.sim.read(&mut self.states);
        let mut info = StepInfo {
            episode_s: self.time_s(),
            interaction_start: self.started_on_object(),
            ..StepInfo::default()
        };
        if !crate::state::is_finite(&self.states) {
            info.exploded = true;
            info.done = true;
            amp.fill(0.0);
            self.reset();
            self.observe(obs);
            return Ok(info);
        }
        let bx = self.sim.box_state();
        if let Some(b) = bx {
            self.object = (b.position, b.rotation);
        }
        self.features(amp);
        info.reward = match self.goal {
            Goal::Furniture {
                center,
                pelvis,
                head: None,
                ..
            } => {
                let walk_to = self.front_approach_point().unwrap_or(center);
                task::sit_reward(&self.states, walk_to, pelvis)
            }
            Goal::Furniture {
                center,
                pelvis,
                head: Some(h),
                ..
            } => task::lie_reward(&self.states, center, pelvis, h),
            Goal::Carry { target } => {
                let b = bx.map_or((Vec3::ZERO, Vec3::ZERO), |b| (b.position, b.linvel));
                task::carry_reward(&self.states, b.0, b.1, target)
            }
        };
        if let Some(r) = self
            .track_state(self.step_index as usize)
            .filter(|_| self.config.tracking)
        {
            let d = self.object.0 - r.pose.root_translation;
            let d = Vec3::new(d.x, 0.0, d.z);
            let v = r.pose.root_translation - r.prev.root_translation;
            let arrived = d.length() < self.clearance_m || d.dot(v) < 0.0;
            if matches!(self.track, Some(Track::Start(_))) && arrived {
                // The gait would walk on into the object or past it: the task reward takes
                // over.
                self.track = None;
            } else {
                let want = kinematic_states(&self.sim.spec, &r.pose, &r.prev, r.fps);
                info.tracking = task::tracking_reward(&self.states, &want);
            }
        }
        info.goal_distance_m =
            task::goal_distance(&self.goal, &self.states, bx.map(|b| b.position));
        info.seat_offset_m = self.seat_offset_m();
        info.success = info.goal_distance_m < task::success_radius(self.config.task);
        if info.success && self.first_success_s.is_none() {
            self.first_success_s = Some(self.time_s());
        }
        info.first_success_s = self.first_success_s;
        let mut fell = self.config.early_termination && task::has_fallen(&self.states);
        if let (Some(b), Goal::Carry { target }) = (bx, self.goal) {
            let bottom = b.position.y - 0.5 * b.size_m.y;
            self.box_lifted |= bottom > 0.2;
            let far =
                Vec3::new(b.position.x - target.x, 0.0, b.position.z - target.z).length() > 0.5;
            fell |= self.config.early_termination && self.box_lifted && bottom < 0.05 && far;
        }
        let timeout = self.step_index >= self.max_steps;
        info.done = fell || timeout;
        info.truncated = timeout && !fell;
        if info.done {
            self.reset();
        }
        self.observe(obs);
        Ok(info)
    }

    fn perturb(&mut self) {
        while self.projectile_steps.first() == Some(&self.step_index) {
            self.projectile_steps.remove(0);
            let target = self.states.com[self.rng.random_range(0..3usize)];
            let a = self
                .rng
                .random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let from = target
                + Vec3::new(
                    2.0 * a.sin(),
                    self.rng.random_range(-0.3..0.5),
                    2.0 * a.cos(),
                );
            let v = (target - from).normalize_or_zero() * PROJECTILE_SPEED_M_S;
            self.sim
                .launch_projectile(from, v, PROJECTILE_KG, PROJECTILE_RADIUS_M);
        }
        if self.move_step == Some(self.step_index) {
            self.move_step = None;
            let shift = Vec3::new(
                self.rng.random_range(-1.0..1.0),
                0.0,
                self.rng.random_range(-1.0..1.0),
            );
            let turn = Quat::from_rotation_y(self.rng.random_range(-0.8..0.8));
            match self.goal {
                Goal::Carry { .. } => self.goal = self.goal.translated(shift),
                Goal::Furniture { .. } => {
                    // The clip's continuation no longer ends on the object.
                    self.track = None;
                    if let Some((asset, mut p)) = self.asset.take() {
                        p.translation += shift;
                        p.rotation = turn * p.rotation;
                        let (c, s) = asset.bounds();
                        self.set_furniture(asset, p, c, s);
                    }
                }
            }
        }
    }

    /// Character and object features (the first 114 observation entries, and the
    /// discriminator's per-step features).
    pub fn features(&self, out: &mut [f32]) {
        write_features(
            &self.sim,
            &self.states,
            self.object,
            self.config.observe_within_m,
            out,
        );
    }

    /// The full observation of the current state.
    pub fn observe(&self, out: &mut [f32]) {
        write_observation(
            self.config.task,
            &self.sim,
            &self.states,
            self.object,
            &self.goal,
            self.config.observe_within_m,
            out,
        );
    }
}

/// Character and object features (114) of `states` with the object at `object`, perceived
/// within `observe_within_m` of the pelvis; returns the shift that perception applied
/// ([`crate::state::shift_within`]), for the goal points that move with the object.
pub fn write_features(
    sim: &HumanoidSim,
    states: &BodyStates,
    object: (Vec3, Quat),
    observe_within_m: f32,
    out: &mut [f32],
) -> Vec3 {
    character_features(&sim.spec, states, &mut out[..CHAR_OBS]);
    let shift = shift_within(states, object.0, observe_within_m);
    object_features(
        states,
        object.0 + shift,
        object.1,
        &mut out[CHAR_OBS..CHAR_OBJ_OBS],
    );
    shift
}

/// The policy's observation: features, then the goal of `task` (see [`crate::state`]), with
/// objects and targets perceived within `observe_within_m` of the pelvis.
pub fn write_observation(
    task: TaskKind,
    sim: &HumanoidSim,
    states: &BodyStates,
    object: (Vec3, Quat),
    goal: &Goal,
    observe_within_m: f32,
    out: &mut [f32],
) {
    let shift = write_features(
        sim,
        states,
        object,
        observe_within_m,
        &mut out[..CHAR_OBJ_OBS],
    );
    let carried = sim
        .box_state()
        .map_or((Vec3::ZERO, 0.0), |b| (b.size_m, b.mass_kg));
    task::goal_features(
        task,
        goal,
        states,
        carried,
        shift,
        observe_within_m,
        &mut out[CHAR_OBJ_OBS..],
    );
}

/// SplitMix64 of a seed and a counter.
pub fn mix(seed: u64, n: u64) -> u64 {
    let mut z = seed ^ n.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
