//! The baked grid equals exact queries inside the narrow band, its gradient equals finite
//! differences of the trilinear field, labels name the nearest category, and bad input gets
//! typed errors.
#![allow(clippy::unwrap_used)]

mod common;
use common::*;
use hsi_core::glam::Vec3;
use hsi_core::procedural::{RoomKind, generate_room};
use hsi_core::{Category, Scene};
use hsi_sdf::{BakeConfig, SceneBvh, SdfError, SignMode, bake, signed_distance};

fn room_grid(dim: usize) -> (Scene, hsi_sdf::SdfGrid, SceneBvh, BakeConfig) {
    let room = generate_room(RoomKind::Living, 4).unwrap();
    let config = BakeConfig {
        dims: [dim; 3],
        ..Default::default()
    };
    let (grid, _) = bake(&room, &config, &|_| {}).unwrap();
    let bvh = SceneBvh::build(&room).unwrap();
    (room, grid, bvh, config)
}

#[test]
fn nodes_in_the_band_equal_exact_queries() {
    let (_, grid, bvh, config) = room_grid(64);
    let band = config.band_voxels * grid.spacing().max_element();
    let [nx, ny, nz] = grid.dims();
    let (mut checked, mut worst, mut sign_wrong_far) = (0usize, 0.0f32, 0usize);
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let p = grid.node_position(i, j, k);
                let (exact, _) = signed_distance(&bvh, p, SignMode::Winding);
                let got = grid.distances()[grid.index(i, j, k)];
                if exact.abs() < band {
                    checked += 1;
                    worst = worst.max((got - exact).abs());
                } else if (got < 0.0) != (exact < 0.0) {
                    sign_wrong_far += 1;
                }
            }
        }
    }
    eprintln!(
        "64^3 room: {checked} band nodes, max |grid - exact| = {worst:e} m; {sign_wrong_far} far nodes with a wrong sign"
    );
    assert!(worst <= 1e-4);
    assert_eq!(sign_wrong_far, 0);
}

#[test]
fn far_nodes_are_close_to_exact() {
    let (_, grid, bvh, _) = room_grid(48);
    let [nx, ny, nz] = grid.dims();
    let mut worst = 0.0f32;
    for i in (0..nx).step_by(3) {
        for j in (0..ny).step_by(3) {
            for k in (0..nz).step_by(3) {
                let p = grid.node_position(i, j, k);
                let (exact, _) = signed_distance(&bvh, p, SignMode::Winding);
                worst = worst.max((grid.distances()[grid.index(i, j, k)] - exact).abs());
            }
        }
    }
    eprintln!("48^3 room: max |grid - exact| over all sampled nodes = {worst:e} m");
    assert!(worst <= 0.5 * grid.spacing().max_element(), "{worst}");
}

#[test]
fn gradient_equals_finite_differences_of_the_trilinear_field() {
    let (room, grid, _, _) = room_grid(48);
    let b = room.world_aabb();
    let mut rng = Rng(5);
    let h = 1e-3;
    for _ in 0..2000 {
        let p = rng.in_box(b.min, b.max);
        let (_, g) = grid.distance_and_gradient(p);
        let fd = Vec3::new(
            grid.distance(p + Vec3::X * h) - grid.distance(p - Vec3::X * h),
            grid.distance(p + Vec3::Y * h) - grid.distance(p - Vec3::Y * h),
            grid.distance(p + Vec3::Z * h) - grid.distance(p - Vec3::Z * h),
        ) / (2.0 * h);
        // Kinks at cell faces make one-sided differences disagree; skip points within h of one.
        let u = (p - grid.min()) / grid.spacing();
        let near_face = (0..3).any(|a| {
            let f = u[a].fract();
            f * grid.spacing()[a] < 2.0 * h || (1.0 - f) * grid.spacing()[a] < 2.0 * h
        });
        if !near_face {
            assert!(
                (g - fd).length() < 2e-2 * (1.0 + g.length()),
                "{p}: {g} vs {fd}"
            );
        }
    }
}

#[test]
fn labels_name_the_nearest_category() {
    let (room, grid, bvh, _) = room_grid(48);
    let b = room.world_aabb();
    let mut rng = Rng(8);
    let (mut agree, mut n) = (0, 0);
    for _ in 0..2000 {
        let p = rng.in_box(b.min, b.max);
        let c = bvh.closest(p);
        if c.distance_m > 2.0 * grid.spacing().max_element() {
            continue;
        }
        n += 1;
        agree += usize::from(grid.label(p) == Some(c.category));
    }
    // The label is the nearest node's; near borders between objects it can differ.
    assert!(agree as f64 >= 0.9 * n as f64, "{agree}/{n}");
    assert!(grid.label(Vec3::new(0.0, -0.02, 0.0)) == Some(Category::Floor));
}

#[test]
fn file_roundtrips_in_both_formats() {
    let (_, grid, _, _) = room_grid(24);
    let dir = std::env::temp_dir().join(format!("hsi-sdf-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("room.sdf");
    hsi_sdf::io::save(&grid, &path).unwrap();
    assert_eq!(hsi_sdf::io::load(&path).unwrap(), grid);
    let prox = dir.join("room.json");
    hsi_sdf::io::save_prox(&grid, &prox).unwrap();
    let back = hsi_sdf::io::load_prox(&prox).unwrap();
    assert_eq!(back.distances(), grid.distances());
    assert_eq!(back.dims(), grid.dims());
    // A corrupted file gets a format error naming it.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 3]).unwrap();
    let e = hsi_sdf::io::load(&path).unwrap_err();
    assert!(
        matches!(e, SdfError::Format { .. }) && e.to_string().contains("room.sdf"),
        "{e}"
    );
    let e = hsi_sdf::io::load(&dir.join("missing.sdf")).unwrap_err();
    assert!(matches!(e, SdfError::Io { .. }));
}

#[test]
fn bad_input_gets_typed_errors() {
    let empty = Scene::new("empty");
    assert!(matches!(
        bake(&empty, &BakeConfig::default(), &|_| {}),
        Err(SdfError::EmptyScene)
    ));
    let mut room = generate_room(RoomKind::Office, 1).unwrap();
    for dims in [[0, 32, 32], [1025, 32, 32]] {
        let c = BakeConfig {
            dims,
            ..Default::default()
        };
        assert!(matches!(
            bake(&room, &c, &|_| {}),
            Err(SdfError::InvalidDims { .. })
        ));
    }
    let o = &mut room.objects_mut()[6];
    let mut mesh = (*o.mesh).clone();
    mesh.positions[0].x = f32::NAN;
    o.mesh = std::sync::Arc::new(mesh);
    let e = bake(
        &room,
        &BakeConfig {
            dims: [16; 3],
            ..Default::default()
        },
        &|_| {},
    )
    .unwrap_err();
    assert!(matches!(e, SdfError::NonFinite { .. }), "{e}");
}

/// The baked grid keeps the right sign more than two voxels from holes (5 % of a closed
/// mesh's triangles deleted), and everywhere on the closed mesh.
#[test]
fn grid_signs_survive_holes() {
    let sphere = icosphere(4);
    let mut rng = Rng(21);
    let (mut kept, mut holes) = (Vec::new(), Vec::new());
    for t in &sphere {
        if rng.next_f32() < 0.05 {
            holes.push(*t)
        } else {
            kept.push(*t)
        }
    }
    let hole_bvh = bvh_of(&holes);
    let config = BakeConfig {
        dims: [64; 3],
        ..Default::default()
    };
    for (name, tris, check_holes) in [("closed", &sphere, false), ("holey", &kept, true)] {
        let bvh = bvh_of(tris);
        let (grid, _) =
            hsi_sdf::bake_with_bvh(&bvh, Vec3::splat(-1.5), Vec3::splat(1.5), &config, &|_| {})
                .unwrap();
        let voxel = grid.spacing().max_element();
        let (mut tested, mut right) = (0usize, 0usize);
        for i in 0..64 {
            for j in 0..64 {
                for k in 0..64 {
                    let p = grid.node_position(i, j, k);
                    if check_holes && hole_bvh.closest(p).distance_m <= 2.0 * voxel {
                        continue;
                    }
                    tested += 1;
                    right += usize::from(
                        (grid.distances()[grid.index(i, j, k)] < 0.0) == inside_convex(&sphere, p),
                    );
                }
            }
        }
        let rate = right as f64 / tested as f64;
        eprintln!(
            "{name} icosphere 64^3: {tested} nodes, {:.3} % signs correct",
            100.0 * rate
        );
        if check_holes {
            assert!(rate >= 0.99, "{rate}");
        } else {
            assert_eq!(right, tested);
        }
    }
}
