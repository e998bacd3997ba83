//! `hsi sdf ...`: bake, query and slice signed distance fields.

use anyhow::{Context as _, Result, bail};
use clap::Subcommand;
use hsi_core::glam::Vec3;
use hsi_core::io::{ImportOptions, load_scene};
use hsi_sdf::{BakeConfig, SceneBvh, SdfGrid, SignMode, bake, signed_distance};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum SdfCommand {
    /// Bake a scene's signed distance grid (and semantic labels) into an .sdf file; a path
    /// ending in .json writes PROX's pair of files (`x.json` + `x_sdf.npy`) instead.
    Bake {
        /// Scene (.json, .glb, .gltf, .obj).
        scene: PathBuf,
        /// Nodes per axis.
        #[arg(long, default_value_t = 256)]
        dim: usize,
        /// Margin around the scene's box.
        #[arg(long, default_value_t = 0.2)]
        padding_m: f32,
        /// Inside test: winding (robust on holes) or pseudonormal (closed meshes only).
        #[arg(long, default_value = "winding")]
        sign: String,
        /// Skip the semantic label grid.
        #[arg(long)]
        no_labels: bool,
        #[arg(short, long)]
        output: PathBuf,
        /// Print the timing report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Signed distance and gradient at points from a CSV file (one `x,y,z` per line).
    Query {
        /// An .sdf file (or a PROX .json).
        sdf: PathBuf,
        #[arg(long)]
        points: PathBuf,
        /// Answer exactly from this scene's BVH instead of the grid.
        #[arg(long)]
        exact: Option<PathBuf>,
        /// Inside test for --exact.
        #[arg(long, default_value = "winding")]
        sign: String,
        #[arg(long)]
        json: bool,
    },
    /// A colour-mapped slice of the grid (blue inside, red outside, black zero level) as PNG.
    Slice {
        sdf: PathBuf,
        /// Axis normal to the slice: x, y or z.
        #[arg(long, default_value = "y")]
        axis: String,
        /// Coordinate of the slice along the axis, in metres.
        #[arg(long)]
        at: f32,
        #[arg(short, long)]
        output: PathBuf,
        /// Pixels per metre.
        #[arg(long, default_value_t = 100.0)]
        pixels_per_m: f32,
    },
}

pub fn run(cmd: SdfCommand) -> Result<ExitCode> {
    match cmd {
        SdfCommand::Bake {
            scene,
            dim,
            padding_m,
            sign,
            no_labels,
            output,
            json,
        } => {
            let s = load_scene(&scene, &ImportOptions::default())?;
            let config = BakeConfig {
                dims: [dim; 3],
                padding_m,
                sign: sign.parse()?,
                labels: !no_labels,
                ..Default::default()
            };
            config.validate()?;
            let bar = indicatif::ProgressBar::new(hsi_sdf::bake::STAGES.len() as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.enable_steady_tick(std::time::Duration::from_millis(120));
            let progress = |stage: &str| {
                if stage != hsi_sdf::bake::STAGES[0] {
                    bar.inc(1);
                }
                bar.set_message(stage.to_string());
            };
            let (grid, report) = bake(&s, &config, &progress)
                .with_context(|| format!("baking {}", scene.display()))?;
            bar.inc(1);
            bar.finish_and_clear();
            if output.extension().and_then(|e| e.to_str()) == Some("json") {
                hsi_sdf::io::save_prox(&grid, &output)?;
            } else {
                hsi_sdf::io::save(&grid, &output)?;
            }
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            }
            eprintln!(
                "wrote {}: {}^3 over {} triangles in {:.2} s (bvh {:.2}, band {:.2}, sign {:.2}, propagate {:.2}, labels {:.2}); grid {:.1} MB, bvh {:.1} MB",
                output.display(),
                dim,
                report.triangles,
                report.total_s,
                report.bvh_s,
                report.band_s,
                report.sign_s,
                report.propagate_s,
                report.labels_s,
                report.grid_bytes as f64 / 1e6,
                report.bvh_bytes as f64 / 1e6
            );
            Ok(ExitCode::SUCCESS)
        }
        SdfCommand::Query {
            sdf,
            points,
            exact,
            sign,
            json,
        } => {
            let pts = read_points(&points)?;
            let mut answer = QueryAnswer {
                distance: Vec::with_capacity(pts.len()),
                gradient: Vec::with_capacity(pts.len()),
            };
            if let Some(scene) = exact {
                let s = load_scene(&scene, &ImportOptions::default())?;
                let bvh = SceneBvh::build(&s).with_context(|| scene.display().to_string())?;
                let mode: SignMode = sign.parse()?;
                for &p in &pts {
                    let (d, c) = signed_distance(&bvh, p, mode);
                    // The exact field's gradient: unit direction from the surface point.
                    let g = (p - c.point).normalize_or_zero() * d.signum();
                    answer.distance.push(d);
                    answer.gradient.push(g.to_array());
                }
            } else {
                let grid = load_grid(&sdf)?;
                for &p in &pts {
                    let (d, g) = grid.distance_and_gradient(p);
                    answer.distance.push(d);
                    answer.gradient.push(g.to_array());
                }
            }
            if json {
                println!("{}", serde_json::to_string(&answer)?);
            } else {
                for (p, (d, g)) in pts.iter().zip(answer.distance.iter().zip(&answer.gradient)) {
                    println!(
                        "{:.4},{:.4},{:.4} -> {d:.6} (gradient {:.4},{:.4},{:.4})",
                        p.x, p.y, p.z, g[0], g[1], g[2]
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        SdfCommand::Slice {
            sdf,
            axis,
            at,
            output,
            pixels_per_m,
        } => {
            let grid = load_grid(&sdf)?;
            let png = slice_png(&grid, &axis, at, pixels_per_m)?;
            hsi_core::io::write_atomic(&output, &png)?;
            eprintln!("wrote {}", output.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

#[derive(Debug, Serialize)]
struct QueryAnswer {
    distance: Vec<f32>,
    gradient: Vec<[f32; 3]>,
}

fn load_grid(path: &Path) -> Result<SdfGrid> {
    Ok(
        if path.extension().and_then(|e| e.to_str()) == Some("json") {
            hsi_sdf::io::load_prox(path)?
        } else {
            hsi_sdf::io::load(path)?
        },
    )
}

fn read_points(path: &Path) -> Result<Vec<Vec3>> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v: Vec<f32> = line
            .split(',')
            .map(|s| s.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|e| anyhow::anyhow!("{}: line {}: {e}", path.display(), n + 1))?;
        if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
            bail!(
                "{}: line {}: expected three finite numbers `x,y,z`",
                path.display(),
                n + 1
            );
        }
        out.push(Vec3::new(v[0], v[1], v[2]));
    }
    if out.is_empty() {
        bail!("{}: no points", path.display());
    }
    Ok(out)
}

fn slice_png(grid: &SdfGrid, axis: &str, at: f32, ppm: f32) -> Result<Vec<u8>> {
    let (a, u, v) = match axis {
        "x" => (0, 2, 1),
        "y" => (1, 0, 2),
        "z" => (2, 0, 1),
        _ => bail!("--axis must be x, y or z, not `{axis}`"),
    };
    let (min, max) = (grid.min(), grid.max());
    if !(min[a]..=max[a]).contains(&at) {
        bail!(
            "--at {at} lies outside the grid ({} .. {} along {axis})",
            min[a],
            max[a]
        );
    }
    if !(ppm.is_finite() && (1.0..=2000.0).contains(&ppm)) {
        bail!("--pixels-per-m must be between 1 and 2000");
    }
    let w = (((max[u] - min[u]) * ppm).ceil() as u32).max(1);
    let h = (((max[v] - min[v]) * ppm).ceil() as u32).max(1);
    if u64::from(w) * u64::from(h) > 64_000_000 {
        bail!("slice would be {w}x{h} pixels; lower --pixels-per-m");
    }
    let scale = grid
        .distances()
        .iter()
        .fold(0.0f32, |m, d| m.max(d.abs()))
        .max(1e-6)
        * 0.5;
    let mut img = image::RgbImage::new(w, h);
    let zero_band = 1.0 / ppm;
    for y in 0..h {
        for x in 0..w {
            let mut p = Vec3::ZERO;
            p[a] = at;
            p[u] = min[u] + (x as f32 + 0.5) / ppm;
            p[v] = max[v] - (y as f32 + 0.5) / ppm;
            let d = grid.distance(p);
            let t = (d.abs() / scale).min(1.0);
            // Stripes every 10 cm, blue inside, red outside, black near zero.
            let stripe = if (d.abs() * 10.0).fract() < 0.08 {
                0.75
            } else {
                1.0
            };
            let c = if d.abs() < zero_band {
                [0.0, 0.0, 0.0]
            } else if d < 0.0 {
                [
                    0.2 * (1.0 - t),
                    0.35 + 0.3 * (1.0 - t),
                    0.55 + 0.45 * (1.0 - t),
                ]
            } else {
                [0.95, 0.85 - 0.6 * t, 0.75 - 0.6 * t]
            };
            img.put_pixel(x, y, image::Rgb(c.map(|c| (c * stripe * 255.0) as u8)));
        }
    }
    let mut out = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)?;
    Ok(out)
}
