//! One rapier world holding the humanoid, the floor, static furniture, an optional dynamic
//! box and projectiles. PD control is rapier's joint motors in `ForceBased` mode, so the drive
//! is solved implicitly inside the constraint solver (PhysX drives are implicit too; explicit
//! PD torques at these gains would need a smaller step to stay stable on the 0.5 kg hands).

use crate::humanoid::{
    BODY_COUNT, DOF_COUNT, DOF_OFFSETS, Geom, HumanoidSpec, JOINT_BODIES, JointKind,
};
use glam::{Quat, Vec3};
use hsi_core::motion::PhysPose;
use rapier3d::prelude::*;

/// Physics rate.
pub const PHYSICS_DT_S: f32 = 1.0 / 120.0;

const GROUP_HUMANOID: Group = Group::GROUP_1;
const GROUP_WORLD: Group = Group::GROUP_2;
const GROUP_BOX: Group = Group::GROUP_3;
const GROUP_PROJECTILE: Group = Group::GROUP_4;

/// Gains of the training helper's upright torque (N m / rad, N m s / rad).
pub const ASSIST_KP: f32 = 1500.0;
pub const ASSIST_KD: f32 = 150.0;
pub const ASSIST_MAX_TORQUE: f32 = 400.0;

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Solver iterations (substeps) per physics step (rapier's default is 4). Each one rebuilds
    /// the joint rows, so at a fixed number of solve passes fewer substeps are cheaper.
    pub solver_iterations: usize,
    /// PGS iterations inside each solver iteration (rapier's default is 1). With rapier's 4 x 1
    /// a body standing under PD chatters: its feet hop 2.4 cm and turn 26 degrees within half
    /// a second. 4 x 2 (the setting until 2026-12-14) holds them within 0.4 mm and 8 degrees;
    /// the default 2 x 4 lets them settle 5 mm into the floor (rapier's allowed penetration),
    /// with no hop and under 4 degrees of turn, and steps 1.3x faster (`tests/sim.rs`,
    /// `docs/bench/interphys.txt`).
    pub internal_iterations: usize,
    /// Friction of every contact (MJCF: 1.0).
    pub friction: f32,
    /// Downward gravity, m/s^2 (tests switch it off).
    pub gravity_m_s2: f32,
}

impl SimConfig {
    /// Sets `world`'s step, gravity and solver iterations (shared with the benchmark's
    /// multibody baseline, so both run the same solver).
    pub fn apply(&self, world: &mut PhysicsWorld) {
        world.integration_parameters.dt = PHYSICS_DT_S;
        world.gravity = Vec3::new(0.0, -self.gravity_m_s2, 0.0);
        world.integration_parameters.num_solver_iterations = self.solver_iterations.max(1);
        world.integration_parameters.num_internal_pgs_iterations = self.internal_iterations.max(1);
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            solver_iterations: 2,
            internal_iterations: 4,
            friction: 1.0,
            gravity_m_s2: 9.81,
        }
    }
}

/// World-space state of the 15 bodies (body frames sit on the joints; `com` is each body's
/// centre of mass).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyStates {
    pub position: [Vec3; BODY_COUNT],
    pub rotation: [Quat; BODY_COUNT],
    pub linvel: [Vec3; BODY_COUNT],
    pub angvel: [Vec3; BODY_COUNT],
    pub com: [Vec3; BODY_COUNT],
}

impl Default for BodyStates {
    fn default() -> Self {
        BodyStates {
            position: [Vec3::ZERO; BODY_COUNT],
            rotation: [Quat::IDENTITY; BODY_COUNT],
            linvel: [Vec3::ZERO; BODY_COUNT],
            angvel: [Vec3::ZERO; BODY_COUNT],
            com: [Vec3::ZERO; BODY_COUNT],
        }
    }
}

/// A dynamic box (carry task).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxState {
    pub position: Vec3,
    pub rotation: Quat,
    pub linvel: Vec3,
    pub size_m: Vec3,
    pub mass_kg: f32,
}

/// The humanoid in its world.
pub struct HumanoidSim {
    pub spec: HumanoidSpec,
    world: PhysicsWorld,
    bodies: [RigidBodyHandle; BODY_COUNT],
    /// The joint above each body (none for the pelvis).
    joints: [Option<ImpulseJointHandle>; BODY_COUNT],
    furniture: Vec<ColliderHandle>,
    box_body: Option<(RigidBodyHandle, Vec3)>,
    projectiles: Vec<RigidBodyHandle>,
    friction: f32,
    /// The humanoid's weight (the helper carries a share of it), N.
    weight_n: f32,
}

fn rapier_pose(t: Vec3, r: Quat) -> Pose {
    Pose::from_parts(t, r)
}

/// The joint hanging `body` on its parent: ball joints with a `ForceBased` motor and limits
/// per axis, hinges about X, welds; anchors at the body origin. (The benchmark builds its
/// multibody baseline from the same joints.)
pub fn joint_for(body: &crate::humanoid::BodySpec) -> GenericJoint {
    let g = body.gains;
    match body.joint {
        JointKind::Ball { limits_rad } => {
            let mut j = SphericalJointBuilder::new()
                .local_anchor1(body.offset)
                .local_anchor2(Vec3::ZERO)
                .contacts_enabled(false);
            for (i, axis) in [JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ]
                .into_iter()
                .enumerate()
            {
                j = j
                    .motor_model(axis, MotorModel::ForceBased)
                    .motor_position(axis, 0.0, g.stiffness, g.damping)
                    .motor_max_force(axis, g.max_torque)
                    .limits(axis, limits_rad[i]);
            }
            j.build().into()
        }
        JointKind::Hinge { limits_rad } => RevoluteJointBuilder::new(Vec3::X)
            .local_anchor1(body.offset)
            .local_anchor2(Vec3::ZERO)
            .contacts_enabled(false)
            .motor_model(MotorModel::ForceBased)
            .motor_position(0.0, g.stiffness, g.damping)
            .motor_max_force(g.max_torque)
            .limits(limits_rad)
            .build()
            .into(),
        JointKind::Fixed | JointKind::Free => FixedJointBuilder::new()
            .local_anchor1(body.offset)
            .local_anchor2(Vec3::ZERO)
            .contacts_enabled(false)
            .build()
            .into(),
    }
}

/// The collider of one primitive (density and groups are the caller's).
pub fn geom_collider(g: &Geom) -> ColliderBuilder {
    match *g {
        Geom::Sphere { center, radius } => ColliderBuilder::ball(radius).translation(center),
        Geom::Capsule { a, b, radius } => ColliderBuilder::capsule_from_endpoints(a, b, radius),
        Geom::Cuboid {
            center,
            half_extents,
        } => ColliderBuilder::cuboid(half_extents.x, half_extents.y, half_extents.z)
            .translation(center),
    }
}

impl HumanoidSim {
    /// Builds the world with the humanoid standing at rest at the origin, facing +Z.
    pub fn new(spec: HumanoidSpec, config: SimConfig) -> HumanoidSim {
        let mut world = PhysicsWorld::new();
        config.apply(&mut world);
        world.insert_collider(
            // The floor: a thick slab with its top at y = 0.
            ColliderBuilder::cuboid(200.0, 1.0, 200.0)
                .translation(Vec3::new(0.0, -1.0, 0.0))
                .friction(config.friction)
                .collision_groups(InteractionGroups::new(
                    GROUP_WORLD,
                    GROUP_HUMANOID | GROUP_BOX | GROUP_PROJECTILE,
                    InteractionTestMode::And,
                )),
            None,
        );
        let mut bodies = [RigidBodyHandle::invalid(); BODY_COUNT];
        let mut joints = [None; BODY_COUNT];
        let rest = hsi_core::motion::PhysSkeleton::amp().rest_positions();
        let lift = Vec3::Y * spec.stand_height_m;
        for (b, body) in spec.bodies.iter().enumerate() {
            let rb = RigidBodyBuilder::dynamic()
                .translation(rest[b] + lift)
                .can_sleep(false)
                .build();
            let h = world.insert_body(rb);
            for (g, density) in &body.geoms {
                world.insert_collider(
                    geom_collider(g)
                        .density(*density)
                        .friction(config.friction)
                        .collision_groups(InteractionGroups::new(
                            GROUP_HUMANOID,
                            GROUP_WORLD | GROUP_BOX | GROUP_PROJECTILE,
                            InteractionTestMode::And,
                        )),
                    Some(h),
                );
            }
            bodies[b] = h;
            let Some(parent) = body.parent else { continue };
            let joint = joint_for(body);
            joints[b] = Some(world.insert_impulse_joint(bodies[parent], h, joint));
        }
        HumanoidSim {
            weight_n: 9.81 * spec.mass_kg(),
            spec,
            world,
            bodies,
            joints,
            furniture: Vec::new(),
            box_body: None,
            projectiles: Vec::new(),
            friction: config.friction,
        }
    }

    /// Sets the PD targets: per ball joint a relative rotation given as an exponential map, per
    /// hinge an angle (the layout of [`DOF_OFFSETS`]). Non-finite targets are treated as zero.
    pub fn set_pd_targets(&mut self, targets: &[f32; DOF_COUNT]) {
        for (j, &b) in JOINT_BODIES.iter().enumerate() {
            let Some(h) = self.joints[b] else { continue };
            let o = DOF_OFFSETS[j];
            let g = self.spec.bodies[b].gains;
            let Some(joint) = self.world.impulse_joints.get_mut(h, false) else {
                continue;
            };
            let finite = |x: f32| if x.is_finite() { x } else { 0.0 };
            match self.spec.bodies[b].joint {
                JointKind::Ball { .. } => {
                    let e = Vec3::new(
                        finite(targets[o]),
                        finite(targets[o + 1]),
                        finite(targets[o + 2]),
                    );
                    let mut q = Quat::from_scaled_axis(e);
                    if q.w < 0.0 {
                        q = -q;
                    }
                    // rapier's angular motor drives 2 asin(imag_i) of the relative rotation
                    // towards the target angle, per axis: matching all three imaginary parts
                    // (with w >= 0) matches the rotation.
                    for (i, axis) in [JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ]
                        .into_iter()
                        .enumerate()
                    {
                        let s = [q.x, q.y, q.z][i].clamp(-1.0, 1.0);
                        joint
                            .data
                            .set_motor_position(axis, 2.0 * s.asin(), g.stiffness, g.damping);
                    }
                }
                JointKind::Hinge { .. } => {
                    joint.data.set_motor_position(
                        JointAxis::AngX,
                        finite(targets[o]),
                        g.stiffness,
                        g.damping,
                    );
                }
                _ => {}
            }
        }
    }

    /// One physics step (1/120 s).
    pub fn step(&mut self) {
        self.world.step();
    }

    /// The training helper ("assist", faded to zero during training, never used at run time):
    /// an external torque on the pelvis that pulls its up axis toward +Y (while
    /// it is within 60 degrees of upright, at most 400 N m), and an upward force
    /// carrying up to `assist` x 60 % of the body weight while the pelvis is between 0.3 m and
    /// 0.95 m (full support 0.3 m below standing height, none above 0.95 m). Applied
    /// until changed; `assist = 0` removes it.
    pub fn set_assist(&mut self, assist: f32) {
        let weight_n = self.weight_n;
        let Some(rb) = self.world.bodies.get_mut(self.bodies[0]) else {
            return;
        };
        rb.reset_forces(false);
        rb.reset_torques(false);
        if assist <= 0.0 || !assist.is_finite() {
            return;
        }
        let up = *rb.rotation() * Vec3::Y;
        let axis = up.cross(Vec3::Y);
        // It balances an upright body; it does not lever a fallen one back up.
        if up.y > 0.5 {
            let tilt = axis.length().min(1.0).asin();
            let w = rb.angvel();
            let torque = axis.normalize_or_zero() * (assist * ASSIST_KP * tilt)
                - Vec3::new(w.x, 0.0, w.z) * (assist * ASSIST_KD);
            rb.add_torque(torque.clamp_length_max(ASSIST_MAX_TORQUE), true);
        }
        // Support fades in below the standing height, so it never lifts the body off the floor.
        let y = rb.translation().y;
        let support = ((0.95 - y) / 0.3).clamp(0.0, 1.0) * if y > 0.3 { 1.0 } else { 0.0 };
        rb.add_force(Vec3::Y * (assist * 0.6 * weight_n * support), true);
    }

    /// Reads the state of every body into `out`.
    pub fn read(&self, out: &mut BodyStates) {
        for (b, h) in self.bodies.iter().enumerate() {
            if let Some(rb) = self.world.bodies.get(*h) {
                out.position[b] = rb.translation();
                out.rotation[b] = *rb.rotation();
                out.linvel[b] = rb.linvel();
                out.angvel[b] = rb.angvel();
                out.com[b] = rb.center_of_mass();
            }
        }
    }

    /// Teleports the humanoid to `pose` (joint rotations relative to parents, pelvis position
    /// in the world) with the given root velocity; joint velocities from `prev` (a pose 1/`fps`
    /// earlier) when given, else zero. Used for reference state initialisation.
    pub fn set_pose(&mut self, pose: &PhysPose, prev: Option<(&PhysPose, f32)>) {
        let sk = hsi_core::motion::PhysSkeleton::amp();
        let pos = sk.positions(pose);
        let rot = pose.world_rotations();
        let (vel, ang) = match prev {
            Some((p, fps)) => {
                let pp = sk.positions(p);
                let pr = p.world_rotations();
                let mut v = [Vec3::ZERO; BODY_COUNT];
                let mut w = [Vec3::ZERO; BODY_COUNT];
                for b in 0..BODY_COUNT {
                    v[b] = (pos[b] - pp[b]) * fps;
                    let mut d = rot[b] * pr[b].inverse();
                    if d.w < 0.0 {
                        d = -d;
                    }
                    w[b] = d.to_scaled_axis() * fps;
                }
                (v, w)
            }
            None => ([Vec3::ZERO; BODY_COUNT], [Vec3::ZERO; BODY_COUNT]),
        };
        for b in 0..BODY_COUNT {
            if let Some(rb) = self.world.bodies.get_mut(self.bodies[b]) {
                rb.set_position(rapier_pose(pos[b], rot[b]), true);
                // Velocity of the body origin -> velocity of its centre of mass.
                let com_offset = rot[b] * rb.mass_properties().local_mprops.local_com;
                rb.set_linvel(vel[b] + ang[b].cross(com_offset), true);
                rb.set_angvel(ang[b], true);
            }
        }
        // Drop the solver's warm-start impulses from the old state.
        self.world
            .impulse_joints
            .iter_mut()
            .for_each(|(_, j)| j.impulses = Default::default());
    }

    /// Stands the humanoid at rest on the floor at `position` (horizontal), facing `yaw`
    /// (radians about +Y, 0 = +Z), at rest.
    pub fn stand_at(&mut self, position: Vec3, yaw: f32) {
        let mut p = PhysPose {
            root_translation: Vec3::new(position.x, self.spec.stand_height_m, position.z),
            rotations: [Quat::IDENTITY; BODY_COUNT],
        };
        p.rotations[0] = Quat::from_rotation_y(yaw);
        self.set_pose(&p, None);
    }

    /// Adds static furniture as a triangle-mesh collider (exact geometry; rapier's
    /// mesh-vs-primitive contacts).
    pub fn add_static_mesh(
        &mut self,
        vertices: Vec<Vec3>,
        indices: Vec<[u32; 3]>,
    ) -> Option<ColliderHandle> {
        let c = ColliderBuilder::trimesh(vertices, indices).ok()?;
        let h = self.world.insert_collider(
            c.friction(self.friction)
                .collision_groups(InteractionGroups::new(
                    GROUP_WORLD,
                    GROUP_HUMANOID | GROUP_BOX | GROUP_PROJECTILE,
                    InteractionTestMode::And,
                )),
            None,
        );
        self.furniture.push(h);
        Some(h)
    }

    /// The deepest overlap of a humanoid collider with furniture now, metres (0 when none).
    /// Poses set by [`HumanoidSim::set_pose`] count before any step (collider poses are taken
    /// from the bodies).
    pub fn furniture_penetration_m(&self) -> f32 {
        let mut deepest = 0.0f32;
        for h in &self.bodies {
            let Some(rb) = self.world.bodies.get(*h) else {
                continue;
            };
            for ch in rb.colliders() {
                let Some(c) = self.world.colliders.get(*ch) else {
                    continue;
                };
                let at = c
                    .position_wrt_parent()
                    .map_or(*rb.position(), |local| rb.position() * local);
                for fh in &self.furniture {
                    let Some(f) = self.world.colliders.get(*fh) else {
                        continue;
                    };
                    if let Ok(Some(k)) = rapier3d::parry::query::contact(
                        &at,
                        c.shape(),
                        f.position(),
                        f.shape(),
                        0.0,
                    ) {
                        deepest = deepest.max(-k.dist);
                    }
                }
            }
        }
        deepest
    }

    /// Removes every piece of furniture.
    pub fn clear_furniture(&mut self) {
        for h in self.furniture.drain(..) {
            self.world.remove_collider(h);
        }
    }

    /// Puts a dynamic box of full size `size_m` and `mass_kg` at `position` (replacing any box).
    pub fn set_box(&mut self, size_m: Vec3, mass_kg: f32, position: Vec3, rotation: Quat) {
        self.remove_box();
        let rb = RigidBodyBuilder::dynamic()
            .pose(rapier_pose(position, rotation))
            .can_sleep(false)
            .build();
        let h = self.world.insert_body(rb);
        let half = size_m * 0.5;
        let volume = size_m.x * size_m.y * size_m.z;
        self.world.insert_collider(
            ColliderBuilder::cuboid(half.x, half.y, half.z)
                .density(mass_kg / volume.max(1e-6))
                .friction(self.friction)
                .collision_groups(InteractionGroups::new(
                    GROUP_BOX,
                    GROUP_HUMANOID | GROUP_WORLD | GROUP_PROJECTILE,
                    InteractionTestMode::And,
                )),
            Some(h),
        );
        self.box_body = Some((h, size_m));
    }

    pub fn remove_box(&mut self) {
        if let Some((h, _)) = self.box_body.take() {
            self.world.remove_body_with_colliders(h, true);
        }
    }

    /// The box, when there is one.
    pub fn box_state(&self) -> Option<BoxState> {
        let (h, size_m) = self.box_body?;
        let rb = self.world.bodies.get(h)?;
        Some(BoxState {
            position: rb.translation(),
            rotation: *rb.rotation(),
            linvel: rb.linvel(),
            size_m,
            mass_kg: rb.mass(),
        })
    }

    /// Moves the box (perturbation: the object moved mid-task).
    pub fn move_box(&mut self, position: Vec3, rotation: Quat) {
        if let Some((h, _)) = self.box_body
            && let Some(rb) = self.world.bodies.get_mut(h)
        {
            rb.set_position(rapier_pose(position, rotation), true);
            rb.set_linvel(Vec3::ZERO, true);
            rb.set_angvel(Vec3::ZERO, true);
        }
    }

    /// Launches a ball of `mass_kg` from `from` with velocity `velocity` (perturbations).
    pub fn launch_projectile(&mut self, from: Vec3, velocity: Vec3, mass_kg: f32, radius_m: f32) {
        let rb = RigidBodyBuilder::dynamic()
            .translation(from)
            .linvel(velocity)
            .ccd_enabled(true)
            .build();
        let h = self.world.insert_body(rb);
        let volume = 4.0 / 3.0 * std::f32::consts::PI * radius_m.powi(3);
        self.world.insert_collider(
            ColliderBuilder::ball(radius_m)
                .density(mass_kg / volume)
                .collision_groups(InteractionGroups::new(
                    GROUP_PROJECTILE,
                    GROUP_HUMANOID | GROUP_WORLD | GROUP_BOX,
                    InteractionTestMode::And,
                )),
            Some(h),
        );
        self.projectiles.push(h);
    }

    pub fn clear_projectiles(&mut self) {
        for h in self.projectiles.drain(..) {
            self.world.remove_body_with_colliders(h, true);
        }
    }
}
