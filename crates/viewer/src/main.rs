//! `hsi-viewer`: the interactive viewer, or (`--screenshot`) one offscreen render to a PNG.

mod app;

use anyhow::{Context as _, Result, bail};
use clap::Parser;
use hsi_viewer::camera::OrbitCamera;
use hsi_viewer::controller::{Command, ControlInput};
use hsi_viewer::render::offscreen::{Gpu, View, render_world};
use hsi_viewer::render::{FrameSettings, Renderer, SceneMesh};
use hsi_viewer::world::{ControllerKind, Overlays, World, default_camera, load_scene};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, Parser)]
#[command(
    name = "hsi-viewer",
    about = "The hsi viewer: a furnished room and characters you steer (WASD/arrows, Shift runs, \
             Space stops; click furniture to sit or lie; drag to orbit, wheel to zoom).",
    version
)]
struct Args {
    /// Scene file (.json, .obj, .gltf, .glb); default: the embedded living room.
    scene: Option<PathBuf>,
    /// Same as the positional scene path.
    #[arg(long = "scene", conflicts_with = "scene")]
    scene_flag: Option<PathBuf>,
    /// Render offscreen to this PNG and exit (no window, no X server).
    #[arg(long)]
    screenshot: Option<PathBuf>,
    /// Control steps (at 30 Hz) before the screenshot.
    #[arg(long, default_value_t = 1)]
    frames: u32,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    size: String,
    /// Camera: orbit:YAW,PITCH,DIST (degrees, degrees, metres) about the room's centre.
    #[arg(long)]
    camera: Option<String>,
    /// Characters in the room.
    #[arg(long, default_value_t = 1)]
    characters: usize,
    /// Seed for character placement and gait phases.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// In screenshot mode, walk the first character forward (tests and demos).
    #[arg(long)]
    walk: bool,
    /// Print the screenshot's facts as JSON (adapter, timings, pelvis pixel).
    #[arg(long)]
    json: bool,
    /// Overlays, comma-separated: anchors, navmesh, path, goals, skeleton, sdf:HEIGHT, contact,
    /// parts.
    #[arg(long, default_value = "")]
    overlays: String,
    /// In screenshot mode, send the first character to sit on the first seat before stepping.
    #[arg(long)]
    sit: bool,
    /// Character controller: `samp` (MotionNet + GoalNet, the default; falls back to clips
    /// when the models or ONNX Runtime are missing), `clips` (clip playback) or `interphys`
    /// (the rapier humanoid driven by the shipped InterPhys sit policy).
    #[arg(long, default_value = "samp")]
    controller: String,
    /// Windowed: save a screenshot of the whole window after `--frames` frames, then quit.
    #[arg(long)]
    window_screenshot: Option<PathBuf>,
}

fn controller_kind(s: &str) -> Result<ControllerKind> {
    match s {
        "samp" => Ok(ControllerKind::Samp),
        "clips" => Ok(ControllerKind::Clips),
        "interphys" => Ok(ControllerKind::Interphys),
        other => bail!("--controller `{other}`: expected samp, clips or interphys"),
    }
}

fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once('x')
        .with_context(|| format!("--size `{s}`: expected WIDTHxHEIGHT"))?;
    let (w, h): (u32, u32) = (
        w.trim()
            .parse()
            .with_context(|| format!("--size `{s}`: bad width"))?,
        h.trim()
            .parse()
            .with_context(|| format!("--size `{s}`: bad height"))?,
    );
    if !(16..=8192).contains(&w) || !(16..=8192).contains(&h) {
        bail!("--size `{s}`: each side must be 16..=8192 pixels");
    }
    Ok((w, h))
}

fn screenshot(args: &Args, out: &Path, scene_path: Option<&Path>) -> Result<()> {
    let (width, height) = parse_size(&args.size)?;
    let scene = load_scene(scene_path)?;
    let mut camera = default_camera(&scene);
    if let Some(text) = &args.camera {
        let c = OrbitCamera::parse(text).map_err(anyhow::Error::msg)?;
        camera = OrbitCamera {
            target: camera.target,
            ..c
        };
    }
    let overlays = Overlays::parse(&args.overlays)?;
    let t0 = Instant::now();
    let gpu = Gpu::headless()?;
    let mut world = World::with_controller(
        scene,
        args.characters,
        args.seed,
        controller_kind(&args.controller)?,
    )?;
    if args.sit {
        let seat = world.scene.objects().iter().enumerate().find_map(|(i, o)| {
            o.world_anchors().into_iter().find_map(|a| match a {
                hsi_core::Anchor::Sit { pelvis, facing } => Some((pelvis, facing, i)),
                _ => None,
            })
        });
        match (seat, world.characters.first_mut()) {
            (Some((seat, facing, i)), Some(c)) => c.controller.command(Command::Sit {
                seat,
                facing,
                object: Some(i),
            }),
            _ => bail!("--sit: the scene has no sit anchor (or no character)"),
        }
    }
    let mut renderer = Renderer::new(&gpu.device, SceneMesh::from_scene(&world.scene));
    let setup_s = t0.elapsed().as_secs_f64();
    let input = ControlInput {
        move_xz: if args.walk {
            glam::Vec2::new(0.0, 1.0)
        } else {
            glam::Vec2::ZERO
        },
        ..ControlInput::default()
    };
    for _ in 0..args.frames.max(1) {
        world.step(&input, 1.0 / 30.0);
    }
    let t1 = Instant::now();
    let view = View {
        camera,
        width,
        height,
        settings: FrameSettings::default(),
        overlays,
    };
    let (rgba, cpu_s) = render_world(&gpu, &mut renderer, &mut world, &view)?;
    let frame_s = t1.elapsed().as_secs_f64();
    let img = image::RgbaImage::from_raw(width, height, rgba)
        .context("the read-back has the wrong size")?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    hsi_core::io::write_atomic(out, &png)?;
    let pelvis = world.pelvis(0);
    let pixel = pelvis.and_then(|p| camera.project(p, width, height));
    if args.json {
        let facts = serde_json::json!({
            "output": out, "width": width, "height": height,
            "adapter": gpu.adapter_name, "backend": gpu.backend,
            "characters": world.characters.len(),
            "pelvis": pelvis.map(|p| p.to_array()),
            "pelvis_pixel": pixel.map(|(x, y)| [x, y]),
            "setup_s": setup_s, "frame_cpu_s": cpu_s, "frame_total_s": frame_s,
        });
        println!("{facts}");
    } else {
        eprintln!(
            "wrote {} ({width}x{height}) on {} ({}): frame {:.1} ms CPU, {:.1} ms with the GPU and read-back",
            out.display(),
            gpu.adapter_name,
            gpu.backend,
            cpu_s * 1e3,
            frame_s * 1e3
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    let scene_path = args.scene.clone().or(args.scene_flag.clone());
    let result = match &args.screenshot {
        Some(out) => screenshot(&args, out, scene_path.as_deref()),
        None => app::run(app::RunOptions {
            scene: scene_path,
            characters: args.characters,
            seed: args.seed,
            controller: match controller_kind(&args.controller) {
                Ok(k) => k,
                Err(e) => {
                    eprintln!("hsi-viewer: error: {e:#}");
                    return ExitCode::FAILURE;
                }
            },
            window_screenshot: args
                .window_screenshot
                .clone()
                .map(|p| (p, args.frames.max(2))),
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hsi-viewer: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
