//! The body model against the numpy reference written by `python/train/body/export_anny.py`
//! (an independent forward pass), plus its error contract.
#![allow(clippy::unwrap_used)]

use hsi_core::body::safetensors::SafeTensors;
use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::glam::Vec3;
use hsi_core::skeleton::JOINT_COUNT;

fn model() -> BodyModel {
    BodyModel::load(&BodyModel::default_path()).unwrap()
}

#[test]
fn forward_matches_the_numpy_reference() {
    let m = model();
    assert_eq!(m.vertex_count(), 13718);
    assert_eq!(m.faces.len(), 27420);
    assert_eq!(m.keypoint_count(), 23);
    let path = BodyModel::default_path().with_file_name("reference.safetensors");
    let bytes = std::fs::read(&path).unwrap();
    let st = SafeTensors::parse(&bytes).unwrap();
    let (betas, bs) = st.f32("betas").unwrap();
    let (pose, _) = st.f32("pose_axis_angle").unwrap();
    let (trans, _) = st.f32("translation").unwrap();
    let (verts, _) = st.f32("vertices").unwrap();
    let (joints, _) = st.f32("joints").unwrap();
    let (kps, _) = st.f32("keypoints").unwrap();
    let (cases, k) = (bs[0], bs[1]);
    let nv = m.vertex_count();
    let mut shape = BodyShape::default();
    let mut out = BodyOutput::default();
    let mut worst = [0.0f32; 3];
    for c in 0..cases {
        m.shape(&betas[c * k..(c + 1) * k], &mut shape).unwrap();
        let mut p = BodyPose::default();
        for j in 0..JOINT_COUNT {
            let o = (c * JOINT_COUNT + j) * 3;
            p.rotations[j] = Vec3::new(pose[o], pose[o + 1], pose[o + 2]);
        }
        p.translation = Vec3::new(trans[3 * c], trans[3 * c + 1], trans[3 * c + 2]);
        m.pose(&shape, &p, &mut out).unwrap();
        for v in 0..nv {
            let o = (c * nv + v) * 3;
            let r = Vec3::new(verts[o], verts[o + 1], verts[o + 2]);
            worst[0] = worst[0].max((out.vertices[v] - r).abs().max_element());
        }
        for j in 0..JOINT_COUNT {
            let o = (c * JOINT_COUNT + j) * 3;
            let r = Vec3::new(joints[o], joints[o + 1], joints[o + 2]);
            worst[1] = worst[1].max((out.joints[j] - r).abs().max_element());
        }
        for q in 0..m.keypoint_count() {
            let o = (c * m.keypoint_count() + q) * 3;
            let r = Vec3::new(kps[o], kps[o + 1], kps[o + 2]);
            worst[2] = worst[2].max((out.keypoints[q] - r).abs().max_element());
        }
    }
    eprintln!(
        "max |rust - numpy|: vertices {:e} m, joints {:e} m, keypoints {:e} m",
        worst[0], worst[1], worst[2]
    );
    assert!(worst.iter().all(|&w| w <= 1e-5), "{worst:?}");
}

#[test]
fn rest_pose_reproduces_the_template_and_stands_upright() {
    let m = model();
    let mut shape = BodyShape::default();
    m.shape(&[], &mut shape).unwrap();
    let mut out = BodyOutput::default();
    m.pose(&shape, &BodyPose::default(), &mut out).unwrap();
    for (a, b) in out.vertices.iter().zip(&shape.rest_vertices) {
        assert!((*a - *b).length() < 1e-5);
    }
    // Y up: the head is above the feet, the body's left (+X) holds the left wrist.
    let head = out.joints[17];
    let ankle = out.joints[3];
    assert!(head.y - ankle.y > 1.2, "{head} {ankle}");
    assert!(out.joints[15].x > 0.2 && out.joints[21].x < -0.2);
    // Facing +Z: the nose keypoint is in front of the head joint.
    assert!(out.keypoints[0].z > head.z);
}

#[test]
fn bad_parameters_and_files_are_typed_errors() {
    let m = model();
    let mut shape = BodyShape::default();
    assert!(
        m.shape(&vec![0.0; m.shape_count() + 1], &mut shape)
            .is_err()
    );
    assert!(m.shape(&[f32::NAN], &mut shape).is_err());
    m.shape(&[], &mut shape).unwrap();
    let mut out = BodyOutput::default();
    let mut p = BodyPose::default();
    p.rotations[3].x = f32::INFINITY;
    assert!(m.pose(&shape, &p, &mut out).is_err());
    assert!(
        m.pose(&BodyShape::default(), &BodyPose::default(), &mut out)
            .is_err()
    );

    let dir = std::env::temp_dir().join(format!("hsi-body-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = BodyModel::default_path();
    let bytes = std::fs::read(&src).unwrap();
    std::fs::copy(src.with_extension("json"), dir.join("cut.json")).unwrap();
    std::fs::write(dir.join("cut.safetensors"), &bytes[..bytes.len() / 2]).unwrap();
    let err = BodyModel::load(&dir.join("cut.safetensors"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("cut.safetensors"), "{err}");
    let err = BodyModel::load(&dir.join("missing.safetensors"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("missing"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
