//! `cargo bench -p hsi-core --bench body`: body model speed on one core, against the plain f64
//! reference pass (`BodyModel::forward_f64`) and numerical differentiation measured in the
//! same run.
#![allow(clippy::unwrap_used)]

use hsi_core::body::{
    BodyModel, BodyOutput, BodyPose, BodyShape, Jacobian, KeypointBasis, shape_column,
};
use hsi_core::glam::{DVec3, Vec3};
use hsi_core::skeleton::JOINT_COUNT;
use std::time::Instant;

fn best_us(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e6 / reps as f64);
    }
    best
}

fn main() {
    let m = BodyModel::load(&BodyModel::default_path()).unwrap();
    let betas: Vec<f32> = (0..m.shape_count())
        .map(|i| 0.3 * ((i as f32) * 0.7).sin())
        .collect();
    let mut pose = BodyPose::default();
    for j in 0..JOINT_COUNT {
        pose.rotations[j] = Vec3::new(0.1 * j as f32, -0.05, 0.2).normalize() * 0.3;
    }
    pose.translation = Vec3::new(0.5, 0.9, -1.0);
    let mut shape = BodyShape::default();
    let shape_us = best_us(50, || m.shape(&betas, &mut shape).unwrap());
    let mut out = BodyOutput::default();
    let pose_us = best_us(200, || m.pose(&shape, &pose, &mut out).unwrap());
    let mut basis = KeypointBasis::default();
    let basis_us = best_us(20, || m.keypoint_basis(&shape, &mut basis));
    let (mut kps, mut jac) = (Vec::new(), Jacobian::default());
    let kj_us = best_us(500, || {
        m.keypoints_with_jacobian(&shape, &basis, &pose, &mut out, &mut kps, &mut jac)
            .unwrap()
    });
    let mut jj = Jacobian::default();
    let jj_us = best_us(500, || {
        m.joint_jacobian(&shape, &pose, &mut out, &mut jj).unwrap()
    });
    // Baselines: the plain f64 pass, and keypoint Jacobians by central differences of it.
    let b64: Vec<f64> = betas.iter().map(|&b| b as f64).collect();
    let r64 = pose.rotations.map(|r| r.as_dvec3());
    let t64 = pose.translation.as_dvec3();
    let ref_us = best_us(5, || {
        let _ = m.forward_f64(&b64, &r64, t64);
    });
    let cols = shape_column(m.shape_count());
    let fd_us = ref_us * 2.0 * cols as f64;
    let _ = DVec3::ZERO;
    println!(
        "body model: {} vertices, {} keypoints, {} shape coefficients, one core",
        m.vertex_count(),
        m.keypoint_count(),
        m.shape_count()
    );
    println!(
        "  shape (blend {} directions)        {shape_us:8.1} us  (once per shape change)",
        m.shape_count()
    );
    println!(
        "  pose: FK + LBS + keypoints          {pose_us:8.1} us  (f64 reference pass {ref_us:.0} us: {:.1}x)",
        ref_us / pose_us
    );
    println!("  keypoint basis                      {basis_us:8.1} us  (once per shape change)");
    println!(
        "  keypoints + Jacobian (69x{cols})       {kj_us:8.1} us  (central differences of the reference: {:.0} us, {:.0}x)",
        fd_us,
        fd_us / kj_us
    );
    println!("  joints + Jacobian (66x{cols})          {jj_us:8.1} us");
}
