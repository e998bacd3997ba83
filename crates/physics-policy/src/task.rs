//! The InterPhys tasks: goal features, task rewards, success and termination. Every equation
//! of the tasks lives in this file (ARCHITECTURE.md, "InterPhys tasks", after the dissertation's
//! chapter 6).

use crate::humanoid::KEY_BODIES;
use crate::sim::BodyStates;
use crate::state::{head_center, local_point};
use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

/// Target speed of the approach terms, m/s.
pub const TARGET_SPEED_M_S: f32 = 1.5;
/// Sit and lie: beyond this horizontal distance from the object the far term counts.
pub const NEAR_RADIUS_M: f32 = 0.5;
/// Success radii (metres): sit (pelvis), lie (pelvis and head), carry (box).
pub const SIT_SUCCESS_M: f32 = 0.2;
pub const LIE_SUCCESS_M: f32 = 0.3;
pub const CARRY_SUCCESS_M: f32 = 0.2;
/// Early termination: a body other than hands and feet with its centre of mass this close to
/// the floor.
pub const FALL_HEIGHT_M: f32 = 0.2;
/// Carry: a box that was lifted and is dropped this close to the floor (centre) away from the
/// target ends the episode.
pub const BOX_DROP_HEIGHT_M: f32 = 0.3;

/// Which task an environment runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskKind {
    Sit,
    Lie,
    Carry,
    /// Carry with the box mass observed (the dissertation's "carry with weights").
    CarryWeights,
}

impl TaskKind {
    pub const ALL: [TaskKind; 4] = [
        TaskKind::Sit,
        TaskKind::Lie,
        TaskKind::Carry,
        TaskKind::CarryWeights,
    ];

    pub fn name(self) -> &'static str {
        match self {
            TaskKind::Sit => "sit",
            TaskKind::Lie => "lie",
            TaskKind::Carry => "carry",
            TaskKind::CarryWeights => "carry-weights",
        }
    }

    pub fn parse(s: &str) -> Option<TaskKind> {
        TaskKind::ALL.into_iter().find(|t| t.name() == s)
    }

    /// Goal features: sit = target pelvis (3) + the object's 8 box corners (24); lie = target
    /// pelvis (3) + target head (3) + corners (24); carry = target box centre (3) + box size (3),
    /// with weights + box mass / 26 kg (1). All in the heading frame.
    pub fn goal_dim(self) -> usize {
        match self {
            TaskKind::Sit => 27,
            TaskKind::Lie => 30,
            TaskKind::Carry => 6,
            TaskKind::CarryWeights => 7,
        }
    }

    /// The full observation size.
    pub fn obs_dim(self) -> usize {
        crate::state::CHAR_OBJ_OBS + self.goal_dim()
    }

    pub fn is_carry(self) -> bool {
        matches!(self, TaskKind::Carry | TaskKind::CarryWeights)
    }

    /// Episode length when training, seconds.
    pub fn episode_s(self) -> f32 {
        if self.is_carry() { 15.0 } else { 10.0 }
    }
}

/// What the episode asks for, in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Goal {
    /// Sit or lie on a piece of furniture.
    Furniture {
        /// Centre and full size of the object's box, and its rotation (yaw).
        center: Vec3,
        size: Vec3,
        rotation: Quat,
        /// Target pelvis position (on the seat or mattress).
        pelvis: Vec3,
        /// Target head centre (lie only).
        head: Option<Vec3>,
    },
    /// Carry the box to `target` (the box centre's target).
    Carry { target: Vec3 },
}

impl Goal {
    /// The goal with every point moved by `by` (an object that moved with its targets).
    pub fn translated(mut self, by: Vec3) -> Goal {
        match &mut self {
            Goal::Furniture {
                center,
                pelvis,
                head,
                ..
            } => {
                *center += by;
                *pelvis += by;
                if let Some(h) = head {
                    *h += by;
                }
            }
            Goal::Carry { target } => *target += by,
        }
        self
    }
}

/// Pelvis body origin above a seat surface when seated (thigh capsule radius and flesh).
pub const PELVIS_OVER_SEAT_M: f32 = 0.08;
/// Pelvis origin and head centre above a mattress when lying on the back.
pub const PELVIS_OVER_MATTRESS_M: f32 = 0.10;
pub const HEAD_OVER_MATTRESS_M: f32 = 0.10;

/// The goal of sitting or lying at a world-space `anchor` of an object whose box is
/// `center`, `size`, `rotation`. A grab anchor gives a carry goal at its centre.
pub fn goal_for_anchor(
    anchor: &hsi_core::anchor::Anchor,
    center: Vec3,
    size: Vec3,
    rotation: Quat,
) -> Goal {
    use hsi_core::anchor::Anchor;
    let up = Vec3::Y;
    match *anchor {
        Anchor::Sit { pelvis, .. } => Goal::Furniture {
            center,
            size,
            rotation,
            pelvis: pelvis + up * PELVIS_OVER_SEAT_M,
            head: None,
        },
        Anchor::Lie { pelvis, head } => Goal::Furniture {
            center,
            size,
            rotation,
            pelvis: pelvis + up * PELVIS_OVER_MATTRESS_M,
            head: Some(head + up * HEAD_OVER_MATTRESS_M),
        },
        Anchor::Grab { center: c, .. } => Goal::Carry { target: c },
    }
}

/// The 8 corners of a box (`hsi_core::OrientedBox`'s order).
pub fn box_corners(center: Vec3, size: Vec3, rotation: Quat) -> [Vec3; 8] {
    hsi_core::OrientedBox {
        center,
        half_extents_m: size * 0.5,
        rotation,
    }
    .corners()
}

fn horizontal(v: Vec3) -> Vec3 {
    Vec3::new(v.x, 0.0, v.z)
}

/// `0.5 exp(-0.5 d^2) + 0.5 exp(-2 |v* - u.v|^2)`: approach `to` from `from` at v*, with `u`
/// the horizontal unit direction and `v` the horizontal velocity.
pub fn approach_reward(from: Vec3, to: Vec3, velocity: Vec3) -> f32 {
    let d = horizontal(to - from);
    let dist = d.length();
    let u = if dist > 1e-6 { d / dist } else { Vec3::ZERO };
    let speed_err = TARGET_SPEED_M_S - u.dot(horizontal(velocity));
    0.5 * (-0.5 * dist * dist).exp() + 0.5 * (-2.0 * speed_err * speed_err).exp()
}

/// Sit: `0.7 r_near + 0.3 r_far` beyond [`NEAR_RADIUS_M`] from the object, else
/// `0.7 r_near + 0.3`, with `r_near = exp(-10 |x* - x_root|^2)`.
pub fn sit_reward(s: &BodyStates, object_center: Vec3, pelvis_target: Vec3) -> f32 {
    let root = s.position[0];
    let near = (-10.0 * pelvis_target.distance_squared(root)).exp();
    0.7 * near + 0.3 * far_term(root, s.linvel[0], object_center)
}

/// Lie: as sit with `r_near = exp(-10 |x* - x_root|^2 - 10 |h* - h_head|^2)` (h: the head
/// centre's height).
pub fn lie_reward(
    s: &BodyStates,
    object_center: Vec3,
    pelvis_target: Vec3,
    head_target: Vec3,
) -> f32 {
    let root = s.position[0];
    let dh = head_target.y - head_center(s).y;
    let near = (-10.0 * pelvis_target.distance_squared(root) - 10.0 * dh * dh).exp();
    0.7 * near + 0.3 * far_term(root, s.linvel[0], object_center)
}

fn far_term(root: Vec3, velocity: Vec3, object_center: Vec3) -> f32 {
    if horizontal(object_center - root).length() > NEAR_RADIUS_M {
        approach_reward(root, object_center, velocity)
    } else {
        1.0
    }
}

/// Carry, our reading of the dissertation's eqs. 6.12-6.15: `r_walk + r_carry`, scaled to
/// [0, 1] as `0.2 r_walk + 0.2 r_hands + 0.3 r_move + 0.3 r_place`:
/// - `r_walk`: approach the box at v* (1 within 0.5 m of it);
/// - `r_hands`: `exp(-5 sum_hands |hand - box|^2)` once near, hands on the box's sides at its height;
/// - `r_move`: the box approaches the target at v* (1 within 0.5 m);
/// - `r_place`: `exp(-10 |x* - x_box|^2)`.
pub fn carry_reward(s: &BodyStates, box_center: Vec3, box_velocity: Vec3, target: Vec3) -> f32 {
    let root = s.position[0];
    let walk = if horizontal(box_center - root).length() < NEAR_RADIUS_M {
        1.0
    } else {
        approach_reward(root, box_center, s.linvel[0])
    };
    let hands: f32 = [KEY_BODIES[0], KEY_BODIES[1]]
        .iter()
        .map(|&h| {
            let p = s.position[h];
            // Distance to the box's vertical axis at its height, minus a grip radius of 0.2 m.
            let d = horizontal(p - box_center).length() - 0.2;
            d.max(0.0).powi(2) + (p.y - box_center.y).powi(2)
        })
        .sum();
    let r_hands = (-5.0 * hands).exp();
    let r_move = if horizontal(target - box_center).length() < NEAR_RADIUS_M {
        1.0
    } else {
        approach_reward(box_center, target, box_velocity)
    };
    let r_place = (-10.0 * target.distance_squared(box_center)).exp();
    0.2 * walk + 0.2 * r_hands + 0.3 * r_move + 0.3 * r_place
}

/// Tracking (a training aid, DeepMimic's form, not an InterPhys term): how closely the body
/// follows a reference frame `r`, `0.5 exp(-5 mean_b angle_b^2) + 0.5 exp(-20 mean_b |x_b -
/// x*_b|^2)`: rotations over the pelvis and the 12 jointed bodies (the hands are welded to the
/// forearms, their reference wrist turn unreachable), origins over all 15 bodies. Paid only in
/// episodes that start in an interaction clip, whose continuation is known
/// (`EnvConfig::tracking`); the policy never sees the reference.
pub fn tracking_reward(s: &BodyStates, r: &BodyStates) -> f32 {
    use crate::humanoid::{BODY_COUNT, JOINT_BODIES};
    let mut rot = 0.0;
    for b in std::iter::once(0).chain(JOINT_BODIES) {
        let a = s.rotation[b].angle_between(r.rotation[b]);
        rot += a * a;
    }
    let pos: f32 = (0..BODY_COUNT)
        .map(|b| s.position[b].distance_squared(r.position[b]))
        .sum();
    let rot_mean = rot / (JOINT_BODIES.len() + 1) as f32;
    0.5 * (-5.0 * rot_mean).exp() + 0.5 * (-20.0 * pos / BODY_COUNT as f32).exp()
}

/// Distance that decides success (and is reported as precision): sit = pelvis to target, lie =
/// the larger of pelvis and head distances, carry = box centre to target.
pub fn goal_distance(goal: &Goal, s: &BodyStates, box_center: Option<Vec3>) -> f32 {
    match *goal {
        Goal::Furniture {
            pelvis, head: None, ..
        } => pelvis.distance(s.position[0]),
        Goal::Furniture {
            pelvis,
            head: Some(h),
            ..
        } => pelvis
            .distance(s.position[0])
            .max(h.distance(head_center(s))),
        Goal::Carry { target } => box_center.map_or(f32::INFINITY, |b| b.distance(target)),
    }
}

/// The success radius of a task.
pub fn success_radius(task: TaskKind) -> f32 {
    match task {
        TaskKind::Sit => SIT_SUCCESS_M,
        TaskKind::Lie => LIE_SUCCESS_M,
        TaskKind::Carry | TaskKind::CarryWeights => CARRY_SUCCESS_M,
    }
}

/// Early termination: a body other than the hands and feet has fallen to the floor.
pub fn has_fallen(s: &BodyStates) -> bool {
    (0..crate::humanoid::BODY_COUNT)
        .filter(|b| !KEY_BODIES.contains(b))
        .any(|b| s.com[b].y < FALL_HEIGHT_M)
}

/// Writes the goal features of `goal` for `task` into `out[..task.goal_dim()]`; `carried` is
/// the box's size and mass (carry tasks). A furniture
/// goal's points move by `object_shift` with the object they belong to; a carry target is
/// brought within `observe_within_m` on its own (see [`crate::state::shift_within`]).
pub fn goal_features(
    task: TaskKind,
    goal: &Goal,
    s: &BodyStates,
    carried: (Vec3, f32),
    object_shift: Vec3,
    observe_within_m: f32,
    out: &mut [f32],
) {
    let (box_size, box_mass_kg) = carried;
    let mut put = |i: usize, v: Vec3| out[i..i + 3].copy_from_slice(&v.to_array());
    let seen = |p: Vec3| local_point(s, p + object_shift);
    match (*goal, task) {
        (
            Goal::Furniture {
                center,
                size,
                rotation,
                pelvis,
                head,
            },
            _,
        ) => {
            put(0, seen(pelvis));
            let mut o = 3;
            if task == TaskKind::Lie {
                put(3, seen(head.unwrap_or(pelvis)));
                o = 6;
            }
            for (k, c) in box_corners(center, size, rotation).iter().enumerate() {
                put(o + 3 * k, seen(*c));
            }
        }
        (Goal::Carry { target }, _) => {
            let t = target + crate::state::shift_within(s, target, observe_within_m);
            put(0, local_point(s, t));
            put(3, box_size);
            if task == TaskKind::CarryWeights {
                out[6] = box_mass_kg / 26.0;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn standing_at(p: Vec3, v: Vec3) -> BodyStates {
        let mut s = BodyStates::default();
        s.position[0] = p;
        s.linvel[0] = v;
        s.com = [Vec3::new(p.x, 1.0, p.z); 15];
        s
    }

    #[test]
    fn sit_reward_is_one_on_the_target() {
        let t = Vec3::new(1.0, 0.5, 2.0);
        let s = standing_at(t, Vec3::ZERO);
        assert!((sit_reward(&s, t, t) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn far_term_prefers_walking_towards_the_object_at_target_speed() {
        let obj = Vec3::new(0.0, 0.4, 5.0);
        let toward = standing_at(Vec3::ZERO, Vec3::new(0.0, 0.0, 1.5));
        let away = standing_at(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.5));
        let r_to = sit_reward(&toward, obj, obj);
        let r_away = sit_reward(&away, obj, obj);
        assert!(r_to > r_away + 0.1, "{r_to} {r_away}");
        // Exactly the formula: 0.3 * (0.5 e^{-0.5 * 25} + 0.5) + 0.7 e^{-10 * 25.13}.
        let want =
            0.3 * (0.5 * (-12.5f32).exp() + 0.5) + 0.7 * (-10.0 * obj.length_squared()).exp();
        assert!((r_to - want).abs() < 1e-6);
    }

    #[test]
    fn tracking_reward_is_one_on_the_reference_and_falls_with_the_error() {
        let mut r = BodyStates::default();
        for b in 0..15 {
            r.position[b] = Vec3::new(0.1 * b as f32, 1.0, 0.0);
            r.rotation[b] = Quat::from_rotation_y(0.2 * b as f32);
        }
        assert!((tracking_reward(&r, &r) - 1.0).abs() < 1e-5);
        let mut s = r;
        for b in 0..15 {
            s.position[b] += Vec3::new(0.0, 0.0, 0.1);
            s.rotation[b] = Quat::from_rotation_x(0.3) * r.rotation[b];
        }
        // 0.5 e^{-5 * 0.09} + 0.5 e^{-20 * 0.01}.
        let want = 0.5 * (-0.45f32).exp() + 0.5 * (-0.2f32).exp();
        assert!((tracking_reward(&s, &r) - want).abs() < 1e-4);
        s.position[3] += Vec3::Y;
        assert!(tracking_reward(&s, &r) < want);
    }

    #[test]
    fn corners_span_the_box() {
        let c = box_corners(Vec3::ONE, Vec3::new(2.0, 4.0, 6.0), Quat::IDENTITY);
        assert_eq!(c[0], Vec3::new(0.0, -1.0, -2.0));
        assert_eq!(c[7], Vec3::new(2.0, 3.0, 4.0));
    }

    #[test]
    fn task_names_round_trip() {
        for t in TaskKind::ALL {
            assert_eq!(TaskKind::parse(t.name()), Some(t));
        }
    }
}
