//! The SAMP controller with the shipped models: Feed reproduces the state, steps are
//! deterministic per seed and diverse across seeds, batching does not change results,
//! predictions that are not finite are dropped, keyboard and goal modes move the character.
#![allow(clippy::unwrap_used)]

use hsi_core::glam::{Quat, Vec3};
use hsi_motionnet::controller::{
    Character, Command, ControllerConfig, Interaction, SampController,
};
use hsi_motionnet::features::layout::STATE_DIM;
use hsi_motionnet::features::state::StateFeatures;
use hsi_motionnet::features::voxel::InteractionCuboid;
use hsi_motionnet::runtime::SampModels;
use std::sync::Arc;

fn controller() -> SampController {
    SampController::new(SampModels::shipped(1).unwrap(), ControllerConfig::default())
}

fn walk(c: &mut Character) {
    c.command = Command::Move {
        direction: Vec3::new(1.0, 0.0, 1.0),
        run: false,
    };
}

#[test]
fn feed_of_a_spawned_character_reproduces_its_start_state() {
    let ctrl = controller();
    let start = StateFeatures::decode(&ctrl.models.start_state).unwrap();
    let c = ctrl.spawn(Vec3::new(2.0, 0.0, -1.0), Vec3::new(1.0, 0.0, 0.0), 0);
    let mut x = [0.0; STATE_DIM];
    c.feed(&mut x);
    let fed = StateFeatures::decode(&x).unwrap();
    for j in 0..22 {
        assert!(
            fed.joints[j].position.distance(start.joints[j].position) < 1e-4,
            "joint {j} position"
        );
        assert!(
            fed.joints[j].forward.distance(start.joints[j].forward) < 1e-3,
            "joint {j} forward"
        );
        assert!(
            fed.joints[j].up.distance(start.joints[j].up) < 1e-3,
            "joint {j} up"
        );
    }
    // Standing still: the whole trajectory sits at the root, facing forward.
    for k in 0..13 {
        assert!(fed.trajectory[k].position.length() < 1e-5);
        assert!((fed.trajectory[k].direction - hsi_core::glam::Vec2::Y).length() < 1e-5);
    }
}

fn run(ctrl: &mut SampController, seeds: &[u64], frames: usize) -> Vec<Character> {
    let mut cs: Vec<Character> = seeds
        .iter()
        .map(|&s| ctrl.spawn(Vec3::ZERO, Vec3::Z, s))
        .collect();
    for c in &mut cs {
        walk(c);
    }
    for _ in 0..frames {
        ctrl.step(&mut cs).unwrap();
    }
    cs
}

#[test]
fn same_seed_same_motion_other_seed_other_motion_and_batching_changes_nothing() {
    let mut ctrl = controller();
    let a = run(&mut ctrl, &[1], 90);
    let b = run(&mut ctrl, &[1], 90);
    assert_eq!(
        a[0].positions, b[0].positions,
        "same seed must give the same motion"
    );
    let c = run(&mut ctrl, &[2], 90);
    let d: f32 = (0..22)
        .map(|j| a[0].positions[j].distance(c[0].positions[j]))
        .sum();
    assert!(d > 1e-3, "different seeds gave the same motion");
    let batch = run(&mut ctrl, &[1, 2, 3], 90);
    for j in 0..22 {
        assert!(
            batch[0].positions[j].distance(a[0].positions[j]) < 1e-4,
            "batched joint {j}"
        );
        assert!(
            batch[1].positions[j].distance(c[0].positions[j]) < 1e-4,
            "batched joint {j}"
        );
    }
}

#[test]
fn a_prediction_that_is_not_finite_is_dropped() {
    let ctrl = controller();
    let mut c = ctrl.spawn(Vec3::ZERO, Vec3::Z, 0);
    let before = c.positions;
    let mut y = vec![0.0; STATE_DIM];
    y[5] = f32::NAN;
    assert!(!c.read(&y, &ControllerConfig::default().blend));
    assert_eq!(c.positions, before);
    assert!(!c.read(&y[..10], &ControllerConfig::default().blend));
}

#[test]
fn keyboard_walking_moves_along_the_direction_and_idle_stays() {
    let mut ctrl = controller();
    let mut cs = vec![
        ctrl.spawn(Vec3::ZERO, Vec3::Z, 3),
        ctrl.spawn(Vec3::new(5.0, 0.0, 0.0), Vec3::Z, 4),
    ];
    cs[0].command = Command::Move {
        direction: Vec3::X,
        run: false,
    };
    for _ in 0..150 {
        ctrl.step(&mut cs).unwrap();
    }
    let moved = cs[0].root.position;
    assert!(moved.x > 2.0, "5 s of walking along +X reached {moved}");
    assert!(
        moved.z.abs() < 0.5 * moved.x,
        "walked off the direction: {moved}"
    );
    assert!(cs[0].style()[1] > 0.5, "style {:?}", cs[0].style());
    let idle = cs[1].root.position - Vec3::new(5.0, 0.0, 0.0);
    assert!(idle.length() < 0.3, "an idle character drifted {idle}");
    assert!(cs.iter().all(|c| c.positions.iter().all(|p| p.is_finite())));
}

#[test]
fn goal_mode_approaches_a_seat() {
    let mut ctrl = controller();
    // A 0.5 m box seat, 0.45 m high, 3 m ahead.
    let center = Vec3::new(0.0, 0.225, 3.0);
    let size = Vec3::new(0.5, 0.45, 0.5);
    let cuboid = InteractionCuboid::new(center, Quat::IDENTITY, size, |p| {
        let q = (p - center).abs() - size * 0.5;
        q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
    });
    let mut c = ctrl.spawn(Vec3::ZERO, Vec3::Z, 5);
    let t = ctrl
        .interact(&mut c, Arc::new(cuboid), Interaction::Sit, None)
        .unwrap();
    assert!(t.goal_position.is_finite() && (t.goal_forward.length() - 1.0).abs() < 1e-4);
    let start = (c.pelvis() - t.goal_position).length();
    let mut cs = vec![c];
    for _ in 0..300 {
        ctrl.step(&mut cs).unwrap();
    }
    let end = (cs[0].pelvis() - t.goal_position).length();
    assert!(
        end < 0.5 * start,
        "10 s of goal mode: {start:.2} m -> {end:.2} m from the goal"
    );
}
