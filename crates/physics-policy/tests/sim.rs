//! The rapier humanoid: joints hold, PD targets are reached, poses round-trip.
#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use glam::{Quat, Vec3};
use hsi_core::motion::{PHYS_PARENTS, PhysPose, PhysSkeleton};
use hsi_physics_policy::humanoid::{
    BODY_COUNT, DOF_COUNT, DOF_OFFSETS, HumanoidSpec, JOINT_BODIES, JointKind,
};
use hsi_physics_policy::sim::{BodyStates, HumanoidSim, SimConfig};
use hsi_physics_policy::state::hinge_angle;

fn separation(s: &BodyStates) -> f32 {
    let sk = PhysSkeleton::amp();
    (1..BODY_COUNT)
        .map(|b| {
            let p = PHYS_PARENTS[b] as usize;
            (s.position[p] + s.rotation[p] * sk.local_translation[b]).distance(s.position[b])
        })
        .fold(0.0, f32::max)
}

fn local(s: &BodyStates, b: usize, spec: &HumanoidSpec) -> Quat {
    let p = spec.bodies[b].parent.unwrap_or(0);
    s.rotation[p].inverse() * s.rotation[b]
}

#[test]
fn rest_targets_hold_the_body_up_and_the_joints_together() {
    let mut sim = HumanoidSim::new(HumanoidSpec::amp(), SimConfig::default());
    sim.set_pd_targets(&[0.0; DOF_COUNT]);
    let mut s = BodyStates::default();
    for _ in 0..60 {
        sim.step();
    }
    sim.read(&mut s);
    assert!(s.position[0].y > 0.8, "pelvis fell to {}", s.position[0].y);
    assert!(separation(&s) < 2e-3, "joint separation {}", separation(&s));
}

/// Over the first half second under rest targets: the largest foot rise above its rest height
/// and fall below it (m), and the largest foot turn (rad).
fn foot_chatter(config: SimConfig) -> (f32, f32, f32) {
    let mut sim = HumanoidSim::new(HumanoidSpec::amp(), config);
    sim.set_pd_targets(&[0.0; DOF_COUNT]);
    let mut s = BodyStates::default();
    sim.read(&mut s);
    let rest = [s.position[11].y, s.position[14].y];
    let (mut hop, mut sink, mut turn) = (0.0f32, 0.0f32, 0.0f32);
    for _ in 0..60 {
        sim.step();
        sim.read(&mut s);
        for (k, b) in [11, 14].into_iter().enumerate() {
            hop = hop.max(s.position[b].y - rest[k]);
            sink = sink.max(rest[k] - s.position[b].y);
            turn = turn.max(s.rotation[b].angle_between(Quat::IDENTITY));
        }
    }
    (hop, sink, turn)
}

#[test]
fn feet_rest_on_the_floor_without_chattering() {
    let (hop, sink, turn) = foot_chatter(SimConfig::default());
    assert!(hop < 0.002, "feet hop {hop} m");
    // rapier lets contacts penetrate up to 5 mm (its allowed linear error) before it pushes.
    assert!(sink < 0.006, "feet sink {sink} m");
    assert!(turn < 0.15, "feet turn {turn} rad");
    // rapier's default 4 substeps x 1 PGS iteration is what made them hop.
    let rapier_default = SimConfig {
        solver_iterations: 4,
        internal_iterations: 1,
        ..SimConfig::default()
    };
    let (hop1, _, _) = foot_chatter(rapier_default);
    assert!(hop1 > 0.015, "rapier's default: feet hop {hop1} m");
}

#[test]
fn pd_targets_are_reached_in_zero_gravity() {
    let spec = HumanoidSpec::amp();
    let config = SimConfig {
        gravity_m_s2: 0.0,
        ..SimConfig::default()
    };
    let mut sim = HumanoidSim::new(spec.clone(), config);
    let mut t = [0.0f32; DOF_COUNT];
    for (j, &b) in JOINT_BODIES.iter().enumerate() {
        let o = DOF_OFFSETS[j];
        match spec.bodies[b].joint {
            JointKind::Ball { .. } => t[o..o + 3].copy_from_slice(&[0.25, -0.2, 0.15]),
            JointKind::Hinge { limits_rad } => t[o] = 0.5 * (limits_rad[0] + limits_rad[1]),
            _ => {}
        }
    }
    sim.set_pd_targets(&t);
    let mut s = BodyStates::default();
    for _ in 0..240 {
        sim.step();
    }
    sim.read(&mut s);
    for (j, &b) in JOINT_BODIES.iter().enumerate() {
        let q = local(&s, b, &spec);
        let o = DOF_OFFSETS[j];
        let err = match spec.bodies[b].joint {
            JointKind::Ball { .. } => {
                let want = Quat::from_scaled_axis(Vec3::new(t[o], t[o + 1], t[o + 2]));
                want.angle_between(q)
            }
            _ => (hinge_angle(q) - t[o]).abs(),
        };
        assert!(
            err < 0.05,
            "joint {j} ({}) is {err} rad off its target",
            spec.bodies[b].name
        );
    }
}

#[test]
fn set_pose_then_read_gives_the_pose_back() {
    let spec = HumanoidSpec::amp();
    let mut sim = HumanoidSim::new(spec.clone(), SimConfig::default());
    let mut pose = PhysPose {
        root_translation: Vec3::new(1.0, 1.2, -2.0),
        rotations: [Quat::IDENTITY; BODY_COUNT],
    };
    for (b, r) in pose.rotations.iter_mut().enumerate() {
        *r = Quat::from_scaled_axis(Vec3::new(0.1 * b as f32, -0.05, 0.2).normalize() * 0.3);
    }
    sim.set_pose(&pose, None);
    let mut s = BodyStates::default();
    sim.read(&mut s);
    let want = PhysSkeleton::amp().positions(&pose);
    for b in 0..BODY_COUNT {
        assert!(s.position[b].distance(want[b]) < 1e-5, "body {b}");
        let q = if b == 0 {
            s.rotation[0]
        } else {
            local(&s, b, &spec)
        };
        assert!(q.angle_between(pose.rotations[b]) < 1e-3, "body {b}");
    }
}

#[test]
fn mass_and_layout_follow_the_mjcf() {
    let spec = HumanoidSpec::amp();
    assert_eq!(spec.bodies.len(), BODY_COUNT);
    assert!((spec.mass_kg() - 48.89).abs() < 0.05);
    // Limits arrive in hsi axes: the right hip's MJCF y range [-140, 60] is its x range.
    let JointKind::Ball { limits_rad } = spec.bodies[9].joint else {
        panic!("right thigh is a ball joint")
    };
    assert!((limits_rad[0][0].to_degrees() + 140.0).abs() < 1e-3);
}
