//! The staged fit on a generated frame: it recovers the body, it is deterministic, and bad
//! input is an error.
#![allow(clippy::unwrap_used)]

use hsi_core::glam::Vec3;
use hsi_core::procedural::{FurnitureKind, FurnitureSpec};
use hsi_core::{Scene, Transform};
use hsi_fitting::energy::{Observation, ProxBody};
use hsi_fitting::metrics::mean_error_mm;
use hsi_fitting::prox::{FitConfig, FitSettings, fit, initial_params};
use hsi_fitting::synth::{BenchRoom, generate, shipped_clips};
use rand::SeedableRng;

fn body() -> ProxBody {
    ProxBody::shipped().unwrap()
}

/// A small room: floor, a sofa, a bed and a table, baked at 5 cm.
fn room() -> BenchRoom {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut scene = Scene::new("test_room");
    let floor = FurnitureSpec::Floor(hsi_core::procedural::furniture::FloorParams {
        size_x_m: 5.0,
        size_z_m: 5.0,
    });
    scene
        .add_procedural(
            "floor",
            floor,
            Transform::from_translation_yaw(Vec3::ZERO, 0.0),
        )
        .unwrap();
    for (kind, at, yaw) in [
        (FurnitureKind::Sofa, Vec3::new(-1.5, 0.0, -1.8), 0.0),
        (FurnitureKind::BedSingle, Vec3::new(1.4, 0.0, -1.0), 0.0),
        (FurnitureKind::Table, Vec3::new(0.0, 0.0, 1.2), 0.0),
    ] {
        let spec = FurnitureSpec::sample(kind, &mut rng);
        scene
            .add_procedural(
                format!("{kind:?}"),
                spec,
                Transform::from_translation_yaw(at, yaw),
            )
            .unwrap();
    }
    BenchRoom::new(scene, 0.05).unwrap()
}

fn posed(b: &ProxBody, x: &[f64]) -> hsi_core::body::BodyOutput {
    b.posed(x).unwrap()
}

#[test]
fn fits_recover_the_body_deterministically_and_reject_bad_input() {
    let b = body();
    let rooms = vec![room()];
    let clips = shipped_clips().unwrap();
    let frames = generate(&b, &clips, &rooms, 2, 3, &|_| {}).unwrap();
    assert_eq!(frames.len(), 2);
    let f = &frames[0];
    let gt = posed(&b, &f.gt);
    let scan = f.depth.segmented_points(&f.camera, &f.mask, 2000);
    assert!(!scan.is_empty());
    let obs = Observation {
        keypoints: &f.keypoints,
        camera: &f.camera,
        sdf: Some(&rooms[0].sdf),
        scan: Some(&scan),
    };
    let init = posed(&b, &initial_params(&b, &obs, FitConfig::Rgb).unwrap());
    let init_err = mean_error_mm(&init.joints, &gt.joints);
    let settings = FitSettings::default();
    let r = fit(&b, &obs, FitConfig::ProxD, &settings).unwrap();
    let out = posed(&b, &r.params);
    let err = mean_error_mm(&out.joints, &gt.joints);
    eprintln!(
        "{:?}: joint error {init_err:.0} mm at the start, {err:.0} mm fitted, {:.2} s",
        f.kind, r.seconds
    );
    assert!(r.energies.total.is_finite());
    assert!(
        err < 0.5 * init_err && err < 150.0,
        "PROX-D joint error {err} mm (start {init_err})"
    );
    assert_eq!(r.stages.len(), 7);
    // Deterministic: the same frame gives the same parameters, bit for bit.
    let again = fit(&b, &obs, FitConfig::ProxD, &settings).unwrap();
    assert_eq!(r.params, again.params);
    // Bad input.
    let no_scene = Observation { sdf: None, ..obs };
    assert!(
        fit(&b, &no_scene, FitConfig::Prox, &settings)
            .unwrap_err()
            .to_string()
            .contains("SDF")
    );
    let no_depth = Observation { scan: None, ..obs };
    assert!(
        fit(&b, &no_depth, FitConfig::Depth, &settings)
            .unwrap_err()
            .to_string()
            .contains("depth")
    );
    let mut empty = f.keypoints.clone();
    empty.points.iter_mut().for_each(|p| p[2] = 0.0);
    let blind = Observation {
        keypoints: &empty,
        ..obs
    };
    assert!(
        fit(&b, &blind, FitConfig::Rgb, &settings)
            .unwrap_err()
            .to_string()
            .contains("keypoints")
    );
}
