//! Exact BVH queries equal brute force; signs are right on closed meshes and survive holes.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use hsi_core::glam::Vec3;
use hsi_core::procedural::{RoomKind, generate_room};
use hsi_sdf::{SceneBvh, SignMode, signed_distance};

#[test]
fn closest_point_equals_brute_force_on_a_generated_room() {
    let room = generate_room(RoomKind::Cluttered, 5).unwrap();
    let bvh = SceneBvh::build(&room).unwrap();
    let b = room.world_aabb();
    let mut rng = Rng(7);
    let mut worst = 0.0f32;
    for _ in 0..10_000 {
        let p = rng.in_box(b.min - Vec3::splat(0.5), b.max + Vec3::splat(0.5));
        let fast = bvh.closest(p);
        let slow = bvh.closest_brute_force(p);
        worst = worst.max((fast.distance_m - slow.distance_m).abs());
    }
    eprintln!("generated room: 10000 points, max |bvh - brute| = {worst:e} m");
    assert!(worst <= 1e-5);
}

#[test]
fn batched_closest_points_equal_single_queries_and_brute_force() {
    let room = generate_room(RoomKind::Living, 3).unwrap();
    let bvh = SceneBvh::build(&room).unwrap();
    let b = room.world_aabb();
    let mut rng = Rng(11);
    let mut points: Vec<Vec3> = (0..5000)
        .map(|_| rng.in_box(b.min - Vec3::splat(0.3), b.max + Vec3::splat(0.3)))
        .collect();
    points.push(Vec3::NAN);
    let mut out = Vec::new();
    bvh.closest_batch(&points, &mut out);
    assert_eq!(out.len(), points.len());
    for (p, c) in points.iter().zip(&out).take(5000) {
        let single = bvh.closest(*p);
        let brute = bvh.closest_brute_force(*p);
        assert!((c.distance_m - single.distance_m).abs() <= 1e-6, "{p}");
        assert!((c.distance_m - brute.distance_m).abs() <= 1e-5, "{p}");
        assert!((c.point.distance(*p) - c.distance_m).abs() <= 1e-5);
    }
    bvh.closest_batch(&[], &mut out);
    assert!(out.is_empty());
}

#[test]
fn signs_are_exact_on_closed_meshes() {
    let sphere = icosphere(3);
    let bvh = bvh_of(&sphere);
    let mut rng = Rng(11);
    for mode in [SignMode::Winding, SignMode::PseudoNormal] {
        let mut wrong = 0;
        for _ in 0..10_000 {
            let p = rng.in_box(Vec3::splat(-1.5), Vec3::splat(1.5));
            let (d, _) = signed_distance(&bvh, p, mode);
            if (d < 0.0) != inside_convex(&sphere, p) {
                wrong += 1;
            }
        }
        assert_eq!(wrong, 0, "{mode:?} on the icosphere");
    }
    // Two overlapping closed boxes: the winding number still says inside (it counts 2).
    let mut tris = box_tris(Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0));
    tris.extend(box_tris(Vec3::new(0.5, 0.2, 0.2), Vec3::new(1.5, 0.8, 0.8)));
    let bvh = bvh_of(&tris);
    let inside = |p: Vec3| {
        (p.cmpgt(Vec3::ZERO).all() && p.cmplt(Vec3::ONE).all())
            || (p.cmpgt(Vec3::new(0.5, 0.2, 0.2)).all() && p.cmplt(Vec3::new(1.5, 0.8, 0.8)).all())
    };
    let mut wrong = 0;
    for _ in 0..10_000 {
        let p = rng.in_box(Vec3::splat(-0.5), Vec3::new(2.0, 1.5, 1.5));
        let (d, _) = signed_distance(&bvh, p, SignMode::Winding);
        if (d < 0.0) != inside(p) {
            wrong += 1;
        }
    }
    assert_eq!(wrong, 0, "winding on overlapping boxes");
}

#[test]
fn fast_winding_number_agrees_with_exact_sum() {
    let sphere = icosphere(4);
    let bvh = bvh_of(&sphere);
    let mut rng = Rng(3);
    for _ in 0..500 {
        let p = rng.in_box(Vec3::splat(-2.0), Vec3::splat(2.0));
        let fast = bvh.winding_number(p);
        let exact = bvh.winding_number_exact(p);
        // First-order dipoles with beta = 2: a few percent near the surface, far below the 0.5 threshold.
        assert!((fast - exact).abs() < 0.05, "{p}: {fast} vs {exact}");
    }
}

/// Delete 5 % of a closed mesh's triangles; points more than two voxels (of a 128^3 grid over
/// the mesh's box) from any hole keep the right sign at least 99 % of the time.
#[test]
fn winding_sign_survives_holes() {
    let sphere = icosphere(4);
    let mut rng = Rng(99);
    let mut kept = Vec::new();
    let mut holes = Vec::new();
    for t in &sphere {
        if rng.next_f32() < 0.05 {
            holes.push(*t);
        } else {
            kept.push(*t);
        }
    }
    let bvh = bvh_of(&kept);
    let hole_bvh = bvh_of(&holes);
    let voxel = 3.0 / 127.0;
    let (mut tested, mut right_w, mut right_p) = (0, 0, 0);
    for _ in 0..20_000 {
        let p = rng.in_box(Vec3::splat(-1.5), Vec3::splat(1.5));
        if hole_bvh.closest(p).distance_m <= 2.0 * voxel {
            continue;
        }
        tested += 1;
        let truth = inside_convex(&sphere, p);
        right_w += usize::from((signed_distance(&bvh, p, SignMode::Winding).0 < 0.0) == truth);
        right_p += usize::from((signed_distance(&bvh, p, SignMode::PseudoNormal).0 < 0.0) == truth);
    }
    let (w, pn) = (
        right_w as f64 / tested as f64,
        right_p as f64 / tested as f64,
    );
    eprintln!(
        "holes: {} of {} triangles removed; {tested} points: winding {:.3} %, pseudo-normal {:.3} % correct",
        holes.len(),
        sphere.len(),
        100.0 * w,
        100.0 * pn
    );
    assert!(w >= 0.99, "winding {w}");
}
