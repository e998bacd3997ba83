//! Generates benchmark frames and fits them, printing each stage's work and time:
//! `cargo run --release -p hsi-fitting --example fit_frames -- [frames] [config] [seed]`.
#![allow(clippy::unwrap_used)]

use hsi_fitting::energy::{Observation, ProxBody};
use hsi_fitting::metrics::mean_error_mm;
use hsi_fitting::prox::{FitConfig, FitSettings, fit};
use hsi_fitting::synth::{bench_rooms, generate, shipped_clips};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let frames: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(4);
    let config = args
        .get(2)
        .and_then(|s| FitConfig::parse(s))
        .unwrap_or(FitConfig::Prox);
    let seed: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0);
    let body = ProxBody::shipped().unwrap();
    let clips = shipped_clips().unwrap();
    let rooms = bench_rooms(seed, 0.03).unwrap();
    let frames = generate(&body, &clips, &rooms, frames, seed, &|_| {}).unwrap();
    let posed = |x: &[f64]| body.posed(x).unwrap();
    for (i, f) in frames.iter().enumerate() {
        let scan = f
            .depth
            .segmented_points(&f.camera, &f.mask, hsi_fitting::energy::SCAN_POINTS);
        let obs = Observation {
            keypoints: &f.keypoints,
            camera: &f.camera,
            sdf: Some(&rooms[f.room].sdf),
            scan: Some(&scan),
        };
        let r = fit(&body, &obs, config, &FitSettings::default()).unwrap();
        let gt = posed(&f.gt);
        let out = posed(&r.params);
        println!(
            "frame {i} {:?}: {} {:.2} s, pje {:.0} mm, hypothesis {}, {} scan points",
            f.kind,
            config.name(),
            r.seconds,
            mean_error_mm(&out.joints, &gt.joints),
            r.hypothesis,
            scan.len()
        );
        for s in &r.stages {
            println!(
                "   {:<8} steps {:>3} iters {:>4} evals {:>5} {:>7.3} s  energy {:.1}",
                s.stage, s.steps, s.iterations, s.evaluations, s.seconds, s.energy
            );
        }
    }
}
