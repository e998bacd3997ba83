//! 1000 generated rooms (250 of each kind): no overlapping pieces, every piece on the floor,
//! walkable gaps of at least 0.6 m, every sit anchor within 2 cm above a support surface (ray
//! cast) and every anchor reachable (grid flood fill); the same seed gives the same bytes.
#![allow(clippy::unwrap_used)]

use hsi_core::checks::{AgentSpec, check_scene};
use hsi_core::glam::Vec2;
use hsi_core::io::{glb_bytes, scene_to_json};
use hsi_core::procedural::room::{MIN_GAP_M, PIECES};
use hsi_core::procedural::{RoomKind, generate_room};
use hsi_core::{Category, Scene};

const ROOMS_PER_KIND: u64 = 250;

/// Footprint rectangle of a piece: its oriented box projected on the floor.
fn footprint(o: &hsi_core::SceneObject) -> [Vec2; 4] {
    let c = o.oriented_box().corners();
    // Corners 0,1,5,4 are the bottom face in (x, z) order around the box.
    [c[0], c[1], c[5], c[4]].map(|p| Vec2::new(p.x, p.z))
}

fn segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// Distance between two disjoint convex polygons: the smallest vertex-to-edge distance.
fn polygon_distance(a: &[Vec2; 4], b: &[Vec2; 4]) -> f32 {
    let mut d = f32::INFINITY;
    for (p, q) in [(a, b), (b, a)] {
        for v in p {
            for i in 0..4 {
                d = d.min(segment_distance(*v, q[i], q[(i + 1) % 4]));
            }
        }
    }
    d
}

fn pieces(scene: &Scene) -> Vec<&hsi_core::SceneObject> {
    scene
        .objects()
        .iter()
        .filter(|o| !matches!(o.category, Category::Floor | Category::Wall))
        .collect()
}

#[test]
fn thousand_rooms_are_valid() {
    let agent = AgentSpec::default();
    let (mut rooms, mut n_pieces, mut sit, mut anchors) = (0, 0, 0, 0);
    let mut max_sit_gap: f32 = 0.0;
    let mut min_gap = f32::INFINITY;
    for kind in RoomKind::ALL {
        for seed in 0..ROOMS_PER_KIND {
            let scene = generate_room(kind, seed).unwrap();
            let report = check_scene(&scene, &agent);
            assert!(
                report.problems.is_empty(),
                "{kind:?} seed {seed}: {:?}",
                report.problems
            );
            let ps = pieces(&scene);
            assert!(
                (PIECES.0..=PIECES.1).contains(&ps.len()),
                "{kind:?} {seed}: {}",
                ps.len()
            );
            // Gaps between pieces, measured on the footprints independently of the generator.
            let fps: Vec<_> = ps.iter().map(|o| footprint(o)).collect();
            for i in 0..fps.len() {
                for j in i + 1..fps.len() {
                    let d = polygon_distance(&fps[i], &fps[j]);
                    min_gap = min_gap.min(d);
                    assert!(d >= MIN_GAP_M, "{kind:?} {seed}: gap {d} between pieces");
                }
            }
            // Gaps to the walls: the floor's half size minus the footprint's extent.
            let floor = scene
                .objects()
                .iter()
                .find(|o| o.category == Category::Floor)
                .unwrap();
            let half = floor.world_aabb().size() * 0.5;
            for fp in &fps {
                for c in fp {
                    let d = (half.x - c.x.abs()).min(half.z - c.y.abs());
                    min_gap = min_gap.min(d);
                    assert!(d >= MIN_GAP_M, "{kind:?} {seed}: gap {d} to a wall");
                }
            }
            rooms += 1;
            n_pieces += report.pieces;
            sit += report.sit_anchors;
            anchors += report.anchors;
            max_sit_gap = max_sit_gap.max(report.max_sit_height_above_support_m);
        }
    }
    eprintln!(
        "{rooms} rooms, {n_pieces} pieces, {anchors} anchors ({sit} sit), smallest gap {min_gap:.3} m, \
         highest sit anchor {max_sit_gap:.4} m above support"
    );
    assert_eq!(rooms, 1000);
}

#[test]
fn same_seed_gives_the_same_bytes() {
    for kind in RoomKind::ALL {
        for seed in [0, 1, 12345, u64::MAX] {
            let a = generate_room(kind, seed).unwrap();
            let b = generate_room(kind, seed).unwrap();
            assert_eq!(scene_to_json(&a), scene_to_json(&b));
            assert_eq!(glb_bytes(&a), glb_bytes(&b));
        }
    }
}
