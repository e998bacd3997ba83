//! Policy loading errors name the file and the problem; evaluation reports are consistent;
//! the shipped policies run their tasks.
#![allow(clippy::unwrap_used)]

use hsi_physics_policy::eval::evaluate;
use hsi_physics_policy::objects::ObjectSource;
use hsi_physics_policy::policy::{OnnxPolicy, Policy, ZeroPolicy};
use hsi_physics_policy::reference::ReferenceMotion;
use hsi_physics_policy::{EnvConfig, StartKind, TaskKind};
use std::sync::Arc;

fn dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("hsi_policy_test_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn missing_or_wrong_cards_are_named() {
    let d = dir("missing");
    let e = OnnxPolicy::load(&d, 1).err().unwrap().to_string();
    assert!(e.contains("model_card.json"), "{e}");
    std::fs::write(
        d.join("model_card.json"),
        r#"{"task": "sit", "obs_dim": 99}"#,
    )
    .unwrap();
    let e = OnnxPolicy::load(&d, 1).err().unwrap().to_string();
    assert!(e.contains("obs_dim 99") && e.contains("141"), "{e}");
    std::fs::write(
        d.join("model_card.json"),
        r#"{"task": "dance", "obs_dim": 141}"#,
    )
    .unwrap();
    assert!(
        OnnxPolicy::load(&d, 1)
            .err()
            .unwrap()
            .to_string()
            .contains("dance")
    );
    std::fs::write(
        d.join("model_card.json"),
        r#"{"task": "sit", "obs_dim": 141}"#,
    )
    .unwrap();
    let e = OnnxPolicy::load(&d, 1).err().unwrap().to_string();
    assert!(e.contains("policy.onnx"), "{e}");
    std::fs::write(
        d.join("model_card.json"),
        r#"{"task": "sit", "obs_dim": 141, "observe_within_m": -1}"#,
    )
    .unwrap();
    let e = OnnxPolicy::load(&d, 1).err().unwrap().to_string();
    assert!(e.contains("observe_within_m -1"), "{e}");
    std::fs::write(d.join("model_card.json"), "not json").unwrap();
    assert!(OnnxPolicy::load(&d, 1).is_err());
}

#[test]
fn evaluation_counts_every_trial_once() {
    let r = Arc::new(ReferenceMotion::shipped().unwrap());
    let mut c = EnvConfig::new(TaskKind::Sit, 5);
    c.objects = ObjectSource::Procedural { held_out: true };
    let mut p = ZeroPolicy(TaskKind::Sit.obs_dim());
    let mut calls = 0;
    let (report, trials) = evaluate(&c, &mut p, 6, 1, r.clone(), &mut |_, _| calls += 1).unwrap();
    assert_eq!(report.trials, 6);
    assert_eq!(trials.len(), 6);
    assert!(calls >= 1);
    // The zero action kneels and falls: no success, every trial ends by falling.
    assert_eq!(report.success_rate, 0.0);
    assert_eq!(report.precision_cm, None);
    assert!(report.fall_rate > 0.99);
    // Start distances follow the configured range (the box centre sits within the object's
    // extent of where it was placed).
    for t in &trials {
        let (lo, hi) = c.distance_m;
        assert!(
            t.start_distance_m > lo - 1.5 && t.start_distance_m < hi + 1.5,
            "{}",
            t.start_distance_m
        );
    }
    assert!(report.observe_within_m.is_none());
    // The per-start rates split the same trials.
    let split: usize = report.by_start.iter().map(|b| b.trials).sum();
    assert_eq!(split, 6);
    for b in &report.by_start {
        let of: Vec<_> = trials.iter().filter(|t| t.start == b.start).collect();
        assert_eq!(of.len(), b.trials, "{:?}", b.start);
        let fell = of.iter().filter(|t| t.fell).count() as f64 / of.len() as f64;
        assert_eq!(b.fall_rate, fell, "{:?}", b.start);
    }
    // The per-object rates split the same trials, by the procedural kinds' names.
    let split: usize = report.by_object.iter().map(|b| b.trials).sum();
    assert_eq!(split, 6);
    let kinds = ["armchair", "chair", "l_sofa", "low_stool", "sofa"];
    assert!(
        report
            .by_object
            .windows(2)
            .all(|w| w[0].object < w[1].object)
    );
    for b in &report.by_object {
        assert!(kinds.contains(&b.object.as_str()), "{}", b.object);
        let of: Vec<_> = trials.iter().filter(|t| t.object == b.object).collect();
        assert_eq!(of.len(), b.trials, "{}", b.object);
        let d = of
            .iter()
            .map(|t| 100.0 * f64::from(t.final_distance_m))
            .sum::<f64>()
            / of.len() as f64;
        assert!((b.final_distance_cm - d).abs() < 1e-9, "{}", b.object);
        // Every sit target lies on its seat, behind the front edge.
        assert!(
            of.iter()
                .all(|t| t.seat_depth_m.is_some_and(|d| d > 0.05 && d < 2.0)),
            "{}",
            b.object
        );
        assert!(b.seat_depth_m.is_some());
    }
    // The final seat offset is the final distance, in the seat's frame.
    for t in &trials {
        let o = glam::Vec3::from_array(t.final_seat_offset_m.unwrap());
        assert!((o.length() - t.final_distance_m).abs() < 1e-4, "{o}");
    }
    // Hybrid initialisation: some rest-pose starts and some reference starts.
    let mut c16 = c.clone();
    c16.seed = 6;
    let (_, many) = evaluate(&c16, &mut p, 16, 2, r.clone(), &mut |_, _| {}).unwrap();
    assert!(many.iter().any(|t| t.start == StartKind::Rest));
    assert!(many.iter().any(|t| t.start != StartKind::Rest));
    assert!(many.iter().all(|t| t.start != StartKind::OnObject));
    let (again, _) = evaluate(&c, &mut p, 6, 2, r, &mut |_, _| {}).unwrap();
    assert_eq!(
        report.final_distance_cm, again.final_distance_cm,
        "deterministic across thread counts"
    );
}

#[test]
fn shipped_policies_drive_their_tasks() {
    // Every policy under assets/models/interphys/ loads for the task its folder names and
    // keeps a few of that task's environments finite for two seconds.
    let r = Arc::new(ReferenceMotion::shipped().unwrap());
    let mut shipped = 0;
    for task in TaskKind::ALL {
        let d = hsi_physics_policy::policy::shipped_dir(task);
        if !d.exists() {
            continue;
        }
        shipped += 1;
        let mut p = OnnxPolicy::load(&d, 1).unwrap();
        assert_eq!(p.obs_dim(), task.obs_dim(), "{}", d.display());
        let mut c = EnvConfig::new(task, 4);
        c.observe_within_m = p.observe_within_m();
        let n = 3;
        let mut v = hsi_physics_policy::VecEnv::new(&c, n, 1, r.clone()).unwrap();
        let mut act = vec![0.0; n * hsi_physics_policy::humanoid::DOF_COUNT];
        for _ in 0..60 {
            p.act(&v.obs, n, &mut act).unwrap();
            assert!(act.iter().all(|a| a.is_finite()), "{}", d.display());
            v.step(&act).unwrap();
            assert!(v.obs.iter().all(|x| x.is_finite()), "{}", d.display());
        }
    }
    assert!(shipped >= 1, "no shipped InterPhys policy");
}
