//! Every DeepMimic clip imports and retargets onto the canonical skeleton of the Anny body:
//! bone lengths stay the rest lengths, feet stay near the ground in locomotion, and walking
//! moves forward (+Z).
#![allow(clippy::unwrap_used)]

use hsi_core::body::{BodyModel, BodyShape};
use hsi_core::motion::{joint_positions, load_deepmimic};
use hsi_core::skeleton::{JOINT_COUNT, PARENTS, joint_index};
use hsi_integration_tests::shared_data;

/// The shipped body at its mean shape.
fn rest_body() -> BodyShape {
    let model = BodyModel::load(&BodyModel::default_path()).unwrap();
    let mut shape = BodyShape::default();
    model.shape(&[], &mut shape).unwrap();
    shape
}

#[test]
fn deepmimic_clips_import_and_retarget() {
    let Some(data) = shared_data() else { return };
    let shape = rest_body();
    let ground = shape.ground_y();
    let dir = data.join("motions/deepmimic");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "txt"))
        .collect();
    files.sort();
    assert!(files.len() >= 15, "{} clips", files.len());
    let (la, ra) = (
        joint_index("left_ankle").unwrap(),
        joint_index("right_ankle").unwrap(),
    );
    for f in &files {
        let clip = load_deepmimic(f, &shape.rest_joints, ground).unwrap();
        assert!(clip.frame_count() > 10, "{}", clip.name);
        assert!(
            clip.fps > 5.0 && clip.fps < 200.0,
            "{}: {} fps",
            clip.name,
            clip.fps
        );
        let mut worst_len = 0.0f32;
        let mut min_ankle = f32::INFINITY;
        for p in &clip.poses {
            let pos = joint_positions(&shape.rest_joints, p);
            for j in 1..JOINT_COUNT {
                let par = PARENTS[j] as usize;
                let rest_len = (shape.rest_joints[j] - shape.rest_joints[par]).length();
                worst_len = worst_len.max(((pos[j] - pos[par]).length() - rest_len).abs());
            }
            min_ankle = min_ankle.min(pos[la].y.min(pos[ra].y) - ground);
        }
        assert!(
            worst_len < 1e-3,
            "{}: bone length changed by {worst_len}",
            clip.name
        );
        let first = joint_positions(&shape.rest_joints, &clip.poses[0])[0];
        let last = joint_positions(&shape.rest_joints, clip.poses.last().unwrap())[0];
        eprintln!(
            "{:16} {:4} frames {:5.1} fps, lowest ankle {:6.3} m above ground, pelvis moved ({:+.2}, {:+.2}, {:+.2}) m, bone error {worst_len:.1e} m",
            clip.name,
            clip.frame_count(),
            clip.fps,
            min_ankle,
            last.x - first.x,
            last.y - first.y,
            last.z - first.z
        );
        if clip.name == "walk" || clip.name == "run" {
            assert!(
                last.z - first.z > 0.5,
                "{} does not move forward",
                clip.name
            );
            let rest_ankle = shape.rest_joints[la].y - ground;
            assert!(
                (min_ankle - rest_ankle).abs() < 0.06,
                "{}: lowest ankle {min_ankle} vs rest {rest_ankle}",
                clip.name
            );
        }
    }
}

#[test]
fn cmu_bvh_clips_import_and_retarget() {
    use hsi_core::motion::{CMU_SCALE_M, load_bvh};
    let Some(data) = shared_data() else { return };
    let shape = rest_body();
    let ground = shape.ground_y();
    for name in ["113_15", "143_10"] {
        let clip = load_bvh(
            &data.join(format!("motions/cmu/{name}.bvh")),
            &shape.rest_joints,
            ground,
            CMU_SCALE_M,
        )
        .unwrap();
        let mut worst_len = 0.0f32;
        let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
        let mut min_foot = f32::INFINITY;
        let la = joint_index("left_ankle").unwrap();
        for p in &clip.poses {
            let pos = joint_positions(&shape.rest_joints, p);
            for j in 1..JOINT_COUNT {
                let par = PARENTS[j] as usize;
                let rest_len = (shape.rest_joints[j] - shape.rest_joints[par]).length();
                worst_len = worst_len.max(((pos[j] - pos[par]).length() - rest_len).abs());
            }
            lo = lo.min(pos[0].y - ground);
            hi = hi.max(pos[0].y - ground);
            min_foot = min_foot.min(pos[la].y - ground);
        }
        let first = joint_positions(&shape.rest_joints, &clip.poses[0])[0];
        let last = joint_positions(&shape.rest_joints, clip.poses.last().unwrap())[0];
        eprintln!(
            "{name}: {} frames {:.0} fps, pelvis height {lo:.2}-{hi:.2} m, lowest left ankle {min_foot:.3} m, pelvis moved {:.2} m, bone error {worst_len:.1e} m",
            clip.frame_count(),
            clip.fps,
            (last - first).length()
        );
        assert!(worst_len < 1e-3);
        assert!(clip.fps > 29.0 && clip.fps < 121.0);
        // Standing pelvis about the rest hip height; the chair clip sits (pelvis lower).
        assert!(hi > 0.7 && hi < 1.2, "{name}: pelvis up to {hi}");
        if name == "113_15" {
            assert!(lo < 0.7 * hi, "{name} never sits: {lo} vs {hi}");
        }
        assert!(
            min_foot > -0.05 && min_foot < 0.2,
            "{name}: ankle at {min_foot}"
        );
    }
}

#[test]
fn malformed_bvh_names_the_joint() {
    use hsi_core::motion::{CMU_SCALE_M, load_bvh};
    let shape = rest_body();
    let dir = std::env::temp_dir().join(format!("hsi-bvh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "channels.bvh",
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\nJOINT LeftUpLeg\n{\nOFFSET 1 -1 0\nCHANNELS 2 Zrotation Yrotation\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.033\n0 0 0 0 0 0 0 0\n",
            "LeftUpLeg",
        ),
        (
            "names.bvh",
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\nJOINT Thigh\n{\nOFFSET 1 -1 0\nCHANNELS 3 Zrotation Yrotation Xrotation\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.033\n0 0 0 0 0 0 0 0 0\n",
            "LeftUpLeg",
        ),
        (
            "count.bvh",
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n}\nMOTION\nFrames: 2\nFrame Time: 0.033\n0 0 0 0 0 0\n",
            "2 frames",
        ),
    ];
    for (file, text, needle) in cases {
        let p = dir.join(file);
        std::fs::write(&p, text).unwrap();
        let err = load_bvh(&p, &shape.rest_joints, 0.0, CMU_SCALE_M)
            .unwrap_err()
            .to_string();
        assert!(err.contains(file) && err.contains(needle), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
