//! Furniture for the sit and lie tasks: procedural pieces drawn per episode, or a fixed set of
//! meshes (any scene object with anchors: KayKit glTF, OBJ). Static triangle-mesh colliders.

use glam::{Quat, Vec3};
use hsi_core::anchor::{Anchor, AnchorKind};
use hsi_core::procedural::furniture::{FurnitureKind, FurnitureSpec};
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
}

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

/// Draws a procedural piece with an anchor of `kind`.
pub fn procedural(kind: AnchorKind, rng: &mut impl Rng) -> Option<ObjectAsset> {
    let kinds = procedural_kinds(kind);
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
