//! Reference motion on the physics humanoid: reference state initialisation (RSI) and the
//! discriminator's demonstrations. Clips come from the canonical skeleton (the shipped SAMP
//! source pack `assets/motions/samp_source.json`, mapped with `hsi_core::motion::PhysMapping`)
//! or straight from AMP `.npy` files.

use crate::error::{PolicyError, Result};
use glam::{Quat, Vec3};
use hsi_core::motion::{MotionClip, PhysClip, PhysMapping, PhysPose, PhysSkeleton};
use rand::Rng;

/// One clip on the physics humanoid, 30 fps or as loaded.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceClip {
    pub name: String,
    pub fps: f32,
    pub poses: Vec<PhysPose>,
}

/// A set of clips to initialise from.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReferenceMotion {
    pub clips: Vec<ReferenceClip>,
}

/// Faster pelvis motion between two frames is a discontinuity, not motion (m/s).
pub const MAX_ROOT_SPEED_M_S: f32 = 12.0;

/// A frame and the one before it (for velocities).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceState {
    pub pose: PhysPose,
    pub prev: PhysPose,
    pub fps: f32,
}

impl ReferenceMotion {
    /// Splits clips where the pelvis jumps faster than [`MAX_ROOT_SPEED_M_S`] between frames
    /// (a loop's wrap-around, a cut) and drops pieces shorter than three frames.
    fn split_jumps(self) -> ReferenceMotion {
        let mut clips = Vec::new();
        for c in self.clips {
            let mut pieces: Vec<Vec<PhysPose>> = vec![Vec::new()];
            for p in c.poses {
                let jump = pieces.last().and_then(|v| v.last()).is_some_and(|last| {
                    last.root_translation.distance(p.root_translation) * c.fps > MAX_ROOT_SPEED_M_S
                });
                if jump {
                    pieces.push(Vec::new());
                }
                if let Some(v) = pieces.last_mut() {
                    v.push(p);
                }
            }
            for (part, poses) in pieces.into_iter().enumerate() {
                let name = if part == 0 {
                    c.name.clone()
                } else {
                    format!("{}_{part}", c.name)
                };
                clips.push(ReferenceClip {
                    name,
                    fps: c.fps,
                    poses,
                });
            }
        }
        clips.retain(|c| c.poses.len() >= 3);
        ReferenceMotion { clips }
    }

    /// Maps canonical clips onto the physics humanoid; `rest` are the clips' rest joints with
    /// the soles at `ground_y`.
    pub fn from_canonical(
        clips: &[MotionClip],
        rest: &[Vec3; hsi_core::skeleton::JOINT_COUNT],
        ground_y: f32,
    ) -> ReferenceMotion {
        let map = PhysMapping::new(&PhysSkeleton::amp(), rest, ground_y);
        ReferenceMotion::of(clips.iter().map(|c| ReferenceClip {
            name: c.name.clone(),
            fps: c.fps,
            poses: c.poses.iter().map(|p| map.phys_from_canonical(p)).collect(),
        }))
    }

    /// AMP clips.
    pub fn from_phys(clips: Vec<PhysClip>) -> ReferenceMotion {
        ReferenceMotion::of(clips.into_iter().map(|c| ReferenceClip {
            name: c.name,
            fps: c.fps,
            poses: c.poses,
        }))
    }

    /// The clips, split at jumps.
    fn of(clips: impl Iterator<Item = ReferenceClip>) -> ReferenceMotion {
        ReferenceMotion {
            clips: clips.collect(),
        }
        .split_jumps()
    }

    /// The shipped SAMP source pack on the shipped body's mean shape.
    pub fn shipped() -> Result<ReferenceMotion> {
        let clips: Vec<MotionClip> = serde_json::from_str(SHIPPED_PACK)
            .map_err(|e| PolicyError::Reference(format!("samp_source.json: {e}")))?;
        let path = hsi_core::body::BodyModel::default_path();
        let model = hsi_core::body::BodyModel::load(&path)?;
        let mut shape = hsi_core::body::BodyShape::default();
        model.shape(&[], &mut shape)?;
        Ok(ReferenceMotion::from_canonical(
            &clips,
            &shape.rest_joints,
            shape.ground_y(),
        ))
    }

    /// The clips whose names start with one of `prefixes`.
    pub fn only(&self, prefixes: &[&str]) -> ReferenceMotion {
        ReferenceMotion {
            clips: self
                .clips
                .iter()
                .filter(|c| prefixes.iter().any(|p| c.name.starts_with(p)))
                .cloned()
                .collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.clips.is_empty()
    }

    /// A random frame (not the first) of a random clip, moved so the pelvis stands over
    /// `origin` (horizontally) and turned so the pelvis heading is `yaw` (see
    /// [`ClipAtStart`]; its [`ClipAtStart::state`] at 0 is the start).
    pub fn sample(&self, rng: &mut impl Rng, origin: Vec3, yaw: f32) -> Option<ClipAtStart> {
        if self.clips.is_empty() {
            return None;
        }
        let clip = rng.random_range(0..self.clips.len());
        let c = &self.clips[clip];
        let f = rng.random_range(1..c.poses.len());
        let pose = c.poses[f];
        let cycle = c.is_cycle();
        let lap = match (c.poses.first(), c.poses.last()) {
            (Some(a), Some(b)) if cycle => b.root_translation - a.root_translation,
            _ => Vec3::ZERO,
        };
        let lap_m = Vec3::new(lap.x, 0.0, lap.z);
        let seconds = (c.poses.len() - 1) as f32 / c.fps;
        Some(ClipAtStart {
            clip,
            start_frame: f,
            cycle,
            travel_m_s: lap_m.length() / seconds,
            lap_m,
            turn: Quat::from_rotation_y(yaw - crate::state::heading(pose.rotations[0])),
            origin: Vec3::new(origin.x, 0.0, origin.z),
            from: Vec3::new(pose.root_translation.x, 0.0, pose.root_translation.z),
        })
    }

    /// A random frame (not the first) of a random clip, placed on an object (see
    /// [`ClipOnObject`]; its [`ClipOnObject::state`] at 0 is the start, later steps the
    /// tracking reward's reference).
    pub fn sample_on_object(
        &self,
        rng: &mut impl Rng,
        pelvis: Vec3,
        direction: Vec3,
    ) -> Option<ClipOnObject> {
        if self.clips.is_empty() {
            return None;
        }
        let clip = rng.random_range(0..self.clips.len());
        let c = &self.clips[clip];
        let frame = rng.random_range(1..c.poses.len());
        ClipOnObject::new(c, clip, frame, pelvis, direction)
    }

    /// The first frame of a random clip that starts standing (sitting down: `sit_enter`),
    /// placed on an object as [`ReferenceMotion::sample_on_object`] places it; `None` when no
    /// clip starts standing.
    pub fn first_on_object(
        &self,
        rng: &mut impl Rng,
        pelvis: Vec3,
        direction: Vec3,
    ) -> Option<ClipOnObject> {
        let standing: Vec<usize> = (0..self.clips.len())
            .filter(|&i| {
                self.clips[i]
                    .poses
                    .first()
                    .is_some_and(|p| p.root_translation.y >= SEATED_PELVIS_M)
            })
            .collect();
        if standing.is_empty() {
            return None;
        }
        let clip = standing[rng.random_range(0..standing.len())];
        ClipOnObject::new(&self.clips[clip], clip, 0, pelvis, direction)
    }
}

/// A clip placed on an object: moved and turned so the clip's last seated or lying frame (the
/// key) would put the pelvis over `pelvis` with the body facing `direction` (sit: the seat's
/// facing; lie: pelvis to head, horizontal). Where `pelvis` is higher than the key's, the clip
/// is raised to it (fully at the key, not at all while standing), so a start never sinks into
/// the seat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipOnObject {
    /// Index of the clip in its [`ReferenceMotion`], and the frame the episode started from.
    pub clip: usize,
    pub start_frame: usize,
    turn: Quat,
    pelvis: Vec3,
    key: Vec3,
    lift: f32,
    stand_y: f32,
    /// Added to every frame by [`ClipOnObject::shift`].
    shift_m: Vec3,
    /// Control steps the start frame is held, at rest, before the clip plays on
    /// ([`ClipOnObject::hold`]).
    hold_steps: usize,
}

impl ClipOnObject {
    fn new(
        c: &ReferenceClip,
        clip: usize,
        start_frame: usize,
        pelvis: Vec3,
        direction: Vec3,
    ) -> Option<ClipOnObject> {
        let key = c.last_seated().or(c.poses.last())?;
        let key_yaw = if c.name.starts_with("lie") {
            let pos = PhysSkeleton::amp().positions(key);
            crate::state::yaw_of(pos[crate::humanoid::HEAD] - pos[0])
        } else {
            crate::state::heading(key.rotations[0])
        };
        let stand_y = c
            .poses
            .iter()
            .map(|p| p.root_translation.y)
            .fold(key.root_translation.y, f32::max);
        Some(ClipOnObject {
            clip,
            start_frame,
            turn: Quat::from_rotation_y(crate::state::yaw_of(direction) - key_yaw),
            pelvis,
            key: key.root_translation,
            lift: (pelvis.y - key.root_translation.y).max(0.0),
            stand_y,
            shift_m: Vec3::ZERO,
            hold_steps: 0,
        })
    }

    /// Holds the start frame, at rest, for `steps` control steps before the clip plays on:
    /// time to turn into it from a start that faces elsewhere.
    pub fn hold(&mut self, steps: usize) {
        self.hold_steps = steps;
    }

    /// Moves every placed frame by `by` (world metres; clearing an overlap with the object).
    pub fn shift(&mut self, by: Vec3) {
        self.shift_m += by;
    }

    fn place(&self, p: PhysPose) -> PhysPose {
        let mut q = p;
        let span = self.stand_y - self.key.y;
        let share = if span < 0.05 {
            1.0
        } else {
            ((self.stand_y - p.root_translation.y) / span).clamp(0.0, 1.0)
        };
        let rel = p.root_translation - Vec3::new(self.key.x, 0.0, self.key.z);
        q.root_translation = Vec3::new(self.pelvis.x, 0.0, self.pelvis.z)
            + self.turn * rel
            + Vec3::Y * (self.lift * share)
            + self.shift_m;
        q.rotations[0] = (self.turn * p.rotations[0]).normalize();
        q
    }

    /// The placed state `steps` frames after the start (the start frame, at rest, while it
    /// is held); past the clip's end it holds the last frame, at rest. `None` when `motion` is
    /// not the one the clip was drawn from.
    pub fn state(&self, motion: &ReferenceMotion, steps: usize) -> Option<ReferenceState> {
        let c = motion.clips.get(self.clip)?;
        let last = c.poses.len().checked_sub(1)?;
        let place = |f: usize| Some(self.place(c.poses[f.min(last)]));
        if self.hold_steps > 0 && steps <= self.hold_steps {
            let pose = place(self.start_frame)?;
            return Some(ReferenceState {
                pose,
                prev: pose,
                fps: c.fps,
            });
        }
        continued_state(c, self.start_frame + steps - self.hold_steps, false, place)
    }
}

/// The state at frame `f` of `c` placed by `frame` (which clamps or wraps `f`): past the end
/// of a clip that does not loop, the last frame at rest (no velocity); its first frame at
/// rest too.
fn continued_state(
    c: &ReferenceClip,
    f: usize,
    loops: bool,
    frame: impl Fn(usize) -> Option<PhysPose>,
) -> Option<ReferenceState> {
    let held = !loops && f >= c.poses.len();
    let prev = if held { f } else { f.saturating_sub(1) };
    Some(ReferenceState {
        pose: frame(f)?,
        prev: frame(prev)?,
        fps: c.fps,
    })
}

/// A clip placed where an episode starts from one of its frames (reference state
/// initialisation). A looping clip (a walk cycle) continues past its end by whole cycles, each
/// moved on by the cycle's travel, so a gait can be tracked for as long as an episode lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipAtStart {
    /// Index of the clip in its [`ReferenceMotion`], and the frame the episode started from.
    pub clip: usize,
    pub start_frame: usize,
    /// The clip's last frame repeats its first ([`ReferenceClip::is_cycle`]).
    pub cycle: bool,
    /// How fast a cycle travels (horizontal; 0 when not a cycle), m/s: a gait, or a loop
    /// in place.
    pub travel_m_s: f32,
    /// A cycle's horizontal travel from its first frame to its last (clip space, metres).
    lap_m: Vec3,
    turn: Quat,
    /// Where the start frame's pelvis stands (horizontal), and where it stood in the clip.
    origin: Vec3,
    from: Vec3,
}

impl ClipAtStart {
    /// The clip's frame `f` (counted from its first, continued by cycles), placed.
    fn frame(&self, c: &ReferenceClip, f: usize) -> Option<PhysPose> {
        let last = c.poses.len().checked_sub(1)?;
        let (i, laps) = if self.cycle && last > 0 {
            (f % last, (f / last) as f32)
        } else {
            (f.min(last), 0.0)
        };
        let mut q = c.poses[i];
        let rel = q.root_translation + self.lap_m * laps - self.from;
        q.root_translation = self.origin + self.turn * rel;
        q.rotations[0] = (self.turn * q.rotations[0]).normalize();
        Some(q)
    }

    /// The placed state `steps` frames after the start frame; past the end of a clip that
    /// is not a cycle it holds the last frame, at rest. `None` when `motion` is not the one
    /// the clip was drawn from.
    pub fn state(&self, motion: &ReferenceMotion, steps: usize) -> Option<ReferenceState> {
        let c = motion.clips.get(self.clip)?;
        continued_state(c, self.start_frame + steps, self.cycle, |f| {
            self.frame(c, f)
        })
    }
}

/// How far a cycle's last frame's joints may be from its first's, radians.
pub const CYCLE_TOLERANCE_RAD: f32 = 0.05;

/// Pelvis height below which a reference frame counts as seated or lying, metres.
pub const SEATED_PELVIS_M: f32 = 0.65;

impl ReferenceClip {
    /// The last frame repeats the first (every joint within [`CYCLE_TOLERANCE_RAD`], the
    /// pelvis within 2 cm of the same height): a loop such as a walk cycle.
    pub fn is_cycle(&self) -> bool {
        let (Some(a), Some(b)) = (self.poses.first(), self.poses.last()) else {
            return false;
        };
        self.poses.len() > 2
            && (a.root_translation.y - b.root_translation.y).abs() < 0.02
            && a.rotations
                .iter()
                .zip(&b.rotations)
                .skip(1)
                .all(|(p, q)| p.angle_between(*q) < CYCLE_TOLERANCE_RAD)
    }

    /// The clip's last seated or lying frame (an entry's end, where the object must be).
    fn last_seated(&self) -> Option<&PhysPose> {
        self.poses
            .iter()
            .rev()
            .find(|p| p.root_translation.y < SEATED_PELVIS_M)
    }
}

/// Clips a character may start from on the object (see [`ReferenceMotion::sample_on_object`]):
/// sitting down and seated for sit, lying for lie, none for carry.
pub fn interaction_clips(task: crate::task::TaskKind) -> &'static [&'static str] {
    use crate::task::TaskKind::*;
    match task {
        Sit => &["sit_enter", "sit_idle", "sit_talk"],
        Lie => &["lie"],
        Carry | CarryWeights => &[],
    }
}

/// `assets/motions/samp_source.json`.
const SHIPPED_PACK: &str = include_str!("../../../assets/motions/samp_source.json");

/// Clips a character may start from (standing ones).
/// (The shipped jog is an in-place cycle whose root travel is not recovered.)
pub const START_CLIPS: [&str; 2] = ["idle", "walk"];

/// Clips whose transitions the discriminator sees as real for `task`.
pub fn demo_clips(task: crate::task::TaskKind) -> &'static [&'static str] {
    use crate::task::TaskKind::*;
    match task {
        Sit => &["idle", "walk", "sit"],
        Lie => &["idle", "walk", "sit", "lie"],
        Carry | CarryWeights => &["idle", "walk"],
    }
}

/// Body states of a kinematic frame: positions by forward kinematics, velocities by finite
/// differences against `prev` (1/fps earlier), centres of mass from the spec.
pub fn kinematic_states(
    spec: &crate::humanoid::HumanoidSpec,
    pose: &PhysPose,
    prev: &PhysPose,
    fps: f32,
) -> crate::sim::BodyStates {
    let sk = PhysSkeleton::amp();
    let (p1, p0) = (sk.positions(pose), sk.positions(prev));
    let (r1, r0) = (pose.world_rotations(), prev.world_rotations());
    let mut s = crate::sim::BodyStates::default();
    for b in 0..crate::humanoid::BODY_COUNT {
        let lc = spec.bodies[b].local_com();
        s.position[b] = p1[b];
        s.rotation[b] = r1[b];
        s.com[b] = p1[b] + r1[b] * lc;
        s.linvel[b] = (s.com[b] - (p0[b] + r0[b] * lc)) * fps;
        let mut d = r1[b] * r0[b].inverse();
        if d.w < 0.0 {
            d = -d;
        }
        s.angvel[b] = d.to_scaled_axis() * fps;
    }
    s
}

/// Where the object of a demonstration frame is: seats under a seated pelvis, beds under a
/// lying body, else somewhere 1-10 m away (returns centre and rotation).
fn demo_object(clip: &ReferenceClip, frame: usize, rng: &mut impl Rng) -> (Vec3, Quat) {
    let sk = PhysSkeleton::amp();
    let key = if clip.name.starts_with("sit") || clip.name.starts_with("lie") {
        clip.last_seated().or(clip.poses.get(frame))
    } else {
        None
    };
    match key {
        Some(p) if clip.name.starts_with("lie") => {
            let pos = sk.positions(p);
            let mid = (pos[0] + pos[crate::humanoid::HEAD]) * 0.5;
            let along = pos[crate::humanoid::HEAD] - pos[0];
            let yaw = crate::state::yaw_of(-along);
            (Vec3::new(mid.x, 0.3, mid.z), Quat::from_rotation_y(yaw))
        }
        Some(p) => {
            let yaw = crate::state::heading(p.rotations[0]);
            let back = Quat::from_rotation_y(yaw) * Vec3::new(0.0, 0.0, -0.1);
            let c = p.root_translation + back;
            (Vec3::new(c.x, 0.45, c.z), Quat::from_rotation_y(yaw))
        }
        None => {
            let root = clip.poses[frame].root_translation;
            let d = rng.random_range(1.0..10.0f32);
            let a = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
            (
                Vec3::new(root.x + d * a.sin(), 0.45, root.z + d * a.cos()),
                Quat::from_rotation_y(yaw),
            )
        }
    }
}

/// `count` discriminator transitions from the reference clips of `task`, flattened
/// `count x 2 x 114`: features of frame f-1 then frame f (f >= 2), the object placed as the
/// clip implies (seats under a seated pelvis, else 1-10 m away) and observed within
/// `observe_within_m` as the policy's is ([`crate::EnvConfig::observe_within_m`]), so the
/// discriminator cannot tell the two apart by the object's distance. Deterministic in `seed`.
pub fn demo_transitions(
    reference: &ReferenceMotion,
    task: crate::task::TaskKind,
    count: usize,
    seed: u64,
    observe_within_m: f32,
) -> Vec<f32> {
    use crate::state::{CHAR_OBJ_OBS, CHAR_OBS, character_features, object_features, shift_within};
    use rand::SeedableRng;
    let spec = crate::humanoid::HumanoidSpec::amp();
    let clips = reference.only(demo_clips(task));
    let clips: Vec<&ReferenceClip> = clips.clips.iter().filter(|c| c.poses.len() >= 3).collect();
    let mut out = vec![0.0; count * 2 * CHAR_OBJ_OBS];
    if clips.is_empty() {
        return out;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    for row in out.chunks_mut(2 * CHAR_OBJ_OBS) {
        let c = clips[rng.random_range(0..clips.len())];
        let f = rng.random_range(2..c.poses.len());
        let object = demo_object(c, f, &mut rng);
        for (k, fr) in [f - 1, f].into_iter().enumerate() {
            let s = kinematic_states(&spec, &c.poses[fr], &c.poses[fr - 1], c.fps);
            let o = &mut row[k * CHAR_OBJ_OBS..(k + 1) * CHAR_OBJ_OBS];
            character_features(&spec, &s, &mut o[..CHAR_OBS]);
            let seen = object.0 + shift_within(&s, object.0, observe_within_m);
            object_features(&s, seen, object.1, &mut o[CHAR_OBS..]);
        }
    }
    out
}
