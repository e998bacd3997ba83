//! End-to-end tests of the `hsi` binary: the scene round trip and the error contract (exit
//! code 1, one line naming the file, never a panic).
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hsi(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hsi"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs `hsi` and fails the test with its stderr unless it succeeds.
fn hsi_ok(args: &[&str]) -> Output {
    let out = hsi(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hsi-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn info_json(path: &Path) -> serde_json::Value {
    let out = hsi_ok(&["scene", "info", path.to_str().unwrap(), "--json"]);
    serde_json::from_slice(&out.stdout).unwrap()
}

fn objects(info: &serde_json::Value) -> Vec<(String, String)> {
    info["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| {
            (
                o["name"].as_str().unwrap().to_string(),
                o["category"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

#[test]
fn gen_export_info_roundtrip_keeps_objects_and_categories() {
    let d = tmp("roundtrip");
    let json = d.join("room.json");
    let glb = d.join("room.glb");
    for kind in ["living", "bedroom", "office", "cluttered"] {
        hsi_ok(&[
            "scene",
            "gen",
            "--kind",
            kind,
            "--seed",
            "7",
            "-o",
            json.to_str().unwrap(),
        ]);
        hsi_ok(&[
            "scene",
            "export",
            json.to_str().unwrap(),
            "-o",
            glb.to_str().unwrap(),
        ]);
        let a = info_json(&json);
        let b = info_json(&glb);
        assert_eq!(objects(&a), objects(&b), "{kind}");
        assert_eq!(a["triangles"], b["triangles"]);
        // The documented JSON shape.
        for key in [
            "name",
            "category",
            "triangles",
            "aabb_min",
            "aabb_max",
            "anchors",
        ] {
            assert!(a["objects"][0].get(key).is_some(), "missing `{key}`");
        }
        let anchors: usize = a["objects"]
            .as_array()
            .unwrap()
            .iter()
            .map(|o| o["anchors"].as_array().unwrap().len())
            .sum();
        assert!(anchors > 0, "{kind}: no anchors");
    }
}

#[test]
fn info_without_a_scene_shows_the_default_room() {
    let out = hsi(&["scene", "info", "--json"]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["name"], "default_living");
    let cats: Vec<_> = objects(&v).into_iter().map(|(_, c)| c).collect();
    for want in ["sofa", "chair", "table", "bed", "objects"] {
        assert!(cats.iter().any(|c| c == want), "default room lacks {want}");
    }
}

#[test]
fn check_passes_on_generated_rooms() {
    let out = hsi(&["scene", "check", "--generate", "20", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["scenes"], 20);
    assert_eq!(v["problems"], 0);
}

#[test]
fn plan_writes_a_png() {
    let d = tmp("plan");
    let png = d.join("plan.png");
    hsi_ok(&["scene", "plan", "-o", png.to_str().unwrap()]);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
}

#[test]
fn bad_input_gets_one_line_naming_the_file() {
    let d = tmp("bad");
    let cases: &[(&str, &[u8], &str)] = &[
        ("empty.obj", b"", "file is empty"),
        (
            "nan.obj",
            b"o a\nv 0 0 nan\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            "non-finite",
        ),
        (
            "index.obj",
            b"o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 40\n",
            "out of bounds",
        ),
        (
            "cut.glb",
            b"glTF\x02\x00\x00\x00\xff\xff\x00\x00JSON",
            "truncated",
        ),
        ("broken.json", b"{\"format\":", "invalid scene description"),
    ];
    for (name, bytes, needle) in cases {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let out = hsi(&["scene", "info", p.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{name}: {err}");
        assert!(
            err.starts_with("error: ") && err.contains(name) && err.contains(needle),
            "{name}: {err}"
        );
    }
    let missing = d.join("nope.glb");
    let out = hsi(&[
        "scene",
        "export",
        missing.to_str().unwrap(),
        "-o",
        d.join("x.glb").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.glb"));
    assert!(
        !d.join("x.glb").exists(),
        "a failed export must not leave a file"
    );
    let out = hsi(&[
        "scene",
        "gen",
        "--kind",
        "garage",
        "-o",
        d.join("g.json").to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("garage"));
}

#[test]
fn every_command_has_help() {
    for args in [
        vec!["--help"],
        vec!["scene", "--help"],
        vec!["scene", "gen", "--help"],
        vec!["scene", "export", "--help"],
        vec!["scene", "info", "--help"],
        vec!["scene", "check", "--help"],
        vec!["scene", "plan", "--help"],
        vec!["navmesh", "--help"],
        vec!["navmesh", "bake", "--help"],
        vec!["navmesh", "export", "--help"],
        vec!["navmesh", "path", "--help"],
        vec!["body", "--help"],
        vec!["body", "info", "--help"],
        vec!["body", "render", "--help"],
        vec!["motion", "--help"],
        vec!["motion", "info", "--help"],
        vec!["motion", "sheet", "--help"],
        vec!["motion", "export", "--help"],
        vec!["dataset", "--help"],
        vec!["dataset", "samp", "--help"],
    ] {
        let out = hsi(&args);
        assert!(out.status.success(), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{args:?}"
        );
    }
}

#[test]
fn sdf_bake_query_slice_work_and_agree_with_exact() {
    let d = tmp("sdf");
    let scene = d.join("room.json");
    let sdf = d.join("room.sdf");
    let out = hsi(&[
        "scene",
        "gen",
        "--kind",
        "bedroom",
        "--seed",
        "2",
        "-o",
        scene.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let out = hsi_ok(&[
        "sdf",
        "bake",
        scene.to_str().unwrap(),
        "--dim",
        "48",
        "-o",
        sdf.to_str().unwrap(),
    ]);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("band"),
        "timings line"
    );
    let pts = d.join("pts.csv");
    std::fs::write(
        &pts,
        "0.1,0.5,0.2\n0.0,-0.01,0.0\n# comment\n1.0,1.2,-0.5\n",
    )
    .unwrap();
    let grid = hsi_ok(&[
        "sdf",
        "query",
        sdf.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--json",
    ]);
    let exact = hsi(&[
        "sdf",
        "query",
        sdf.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--exact",
        scene.to_str().unwrap(),
        "--json",
    ]);
    assert!(exact.status.success());
    let g: serde_json::Value = serde_json::from_slice(&grid.stdout).unwrap();
    let e: serde_json::Value = serde_json::from_slice(&exact.stdout).unwrap();
    assert_eq!(g["distance"].as_array().unwrap().len(), 3);
    assert_eq!(g["gradient"][0].as_array().unwrap().len(), 3);
    for i in 0..3 {
        let (a, b) = (
            g["distance"][i].as_f64().unwrap(),
            e["distance"][i].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 0.1, "point {i}: grid {a} exact {b}");
    }
    // Inside the floor slab is negative.
    assert!(e["distance"][1].as_f64().unwrap() < 0.0);
    let png = d.join("slice.png");
    hsi_ok(&[
        "sdf",
        "slice",
        sdf.to_str().unwrap(),
        "--axis",
        "y",
        "--at",
        "0.5",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    // PROX's pair of files.
    let prox = d.join("prox.json");
    let out = hsi(&[
        "sdf",
        "bake",
        scene.to_str().unwrap(),
        "--dim",
        "24",
        "-o",
        prox.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    assert!(d.join("prox_sdf.npy").exists());
    let out = hsi(&[
        "sdf",
        "query",
        prox.to_str().unwrap(),
        "--points",
        pts.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.status.success());
}

#[test]
fn sdf_bad_input_gets_one_line_errors() {
    let d = tmp("sdfbad");
    let scene = d.join("room.json");
    assert!(
        hsi(&["scene", "gen", "--seed", "1", "-o", scene.to_str().unwrap()])
            .status
            .success()
    );
    let cases: Vec<Vec<String>> = vec![
        vec![
            "sdf".into(),
            "bake".into(),
            scene.display().to_string(),
            "--dim".into(),
            "0".into(),
            "-o".into(),
            d.join("a.sdf").display().to_string(),
        ],
        vec![
            "sdf".into(),
            "bake".into(),
            scene.display().to_string(),
            "--dim".into(),
            "2048".into(),
            "-o".into(),
            d.join("a.sdf").display().to_string(),
        ],
        vec![
            "sdf".into(),
            "bake".into(),
            scene.display().to_string(),
            "--sign".into(),
            "magic".into(),
            "-o".into(),
            d.join("a.sdf").display().to_string(),
        ],
        vec![
            "sdf".into(),
            "query".into(),
            d.join("missing.sdf").display().to_string(),
            "--points".into(),
            scene.display().to_string(),
        ],
        vec![
            "sdf".into(),
            "slice".into(),
            scene.display().to_string(),
            "--at".into(),
            "0.5".into(),
            "-o".into(),
            d.join("s.png").display().to_string(),
        ],
    ];
    for args in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = hsi(&a);
        assert_eq!(out.status.code(), Some(1), "{a:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.starts_with("error: ") && err.trim_end().lines().count() == 1,
            "{a:?}: {err}"
        );
    }
    assert!(!d.join("a.sdf").exists());
}

#[test]
fn navmesh_bake_export_path_and_plan() {
    let d = tmp("navmesh");
    let nav = d.join("nav.bin");
    let out = hsi_ok(&[
        "navmesh",
        "bake",
        "../../assets/scenes/default_living.json",
        "-o",
        nav.to_str().unwrap(),
        "--json",
    ]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let stages: Vec<&str> = report["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["stage"].as_str().unwrap())
        .collect();
    assert_eq!(stages.len(), 8);
    assert!(String::from_utf8_lossy(&out.stderr).contains("rasterize"));
    let obj = d.join("nav.obj");
    assert!(
        hsi(&[
            "navmesh",
            "export",
            nav.to_str().unwrap(),
            "-o",
            obj.to_str().unwrap()
        ])
        .status
        .success()
    );
    let text = std::fs::read_to_string(&obj).unwrap();
    assert_eq!(
        text.lines().filter(|l| l.starts_with("f ")).count() as u64,
        report["polygons"].as_u64().unwrap()
    );

    let path = |from: &str, to: &str| -> serde_json::Value {
        let out = hsi_ok(&[
            "navmesh",
            "path",
            nav.to_str().unwrap(),
            "--from",
            from,
            "--to",
            to,
            "--json",
        ]);
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let found = path("-1.5,0,-1", "1.5,0,1.5");
    assert_eq!(found["found"], true);
    let wps = found["waypoints"].as_array().unwrap();
    assert!(wps.len() >= 2);
    let len = found["length_m"].as_f64().unwrap();
    let straight = ((3.0f64).powi(2) + 2.5f64.powi(2)).sqrt();
    assert!(len >= straight - 0.05, "{len}");
    let off = path("-1.5,0,-1", "40,0,1.5");
    assert_eq!(off["found"], false);
    assert_eq!(off["reason"], "goal_off_mesh");

    let png = d.join("nav.png");
    hsi_ok(&[
        "scene",
        "plan",
        "../../assets/scenes/default_living.json",
        "--navmesh",
        nav.to_str().unwrap(),
        "--path=-1.5,0,-1:1.5,0,1.5",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn navmesh_bad_input_gets_one_line_errors() {
    let d = tmp("navmesh-bad");
    let junk = d.join("junk.bin");
    std::fs::write(&junk, b"not a navmesh").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "navmesh".into(),
                "path".into(),
                junk.display().to_string(),
                "--from".into(),
                "0,0,0".into(),
                "--to".into(),
                "1,0,1".into(),
            ],
            "junk.bin",
        ),
        (
            vec![
                "navmesh".into(),
                "export".into(),
                d.join("missing.bin").display().to_string(),
                "-o".into(),
                d.join("x.obj").display().to_string(),
            ],
            "missing.bin",
        ),
        (
            vec![
                "navmesh".into(),
                "bake".into(),
                "../../assets/scenes/default_living.json".into(),
                "--cell-m".into(),
                "0".into(),
                "-o".into(),
                d.join("n.bin").display().to_string(),
            ],
            "cell_size_m",
        ),
        (
            vec![
                "navmesh".into(),
                "bake".into(),
                "../../assets/scenes/default_living.json".into(),
                "--radius-m".into(),
                "NaN".into(),
                "-o".into(),
                d.join("n.bin").display().to_string(),
            ],
            "agent_radius_m",
        ),
    ];
    for (args, needle) in cases {
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let out = hsi(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!err.contains("panicked"));
    }
    // A NaN point is an error before any search.
    let nav = d.join("nav.bin");
    assert!(
        hsi(&[
            "navmesh",
            "bake",
            "../../assets/scenes/default_living.json",
            "-o",
            nav.to_str().unwrap()
        ])
        .status
        .success()
    );
    let out = hsi(&[
        "navmesh",
        "path",
        nav.to_str().unwrap(),
        "--from",
        "nan,0,0",
        "--to",
        "1,0,1",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!d.join("n.bin").exists(), "no output is written on error");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn body_info_and_render() {
    let out = hsi_ok(&["body", "info", "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["vertices"], 13718);
    assert_eq!(info["joints"].as_array().unwrap().len(), 22);
    assert_eq!(info["keypoints"].as_array().unwrap().len(), 23);
    let d = tmp("body");
    let png = d.join("body.png");
    hsi_ok(&[
        "body",
        "render",
        "--parts",
        "--pixels-per-m",
        "40",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    let out = hsi(&[
        "body",
        "render",
        "--betas",
        "1,x",
        "-o",
        png.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let out = hsi(&["body", "info", "--body", "/nonexistent/anny.safetensors"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/anny"));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn motion_info_and_sheet_on_a_deepmimic_clip() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/motions/deepmimic/humanoid3d_walk.txt");
    if !data.exists() {
        eprintln!("SKIP: {} not found", data.display());
        return;
    }
    let out = hsi_ok(&["motion", "info", data.to_str().unwrap(), "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(info["clips"][0]["name"], "walk");
    assert_eq!(info["clips"][0]["frames"], 39);
    let d = tmp("motion");
    let png = d.join("walk.png");
    hsi_ok(&[
        "motion",
        "sheet",
        data.to_str().unwrap(),
        "--frames",
        "3",
        "--pixels-per-m",
        "40",
        "-o",
        png.to_str().unwrap(),
    ]);
    // Bad input: not JSON, wrong frame width, unknown format.
    let junk = d.join("junk.txt");
    std::fs::write(&junk, "{\"Loop\": \"wrap\", \"Frames\": [[0.03, 1, 2]]}").unwrap();
    let out = hsi(&["motion", "info", junk.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("junk.txt") && err.contains("frame 0"), "{err}");
    let out = hsi(&["motion", "info", png.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn motion_export_writes_a_skinned_glb_of_a_mesh2motion_clip() {
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/motions/mesh2motion/human-base-animations.glb");
    if !data.exists() {
        eprintln!("SKIP: {} not found", data.display());
        return;
    }
    let d = tmp("motion-export");
    let glb = d.join("walk.glb");
    hsi_ok(&[
        "motion",
        "export",
        data.to_str().unwrap(),
        "--clip",
        "Walk_Loop",
        "--fps",
        "30",
        "-o",
        glb.to_str().unwrap(),
    ]);
    let bytes = std::fs::read(&glb).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    // The JSON chunk names the skin, the animation and the 22 joints.
    let json_len = u32::from_le_bytes([bytes[12], bytes[13], bytes[14], bytes[15]]) as usize;
    let doc: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
    assert_eq!(doc["skins"][0]["joints"].as_array().unwrap().len(), 22);
    assert_eq!(doc["animations"][0]["name"], "Walk_Loop");
    // 1.33 s at 30 fps.
    let input = doc["animations"][0]["samplers"][0]["input"]
        .as_u64()
        .unwrap() as usize;
    assert_eq!(doc["accessors"][input]["count"], 41);
    // An unknown clip lists the clips.
    let out = hsi(&[
        "motion",
        "export",
        data.to_str().unwrap(),
        "--clip",
        "Moonwalk",
        "-o",
        glb.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("Moonwalk") && err.contains("Walk_Loop"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn dataset_samp_exports_samps_layout_and_reads_in_python() {
    let dir = tmp("dataset");
    let out_dir = dir.join("samp");
    let sheet = dir.join("sheet.png");
    let out = hsi_ok(&[
        "dataset",
        "samp",
        "--rooms",
        "2",
        "--variants",
        "1",
        "--seed",
        "5",
        "--shard-rows",
        "3000",
        "-o",
        out_dir.to_str().unwrap(),
        "--sheet",
        sheet.to_str().unwrap(),
        "--json",
    ]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = &report["report"]["rows"];
    assert!(
        rows[0].as_u64().unwrap() + rows[1].as_u64().unwrap() > 1000,
        "{report}"
    );
    assert!(out_dir.join("metadata.json").exists() && out_dir.join("norm.safetensors").exists());
    assert!(std::fs::read(&sheet).unwrap().starts_with(b"\x89PNG"));
    // A second run into the same folder is refused unless asked for.
    let again = hsi(&[
        "dataset",
        "samp",
        "--rooms",
        "1",
        "-o",
        out_dir.to_str().unwrap(),
    ]);
    assert!(!again.status.success());
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        err.contains("not empty") && err.lines().count() == 1,
        "{err}"
    );
    let bad = hsi(&[
        "dataset",
        "samp",
        "--rooms",
        "0",
        "-o",
        dir.join("x").to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("rooms"));
    // A malformed clip library, and one missing a clip the composer needs, name the file.
    let lib = dir.join("clips.json");
    for (text, why) in [
        ("[{\"name\": 3}", "not a clip library"),
        ("[]", "no `idle` clip"),
    ] {
        std::fs::write(&lib, text).unwrap();
        let y = dir.join("y");
        let out = hsi(&[
            "dataset",
            "samp",
            "--rooms",
            "1",
            "--motions",
            lib.to_str().unwrap(),
            "-o",
            y.to_str().unwrap(),
        ]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("clips.json") && err.contains(why), "{err}");
        assert!(!y.join("metadata.json").exists());
    }
    // The Python loader (standard library only) reads the export.
    let train = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../python/train");
    let py = Command::new("python3")
        .args(["-m", "unittest", "samp.test_loader"])
        .current_dir(&train)
        .env("HSI_SAMP_EXPORT", &out_dir)
        .output()
        .expect("python3 is needed for the dataset loader test");
    assert!(
        py.status.success(),
        "{}",
        String::from_utf8_lossy(&py.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eval_samp_reports_the_issue_keys_and_draws_trajectories() {
    let d = tmp("eval-samp");
    let png = d.join("traj.png");
    let full = d.join("report.json");
    let out = hsi_ok(&[
        "eval",
        "samp",
        "--task",
        "sit",
        "--trials",
        "3",
        "--seed",
        "4",
        "--max-seconds",
        "4",
        "--plot",
        png.to_str().unwrap(),
        "--output",
        full.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "success_rate",
        "execution_time_s",
        "position_error_cm",
        "rotation_error_deg",
        "penetration_frames_pct",
        "penetration_mean_cm",
        "foot_skating_cm",
        "apd",
        "trials",
        "seed",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["trials"], 3);
    assert_eq!(v["seed"], 4);
    let rate = v["success_rate"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&rate));
    assert!(
        v["apd"].as_f64().unwrap() > 0.0,
        "runs from one start should differ"
    );
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&full).unwrap()).unwrap();
    assert_eq!(report["per_trial"].as_array().unwrap().len(), 3);
    let img = image::open(&png).unwrap();
    assert!(img.width() > 100 && img.height() > 100);
    // Bad input: a models folder that is not one, and an empty furniture folder.
    let bad = hsi(&[
        "eval",
        "samp",
        "--trials",
        "1",
        "--models",
        d.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains(d.to_str().unwrap()));
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let bad = hsi(&[
        "eval",
        "samp",
        "--trials",
        "1",
        "--objects",
        empty.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no OBJ/glTF furniture"));
}

#[test]
fn eval_interphys_reports_the_table_keys() {
    let out = hsi_ok(&[
        "eval",
        "interphys",
        "--task",
        "lie",
        "--trials",
        "3",
        "--seed",
        "2",
        "--policy",
        "zero",
        "--distance",
        "1.5,2",
        "--observe-within",
        "1.5",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "success_rate",
        "execution_time_s",
        "precision_cm",
        "trials",
        "seed",
        "mean_episode_s",
    ] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    assert_eq!(v["trials"], 3);
    assert_eq!(v["seed"], 2);
    assert_eq!(v["task"], "lie");
    // The zero action kneels and falls at once: nothing succeeds, and every trial ends
    // before the 20 s limit.
    assert_eq!(v["success_rate"], 0.0);
    assert_eq!(v["fall_rate"], 1.0);
    let up = v["mean_episode_s"].as_f64().unwrap();
    assert!(up > 0.0 && up < 20.0, "{up}");
    assert_eq!(v["distance_m"], serde_json::json!([1.5, 2.0]));
    assert_eq!(v["observe_within_m"], 1.5);
    let split: u64 = v["by_start"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["trials"].as_u64().unwrap())
        .sum();
    assert_eq!(split, 3, "{v}");
    // Lie runs on beds only: every trial is on one of the two procedural beds.
    let objects = v["by_object"].as_array().unwrap();
    let split: u64 = objects.iter().map(|b| b["trials"].as_u64().unwrap()).sum();
    assert_eq!(split, 3, "{v}");
    for b in objects {
        let name = b["object"].as_str().unwrap();
        assert!(name == "bed_single" || name == "bed_double", "{v}");
        assert_eq!(b["fall_rate"], 1.0, "{v}");
        assert!(b["seat_depth_m"].is_null(), "{v}");
    }
}

/// An OBJ box `size_m` (x, y, z) standing on the floor, named `name` (its category).
fn write_box_obj(path: &Path, name: &str, size_m: [f32; 3]) {
    let mut s = format!("o {name}\n");
    for x in [-0.5, 0.5] {
        for y in [0.0, 1.0] {
            for z in [-0.5, 0.5] {
                let [sx, sy, sz] = size_m;
                s += &format!("v {} {} {}\n", x * sx, y * sy, z * sz);
            }
        }
    }
    for [a, b, c, d] in [
        [1, 2, 4, 3],
        [5, 7, 8, 6],
        [1, 5, 6, 2],
        [3, 4, 8, 7],
        [1, 3, 7, 5],
        [2, 6, 8, 4],
    ] {
        s += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
    }
    std::fs::write(path, s).unwrap();
}

#[test]
fn eval_interphys_names_skipped_objects_in_one_line() {
    let d = tmp("skipped");
    write_box_obj(&d.join("stool.obj"), "chair", [0.45, 0.45, 0.45]);
    for i in 0..7 {
        write_box_obj(&d.join(format!("lamp{i}.obj")), "lamp", [0.1, 1.6, 0.1]);
    }
    let out = hsi_ok(&[
        "eval",
        "interphys",
        "--task",
        "sit",
        "--trials",
        "1",
        "--policy",
        "zero",
        "--objects",
        d.to_str().unwrap(),
        "--json",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("no seat or bed surface"))
        .collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].contains("skipped 7 objects"), "{err}");
    assert!(lines[0].contains("lamp0.obj: lamp"), "{err}");
    assert!(lines[0].contains("and 2 more"), "{err}");
    assert!(!lines[0].contains("stool"), "{err}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["objects"], "1 meshes");
    // The one mesh with a seat is the only object the trials name.
    let objects = v["by_object"].as_array().unwrap();
    assert_eq!(objects.len(), 1, "{v}");
    assert_eq!(objects[0]["trials"], 1, "{v}");
    assert!(
        !objects[0]["object"].as_str().unwrap().contains("lamp"),
        "{v}"
    );
}

#[test]
fn eval_interphys_caps_sit_targets_on_request() {
    let dir = tmp("interphys_cap");
    let trials = dir.join("trials.json");
    let out = hsi_ok(&[
        "eval",
        "interphys",
        "--task",
        "sit",
        "--trials",
        "8",
        "--seed",
        "3",
        "--policy",
        "zero",
        "--sit-depth-max",
        "0.25",
        "--output",
        trials.to_str().unwrap(),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["sit_depth_max_m"], 0.25);
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(&trials).unwrap()).unwrap();
    for trial in t["trials"].as_array().unwrap() {
        let d = trial["seat_depth_m"].as_f64().unwrap();
        assert!(d > 0.05 && d <= 0.25 + 1e-6, "{trial}");
        let o: Vec<f64> = serde_json::from_value(trial["final_seat_offset_m"].clone()).unwrap();
        let len = o.iter().map(|x| x * x).sum::<f64>().sqrt();
        let want = trial["final_distance_m"].as_f64().unwrap();
        assert!((len - want).abs() < 1e-4, "{trial}");
    }
    // Off by default; and not a lie option.
    let out = hsi_ok(&[
        "eval",
        "interphys",
        "--task",
        "sit",
        "--trials",
        "1",
        "--policy",
        "zero",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["sit_depth_max_m"].is_null(), "{v}");
    let out = hsi(&[
        "eval",
        "interphys",
        "--task",
        "lie",
        "--trials",
        "1",
        "--policy",
        "zero",
        "--sit-depth-max",
        "0.3",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("sit task only"));
}

#[test]
fn eval_interphys_rejects_bad_policies_and_objects() {
    let out = hsi(&[
        "eval",
        "interphys",
        "--task",
        "sit",
        "--trials",
        "2",
        "--policy",
        "/nonexistent/policy",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("/nonexistent/policy/model_card.json"), "{err}");
    // No carry policy is shipped: the default names what to pass instead.
    let out = hsi(&["eval", "interphys", "--task", "carry", "--trials", "2"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no carry policy is shipped") && err.contains("--policy zero"),
        "{err}"
    );
    let out = hsi(&[
        "eval",
        "interphys",
        "--task",
        "carry",
        "--trials",
        "2",
        "--policy",
        "zero",
        "--objects",
        "/tmp",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("carry"));
    for (arg, says) in [
        ("--distance=4,1", "distance_m"),
        ("--distance=1", "LO,HI"),
        ("--distance=a,b", "LO,HI"),
        ("--observe-within=0", "observe_within_m"),
        ("--observe-within=-2", "observe_within_m"),
        ("--observe-within=NaN", "observe_within_m"),
        ("--sit-depth-max=0", "sit_depth_max_m"),
        ("--sit-depth-max=NaN", "sit_depth_max_m"),
    ] {
        let out = hsi(&[
            "eval",
            "interphys",
            "--trials",
            "2",
            "--policy",
            "zero",
            arg,
        ]);
        assert!(!out.status.success(), "{arg}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{arg}: {err}");
    }
}

#[test]
fn bench_prox_exports_frames_that_fit_prox_reads() {
    let dir = tmp("prox");
    let d = dir.to_str().unwrap();
    let out = hsi_ok(&[
        "bench",
        "prox",
        "--frames",
        "2",
        "--seed",
        "4",
        "--configs",
        "rgb,prox-d",
        "--sdf-spacing-m",
        "0.1",
        "--export",
        d,
        "--json",
    ]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for config in ["rgb", "prox-d"] {
        let c = &report["configs"][config];
        for key in [
            "pje_mm",
            "v2v_mm",
            "p_pje_mm",
            "p_v2v_mm",
            "penetration_mean_cm",
            "seconds_per_frame",
        ] {
            assert!(c[key].as_f64().unwrap().is_finite(), "{config}.{key}: {c}");
        }
        assert_eq!(c["frames"], 2);
    }
    let f = dir.join("frame000");
    let p = |n: &str| f.join(n).to_str().unwrap().to_string();
    let fit = dir.join("fit.json");
    let glb = dir.join("fit.glb");
    hsi_ok(&[
        "fit",
        "prox",
        "--scene",
        &p("scene.json"),
        "--keypoints",
        &p("keypoints.json"),
        "--camera",
        &p("camera.json"),
        "--depth",
        &p("depth.png"),
        "--mask",
        &p("mask.png"),
        "--sdf-spacing-m",
        "0.1",
        "-o",
        fit.to_str().unwrap(),
        "--glb",
        glb.to_str().unwrap(),
    ]);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&fit).unwrap()).unwrap();
    assert_eq!(v["fit"]["config"], "prox-d");
    assert!(v["fit"]["energies"]["total"].as_f64().unwrap().is_finite());
    assert!(v["fit"]["iterations"].as_u64().unwrap() > 0);
    assert_eq!(v["fit"]["betas"].as_array().unwrap().len(), 16);
    assert!(std::fs::metadata(&glb).unwrap().len() > 100_000);
    // Malformed keypoints: exit 1 and one line naming the file; nothing written.
    let bad = dir.join("bad_keypoints.json");
    std::fs::write(&bad, r#"{"people": [{"pose_keypoints_2d": [1, 2, 3]}]}"#).unwrap();
    let out2 = dir.join("never.json");
    let r = hsi(&[
        "fit",
        "prox",
        "--scene",
        &p("scene.json"),
        "--keypoints",
        bad.to_str().unwrap(),
        "--camera",
        &p("camera.json"),
        "--terms",
        "rgb",
        "--sdf-spacing-m",
        "0.1",
        "-o",
        out2.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(1));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("bad_keypoints.json") && err.contains("3 values"),
        "{err}"
    );
    assert!(!out2.exists());
    let r = hsi(&["bench", "prox", "--frames", "1", "--configs", "nope"]);
    assert_eq!(r.status.code(), Some(1));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn place_posa_writes_placements_and_names_bad_body_files() {
    let dir = tmp("posa");
    let scene = dir.join("room.json");
    hsi_ok(&[
        "scene",
        "gen",
        "--kind",
        "living",
        "--seed",
        "3",
        "-o",
        scene.to_str().unwrap(),
    ]);
    // A sitting pose: hips and knees bent 90 degrees.
    let mut rotations = vec![[0.0f32; 3]; 22];
    rotations[1] = [-1.5, 0.0, 0.0];
    rotations[5] = [-1.5, 0.0, 0.0];
    rotations[2] = [1.5, 0.0, 0.0];
    rotations[6] = [1.5, 0.0, 0.0];
    let body = dir.join("pose.json");
    std::fs::write(
        &body,
        serde_json::json!({"betas": [0.5, -0.3], "rotations": rotations}).to_string(),
    )
    .unwrap();
    let out = dir.join("placements.json");
    let glb = dir.join("placed.glb");
    let args = |body: &Path, out: &Path| -> Vec<String> {
        [
            "place",
            "posa",
            "--scene",
            scene.to_str().unwrap(),
            "--body",
            body.to_str().unwrap(),
            "--samples",
            "2",
            "--sdf-spacing-m",
            "0.06",
            "-o",
            out.to_str().unwrap(),
            "--glb",
            glb.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    let a = args(&body, &out);
    hsi_ok(&a.iter().map(String::as_str).collect::<Vec<_>>());
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let placements = v["placements"].as_array().unwrap();
    assert_eq!(placements.len(), 2);
    for p in placements {
        let nc = p["non_collision"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&nc), "{nc}");
        assert_eq!(p["rotations"].as_array().unwrap().len(), 22);
        assert_eq!(p["feature_map"]["contact"].as_array().unwrap().len(), 655);
        assert!(
            p["placement"]["terms"]["total"]
                .as_f64()
                .unwrap()
                .is_finite()
        );
    }
    assert!(std::fs::metadata(&glb).unwrap().len() > 100_000);
    // Malformed bodies: exit 1, one line naming the file, nothing written.
    let mut odd = vec![serde_json::json!([0, 0, 0]); 22];
    odd[7] = serde_json::json!([0, 0, "x"]);
    let odd = serde_json::json!({ "rotations": odd }).to_string();
    for (name, text, says) in [
        ("short.json", r#"{"rotations": [[0, 0, 0]]}"#, "1 joints"),
        ("odd.json", odd.as_str(), "[x, y, z]"),
        ("junk.json", "not json", "not JSON"),
    ] {
        let bad = dir.join(name);
        std::fs::write(&bad, text).unwrap();
        let never = dir.join("never.json");
        let a = args(&bad, &never);
        let r = hsi(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert_eq!(r.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(name) && err.contains(says), "{name}: {err}");
        assert!(!never.exists());
    }
}

#[test]
fn bench_posa_reports_the_placement_scores() {
    let out = hsi_ok(&[
        "bench",
        "posa",
        "--bodies",
        "3",
        "--seed",
        "2",
        "--sdf-spacing-m",
        "0.08",
        "--json",
    ]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in [
        "non_collision",
        "contact",
        "entropy",
        "cluster_size",
        "seconds_per_body",
    ] {
        assert!(report[key].as_f64().unwrap().is_finite(), "{key}: {report}");
    }
    assert_eq!(report["bodies"], 3);
    let r = hsi(&["bench", "posa", "--bodies", "0"]);
    assert_eq!(r.status.code(), Some(1));
}

#[test]
fn dataset_posa_writes_training_pairs() {
    let dir = tmp("posa-data");
    hsi_ok(&[
        "dataset",
        "posa",
        "--samples",
        "4",
        "--val-samples",
        "0",
        "--rooms",
        "4",
        "--sdf-spacing-m",
        "0.1",
        "-o",
        dir.to_str().unwrap(),
    ]);
    let bytes = std::fs::read(dir.join("train.safetensors")).unwrap();
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    let header: serde_json::Value = serde_json::from_slice(&bytes[8..8 + n]).unwrap();
    assert_eq!(header["vertices"]["shape"], serde_json::json!([4, 655, 3]));
    assert_eq!(header["semantics"]["shape"], serde_json::json!([4, 655]));
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("metadata.json")).unwrap()).unwrap();
    assert_eq!(meta["train_samples"], 4);
    let r = hsi(&[
        "dataset",
        "posa",
        "--rooms",
        "2",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(1));
}
