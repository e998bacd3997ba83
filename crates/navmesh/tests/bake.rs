//! Bake outputs, typed errors on bad input, and the file format.
#![allow(clippy::unwrap_used)]

mod common;

use common::{floor_with_block, quad};
use hsi_core::glam::Vec3;
use hsi_navmesh::{ConfigError, NavConfig, NavError, NavMesh, build_navmesh};

#[test]
fn a_floor_bakes_to_its_eroded_area() {
    let (mesh, report) =
        build_navmesh(&quad(0.0, 0.0, 4.0, 3.0, 0.5), &NavConfig::default()).unwrap();
    // The outermost cells are ledges (a drop beside them), then 0.3 m of erosion: 0.35 m
    // off every side, as Recast does.
    assert!(
        (mesh.area_m2() - 3.3 * 2.3).abs() < 0.02,
        "{}",
        mesh.area_m2()
    );
    assert_eq!(mesh.island_count(), 1);
    assert!(
        mesh.vertices()
            .iter()
            .all(|v| (v.y - 0.5).abs() <= 0.05 + 1e-4)
    );
    let names: Vec<&str> = report.stages.iter().map(|s| s.stage).collect();
    assert_eq!(
        names,
        [
            "rasterize",
            "filter",
            "compact",
            "erode",
            "regions",
            "contours",
            "polymesh",
            "finalize"
        ]
    );
    for p in 0..mesh.poly_count() {
        let n = mesh.poly_indices(hsi_navmesh::PolyId(p as u32)).len();
        assert!((3..=6).contains(&n));
    }
}

#[test]
fn a_block_leaves_a_hole_and_low_headroom_is_not_walkable() {
    let (mesh, _) = build_navmesh(&floor_with_block(), &NavConfig::default()).unwrap();
    // Floor 6 x 6 less 0.35 m per side, less the block inflated by 0.3 m (2.6 x 2.6 with
    // chamfered corners); plus the block's own top, a 1 m high island eroded like the floor.
    let area = mesh.area_m2();
    let expected = 5.3 * 5.3 - 2.6 * 2.6 + 1.3 * 1.3;
    assert!((area - expected).abs() < 0.15, "{area} vs {expected}");
    assert_eq!(mesh.island_count(), 2);
    // A table top at 0.75 m over the whole floor: nothing below it is walkable, the top is.
    let mut tris = quad(0.0, 0.0, 4.0, 4.0, 0.0).to_vec();
    tris.extend(quad(-0.5, -0.5, 4.5, 4.5, 0.75));
    let (mesh, _) = build_navmesh(&tris, &NavConfig::default()).unwrap();
    assert!(
        mesh.vertices().iter().all(|v| v.y > 0.7),
        "only the top is walkable"
    );
}

#[test]
fn bad_input_gives_typed_errors() {
    let cfg = NavConfig::default();
    assert!(matches!(
        build_navmesh(&[], &cfg),
        Err(NavError::EmptyScene)
    ));
    let mut nan = quad(0.0, 0.0, 1.0, 1.0, 0.0).to_vec();
    nan[1][2].x = f32::NAN;
    assert!(matches!(
        build_navmesh(&nan, &cfg),
        Err(NavError::NonFiniteVertex { triangle: 1 })
    ));
    // A wall only: nothing to stand on.
    let wall = [[
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    ]];
    assert!(matches!(
        build_navmesh(&wall, &cfg),
        Err(NavError::NothingWalkable)
    ));
    // A floor narrower than the agent.
    assert!(matches!(
        build_navmesh(&quad(0.0, 0.0, 0.4, 0.4, 0.0), &cfg),
        Err(NavError::NothingWalkable)
    ));
    let bad = NavConfig {
        cell_size_m: -1.0,
        ..cfg
    };
    let err = build_navmesh(&quad(0.0, 0.0, 1.0, 1.0, 0.0), &bad).unwrap_err();
    assert!(matches!(
        err,
        NavError::Config(ConfigError::NotPositive {
            field: "cell_size_m",
            ..
        })
    ));
    assert!(err.to_string().contains("cell_size_m"));
    let huge = quad(0.0, 0.0, 5000.0, 5000.0, 0.0);
    assert!(matches!(
        build_navmesh(&huge, &cfg),
        Err(NavError::GridTooLarge { .. })
    ));
}

#[test]
fn bakes_are_deterministic() {
    let a = build_navmesh(&floor_with_block(), &NavConfig::default())
        .unwrap()
        .0;
    let b = build_navmesh(&floor_with_block(), &NavConfig::default())
        .unwrap()
        .0;
    assert_eq!(a.to_bytes(), b.to_bytes());
}

#[test]
fn files_round_trip_and_malformed_files_are_rejected() {
    let (mesh, _) = build_navmesh(&floor_with_block(), &NavConfig::default()).unwrap();
    let dir = std::env::temp_dir().join(format!("hsi-nav-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("nav.bin");
    mesh.save(&path).unwrap();
    let back = NavMesh::load(&path).unwrap();
    assert_eq!(back.to_bytes(), mesh.to_bytes());
    assert_eq!(back.island_count(), mesh.island_count());

    let bytes = mesh.to_bytes();
    assert!(NavMesh::from_bytes(b"nope").unwrap_err().contains("magic"));
    assert!(
        NavMesh::from_bytes(&bytes[..bytes.len() - 3])
            .unwrap_err()
            .contains("bytes")
    );
    // An index past the vertices: flip the last index word to a huge value.
    let mut broken = bytes.clone();
    let hlen = u32::from_le_bytes(broken[8..12].try_into().unwrap()) as usize;
    let nverts = mesh.vertices().len();
    let index_start = 12 + hlen + nverts * 12 + (mesh.poly_count() + 1) * 4;
    broken[index_start..index_start + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(NavMesh::from_bytes(&broken).unwrap_err().contains("index"));
    // A NaN vertex.
    let mut nan = bytes.clone();
    nan[12 + hlen..12 + hlen + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    assert!(NavMesh::from_bytes(&nan).unwrap_err().contains("finite"));

    let missing = NavMesh::load(&dir.join("missing.bin")).unwrap_err();
    assert!(missing.to_string().contains("missing.bin"));
    std::fs::write(dir.join("junk.bin"), b"HSINAV01\xff\xff\xff\x7f").unwrap();
    let junk = NavMesh::load(&dir.join("junk.bin")).unwrap_err();
    assert!(junk.to_string().contains("junk.bin"), "{junk}");

    // Exports.
    let obj = mesh.to_obj();
    assert_eq!(
        obj.lines().filter(|l| l.starts_with("f ")).count(),
        mesh.poly_count()
    );
    mesh.export(&dir.join("nav.glb")).unwrap();
    let glb = std::fs::read(dir.join("nav.glb")).unwrap();
    assert_eq!(&glb[..4], b"glTF");
    std::fs::remove_dir_all(&dir).unwrap();
}
