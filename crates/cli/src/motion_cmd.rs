//! `hsi motion ...`: inspect motion clips and draw them on the body.

use anyhow::{Result, bail};
use clap::Subcommand;
use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::glam::Vec3;
use hsi_core::motion::{CMU_SCALE_M, MotionClip, load_amp, load_bvh, load_deepmimic, load_gltf};
use hsi_core::skeleton::JOINT_NAMES;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum MotionCommand {
    /// Clips, frames, rate, duration and joints of a motion file (glTF .glb/.gltf, DeepMimic
    /// .txt, CMU-style .bvh, AMP poselib .npy), as retargeted onto the canonical skeleton.
    Info {
        file: PathBuf,
        #[arg(long)]
        json: bool,
    },
    /// A contact sheet: frames of one or more clips retargeted onto the Anny body, a row per
    /// clip.
    Sheet {
        /// Motion files to take the clips from.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Clips to draw, in rows (comma-separated or repeated; default: the first clip).
        #[arg(long, value_delimiter = ',')]
        clip: Vec<String>,
        #[arg(short, long)]
        output: PathBuf,
        /// Frames to draw per clip, evenly spread over it.
        #[arg(long, default_value_t = 6)]
        frames: usize,
        #[arg(long, default_value_t = 110.0)]
        pixels_per_m: f32,
    },
    /// Clips retargeted onto the Anny skeleton, saved as a JSON clip library (what the viewer's
    /// clip-playback controller ships with: `assets/motions/playback.json`).
    Pack {
        /// Motion files to take the clips from.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// `NAME=CLIP` pairs (comma-separated): the library name and the source clip.
        #[arg(long, value_delimiter = ',', required = true)]
        clip: Vec<String>,
        /// Resample to this rate (frames per second).
        #[arg(long, default_value_t = 30.0)]
        fps: f32,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// The clip retargeted onto the skinned Anny body as a .glb (plays in Blender).
    Export {
        file: PathBuf,
        /// Clip to export (default: the first clip in the file).
        #[arg(long)]
        clip: Option<String>,
        /// Resample to this rate first (frames per second; default: the clip's own).
        #[arg(long)]
        fps: Option<f32>,
        #[arg(short, long)]
        output: PathBuf,
    },
}

fn load(file: &Path, shape: &BodyShape) -> Result<Vec<MotionClip>> {
    let ground = shape.ground_y();
    let rest = &shape.rest_joints;
    match file.extension().and_then(|e| e.to_str()) {
        Some("glb") | Some("gltf") => Ok(load_gltf(file, rest, ground, None)?),
        Some("txt") | Some("json") => Ok(vec![load_deepmimic(file, rest, ground)?]),
        Some("bvh") => Ok(vec![load_bvh(file, rest, ground, CMU_SCALE_M)?]),
        Some("npy") => Ok(vec![load_amp(file, rest, ground)?]),
        _ => bail!(
            "{}: unsupported motion file (glTF .glb/.gltf, DeepMimic .txt, CMU-style .bvh, AMP .npy)",
            file.display()
        ),
    }
}

/// Every clip of `files`, and the files' names for messages.
fn load_all(files: &[PathBuf], shape: &BodyShape) -> Result<(Vec<MotionClip>, String)> {
    let mut all = Vec::new();
    for f in files {
        all.extend(load(f, shape)?);
    }
    let names = files
        .iter()
        .map(|f| f.display().to_string())
        .collect::<Vec<_>>()
        .join(", ");
    Ok((all, names))
}

/// `clip` raised so the body stays above the floor (see `BodyModel::lift_clip_above_floor`).
fn on_floor(model: &BodyModel, shape: &BodyShape, clip: &MotionClip) -> Result<MotionClip> {
    let mut c = clip.clone();
    let lift = model.lift_clip_above_floor(shape, &mut c, shape.ground_y())?;
    if lift > 0.01 {
        eprintln!(
            "{}: raised {:.0} mm so the body stays above the floor",
            c.name,
            lift * 1e3
        );
    }
    Ok(c)
}

/// The clip called `name` among `clips`, or a message listing them.
fn pick<'a>(clips: &'a [MotionClip], name: &str, files: &str) -> Result<&'a MotionClip> {
    clips.iter().find(|c| c.name == name).ok_or_else(|| {
        anyhow::anyhow!(
            "no clip `{name}` in {files}; clips are: {}",
            clips
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )
    })
}

pub fn run(cmd: MotionCommand) -> Result<ExitCode> {
    let model = BodyModel::load(&BodyModel::default_path())?;
    let mut shape = BodyShape::default();
    model.shape(&[], &mut shape)?;
    match cmd {
        MotionCommand::Info { file, json } => {
            let clips = load(&file, &shape)?;
            if json {
                let info = json!({
                    "file": file,
                    "clips": clips.iter().map(|c| json!({
                        "name": c.name, "frames": c.frame_count(), "fps": c.fps,
                        "duration_s": c.duration_s(), "looping": c.looping, "labels": c.labels,
                    })).collect::<Vec<_>>(),
                    "joints": JOINT_NAMES,
                });
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                println!(
                    "{}: {} clip{}, retargeted onto {} joints ({})",
                    file.display(),
                    clips.len(),
                    if clips.len() == 1 { "" } else { "s" },
                    JOINT_NAMES.len(),
                    JOINT_NAMES.join(" ")
                );
                for c in &clips {
                    println!(
                        "  {:28} {:5} frames at {:4.1} fps ({:6.2} s){}{}",
                        c.name,
                        c.frame_count(),
                        c.fps,
                        c.duration_s(),
                        if c.looping { ", loops" } else { "" },
                        if c.labels.is_empty() {
                            String::new()
                        } else {
                            format!(", {}", c.labels.join(","))
                        }
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        MotionCommand::Sheet {
            files,
            clip,
            output,
            frames,
            pixels_per_m,
        } => {
            let (all, names) = load_all(&files, &shape)?;
            let rows: Vec<MotionClip> = if clip.is_empty() {
                all.first().into_iter().cloned().collect()
            } else {
                clip.iter()
                    .map(|n| on_floor(&model, &shape, pick(&all, n, &names)?))
                    .collect::<Result<_>>()?
            };
            let frames = frames.clamp(1, 24);
            let mut overlay = crate::plan::Overlay::default();
            let mut out = BodyOutput::default();
            let (col_m, row_m) = (1.3, 2.2);
            let mut lo = Vec3::splat(f32::INFINITY);
            let mut hi = Vec3::splat(f32::NEG_INFINITY);
            for (r, clip) in rows.iter().enumerate() {
                for k in 0..frames {
                    let t = if frames == 1 {
                        0.0
                    } else {
                        clip.duration_s() * k as f32 / (frames - 1) as f32
                    };
                    let p = clip.sample(t);
                    // Each frame in its own slot (columns along -X, rows along +Z), keeping
                    // its own height.
                    let offset = Vec3::new(
                        -(k as f32) * col_m - p.root_translation.x,
                        0.0,
                        r as f32 * row_m - p.root_translation.z,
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
                "wrote {} ({} frames each of {})",
                output.display(),
                frames,
                rows.iter()
                    .map(|c| c.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            Ok(ExitCode::SUCCESS)
        }
        MotionCommand::Pack {
            files,
            clip,
            fps,
            output,
        } => {
            if !(fps.is_finite() && fps > 0.0) {
                bail!("--fps {fps}: must be a positive number");
            }
            let (all, names) = load_all(&files, &shape)?;
            let mut library = Vec::new();
            for pair in &clip {
                let (name, source) = pair
                    .split_once('=')
                    .ok_or_else(|| anyhow::anyhow!("--clip `{pair}`: expected NAME=CLIP"))?;
                let mut c = on_floor(&model, &shape, pick(&all, source, &names)?)?.resampled(fps);
                c.name = name.to_string();
                library.push(c);
            }
            let json = serde_json::to_vec(&library)?;
            hsi_core::io::write_atomic(&output, &json)?;
            eprintln!(
                "wrote {}: {} clips, {} frames, {} KB",
                output.display(),
                library.len(),
                library.iter().map(|c| c.frame_count()).sum::<usize>(),
                json.len() / 1024
            );
            Ok(ExitCode::SUCCESS)
        }
        MotionCommand::Export {
            file,
            clip,
            fps,
            output,
        } => {
            let clips = load(&file, &shape)?;
            let chosen = match &clip {
                Some(name) => pick(&clips, name, &file.display().to_string())?,
                None => clips
                    .first()
                    .ok_or_else(|| anyhow::anyhow!("{}: no clips", file.display()))?,
            };
            let chosen = match fps {
                Some(f) if f.is_finite() && f > 0.0 => chosen.resampled(f),
                Some(f) => bail!("--fps {f}: must be a positive number"),
                None => chosen.clone(),
            };
            let chosen = on_floor(&model, &shape, &chosen)?;
            hsi_core::io::export_motion_glb(&model, &shape, &chosen, &output)?;
            eprintln!(
                "wrote {}: {} ({} frames at {} fps) on the Anny body, {} joints",
                output.display(),
                chosen.name,
                chosen.frame_count(),
                chosen.fps,
                JOINT_NAMES.len()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}
