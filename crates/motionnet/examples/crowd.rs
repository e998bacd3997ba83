//! Ten characters driven headless through the public API alone - what an engine integration
//! writes: load the shipped models, spawn, give commands (keyboard-style moves, a walk to a
//! point, goal mode on the sofa and the daybed of the default room), step everything at 30 Hz
//! in one batched call, read the poses.
//!
//!     cargo run --release -p hsi-motionnet --example crowd [-- MODEL_DIR]

use hsi_core::glam::Vec3;
use hsi_core::{Anchor, Category};
use hsi_motionnet::controller::{Command, ControllerConfig, Interaction, SampController};
use hsi_motionnet::eval::object_cuboid;
use hsi_motionnet::runtime::{SampModels, models::shipped_dir};
use std::sync::Arc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map(Into::into)
        .unwrap_or_else(shipped_dir);
    let mut ctrl = SampController::new(SampModels::load(&dir, 1)?, ControllerConfig::default());
    let scene = hsi_core::procedural::default_living_room()?;
    let tris = hsi_navmesh::scene_triangles(&scene);
    let (navmesh, _) = hsi_navmesh::build_navmesh(&tris, &hsi_navmesh::NavConfig::default())?;
    // A seat for sitting; a bed (or else any lying surface) for lying.
    let find = |lie: bool| {
        let has = |o: &hsi_core::SceneObject| {
            o.anchors.iter().any(|a| {
                if lie {
                    matches!(a, Anchor::Lie { .. })
                } else {
                    matches!(a, Anchor::Sit { .. })
                }
            })
        };
        let objects = scene.objects();
        objects
            .iter()
            .position(|o| has(o) && (!lie || o.category == Category::Bed))
            .or_else(|| objects.iter().position(has))
    };
    let b = scene.world_aabb();
    let mut crowd: Vec<_> = (0..10)
        .map(|i| {
            let t = (i as f32 + 0.5) / 10.0;
            let p = Vec3::new(b.min.x + 0.6 + t * (b.size().x - 1.2), 0.0, b.min.z + 0.6);
            ctrl.spawn(p, Vec3::Z, i)
        })
        .collect();
    for (i, c) in crowd.iter_mut().enumerate().take(6) {
        let a = i as f32 * 0.6;
        let direction = Vec3::new(a.sin(), 0.0, a.cos());
        c.command = match i % 3 {
            0 => Command::Idle,
            1 => Command::Move {
                direction,
                run: false,
            },
            _ => Command::Move {
                direction,
                run: true,
            },
        };
    }
    let centre = b.center() * Vec3::new(1.0, 0.0, 1.0);
    ctrl.go_to(&mut crowd[6], centre, false, Some(&navmesh))?;
    ctrl.go_to(&mut crowd[7], centre + Vec3::X, true, Some(&navmesh))?;
    let mut goals = Vec::new();
    for (k, lie) in [(8usize, false), (9, true)] {
        if let Some(index) = find(lie) {
            let cuboid = Arc::new(object_cuboid(&scene, index)?);
            let what = if lie {
                Interaction::Lie
            } else {
                Interaction::Sit
            };
            let t = ctrl.interact(&mut crowd[k], cuboid, what, Some(&navmesh))?;
            println!(
                "character {k}: {:?} on {} (GoalNet pelvis goal {:.2?})",
                what,
                scene.objects()[index].name,
                t.goal_position
            );
            goals.push((k, t.goal_position));
        }
    }
    let t = std::time::Instant::now();
    let seconds = 15;
    for _ in 0..seconds * 30 {
        ctrl.step(&mut crowd)?;
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / (seconds * 30) as f64;
    let names = ["idle", "walk", "run", "sit", "liedown"];
    for (i, c) in crowd.iter().enumerate() {
        let s = c.style();
        let best = (0..5).max_by(|&a, &b| s[a].total_cmp(&s[b])).unwrap_or(0);
        let p = c.pelvis();
        println!(
            "character {i}: {:>8} -> {:<8} pelvis ({:5.2}, {:4.2}, {:5.2})",
            c.command_name(),
            names[best],
            p.x,
            p.y,
            p.z
        );
    }
    for (k, g) in goals {
        println!(
            "character {k}: pelvis {:.2} m from its goal",
            crowd[k].pelvis().distance(g)
        );
    }
    println!("{ms:.2} ms per step of 10 characters (one MotionNet call)");
    Ok(())
}
