//! How the viewer drives characters: one trait, implemented by the SAMP controller
//! ([`crate::samp`], the default) and by [`ClipPlayback`], the fallback when the SAMP models
//! or ONNX Runtime are unavailable. `ClipPlayback` is plainly a clip player: it loops the
//! shipped walk and jog clips under the keyboard (moving by the clips' own root speed), and
//! plays the sit and lie clips at an object's anchors. It plans nothing and avoids nothing.

use glam::{Quat, Vec2, Vec3};
use hsi_core::motion::{MotionClip, Pose};

/// The clips the playback controller needs, by library name.
pub const PLAYBACK_CLIPS: [&str; 7] = [
    "idle",
    "walk",
    "run",
    "sit_enter",
    "sit_idle",
    "sit_exit",
    "lie",
];

/// One frame of user input, in world terms.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ControlInput {
    /// Desired horizontal direction (x, z), length 0..1.
    pub move_xz: Vec2,
    pub run: bool,
    pub stop: bool,
}

/// What a user can ask a character to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// Sit with the pelvis over `seat`, facing `facing` (world, horizontal), on scene
    /// object `object` when known.
    Sit {
        seat: Vec3,
        facing: Vec3,
        object: Option<usize>,
    },
    /// Lie on the back with the pelvis at `pelvis`, the head towards `head`.
    LieDown {
        pelvis: Vec3,
        head: Vec3,
        object: Option<usize>,
    },
    /// Back to standing where it is.
    Cancel,
}

/// A character controller, stepped at the control rate.
pub trait CharacterController {
    /// Shown in the character panel.
    fn name(&self) -> &'static str;
    fn step(&mut self, input: &ControlInput, dt_s: f32);
    fn command(&mut self, command: Command);
    /// The current pose, world space, on the canonical skeleton.
    fn pose(&self) -> Pose;
    /// What it is doing, for the UI (`idle`, `walk`...).
    fn action(&self) -> &'static str;
    /// Where it stands (the root projected on the floor).
    fn position(&self) -> Vec3;
    /// Current horizontal speed.
    fn speed_m_s(&self) -> f32;
    /// The goal it is heading for, if any: position and facing (for the goal overlay).
    fn goal(&self) -> Option<(Vec3, Vec3)> {
        None
    }
    /// The path it follows, if it plans one (waypoints, world).
    fn path(&self) -> &[Vec3] {
        &[]
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Locomotion,
    SitEnter { t: f32 },
    Sitting { t: f32 },
    SitExit { t: f32 },
    Lying { t: f32 },
}

/// Running speed: the sprint cycle (5.6 m/s) slowed to an indoor run.
const RUN_SPEED_M_S: f32 = 3.0;

/// Pelvis joint above the seat surface when seated (Anny), metres.
const PELVIS_OVER_SEAT_M: f32 = 0.09;

/// The clip player.
pub struct ClipPlayback {
    clips: Vec<MotionClip>,
    /// Per clip: horizontal root travel over one play (for loops: per cycle).
    travel: Vec<Vec3>,
    /// Added to every pose's height: the clips stand on the body's own floor (`ground_y`).
    lift_m: f32,
    /// The body's rest pelvis: a pose's pelvis is its root translation plus this.
    rest_pelvis: Vec3,
    position: Vec3,
    heading_rad: f32,
    speed_m_s: f32,
    phase_s: f32,
    gait: usize,
    state: State,
    /// Where a sit/lie clip is placed: origin (its height is the surface's) and heading.
    place: (Vec3, f32),
    /// The commanded goal (for the overlay).
    goal: Option<(Vec3, Vec3)>,
}

fn clip_index(name: &str) -> usize {
    PLAYBACK_CLIPS.iter().position(|&c| c == name).unwrap_or(0)
}

fn yaw(heading_rad: f32) -> Quat {
    Quat::from_rotation_y(heading_rad)
}

impl ClipPlayback {
    /// `library`: clips with every name in [`PLAYBACK_CLIPS`], retargeted onto a body with
    /// rest pelvis `rest_pelvis` and feet at `ground_y`; `seed` offsets the gait phase so
    /// characters do not march in step.
    pub fn new(
        library: &[MotionClip],
        rest_pelvis: Vec3,
        ground_y: f32,
        start: Vec3,
        heading_rad: f32,
        seed: u64,
    ) -> Result<ClipPlayback, String> {
        let mut clips = Vec::new();
        for name in PLAYBACK_CLIPS {
            let c = library
                .iter()
                .find(|c| c.name == name)
                .ok_or_else(|| format!("the clip library has no `{name}` clip"))?;
            if c.poses.len() < 2 || c.fps.is_nan() || c.fps <= 0.0 {
                return Err(format!("clip `{name}` has fewer than two frames"));
            }
            clips.push(c.clone());
        }
        let travel = clips
            .iter()
            .map(|c| {
                let d = c.poses[c.poses.len() - 1].root_translation - c.poses[0].root_translation;
                Vec3::new(d.x, 0.0, d.z)
            })
            .collect();
        let phase_s = (seed % 97) as f32 / 97.0 * clips[clip_index("walk")].duration_s();
        Ok(ClipPlayback {
            clips,
            travel,
            lift_m: -ground_y,
            rest_pelvis,
            position: Vec3::new(start.x, 0.0, start.z),
            heading_rad,
            speed_m_s: 0.0,
            phase_s,
            gait: clip_index("idle"),
            state: State::Locomotion,
            place: (start, heading_rad),
            goal: None,
        })
    }

    fn clip(&self, name: &str) -> &MotionClip {
        &self.clips[clip_index(name)]
    }

    /// Clip `idx` at `t`, turned to `heading` about the pelvis and placed with its first
    /// frame's pelvis over `origin` (`origin.y`: the floor or surface height). Loops lose
    /// their cycle travel (the controller moves them); one-shots keep it.
    fn placed(&self, idx: usize, t: f32, origin: Vec3, heading: f32) -> Pose {
        let c = &self.clips[idx];
        let mut p = c.sample(t);
        let p0 = c.poses[0].root_translation + self.rest_pelvis;
        let mut local = p.root_translation + self.rest_pelvis - Vec3::new(p0.x, 0.0, p0.z);
        if c.looping {
            let d = c.duration_s().max(1e-3);
            local -= self.travel[idx] * (t.rem_euclid(d) / d);
        }
        let q = yaw(heading);
        let pelvis = origin + q * local + Vec3::Y * self.lift_m;
        p.root_translation = pelvis - self.rest_pelvis;
        p.rotations[0] = q * p.rotations[0];
        p
    }

    /// World pelvis of a pose from this controller.
    pub fn pelvis(&self, pose: &Pose) -> Vec3 {
        pose.root_translation + self.rest_pelvis
    }

    /// Gait `idx`'s speed: its root travel per second.
    fn clip_speed(&self, idx: usize) -> f32 {
        self.travel[idx].length() / self.clips[idx].duration_s().max(1e-3)
    }

    /// Where the enter clip's root ends, relative to where it starts (turned by heading).
    fn enter_travel(&self) -> Vec3 {
        yaw(self.place.1) * self.travel[clip_index("sit_enter")]
    }
}

impl CharacterController for ClipPlayback {
    fn name(&self) -> &'static str {
        "clip playback (not SAMP)"
    }

    fn step(&mut self, input: &ControlInput, dt_s: f32) {
        let dt = dt_s.clamp(0.0, 0.1);
        let leave = input.move_xz.length() > 0.5 || input.stop;
        match self.state {
            State::Locomotion => {
                let want = input.move_xz.clamp_length_max(1.0);
                self.gait = if want.length() < 0.1 || input.stop {
                    clip_index("idle")
                } else if input.run {
                    clip_index("run")
                } else {
                    clip_index("walk")
                };
                let target_speed = if self.gait == clip_index("idle") {
                    0.0
                } else if self.gait == clip_index("run") {
                    RUN_SPEED_M_S * want.length().max(0.3)
                } else {
                    self.clip_speed(self.gait) * want.length().max(0.3)
                };
                // Ease the speed; turn towards the input at up to 4 rad/s.
                self.speed_m_s += (target_speed - self.speed_m_s) * (dt * 6.0).min(1.0);
                if want.length() > 0.1 {
                    let goal = want.x.atan2(want.y);
                    let mut d = (goal - self.heading_rad).rem_euclid(std::f32::consts::TAU);
                    if d > std::f32::consts::PI {
                        d -= std::f32::consts::TAU;
                    }
                    self.heading_rad += d.clamp(-4.0 * dt, 4.0 * dt);
                }
                let fwd = Vec3::new(self.heading_rad.sin(), 0.0, self.heading_rad.cos());
                self.position += fwd * self.speed_m_s * dt;
                // The gait cycle advances with distance, so a loop time-warped to another
                // speed keeps its feet planted.
                self.phase_s += if self.gait == clip_index("idle") {
                    dt
                } else {
                    dt * (self.speed_m_s / self.clip_speed(self.gait).max(0.1)).clamp(0.2, 2.0)
                };
            }
            State::SitEnter { t } => {
                let d = self.clip("sit_enter").duration_s();
                self.state = if t + dt >= d {
                    State::Sitting { t: 0.0 }
                } else {
                    State::SitEnter { t: t + dt }
                };
            }
            State::Sitting { t } => {
                self.state = if leave {
                    State::SitExit { t: 0.0 }
                } else {
                    State::Sitting { t: t + dt }
                };
            }
            State::SitExit { t } => {
                let d = self.clip("sit_exit").duration_s();
                if t + dt >= d {
                    let end = self.pelvis(&self.pose_at(State::SitExit { t: d }));
                    self.position = Vec3::new(end.x, 0.0, end.z);
                    self.heading_rad = self.place.1;
                    self.state = State::Locomotion;
                } else {
                    self.state = State::SitExit { t: t + dt };
                }
            }
            State::Lying { t } => {
                self.state = if leave {
                    State::Locomotion
                } else {
                    State::Lying { t: t + dt }
                };
            }
        }
    }

    fn command(&mut self, command: Command) {
        self.speed_m_s = 0.0;
        match command {
            Command::Sit { seat, facing, .. } => {
                let heading = facing.x.atan2(facing.z);
                // The seated clip's pelvis height over its floor, and where its travel ends.
                let idle = self.clip("sit_idle");
                let seated_y = idle.poses[0].root_translation.y + self.rest_pelvis.y + self.lift_m;
                let travel = yaw(heading) * self.travel[clip_index("sit_enter")];
                let floor = seat.y + PELVIS_OVER_SEAT_M - seated_y;
                self.place = (
                    Vec3::new(seat.x - travel.x, floor, seat.z - travel.z),
                    heading,
                );
                self.goal = Some((seat, facing));
                self.state = State::SitEnter { t: 0.0 };
            }
            Command::LieDown { pelvis, head, .. } => {
                let c = self.clip("lie");
                // The clip lies along its own pelvis-to-head direction; turn it onto the bed's.
                let pos = hsi_core::motion::joint_positions(&direction_rest(), &c.poses[0]);
                let (pj, hj) = (0, hsi_core::skeleton::joint_index("head").unwrap_or(17));
                let clip_dir = Vec2::new(pos[hj].x - pos[pj].x, pos[hj].z - pos[pj].z);
                let want = Vec2::new(head.x - pelvis.x, head.z - pelvis.z);
                let heading = want.x.atan2(want.y) - clip_dir.x.atan2(clip_dir.y);
                self.place = (pelvis, heading);
                self.goal = Some((pelvis, (head - pelvis).normalize_or_zero()));
                self.state = State::Lying { t: 0.0 };
            }
            Command::Cancel => {
                self.goal = None;
                self.state = match self.state {
                    State::Sitting { .. } | State::SitEnter { .. } => State::SitExit { t: 0.0 },
                    _ => State::Locomotion,
                };
            }
        }
    }

    fn pose(&self) -> Pose {
        self.pose_at(self.state)
    }

    fn action(&self) -> &'static str {
        match self.state {
            State::Locomotion => PLAYBACK_CLIPS[self.gait],
            State::SitEnter { .. } | State::Sitting { .. } => "sit",
            State::SitExit { .. } => "stand up",
            State::Lying { .. } => "lie down",
        }
    }

    fn position(&self) -> Vec3 {
        let p = self.pelvis(&self.pose());
        Vec3::new(p.x, 0.0, p.z)
    }

    fn speed_m_s(&self) -> f32 {
        self.speed_m_s
    }

    fn goal(&self) -> Option<(Vec3, Vec3)> {
        match self.state {
            State::Locomotion => None,
            _ => self.goal,
        }
    }
}

impl ClipPlayback {
    fn pose_at(&self, state: State) -> Pose {
        let (origin, heading) = self.place;
        match state {
            State::Locomotion => {
                self.placed(self.gait, self.phase_s, self.position, self.heading_rad)
            }
            State::SitEnter { t } => self.placed(clip_index("sit_enter"), t, origin, heading),
            // Seated idle and the exit start where the enter clip's travel ended.
            State::Sitting { t } => self.placed(
                clip_index("sit_idle"),
                t,
                origin + self.enter_travel(),
                heading,
            ),
            State::SitExit { t } => self.placed(
                clip_index("sit_exit"),
                t,
                origin + self.enter_travel(),
                heading,
            ),
            State::Lying { t } => {
                let mut p = self.placed(clip_index("lie"), t, Vec3::ZERO, heading);
                // Pelvis over the anchor; the clip's own height above its floor on top of the
                // surface.
                p.root_translation.x += origin.x;
                p.root_translation.z += origin.z;
                p.root_translation.y += origin.y;
                p
            }
        }
    }
}

/// A skeleton for reading a clip's pelvis-to-head direction (only directions matter).
fn direction_rest() -> [Vec3; hsi_core::skeleton::JOINT_COUNT] {
    let mut r = [Vec3::ZERO; hsi_core::skeleton::JOINT_COUNT];
    for (j, p) in r.iter_mut().enumerate() {
        let name = hsi_core::skeleton::JOINT_NAMES[j];
        *p = match name {
            "spine1" => Vec3::new(0.0, 0.1, 0.0),
            "spine2" => Vec3::new(0.0, 0.25, 0.0),
            "spine3" => Vec3::new(0.0, 0.4, 0.0),
            "neck" => Vec3::new(0.0, 0.55, 0.0),
            "head" => Vec3::new(0.0, 0.65, 0.0),
            _ => Vec3::ZERO,
        };
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::PLAYBACK_LIBRARY;

    fn player() -> ClipPlayback {
        let library: Vec<MotionClip> = serde_json::from_str(PLAYBACK_LIBRARY).unwrap();
        // Anny's mean-shape rest pelvis and floor, to the centimetre (the test reads
        // positions relative to them).
        ClipPlayback::new(
            &library,
            Vec3::new(0.0, 0.15, 0.01),
            -0.83,
            Vec3::ZERO,
            0.0,
            1,
        )
        .unwrap()
    }

    #[test]
    fn walking_forward_moves_along_the_heading_at_the_clip_speed() {
        let mut c = player();
        let walk = ControlInput {
            move_xz: Vec2::new(0.0, 1.0),
            ..Default::default()
        };
        for _ in 0..90 {
            c.step(&walk, 1.0 / 30.0);
        }
        let p = c.position();
        assert_eq!(c.action(), "walk");
        // Three seconds at about 1.1 m/s, minus the speed ramp.
        assert!(p.z > 2.5 && p.z < 3.6 && p.x.abs() < 0.1, "{p}");
        // Feet near the floor: the pelvis at walking height.
        let pelvis = c.pelvis(&c.pose());
        assert!(pelvis.y > 0.8 && pelvis.y < 1.05, "{pelvis}");
    }

    #[test]
    fn running_is_faster_than_walking() {
        let distance = |run: bool| {
            let mut c = player();
            let input = ControlInput {
                move_xz: Vec2::new(0.0, 1.0),
                run,
                ..Default::default()
            };
            for _ in 0..60 {
                c.step(&input, 1.0 / 30.0);
            }
            (c.position().z, c.action())
        };
        let ((walk, a), (run, b)) = (distance(false), distance(true));
        assert_eq!((a, b), ("walk", "run"));
        // Two seconds: about 2 m walking, 5 m running (less the speed ramps).
        assert!(run > 2.0 * walk && run > 4.0, "walk {walk} m, run {run} m");
    }

    #[test]
    fn sitting_puts_the_pelvis_over_the_seat_and_standing_up_returns() {
        let mut c = player();
        let seat = Vec3::new(2.0, 0.45, -1.0);
        c.command(Command::Sit {
            seat,
            facing: Vec3::new(1.0, 0.0, 0.0),
            object: None,
        });
        for _ in 0..120 {
            c.step(&ControlInput::default(), 1.0 / 30.0);
        }
        assert_eq!(c.action(), "sit");
        let pelvis = c.pelvis(&c.pose());
        let horizontal = Vec2::new(pelvis.x - seat.x, pelvis.z - seat.z).length();
        assert!(horizontal < 0.12, "pelvis {pelvis} vs seat {seat}");
        assert!(
            (pelvis.y - (seat.y + PELVIS_OVER_SEAT_M)).abs() < 0.06,
            "{pelvis}"
        );
        c.command(Command::Cancel);
        for _ in 0..60 {
            c.step(&ControlInput::default(), 1.0 / 30.0);
        }
        assert_eq!(c.action(), "idle");
    }

    #[test]
    fn the_library_has_every_clip_and_a_missing_one_is_an_error() {
        let library: Vec<MotionClip> = serde_json::from_str(PLAYBACK_LIBRARY).unwrap();
        for name in PLAYBACK_CLIPS {
            assert!(library.iter().any(|c| c.name == name), "{name}");
        }
        let short: Vec<MotionClip> = library.into_iter().filter(|c| c.name != "lie").collect();
        let err = ClipPlayback::new(&short, Vec3::ZERO, 0.0, Vec3::ZERO, 0.0, 0)
            .err()
            .unwrap();
        assert!(err.contains("lie"), "{err}");
    }
}
