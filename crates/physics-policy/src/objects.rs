//! Furniture for the sit and lie tasks: procedural pieces drawn per episode, or a fixed set of
//! meshes (any scene object with anchors: KayKit glTF, OBJ). Static triangle-mesh colliders.

use glam::{Quat, Vec3};
use hsi_core::anchor::{Anchor, AnchorKind};
pub use hsi_core::procedural::furniture::FurnitureKind;
use hsi_core::procedural::furniture::FurnitureSpec;
use rand::Rng;

/// A piece of furniture in its own frame (origin at the footprint centre on the floor, Y up).
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectAsset {
    pub name: String,
    pub positions: Vec<Vec3>,
    pub indices: Vec<[u32; 3]>,
    pub anchors: Vec<Anchor>,
}

impl ObjectAsset {
    /// Box of the mesh: (centre, full size).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let (lo, hi) = self.positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        ((lo + hi) * 0.5, hi - lo)
    }

    pub fn has(&self, kind: AnchorKind) -> bool {
        self.anchors.iter().any(|a| a.kind() == kind)
    }

    /// How far behind its seat's front edge a sit `anchor`'s pelvis point lies, along the
    /// anchor's facing, in this asset's (unscaled) frame: walking from the pelvis point towards
    /// the facing in [`SEAT_DEPTH_STEP_M`] steps, the last point with a surface within
    /// [`SEAT_BAND_M`] below the seat's height. Sitting down lands the pelvis about a thigh
    /// behind the edge (the shipped `sit_enter` clip's pelvis travels 0.33 m), so a deeper
    /// target asks the character to slide back on the seat: the evaluation reports it per
    /// object. `None` for other anchors and for a point with no surface under it.
    pub fn seat_depth_m(&self, anchor: &Anchor) -> Option<f32> {
        let Anchor::Sit { pelvis, facing } = *anchor else {
            return None;
        };
        let facing = seat_forward(facing);
        let side = Vec3::Y.cross(facing);
        let (lo, hi) = (pelvis.y - SEAT_BAND_M, pelvis.y + SEAT_DEPTH_STEP_M);
        // The triangles that can be under the line: at seat height and crossing its side.
        let near: Vec<[Vec3; 3]> = self
            .indices
            .iter()
            .filter_map(|t| {
                let tri = t.map(|i| self.positions.get(i as usize).copied());
                let tri = [tri[0]?, tri[1]?, tri[2]?];
                let ys = tri.map(|p| p.y);
                let sides = tri.map(|p| (p - pelvis).dot(side));
                let over = ys.iter().any(|&y| y <= hi) && ys.iter().any(|&y| y >= lo);
                let across = sides.iter().any(|&x| x <= 0.0) && sides.iter().any(|&x| x >= 0.0);
                (over && across).then_some(tri)
            })
            .collect();
        let seated = |t: f32| {
            let origin = pelvis + facing * t + Vec3::Y * SEAT_DEPTH_STEP_M;
            let down = Vec3::NEG_Y * (SEAT_BAND_M + SEAT_DEPTH_STEP_M);
            near.iter().any(|&tri| {
                hsi_core::geometry::ray_triangle(origin, down, tri).is_some_and(|h| h.t <= 1.0)
            })
        };
        if !seated(0.0) {
            return None;
        }
        let steps = (SEAT_DEPTH_MAX_M / SEAT_DEPTH_STEP_M) as usize;
        let last = (1..=steps)
            .take_while(|&i| seated(i as f32 * SEAT_DEPTH_STEP_M))
            .last()
            .unwrap_or(0);
        Some(last as f32 * SEAT_DEPTH_STEP_M)
    }
}

/// The horizontal direction a sit anchor's `facing` points: from the backrest to the seat's
/// front edge (the depth, the seat frame of an evaluation's offsets, the front approach).
pub fn seat_forward(facing: Vec3) -> Vec3 {
    Vec3::new(facing.x, 0.0, facing.z).normalize_or_zero()
}

/// Resolution of [`ObjectAsset::seat_depth_m`], metres.
pub const SEAT_DEPTH_STEP_M: f32 = 0.005;
/// The deepest seat [`ObjectAsset::seat_depth_m`] measures, metres.
pub const SEAT_DEPTH_MAX_M: f32 = 2.5;
/// How far below a seat surface [`ObjectAsset::seat_depth_m`] looks for it.
pub const SEAT_BAND_M: f32 = 0.15;

/// Where episodes get their furniture from.
#[derive(Debug, Clone, PartialEq)]
pub enum ObjectSource {
    /// Procedural pieces; `held_out` draws from a separate random stream (evaluation).
    Procedural { held_out: bool },
    /// A fixed set (each episode picks one with an anchor of the task's kind).
    Assets(Vec<ObjectAsset>),
}

/// Procedural kinds used per task (high stools are left out: their seats are at 0.7 m).
pub fn procedural_kinds(kind: AnchorKind) -> &'static [FurnitureKind] {
    match kind {
        AnchorKind::Lie => &[FurnitureKind::BedSingle, FurnitureKind::BedDouble],
        _ => &[
            FurnitureKind::Chair,
            FurnitureKind::Armchair,
            FurnitureKind::Sofa,
            FurnitureKind::LSofa,
            FurnitureKind::LowStool,
        ],
    }
}

/// Draws a procedural piece with an anchor of `kind`, of one of `only` (empty: any of
/// [`procedural_kinds`]).
pub fn procedural(
    kind: AnchorKind,
    only: &[FurnitureKind],
    rng: &mut impl Rng,
) -> Option<ObjectAsset> {
    let kinds = if only.is_empty() {
        procedural_kinds(kind)
    } else {
        only
    };
    for _ in 0..8 {
        let k = kinds[rng.random_range(0..kinds.len())];
        let spec = FurnitureSpec::sample(k, rng);
        let Ok(built) = spec.build() else { continue };
        let asset = ObjectAsset {
            name: spec.label().to_string(),
            positions: built.mesh.positions,
            indices: built.mesh.indices,
            anchors: built.anchors,
        };
        if asset.has(kind) {
            return Some(asset);
        }
    }
    None
}

/// An asset placed in the world: uniform `scale`, yaw `rotation`, footprint centre at
/// `translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: f32,
}

impl Placement {
    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.translation + self.rotation * (p * self.scale)
    }

    /// `world_from_object`.
    pub fn matrix(&self) -> glam::Mat4 {
        glam::Mat4::from_scale_rotation_translation(
            Vec3::splat(self.scale),
            self.rotation,
            self.translation,
        )
    }
}

impl ObjectAsset {
    /// A scene object as an asset: its mesh with the object's scale and rotation applied,
    /// moved so the footprint centre is at the origin and the lowest point at y = 0 (the
    /// episode places it); anchors follow.
    pub fn from_scene_object(o: &hsi_core::SceneObject) -> ObjectAsset {
        let t = &o.world_from_object;
        let m = glam::Mat4::from_scale_rotation_translation(t.scale, t.rotation, Vec3::ZERO);
        let pts: Vec<Vec3> = o
            .mesh
            .positions
            .iter()
            .map(|p| m.transform_point3(*p))
            .collect();
        let (lo, hi) = pts.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let shift = Vec3::new(-(lo.x + hi.x) * 0.5, -lo.y, -(lo.z + hi.z) * 0.5);
        let m = glam::Mat4::from_translation(shift) * m;
        ObjectAsset {
            name: o.name.clone(),
            positions: pts.iter().map(|p| *p + shift).collect(),
            indices: o.mesh.indices.clone(),
            anchors: o.anchors.iter().map(|a| a.transformed(&m)).collect(),
        }
    }
}
