//! The shipped models through ONNX Runtime: SAMP's interface, agreement with the trainer's
//! outputs (golden file written by python/train/samp/export_onnx.py), batching, bad input.
#![allow(clippy::unwrap_used)]

use hsi_motionnet::features::layout::{STATE_DIM, VOXEL_DIM};
use hsi_motionnet::runtime::SampModels;
use hsi_motionnet::runtime::models::shipped_dir;
use std::path::Path;

fn models() -> SampModels {
    SampModels::shipped(1).expect("shipped models load")
}

#[derive(serde::Deserialize)]
struct Golden {
    motionnet: MotionGolden,
    goalnet: GoalGolden,
}
#[derive(serde::Deserialize)]
struct MotionGolden {
    z: Vec<Vec<f32>>,
    x1: Vec<Vec<f32>>,
    x2: Vec<Vec<f32>>,
    y: Vec<Vec<f32>>,
}
#[derive(serde::Deserialize)]
struct GoalGolden {
    z: Vec<Vec<f32>>,
    cond: Vec<Vec<f32>>,
    y: Vec<Vec<f32>>,
}

fn max_rel(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / (1.0 + y.abs()))
        .fold(0.0, f32::max)
}

#[test]
fn shipped_models_match_the_trainers_outputs() {
    let mut m = models();
    assert_eq!(m.motion.latent, 64);
    assert_eq!(m.goal.latent, 3);
    let g: Golden =
        serde_json::from_str(&std::fs::read_to_string(shipped_dir().join("golden.json")).unwrap())
            .unwrap();
    let n = g.motionnet.z.len();
    let flat = |v: &Vec<Vec<f32>>| v.concat();
    let mut y = vec![0.0; n * STATE_DIM];
    m.motion
        .predict(
            n,
            &flat(&g.motionnet.z),
            &flat(&g.motionnet.x1),
            &flat(&g.motionnet.x2),
            &mut y,
        )
        .unwrap();
    let err = max_rel(&y, &flat(&g.motionnet.y));
    assert!(err < 1e-3, "MotionNet differs from torch by {err}");
    let mut gy = vec![0.0; 2 * 6];
    m.goal
        .sample(2, &flat(&g.goalnet.z), &flat(&g.goalnet.cond), &mut gy)
        .unwrap();
    let err = max_rel(&gy, &flat(&g.goalnet.y));
    assert!(err < 1e-3, "GoalNet differs from torch by {err}");
}

#[test]
fn a_batch_equals_its_rows_one_at_a_time() {
    let mut m = models();
    let n = 5;
    let x1: Vec<f32> = (0..n * STATE_DIM)
        .map(|i| m.motion.x1.mean[i % STATE_DIM] + ((i * 7919) % 13) as f32 * 0.01)
        .collect();
    let x2: Vec<f32> = (0..n * VOXEL_DIM)
        .map(|i| ((i * 104729) % 17) as f32 * 0.05)
        .collect();
    let z: Vec<f32> = (0..n * 64)
        .map(|i| ((i % 11) as f32 - 5.0) * 0.02)
        .collect();
    let mut batch = vec![0.0; n * STATE_DIM];
    m.motion.predict(n, &z, &x1, &x2, &mut batch).unwrap();
    for r in 0..n {
        let mut one = vec![0.0; STATE_DIM];
        m.motion
            .predict(
                1,
                &z[r * 64..(r + 1) * 64],
                &x1[r * STATE_DIM..(r + 1) * STATE_DIM],
                &x2[r * VOXEL_DIM..(r + 1) * VOXEL_DIM],
                &mut one,
            )
            .unwrap();
        let err = max_rel(&one, &batch[r * STATE_DIM..(r + 1) * STATE_DIM]);
        assert!(err < 1e-4, "row {r}: {err}");
    }
}

#[test]
fn wrong_buffer_sizes_are_errors() {
    let mut m = models();
    let mut y = vec![0.0; STATE_DIM];
    let e = m
        .motion
        .predict(
            1,
            &[0.0; 63],
            &[0.0; STATE_DIM],
            &vec![0.0; VOXEL_DIM],
            &mut y,
        )
        .unwrap_err();
    assert!(e.to_string().contains("MotionNet z"), "{e}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &p);
        } else {
            std::fs::copy(e.path(), p).unwrap();
        }
    }
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hsi-runtime-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    copy_dir(&shipped_dir(), &d);
    d
}

#[test]
fn a_model_with_the_wrong_interface_is_named_in_the_error() {
    let d = scratch("swap");
    std::fs::copy(d.join("goalnet.onnx"), d.join("motionnet.onnx")).unwrap();
    let e = SampModels::load(&d, 1)
        .err()
        .expect("GoalNet posing as MotionNet must fail")
        .to_string();
    assert!(e.contains("motionnet.onnx") && e.contains("`z`"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn malformed_model_and_norm_files_are_errors_naming_the_file() {
    let d = scratch("bad");
    std::fs::write(d.join("norm_data/MotionNet/x1std.bin"), [0u8; 10]).unwrap();
    let e = SampModels::load(&d, 1)
        .err()
        .expect("short norm file")
        .to_string();
    assert!(e.contains("x1std.bin") && e.contains("10 bytes"), "{e}");
    let d2 = scratch("garbage");
    std::fs::write(d2.join("motionnet.onnx"), b"not a model").unwrap();
    let e = SampModels::load(&d2, 1)
        .err()
        .expect("garbage model")
        .to_string();
    assert!(e.contains("motionnet.onnx"), "{e}");
    let mut nan = vec![0u8; STATE_DIM * 4];
    nan[0..4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(d.join("norm_data/MotionNet/x1std.bin"), &nan).unwrap();
    let e = SampModels::load(&d, 1).err().expect("NaN norm").to_string();
    assert!(e.contains("not finite"), "{e}");
    let e = SampModels::load(Path::new("/nonexistent/models"), 1)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("/nonexistent/models"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
    std::fs::remove_dir_all(&d2).unwrap();
}
