//! Paths, nearest polygons, raycasts and the follower on small scenes with known answers.
#![allow(clippy::unwrap_used)]

mod common;

use common::{block_distance, floor_with_block, quad};
use hsi_core::glam::Vec3;
use hsi_navmesh::{
    FollowStep, NavConfig, NavMesh, NavQuery, Path, PathError, PathFollower, PathMode, PolyId,
    build_navmesh,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn block_mesh() -> NavMesh {
    build_navmesh(&floor_with_block(), &NavConfig::default())
        .unwrap()
        .0
}

#[test]
fn path_around_a_block_keeps_the_radius_and_is_near_the_analytic_shortest() {
    let mesh = block_mesh();
    let mut q = NavQuery::new();
    let mut path = Path::default();
    let (s, g) = (Vec3::new(-2.0, 0.0, 0.0), Vec3::new(2.0, 0.0, 0.0));
    let len = q.find_path(&mesh, s, g, &mut path).unwrap();
    // Analytic: around a 2 x 2 block inflated by r = 0.3 (corners rounded by Recast's
    // erosion, so the true bound lies between the rounded and square inflations).
    let r = 0.3;
    let square = 2.0
        * ((1.0f32 - r).powi(2) + (1.0f32 + r).powi(2))
            .sqrt()
            .min(10.0);
    let around_square = {
        // s -> corner (-1.3, 1.3) -> (1.3, 1.3) -> g
        let c1 = Vec3::new(-1.0 - r, 0.0, 1.0 + r);
        let c2 = Vec3::new(1.0 + r, 0.0, 1.0 + r);
        s.distance(c1) + c1.distance(c2) + c2.distance(g)
    };
    assert!(
        len > 4.0 && len <= around_square + 0.1,
        "len {len}, square {around_square}, {square}"
    );
    for w in path.waypoints.windows(2) {
        for k in 0..=20 {
            let p = w[0].lerp(w[1], k as f32 / 20.0);
            assert!(
                block_distance(p) >= r - 0.08,
                "{p} is {} from the block",
                block_distance(p)
            );
        }
    }
    // The corridor mode never beats the shortest mode.
    q.mode = PathMode::Corridor;
    let mut p2 = Path::default();
    let len2 = q.find_path(&mesh, s, g, &mut p2).unwrap();
    assert!(len <= len2 + 1e-4, "shortest {len} > corridor {len2}");
}

#[test]
fn visible_goal_gives_a_straight_two_point_path() {
    let mesh = block_mesh();
    let mut q = NavQuery::new();
    let mut path = Path::default();
    let (s, g) = (Vec3::new(-2.5, 0.0, -2.0), Vec3::new(2.5, 0.0, -2.0));
    let len = q.find_path(&mesh, s, g, &mut path).unwrap();
    assert_eq!(path.waypoints.len(), 2, "{:?}", path.waypoints);
    assert!((len - 5.0).abs() < 1e-3);
    assert!(!path.corridor.is_empty());
}

#[test]
fn unreachable_off_mesh_and_nan_are_typed() {
    let mut tris = quad(0.0, 0.0, 3.0, 3.0, 0.0).to_vec();
    tris.extend(quad(10.0, 0.0, 13.0, 3.0, 0.0));
    let (mesh, _) = build_navmesh(&tris, &NavConfig::default()).unwrap();
    assert_eq!(mesh.island_count(), 2);
    let mut q = NavQuery::new();
    let mut path = Path::default();
    let a = Vec3::new(1.5, 0.0, 1.5);
    assert_eq!(
        q.find_path(&mesh, a, Vec3::new(11.5, 0.0, 1.5), &mut path),
        Err(PathError::Unreachable)
    );
    assert!(matches!(
        q.find_path(&mesh, Vec3::new(6.5, 0.0, 1.5), a, &mut path),
        Err(PathError::StartOffMesh(_))
    ));
    assert!(matches!(
        q.find_path(&mesh, a, Vec3::new(1.5, 5.0, 1.5), &mut path),
        Err(PathError::GoalOffMesh(_))
    ));
    assert_eq!(
        q.find_path(&mesh, Vec3::NAN, a, &mut path),
        Err(PathError::NonFinite)
    );
    assert!(path.waypoints.is_empty());
}

#[test]
fn raycast_stops_at_the_eroded_block_with_an_outward_normal() {
    let mesh = block_mesh();
    let q = NavQuery::new();
    let hit = q
        .raycast(&mesh, Vec3::new(-2.5, 0.0, 0.0), Vec3::new(2.5, 0.0, 0.0))
        .unwrap();
    let t = hit.t.expect("the block is in the way");
    let x = -2.5 + 5.0 * t;
    assert!((x - -1.3).abs() < 0.1, "hit at x = {x}");
    assert!(hit.normal.x < -0.9, "{:?}", hit.normal);
    let clear = q
        .raycast(&mesh, Vec3::new(-2.5, 0.0, -2.0), Vec3::new(2.5, 0.0, -2.0))
        .unwrap();
    assert_eq!(clear.t, None);
}

#[test]
fn nearest_poly_and_poly_at_match_brute_force() {
    let mesh = block_mesh();
    let q = NavQuery::new();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..2000 {
        let p = Vec3::new(
            rng.random_range(-3.5..3.5),
            rng.random_range(-0.5..1.5),
            rng.random_range(-3.5..3.5),
        );
        // Among polygons whose bounds overlap the search box (Detour's definition).
        let e = q.search_extents_m;
        let brute = (0..mesh.poly_count())
            .filter(|&i| {
                let vs: Vec<Vec3> = mesh
                    .poly_indices(PolyId(i as u32))
                    .iter()
                    .map(|&k| mesh.vertices()[k as usize])
                    .collect();
                let lo = vs.iter().fold(Vec3::INFINITY, |a, &b| a.min(b));
                let hi = vs.iter().fold(Vec3::NEG_INFINITY, |a, &b| a.max(b));
                (lo - (p + e)).max_element() <= 0.0 && ((p - e) - hi).max_element() <= 0.0
            })
            .map(|i| {
                mesh.closest_point_on_poly(PolyId(i as u32), p)
                    .0
                    .distance(p)
            })
            .fold(f32::INFINITY, f32::min);
        match q.nearest_poly(&mesh, p) {
            Some((_, c)) => assert!((c.distance(p) - brute).abs() < 1e-5, "{p}"),
            None => assert!(brute.is_infinite(), "{p}: brute {brute}"),
        }
        let inside =
            (0..mesh.poly_count()).any(|i| mesh.poly_height(PolyId(i as u32), p).is_some());
        let at = q.poly_at(&mesh, p, 10.0);
        assert_eq!(at.is_some(), inside, "{p}: poly_at {at:?}");
    }
}

#[test]
fn follower_walks_to_the_goal_and_replans_when_it_moves() {
    let mesh = block_mesh();
    let mut q = NavQuery::new();
    let mut f = PathFollower::default();
    let mut pos = Vec3::new(-2.0, 0.0, 0.0);
    let mut goal = Vec3::new(2.0, 0.0, 0.0);
    let mut replans = 0;
    let mut arrived = false;
    for tick in 0..400 {
        if tick == 60 {
            goal = Vec3::new(2.0, 0.0, 2.0);
        }
        match f.update(&mut q, &mesh, pos, goal).unwrap() {
            FollowStep::Arrived => {
                arrived = true;
                break;
            }
            FollowStep::Moving { target, replanned } => {
                replans += replanned as u32;
                // 1.2 m/s at 30 Hz.
                let d = target - pos;
                let step = 1.2 / 30.0;
                pos += if d.length() > step {
                    d.normalize() * step
                } else {
                    d
                };
                assert!(
                    block_distance(pos) >= 0.3 - 0.08,
                    "walked into the block at {pos}"
                );
            }
        }
    }
    assert!(arrived, "did not arrive; at {pos}");
    assert!(pos.distance(goal) < 0.2);
    assert_eq!(replans, 2);
}

#[test]
fn queries_are_deterministic_and_allocation_stable() {
    let mesh = block_mesh();
    let mut q = NavQuery::new();
    let mut a = Path::default();
    let mut b = Path::default();
    let (s, g) = (Vec3::new(-2.0, 0.0, -0.2), Vec3::new(2.0, 0.0, 0.3));
    q.find_path(&mesh, s, g, &mut a).unwrap();
    q.find_path(&mesh, s, g, &mut b).unwrap();
    assert_eq!(a, b);
    let mut fresh = NavQuery::new();
    let mut c = Path::default();
    fresh.find_path(&mesh, s, g, &mut c).unwrap();
    assert_eq!(a, c);
}
