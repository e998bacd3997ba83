//! `hsi body ...`: inspect and draw the body model.

use anyhow::{Context as _, Result};
use clap::Subcommand;
use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::glam::Vec3;
use hsi_core::skeleton::{JOINT_NAMES, joint_index};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum BodyCommand {
    /// Vertices, joints, keypoints, parts and shape space of the body asset.
    Info {
        /// Body asset (default: the shipped `assets/body/anny.safetensors`, or $HSI_BODY).
        #[arg(long)]
        body: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Draw the body in a few poses (rest, stride, seated, reaching) as a PNG.
    Render {
        #[arg(long)]
        body: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        /// Colour by body part instead of one skin colour.
        #[arg(long)]
        parts: bool,
        /// Shape coefficients, comma separated (missing ones are 0).
        #[arg(long, allow_hyphen_values = true)]
        betas: Option<String>,
        #[arg(long, default_value_t = 160.0)]
        pixels_per_m: f32,
        #[arg(long, value_enum, default_value = "iso")]
        view: crate::plan::View,
    },
}

fn load(body: Option<PathBuf>) -> Result<BodyModel> {
    Ok(BodyModel::load(
        &body.unwrap_or_else(BodyModel::default_path),
    )?)
}

/// A few poses in the skeleton's convention (axis-angle about world axes; flexing a hip
/// forward is a negative rotation about +X).
fn poses() -> Vec<(&'static str, BodyPose)> {
    let set = |pairs: &[(&str, Vec3)]| {
        let mut p = BodyPose::default();
        for (name, r) in pairs {
            if let Some(j) = joint_index(name) {
                p.rotations[j] = *r;
            }
        }
        p
    };
    let x = |a: f32| Vec3::new(a, 0.0, 0.0);
    vec![
        ("rest", BodyPose::default()),
        (
            "stride",
            set(&[
                ("left_hip", x(-0.45)),
                ("left_knee", x(0.25)),
                ("right_hip", x(0.35)),
                ("right_knee", x(0.55)),
                ("right_ankle", x(-0.2)),
                ("left_shoulder", x(0.4)),
                ("right_shoulder", x(-0.4)),
                ("left_elbow", x(-0.3)),
                ("right_elbow", x(-0.5)),
            ]),
        ),
        (
            "seated",
            set(&[
                ("left_hip", x(-1.5)),
                ("right_hip", x(-1.5)),
                ("left_knee", x(1.5)),
                ("right_knee", x(1.5)),
                ("spine1", x(0.15)),
            ]),
        ),
        (
            "reaching",
            set(&[
                ("right_shoulder", Vec3::new(-1.2, 0.0, -0.6)),
                ("right_elbow", Vec3::new(0.0, -0.4, 0.0)),
                ("left_shoulder", Vec3::new(0.0, 0.0, -0.3)),
                ("spine2", Vec3::new(0.0, 0.3, 0.0)),
                ("head", Vec3::new(0.2, 0.3, 0.0)),
            ]),
        ),
    ]
}

const PART_COLOURS: [[f32; 3]; 16] = [
    [0.90, 0.75, 0.55],
    [0.30, 0.55, 0.85],
    [0.20, 0.35, 0.65],
    [0.85, 0.30, 0.30],
    [0.45, 0.75, 0.40],
    [0.75, 0.45, 0.80],
    [0.30, 0.65, 0.35],
    [0.60, 0.35, 0.70],
    [0.95, 0.85, 0.30],
    [0.95, 0.60, 0.20],
    [0.40, 0.80, 0.80],
    [0.80, 0.80, 0.40],
    [0.25, 0.60, 0.60],
    [0.65, 0.65, 0.30],
    [0.55, 0.40, 0.30],
    [0.40, 0.30, 0.25],
];

pub fn run(cmd: BodyCommand) -> Result<ExitCode> {
    match cmd {
        BodyCommand::Info { body, json } => {
            let m = load(body)?;
            let mut shape = BodyShape::default();
            m.shape(&[], &mut shape)?;
            let mut counts = vec![0usize; m.part_names.len()];
            for &p in &m.parts {
                counts[p as usize] += 1;
            }
            let min_y = shape.ground_y();
            let max_y = shape
                .rest_vertices
                .iter()
                .map(|v| v.y)
                .fold(f32::NEG_INFINITY, f32::max);
            let info = json!({
                "vertices": m.vertex_count(),
                "faces": m.faces.len(),
                "shape_coefficients": m.shape_count(),
                "height_m": max_y - min_y,
                "joints": JOINT_NAMES.iter().zip(shape.rest_joints.iter()).map(|(n, p)| json!({"name": n, "rest": p.to_array()})).collect::<Vec<_>>(),
                "keypoints": m.keypoint_names,
                "parts": m.part_names.iter().zip(&counts).map(|(n, c)| json!({"name": n, "vertices": c})).collect::<Vec<_>>(),
                "downsample": m.downsample_indices.len(),
            });
            if json {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                println!(
                    "{} vertices, {} faces, {} shape coefficients, {:.2} m tall at rest; {} joints, {} keypoints, {} parts, {}-vertex downsampling",
                    m.vertex_count(),
                    m.faces.len(),
                    m.shape_count(),
                    max_y - min_y,
                    JOINT_NAMES.len(),
                    m.keypoint_count(),
                    m.part_names.len(),
                    m.downsample_indices.len()
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        BodyCommand::Render {
            body,
            output,
            parts,
            betas,
            pixels_per_m,
            view,
        } => {
            let m = load(body)?;
            let betas: Vec<f32> = match betas {
                None => Vec::new(),
                Some(s) => s
                    .split(',')
                    .map(|x| x.trim().parse::<f32>())
                    .collect::<Result<_, _>>()
                    .with_context(|| format!("--betas `{s}` is not a list of numbers"))?,
            };
            let mut shape = BodyShape::default();
            m.shape(&betas, &mut shape)?;
            let mut overlay = crate::plan::Overlay::default();
            let mut out = BodyOutput::default();
            let list = poses();
            for (i, (_, pose)) in list.iter().enumerate() {
                let mut p = *pose;
                p.translation = Vec3::new(1.8 - i as f32 * 1.2, 0.0, 0.0);
                m.pose(&shape, &p, &mut out)?;
                let ground = out
                    .vertices
                    .iter()
                    .map(|v| v.y)
                    .fold(f32::INFINITY, f32::min);
                let lift = Vec3::Y * -ground;
                for f in &m.faces {
                    let tri = f.map(|i| out.vertices[i as usize] + lift);
                    let colour = if parts {
                        let part = m.parts[f[0] as usize] as usize;
                        PART_COLOURS[part % PART_COLOURS.len()]
                    } else {
                        [0.86, 0.68, 0.55]
                    };
                    overlay.triangles.push((tri, colour));
                }
            }
            let scene = crate::plan::floor_scene(
                "body",
                Vec3::new(-2.4, -0.02, -0.7),
                Vec3::new(2.4, 0.0, 0.7),
            );
            let png = crate::plan::draw(&scene, pixels_per_m, view, &overlay)?;
            hsi_core::io::write_atomic(&output, &png)?;
            eprintln!(
                "wrote {} ({})",
                output.display(),
                list.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}
