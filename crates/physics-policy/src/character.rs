//! `PhysicsCharacter`: the engine-facing InterPhys character. It owns its rapier world (the
//! humanoid, the floor and whatever static geometry the caller adds), a policy and its
//! observation buffer; `step` advances 1/30 s toward the current goal and `pose` reads the
//! result for rendering. Nothing is allocated per step.

use crate::env::{SUBSTEPS, write_observation};
use crate::error::{PolicyError, Result};
use crate::humanoid::{BODY_COUNT, DOF_COUNT, HumanoidSpec, pd_targets};
use crate::policy::Policy;
use crate::sim::{BodyStates, HumanoidSim, SimConfig};
use crate::task::{self, Goal, TaskKind};
use glam::{Quat, Vec3};
use hsi_core::motion::{PHYS_PARENTS, PhysPose};

/// A simulated humanoid driven by a policy.
pub struct PhysicsCharacter {
    sim: HumanoidSim,
    states: BodyStates,
    task: TaskKind,
    goal: Goal,
    object: (Vec3, Quat),
    policy: Box<dyn Policy + Send>,
    obs: Vec<f32>,
    action: [f32; DOF_COUNT],
    targets: [f32; DOF_COUNT],
    offset: [f32; DOF_COUNT],
    scale: [f32; DOF_COUNT],
}

impl PhysicsCharacter {
    /// A character standing at `position` (on the floor) facing `yaw` (radians about +Y, 0 =
    /// +Z), running `policy` for `task`. Until a goal is set it aims at its own feet.
    pub fn new(
        policy: Box<dyn Policy + Send>,
        task: TaskKind,
        position: Vec3,
        yaw: f32,
    ) -> Result<PhysicsCharacter> {
        if policy.obs_dim() != task.obs_dim() {
            return Err(PolicyError::Config(format!(
                "the policy takes {} observations; task {} has {}",
                policy.obs_dim(),
                task.name(),
                task.obs_dim()
            )));
        }
        let spec = HumanoidSpec::amp();
        let (offset, scale) = spec.action_offset_scale();
        let mut sim = HumanoidSim::new(spec, SimConfig::default());
        sim.stand_at(position, yaw);
        let mut states = BodyStates::default();
        sim.read(&mut states);
        let here = Vec3::new(position.x, 0.9, position.z);
        Ok(PhysicsCharacter {
            sim,
            states,
            task,
            goal: Goal::Furniture {
                center: here,
                size: Vec3::splat(0.1),
                rotation: Quat::IDENTITY,
                pelvis: here,
                head: None,
            },
            object: (here, Quat::IDENTITY),
            policy,
            obs: vec![0.0; task.obs_dim()],
            action: [0.0; DOF_COUNT],
            targets: [0.0; DOF_COUNT],
            offset,
            scale,
        })
    }

    /// Stands the character up again at `position` facing `yaw` (furniture, goal and policy
    /// stay).
    pub fn respawn(&mut self, position: Vec3, yaw: f32) {
        self.sim.stand_at(position, yaw);
        self.sim.read(&mut self.states);
    }

    /// Adds static world-space geometry (furniture, walls) the body collides with.
    pub fn add_static_mesh(&mut self, positions: Vec<Vec3>, indices: Vec<[u32; 3]>) -> Result<()> {
        self.sim
            .add_static_mesh(positions, indices)
            .map(|_| ())
            .ok_or_else(|| {
                PolicyError::Config("static mesh has no triangles or bad indices".into())
            })
    }

    /// Sets the goal; `object` is the centre and rotation of the object it concerns.
    pub fn set_goal(&mut self, goal: Goal, object: (Vec3, Quat)) {
        self.goal = goal;
        self.object = object;
    }

    /// Sit or lie at a world-space anchor of an object whose box is `center`, `size`, `rotation`.
    pub fn use_anchor(
        &mut self,
        anchor: &hsi_core::anchor::Anchor,
        center: Vec3,
        size: Vec3,
        rotation: Quat,
    ) {
        self.set_goal(
            task::goal_for_anchor(anchor, center, size, rotation),
            (center, rotation),
        );
    }

    /// Advances 1/30 s: observe, act, four physics steps.
    pub fn step(&mut self) -> Result<()> {
        write_observation(
            self.task,
            &self.sim,
            &self.states,
            self.object,
            &self.goal,
            self.policy.observe_within_m(),
            &mut self.obs,
        );
        self.policy.act(&self.obs, 1, &mut self.action)?;
        pd_targets(&self.offset, &self.scale, &self.action, &mut self.targets);
        self.sim.set_pd_targets(&self.targets);
        for _ in 0..SUBSTEPS {
            self.sim.step();
        }
        self.sim.read(&mut self.states);
        if !crate::state::is_finite(&self.states) {
            return Err(PolicyError::Config(
                "the simulation produced a non-finite state".into(),
            ));
        }
        Ok(())
    }

    /// World state of the 15 bodies.
    pub fn states(&self) -> &BodyStates {
        &self.states
    }

    /// The pose for rendering: the pelvis position and each body's rotation relative to its
    /// parent (the layout of `hsi_core::motion::PhysPose`, which maps onto the canonical
    /// skeleton with `PhysMapping`).
    pub fn pose(&self) -> PhysPose {
        let mut p = PhysPose {
            root_translation: self.states.position[0],
            rotations: [Quat::IDENTITY; BODY_COUNT],
        };
        for (b, (r, &parent)) in p.rotations.iter_mut().zip(&PHYS_PARENTS).enumerate() {
            *r = match parent {
                q if q < 0 => self.states.rotation[b],
                q => (self.states.rotation[q as usize].inverse() * self.states.rotation[b])
                    .normalize(),
            };
        }
        p
    }

    /// Distance that decides success for the current goal, metres.
    pub fn goal_distance_m(&self) -> f32 {
        task::goal_distance(
            &self.goal,
            &self.states,
            self.sim.box_state().map(|b| b.position),
        )
    }

    pub fn task(&self) -> TaskKind {
        self.task
    }
}
