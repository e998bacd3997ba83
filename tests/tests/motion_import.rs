//! Every DeepMimic clip imports and retargets onto the canonical skeleton of the Anny body:
//! bone lengths stay the rest lengths, feet stay near the ground in locomotion, and walking
//! moves forward (+Z).
#![allow(clippy::unwrap_used)]

use hsi_core::body::{BodyModel, BodyShape};
use hsi_core::motion::{joint_positions, load_deepmimic};
use hsi_core::skeleton::{JOINT_COUNT, PARENTS, joint_index};
use hsi_integration_tests::shared_data;

#[test]
fn deepmimic_clips_import_and_retarget() {
    let Some(data) = shared_data() else { return };
    let model = BodyModel::load(&BodyModel::default_path()).unwrap();
    let mut shape = BodyShape::default();
    model.shape(&[], &mut shape).unwrap();
    let ground = shape
        .rest_vertices
        .iter()
        .map(|v| v.y)
        .fold(f32::INFINITY, f32::min);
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
