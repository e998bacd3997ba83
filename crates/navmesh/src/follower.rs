//! A small path follower: the next waypoint to steer at, arrival, and re-planning when the
//! goal moves. Steering and locomotion belong to the caller (MotionNet, a physics policy).

use crate::navmesh::NavMesh;
use crate::query::{NavQuery, Path, PathError};
use glam::Vec3;

/// What the character should do this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowStep {
    /// Steer towards `target`; `replanned` when a new path was computed this tick.
    Moving { target: Vec3, replanned: bool },
    /// Within `arrival_radius_m` of the goal.
    Arrived,
}

/// Follows a path over a [`NavMesh`], re-planning when the goal moves.
#[derive(Debug, Clone)]
pub struct PathFollower {
    /// Goal reached when this close (x-z).
    pub arrival_radius_m: f32,
    /// A waypoint counts as passed when this close (x-z).
    pub waypoint_radius_m: f32,
    /// Re-plan when the goal has moved farther than this since the last plan.
    pub replan_distance_m: f32,
    path: Path,
    next: usize,
    planned_goal: Option<Vec3>,
}

impl Default for PathFollower {
    fn default() -> Self {
        PathFollower {
            arrival_radius_m: 0.1,
            // Small: a larger radius turns early and cuts the corner the path goes around.
            waypoint_radius_m: 0.05,
            replan_distance_m: 0.25,
            path: Path::default(),
            next: 0,
            planned_goal: None,
        }
    }
}

fn dist_xz(a: Vec3, b: Vec3) -> f32 {
    ((a.x - b.x).powi(2) + (a.z - b.z).powi(2)).sqrt()
}

impl PathFollower {
    /// The path being followed.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Forgets the path; the next update plans again.
    pub fn reset(&mut self) {
        self.planned_goal = None;
        self.path.waypoints.clear();
        self.next = 0;
    }

    /// One tick: re-plans if needed, skips passed waypoints, returns the target.
    pub fn update(
        &mut self,
        query: &mut NavQuery,
        mesh: &NavMesh,
        position: Vec3,
        goal: Vec3,
    ) -> Result<FollowStep, PathError> {
        let mut replanned = false;
        let stale = self
            .planned_goal
            .is_none_or(|g| g.distance(goal) > self.replan_distance_m);
        if stale {
            query.find_path(mesh, position, goal, &mut self.path)?;
            self.planned_goal = Some(goal);
            self.next = 1.min(self.path.waypoints.len().saturating_sub(1));
            replanned = true;
        }
        let last = self.path.waypoints.len().saturating_sub(1);
        let end = self.path.waypoints[last];
        if dist_xz(position, end) <= self.arrival_radius_m {
            return Ok(FollowStep::Arrived);
        }
        while self.next < last
            && dist_xz(position, self.path.waypoints[self.next]) <= self.waypoint_radius_m
        {
            self.next += 1;
        }
        Ok(FollowStep::Moving {
            target: self.path.waypoints[self.next],
            replanned,
        })
    }
}
