//! The windowed viewer under Xvfb: it opens, draws, saves a screenshot of the whole window and
//! quits; a bad scene file still opens (with the error shown) instead of crashing. Skips when
//! `xvfb-run` is missing, except under CI.
#![allow(clippy::unwrap_used)]

use std::process::Command;

fn xvfb() -> bool {
    let ok = Command::new("sh")
        .args(["-c", "command -v xvfb-run"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(std::env::var_os("CI").is_none(), "CI needs xvfb-run");
        eprintln!("SKIP: no xvfb-run");
    }
    ok
}

fn run_window(extra: &[&str], shot: &std::path::Path) -> std::process::Output {
    let mut args = vec![
        "-a",
        "-s",
        "-screen 0 1280x800x24",
        env!("CARGO_BIN_EXE_hsi-viewer"),
        "--frames",
        "8",
        "--window-screenshot",
        shot.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    Command::new("xvfb-run").args(&args).output().unwrap()
}

#[test]
fn the_window_opens_draws_and_saves_a_screenshot() {
    if !xvfb() {
        return;
    }
    let dir = std::env::temp_dir().join(format!("hsi-window-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("window.png");
    let out = run_window(&["--characters", "2"], &shot);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("rendering on"), "{err}");
    let img = image::open(&shot).unwrap().to_rgba8();
    assert!(img.width() >= 640 && img.height() >= 400);
    // Not one colour: panels and the room.
    let first = *img.get_pixel(0, 0);
    assert!(img.pixels().filter(|p| **p != first).count() > 10_000);

    // A bad scene: an error line, the window still opens.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{ not json").unwrap();
    let out = run_window(&[bad.to_str().unwrap()], &shot);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("bad.json"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_scene_headless_is_one_error_line() {
    let dir = std::env::temp_dir().join(format!("hsi-badscene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("broken.obj");
    std::fs::write(&bad, "v 1 2\nf 1 2 3\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_hsi-viewer"))
        .args([
            bad.to_str().unwrap(),
            "--screenshot",
            dir.join("x.png").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("broken.obj") && err.lines().filter(|l| l.contains("error")).count() >= 1,
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.join("x.png").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
