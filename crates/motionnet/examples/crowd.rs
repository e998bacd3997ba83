//! Ten characters driven headless through the public API alone - what an engine integration
//! writes: load the shipped models, spawn, give commands, step at 30 Hz, read the poses.
//!
//!     cargo run --release -p hsi-motionnet --example crowd [-- MODEL_DIR]

use hsi_core::glam::Vec3;
use hsi_motionnet::controller::{Command, ControllerConfig, SampController};
use hsi_motionnet::runtime::{SampModels, models::shipped_dir};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map(Into::into)
        .unwrap_or_else(shipped_dir);
    let models = SampModels::load(&dir, 1)?;
    let mut ctrl = SampController::new(models, ControllerConfig::default());
    let mut crowd: Vec<_> = (0..10)
        .map(|i| ctrl.spawn(Vec3::new(i as f32 * 1.5, 0.0, 0.0), Vec3::Z, i))
        .collect();
    for (i, c) in crowd.iter_mut().enumerate() {
        let angle = i as f32 * 0.6;
        c.command = match i % 3 {
            0 => Command::Idle,
            1 => Command::Move {
                direction: Vec3::new(angle.sin(), 0.0, angle.cos()),
                run: false,
            },
            _ => Command::Move {
                direction: Vec3::new(angle.sin(), 0.0, angle.cos()),
                run: true,
            },
        };
    }
    let start: Vec<Vec3> = crowd.iter().map(|c| c.root.position).collect();
    let t = std::time::Instant::now();
    let seconds = 10;
    for frame in 0..seconds * 30 {
        ctrl.step(&mut crowd)?;
        if frame % 60 == 59 {
            let p = crowd[1].pelvis();
            println!(
                "t = {:>4.1} s  character 1 pelvis ({:.2}, {:.2}, {:.2})  style {:.2?}",
                (frame + 1) as f32 / 30.0,
                p.x,
                p.y,
                p.z,
                crowd[1].style()
            );
        }
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / (seconds * 30) as f64;
    for (i, (c, s)) in crowd.iter().zip(&start).enumerate() {
        let d = (c.root.position - *s) * Vec3::new(1.0, 0.0, 1.0);
        println!(
            "character {i}: {:?} moved {:.2} m, pelvis height {:.2} m",
            c.command_name(),
            d.length(),
            c.pelvis().y
        );
    }
    println!("{:.2} ms per step of 10 characters", ms);
    Ok(())
}
