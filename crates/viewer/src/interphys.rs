//! The InterPhys physics character behind the viewer's [`CharacterController`] trait: the
//! rapier humanoid with the scene's furniture as static colliders, driven at 30 Hz by the
//! shipped sit policy through `PhysicsCharacter`; clicking a seat sets the goal. Its pose is
//! mapped onto the canonical skeleton for skinning. A character that has fallen is stood up
//! again where it lies after two seconds, so the viewer stays usable with a weak policy.

use crate::controller::{CharacterController, Command, ControlInput};
use glam::Vec3;
use hsi_core::motion::{PhysMapping, PhysSkeleton, Pose};
use hsi_core::skeleton::JOINT_COUNT;
use hsi_core::{Category, Scene};
use hsi_physics_policy::policy::{OnnxPolicy, shipped_dir};
use hsi_physics_policy::{PhysicsCharacter, TaskKind};

const STEP_S: f32 = 1.0 / hsi_physics_policy::CONTROL_HZ as f32;

pub struct InterphysCharacter {
    character: PhysicsCharacter,
    scene: Scene,
    mapping: PhysMapping,
    /// The canonical skeleton's floor height (the mapping's poses stand on it; the world's
    /// floor is y = 0).
    ground_y: f32,
    clock_s: f32,
    fallen_s: f32,
    speed_m_s: f32,
    goal: Option<(Vec3, Vec3)>,
    failed: Option<String>,
}

/// The character with the scene's furniture, standing at `position` facing `heading_rad`.
fn build(scene: &Scene, position: Vec3, heading_rad: f32) -> Result<PhysicsCharacter, String> {
    let policy = OnnxPolicy::load(&shipped_dir(TaskKind::Sit), 1).map_err(|e| e.to_string())?;
    let mut c = PhysicsCharacter::new(Box::new(policy), TaskKind::Sit, position, heading_rad)
        .map_err(|e| e.to_string())?;
    for o in scene.objects() {
        if o.category == Category::Floor {
            continue;
        }
        let m = o.world_from_object.to_mat4();
        let pts = o
            .mesh
            .positions
            .iter()
            .map(|p| m.transform_point3(*p))
            .collect();
        c.add_static_mesh(pts, o.mesh.indices.clone())
            .map_err(|e| format!("{}: {e}", o.name))?;
    }
    Ok(c)
}

impl InterphysCharacter {
    /// Fails (with the reason) when no sit policy is shipped or ONNX Runtime is missing.
    pub fn new(
        scene: &Scene,
        rest: [Vec3; JOINT_COUNT],
        ground_y: f32,
        position: Vec3,
        heading_rad: f32,
    ) -> Result<InterphysCharacter, String> {
        Ok(InterphysCharacter {
            character: build(scene, position, heading_rad)?,
            scene: scene.clone(),
            mapping: PhysMapping::new(&PhysSkeleton::amp(), &rest, ground_y),
            ground_y,
            clock_s: 0.0,
            fallen_s: 0.0,
            speed_m_s: 0.0,
            goal: None,
            failed: None,
        })
    }

    fn sit(&mut self, object: Option<usize>, seat: Vec3) {
        let objects = self.scene.objects();
        let pick = object.and_then(|i| objects.get(i)).or_else(|| {
            objects.iter().min_by(|a, b| {
                a.world_aabb()
                    .center()
                    .distance(seat)
                    .total_cmp(&b.world_aabb().center().distance(seat))
            })
        });
        let Some(o) = pick else {
            self.failed = Some("no object there".into());
            return;
        };
        let anchor = o
            .world_anchors()
            .into_iter()
            .filter(|a| matches!(a, hsi_core::Anchor::Sit { .. }))
            .min_by(|a, b| {
                a.point()
                    .distance(seat)
                    .total_cmp(&b.point().distance(seat))
            });
        let Some(anchor) = anchor else {
            self.failed = Some(format!("{} has no seat", o.name));
            return;
        };
        let b = o.oriented_box();
        self.character
            .use_anchor(&anchor, b.center, b.half_extents_m * 2.0, b.rotation);
        if let hsi_core::Anchor::Sit { pelvis, facing } = anchor {
            self.goal = Some((pelvis, facing));
        }
        self.failed = None;
    }
}

impl CharacterController for InterphysCharacter {
    fn name(&self) -> &'static str {
        "InterPhys (rapier humanoid + sit policy)"
    }

    fn step(&mut self, input: &ControlInput, dt_s: f32) {
        if input.stop {
            self.goal = None;
        }
        self.clock_s += dt_s.clamp(0.0, 0.1);
        let before = self.position();
        let mut steps = 0;
        while self.clock_s >= STEP_S && steps < 3 {
            self.clock_s -= STEP_S;
            steps += 1;
            if let Err(e) = self.character.step() {
                self.failed = Some(e.to_string());
            }
            let pelvis = self.character.states().position[0];
            self.fallen_s =
                if pelvis.y < 0.35 && self.goal.is_none_or(|(g, _)| g.distance(pelvis) > 0.3) {
                    self.fallen_s + STEP_S
                } else {
                    0.0
                };
            if self.fallen_s > 2.0 || self.failed.is_some() {
                let yaw = hsi_physics_policy::state::heading(self.character.states().rotation[0]);
                self.character
                    .respawn(Vec3::new(pelvis.x, 0.0, pelvis.z), yaw);
                self.failed = None;
                self.goal = None;
                self.fallen_s = 0.0;
                break;
            }
        }
        if steps > 0 {
            let d = (self.position() - before) * Vec3::new(1.0, 0.0, 1.0);
            self.speed_m_s = d.length() / (steps as f32 * STEP_S);
        }
    }

    fn command(&mut self, command: Command) {
        match command {
            Command::Sit { seat, object, .. } => self.sit(object, seat),
            Command::LieDown { .. } => self.failed = Some("no lie policy is shipped".into()),
            Command::Cancel => self.goal = None,
        }
    }

    fn pose(&self) -> Pose {
        let mut p = self.mapping.canonical_from_phys(&self.character.pose());
        p.root_translation.y -= self.ground_y;
        p
    }

    fn action(&self) -> &'static str {
        if self.failed.is_some() {
            return "command failed";
        }
        if self.goal.is_some() {
            "sit (policy)"
        } else {
            "stand (policy)"
        }
    }

    fn position(&self) -> Vec3 {
        let p = self.character.states().position[0];
        Vec3::new(p.x, 0.0, p.z)
    }

    fn speed_m_s(&self) -> f32 {
        self.speed_m_s
    }

    fn goal(&self) -> Option<(Vec3, Vec3)> {
        self.goal
    }
}
