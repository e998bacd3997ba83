//! The 15-body, 28-DoF AMP humanoid as immutable data: bodies, collision geometry, masses
//! (densities), joints, limits and PD gains, all in hsi axes (Y up, +Z forward).
//!
//! Everything here is transcribed from `amp_humanoid.xml` (IsaacGymEnvs, BSD-3) with the axis
//! change of `hsi_core::motion::phys` (`x = y_mjcf`, `y = z_mjcf`, `z = x_mjcf`): an MJCF hinge
//! about its x axis (roll) is a rotation about hsi Z, y (pitch) about hsi X, z (yaw) about hsi Y.
//! Rest pose: every rotation identity, arms and legs straight down.
//!
//! The action layout is AMP's: joints in MJCF actuator order (abdomen, neck, right shoulder,
//! right elbow, left shoulder, left elbow, right hip, right knee, right ankle, left hip, left knee,
//! left ankle), three numbers per ball joint (an exponential map, hsi axes x, y, z), one per
//! hinge (its angle). See [`DOF_OFFSETS`].

use glam::Vec3;
use hsi_core::motion::{PHYS_BODY_NAMES, PHYS_PARENTS, PhysSkeleton};

/// Number of rigid bodies.
pub const BODY_COUNT: usize = 15;
/// Number of actuated degrees of freedom (the action size).
pub const DOF_COUNT: usize = 28;
/// Number of actuated joints (8 ball joints, 4 hinges).
pub const JOINT_COUNT: usize = 12;
/// Start of each actuated joint's slice in the action (AMP's `DOF_OFFSETS`).
pub const DOF_OFFSETS: [usize; JOINT_COUNT + 1] = [0, 3, 6, 9, 10, 13, 14, 17, 18, 21, 24, 25, 28];
/// The body each actuated joint moves (its child), in action order.
pub const JOINT_BODIES: [usize; JOINT_COUNT] = [1, 2, 3, 4, 6, 7, 9, 10, 11, 12, 13, 14];
/// Bodies whose positions are observed and which may touch the ground: hands and feet
/// (AMP's key bodies, in its order: right hand, left hand, right foot, left foot).
pub const KEY_BODIES: [usize; 4] = [5, 8, 11, 14];
/// The head body.
pub const HEAD: usize = 2;

/// A collision primitive in its body's frame (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Geom {
    Sphere { center: Vec3, radius: f32 },
    Capsule { a: Vec3, b: Vec3, radius: f32 },
    Cuboid { center: Vec3, half_extents: Vec3 },
}

impl Geom {
    /// Volume in cubic metres (mass = density x volume).
    pub fn volume_m3(&self) -> f32 {
        use std::f32::consts::PI;
        match *self {
            Geom::Sphere { radius, .. } => 4.0 / 3.0 * PI * radius.powi(3),
            Geom::Capsule { a, b, radius } => {
                PI * radius * radius * (a.distance(b) + 4.0 / 3.0 * radius)
            }
            Geom::Cuboid { half_extents, .. } => {
                8.0 * half_extents.x * half_extents.y * half_extents.z
            }
        }
    }
}

/// How a body hangs on its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// The root: free.
    Free,
    /// Welded (the hands).
    Fixed,
    /// Three rotational DoF; limits per hsi axis (x, y, z), radians.
    Ball { limits_rad: [[f32; 2]; 3] },
    /// One rotational DoF about hsi X (elbows and knees), radians.
    Hinge { limits_rad: [f32; 2] },
}

/// PD gains and the torque limit of one joint (per DoF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// N m / rad.
    pub stiffness: f32,
    /// N m s / rad.
    pub damping: f32,
    /// N m.
    pub max_torque: f32,
}

/// One rigid body.
#[derive(Debug, Clone, PartialEq)]
pub struct BodySpec {
    pub name: &'static str,
    pub parent: Option<usize>,
    /// Joint position in the parent's frame at rest.
    pub offset: Vec3,
    pub geoms: Vec<(Geom, f32)>,
    pub joint: JointKind,
    pub gains: Gains,
}

impl BodySpec {
    pub fn mass_kg(&self) -> f32 {
        self.geoms.iter().map(|(g, d)| g.volume_m3() * d).sum()
    }

    /// Centre of mass in the body frame.
    pub fn local_com(&self) -> Vec3 {
        let m = self.mass_kg().max(1e-9);
        self.geoms
            .iter()
            .map(|(g, d)| {
                let c = match *g {
                    Geom::Sphere { center, .. } | Geom::Cuboid { center, .. } => center,
                    Geom::Capsule { a, b, .. } => (a + b) * 0.5,
                };
                c * g.volume_m3() * d
            })
            .sum::<Vec3>()
            / m
    }
}

/// The whole humanoid.
#[derive(Debug, Clone, PartialEq)]
pub struct HumanoidSpec {
    pub bodies: Vec<BodySpec>,
    /// Pelvis height above the floor when standing at rest, metres.
    pub stand_height_m: f32,
}

fn v(x: f32, y: f32, z: f32) -> Vec3 {
    // MJCF (x forward, y left, z up) to hsi.
    Vec3::new(y, z, x)
}

fn deg(r: [f32; 2]) -> [f32; 2] {
    [r[0].to_radians(), r[1].to_radians()]
}

/// MJCF ranges (x, y, z hinges, degrees) as hsi (x, y, z) limits.
fn ball(mx: [f32; 2], my: [f32; 2], mz: [f32; 2]) -> JointKind {
    JointKind::Ball {
        limits_rad: [deg(my), deg(mz), deg(mx)],
    }
}

/// PD gains per joint type. The MJCF's own stiffness/damping (IsaacGymEnvs' PD gains) are used;
/// torque limits are the MJCF motor gears. Tuned here: see the crate README.
pub mod gains {
    use super::Gains;
    pub const ABDOMEN: Gains = Gains {
        stiffness: 600.0,
        damping: 60.0,
        max_torque: 125.0,
    };
    pub const NECK: Gains = Gains {
        stiffness: 50.0,
        damping: 5.0,
        max_torque: 20.0,
    };
    pub const SHOULDER: Gains = Gains {
        stiffness: 200.0,
        damping: 20.0,
        max_torque: 70.0,
    };
    pub const ELBOW: Gains = Gains {
        stiffness: 150.0,
        damping: 15.0,
        max_torque: 60.0,
    };
    pub const HIP: Gains = Gains {
        stiffness: 300.0,
        damping: 30.0,
        max_torque: 125.0,
    };
    pub const KNEE: Gains = Gains {
        stiffness: 300.0,
        damping: 30.0,
        max_torque: 100.0,
    };
    pub const ANKLE: Gains = Gains {
        stiffness: 200.0,
        damping: 20.0,
        max_torque: 50.0,
    };
    pub const NONE: Gains = Gains {
        stiffness: 0.0,
        damping: 0.0,
        max_torque: 0.0,
    };
}

impl HumanoidSpec {
    /// The AMP humanoid (48.9 kg).
    pub fn amp() -> HumanoidSpec {
        let sk = PhysSkeleton::amp();
        let off = |b: usize| sk.local_translation[b];
        let sphere = |x, y, z, r| Geom::Sphere {
            center: v(x, y, z),
            radius: r,
        };
        let capsule = |a: [f32; 3], b: [f32; 3], r| Geom::Capsule {
            a: v(a[0], a[1], a[2]),
            b: v(b[0], b[1], b[2]),
            radius: r,
        };
        let foot = Geom::Cuboid {
            center: v(0.045, 0.0, -0.0225),
            half_extents: v(0.0885, 0.045, 0.0275).abs(),
        };
        let mut bodies = Vec::with_capacity(BODY_COUNT);
        for b in 0..BODY_COUNT {
            let name = PHYS_BODY_NAMES[b];
            let parent = (PHYS_PARENTS[b] >= 0).then_some(PHYS_PARENTS[b] as usize);
            let right = name.starts_with("right");
            let (geoms, joint, g) = match name {
                "pelvis" => (
                    vec![
                        (sphere(0.0, 0.0, 0.07, 0.09), 2226.0),
                        (sphere(0.0, 0.0, 0.205, 0.07), 2226.0),
                    ],
                    JointKind::Free,
                    gains::NONE,
                ),
                "torso" => (
                    vec![
                        (sphere(0.0, 0.0, 0.12, 0.11), 1794.0),
                        (
                            capsule(
                                [-0.0060125, -0.0457775, 0.2287955],
                                [-0.016835, -0.128177, 0.2376182],
                                0.045,
                            ),
                            1100.0,
                        ),
                        (
                            capsule(
                                [-0.0060125, 0.0457775, 0.2287955],
                                [-0.016835, 0.128177, 0.2376182],
                                0.045,
                            ),
                            1100.0,
                        ),
                    ],
                    ball([-60.0, 60.0], [-60.0, 90.0], [-50.0, 50.0]),
                    gains::ABDOMEN,
                ),
                "head" => (
                    vec![(sphere(0.0, 0.0, 0.175, 0.095), 1081.0)],
                    ball([-50.0, 50.0], [-40.0, 60.0], [-45.0, 45.0]),
                    gains::NECK,
                ),
                n if n.ends_with("upper_arm") => (
                    vec![(capsule([0.0, 0.0, -0.05], [0.0, 0.0, -0.23], 0.045), 982.0)],
                    if right {
                        ball([-180.0, 45.0], [-180.0, 60.0], [-90.0, 90.0])
                    } else {
                        ball([-45.0, 180.0], [-180.0, 60.0], [-90.0, 90.0])
                    },
                    gains::SHOULDER,
                ),
                n if n.ends_with("lower_arm") => (
                    vec![(
                        capsule([0.0, 0.0, -0.0525], [0.0, 0.0, -0.1875], 0.04),
                        1056.0,
                    )],
                    JointKind::Hinge {
                        limits_rad: deg([-160.0, 0.0]),
                    },
                    gains::ELBOW,
                ),
                n if n.ends_with("hand") => (
                    vec![(sphere(0.0, 0.0, 0.0, 0.04), 1865.0)],
                    JointKind::Fixed,
                    gains::NONE,
                ),
                n if n.ends_with("thigh") => (
                    vec![(capsule([0.0, 0.0, -0.06], [0.0, 0.0, -0.36], 0.055), 1269.0)],
                    if right {
                        ball([-60.0, 15.0], [-140.0, 60.0], [-60.0, 35.0])
                    } else {
                        ball([-15.0, 60.0], [-140.0, 60.0], [-35.0, 60.0])
                    },
                    gains::HIP,
                ),
                n if n.ends_with("shin") => (
                    vec![(
                        capsule([0.0, 0.0, -0.045], [0.0, 0.0, -0.355], 0.05),
                        1014.0,
                    )],
                    JointKind::Hinge {
                        limits_rad: deg([0.0, 160.0]),
                    },
                    gains::KNEE,
                ),
                _ => (
                    vec![(foot, 1141.0)],
                    ball([-30.0, 30.0], [-55.0, 55.0], [-40.0, 40.0]),
                    gains::ANKLE,
                ),
            };
            bodies.push(BodySpec {
                name,
                parent,
                offset: off(b),
                geoms,
                joint,
                gains: g,
            });
        }
        HumanoidSpec {
            bodies,
            stand_height_m: hsi_core::motion::AMP_HIP_HEIGHT_M,
        }
    }

    pub fn mass_kg(&self) -> f32 {
        self.bodies.iter().map(BodySpec::mass_kg).sum()
    }

    /// PD target scale and offset per action entry (AMP's `_build_pd_action_offset_scale`): ball
    /// joints map `a` to an exponential map `scale * a` with scale = min(1.2 x the largest
    /// limit, pi); hinges map to `mid + 0.7 (high - low) a`.
    pub fn action_offset_scale(&self) -> ([f32; DOF_COUNT], [f32; DOF_COUNT]) {
        let mut offset = [0.0; DOF_COUNT];
        let mut scale = [0.0; DOF_COUNT];
        for (j, &b) in JOINT_BODIES.iter().enumerate() {
            let o = DOF_OFFSETS[j];
            match self.bodies[b].joint {
                JointKind::Ball { limits_rad } => {
                    let m = limits_rad
                        .iter()
                        .flatten()
                        .fold(0.0f32, |m, x| m.max(x.abs()));
                    let s = (1.2 * m).min(std::f32::consts::PI);
                    scale[o..o + 3].fill(s);
                }
                JointKind::Hinge {
                    limits_rad: [lo, hi],
                } => {
                    offset[o] = 0.5 * (lo + hi);
                    scale[o] = 0.7 * (hi - lo);
                }
                JointKind::Free | JointKind::Fixed => {}
            }
        }
        (offset, scale)
    }
}

/// The action whose PD targets are the joint rotations of `world_rotations` (body rotations
/// in the world, [`hsi_core::motion::PhysPose::world_rotations`]): the inverse of
/// [`pd_targets`], clamped to [-1, 1] per entry. Drives a reference pose through the PD
/// controllers alone (the tracking bootstrap's playback).
pub fn action_for_pose(
    spec: &HumanoidSpec,
    offset: &[f32; DOF_COUNT],
    scale: &[f32; DOF_COUNT],
    world_rotations: &[glam::Quat; BODY_COUNT],
    out: &mut [f32; DOF_COUNT],
) {
    for (j, &b) in JOINT_BODIES.iter().enumerate() {
        let o = DOF_OFFSETS[j];
        let parent = spec.bodies[b].parent.unwrap_or(0);
        let mut local = world_rotations[parent].inverse() * world_rotations[b];
        if local.w < 0.0 {
            local = -local;
        }
        match spec.bodies[b].joint {
            JointKind::Ball { .. } => {
                let e = local.to_scaled_axis();
                for i in 0..3 {
                    out[o + i] = (e[i] / scale[o + i]).clamp(-1.0, 1.0);
                }
            }
            JointKind::Hinge { .. } => {
                let a = crate::state::hinge_angle(local);
                out[o] = ((a - offset[o]) / scale[o]).clamp(-1.0, 1.0);
            }
            JointKind::Free | JointKind::Fixed => {}
        }
    }
}

/// PD targets `offset + scale * a` of an action (non-finite entries count as 0).
pub fn pd_targets(
    offset: &[f32; DOF_COUNT],
    scale: &[f32; DOF_COUNT],
    action: &[f32],
    out: &mut [f32; DOF_COUNT],
) {
    for ((t, &a), (o, s)) in out.iter_mut().zip(action).zip(offset.iter().zip(scale)) {
        *t = o + s * if a.is_finite() { a } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mass_matches_the_mjcf() {
        // MuJoCo reports 48.89 kg for amp_humanoid.xml.
        let m = HumanoidSpec::amp().mass_kg();
        assert!((m - 48.89).abs() < 0.05, "{m}");
    }

    #[test]
    fn action_for_pose_inverts_pd_targets() {
        let h = HumanoidSpec::amp();
        let (offset, scale) = h.action_offset_scale();
        let mut action = [0.0f32; DOF_COUNT];
        for (i, a) in action.iter_mut().enumerate() {
            *a = 0.6 * ((i as f32) * 0.37).sin();
        }
        let mut targets = [0.0; DOF_COUNT];
        pd_targets(&offset, &scale, &action, &mut targets);
        // World rotations of a chain whose local joint rotations are the targets.
        let mut world = [glam::Quat::IDENTITY; BODY_COUNT];
        for b in 1..BODY_COUNT {
            let j = JOINT_BODIES.iter().position(|&x| x == b);
            let local = match (j, h.bodies[b].joint) {
                (Some(j), JointKind::Ball { .. }) => {
                    let o = DOF_OFFSETS[j];
                    glam::Quat::from_scaled_axis(glam::Vec3::new(
                        targets[o],
                        targets[o + 1],
                        targets[o + 2],
                    ))
                }
                (Some(j), JointKind::Hinge { .. }) => {
                    glam::Quat::from_rotation_x(targets[DOF_OFFSETS[j]])
                }
                _ => glam::Quat::IDENTITY,
            };
            world[b] = world[h.bodies[b].parent.unwrap_or(0)] * local;
        }
        let mut back = [0.0; DOF_COUNT];
        action_for_pose(&h, &offset, &scale, &world, &mut back);
        for i in 0..DOF_COUNT {
            assert!(
                (back[i] - action[i]).abs() < 1e-4,
                "{i}: {} vs {}",
                back[i],
                action[i]
            );
        }
    }

    #[test]
    fn dof_layout_counts_28() {
        let h = HumanoidSpec::amp();
        let mut n = 0;
        for (j, &b) in JOINT_BODIES.iter().enumerate() {
            let d = match h.bodies[b].joint {
                JointKind::Ball { .. } => 3,
                JointKind::Hinge { .. } => 1,
                _ => panic!("joint {j} is not actuated"),
            };
            assert_eq!(DOF_OFFSETS[j], n);
            n += d;
        }
        assert_eq!(n, DOF_COUNT);
    }
}
