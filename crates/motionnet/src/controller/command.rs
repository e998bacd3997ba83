//! What a character is asked to do, and how that becomes its goal series each frame (SAMP's
//! controller: user input edits the goals, the network predicts the trajectory). Goal mode
//! follows navmesh waypoints as walking goals, then approaches the GoalNet target with the
//! interaction cuboid sensed, as the training data does.

use super::character::Character;
use super::series::{PIVOT, SAMPLES};
use crate::features::layout::ACTION_COUNT;
use crate::features::voxel::InteractionCuboid;
use hsi_core::glam::Vec3;
use std::sync::Arc;

pub const IDLE: usize = 0;
pub const WALK: usize = 1;
pub const RUN: usize = 2;
pub const SIT: usize = 3;
pub const LIE: usize = 4;

/// What to do on the target object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Interaction {
    Sit,
    Lie,
}

impl Interaction {
    pub fn action(self) -> usize {
        match self {
            Interaction::Sit => SIT,
            Interaction::Lie => LIE,
        }
    }
}

/// A target object (its cuboid) and the pelvis goal on it (from GoalNet, or given).
#[derive(Debug, Clone)]
pub struct InteractionTarget {
    pub cuboid: Arc<InteractionCuboid>,
    pub interaction: Interaction,
    pub goal_position: Vec3,
    /// Horizontal unit facing when seated or lying.
    pub goal_forward: Vec3,
}

/// The character's current instruction.
#[derive(Debug, Clone)]
pub enum Command {
    /// Stand where it is.
    Idle,
    /// Keyboard mode: move along a world-space horizontal direction (zero length: idle).
    Move { direction: Vec3, run: bool },
    /// Walk (or run) along a navmesh path to a point and stop there.
    GoTo { position: Vec3, run: bool },
    /// Goal mode: walk to the target and sit or lie on it.
    Interact(InteractionTarget),
}

/// Waypoints of the current path (start excluded) and the one being walked to.
#[derive(Debug, Clone, Default)]
pub(crate) struct Navigation {
    pub waypoints: Vec<Vec3>,
    pub next: usize,
}

/// Settings of the goal logic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalConfig {
    /// Keyboard mode: how far ahead the goal is put, seconds of travel at the signal speed.
    pub lookahead_s: f32,
    pub walk_speed_m_s: f32,
    pub run_speed_m_s: f32,
    /// A waypoint counts as passed within this horizontal distance.
    pub waypoint_radius_m: f32,
    /// Goal mode switches from waypoints to the target within this distance of it, or on
    /// the path's last leg.
    pub approach_distance_m: f32,
    /// Per-frame rate at which future action values move toward the signal (near the pivot;
    /// it doubles towards +1 s).
    pub action_rate: f32,
}

impl Default for GoalConfig {
    fn default() -> GoalConfig {
        GoalConfig {
            lookahead_s: 2.0,
            walk_speed_m_s: 1.2,
            run_speed_m_s: 3.0,
            waypoint_radius_m: 0.5,
            approach_distance_m: 2.0,
            action_rate: 0.15,
        }
    }
}

fn flat(v: Vec3) -> Vec3 {
    Vec3::new(v.x, 0.0, v.z)
}

fn one_hot(a: usize) -> [f32; ACTION_COUNT] {
    let mut s = [0.0; ACTION_COUNT];
    s[a] = 1.0;
    s
}

impl Character {
    fn advance_waypoints(&mut self, radius: f32) -> Option<(Vec3, bool)> {
        let here = flat(self.root.position);
        let nav = self.navigation.as_mut()?;
        while nav.next + 1 < nav.waypoints.len()
            && flat(nav.waypoints[nav.next]).distance(here) < radius
        {
            nav.next += 1;
        }
        let last = nav.next + 1 >= nav.waypoints.len();
        nav.waypoints.get(nav.next).map(|&w| (w, last))
    }

    fn heading_to(&self, p: Vec3) -> Vec3 {
        flat(p - self.root.position).normalize_or(self.root.forward)
    }

    /// This frame's goal: position, forward, action and whether the target is sensed.
    fn goal(&mut self, cfg: &GoalConfig) -> (Vec3, Vec3, usize, bool) {
        let here = (self.root.position, self.root.forward, IDLE, false);
        match self.command.clone() {
            Command::Idle => here,
            Command::Move { direction, run } => {
                let d = flat(direction);
                if d.length() < 0.1 {
                    return here;
                }
                let d = d.normalize();
                let speed = if run {
                    cfg.run_speed_m_s
                } else {
                    cfg.walk_speed_m_s
                };
                let p = self.root.position + d * speed * cfg.lookahead_s;
                (p, d, if run { RUN } else { WALK }, false)
            }
            Command::GoTo { position, run } => {
                if flat(position - self.root.position).length() < cfg.waypoint_radius_m {
                    return (position, self.root.forward, IDLE, false);
                }
                let (w, _) = self
                    .advance_waypoints(cfg.waypoint_radius_m)
                    .unwrap_or((position, true));
                (w, self.heading_to(w), if run { RUN } else { WALK }, false)
            }
            Command::Interact(t) => {
                let wp = self.advance_waypoints(cfg.waypoint_radius_m);
                let near =
                    flat(t.goal_position - self.root.position).length() < cfg.approach_distance_m;
                match wp {
                    Some((w, false)) if !near => (w, self.heading_to(w), WALK, false),
                    _ => (
                        t.goal_position,
                        t.goal_forward,
                        t.interaction.action(),
                        true,
                    ),
                }
            }
        }
    }

    /// Writes this frame's goal into the future half of the series; returns the target
    /// cuboid to sense, if any.
    pub(crate) fn control(&mut self, cfg: &GoalConfig) -> Option<Arc<InteractionCuboid>> {
        let (position, forward, action, sensed) = self.goal(cfg);
        let signal = one_hot(action);
        for s in PIVOT..SAMPLES {
            let rate = cfg.action_rate * (1.0 + (s - PIVOT) as f32 / (SAMPLES - 1 - PIVOT) as f32);
            let x = &mut self.series.samples[s];
            x.goal_position = position;
            x.goal_forward = forward;
            for (a, t) in x.action.iter_mut().zip(signal) {
                *a += (t - *a) * rate.min(1.0);
            }
        }
        match (&self.command, sensed) {
            (Command::Interact(t), true) => Some(t.cuboid.clone()),
            _ => None,
        }
    }
}
