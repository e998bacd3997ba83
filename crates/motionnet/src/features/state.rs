//! MotionNet's 647-D state: built from world frames ([`encode_state`], [`encode_output`]),
//! read back into a structured view ([`StateFeatures::decode`]), and re-rooted from one frame
//! to the next ([`reroot_output`], what scheduled sampling and the runtime do with a
//! prediction).

use super::frame::{CharacterFrame, RootFrame};
use super::layout::*;
use crate::error::{MotionNetError, Result};
use hsi_core::glam::{Vec2, Vec3};
use hsi_core::skeleton::JOINT_COUNT;

/// One trajectory key: root position and direction (xz) and the style there.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrajectoryKey {
    pub position: Vec2,
    pub direction: Vec2,
    pub style: [f32; ACTION_COUNT],
}

/// One goal key: goal position and forward (3D) and the action there.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GoalKey {
    pub position: Vec3,
    pub forward: Vec3,
    pub action: [f32; ACTION_COUNT],
}

/// Per joint: position, forward axis, up axis, velocity (m/s), in the root frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointFeatures {
    pub position: Vec3,
    pub forward: Vec3,
    pub up: Vec3,
    pub velocity: Vec3,
}

/// The state, section by section (see [`super::layout::SECTIONS`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StateFeatures {
    pub joints: [JointFeatures; JOINT_COUNT],
    pub inverse_pose: [Vec3; JOINT_COUNT],
    pub trajectory: [TrajectoryKey; KEYS],
    pub contacts: [f32; 5],
    /// Root position and direction (xz) in the pivot goal's frame.
    pub inverse_trajectory: [(Vec2, Vec2); KEYS],
    pub goal: [GoalKey; KEYS],
}

fn xz(v: Vec3) -> Vec2 {
    Vec2::new(v.x, v.z)
}

fn put3(out: &mut [f32], at: &mut usize, v: Vec3) {
    out[*at..*at + 3].copy_from_slice(&v.to_array());
    *at += 3;
}

fn put2(out: &mut [f32], at: &mut usize, v: Vec2) {
    out[*at..*at + 2].copy_from_slice(&v.to_array());
    *at += 2;
}

fn put(out: &mut [f32], at: &mut usize, v: &[f32]) {
    out[*at..*at + v.len()].copy_from_slice(v);
    *at += v.len();
}

struct Reader<'a> {
    x: &'a [f32],
    at: usize,
}

impl Reader<'_> {
    fn v3(&mut self) -> Vec3 {
        let v = Vec3::from_slice(&self.x[self.at..self.at + 3]);
        self.at += 3;
        v
    }
    fn v2(&mut self) -> Vec2 {
        let v = Vec2::from_slice(&self.x[self.at..self.at + 2]);
        self.at += 2;
        v
    }
    fn arr<const N: usize>(&mut self) -> [f32; N] {
        let mut a = [0.0; N];
        a.copy_from_slice(&self.x[self.at..self.at + N]);
        self.at += N;
        a
    }
}

impl StateFeatures {
    /// Writes the flat 647-D vector.
    pub fn encode(&self, out: &mut [f32; STATE_DIM]) {
        let mut at = 0;
        for j in &self.joints {
            for v in [j.position, j.forward, j.up, j.velocity] {
                put3(out, &mut at, v);
            }
        }
        for p in &self.inverse_pose {
            put3(out, &mut at, *p);
        }
        for k in &self.trajectory {
            put2(out, &mut at, k.position);
            put2(out, &mut at, k.direction);
            put(out, &mut at, &k.style);
        }
        put(out, &mut at, &self.contacts);
        for (p, d) in &self.inverse_trajectory {
            put2(out, &mut at, *p);
            put2(out, &mut at, *d);
        }
        for g in &self.goal {
            put3(out, &mut at, g.position);
            put3(out, &mut at, g.forward);
            put(out, &mut at, &g.action);
        }
        debug_assert_eq!(at, STATE_DIM);
    }

    /// Reads a flat vector of exactly [`STATE_DIM`] values.
    pub fn decode(x: &[f32]) -> Result<StateFeatures> {
        if x.len() != STATE_DIM {
            return Err(MotionNetError::Shape {
                what: "state".into(),
                expected: STATE_DIM,
                got: x.len(),
            });
        }
        let mut r = Reader { x, at: 0 };
        let mut s = StateFeatures::default();
        for j in &mut s.joints {
            *j = JointFeatures {
                position: r.v3(),
                forward: r.v3(),
                up: r.v3(),
                velocity: r.v3(),
            };
        }
        for p in &mut s.inverse_pose {
            *p = r.v3();
        }
        for k in &mut s.trajectory {
            *k = TrajectoryKey {
                position: r.v2(),
                direction: r.v2(),
                style: r.arr(),
            };
        }
        s.contacts = r.arr();
        for k in &mut s.inverse_trajectory {
            *k = (r.v2(), r.v2());
        }
        for g in &mut s.goal {
            *g = GoalKey {
                position: r.v3(),
                forward: r.v3(),
                action: r.arr(),
            };
        }
        Ok(s)
    }

    /// The root frame of the last trajectory key (+1 s), in this state's root frame.
    pub fn trajectory_end(&self) -> RootFrame {
        let k = &self.trajectory[KEYS - 1];
        RootFrame::from_xz(k.position, k.direction)
    }

    /// The pivot goal's frame (position and forward of key 6), in this state's root frame.
    pub fn pivot_goal(&self) -> RootFrame {
        let g = &self.goal[PIVOT_KEY];
        RootFrame::new(g.position, g.forward)
    }

    /// Joint positions in this state's root frame.
    pub fn joint_positions(&self) -> [Vec3; JOINT_COUNT] {
        self.joints.map(|j| j.position)
    }
}

/// Frames a sequence needs around frame `i` for [`encode_state`]: `i` in
/// `WINDOW_FRAMES..n - WINDOW_FRAMES`.
pub fn encodable(n: usize, i: usize) -> bool {
    i >= WINDOW_FRAMES && i + WINDOW_FRAMES < n
}

fn check_window(n: usize, content: usize, reference: usize) -> Result<()> {
    if content < 1 || !encodable(n, content) || !encodable(n, reference) {
        return Err(MotionNetError::Window {
            frame: content.max(reference),
            frames: n,
            needed: WINDOW_FRAMES,
        });
    }
    Ok(())
}

/// The features of frame `content` expressed in the frames of frame `reference`: its root,
/// its trajectory end (+1 s) and its pivot goal. `roots[i]` must be frame `i`'s root.
fn features(
    frames: &[CharacterFrame],
    roots: &[RootFrame],
    content: usize,
    reference: usize,
    fps: f32,
) -> Result<StateFeatures> {
    check_window(frames.len().min(roots.len()), content, reference)?;
    let root = roots[reference];
    let end = roots[reference + WINDOW_FRAMES];
    let gr = &frames[reference];
    let goal_frame = RootFrame::new(gr.goal_position, gr.goal_forward);
    let f = &frames[content];
    let prev = &frames[content - 1];
    let mut s = StateFeatures::default();
    for j in 0..JOINT_COUNT {
        let q = f.rotations[j];
        s.joints[j] = JointFeatures {
            position: root.point_to_local(f.positions[j]),
            forward: root.vector_to_local(q * Vec3::Z),
            up: root.vector_to_local(q * Vec3::Y),
            velocity: root.vector_to_local((f.positions[j] - prev.positions[j]) * fps),
        };
        s.inverse_pose[j] = end.point_to_local(f.positions[j]);
    }
    for k in 0..KEYS {
        let t = content + k * KEY_STEP_FRAMES - WINDOW_FRAMES;
        let r = roots[t];
        s.trajectory[k] = TrajectoryKey {
            position: xz(root.point_to_local(r.position)),
            direction: xz(root.vector_to_local(r.forward)),
            style: frames[t].style,
        };
        s.inverse_trajectory[k] = (
            xz(goal_frame.point_to_local(r.position)),
            xz(goal_frame.vector_to_local(r.forward)),
        );
        let g = &frames[t];
        s.goal[k] = GoalKey {
            position: root.point_to_local(g.goal_position),
            forward: root.vector_to_local(g.goal_forward),
            action: g.goal_action,
        };
    }
    s.contacts = f.contacts;
    Ok(s)
}

/// The roots of a sequence (floor at `floor_y`).
pub fn roots_of(frames: &[CharacterFrame], floor_y: f32) -> Vec<RootFrame> {
    frames
        .iter()
        .map(|f| RootFrame::from_joints(&f.positions, floor_y))
        .collect()
}

/// MotionNet's input X for frame `i`.
pub fn encode_state(
    frames: &[CharacterFrame],
    roots: &[RootFrame],
    i: usize,
    fps: f32,
) -> Result<StateFeatures> {
    features(frames, roots, i, i, fps)
}

/// MotionNet's target Y for frame `i`: frame `i + 1` in frame `i`'s root, trajectory-end and
/// goal frames (so the network predicts a change, not an absolute placement).
pub fn encode_output(
    frames: &[CharacterFrame],
    roots: &[RootFrame],
    i: usize,
    fps: f32,
) -> Result<StateFeatures> {
    features(frames, roots, i + 1, i, fps)
}

/// Re-expresses an output `y` (frame i + 1 in frame i's frames, as [`encode_output`]) in its
/// own frames, giving the next input: the new root comes from `y`'s hips and shoulders, the
/// new trajectory end and goal from `y`'s own keys, the old ones from the current input `x`.
pub fn reroot_output(x: &StateFeatures, y: &StateFeatures) -> StateFeatures {
    let root = RootFrame::from_joints(&y.joint_positions(), 0.0);
    let (old_end, new_end) = (x.trajectory_end(), y.trajectory_end());
    let (old_goal, new_goal) = (x.pivot_goal(), y.pivot_goal());
    let mut out = *y;
    for (o, j) in out.joints.iter_mut().zip(&y.joints) {
        *o = JointFeatures {
            position: root.point_to_local(j.position),
            forward: root.vector_to_local(j.forward),
            up: root.vector_to_local(j.up),
            velocity: root.vector_to_local(j.velocity),
        };
    }
    for p in &mut out.inverse_pose {
        *p = new_end.point_to_local(old_end.point_to_world(*p));
    }
    let flat = |v: Vec2| Vec3::new(v.x, 0.0, v.y);
    for k in &mut out.trajectory {
        k.position = xz(root.point_to_local(flat(k.position)));
        k.direction = xz(root.vector_to_local(flat(k.direction)));
    }
    for (p, d) in &mut out.inverse_trajectory {
        let wp = old_goal.point_to_world(flat(*p));
        let wd = old_goal.vector_to_world(flat(*d));
        *p = xz(new_goal.point_to_local(wp));
        *d = xz(new_goal.vector_to_local(wd));
    }
    for g in &mut out.goal {
        g.position = root.point_to_local(g.position);
        g.forward = root.vector_to_local(g.forward);
    }
    out
}
