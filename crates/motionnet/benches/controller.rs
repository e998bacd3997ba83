//! `cargo bench -p hsi-motionnet --bench controller`: SAMP controller step time per character
//! on one core (ONNX Runtime with one intra-op thread), batches of 1, 32 and 128, against the
//! baseline measured in the same run: the same characters stepped one MotionNet call each.
//! Prints a table and writes `target/bench-samp.json`. Target: <= 0.5 ms per character at
//! batch 32 (100 characters at 30 fps on two cores). `HSI_BENCH_MODELS=DIR` adds a second model
//! folder to the run (e.g. a SAMP-size MotionNet: 12 experts, 512 wide).
#![allow(clippy::unwrap_used)]

use hsi_core::glam::Vec3;
use hsi_motionnet::controller::{Character, Command, ControllerConfig, SampController};
use hsi_motionnet::features::layout::{STATE_DIM, VOXEL_DIM};
use hsi_motionnet::runtime::SampModels;
use serde_json::json;
use std::time::Instant;

fn crowd(ctrl: &SampController, n: usize) -> Vec<Character> {
    (0..n)
        .map(|i| {
            let mut c = ctrl.spawn(Vec3::new(i as f32, 0.0, 0.0), Vec3::Z, i as u64);
            let a = i as f32 * 0.7;
            c.command = match i % 3 {
                0 => Command::Idle,
                1 => Command::Move {
                    direction: Vec3::new(a.sin(), 0.0, a.cos()),
                    run: false,
                },
                _ => Command::Move {
                    direction: Vec3::new(a.sin(), 0.0, a.cos()),
                    run: true,
                },
            };
            c
        })
        .collect()
}

/// Seconds per character step, over at least `min_s` of stepping.
fn time_batched(ctrl: &mut SampController, n: usize, min_s: f64) -> f64 {
    let mut cs = crowd(ctrl, n);
    for _ in 0..10 {
        ctrl.step(&mut cs).unwrap();
    }
    let (t, mut steps) = (Instant::now(), 0usize);
    while t.elapsed().as_secs_f64() < min_s || steps < 20 {
        ctrl.step(&mut cs).unwrap();
        steps += 1;
    }
    t.elapsed().as_secs_f64() / (steps * n) as f64
}

fn time_one_by_one(ctrl: &mut SampController, n: usize, min_s: f64) -> f64 {
    let mut cs = crowd(ctrl, n);
    let (t, mut steps) = (Instant::now(), 0usize);
    while t.elapsed().as_secs_f64() < min_s || steps < 5 {
        for c in cs.iter_mut() {
            ctrl.step(std::slice::from_mut(c)).unwrap();
        }
        steps += 1;
    }
    t.elapsed().as_secs_f64() / (steps * n) as f64
}

fn time_network(ctrl: &mut SampController, n: usize, min_s: f64) -> f64 {
    let m = &mut ctrl.models.motion;
    let z = vec![0.0; n * m.latent];
    let x1: Vec<f32> = (0..n).flat_map(|_| m.x1.mean.clone()).collect();
    let x2: Vec<f32> = (0..n).flat_map(|_| m.x2.mean.clone()).collect();
    let mut y = vec![0.0; n * STATE_DIM];
    assert_eq!(x2.len(), n * VOXEL_DIM);
    let (t, mut steps) = (Instant::now(), 0usize);
    while t.elapsed().as_secs_f64() < min_s || steps < 20 {
        m.predict(n, &z, &x1, &x2, &mut y).unwrap();
        steps += 1;
    }
    t.elapsed().as_secs_f64() / (steps * n) as f64
}

fn bench(label: &str, dir: &std::path::Path, min_s: f64) -> serde_json::Value {
    let models = SampModels::load(dir, 1).expect("model folder loads");
    let mut ctrl = SampController::new(models, ControllerConfig::default());
    let mut rows = Vec::new();
    println!("{label} ({})", dir.display());
    println!(
        "{:>6} {:>16} {:>16} {:>18} {:>10}",
        "batch", "step ms/char", "network ms/char", "one-by-one ms/char", "speed-up"
    );
    for n in [1usize, 32, 128] {
        let batched = time_batched(&mut ctrl, n, min_s);
        let network = time_network(&mut ctrl, n, min_s);
        let single = if n > 1 {
            Some(time_one_by_one(&mut ctrl, n, min_s))
        } else {
            None
        };
        let ratio = single.map(|s| s / batched);
        println!(
            "{n:>6} {:>16.4} {:>16.4} {:>18} {:>10}",
            batched * 1e3,
            network * 1e3,
            single.map_or("-".into(), |s| format!("{:.4}", s * 1e3)),
            ratio.map_or("-".into(), |r| format!("{r:.2}x"))
        );
        rows.push(json!({
            "batch": n, "step_ms_per_character": batched * 1e3, "network_ms_per_character": network * 1e3,
            "one_by_one_ms_per_character": single.map(|s| s * 1e3), "speed_up_vs_one_by_one": ratio,
            "characters_at_30fps_per_core": 1.0 / (batched * 30.0),
        }));
    }
    json!({"models": label, "folder": dir, "rows": rows})
}

fn main() {
    let min_s = if std::env::var_os("HSI_BENCH_QUICK").is_some() {
        0.3
    } else {
        3.0
    };
    let mut runs = vec![bench(
        "shipped",
        &hsi_motionnet::runtime::models::shipped_dir(),
        min_s,
    )];
    if let Some(other) = std::env::var_os("HSI_BENCH_MODELS") {
        runs.push(bench(
            "HSI_BENCH_MODELS",
            std::path::Path::new(&other),
            min_s,
        ));
    }
    let out = json!({"bench": "samp controller", "threads": 1, "min_seconds_per_case": min_s, "runs": runs});
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-samp.json");
    std::fs::write(&path, serde_json::to_string_pretty(&out).unwrap()).unwrap();
    println!("wrote {}", path.display());
}
