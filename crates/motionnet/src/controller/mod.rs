//! The SAMP character controller: many [`Character`]s, one shared [`SampModels`], one
//! batched MotionNet call per step. Per step and character: the command becomes goals
//! ([`command`]), the state becomes X and the target's cuboid I (`Feed`), MotionNet predicts
//! Y with z ~ N(0, latent_std^2), and Y is blended into the state (`Read`, [`character`]).
//! Deterministic: each character draws z from its own seeded stream.
//!
//! ```no_run
//! use hsi_motionnet::controller::{Command, SampController};
//! use hsi_motionnet::runtime::SampModels;
//! use hsi_core::glam::Vec3;
//! let mut ctrl = SampController::new(SampModels::shipped(1)?, Default::default());
//! let mut crowd: Vec<_> = (0..10)
//!     .map(|i| ctrl.spawn(Vec3::new(i as f32, 0.0, 0.0), Vec3::Z, i))
//!     .collect();
//! crowd[0].command = Command::Move { direction: Vec3::Z, run: false };
//! for _ in 0..300 {
//!     ctrl.step(&mut crowd)?; // 30 Hz
//! }
//! # Ok::<(), hsi_motionnet::MotionNetError>(())
//! ```

pub mod character;
pub mod command;
pub mod series;

pub use character::{BlendConfig, Character, look_rotation};
pub use command::{Command, GoalConfig, Interaction, InteractionTarget};

use crate::error::{MotionNetError, Result};
use crate::features::frame::RootFrame;
use crate::features::layout::{GOAL_NET_OUTPUT_DIM, STATE_DIM, VOXEL_DIM};
use crate::features::state::StateFeatures;
use crate::features::voxel::InteractionCuboid;
use crate::runtime::SampModels;
use command::Navigation;
use hsi_core::glam::Vec3;
use hsi_navmesh::{NavMesh, NavQuery, Path};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// Every tunable of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// z ~ N(0, latent_std^2) per frame (SAMP: 0.1).
    pub latent_std: f32,
    /// GoalNet's z ~ N(0, goal_latent_std^2) (SAMP: 1).
    pub goal_latent_std: f32,
    /// Where the approach path ends: this far in front of the pelvis goal, on the floor.
    pub approach_offset_m: f32,
    pub blend: BlendConfig,
    pub goals: GoalConfig,
}

impl Default for ControllerConfig {
    fn default() -> ControllerConfig {
        ControllerConfig {
            latent_std: 0.1,
            goal_latent_std: 1.0,
            approach_offset_m: 0.5,
            blend: BlendConfig::default(),
            goals: GoalConfig::default(),
        }
    }
}

/// What one step did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepReport {
    /// Characters whose prediction was not finite and was dropped (state kept).
    pub rejected: usize,
}

/// Standard normal samples (Box-Muller), so z needs no extra distribution crate.
fn gaussian(rng: &mut impl Rng, out: &mut [f32], std: f32) {
    for pair in out.chunks_mut(2) {
        let u1: f32 = rng.random::<f32>().max(f32::MIN_POSITIVE);
        let u2: f32 = rng.random::<f32>();
        let r = (-2.0 * u1.ln()).sqrt() * std;
        let a = std::f32::consts::TAU * u2;
        pair[0] = r * a.cos();
        if pair.len() > 1 {
            pair[1] = r * a.sin();
        }
    }
}

pub struct SampController {
    pub models: SampModels,
    pub config: ControllerConfig,
    start: StateFeatures,
    query: NavQuery,
    path: Path,
    z: Vec<f32>,
    x1: Vec<f32>,
    x2: Vec<f32>,
    y: Vec<f32>,
}

impl SampController {
    pub fn new(models: SampModels, config: ControllerConfig) -> SampController {
        let start = StateFeatures::decode(&models.start_state).unwrap_or_default();
        SampController {
            models,
            config,
            start,
            query: NavQuery::new(),
            path: Path::default(),
            z: Vec::new(),
            x1: Vec::new(),
            x2: Vec::new(),
            y: Vec::new(),
        }
    }

    /// A character standing at `position` (on the floor) facing `forward`, with its own
    /// random stream `seed`.
    pub fn spawn(&self, position: Vec3, forward: Vec3, seed: u64) -> Character {
        let root = RootFrame::new(
            Vec3::new(position.x, self.config.blend.floor_y, position.z),
            forward,
        );
        Character::from_state(&self.start, root, ChaCha8Rng::seed_from_u64(seed))
    }

    /// One 1/30 s step of every character, in one MotionNet call.
    pub fn step(&mut self, characters: &mut [Character]) -> Result<StepReport> {
        let n = characters.len();
        let latent = self.models.motion.latent;
        self.z.resize(n * latent, 0.0);
        self.x1.resize(n * STATE_DIM, 0.0);
        self.x2.resize(n * VOXEL_DIM, 0.0);
        self.y.resize(n * STATE_DIM, 0.0);
        for (i, c) in characters.iter_mut().enumerate() {
            let target = c.control(&self.config.goals);
            let x1: &mut [f32; STATE_DIM] = (&mut self.x1[i * STATE_DIM..(i + 1) * STATE_DIM])
                .try_into()
                .map_err(|_| MotionNetError::Controller("state buffer".into()))?;
            c.feed(x1);
            let x2: &mut [f32; VOXEL_DIM] = (&mut self.x2[i * VOXEL_DIM..(i + 1) * VOXEL_DIM])
                .try_into()
                .map_err(|_| MotionNetError::Controller("voxel buffer".into()))?;
            match target {
                Some(cuboid) => cuboid.encode_in_root(&c.root, x2),
                None => crate::features::encode_no_target(x2),
            }
            gaussian(
                &mut c.rng,
                &mut self.z[i * latent..(i + 1) * latent],
                self.config.latent_std,
            );
        }
        self.models
            .motion
            .predict(n, &self.z, &self.x1, &self.x2, &mut self.y)?;
        let mut report = StepReport::default();
        for (i, c) in characters.iter_mut().enumerate() {
            if !c.read(
                &self.y[i * STATE_DIM..(i + 1) * STATE_DIM],
                &self.config.blend,
            ) {
                report.rejected += 1;
            }
        }
        Ok(report)
    }

    /// GoalNet samples for `cuboid`: `count` pelvis goals (world position, horizontal unit
    /// forward), drawn from `rng`.
    pub fn sample_goals(
        &mut self,
        cuboid: &InteractionCuboid,
        count: usize,
        rng: &mut impl Rng,
    ) -> Result<Vec<(Vec3, Vec3)>> {
        let latent = self.models.goal.latent;
        let mut cond = vec![0.0; VOXEL_DIM];
        let one: &mut [f32; VOXEL_DIM] = (&mut cond[..])
            .try_into()
            .map_err(|_| MotionNetError::Controller("voxel buffer".into()))?;
        cuboid.encode_in_object(one);
        let cond: Vec<f32> = cond.repeat(count);
        let mut z = vec![0.0; count * latent];
        gaussian(rng, &mut z, self.config.goal_latent_std);
        let mut out = vec![0.0; count * GOAL_NET_OUTPUT_DIM];
        self.models.goal.sample(count, &z, &cond, &mut out)?;
        Ok(out
            .chunks_exact(GOAL_NET_OUTPUT_DIM)
            .map(|g| {
                let p = cuboid.center + cuboid.rotation * Vec3::new(g[0], g[1], g[2]);
                let f = cuboid.rotation * Vec3::new(g[3], g[4], g[5]);
                (p, Vec3::new(f.x, 0.0, f.z).normalize_or(Vec3::Z))
            })
            .collect())
    }

    fn plan(&mut self, c: &mut Character, to: Vec3, navmesh: Option<&NavMesh>) -> Result<()> {
        let waypoints = match navmesh {
            Some(mesh) => {
                self.query
                    .find_path(mesh, c.root.position, to, &mut self.path)
                    .map_err(|e| MotionNetError::Controller(format!("no path: {}", e.reason())))?;
                let mut w = self.path.waypoints.clone();
                if let Some(first) = w.first_mut() {
                    *first = c.root.position;
                }
                w
            }
            None => vec![c.root.position, to],
        };
        c.navigation = Some(Navigation {
            waypoints,
            segment: 0,
        });
        Ok(())
    }

    /// Goal mode: GoalNet samples where the pelvis goes on `cuboid`, the navmesh gives the
    /// way there (straight if `navmesh` is None), and the character walks and sits or lies.
    pub fn interact(
        &mut self,
        c: &mut Character,
        cuboid: Arc<InteractionCuboid>,
        interaction: Interaction,
        navmesh: Option<&NavMesh>,
    ) -> Result<InteractionTarget> {
        let (goal_position, goal_forward) = self.sample_goals(&cuboid, 1, &mut c.rng)?[0];
        let target = InteractionTarget {
            cuboid,
            interaction,
            goal_position,
            goal_forward,
        };
        self.interact_with(c, target.clone(), navmesh)?;
        Ok(target)
    }

    /// Goal mode with a given pelvis goal (no GoalNet sample). The path ends on the floor
    /// next to the goal: in front of a seat, beside a bed (the first reachable of a few
    /// candidates around the goal).
    pub fn interact_with(
        &mut self,
        c: &mut Character,
        target: InteractionTarget,
        navmesh: Option<&NavMesh>,
    ) -> Result<()> {
        let f = target.goal_forward;
        let side = Vec3::new(-f.z, 0.0, f.x);
        let dirs: [Vec3; 8] = match target.interaction {
            Interaction::Sit => [
                f,
                (f + side).normalize(),
                (f - side).normalize(),
                side,
                -side,
                -f,
                (side - f).normalize(),
                (-side - f).normalize(),
            ],
            Interaction::Lie => [
                side,
                -side,
                (side + f).normalize(),
                (-side + f).normalize(),
                (side - f).normalize(),
                (-side - f).normalize(),
                -f,
                f,
            ],
        };
        let floor_y = self.config.blend.floor_y;
        let floor = |p: Vec3| Vec3::new(p.x, floor_y, p.z);
        let Some(mesh) = navmesh else {
            self.plan(
                c,
                floor(target.goal_position + f * self.config.approach_offset_m),
                None,
            )?;
            c.command = Command::Interact(target);
            return Ok(());
        };
        let mut last = None;
        for r in [
            self.config.approach_offset_m,
            self.config.approach_offset_m + 0.3,
            self.config.approach_offset_m + 0.7,
        ] {
            for d in dirs {
                let to = floor(target.goal_position + d * r);
                match self.plan(c, to, Some(mesh)) {
                    Ok(()) => {
                        let end = c.waypoints().last().copied().unwrap_or(c.root.position);
                        let on_floor = (end.y - floor_y).abs() < 0.15;
                        let close = Vec3::new(end.x - to.x, 0.0, end.z - to.z).length() < 0.3;
                        if on_floor && close {
                            c.command = Command::Interact(target);
                            return Ok(());
                        }
                    }
                    Err(e) => last = Some(e),
                }
            }
        }
        c.navigation = None;
        Err(last.unwrap_or_else(|| {
            MotionNetError::Controller("no reachable floor next to the goal".into())
        }))
    }

    /// Walk (or run) to `position` along the navmesh and stop.
    pub fn go_to(
        &mut self,
        c: &mut Character,
        position: Vec3,
        run: bool,
        navmesh: Option<&NavMesh>,
    ) -> Result<()> {
        self.plan(c, position, navmesh)?;
        c.command = Command::GoTo { position, run };
        Ok(())
    }
}
