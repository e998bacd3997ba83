//! `hsi motion ...`: inspect motion clips and draw them on the body.

use anyhow::{Result, bail};
use clap::Subcommand;
use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::glam::Vec3;
use hsi_core::motion::{CMU_SCALE_M, MotionClip, load_bvh, load_deepmimic};
use hsi_core::skeleton::JOINT_NAMES;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum MotionCommand {
    /// Clips, frames, rate, duration and joints of a motion file (DeepMimic .txt, CMU .bvh).
    Info {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// A contact sheet: frames of the clip retargeted onto the Anny body, side by side.
    Sheet {
        file: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
        /// Frames to draw, evenly spread over the clip.
        #[arg(long, default_value_t = 6)]
        frames: usize,
        #[arg(long, default_value_t = 110.0)]
        pixels_per_m: f32,
    },
}

fn load(file: &Path, shape: &BodyShape) -> Result<MotionClip> {
    let ground = shape.ground_y();
    match file.extension().and_then(|e| e.to_str()) {
        Some("txt") | Some("json") => Ok(load_deepmimic(file, &shape.rest_joints, ground)?),
        Some("bvh") => Ok(load_bvh(file, &shape.rest_joints, ground, CMU_SCALE_M)?),
        _ => bail!(
            "{}: unsupported motion file (DeepMimic .txt and CMU-style .bvh today)",
            file.display()
        ),
    }
}

pub fn run(cmd: MotionCommand) -> Result<ExitCode> {
    let model = BodyModel::load(&BodyModel::default_path())?;
    let mut shape = BodyShape::default();
    model.shape(&[], &mut shape)?;
    match cmd {
        MotionCommand::Info { file, json } => {
            let clip = load(&file, &shape)?;
            let info = json!({
                "clips": [{
                    "name": clip.name, "frames": clip.frame_count(), "fps": clip.fps,
                    "duration_s": clip.duration_s(), "looping": clip.looping, "labels": clip.labels,
                }],
                "joints": JOINT_NAMES,
            });
            if json {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                println!(
                    "{}: {} frames at {:.1} fps ({:.2} s{}), retargeted onto {} joints",
                    clip.name,
                    clip.frame_count(),
                    clip.fps,
                    clip.duration_s(),
                    if clip.looping { ", loops" } else { "" },
                    JOINT_NAMES.len()
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        MotionCommand::Sheet {
            file,
            output,
            frames,
            pixels_per_m,
        } => {
            let clip = load(&file, &shape)?;
            let frames = frames.clamp(1, 24);
            let mut overlay = crate::plan::Overlay::default();
            let mut out = BodyOutput::default();
            let spacing = 1.3;
            let mut lo = Vec3::splat(f32::INFINITY);
            let mut hi = Vec3::splat(f32::NEG_INFINITY);
            for k in 0..frames {
                let t = if frames == 1 {
                    0.0
                } else {
                    clip.duration_s() * k as f32 / (frames - 1) as f32
                };
                let p = clip.sample(t);
                // Each frame in its own slot along -X, keeping its own height and depth.
                let offset = Vec3::new(
                    -(k as f32) * spacing - p.root_translation.x,
                    0.0,
                    -p.root_translation.z,
                );
                let pose = BodyPose {
                    rotations: p.rotations.map(|q| q.to_scaled_axis()),
                    translation: p.root_translation + offset,
                };
                model.pose(&shape, &pose, &mut out)?;
                for f in &model.faces {
                    let tri = f.map(|i| out.vertices[i as usize]);
                    for v in tri {
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                    overlay.triangles.push((tri, [0.86, 0.68, 0.55]));
                }
            }
            let ground = shape.ground_y();
            let scene = crate::plan::floor_scene(
                "sheet",
                Vec3::new(lo.x - 0.3, ground - 0.02, lo.z - 0.3),
                Vec3::new(hi.x + 0.3, ground, hi.z + 0.3),
            );
            let png = crate::plan::draw(&scene, pixels_per_m, crate::plan::View::Iso, &overlay)?;
            hsi_core::io::write_atomic(&output, &png)?;
            eprintln!(
                "wrote {} ({} frames of {})",
                output.display(),
                frames,
                clip.name
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}
