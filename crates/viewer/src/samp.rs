//! The SAMP controller behind the viewer's [`CharacterController`] trait: MotionNet and
//! GoalNet drive the body; the keyboard edits the goal (walk/run/stop) and a click on
//! furniture switches to goal mode (GoalNet goal, navmesh path, sit or lie). Characters share
//! one [`SampController`]; each steps its own MotionNet call at 30 Hz (an engine with many
//! characters batches them, see `hsi-motionnet`'s `crowd` example).

use crate::controller::{CharacterController, Command, ControlInput};
use glam::{Quat, Vec3};
use hsi_core::Scene;
use hsi_core::motion::Pose;
use hsi_core::skeleton::{JOINT_COUNT, PARENTS};
use hsi_motionnet::controller::{self as samp, Interaction, SampController};
use hsi_navmesh::NavMesh;
use std::cell::RefCell;
use std::rc::Rc;

const STEP_S: f32 = 1.0 / hsi_motionnet::CONTROL_HZ as f32;
const ACTIONS: [&str; 5] = ["idle", "walk", "run", "sit", "lie down"];

/// What every SAMP character of a world shares.
pub struct SampShared {
    pub controller: RefCell<SampController>,
    pub scene: Scene,
    pub navmesh: Option<NavMesh>,
}

pub struct SampCharacter {
    shared: Rc<SampShared>,
    character: samp::Character,
    rest: [Vec3; JOINT_COUNT],
    clock_s: f32,
    speed_m_s: f32,
    goal: Option<(Vec3, Vec3)>,
    path: Vec<Vec3>,
    /// The last command's failure (no path, no object), shown as the action.
    failed: Option<String>,
}

impl SampCharacter {
    pub fn new(
        shared: Rc<SampShared>,
        rest: [Vec3; JOINT_COUNT],
        position: Vec3,
        heading_rad: f32,
        seed: u64,
    ) -> SampCharacter {
        let forward = Vec3::new(heading_rad.sin(), 0.0, heading_rad.cos());
        let character = shared.controller.borrow().spawn(position, forward, seed);
        SampCharacter {
            shared,
            character,
            rest,
            clock_s: 0.0,
            speed_m_s: 0.0,
            goal: None,
            path: Vec::new(),
            failed: None,
        }
    }

    /// The object whose anchors include `point` (nearest anchor), for commands without one.
    fn object_near(&self, point: Vec3) -> Option<usize> {
        let mut best = None;
        for (i, o) in self.shared.scene.objects().iter().enumerate() {
            for a in o.world_anchors() {
                let p = match a {
                    hsi_core::Anchor::Sit { pelvis, .. } | hsi_core::Anchor::Lie { pelvis, .. } => {
                        pelvis
                    }
                    _ => continue,
                };
                let d = p.distance(point);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((i, d));
                }
            }
        }
        best.map(|(i, _)| i)
    }

    fn interact(&mut self, object: Option<usize>, near: Vec3, what: Interaction) {
        let Some(index) = object.or_else(|| self.object_near(near)) else {
            self.failed = Some("no object there".into());
            return;
        };
        let result =
            hsi_motionnet::eval::object_cuboid(&self.shared.scene, index).and_then(|cuboid| {
                self.shared.controller.borrow_mut().interact(
                    &mut self.character,
                    std::sync::Arc::new(cuboid),
                    what,
                    self.shared.navmesh.as_ref(),
                )
            });
        match result {
            Ok(t) => {
                self.goal = Some((t.goal_position, t.goal_forward));
                self.path = self.character.waypoints().to_vec();
                self.failed = None;
            }
            Err(e) => self.failed = Some(e.to_string()),
        }
    }
}

impl CharacterController for SampCharacter {
    fn name(&self) -> &'static str {
        "SAMP (MotionNet + GoalNet)"
    }

    fn step(&mut self, input: &ControlInput, dt_s: f32) {
        use samp::Command as C;
        let moving = input.move_xz.length() > 0.1;
        if input.stop {
            self.character.command = C::Idle;
            self.goal = None;
            self.path.clear();
        } else if moving {
            // Steering stands a seated character up, as in SAMP.
            self.character.command = C::Move {
                direction: Vec3::new(input.move_xz.x, 0.0, input.move_xz.y),
                run: input.run,
            };
            self.goal = None;
            self.path.clear();
        } else if matches!(self.character.command, C::Move { .. }) {
            self.character.command = C::Idle;
        }
        self.clock_s += dt_s.clamp(0.0, 0.1);
        let before = self.character.root.position;
        let mut steps = 0;
        while self.clock_s >= STEP_S && steps < 3 {
            self.clock_s -= STEP_S;
            steps += 1;
            let stepped = self
                .shared
                .controller
                .borrow_mut()
                .step(std::slice::from_mut(&mut self.character));
            if let Err(e) = stepped {
                self.failed = Some(e.to_string());
                break;
            }
        }
        if steps > 0 {
            let d = (self.character.root.position - before) * Vec3::new(1.0, 0.0, 1.0);
            self.speed_m_s = d.length() / (steps as f32 * STEP_S);
        }
    }

    fn command(&mut self, command: Command) {
        match command {
            Command::Sit { seat, object, .. } => self.interact(object, seat, Interaction::Sit),
            Command::LieDown { pelvis, object, .. } => {
                self.interact(object, pelvis, Interaction::Lie)
            }
            Command::Cancel => {
                self.character.command = samp::Command::Idle;
                self.goal = None;
                self.path.clear();
            }
        }
    }

    fn pose(&self) -> Pose {
        let c = &self.character;
        let mut rotations = [Quat::IDENTITY; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            rotations[j] = match PARENTS[j] {
                p if p < 0 => c.rotations[j],
                p => c.rotations[p as usize].inverse() * c.rotations[j],
            }
            .normalize();
        }
        Pose {
            rotations,
            root_translation: c.positions[0] - self.rest[0],
        }
    }

    fn action(&self) -> &'static str {
        if self.failed.is_some() {
            return "command failed";
        }
        let s = self.character.style();
        let best = (0..s.len())
            .max_by(|&a, &b| s[a].total_cmp(&s[b]))
            .unwrap_or(0);
        ACTIONS[best]
    }

    fn position(&self) -> Vec3 {
        self.character.root.position
    }

    fn speed_m_s(&self) -> f32 {
        self.speed_m_s
    }

    fn goal(&self) -> Option<(Vec3, Vec3)> {
        self.goal
    }

    fn path(&self) -> &[Vec3] {
        &self.path
    }
}
