//! Drives one `PhysicsCharacter` headless through the public API: a procedural armchair 3 m
//! ahead, the sit goal at its seat, the shipped sit policy (or `--zero` for the zero action,
//! which needs no ONNX Runtime), ten seconds at 30 Hz, printing the pelvis every second.
//!
//!     cargo run --release -p hsi-physics-policy --example headless
#![allow(clippy::unwrap_used)]

use glam::{Quat, Vec3};
use hsi_core::anchor::AnchorKind;
use hsi_core::procedural::furniture::{FurnitureKind, FurnitureSpec};
use hsi_physics_policy::objects::{ObjectAsset, Placement};
use hsi_physics_policy::policy::{OnnxPolicy, Policy, ZeroPolicy, shipped_dir};
use hsi_physics_policy::{PhysicsCharacter, TaskKind};
use rand::SeedableRng;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let task = TaskKind::Sit;
    let policy: Box<dyn Policy + Send> = if std::env::args().any(|a| a == "--zero") {
        Box::new(ZeroPolicy(task.obs_dim()))
    } else {
        Box::new(OnnxPolicy::load(&shipped_dir(task), 1)?)
    };
    let mut character = PhysicsCharacter::new(policy, task, Vec3::ZERO, 0.0)?;
    // An armchair 3 m ahead, turned to face the character.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let built = FurnitureSpec::sample(FurnitureKind::Armchair, &mut rng).build()?;
    let asset = ObjectAsset {
        name: "armchair".into(),
        positions: built.mesh.positions,
        indices: built.mesh.indices,
        anchors: built.anchors,
    };
    let place = Placement {
        translation: Vec3::new(0.0, 0.0, 3.0),
        rotation: Quat::from_rotation_y(std::f32::consts::PI),
        scale: 1.0,
    };
    character.add_static_mesh(
        asset.positions.iter().map(|p| place.apply(*p)).collect(),
        asset.indices.clone(),
    )?;
    let anchor = asset
        .anchors
        .iter()
        .find(|a| a.kind() == AnchorKind::Sit)
        .unwrap()
        .transformed(&place.matrix());
    let (center, size) = asset.bounds();
    character.use_anchor(&anchor, place.apply(center), size, place.rotation);
    for step in 1..=300 {
        character.step()?;
        if step % 30 == 0 {
            let p = character.pose().root_translation;
            println!(
                "t = {:>4.1} s  pelvis ({:+.2}, {:.2}, {:+.2})  goal distance {:.2} m",
                step as f32 / 30.0,
                p.x,
                p.y,
                p.z,
                character.goal_distance_m()
            );
        }
    }
    Ok(())
}
