//! The sequence composer: cuts and blends the source clips into long sequences of a character
//! living in a room — idling, walking and running along navmesh paths with turns, stops and
//! speed changes, approaching an object, sitting (the enter clip adapted to the seat with a
//! pelvis correction ramp and leg IK that keeps the feet where the clip planted them), seated
//! idle in several styles, lying down (a synthesised transition from sitting to the lying
//! pose raised to the surface, head towards the pillow end), getting up and walking away.
//!
//! Locomotion is a blend space: idle, walk and run loops sampled at one shared gait phase,
//! weighted by speed; the phase advances by distance over stride, so time-warping a loop to a
//! new speed keeps its feet planted.

use super::ik::{LEFT_ARM, LEFT_LEG, RIGHT_ARM, RIGHT_LEG, solve_two_bone};
use super::library::{ClipLibrary, SourceClip};
use crate::controller::command::{APPROACH_DISTANCE_M, PATH_LOOKAHEAD_M};
use crate::features::world_joints;
use hsi_core::glam::{Quat, Vec3};
use hsi_core::motion::Pose;
use hsi_core::skeleton::JOINT_COUNT;
use rand::Rng;
use serde::Serialize;

pub const FPS: f32 = 30.0;
const DT: f32 = 1.0 / FPS;
/// Pelvis joint above the seat surface when seated: Anny's buttocks reach 0.107 m below the
/// pelvis joint in the seated clips, less 7 mm of cushion.
pub const PELVIS_OVER_SEAT_M: f32 = 0.10;
/// Steering limits of the walker.
const TURN_RATE_RAD_S: f32 = 3.0;
const ACCEL_M_S2: f32 = 1.5;
const RUN_ACCEL_M_S2: f32 = 3.0;
/// In-place turns (before sitting) rotate at this rate.
const TURN_IN_PLACE_RAD_S: f32 = 2.2;
/// Seated-to-lying transition time.
const LIE_TRANSITION_S: f32 = 1.6;
/// An ankle joint this close to the object has its foot inside it.
const FOOT_CLEARANCE_M: f32 = 0.08;
/// An arm's bone line this close to the object has the arm inside it.
const ARM_CLEARANCE_M: f32 = 0.045;
/// The thigh's bone line this close to the object has the thigh sunk into the cushion.
const THIGH_CLEARANCE_M: f32 = 0.05;
/// The shin's bone line this close to the object has the calf inside it.
const CALF_CLEARANCE_M: f32 = 0.07;
/// Peak height of the arc the pelvis follows between sitting and lying.
const LIE_ARC_M: f32 = 0.08;

/// Action indices (see [`crate::features::layout::ACTIONS`]).
pub const IDLE: usize = 0;
pub const WALK: usize = 1;
pub const RUN: usize = 2;
pub const SIT: usize = 3;
pub const LIE: usize = 4;

/// What a frame is part of (for quality metrics and the contact sheet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Idle,
    Locomotion,
    Turn,
    SitEnter,
    Seated,
    SitExit,
    LieDown,
    Lying,
    GetUp,
}

impl Phase {
    /// The phase's name as `metadata.json` writes it.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Idle => "idle",
            Phase::Locomotion => "locomotion",
            Phase::Turn => "turn",
            Phase::SitEnter => "sit_enter",
            Phase::Seated => "seated",
            Phase::SitExit => "sit_exit",
            Phase::LieDown => "lie_down",
            Phase::Lying => "lying",
            Phase::GetUp => "get_up",
        }
    }
}

/// Where the character is heading and what it will do there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    pub position: Vec3,
    pub forward: Vec3,
    pub action: usize,
}

/// A composed sequence, one entry per 30 fps frame.
#[derive(Debug, Clone, Default)]
pub struct Track {
    pub poses: Vec<Pose>,
    /// The action the body performs (hard label; smoothed when features are built).
    pub style: Vec<usize>,
    pub goal: Vec<Goal>,
    pub phase: Vec<Phase>,
    /// The interaction cuboid of the target object is sensed on this frame.
    pub target_active: Vec<bool>,
}

impl Track {
    pub fn len(&self) -> usize {
        self.poses.len()
    }
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }
}

/// The skeleton the clips are on, and the height that puts their floor at y = 0.
#[derive(Debug, Clone, Copy)]
pub struct BodyRig {
    pub rest: [Vec3; JOINT_COUNT],
    pub lift_m: f32,
}

/// A seat to sit on: the pelvis target (seat surface point + [`PELVIS_OVER_SEAT_M`]) and the
/// direction the seated body faces.
#[derive(Debug, Clone, Copy)]
pub struct SeatTarget {
    pub pelvis: Vec3,
    pub facing: Vec3,
}

/// A surface to lie on: pelvis and head points on it.
#[derive(Debug, Clone, Copy)]
pub struct LieTarget {
    pub pelvis: Vec3,
    pub head: Vec3,
}

fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

fn yaw_of(v: Vec3) -> f32 {
    v.x.atan2(v.z)
}

fn wrap(a: f32) -> f32 {
    (a + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI
}

fn forward(heading: f32) -> Vec3 {
    Vec3::new(heading.sin(), 0.0, heading.cos())
}

/// Clip time `t` wrapped for loops and ping-ponged for one-shots used as idles.
fn cyclic_time(c: &SourceClip, t: f32) -> f32 {
    let d = c.clip.duration_s().max(1e-3);
    if c.clip.looping {
        t.rem_euclid(d)
    } else {
        let u = t.rem_euclid(2.0 * d);
        if u > d { 2.0 * d - u } else { u }
    }
}

/// A polyline with arc-length parameterisation (x-z).
struct Polyline {
    points: Vec<Vec3>,
    cumulative: Vec<f32>,
}

impl Polyline {
    fn new(points: Vec<Vec3>) -> Polyline {
        let mut cumulative = vec![0.0];
        for w in points.windows(2) {
            let d = Vec3::new(w[1].x - w[0].x, 0.0, w[1].z - w[0].z).length();
            cumulative.push(cumulative.last().copied().unwrap_or(0.0) + d);
        }
        Polyline { points, cumulative }
    }
    fn length(&self) -> f32 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }
    /// Arc length of the point of the polyline nearest `p`.
    fn project(&self, p: Vec3) -> f32 {
        let mut best = (f32::INFINITY, 0.0);
        for (i, w) in self.points.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let ab = Vec3::new(b.x - a.x, 0.0, b.z - a.z);
            let ap = Vec3::new(p.x - a.x, 0.0, p.z - a.z);
            let len2 = ab.length_squared();
            let t = if len2 > 1e-9 {
                (ap.dot(ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (ap - ab * t).length();
            if d < best.0 {
                best = (d, self.cumulative[i] + t * len2.sqrt());
            }
        }
        best.1
    }
    fn at(&self, s: f32) -> Vec3 {
        let s = s.clamp(0.0, self.length());
        for (i, w) in self.points.windows(2).enumerate() {
            let (s0, s1) = (self.cumulative[i], self.cumulative[i + 1]);
            if s <= s1 || i + 2 == self.points.len() {
                let t = if s1 - s0 > 1e-9 {
                    (s - s0) / (s1 - s0)
                } else {
                    1.0
                };
                return w[0].lerp(w[1], t.clamp(0.0, 1.0));
            }
        }
        self.points.last().copied().unwrap_or(Vec3::ZERO)
    }
}

/// Builds one [`Track`] frame by frame.
pub struct Composer<'a, R: Rng> {
    lib: &'a ClipLibrary,
    rig: BodyRig,
    rng: R,
    /// Floor position (y = 0) and heading of the character.
    pub position: Vec3,
    pub heading: f32,
    speed: f32,
    /// Shared gait phase in cycles.
    cycle: f32,
    idle_clock: f32,
    idle_style: usize,
    walk_style: usize,
    /// The idle with the narrowest stance, used next to furniture.
    narrow_idle: usize,
    goal: Goal,
    target_active: bool,
    track: Track,
    /// A crossfade in progress: the pose faded from, frames done, frames in all.
    fade: Option<(Pose, usize, usize)>,
    /// Where the last lie put the pelvis target (the anchor, slid clear of a headboard).
    pub lying_at: Option<Vec3>,
}

/// Frames of the crossfade between segments that do not join by construction.
const FADE_FRAMES: usize = 10;

/// Whether `b` follows `a` continuously by construction (no crossfade needed).
fn joins(a: Phase, b: Phase) -> bool {
    use Phase::*;
    a == b
        || matches!(
            (a, b),
            (SitEnter, Seated)
                | (SitEnter, LieDown)
                | (Seated, SitExit)
                | (Seated, LieDown)
                | (LieDown, Lying)
                | (Lying, GetUp)
                | (GetUp, SitExit)
        )
}

/// Largest front-back distance between the ankles over a clip (stance width along +Z).
fn stance_spread(rest: &[Vec3; JOINT_COUNT], c: &SourceClip) -> f32 {
    c.clip
        .poses
        .iter()
        .map(|p| {
            let (pos, _) = world_joints(rest, p);
            (pos[3].z - pos[7].z).abs()
        })
        .fold(0.0, f32::max)
}

impl<'a, R: Rng> Composer<'a, R> {
    pub fn new(lib: &'a ClipLibrary, rig: BodyRig, mut rng: R, start: Vec3, heading: f32) -> Self {
        let idle_style = rng.random_range(0..lib.idle.len());
        let walk_style = rng.random_range(0..lib.walk.len());
        let cycle = rng.random_range(0.0..1.0);
        let idle_clock = rng.random_range(0.0..5.0);
        let narrow_idle = (0..lib.idle.len())
            .min_by(|&a, &b| {
                stance_spread(&rig.rest, &lib.idle[a])
                    .total_cmp(&stance_spread(&rig.rest, &lib.idle[b]))
            })
            .unwrap_or(0);
        Composer {
            lib,
            rig,
            rng,
            position: Vec3::new(start.x, 0.0, start.z),
            heading,
            speed: 0.0,
            cycle,
            idle_clock,
            idle_style,
            walk_style,
            narrow_idle,
            fade: None,
            lying_at: None,
            goal: Goal {
                position: Vec3::new(start.x, 0.0, start.z),
                forward: forward(heading),
                action: IDLE,
            },
            target_active: false,
            track: Track::default(),
        }
    }

    pub fn finish(self) -> Track {
        self.track
    }

    pub fn set_goal(&mut self, goal: Goal, target_active: bool) {
        self.goal = goal;
        self.target_active = target_active;
    }

    fn emit(&mut self, pose: Pose, style: usize, phase: Phase) {
        if let (Some(&last), Some(&prev)) = (self.track.poses.last(), self.track.phase.last())
            && !joins(prev, phase)
        {
            self.fade = Some((last, 0, FADE_FRAMES));
        }
        let pose = match self.fade {
            Some((from, done, total)) if done < total => {
                self.fade = Some((from, done + 1, total));
                from.lerp(&pose, smoothstep((done + 1) as f32 / (total + 1) as f32))
            }
            _ => {
                self.fade = None;
                pose
            }
        };
        self.track.poses.push(pose);
        self.track.style.push(style);
        self.track.goal.push(self.goal);
        self.track.phase.push(phase);
        self.track.target_active.push(self.target_active);
    }

    /// Clip `c` at time `t` turned to `heading` about the pelvis. `reference`: the root
    /// translation whose pelvis lands over `origin` (x-z); loops in place have their cycle
    /// travel removed.
    fn placed(
        &self,
        c: &SourceClip,
        t: f32,
        origin: Vec3,
        heading: f32,
        in_place: bool,
        reference: Vec3,
    ) -> Pose {
        let mut p = c.clip.sample(t);
        let mut local = p.root_translation - Vec3::new(reference.x, 0.0, reference.z);
        local.y += self.rig.rest[0].y;
        if in_place {
            let d = c.clip.duration_s().max(1e-3);
            local -= c.travel * (t.rem_euclid(d) / d);
        }
        let q = Quat::from_rotation_y(heading);
        let pelvis = origin + q * local + Vec3::Y * self.rig.lift_m;
        p.root_translation = pelvis - self.rig.rest[0];
        p.rotations[0] = q * p.rotations[0];
        p
    }

    fn loop_pose(&self, c: &SourceClip, t: f32) -> Pose {
        let t = cyclic_time(c, t);
        let first = c.clip.poses[0].root_translation;
        self.placed(c, t, self.position, self.heading, c.clip.looping, first)
    }

    /// The blend-space pose at the current speed.
    fn locomotion_pose(&self) -> (Pose, usize) {
        let v = self.speed;
        let walk = &self.lib.walk[self.walk_style];
        let run = &self.lib.run;
        let idle = &self.lib.idle[self.idle_style];
        let w_move = smoothstep(v / 0.7);
        let w_run = smoothstep((v - 1.8) / 0.8);
        let pw = self.loop_pose(walk, self.cycle * walk.clip.duration_s());
        let pr = self.loop_pose(run, self.cycle * run.clip.duration_s());
        let pi = self.loop_pose(idle, self.idle_clock);
        let moving = pw.lerp(&pr, w_run);
        let style = if v < 0.25 {
            IDLE
        } else if w_run >= 0.5 {
            RUN
        } else {
            WALK
        };
        (pi.lerp(&moving, w_move), style)
    }

    fn advance_gait(&mut self, v: f32) {
        let w_run = smoothstep((v - 1.8) / 0.8);
        let stride = self.lib.walk[self.walk_style].travel.length() * (1.0 - w_run)
            + self.lib.run.travel.length() * w_run;
        self.cycle += DT * v / stride.max(0.1);
        self.idle_clock += DT;
    }

    /// Stands (idle style chosen at random, or the narrowest stance when `narrow`) for
    /// `seconds`.
    pub fn idle_styled(&mut self, seconds: f32, narrow: bool) {
        self.idle_style = if narrow {
            self.narrow_idle
        } else {
            self.rng.random_range(0..self.lib.idle.len())
        };
        let frames = (seconds * FPS).round() as usize;
        for _ in 0..frames {
            self.speed = (self.speed - ACCEL_M_S2 * DT).max(0.0);
            self.position += forward(self.heading) * self.speed * DT;
            self.advance_gait(self.speed);
            let (pose, style) = self.locomotion_pose();
            self.emit(pose, style, Phase::Idle);
        }
    }

    /// Stops where the character is and idles there for `seconds` (the goal becomes here).
    pub fn rest_here(&mut self, seconds: f32) {
        self.goal = Goal {
            position: self.position,
            forward: forward(self.heading),
            action: IDLE,
        };
        self.target_active = false;
        self.idle(seconds);
    }

    /// [`Composer::idle_styled`] with a random style.
    pub fn idle(&mut self, seconds: f32) {
        self.idle_styled(seconds, false);
    }

    /// Walks (or runs) along `waypoints` at `cruise_m_s`, easing in and out; stops at the end
    /// when `stop`. Gives up after `max_s`.
    pub fn follow(&mut self, waypoints: &[Vec3], cruise_m_s: f32, stop: bool, max_s: f32) {
        if waypoints.len() < 2 {
            return;
        }
        self.walk_style = self.rng.random_range(0..self.lib.walk.len());
        let line = Polyline::new(waypoints.to_vec());
        let total = line.length();
        let max_frames = (max_s * FPS) as usize;
        for _ in 0..max_frames {
            let s = line.project(self.position);
            let left = total - s;
            if left < 0.04 && (!stop || self.speed < 0.15) {
                break;
            }
            // Runners accelerate and brake harder than walkers.
            let accel = if cruise_m_s > 2.0 {
                RUN_ACCEL_M_S2
            } else {
                ACCEL_M_S2
            };
            let brake = if stop {
                (2.0 * accel * 0.8 * left).sqrt()
            } else {
                f32::INFINITY
            };
            let want = cruise_m_s.min(brake);
            self.speed += (want - self.speed).clamp(-accel * DT, accel * DT);
            self.speed = self.speed.max(0.0);
            let look = line.at(s + 0.35 + 0.35 * self.speed);
            let to = look - self.position;
            if Vec3::new(to.x, 0.0, to.z).length() > 1e-3 {
                let d = wrap(yaw_of(to) - self.heading);
                self.heading += d.clamp(-TURN_RATE_RAD_S * DT, TURN_RATE_RAD_S * DT);
                // Sharp turns slow the walker down.
                if d.abs() > 1.2 {
                    self.speed = self.speed.min(0.6);
                }
            }
            self.position += forward(self.heading) * self.speed * DT;
            self.advance_gait(self.speed);
            let (pose, style) = self.locomotion_pose();
            // The goal on this frame, by the controller's rule: a point PATH_LOOKAHEAD_M
            // ahead on the path (walking to it, nothing sensed) until APPROACH_DISTANCE_M of
            // path is left, then the final goal (with the target sensed when it has one).
            let (goal, active) = (self.goal, self.target_active);
            let left = total - line.project(self.position);
            if left > APPROACH_DISTANCE_M || !active {
                let s = line.project(self.position);
                let carrot = line.at((s + PATH_LOOKAHEAD_M).min(total));
                let to = Vec3::new(carrot.x - self.position.x, 0.0, carrot.z - self.position.z);
                if left > APPROACH_DISTANCE_M || to.length() > 0.05 {
                    self.goal = Goal {
                        position: Vec3::new(carrot.x, 0.0, carrot.z),
                        forward: to.normalize_or(forward(self.heading)),
                        action: if active { WALK } else { goal.action },
                    };
                    self.target_active = false;
                }
            }
            self.emit(pose, style, Phase::Locomotion);
            (self.goal, self.target_active) = (goal, active);
        }
    }

    /// Turns in place to `heading` (the idle pose rotates with the body).
    pub fn turn_to(&mut self, heading: f32) {
        self.idle_style = self.narrow_idle;
        loop {
            let d = wrap(heading - self.heading);
            if d.abs() < 1e-3 {
                break;
            }
            self.heading += d.clamp(-TURN_IN_PLACE_RAD_S * DT, TURN_IN_PLACE_RAD_S * DT);
            self.speed = 0.0;
            self.advance_gait(0.0);
            let (pose, _) = self.locomotion_pose();
            self.emit(pose, IDLE, Phase::Turn);
        }
    }

    /// Where the character must stand, facing `seat.facing`, so that the enter clip ends with
    /// the pelvis over the seat target.
    pub fn sit_origin(&self, seat: &SeatTarget) -> Vec3 {
        let c = &self.lib.sit_enter;
        let d = c.clip.poses[c.clip.poses.len() - 1].root_translation
            - c.clip.poses[0].root_translation;
        let q = Quat::from_rotation_y(yaw_of(seat.facing));
        let o = seat.pelvis - q * Vec3::new(d.x, 0.0, d.z);
        Vec3::new(o.x, 0.0, o.z)
    }

    /// [`Composer::sit_origin`] pushed out along the seat's facing until a standing body there
    /// clears the object: `distance` is the object's signed distance; probes sit on the
    /// calves' and toes' lines at shin, knee and thigh height.
    pub fn clear_sit_origin(&self, seat: &SeatTarget, distance: &dyn Fn(Vec3) -> f32) -> Vec3 {
        let base = self.sit_origin(seat);
        let f = Vec3::new(seat.facing.x, 0.0, seat.facing.z).normalize_or(Vec3::Z);
        let side = Vec3::new(f.z, 0.0, -f.x);
        for step in 0..=25 {
            let o = base + f * (0.02 * step as f32);
            // While the body turns there, its feet sweep a ring of 0.25 m (the stance is wide
            // sideways) and its legs one of 0.2 m.
            let clear = [(0.08f32, 0.25f32), (0.2, 0.25), (0.45, 0.2)]
                .iter()
                .all(|&(h, r)| {
                    (0..8).all(|k| {
                        let a = k as f32 * std::f32::consts::FRAC_PI_4;
                        let d = f * (r * a.cos()) + side * (r * a.sin());
                        distance(o + Vec3::Y * h + d) > 0.04
                    }) && distance(o + Vec3::Y * h) > 0.04
                });
            if clear {
                return o;
            }
        }
        base + f * 0.5
    }

    /// A sit-family pose: the clip placed at `origin` and shifted by `delta`. The feet move
    /// with the horizontal part of the shift; both legs are re-solved so the ankles keep the
    /// clip's height (the seat-height adaptation) and are projected out of the object (along
    /// the seat's facing) where the clip's stance would put a foot inside it.
    #[allow(clippy::too_many_arguments)]
    fn seated_pose(
        &self,
        c: &SourceClip,
        t: f32,
        origin: Vec3,
        heading: f32,
        delta: Vec3,
        distance: &dyn Fn(Vec3) -> f32,
    ) -> Pose {
        let reference = self.lib.sit_enter.clip.poses[0].root_translation;
        let natural = self.placed(c, t, origin, heading, false, reference);
        let (pos, _) = world_joints(&self.rig.rest, &natural);
        let mut p = natural;
        p.root_translation += delta;
        let out = forward(heading);
        let slide = Vec3::new(delta.x, 0.0, delta.z);
        let adapt = delta.y.abs() > 1e-5;
        for (chain, ankle) in [(LEFT_LEG, 3), (RIGHT_LEG, 7)] {
            let start = pos[ankle] + slide;
            // The smallest margin of the ankle, the calf (a third and two thirds up the shin)
            // and the thigh's front half to the object, after solving the leg.
            let margin = |pose: &Pose| {
                let (q, _) = world_joints(&self.rig.rest, pose);
                let (h, k, a) = (q[chain[0]], q[chain[1]], q[chain[2]]);
                (distance(a) - FOOT_CLEARANCE_M)
                    .min(distance(a.lerp(k, 0.33)) - CALF_CLEARANCE_M)
                    .min(distance(a.lerp(k, 0.66)) - CALF_CLEARANCE_M)
                    .min(distance(k) - CALF_CLEARANCE_M)
                    .min(distance(h.lerp(k, 0.6)) - THIGH_CLEARANCE_M)
            };
            // Candidate ankle targets, cheapest first: the clip's, then farther out along the
            // seat's facing, then also raised (legs stretched over a deep seat's front).
            let mut best: Option<(f32, Pose)> = None;
            'search: for lift in [0.0f32, 0.1, 0.2, 0.3] {
                for step in 0..25 {
                    let mut trial = p;
                    let target = start + out * (0.02 * step as f32) + Vec3::Y * lift;
                    if step > 0 || lift > 0.0 || adapt {
                        solve_two_bone(&self.rig.rest, &mut trial, chain, target);
                    }
                    let m = margin(&trial);
                    if m >= 0.0 {
                        best = Some((m, trial));
                        break 'search;
                    }
                    if best.as_ref().is_none_or(|(b, _)| m > *b) {
                        best = Some((m, trial));
                    }
                }
            }
            if let Some((_, trial)) = best {
                p = trial;
            }
        }
        self.rest_arms(&mut p, distance);
        p
    }

    /// Hands on armrests: an arm whose elbow, wrist or forearm is inside the object has its
    /// wrist raised (re-solved with IK) until the whole arm clears the surface, so the hand
    /// rests on top of the armrest.
    fn rest_arms(&self, p: &mut Pose, distance: &dyn Fn(Vec3) -> f32) {
        for chain in [LEFT_ARM, RIGHT_ARM] {
            let arm_clear = |pose: &Pose| {
                let (pos, _) = world_joints(&self.rig.rest, pose);
                let (s, e, w) = (pos[chain[0]], pos[chain[1]], pos[chain[2]]);
                // The fingertips reach about 0.15 m past the wrist.
                let tip = w + (w - e).normalize_or(Vec3::NEG_Y) * 0.15;
                [e, w, tip, s.lerp(e, 0.5), e.lerp(w, 0.5), w.lerp(tip, 0.5)]
                    .iter()
                    .all(|&q| distance(q) >= ARM_CLEARANCE_M)
            };
            if arm_clear(p) {
                continue;
            }
            let (pos, _) = world_joints(&self.rig.rest, p);
            let wrist = pos[chain[2]];
            for step in 1..=15 {
                let mut trial = *p;
                solve_two_bone(
                    &self.rig.rest,
                    &mut trial,
                    chain,
                    wrist + Vec3::Y * (0.02 * step as f32),
                );
                if arm_clear(&trial) {
                    *p = trial;
                    break;
                }
            }
        }
    }

    /// Sits on `seat` from where the character stands (it should be at
    /// [`Composer::sit_origin`] facing the seat's way), stays `seated_s`, and, when
    /// `stand_up`, gets up again. Returns the pelvis correction applied (the adaptation to
    /// this seat's height).
    pub fn sit(
        &mut self,
        seat: &SeatTarget,
        seated_s: f32,
        stand_up: bool,
        distance: &dyn Fn(Vec3) -> f32,
        clearance: &dyn Fn(&Pose) -> f32,
    ) -> Vec3 {
        let heading = yaw_of(seat.facing);
        let origin = self.position;
        let enter = &self.lib.sit_enter;
        let d = enter.clip.duration_s();
        let natural_end = self.placed(
            enter,
            d,
            origin,
            heading,
            false,
            enter.clip.poses[0].root_translation,
        );
        let style = self.rng.random_range(0..self.lib.sit_idle.len());
        let idle = &self.lib.sit_idle[style];
        let to_seat = seat.pelvis - (natural_end.root_translation + self.rig.rest[0]);
        let delta =
            to_seat + self.seat_adjustment(idle, origin, heading, to_seat, distance, clearance);
        let place = (origin, heading, delta);
        self.play_transition(
            enter,
            0,
            place,
            &|u| smoothstep(u),
            distance,
            Phase::SitEnter,
        );
        // Whole cycles, so the exit starts where the loop (and the enter clip) ends.
        let cycle = idle.clip.duration_s().max(0.1);
        let seated_s = (seated_s / cycle).round().max(1.0) * cycle;
        for k in 1..=(seated_s * FPS).round() as usize {
            let t = cyclic_time(idle, k as f32 / FPS);
            let pose = self.seated_pose(idle, t, origin, heading, delta, distance);
            self.emit(pose, SIT, Phase::Seated);
        }
        if stand_up {
            self.stand_up(origin, heading, delta, distance);
        }
        delta
    }

    /// The smallest extra pelvis offset (forward off a backrest, up out of a cushion) that
    /// seats the body within 12 mm of clear over the seated loop; `clearance` gives the
    /// smallest signed distance of a posed body's vertices. Zero when none is found.
    fn seat_adjustment(
        &self,
        idle: &SourceClip,
        origin: Vec3,
        heading: f32,
        delta: Vec3,
        distance: &dyn Fn(Vec3) -> f32,
        clearance: &dyn Fn(&Pose) -> f32,
    ) -> Vec3 {
        let f = forward(heading);
        let mut moves: Vec<(f32, f32)> = (0..9)
            .flat_map(|i| (0..7).map(move |j| (0.02 * i as f32, 0.01 * j as f32)))
            .collect();
        moves.sort_by(|a, b| (a.0 + a.1).total_cmp(&(b.0 + b.1)));
        let d = idle.clip.duration_s();
        for (ahead, up) in moves {
            let extra = f * ahead + Vec3::Y * up;
            let worst = [0.0f32, 0.33, 0.66]
                .iter()
                .map(|&k| {
                    let pose =
                        self.seated_pose(idle, d * k, origin, heading, delta + extra, distance);
                    clearance(&pose)
                })
                .fold(f32::INFINITY, f32::min);
            if worst > -0.012 {
                return extra;
            }
        }
        Vec3::ZERO
    }

    /// Plays a sit-family one-shot from frame `first`, placed at `place` (origin, heading,
    /// pelvis correction) with the correction scaled by `ramp` of the clip's progress.
    fn play_transition(
        &mut self,
        c: &SourceClip,
        first: usize,
        place: (Vec3, f32, Vec3),
        ramp: &dyn Fn(f32) -> f32,
        distance: &dyn Fn(Vec3) -> f32,
        phase: Phase,
    ) {
        let (origin, heading, delta) = place;
        let d = c.clip.duration_s();
        for k in first..=(d * FPS).round() as usize {
            let t = k as f32 / FPS;
            let pose = self.seated_pose(c, t, origin, heading, delta * ramp(t / d), distance);
            self.emit(pose, SIT, phase);
        }
    }

    fn stand_up(
        &mut self,
        origin: Vec3,
        heading: f32,
        delta: Vec3,
        distance: &dyn Fn(Vec3) -> f32,
    ) {
        let exit = &self.lib.sit_exit;
        let place = (origin, heading, delta);
        self.play_transition(
            exit,
            1,
            place,
            &|u| 1.0 - smoothstep(u),
            distance,
            Phase::SitExit,
        );
        self.position = origin;
        self.heading = heading;
        self.speed = 0.0;
        self.idle_style = self.narrow_idle;
    }

    /// The lying pose at clip time `t` with the pelvis over `bed.pelvis`, the head towards
    /// `bed.head` and the body tilted (about the pelvis) to the slope from pelvis to head
    /// (a pillow), raised by `lift_m`; `mirror` lies on the other side.
    fn lying_pose_at(
        &self,
        t: f32,
        bed: &LieTarget,
        lift_m: f32,
        mirror: bool,
        distance: &dyn Fn(Vec3) -> f32,
    ) -> Pose {
        let c = if mirror {
            &self.lib.lie_mirrored
        } else {
            &self.lib.lie
        };
        let first = c.clip.poses[0];
        let (pos, _) = world_joints(&self.rig.rest, &first);
        let clip_dir = pos[17] - pos[0];
        let to_head = bed.head - bed.pelvis;
        let heading = yaw_of(to_head) - yaw_of(clip_dir);
        let origin = Vec3::new(bed.pelvis.x, bed.pelvis.y + lift_m, bed.pelvis.z);
        let mut p = self.placed(
            c,
            cyclic_time(c, t),
            origin,
            heading,
            false,
            first.root_translation,
        );
        let run = Vec3::new(to_head.x, 0.0, to_head.z);
        let slope = to_head.y.atan2(run.length().max(1e-3));
        let axis = run
            .normalize_or(Vec3::Z)
            .cross(Vec3::Y)
            .normalize_or(Vec3::X);
        p.rotations[0] = Quat::from_axis_angle(axis, -slope) * p.rotations[0];
        self.rest_arms(&mut p, distance);
        p
    }

    /// The lift that keeps the lying body `margin` above the surface: `clearance` gives the
    /// smallest signed distance of a posed body's vertices to the object.
    fn lying_lift(
        &self,
        bed: &LieTarget,
        mirror: bool,
        distance: &dyn Fn(Vec3) -> f32,
        clearance: &dyn Fn(&Pose) -> f32,
    ) -> f32 {
        let d = self.lib.lie.clip.duration_s();
        let worst = (0..4)
            .map(|k| clearance(&self.lying_pose_at(d * k as f32 / 3.0, bed, 0.0, mirror, distance)))
            .fold(f32::INFINITY, f32::min);
        (0.005 - worst).max(0.0)
    }

    /// Where to lie: the anchor slid away from the head end (a headboard, a sofa arm) and
    /// sideways (a backrest), on either side, until a lift clears the body — smallest
    /// displacement first; with that lift and side. The fallback is the anchor itself.
    fn lying_place(
        &self,
        bed: &LieTarget,
        distance: &dyn Fn(Vec3) -> f32,
        clearance: &dyn Fn(&Pose) -> f32,
    ) -> (LieTarget, f32, bool) {
        let axis = Vec3::new(bed.head.x - bed.pelvis.x, 0.0, bed.head.z - bed.pelvis.z)
            .normalize_or(Vec3::Z);
        let across = Vec3::new(axis.z, 0.0, -axis.x);
        let mut moves: Vec<(f32, f32, bool)> = (0..29)
            .flat_map(|i| {
                [0.0f32, 0.05, -0.05, 0.1, -0.1, 0.15, -0.15, 0.2, -0.2]
                    .into_iter()
                    .flat_map(move |l| [false, true].map(|m| (0.025 * i as f32, l, m)))
            })
            .collect();
        let cost = |m: &(f32, f32, bool)| m.0 + m.1.abs() + if m.2 { 0.01 } else { 0.0 };
        moves.sort_by(|a, b| cost(a).total_cmp(&cost(b)));
        for (slide, lateral, mirror) in moves {
            let shift = -axis * slide + across * lateral;
            let moved = LieTarget {
                pelvis: bed.pelvis + shift,
                head: bed.head + shift,
            };
            // Cheap first: the lift that clears the first frame, then the whole clip.
            let first = clearance(&self.lying_pose_at(0.0, &moved, 0.0, mirror, distance));
            if first < -0.25 {
                continue;
            }
            let lift = self.lying_lift(&moved, mirror, distance, clearance);
            // Within 12 mm is accepted: under the 20 mm a frame is rejected at.
            if lift < 0.25
                && clearance(&self.lying_pose_at(0.0, &moved, lift, mirror, distance)) > -0.012
            {
                return (moved, lift, mirror);
            }
        }
        (
            *bed,
            self.lying_lift(bed, false, distance, clearance),
            false,
        )
    }

    /// Sits on the edge `seat`, lies down on `bed` for `lying_s`, gets up and stands. Returns
    /// the edge sit's pelvis correction.
    pub fn lie(
        &mut self,
        seat: &SeatTarget,
        bed: &LieTarget,
        lying_s: f32,
        distance: &dyn Fn(Vec3) -> f32,
        clearance: &dyn Fn(&Pose) -> f32,
    ) -> Vec3 {
        let heading = yaw_of(seat.facing);
        let origin = self.position;
        let delta = self.sit(seat, 0.8, false, distance, clearance);
        let seated = self.track.poses.last().copied().unwrap_or_default();
        let frames = (LIE_TRANSITION_S * FPS).round() as usize;
        let (place, lift, mirror) = self.lying_place(bed, distance, clearance);
        let bed = &place;
        self.lying_at = Some(place.pelvis);
        let lying0 = self.lying_pose_at(0.0, bed, lift, mirror, distance);
        // Between sitting and lying the body swings over the surface: an arc keeps it clear.
        let arc = |s: f32| Vec3::Y * (4.0 * s * (1.0 - s) * LIE_ARC_M);
        for k in 1..=frames {
            let s = smoothstep(k as f32 / frames as f32);
            let mut p = seated.lerp(&lying0, s);
            p.root_translation += arc(s);
            self.emit(p, LIE, Phase::LieDown);
        }
        let n = (lying_s * FPS).round() as usize;
        for k in 1..=n {
            let pose = self.lying_pose_at(k as f32 / FPS, bed, lift, mirror, distance);
            self.emit(pose, LIE, Phase::Lying);
        }
        let last = self.lying_pose_at(n as f32 / FPS, bed, lift, mirror, distance);
        for k in 1..=frames {
            let s = smoothstep(k as f32 / frames as f32);
            let mut p = last.lerp(&seated, s);
            p.root_translation += arc(s);
            self.emit(p, LIE, Phase::GetUp);
        }
        self.stand_up(origin, heading, delta, distance);
        delta
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_names_are_the_serialised_names() {
        use Phase::*;
        for p in [
            Idle, Locomotion, Turn, SitEnter, Seated, SitExit, LieDown, Lying, GetUp,
        ] {
            assert_eq!(serde_json::to_value(p).ok(), Some(p.name().into()));
        }
    }

    #[test]
    fn the_polyline_projects_and_walks_its_arc_length() {
        let l = Polyline::new(vec![
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 1.0),
        ]);
        assert!((l.length() - 3.0).abs() < 1e-6);
        assert!((l.project(Vec3::new(1.0, 0.0, 0.3)) - 1.0).abs() < 1e-6);
        assert!((l.at(2.5) - Vec3::new(2.0, 0.0, 0.5)).length() < 1e-6);
        assert_eq!(wrap(3.0 * std::f32::consts::PI).abs(), std::f32::consts::PI);
    }
}
