//! `cargo bench -p hsi-physics-policy --bench humanoid`: humanoid physics steps per second on
//! one core at 120 Hz, the humanoid under random PD targets (new every 4 steps, as a 30 Hz
//! policy would), against the baseline measured in the same run: the same bodies, gains, limits
//! and solver settings on rapier's reduced-coordinate multibody joints. Also the earlier and
//! rapier's default solver settings, which chatter more or cost more. Also the full
//! environment (observation, reward, termination) per control step. Target: >= 20k steps/s.
//! Prints a table and writes `target/bench-interphys.json`.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use glam::Vec3;
use hsi_physics_policy::humanoid::{DOF_COUNT, DOF_OFFSETS, HumanoidSpec, JOINT_BODIES, JointKind};
use hsi_physics_policy::reference::ReferenceMotion;
use hsi_physics_policy::sim::{HumanoidSim, SimConfig, geom_collider, joint_for};
use hsi_physics_policy::{EnvConfig, TaskKind, VecEnv};
use rand::{Rng, SeedableRng};
use rapier3d::prelude::*;
use std::sync::Arc;
use std::time::Instant;

fn targets(rng: &mut impl Rng, off: &[f32; DOF_COUNT], sc: &[f32; DOF_COUNT]) -> [f32; DOF_COUNT] {
    let mut t = [0.0; DOF_COUNT];
    for k in 0..DOF_COUNT {
        t[k] = off[k] + sc[k] * rng.random_range(-0.5..0.5f32);
    }
    t
}

/// Physics steps per second of our impulse-joint humanoid, over `steps` steps.
fn impulse(steps: usize, config: SimConfig) -> f64 {
    let spec = HumanoidSpec::amp();
    let (off, sc) = spec.action_offset_scale();
    let mut sim = HumanoidSim::new(spec, config);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let t0 = Instant::now();
    for i in 0..steps {
        if i % 4 == 0 {
            sim.set_pd_targets(&targets(&mut rng, &off, &sc));
        }
        sim.step();
    }
    steps as f64 / t0.elapsed().as_secs_f64()
}

/// The baseline: the same humanoid on multibody joints (PD as motors on each DoF).
fn multibody(steps: usize, config: SimConfig) -> f64 {
    let spec = HumanoidSpec::amp();
    let (off, sc) = spec.action_offset_scale();
    let mut world = PhysicsWorld::new();
    config.apply(&mut world);
    world.insert_collider(
        ColliderBuilder::cuboid(200.0, 1.0, 200.0).translation(Vec3::new(0.0, -1.0, 0.0)),
        None,
    );
    let rest = hsi_core::motion::PhysSkeleton::amp().rest_positions();
    let mut bodies = Vec::new();
    let mut joints = vec![None; spec.bodies.len()];
    let none = InteractionGroups::new(Group::GROUP_1, Group::GROUP_2, InteractionTestMode::And);
    for (b, body) in spec.bodies.iter().enumerate() {
        let h = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(rest[b] + Vec3::Y * spec.stand_height_m)
                .can_sleep(false),
        );
        for (g, d) in &body.geoms {
            world.insert_collider(geom_collider(g).density(*d).collision_groups(none), Some(h));
        }
        bodies.push(h);
        let Some(p) = body.parent else { continue };
        let joint = joint_for(body);
        joints[b] = world.insert_multibody_joint(bodies[p], h, joint);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let t0 = Instant::now();
    for i in 0..steps {
        if i % 4 == 0 {
            let t = targets(&mut rng, &off, &sc);
            for (j, &b) in JOINT_BODIES.iter().enumerate() {
                let Some(h) = joints[b] else { continue };
                let Some((mb, link)) = world.multibody_joints.get_mut(h) else {
                    continue;
                };
                let Some(l) = mb.link_mut(link) else { continue };
                let o = DOF_OFFSETS[j];
                let g = spec.bodies[b].gains;
                match spec.bodies[b].joint {
                    JointKind::Ball { .. } => {
                        for (k, axis) in [JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ]
                            .into_iter()
                            .enumerate()
                        {
                            l.joint
                                .data
                                .set_motor_position(axis, t[o + k], g.stiffness, g.damping);
                        }
                    }
                    _ => {
                        l.joint.data.set_motor_position(
                            JointAxis::AngX,
                            t[o],
                            g.stiffness,
                            g.damping,
                        );
                    }
                }
            }
        }
        world.step();
    }
    steps as f64 / t0.elapsed().as_secs_f64()
}

/// Control steps per second of a VecEnv on one thread (observation, reward, termination,
/// resets included), random actions; `lying`: every episode starts lying on the bed (lie), as
/// the lie run's interaction starts do (a body on a mattress has many more contacts).
fn env_control(task: TaskKind, n: usize, steps: usize, lying: bool) -> f64 {
    let r = Arc::new(ReferenceMotion::shipped().unwrap());
    let mut c = EnvConfig::new(task, 0);
    if lying {
        c.interaction_start_probability = 1.0;
    }
    let mut v = VecEnv::new(&c, n, 1, r).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let a: Vec<Vec<f32>> = (0..64)
        .map(|_| {
            (0..n * DOF_COUNT)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect()
        })
        .collect();
    let t0 = Instant::now();
    for i in 0..steps {
        v.step(&a[i % 64]).unwrap();
    }
    (steps * n) as f64 / t0.elapsed().as_secs_f64()
}

fn best(f: impl Fn() -> f64, repeats: usize) -> f64 {
    (0..repeats).map(|_| f()).fold(0.0, f64::max)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let steps = if quick { 1200 } else { 12_000 };
    let reps = if quick { 1 } else { 3 };
    let config = SimConfig::default();
    let solver = |c: SimConfig| {
        format!(
            "{} substeps x {} PGS iteration{}",
            c.solver_iterations,
            c.internal_iterations,
            if c.internal_iterations == 1 { "" } else { "s" }
        )
    };
    let previous = SimConfig {
        solver_iterations: 4,
        internal_iterations: 2,
        ..config
    };
    let rapier_default = SimConfig {
        solver_iterations: 4,
        internal_iterations: 1,
        ..config
    };
    let imp = best(|| impulse(steps, config), reps);
    let imp_prev = best(|| impulse(steps, previous), reps);
    let imp_rapier = best(|| impulse(steps, rapier_default), reps);
    let mb = best(|| multibody(steps / 10, config), reps);
    let sit = best(|| env_control(TaskKind::Sit, 16, steps / 40, false), reps);
    let lie = best(|| env_control(TaskKind::Lie, 16, steps / 40, false), reps);
    let lying = best(|| env_control(TaskKind::Lie, 16, steps / 40, true), reps);
    let carry = best(|| env_control(TaskKind::Carry, 16, steps / 40, false), reps);
    println!("humanoid physics steps per second, one core, 120 Hz, random PD targets");
    println!("| variant | steps/s | ratio |");
    println!("|---|---|---|");
    println!(
        "| impulse joints + motors (hsi, {}) | {imp:.0} | {:.1}x |",
        solver(config),
        imp / mb
    );
    println!(
        "| impulse joints + motors, {} (hsi until 2026-12-14) | {imp_prev:.0} | {:.1}x |",
        solver(previous),
        imp_prev / mb
    );
    println!(
        "| impulse joints + motors, {} (rapier's default; feet chatter) | {imp_rapier:.0} | {:.1}x |",
        solver(rapier_default),
        imp_rapier / mb
    );
    println!(
        "| multibody joints + motors, {} (baseline) | {mb:.0} | 1.0x |",
        solver(config)
    );
    println!(
        "environment control steps per second (1/30 s each, 4 physics steps, obs + reward), one thread, 16 envs:"
    );
    println!(
        "| sit | {sit:.0} control steps/s = {:.0} physics steps/s |",
        4.0 * sit
    );
    println!(
        "| lie | {lie:.0} control steps/s = {:.0} physics steps/s |",
        4.0 * lie
    );
    println!(
        "| lie, every episode starting lying on the bed | {lying:.0} control steps/s = {:.0} physics steps/s |",
        4.0 * lying
    );
    println!(
        "| carry | {carry:.0} control steps/s = {:.0} physics steps/s |",
        4.0 * carry
    );
    let json = serde_json::json!({
        "impulse_steps_per_s": imp, "impulse_4x2_steps_per_s": imp_prev,
        "impulse_rapier_default_steps_per_s": imp_rapier,
        "solver_iterations": config.solver_iterations,
        "internal_pgs_iterations": config.internal_iterations,
        "multibody_steps_per_s": mb, "ratio": imp / mb,
        "env_sit_control_steps_per_s": sit, "env_lie_control_steps_per_s": lie,
        "env_lie_lying_starts_control_steps_per_s": lying, "env_carry_control_steps_per_s": carry,
    });
    let out =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-interphys.json");
    if std::fs::write(&out, json.to_string()).is_ok() {
        println!("wrote {}", out.display());
    }
}
