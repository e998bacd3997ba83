//! What the viewer shows and steps: a scene, the body model, characters driven by
//! controllers, and the per-frame timers of the stats panel. No window in here, so the
//! offscreen screenshots and tests step exactly what the window steps.

use crate::controller::{CharacterController, ClipPlayback, ControlInput};
use crate::render::CharacterMesh;
use anyhow::{Context as _, Result, anyhow};
use glam::{Vec2, Vec3};
use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::motion::MotionClip;
use hsi_core::{Category, Scene};
use std::path::Path;
use std::time::Instant;

/// The clip library the playback controller ships with (retargeted CC0 Mesh2Motion clips;
/// `hsi motion pack` regenerates it, see `assets/README.md`).
pub const PLAYBACK_LIBRARY: &str = include_str!("../../../assets/motions/playback.json");

/// The default scene, embedded so the viewer opens on a fresh machine.
pub const DEFAULT_SCENE: &str = include_str!("../../../assets/scenes/default_living.json");

/// The scene from a path, or the embedded default.
pub fn load_scene(path: Option<&Path>) -> Result<hsi_core::Scene> {
    match path {
        Some(p) => Ok(hsi_core::io::load_scene(
            p,
            &hsi_core::io::ImportOptions::default(),
        )?),
        None => Ok(hsi_core::io::scene_from_json(
            DEFAULT_SCENE,
            Path::new("assets/scenes/default_living.json"),
        )?),
    }
}

/// The default camera for a scene: orbiting its centre, far enough to see it.
pub fn default_camera(scene: &hsi_core::Scene) -> crate::camera::OrbitCamera {
    let b = scene.world_aabb();
    let mut c = crate::camera::OrbitCamera::default();
    if !scene.objects().is_empty() {
        c.target = (b.min + b.max) * 0.5 * Vec3::new(1.0, 0.0, 1.0) + Vec3::Y * 0.6;
        c.distance_m = ((b.max - b.min).length() * 1.1).clamp(2.0, 60.0);
    }
    c
}

/// Skin tones the characters cycle through.
const TONES: [[f32; 3]; 5] = [
    [0.86, 0.68, 0.55],
    [0.62, 0.45, 0.33],
    [0.93, 0.78, 0.66],
    [0.45, 0.32, 0.24],
    [0.76, 0.58, 0.44],
];

pub struct Character {
    pub controller: Box<dyn CharacterController>,
    pub color: [f32; 3],
    body: BodyOutput,
}

pub struct World {
    pub scene: Scene,
    pub model: BodyModel,
    pub shape: BodyShape,
    pub characters: Vec<Character>,
    pub selected: usize,
    pub seed: u64,
    /// Last step's controller time and skinning time, seconds.
    pub controller_s: f64,
    pub skinning_s: f64,
    library: Vec<MotionClip>,
}

impl World {
    /// `count` characters on free floor spots of `scene`, placed from `seed`.
    pub fn new(scene: Scene, count: usize, seed: u64) -> Result<World> {
        let model = BodyModel::load(&BodyModel::default_path()).with_context(|| {
            format!(
                "loading the body model {} (set HSI_BODY to its path)",
                BodyModel::default_path().display()
            )
        })?;
        let mut shape = BodyShape::default();
        model.shape(&[], &mut shape)?;
        let library: Vec<MotionClip> = serde_json::from_str(PLAYBACK_LIBRARY)
            .context("the embedded clip library is not valid JSON")?;
        let mut world = World {
            scene,
            model,
            shape,
            characters: Vec::new(),
            selected: 0,
            seed,
            controller_s: 0.0,
            skinning_s: 0.0,
            library,
        };
        world.spawn(count)?;
        Ok(world)
    }

    /// Replaces the scene, keeping the number of characters.
    pub fn set_scene(&mut self, scene: Scene) -> Result<()> {
        self.scene = scene;
        let n = self.characters.len();
        self.characters.clear();
        self.spawn(n)
    }

    fn spawn(&mut self, count: usize) -> Result<()> {
        let spots = free_spots(&self.scene, count, self.seed);
        for (k, (p, heading)) in spots.into_iter().enumerate() {
            let c = ClipPlayback::new(
                &self.library,
                self.shape.rest_joints[0],
                self.shape.ground_y(),
                p,
                heading,
                self.seed.wrapping_add(k as u64 * 7919),
            )
            .map_err(|e| anyhow!(e))?;
            self.characters.push(Character {
                controller: Box::new(c),
                color: TONES[k % TONES.len()],
                body: BodyOutput::default(),
            });
        }
        self.selected = self.selected.min(self.characters.len().saturating_sub(1));
        Ok(())
    }

    /// Steps every character by `dt_s`; the selected one gets `input`, the others idle.
    pub fn step(&mut self, input: &ControlInput, dt_s: f32) {
        let t = Instant::now();
        for (k, c) in self.characters.iter_mut().enumerate() {
            let none = ControlInput::default();
            c.controller
                .step(if k == self.selected { input } else { &none }, dt_s);
        }
        self.controller_s = t.elapsed().as_secs_f64();
    }

    /// Poses every body and writes the meshes into `out` (one per character).
    pub fn skin(&mut self, out: &mut Vec<CharacterMesh>) -> Result<()> {
        let t = Instant::now();
        out.resize_with(self.characters.len(), CharacterMesh::default);
        for (c, mesh) in self.characters.iter_mut().zip(out.iter_mut()) {
            let p = c.controller.pose();
            let pose = BodyPose {
                rotations: p.rotations.map(|q| q.to_scaled_axis()),
                translation: p.root_translation,
            };
            self.model.pose(&self.shape, &pose, &mut c.body)?;
            mesh.update(&self.model, &c.body, c.color);
        }
        self.skinning_s = t.elapsed().as_secs_f64();
        Ok(())
    }

    /// World pelvis of character `k` as last skinned.
    pub fn pelvis(&self, k: usize) -> Option<Vec3> {
        self.characters.get(k).map(|c| c.body.joints[0])
    }
}

/// Up to `count` floor spots at least 0.45 m (horizontally) from every object box but the
/// floor's, in a seeded order and 0.7 m apart, each heading towards the room's centre.
pub fn free_spots(scene: &Scene, count: usize, seed: u64) -> Vec<(Vec3, f32)> {
    let b = scene.world_aabb();
    if count == 0 || scene.objects().is_empty() {
        return vec![(Vec3::ZERO, 0.0); count];
    }
    let boxes: Vec<_> = scene
        .objects()
        .iter()
        .filter(|o| o.category != Category::Floor)
        .map(|o| o.world_aabb())
        .collect();
    let clear = |p: Vec3| {
        boxes.iter().all(|bb| {
            let d = Vec2::new(
                (bb.min.x - p.x).max(p.x - bb.max.x).max(0.0),
                (bb.min.z - p.z).max(p.z - bb.max.z).max(0.0),
            );
            d.length() > 0.45 || bb.min.y > 1.9
        })
    };
    let step = 0.25;
    let mut spots = Vec::new();
    let mut x = b.min.x + step;
    while x < b.max.x {
        let mut z = b.min.z + step;
        while z < b.max.z {
            let p = Vec3::new(x, 0.0, z);
            if clear(p) {
                spots.push(p);
            }
            z += step;
        }
        x += step;
    }
    // A seeded shuffle, then keep spots 0.7 m apart.
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    for i in (1..spots.len()).rev() {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let j = (state >> 33) as usize % (i + 1);
        spots.swap(i, j);
    }
    let centre = (b.min + b.max) * 0.5;
    let mut out: Vec<(Vec3, f32)> = Vec::new();
    for p in spots {
        if out.len() == count {
            break;
        }
        if out.iter().all(|(q, _)| (*q - p).length() > 0.7) {
            let to = centre - p;
            out.push((p, to.x.atan2(to.z)));
        }
    }
    while out.len() < count {
        out.push((centre * Vec3::new(1.0, 0.0, 1.0), 0.0));
    }
    out
}
