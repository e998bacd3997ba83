//! Every DeepMimic clip imports and retargets onto the canonical skeleton of the Anny body:
//! bone lengths stay the rest lengths, feet stay near the ground in locomotion, and walking
//! moves forward (+Z).
#![allow(clippy::unwrap_used)]

use hsi_core::body::{BodyModel, BodyShape};
use hsi_core::glam::Vec2;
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

/// The largest change of any bone length over a clip, metres.
fn bone_length_error(shape: &BodyShape, clip: &hsi_core::motion::MotionClip) -> f32 {
    let mut worst = 0.0f32;
    for p in &clip.poses {
        let pos = joint_positions(&shape.rest_joints, p);
        for j in 1..JOINT_COUNT {
            let par = PARENTS[j] as usize;
            let rest_len = (shape.rest_joints[j] - shape.rest_joints[par]).length();
            worst = worst.max(((pos[j] - pos[par]).length() - rest_len).abs());
        }
    }
    worst
}

#[test]
fn mesh2motion_clips_import_and_retarget() {
    use hsi_core::motion::{foot_skating, load_gltf};
    let Some(data) = shared_data() else { return };
    let shape = rest_body();
    let ground = shape.ground_y();
    for (file, expect) in [
        ("human-base-animations.glb", 50),
        ("human-addon-animations.glb", 37),
    ] {
        let clips = load_gltf(
            &data.join("motions/mesh2motion").join(file),
            &shape.rest_joints,
            ground,
            None,
        )
        .unwrap();
        assert_eq!(clips.len(), expect, "{file}");
        for clip in &clips {
            let first = joint_positions(&shape.rest_joints, &clip.poses[0]);
            let last = joint_positions(&shape.rest_joints, clip.poses.last().unwrap());
            let min_foot = clip
                .poses
                .iter()
                .map(|p| {
                    let q = joint_positions(&shape.rest_joints, p);
                    q[4].y.min(q[8].y) - ground
                })
                .fold(f32::INFINITY, f32::min);
            let sk = foot_skating(clip, &shape.rest_joints);
            let bone = bone_length_error(&shape, clip);
            eprintln!(
                "{file:28} {:24} {:4} frames {:4.0} fps {:9} pelvis y {:.2} moved ({:+.2},{:+.2}) m, lowest toe {:+.3} m, {:2} stance runs, worst skate {:.3} m, bone err {bone:.1e} m",
                clip.name,
                clip.frame_count(),
                clip.fps,
                clip.labels.join(","),
                first[0].y - ground,
                last[0].x - first[0].x,
                last[0].z - first[0].z,
                min_foot,
                sk.runs.len(),
                sk.max_m(),
            );
            assert!(bone < 1e-3, "{}: bone length error {bone}", clip.name);
            assert!(clip.poses.iter().all(|p| p.root_translation.is_finite()));
            // Mesh2Motion keys at 24 fps; held poses (keys over 0.1 s apart) sample at 30.
            assert!(
                clip.fps == 24.0 || clip.fps == 30.0,
                "{}: {} fps",
                clip.name,
                clip.fps
            );
            match clip.name.as_str() {
                "Walk_Loop" | "Jog_Fwd_Loop" => {
                    // Root motion reconstructed forward, feet planted while in stance.
                    let speed = (last[0].z - first[0].z) / clip.duration_s();
                    assert!(speed > 0.8, "{}: {speed} m/s", clip.name);
                    assert!(
                        sk.runs.len() >= 2,
                        "{}: {} stance runs",
                        clip.name,
                        sk.runs.len()
                    );
                    assert!(sk.max_m() <= 0.02, "{}: skates {} m", clip.name, sk.max_m());
                    assert!(min_foot.abs() < 0.05, "{}: toe at {min_foot}", clip.name);
                }
                "Idle_Loop" | "Sitting_Idle_Loop" => {
                    assert!((last[0] - first[0]).length() < 0.02, "{} drifts", clip.name)
                }
                "Sleeping" => {
                    // Lying on the floor: the pelvis near the ground.
                    assert!(
                        first[0].y - ground < 0.2,
                        "Sleeping pelvis at {}",
                        first[0].y - ground
                    )
                }
                _ => {}
            }
            if clip.name == "Sitting_Idle_Loop" {
                let h = first[0].y - ground;
                assert!(h > 0.4 && h < 0.7, "seated pelvis at {h}");
            }
        }
    }
}

#[test]
fn gltf_without_animations_or_with_unknown_joints_is_a_typed_error() {
    use hsi_core::HsiError;
    use hsi_core::motion::load_gltf;
    let shape = rest_body();
    if let Some(data) = shared_data() {
        let p = data.join("motions/mesh2motion/model-human.glb");
        match load_gltf(&p, &shape.rest_joints, 0.0, None) {
            Err(HsiError::MotionFile { reason, .. }) => assert!(reason.contains("no animations")),
            other => panic!("{other:?}"),
        }
    }
    // One node, one rotation track, names no map knows.
    use base64::Engine as _;
    let mut bin = Vec::new();
    for v in [0.0f32, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0] {
        bin.extend_from_slice(&v.to_le_bytes());
    }
    let uri = format!(
        "data:application/octet-stream;base64,{}",
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "Hips"}],
        "buffers": [{"byteLength": bin.len(), "uri": uri}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 8},
            {"buffer": 0, "byteOffset": 8, "byteLength": 32}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 2, "type": "SCALAR", "min": [0.0], "max": [1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC4"}
        ],
        "animations": [{
            "name": "Wave",
            "samplers": [{"input": 0, "output": 1}],
            "channels": [{"sampler": 0, "target": {"node": 0, "path": "rotation"}}]
        }]
    });
    let dir = std::env::temp_dir().join(format!("hsi-gltf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("odd_rig.gltf");
    std::fs::write(&p, serde_json::to_vec(&doc).unwrap()).unwrap();
    let err = load_gltf(&p, &shape.rest_joints, 0.0, None).unwrap_err();
    let text = err.to_string();
    match err {
        HsiError::MotionJoint { clip, joint, .. } => {
            assert_eq!(clip, "odd_rig");
            assert_eq!(joint, "DEF-hips");
        }
        other => panic!("{other:?}"),
    }
    assert!(
        text.contains("odd_rig.gltf") && text.contains("DEF-hips"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn amp_clips_import_and_map_both_ways() {
    use hsi_core::motion::{PhysMapping, load_amp, load_amp_npy};
    let Some(data) = shared_data() else { return };
    let shape = rest_body();
    let ground = shape.ground_y();
    for name in ["walk", "run", "hop", "dance"] {
        let path = data.join(format!("humanoid/amp_motions/amp_humanoid_{name}.npy"));
        let phys = load_amp_npy(&path).unwrap();
        assert!(phys.poses.len() > 10 && phys.fps > 10.0, "{name}");
        let clip = load_amp(&path, &shape.rest_joints, ground).unwrap();
        let bone = bone_length_error(&shape, &clip);
        let first = joint_positions(&shape.rest_joints, &clip.poses[0]);
        let last = joint_positions(&shape.rest_joints, clip.poses.last().unwrap());
        let min_ankle = clip
            .poses
            .iter()
            .map(|p| {
                let q = joint_positions(&shape.rest_joints, p);
                q[3].y.min(q[7].y) - ground
            })
            .fold(f32::INFINITY, f32::min);
        // physics -> canonical -> physics: body rotations and the pelvis come back.
        let map = PhysMapping::new(&phys.skeleton, &shape.rest_joints, ground);
        let (mut rot_err, mut pos_err) = (0.0f32, 0.0f32);
        for p in &phys.poses {
            let back = map.phys_from_canonical(&map.canonical_from_phys(p));
            let (a, b) = (p.world_rotations(), back.world_rotations());
            for k in 0..15 {
                // 2 asin |vec(a^-1 b)|: exact near zero, where acos of the dot is not.
                let d = a[k].inverse() * b[k];
                rot_err = rot_err.max(2.0 * d.xyz().length().min(1.0).asin());
            }
            pos_err = pos_err.max((p.root_translation - back.root_translation).length());
        }
        eprintln!(
            "amp {name:6} {:4} frames {:.0} fps, pelvis moved ({:+.2}, {:+.2}) m, lowest ankle {min_ankle:.3} m, bone err {bone:.1e} m, round trip {:.1e} rad / {:.1e} m",
            clip.frame_count(),
            clip.fps,
            last[0].x - first[0].x,
            last[0].z - first[0].z,
            rot_err,
            pos_err
        );
        assert!(bone < 1e-3);
        assert!(
            rot_err < 2e-3 && pos_err < 1e-4,
            "{name}: {rot_err} rad, {pos_err} m"
        );
        assert!(
            min_ankle > -0.05 && min_ankle < 0.2,
            "{name}: ankle at {min_ankle}"
        );
        if name == "walk" || name == "run" {
            let d = Vec2::new(last[0].x - first[0].x, last[0].z - first[0].z).length();
            assert!(d > 0.5, "{name} moved {d} m");
        }
    }
}

#[test]
fn canonical_poses_map_to_the_physics_humanoid_keeping_bone_directions() {
    use hsi_core::motion::{
        PHYS_BODY_NAMES, PHYS_CANONICAL, PhysMapping, PhysSkeleton, load_deepmimic,
    };
    let Some(data) = shared_data() else { return };
    let shape = rest_body();
    let ground = shape.ground_y();
    let clip = load_deepmimic(
        &data.join("motions/deepmimic/humanoid3d_walk.txt"),
        &shape.rest_joints,
        ground,
    )
    .unwrap();
    let skel = PhysSkeleton::amp();
    let map = PhysMapping::new(&skel, &shape.rest_joints, ground);
    // Limb bones (parent body -> child body) point where the canonical bones point.
    let limbs = [
        ("right_upper_arm", "right_lower_arm"),
        ("right_lower_arm", "right_hand"),
        ("left_upper_arm", "left_lower_arm"),
        ("left_lower_arm", "left_hand"),
        ("right_thigh", "right_shin"),
        ("right_shin", "right_foot"),
        ("left_thigh", "left_shin"),
        ("left_shin", "left_foot"),
    ];
    let body = |n: &str| PHYS_BODY_NAMES.iter().position(|&b| b == n).unwrap();
    let joint = |b: usize| joint_index(PHYS_CANONICAL[b]).unwrap();
    let mut worst = 0.0f32;
    for p in &clip.poses {
        let phys = map.phys_from_canonical(p);
        let bp = skel.positions(&phys);
        let jp = joint_positions(&shape.rest_joints, p);
        for (a, b) in limbs {
            let (a, b) = (body(a), body(b));
            let dp = (bp[b] - bp[a]).normalize();
            let dj = (jp[joint(b)] - jp[joint(a)]).normalize();
            worst = worst.max(dp.angle_between(dj));
        }
    }
    eprintln!(
        "canonical -> physics limb direction error: {:.2} deg",
        worst.to_degrees()
    );
    assert!(worst < 2f32.to_radians(), "{} deg", worst.to_degrees());
}

#[test]
fn an_npy_that_is_not_a_skeleton_motion_is_a_typed_error() {
    use hsi_core::HsiError;
    use hsi_core::motion::load_amp_npy;
    let dir = std::env::temp_dir().join(format!("hsi-npy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("plain.npy");
    let mut h = "{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }".to_string();
    while !(10 + h.len() + 1).is_multiple_of(64) {
        h.push(' ');
    }
    h.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(h.len() as u16).to_le_bytes());
    bytes.extend_from_slice(h.as_bytes());
    bytes.extend_from_slice(&[0u8; 8]);
    std::fs::write(&p, &bytes).unwrap();
    match load_amp_npy(&p) {
        Err(e @ HsiError::MotionFile { .. }) => {
            let t = e.to_string();
            assert!(
                t.contains("plain.npy") && t.contains("skeleton_tree"),
                "{t}"
            );
        }
        other => panic!("{other:?}"),
    }
    std::fs::write(&p, b"not numpy").unwrap();
    assert!(
        load_amp_npy(&p)
            .unwrap_err()
            .to_string()
            .contains("plain.npy")
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
