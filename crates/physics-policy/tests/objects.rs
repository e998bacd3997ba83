//! Seat depth against the procedural furniture's own construction.
#![allow(clippy::unwrap_used)]

use glam::Vec3;
use hsi_core::anchor::Anchor;
use hsi_core::procedural::furniture::{FurnitureKind, FurnitureSpec};
use hsi_physics_policy::objects::ObjectAsset;
use rand::SeedableRng;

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
            assert!((got - want).abs() < 1e-5, "sofa {got} vs {want}");
        }
        let spec = FurnitureSpec::sample(FurnitureKind::Chair, &mut rng);
        let FurnitureSpec::Chair(c) = spec else {
            panic!("not a chair")
        };
        let a = asset(&spec);
        let got = a.seat_depth_m(&a.anchors[0]).unwrap();
        let want = c.seat_depth_m - 0.19;
        assert!((got - want).abs() < 1e-5, "chair {got} vs {want}");
    }
}

#[test]
fn seat_depth_needs_a_sit_anchor_and_a_seat() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let bed = asset(&FurnitureSpec::sample(FurnitureKind::BedSingle, &mut rng));
    assert!(bed.anchors.iter().all(|a| bed.seat_depth_m(a).is_none()));
    // A sit point floating 1 m above a 0.6 m wide, 1 m tall block: nothing at seat height.
    let s = 0.3;
    let cube = ObjectAsset {
        name: "cube".into(),
        positions: (0..8)
            .map(|i| {
                Vec3::new(
                    s * [-1.0, 1.0][i & 1],
                    [0.0, 1.0][(i >> 1) & 1],
                    s * [-1.0, 1.0][i >> 2],
                )
            })
            .collect(),
        indices: Vec::new(),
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
    assert_eq!(cube.seat_depth_m(&top), Some(0.3));
}
