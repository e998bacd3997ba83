//! Root motion for clips authored in place (Mesh2Motion's loops), and the foot-skating
//! measure that checks it.
//!
//! A foot joint (ankle or toe) is *low* while it is within [`CONTACT_HEIGHT_M`] of its lowest
//! point in the clip, and *planted* while it is low and its horizontal speed in the world is
//! under [`CONTACT_SPEED_M_S`]. In an in-place clip a planted foot slides backwards under the
//! body; the root must move by minus that slide. The reconstruction takes, per frame step,
//! the low joints whose in-place motion is closest to the clip's typical stance motion (the
//! median over all low joints), moves the root by minus their mean motion, and then twice
//! keeps only the joints that this leaves slower than [`CONTACT_SPEED_M_S`] and re-solves, so
//! a foot rolling off its toe or touching down early does not drag the root. Steps with no
//! planted joint (a jog's flight) move at the mean planted velocity. Height and rotations
//! are the clip's own.

use super::MotionClip;
use crate::skeleton::{JOINT_COUNT, joint_index};
use glam::Vec3;

/// Height above the joint's lowest point in the clip under which a foot joint is low.
pub const CONTACT_HEIGHT_M: f32 = 0.03;
/// Horizontal speed under which a low foot joint is planted.
pub const CONTACT_SPEED_M_S: f32 = 0.3;

/// The foot joints whose contacts drive root motion: left ankle, left toe, right ankle,
/// right toe.
fn foot_joints() -> [usize; 4] {
    ["left_ankle", "left_foot", "right_ankle", "right_foot"].map(|n| joint_index(n).unwrap_or(0))
}

fn horizontal(v: Vec3) -> Vec3 {
    Vec3::new(v.x, 0.0, v.z)
}

/// Per frame, which of the four foot joints are low.
fn low_joints(positions: &[[Vec3; JOINT_COUNT]]) -> Vec<[bool; 4]> {
    let joints = foot_joints();
    let floor = joints.map(|j| {
        positions
            .iter()
            .map(|p| p[j].y)
            .fold(f32::INFINITY, f32::min)
    });
    positions
        .iter()
        .map(|p| {
            let mut c = [false; 4];
            for k in 0..4 {
                c[k] = p[joints[k]].y - floor[k] < CONTACT_HEIGHT_M;
            }
            c
        })
        .collect()
}

/// Per frame, which of the four foot joints (left ankle, left toe, right ankle, right toe)
/// are planted: low and slow (see the module docs).
pub fn foot_contacts(positions: &[[Vec3; JOINT_COUNT]], fps: f32) -> Vec<[bool; 4]> {
    let joints = foot_joints();
    let n = positions.len();
    let dt = 1.0 / fps.max(1e-3);
    let low = low_joints(positions);
    (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
            let span = ((b - a) as f32 * dt).max(dt);
            let mut c = low[f];
            for (k, &j) in joints.iter().enumerate() {
                let speed = horizontal(positions[b][j] - positions[a][j]).length() / span;
                c[k] &= speed < CONTACT_SPEED_M_S;
            }
            c
        })
        .collect()
}

/// What [`reconstruct_root_motion`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootMotion {
    /// Mean horizontal speed of the reconstructed root.
    pub speed_m_s: f32,
    /// Fraction of frame steps with at least one planted foot joint.
    pub planted_fraction: f32,
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

/// Adds horizontal root motion to an in-place clip so planted feet stay put (see the module
/// docs). Meant for clips without root motion: motion already in the clip is kept and the
/// reconstruction adds to it.
pub fn reconstruct_root_motion(clip: &mut MotionClip, rest: &[Vec3; JOINT_COUNT]) -> RootMotion {
    let n = clip.poses.len();
    if n < 2 {
        return RootMotion {
            speed_m_s: 0.0,
            planted_fraction: 0.0,
        };
    }
    let joints = foot_joints();
    let pos = clip.joint_positions(rest);
    let low = low_joints(&pos);
    // In-place motion of each joint low at both ends of a step.
    let moves: Vec<[Option<Vec3>; 4]> = (0..n - 1)
        .map(|f| {
            let mut m = [None; 4];
            for (k, &j) in joints.iter().enumerate() {
                if low[f][k] && low[f + 1][k] {
                    m[k] = Some(horizontal(pos[f + 1][j] - pos[f][j]));
                }
            }
            m
        })
        .collect();
    let all: Vec<Vec3> = moves.iter().flatten().flatten().copied().collect();
    let typical = Vec3::new(
        median(all.iter().map(|v| v.x).collect()),
        0.0,
        median(all.iter().map(|v| v.z).collect()),
    );
    let tolerance = CONTACT_SPEED_M_S / clip.fps.max(1e-3);
    let solve = |keep: &dyn Fn(Vec3, Vec3) -> bool, previous: &[Option<Vec3>]| {
        moves
            .iter()
            .zip(previous)
            .map(|(m, &step)| {
                let guess = step.unwrap_or(-typical);
                let kept: Vec<Vec3> = m
                    .iter()
                    .flatten()
                    .copied()
                    .filter(|&d| keep(d, guess))
                    .collect();
                (!kept.is_empty()).then(|| -kept.iter().sum::<Vec3>() / kept.len() as f32)
            })
            .collect::<Vec<Option<Vec3>>>()
    };
    // First pass: the low joints moving most like a stance foot.
    let mut steps = vec![None; n - 1];
    let best: Vec<Option<f32>> = moves
        .iter()
        .map(|m| {
            let d = m
                .iter()
                .flatten()
                .map(|d| (*d - typical).length())
                .fold(f32::INFINITY, f32::min);
            d.is_finite().then_some(d)
        })
        .collect();
    for f in 0..n - 1 {
        if let Some(d) = best[f] {
            let kept: Vec<Vec3> = moves[f]
                .iter()
                .flatten()
                .copied()
                .filter(|v| (*v - typical).length() <= d + tolerance)
                .collect();
            steps[f] = Some(-kept.iter().sum::<Vec3>() / kept.len() as f32);
        }
    }
    // Then keep only joints this leaves (nearly) still in the world.
    for _ in 0..2 {
        steps = solve(&|d, guess| (d + guess).length() < tolerance, &steps);
    }
    let planted: Vec<Vec3> = steps.iter().flatten().copied().collect();
    let mean = if planted.is_empty() {
        Vec3::ZERO
    } else {
        planted.iter().sum::<Vec3>() / planted.len() as f32
    };
    let mut offset = Vec3::ZERO;
    for f in 1..n {
        offset += steps[f - 1].unwrap_or(mean);
        clip.poses[f].root_translation += offset;
    }
    RootMotion {
        speed_m_s: offset.length() * clip.fps / (n - 1) as f32,
        planted_fraction: planted.len() as f32 / (n - 1) as f32,
    }
}

/// Foot skating of a clip: over every run of frames in which a foot joint stays planted, the
/// largest horizontal distance it moves from where the run began.
#[derive(Debug, Clone, PartialEq)]
pub struct FootSkating {
    /// Per stance run: (foot joint index, first frame, frames, drift in metres).
    pub runs: Vec<(usize, usize, usize, f32)>,
}

impl FootSkating {
    /// The worst run's drift, metres (0 with no runs).
    pub fn max_m(&self) -> f32 {
        self.runs.iter().map(|r| r.3).fold(0.0, f32::max)
    }
}

/// Measures [`FootSkating`] of `clip` posed on `rest`.
pub fn foot_skating(clip: &MotionClip, rest: &[Vec3; JOINT_COUNT]) -> FootSkating {
    let joints = foot_joints();
    let pos = clip.joint_positions(rest);
    let contacts = foot_contacts(&pos, clip.fps);
    let mut runs = Vec::new();
    for (k, &j) in joints.iter().enumerate() {
        let mut f = 0;
        while f < pos.len() {
            if !contacts[f][k] {
                f += 1;
                continue;
            }
            let start = f;
            let mut drift = 0.0f32;
            while f < pos.len() && contacts[f][k] {
                let d = pos[f][j] - pos[start][j];
                drift = drift.max(Vec3::new(d.x, 0.0, d.z).length());
                f += 1;
            }
            runs.push((j, start, f - start, drift));
        }
    }
    FootSkating { runs }
}
