//! Seat depth against the procedural furniture's own construction.
#![allow(clippy::unwrap_used)]

use glam::Vec3;
use hsi_core::anchor::Anchor;
use hsi_core::procedural::furniture::{FurnitureKind, FurnitureSpec};
use hsi_physics_policy::objects::ObjectAsset;
use rand::SeedableRng;

/// The measurement's resolution, with rounding room.
const STEP: f32 = hsi_physics_policy::objects::SEAT_DEPTH_STEP_M + 1e-4;

fn asset(spec: &FurnitureSpec) -> ObjectAsset {
    let built = spec.build().unwrap();
    ObjectAsset {
        name: spec.label().into(),
        positions: built.mesh.positions,
        indices: built.mesh.indices,
        anchors: built.anchors,
    }
}

/// A sofa's cushions end at the front of its box and its pelvis points sit 0.15 m in front of
/// the backrest, so each seat's depth is `depth - back_thickness - 0.15`; a chair's seat (a 4 cm
/// backrest) gives `depth - 0.19`.
#[test]
fn seat_depth_follows_the_furniture_construction() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for _ in 0..20 {
        let spec = FurnitureSpec::sample(FurnitureKind::Sofa, &mut rng);
        let FurnitureSpec::Sofa(p) = spec else {
            panic!("not a sofa")
        };
        let a = asset(&spec);
        let want = p.depth_m - p.back_thickness_m - 0.15;
        let seats: Vec<&Anchor> = a
            .anchors
            .iter()
            .filter(|x| matches!(x, Anchor::Sit { .. }))
            .collect();
        assert_eq!(seats.len() as u32, p.seats);
        for anchor in seats {
            let got = a.seat_depth_m(anchor).unwrap();
            assert!((got - want).abs() <= STEP, "sofa {got} vs {want}");
        }
        let spec = FurnitureSpec::sample(FurnitureKind::Chair, &mut rng);
        let FurnitureSpec::Chair(c) = spec else {
            panic!("not a chair")
        };
        let a = asset(&spec);
        let got = a.seat_depth_m(&a.anchors[0]).unwrap();
        let want = c.seat_depth_m - 0.19;
        assert!((got - want).abs() <= STEP, "chair {got} vs {want}");
    }
}

#[test]
fn seat_depth_needs_a_sit_anchor_and_a_seat() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let bed = asset(&FurnitureSpec::sample(FurnitureKind::BedSingle, &mut rng));
    let lie: Vec<&Anchor> = bed
        .anchors
        .iter()
        .filter(|a| matches!(a, Anchor::Lie { .. }))
        .collect();
    assert!(!lie.is_empty());
    assert!(lie.iter().all(|a| bed.seat_depth_m(a).is_none()));
    // A sit point floating 1 m above a 0.6 m wide, 1 m tall block: nothing at seat height.
    let mut m = hsi_core::mesh::TriMesh::default();
    m.push_cuboid(Vec3::new(-0.3, 0.0, -0.3), Vec3::new(0.3, 1.0, 0.3));
    let cube = ObjectAsset {
        name: "block".into(),
        positions: m.positions,
        indices: m.indices,
        anchors: Vec::new(),
    };
    let high = Anchor::Sit {
        pelvis: Vec3::new(0.0, 2.0, 0.0),
        facing: Vec3::Z,
    };
    assert_eq!(cube.seat_depth_m(&high), None);
    // On the block's top, facing +X: the front edge is 0.3 m ahead.
    let top = Anchor::Sit {
        pelvis: Vec3::new(0.0, 1.0, 0.0),
        facing: Vec3::X,
    };
    let d = cube.seat_depth_m(&top).unwrap();
    assert!((d - 0.3).abs() <= STEP, "{d}");
    // From 0.1 m in front of the centre, facing back (-X, not unit): 0.4 m of seat behind.
    let back = Anchor::Sit {
        pelvis: Vec3::new(0.1, 1.0, 0.0),
        facing: Vec3::new(-2.0, 0.0, 0.0),
    };
    let d = cube.seat_depth_m(&back).unwrap();
    assert!((d - 0.4).abs() <= STEP, "{d}");
    // Off the block's side: no seat under the point.
    let off = Anchor::Sit {
        pelvis: Vec3::new(0.5, 1.0, 0.0),
        facing: Vec3::X,
    };
    assert_eq!(cube.seat_depth_m(&off), None);
}
