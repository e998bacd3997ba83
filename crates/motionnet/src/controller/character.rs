//! One character's state between steps, and SAMP's `Feed` (state -> X) and `Read`
//! (prediction -> state) on it. The model is shared; this is all a character owns.

use super::command::{Command, Navigation};
use super::series::{PIVOT, SAMPLES, Series};
use crate::features::frame::RootFrame;
use crate::features::layout::{ACTION_COUNT, KEY_STEP_FRAMES, KEYS, PIVOT_KEY, STATE_DIM};
use crate::features::state::{GoalKey, JointFeatures, StateFeatures, TrajectoryKey};
use hsi_core::glam::{Mat3, Quat, Vec2, Vec3};
use hsi_core::skeleton::JOINT_COUNT;
use rand_chacha::ChaCha8Rng;

/// Settings of the `Read` blending (SAMP's values by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlendConfig {
    /// Joint positions: lerp(previous + velocity / fps, predicted, this).
    pub joint_blend: f32,
    /// Inverse trajectory weight ((k - 6) / 7)^(exponent * d^2) (SAMP 100, NSM 1).
    pub inverse_trajectory_exponent: f32,
    pub fps: f32,
    /// Height of the floor the root is projected on.
    pub floor_y: f32,
}

impl Default for BlendConfig {
    fn default() -> BlendConfig {
        BlendConfig {
            joint_blend: 0.5,
            inverse_trajectory_exponent: 100.0,
            fps: crate::CONTROL_HZ as f32,
            floor_y: 0.0,
        }
    }
}

/// A character driven by a [`super::SampController`].
#[derive(Debug, Clone)]
pub struct Character {
    /// World joint positions, rotations (identity = rest pose) and velocities (m/s).
    pub positions: [Vec3; JOINT_COUNT],
    pub rotations: [Quat; JOINT_COUNT],
    pub velocities: [Vec3; JOINT_COUNT],
    pub root: RootFrame,
    pub series: Series,
    /// pelvis, right wrist, left wrist, right ankle, left ankle, in 0..=1.
    pub contacts: [f32; 5],
    pub command: Command,
    pub(crate) navigation: Option<Navigation>,
    pub(crate) rng: ChaCha8Rng,
    /// Frames stepped since spawn.
    pub frame: u64,
}

/// A rotation taking +Z to `forward` and +Y to `up` (orthonormalised; Unity's LookRotation).
pub fn look_rotation(forward: Vec3, up: Vec3) -> Quat {
    let z = forward.normalize_or(Vec3::Z);
    let x = up.cross(z);
    let x = if x.length_squared() < 1e-10 {
        z.any_orthonormal_vector()
    } else {
        x.normalize()
    };
    let y = z.cross(x);
    Quat::from_mat3(&Mat3::from_cols(x, y, z)).normalize()
}

fn flat(v: Vec2) -> Vec3 {
    Vec3::new(v.x, 0.0, v.y)
}

fn xz(v: Vec3) -> Vec2 {
    Vec2::new(v.x, v.z)
}

fn clamp01<const N: usize>(a: [f32; N]) -> [f32; N] {
    a.map(|x| {
        if x.is_finite() {
            x.clamp(0.0, 1.0)
        } else {
            0.0
        }
    })
}

impl Character {
    /// A character in the pose of `state` (a 647-D X, e.g. the model folder's start state)
    /// placed at `root`, standing still.
    pub fn from_state(state: &StateFeatures, root: RootFrame, rng: ChaCha8Rng) -> Character {
        let positions = state.joints.map(|j| root.point_to_world(j.position));
        let rotations = state
            .joints
            .map(|j| look_rotation(root.vector_to_world(j.forward), root.vector_to_world(j.up)));
        let style = state.trajectory[PIVOT_KEY].style;
        let root = RootFrame::new(root.position, root.forward);
        Character {
            positions,
            rotations,
            velocities: [Vec3::ZERO; JOINT_COUNT],
            root,
            series: Series::still(root.position, root.forward, style),
            contacts: state.contacts,
            command: Command::Idle,
            navigation: None,
            rng,
            frame: 0,
        }
    }

    /// The command's kind: idle, move, go_to or interact.
    pub fn command_name(&self) -> &'static str {
        match self.command {
            Command::Idle => "idle",
            Command::Move { .. } => "move",
            Command::GoTo { .. } => "go_to",
            Command::Interact(_) => "interact",
        }
    }

    /// The waypoints of the current navmesh path (empty without one).
    pub fn waypoints(&self) -> &[Vec3] {
        self.navigation.as_ref().map_or(&[], |n| &n.waypoints)
    }

    /// The pelvis (world).
    pub fn pelvis(&self) -> Vec3 {
        self.positions[0]
    }

    /// Style weights (idle, walk, run, sit, liedown) at the pivot.
    pub fn style(&self) -> [f32; ACTION_COUNT] {
        self.series.samples[PIVOT].style
    }

    /// SAMP's `Feed`: the 647-D X of the current state.
    pub fn feed(&self, out: &mut [f32; STATE_DIM]) {
        let root = self.root;
        let end_sample = &self.series.samples[SAMPLES - 1];
        let end = RootFrame::new(end_sample.root_position, end_sample.root_forward);
        let pivot = &self.series.samples[PIVOT];
        let goal_frame = RootFrame::new(pivot.goal_position, pivot.goal_forward);
        let mut s = StateFeatures::default();
        for j in 0..JOINT_COUNT {
            let q = self.rotations[j];
            s.joints[j] = JointFeatures {
                position: root.point_to_local(self.positions[j]),
                forward: root.vector_to_local(q * Vec3::Z),
                up: root.vector_to_local(q * Vec3::Y),
                velocity: root.vector_to_local(self.velocities[j]),
            };
            s.inverse_pose[j] = end.point_to_local(self.positions[j]);
        }
        for k in 0..KEYS {
            let x = self.series.key(k);
            s.trajectory[k] = TrajectoryKey {
                position: xz(root.point_to_local(x.root_position)),
                direction: xz(root.vector_to_local(x.root_forward)),
                style: x.style,
            };
            s.inverse_trajectory[k] = (
                xz(goal_frame.point_to_local(x.root_position)),
                xz(goal_frame.vector_to_local(x.root_forward)),
            );
            s.goal[k] = GoalKey {
                position: root.point_to_local(x.goal_position),
                forward: root.vector_to_local(x.goal_forward),
                action: x.action,
            };
        }
        s.contacts = self.contacts;
        s.encode(out);
    }

    /// SAMP's `Read`: applies a prediction `y` (raw, frame i+1 in frame i's frames).
    /// Non-finite predictions are rejected (the state is left as it was) and reported false.
    pub fn read(&mut self, y: &[f32], blend: &BlendConfig) -> bool {
        if y.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let Ok(p) = StateFeatures::decode(y) else {
            return false;
        };
        let old = self.root;
        let pivot = self.series.samples[PIVOT];
        let old_goal = RootFrame::new(pivot.goal_position, pivot.goal_forward);
        let dt = 1.0 / blend.fps;
        for j in 0..JOINT_COUNT {
            let f = &p.joints[j];
            let velocity = old.vector_to_world(f.velocity);
            let predicted = old.point_to_world(f.position);
            let carried = self.positions[j] + velocity * dt;
            self.positions[j] = carried.lerp(predicted, blend.joint_blend);
            self.rotations[j] =
                look_rotation(old.vector_to_world(f.forward), old.vector_to_world(f.up));
            self.velocities[j] = velocity;
        }
        self.root = RootFrame::from_joints(&self.positions, blend.floor_y);
        self.series.shift_past();
        let style_now = clamp01(p.trajectory[PIVOT_KEY].style);
        {
            let s = &mut self.series.samples[PIVOT];
            s.root_position = self.root.position;
            s.root_forward = self.root.forward;
            s.style = style_now;
        }
        for k in PIVOT_KEY + 1..KEYS {
            let t = &p.trajectory[k];
            let mut pos = old.point_to_world(flat(t.position));
            let mut dir = old.vector_to_world(flat(t.direction));
            let (ip, id) = p.inverse_trajectory[k];
            let gpos = old_goal.point_to_world(flat(ip));
            let gdir = old_goal.vector_to_world(flat(id));
            let sample = &self.series.samples[k * KEY_STEP_FRAMES];
            let d = xz(pos).distance(xz(sample.goal_position));
            let w = ((k - PIVOT_KEY) as f32 / (KEYS - PIVOT_KEY) as f32)
                .powf(blend.inverse_trajectory_exponent * d * d);
            pos = pos.lerp(gpos, w);
            dir = dir.lerp(gdir, w);
            let s = &mut self.series.samples[k * KEY_STEP_FRAMES];
            s.root_position = Vec3::new(pos.x, blend.floor_y, pos.z);
            s.root_forward = Vec3::new(dir.x, 0.0, dir.z).normalize_or(s.root_forward);
            s.style = clamp01(t.style);
        }
        self.series.interpolate_future();
        self.contacts = clamp01(p.contacts);
        self.frame += 1;
        true
    }
}
