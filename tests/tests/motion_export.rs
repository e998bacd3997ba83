//! `hsi motion export`'s file: a glTF reader that skins the exported mesh by the glTF rules
//! (node hierarchy, inverse bind matrices, JOINTS_0/WEIGHTS_0) reproduces the body model's own
//! LBS of the clip.
#![allow(clippy::unwrap_used)]

use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::glam::{EulerRot, Mat4, Quat, Vec3};
use hsi_core::io::motion_glb_bytes;
use hsi_core::motion::{MotionClip, Pose};
use hsi_core::skeleton::JOINT_COUNT;

fn clip() -> MotionClip {
    let poses = (0..12)
        .map(|k| {
            let t = k as f32 / 11.0;
            let mut p = Pose {
                root_translation: Vec3::new(0.1 * t, -0.05 * t, 0.8 * t),
                ..Pose::default()
            };
            for j in 0..JOINT_COUNT {
                let a = 0.6 * (t * 5.0 + j as f32).sin();
                p.rotations[j] = Quat::from_euler(EulerRot::XYZ, a, 0.5 * a, -0.3 * a);
            }
            p
        })
        .collect();
    MotionClip {
        name: "wave".into(),
        fps: 30.0,
        poses,
        contacts: vec![0; 12],
        labels: vec![],
        looping: false,
    }
}

#[test]
fn exported_glb_skins_like_the_body_model() {
    let model = BodyModel::load(&BodyModel::default_path()).unwrap();
    let mut shape = BodyShape::default();
    model.shape(&[0.5, -0.3], &mut shape).unwrap();
    let clip = clip();
    let bytes = motion_glb_bytes(&model, &shape, &clip).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    let buffers = [gltf.blob.clone().unwrap()];
    let doc = gltf.document;
    let skin = doc.skins().next().unwrap();
    let read = skin.reader(|b| Some(buffers[b.index()].as_slice()));
    let ibm: Vec<Mat4> = read
        .read_inverse_bind_matrices()
        .unwrap()
        .map(|m| Mat4::from_cols_array_2d(&m))
        .collect();
    let joint_nodes: Vec<usize> = skin.joints().map(|n| n.index()).collect();
    let mesh = doc.meshes().next().unwrap();
    let prim = mesh.primitives().next().unwrap();
    let r = prim.reader(|b| Some(buffers[b.index()].as_slice()));
    let positions: Vec<Vec3> = r.read_positions().unwrap().map(Vec3::from).collect();
    let joints: Vec<[u16; 4]> = r.read_joints(0).unwrap().into_u16().collect();
    let weights: Vec<[f32; 4]> = r.read_weights(0).unwrap().into_f32().collect();
    assert_eq!(positions.len(), model.vertex_count());
    let anim = doc.animations().next().unwrap();
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let mut worst = 0.0f32;
    let mut out = BodyOutput::default();
    for frame in [0usize, 5, 11] {
        // Node locals at this key.
        let mut local: Vec<(Vec3, Quat)> = nodes
            .iter()
            .map(|n| {
                let (t, q, _) = n.transform().decomposed();
                (Vec3::from(t), Quat::from_array(q))
            })
            .collect();
        for ch in anim.channels() {
            let node = ch.target().node().index();
            let rd = ch.reader(|b| Some(buffers[b.index()].as_slice()));
            match rd.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Rotations(q) => {
                    local[node].1 = Quat::from_array(q.into_f32().nth(frame).unwrap())
                }
                gltf::animation::util::ReadOutputs::Translations(t) => {
                    local[node].0 = Vec3::from(t.into_iter().nth(frame).unwrap())
                }
                _ => {}
            }
        }
        let mut world = vec![Mat4::IDENTITY; nodes.len()];
        fn visit(n: &gltf::Node, parent: Mat4, local: &[(Vec3, Quat)], world: &mut [Mat4]) {
            let (t, q) = local[n.index()];
            let m = parent * Mat4::from_rotation_translation(q, t);
            world[n.index()] = m;
            for c in n.children() {
                visit(&c, m, local, world);
            }
        }
        for root in doc.default_scene().unwrap().nodes() {
            visit(&root, Mat4::IDENTITY, &local, &mut world);
        }
        let p = clip.poses[frame];
        model
            .pose(
                &shape,
                &BodyPose {
                    rotations: p.rotations.map(|q| q.to_scaled_axis()),
                    translation: p.root_translation,
                },
                &mut out,
            )
            .unwrap();
        for v in 0..positions.len() {
            let mut m = Mat4::ZERO;
            for k in 0..4 {
                let j = joints[v][k] as usize;
                m += (world[joint_nodes[j]] * ibm[j]) * weights[v][k];
            }
            let got = m.transform_point3(positions[v]);
            worst = worst.max((got - out.vertices[v]).length());
        }
    }
    eprintln!(
        "glTF skinning vs body LBS: worst vertex {:.2} mm",
        worst * 1e3
    );
    // Four influences instead of up to seven: a few millimetres at most.
    assert!(worst < 0.01, "worst vertex error {worst} m");
}

#[test]
fn exporting_an_empty_clip_is_an_error() {
    let model = BodyModel::load(&BodyModel::default_path()).unwrap();
    let mut shape = BodyShape::default();
    model.shape(&[], &mut shape).unwrap();
    let mut c = clip();
    c.poses.clear();
    let err = motion_glb_bytes(&model, &shape, &c)
        .unwrap_err()
        .to_string();
    assert!(err.contains("wave") && err.contains("no frames"), "{err}");
}
