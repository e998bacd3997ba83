//! Scene IO: exact JSON round trips, glb export and re-import, OBJ groups, sidecars, unit
//! scale and Z-up, and clear errors on malformed files.
#![allow(clippy::unwrap_used)]

use hsi_core::io::{self, ImportOptions};
use hsi_core::procedural::{RoomKind, default_living_room, generate_room};
use hsi_core::{Anchor, Category, HsiError};
use std::path::{Path, PathBuf};

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hsi-core-io-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn scene_json_roundtrips_exactly() {
    for kind in RoomKind::ALL {
        let scene = generate_room(kind, 11).unwrap();
        let text = io::scene_to_json(&scene);
        let back = io::scene_from_json(&text, Path::new("mem.json")).unwrap();
        assert_eq!(scene, back, "{kind:?}");
        assert_eq!(text, io::scene_to_json(&back));
    }
}

#[test]
fn shipped_default_scene_matches_the_generator() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/default_living.json");
    let shipped = std::fs::read_to_string(&path).unwrap();
    let expected = io::scene_to_json(&default_living_room().unwrap());
    assert_eq!(
        shipped, expected,
        "regenerate with `cargo run -p hsi-cli -- scene gen --kind default -o assets/scenes/default_living.json`"
    );
}

#[test]
fn glb_export_reimports_names_categories_and_anchors() {
    let dir = tmp_dir("glb");
    let scene = default_living_room().unwrap();
    let path = dir.join("room.glb");
    io::export_glb(&scene, &path).unwrap();
    let back = io::load_scene(&path, &ImportOptions::default()).unwrap();
    assert_eq!(back.objects().len(), scene.objects().len());
    for (a, b) in scene.objects().iter().zip(back.objects()) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.category, b.category);
        assert_eq!(a.mesh.triangle_count(), b.mesh.triangle_count());
        let (wa, wb) = (a.world_anchors(), b.world_anchors());
        assert_eq!(wa.len(), wb.len(), "{}", a.name);
        for (x, y) in wa.iter().zip(&wb) {
            assert!(
                (x.point() - y.point()).length() < 1e-4,
                "{}: {x:?} vs {y:?}",
                a.name
            );
        }
        let (ba, bb) = (a.world_aabb(), b.world_aabb());
        assert!((ba.min - bb.min).length() < 1e-4 && (ba.max - bb.max).length() < 1e-4);
    }
}

const TWO_GROUP_OBJ: &str = "\
o chair_01
v -0.25 0 -0.25
v 0.25 0 -0.25
v 0.25 0 0.25
v -0.25 0 0.25
v -0.25 0.45 -0.25
v 0.25 0.45 -0.25
v 0.25 0.45 0.25
v -0.25 0.45 0.25
f 5 8 7 6
f 1 2 3 4
f 1 5 6 2
f 2 6 7 3
f 3 7 8 4
f 4 8 5 1
o Table
v 1 0 0
v 2 0 0
v 2 0.75 1
f 9 10 11
";

#[test]
fn obj_objects_become_scene_objects_with_categories_and_seats() {
    let dir = tmp_dir("obj");
    let path = write(&dir, "room.obj", TWO_GROUP_OBJ.as_bytes());
    let scene = io::load_scene(&path, &ImportOptions::default()).unwrap();
    let names: Vec<_> = scene
        .objects()
        .iter()
        .map(|o| (o.name.as_str(), o.category))
        .collect();
    assert_eq!(
        names,
        [("chair_01", Category::Chair), ("Table", Category::Table)]
    );
    let seat = scene.objects()[0].world_anchors();
    assert_eq!(seat.len(), 1);
    assert!((seat[0].point().y - 0.45).abs() < 1e-4);
}

#[test]
fn unit_scale_and_z_up_are_applied() {
    let dir = tmp_dir("units");
    // The same 45 cm seat, in centimetres and Z up.
    let mut zup = String::from("o stool\n");
    for (x, y, z) in [
        (-25, -25, 0),
        (25, -25, 0),
        (25, 25, 0),
        (-25, 25, 0),
        (-25, -25, 45),
        (25, -25, 45),
        (25, 25, 45),
        (-25, 25, 45),
    ] {
        zup.push_str(&format!("v {x} {y} {z}\n"));
    }
    zup.push_str("f 5 6 7 8\nf 1 4 3 2\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
    let path = write(&dir, "stool.obj", zup.as_bytes());
    let opts = ImportOptions {
        unit_scale: Some(0.01),
        z_up: Some(true),
        ignore_sidecar: false,
    };
    let scene = io::load_scene(&path, &opts).unwrap();
    let b = scene.world_aabb();
    assert!(
        (b.max.y - 0.45).abs() < 1e-5 && b.min.y.abs() < 1e-5,
        "{b:?}"
    );
    let a = scene.objects()[0].world_anchors();
    assert_eq!(a.len(), 1, "{a:?}");
    assert!((a[0].point().y - 0.45).abs() < 1e-4);
}

#[test]
fn sidecar_overrides_category_and_anchors() {
    let dir = tmp_dir("sidecar");
    let path = write(&dir, "room.obj", TWO_GROUP_OBJ.as_bytes());
    write(
        &dir,
        "room.hsi.json",
        br#"{"objects": {"Table": {"category": "counter",
            "anchors": [{"kind": "sit", "pelvis": [1.5, 0.75, 0.5], "facing": [0, 0, 1]}]}}}"#,
    );
    let scene = io::load_scene(&path, &ImportOptions::default()).unwrap();
    let table = &scene.objects()[1];
    assert_eq!(table.category, Category::Counter);
    assert!(matches!(table.anchors[..], [Anchor::Sit { .. }]));
    let ignored = io::load_scene(
        &path,
        &ImportOptions {
            ignore_sidecar: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(ignored.objects()[1].category, Category::Table);
    // A broken sidecar is an error naming the sidecar.
    write(
        &dir,
        "room.hsi.json",
        br#"{"objects": {"Table": {"category": "spaceship"}}}"#,
    );
    let e = io::load_scene(&path, &ImportOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("room.hsi.json") && e.contains("spaceship"),
        "{e}"
    );
}

/// Each malformed input gives an error that names the file and says what is wrong.
#[test]
fn malformed_files_get_clear_errors() {
    let dir = tmp_dir("bad");
    let glb = io::glb_bytes(&default_living_room().unwrap());
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.obj", Vec::new(), "empty"),
        ("nan.obj", b"o a\nv 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n".to_vec(), "non-finite"),
        ("index.obj", b"o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec(), "out of bounds"),
        ("nothing.obj", b"# only a comment\n".to_vec(), "no triangles"),
        ("cut.glb", glb[..glb.len() / 2].to_vec(), "truncated"),
        ("tiny.glb", b"glTF\x02\x00".to_vec(), "truncated"),
        ("junk.gltf", b"{not json".to_vec(), "not a valid glTF"),
        ("bad.json", b"{\"format\": \"hsi-scene\"".to_vec(), "invalid scene description"),
        ("kind.json", br#"{"format":"hsi-scene","version":1,"name":"x","objects":[{"name":"a","category":"chair","world_from_object":{"translation":[0,0,0],"rotation":[0,0,0,1]},"source":{"procedural":{"kind":"rocket"}}}]}"#.to_vec(), "rocket"),
        ("range.json", br#"{"format":"hsi-scene","version":1,"name":"x","objects":[{"name":"a","category":"chair","world_from_object":{"translation":[0,0,0],"rotation":[0,0,0,1]},"source":{"procedural":{"kind":"table","height_m":3.0,"width_m":1.0,"depth_m":0.7,"top_thickness_m":0.04,"leg_size_m":0.05}}}]}"#.to_vec(), "height_m"),
        ("version.json", br#"{"format":"hsi-scene","version":9,"name":"x","objects":[]}"#.to_vec(), "version 9"),
        ("plain.txt", b"hello".to_vec(), "unsupported file extension"),
    ];
    for (name, bytes, needle) in cases {
        let path = write(&dir, name, &bytes);
        let e: HsiError = io::load_scene(&path, &ImportOptions::default()).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains(name),
            "{name}: message does not name the file: {msg}"
        );
        assert!(
            msg.contains(needle),
            "{name}: expected `{needle}` in: {msg}"
        );
    }
    let e = io::load_scene(&dir.join("missing.obj"), &ImportOptions::default()).unwrap_err();
    assert!(e.to_string().contains("missing.obj"));
}

#[test]
fn atomic_write_leaves_old_file_when_target_dir_is_missing() {
    let dir = tmp_dir("atomic");
    let path = dir.join("scene.json");
    io::write_atomic(&path, b"old").unwrap();
    io::write_atomic(&path, b"new").unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), b"new");
    assert!(io::write_atomic(&dir.join("no/such/dir/x.json"), b"x").is_err());
    // No temporary files are left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}
