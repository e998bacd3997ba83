//! The 647-D state codec: exact round trips, SAMP's re-rooting, and the geometry it encodes.
#![allow(clippy::unwrap_used)]

use hsi_core::glam::{Quat, Vec3};
use hsi_core::motion::Pose;
use hsi_core::skeleton::{JOINT_COUNT, PARENTS};
use hsi_motionnet::features::layout::*;
use hsi_motionnet::features::*;

/// A plausible rest skeleton: each joint a little above/aside its parent.
fn rest() -> [Vec3; JOINT_COUNT] {
    let offsets: [Vec3; JOINT_COUNT] = [
        Vec3::new(0.0, 0.95, 0.0),
        Vec3::new(0.09, -0.08, 0.0),
        Vec3::new(0.0, -0.4, 0.0),
        Vec3::new(0.0, -0.4, -0.03),
        Vec3::new(0.0, -0.06, 0.12),
        Vec3::new(-0.09, -0.08, 0.0),
        Vec3::new(0.0, -0.4, 0.0),
        Vec3::new(0.0, -0.4, -0.03),
        Vec3::new(0.0, -0.06, 0.12),
        Vec3::new(0.0, 0.1, 0.0),
        Vec3::new(0.0, 0.13, 0.0),
        Vec3::new(0.0, 0.05, 0.0),
        Vec3::new(0.08, 0.1, 0.0),
        Vec3::new(0.1, 0.02, 0.0),
        Vec3::new(0.26, -0.05, 0.0),
        Vec3::new(0.25, -0.03, 0.0),
        Vec3::new(0.0, 0.15, 0.0),
        Vec3::new(0.0, 0.1, 0.02),
        Vec3::new(-0.08, 0.1, 0.0),
        Vec3::new(-0.1, 0.02, 0.0),
        Vec3::new(-0.26, -0.05, 0.0),
        Vec3::new(-0.25, -0.03, 0.0),
    ];
    let mut r = [Vec3::ZERO; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        r[j] = offsets[j]
            + if PARENTS[j] < 0 {
                Vec3::ZERO
            } else {
                r[PARENTS[j] as usize]
            };
    }
    r
}

/// A curving walk with swinging limbs and changing labels, far from the origin so that
/// rounding in world coordinates is exercised.
fn sequence(n: usize) -> Vec<CharacterFrame> {
    let rest = rest();
    (0..n)
        .map(|i| {
            let t = i as f32 / 30.0;
            let heading = 0.7 * t + 0.3 * (2.1 * t).sin();
            let mut pose = Pose {
                root_translation: Vec3::new(
                    4.0 + 1.1 * t.cos() * t,
                    0.02 * (9.0 * t).sin(),
                    -3.0 + 0.9 * t,
                ),
                ..Pose::default()
            };
            pose.rotations[0] =
                Quat::from_rotation_y(heading) * Quat::from_rotation_x(0.05 * (4.0 * t).sin());
            for (j, q) in pose.rotations.iter_mut().enumerate().skip(1) {
                let a = 0.4 * (3.0 * t + j as f32).sin();
                *q = Quat::from_euler(hsi_core::glam::EulerRot::XYZ, a, 0.3 * a, -0.2 * a);
            }
            let (positions, rotations) = world_joints(&rest, &pose);
            let w = (t / 4.0).clamp(0.0, 1.0);
            CharacterFrame {
                positions,
                rotations,
                style: [1.0 - w, w, 0.0, 0.0, 0.0],
                contacts: [
                    0.0,
                    0.0,
                    0.0,
                    (t * 2.0).sin().max(0.0),
                    (t * 2.0).cos().max(0.0),
                ],
                goal_position: Vec3::new(6.0, 0.45, 1.0 + 0.1 * t),
                goal_forward: Vec3::new((0.2 * t).sin(), 0.0, (0.2 * t).cos()),
                goal_action: [0.0, 1.0 - w, 0.0, w, 0.0],
            }
        })
        .collect()
}

#[test]
fn decode_encode_is_an_exact_round_trip() {
    let frames = sequence(120);
    let roots = roots_of(&frames, 0.0);
    let s = encode_state(&frames, &roots, 50, 30.0).unwrap();
    let mut x = [0.0; STATE_DIM];
    s.encode(&mut x);
    let back = StateFeatures::decode(&x).unwrap();
    assert_eq!(back, s);
    let mut x2 = [0.0; STATE_DIM];
    back.encode(&mut x2);
    assert_eq!(x.map(f32::to_bits), x2.map(f32::to_bits));
    assert!(StateFeatures::decode(&x[..646]).is_err());
}

#[test]
fn the_state_decodes_back_to_the_world_pose() {
    let frames = sequence(120);
    let roots = roots_of(&frames, 0.0);
    let i = 64;
    let s = encode_state(&frames, &roots, i, 30.0).unwrap();
    for j in 0..JOINT_COUNT {
        let world = roots[i].point_to_world(s.joints[j].position);
        assert!((world - frames[i].positions[j]).length() < 1e-5);
        let fwd = roots[i].vector_to_world(s.joints[j].forward);
        assert!((fwd - frames[i].rotations[j] * Vec3::Z).length() < 1e-5);
    }
    // The pivot key is the root itself; the pelvis sits over the root.
    let k = s.trajectory[PIVOT_KEY];
    assert!(k.position.length() < 1e-6 && (k.direction - hsi_core::glam::Vec2::Y).length() < 1e-6);
    assert!(s.joints[0].position.x.abs() < 1e-5 && s.joints[0].position.z.abs() < 1e-5);
    // Velocity is the finite difference of positions.
    let v = (frames[i].positions[3] - frames[i - 1].positions[3]) * 30.0;
    assert!((roots[i].vector_to_world(s.joints[3].velocity) - v).length() < 1e-4);
}

#[test]
fn rerooting_the_output_gives_the_next_input() {
    let frames = sequence(150);
    let roots = roots_of(&frames, 0.0);
    let mut worst = 0.0f32;
    for i in WINDOW_FRAMES..150 - WINDOW_FRAMES - 1 {
        let x = encode_state(&frames, &roots, i, 30.0).unwrap();
        let y = encode_output(&frames, &roots, i, 30.0).unwrap();
        let next = encode_state(&frames, &roots, i + 1, 30.0).unwrap();
        let got = reroot_output(&x, &y);
        let (mut a, mut b) = ([0.0; STATE_DIM], [0.0; STATE_DIM]);
        got.encode(&mut a);
        next.encode(&mut b);
        for d in 0..STATE_DIM {
            worst = worst.max((a[d] - b[d]).abs());
        }
    }
    assert!(worst <= 1e-5, "worst |re-rooted Y - next X| = {worst}");
    println!("worst |re-rooted Y - next X| = {worst:e}");
}

#[test]
fn frames_without_context_are_refused() {
    let frames = sequence(70);
    let roots = roots_of(&frames, 0.0);
    assert!(encode_state(&frames, &roots, 29, 30.0).is_err());
    assert!(encode_state(&frames, &roots, 30, 30.0).is_ok());
    assert!(encode_output(&frames, &roots, 39, 30.0).is_err());
    assert!(encode_state(&frames, &roots, 39, 30.0).is_ok());
}
