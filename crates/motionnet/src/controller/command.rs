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

/// The current path (start included) and the segment the character was last closest to
/// (progress only moves forward, so a path that doubles back is still followed in order).
#[derive(Debug, Clone, Default)]
pub(crate) struct Navigation {
    pub waypoints: Vec<Vec3>,
    pub segment: usize,
}

impl Navigation {
    /// Pure pursuit: the point `lookahead_m` further along the path than the point closest to
    /// `here` (all horizontal), and the path length left after the closest point.
    pub fn carrot(&mut self, here: Vec3, lookahead_m: f32) -> Option<(Vec3, f32)> {
        let w = &self.waypoints;
        let last = *w.last()?;
        if w.len() < 2 {
            return Some((last, flat(last - here).length()));
        }
        let here = flat(here);
        // Closest point over the current and the next few segments.
        let (mut best, mut best_t, mut best_d) = (self.segment, 0.0f32, f32::INFINITY);
        for i in self.segment..(self.segment + 3).min(w.len() - 1) {
            let (a, b) = (flat(w[i]), flat(w[i + 1]));
            let ab = b - a;
            let t = ((here - a).dot(ab) / ab.length_squared().max(1e-9)).clamp(0.0, 1.0);
            let d = (a + ab * t).distance(here);
            if d < best_d {
                (best, best_t, best_d) = (i, t, d);
            }
        }
        self.segment = best;
        let seg_len = |i: usize| flat(w[i + 1] - w[i]).length();
        let mut remaining = seg_len(best) * (1.0 - best_t);
        for i in best + 1..w.len() - 1 {
            remaining += seg_len(i);
        }
        // Walk `lookahead_m` along the path from the closest point.
        let mut left = lookahead_m;
        let mut at = w[best] + (w[best + 1] - w[best]) * best_t;
        let mut i = best;
        loop {
            let to_end = flat(w[i + 1] - at).length();
            if left <= to_end || i + 2 >= w.len() {
                let step = left.min(to_end);
                let dir = flat(w[i + 1] - at).normalize_or_zero();
                return Some((at + dir * step, remaining));
            }
            left -= to_end;
            at = w[i + 1];
            i += 1;
        }
    }
}

/// Path following's pure-pursuit lookahead and the path length left at which goal mode
/// switches to the target. The dataset composer writes its goals by the same rule, so the
/// network is trained on the goals the controller gives it.
pub const PATH_LOOKAHEAD_M: f32 = 1.5;
pub const APPROACH_DISTANCE_M: f32 = 2.0;

/// Settings of the goal logic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalConfig {
    /// Keyboard mode: how far ahead the goal is put, seconds of travel at the signal speed.
    pub lookahead_s: f32,
    pub walk_speed_m_s: f32,
    pub run_speed_m_s: f32,
    /// A walk to a point ends (idle) within this horizontal distance of it.
    pub waypoint_radius_m: f32,
    /// Path following aims this far ahead along the path (pure pursuit).
    pub path_lookahead_m: f32,
    /// Goal mode switches from the path to the target when this much path is left.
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
            path_lookahead_m: PATH_LOOKAHEAD_M,
            approach_distance_m: APPROACH_DISTANCE_M,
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
                let here = self.root.position;
                let (w, _) = self
                    .navigation
                    .as_mut()
                    .and_then(|n| n.carrot(here, cfg.path_lookahead_m))
                    .unwrap_or((position, 0.0));
                let w = Vec3::new(w.x, here.y, w.z);
                (w, self.heading_to(w), if run { RUN } else { WALK }, false)
            }
            Command::Interact(t) => {
                let here = self.root.position;
                let lookahead = cfg.path_lookahead_m;
                match self
                    .navigation
                    .as_mut()
                    .and_then(|n| n.carrot(here, lookahead))
                {
                    Some((w, left)) if left > cfg.approach_distance_m => {
                        let w = Vec3::new(w.x, here.y, w.z);
                        (w, self.heading_to(w), WALK, false)
                    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn nav(points: &[(f32, f32)]) -> Navigation {
        Navigation {
            waypoints: points.iter().map(|&(x, z)| Vec3::new(x, 0.0, z)).collect(),
            segment: 0,
        }
    }

    #[test]
    fn the_carrot_leads_along_the_path_and_stops_at_its_end() {
        // An L: 3 m along +Z, then 2 m along +X.
        let mut n = nav(&[(0.0, 0.0), (0.0, 3.0), (2.0, 3.0)]);
        let (c, left) = n.carrot(Vec3::new(0.2, 0.0, 1.0), 1.5).unwrap();
        assert!(c.distance(Vec3::new(0.0, 0.0, 2.5)) < 1e-5, "{c}");
        assert!((left - 4.0).abs() < 1e-5, "{left}");
        // Round the corner: 0.5 m before it, the carrot is 1 m down the second leg.
        let (c, _) = n.carrot(Vec3::new(0.0, 0.0, 2.5), 1.5).unwrap();
        assert!(c.distance(Vec3::new(1.0, 0.0, 3.0)) < 1e-5, "{c}");
        // Near the end it stays on the end point.
        let (c, left) = n.carrot(Vec3::new(1.8, 0.0, 3.1), 1.5).unwrap();
        assert!(
            c.distance(Vec3::new(2.0, 0.0, 3.0)) < 1e-5 && left < 0.25,
            "{c} {left}"
        );
        // Progress does not go back to the first leg.
        let _ = n.carrot(Vec3::new(0.0, 0.0, 0.5), 1.5).unwrap();
        assert_eq!(n.segment, 1);
    }
}
