//! `hsi navmesh ...`: bake, export and query navigation meshes.

use anyhow::{Context as _, Result, bail};
use clap::Subcommand;
use hsi_core::glam::Vec3;
use hsi_core::io::load_scene;
use hsi_navmesh::{NavConfig, NavMesh, NavQuery, Path, PathMode, build_navmesh, scene_triangles};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum NavmeshCommand {
    /// Bake a scene's walkable navigation mesh for a cylinder agent; prints per-stage timings.
    Bake {
        /// Scene (.json, .glb, .gltf, .obj).
        scene: PathBuf,
        /// Agent radius: walkable area keeps this far from walls.
        #[arg(long, default_value_t = 0.3)]
        radius_m: f32,
        /// Agent height: less headroom than this is not walkable.
        #[arg(long, default_value_t = 1.8)]
        height_m: f32,
        /// Highest step the agent climbs.
        #[arg(long, default_value_t = 0.3)]
        climb_m: f32,
        /// Steepest walkable slope.
        #[arg(long, default_value_t = 45.0)]
        slope_deg: f32,
        /// Horizontal voxel size.
        #[arg(long, default_value_t = 0.05)]
        cell_m: f32,
        /// Vertical voxel size (defaults to --cell-m).
        #[arg(long)]
        cell_height_m: Option<f32>,
        #[arg(short, long)]
        output: PathBuf,
        /// Print the build report as JSON on stdout.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        import: crate::scene_cmd::ImportArgs,
    },
    /// Write a navmesh as OBJ (one face per polygon) or, for a .glb path, glTF binary.
    Export {
        navmesh: PathBuf,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Shortest path between two points.
    Path {
        navmesh: PathBuf,
        /// Start `x,y,z` (metres, Y up).
        #[arg(long, allow_hyphen_values = true)]
        from: String,
        /// Goal `x,y,z`.
        #[arg(long, allow_hyphen_values = true)]
        to: String,
        /// `shortest` (any-angle, exact on the mesh) or `corridor` (Detour-style A* + funnel).
        #[arg(long, default_value = "shortest")]
        mode: String,
        /// Print `{"found":...}` JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Parses `x,y,z`.
pub fn parse_point(s: &str) -> Result<Vec3> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("`{s}` is not `x,y,z`"))?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        bail!("`{s}` is not three finite numbers `x,y,z`");
    }
    Ok(Vec3::new(v[0], v[1], v[2]))
}

#[derive(Serialize)]
#[serde(untagged)]
enum PathAnswer {
    Found {
        found: bool,
        waypoints: Vec<[f32; 3]>,
        length_m: f32,
    },
    NotFound {
        found: bool,
        reason: &'static str,
        message: String,
    },
}

pub fn run(cmd: NavmeshCommand) -> Result<ExitCode> {
    match cmd {
        NavmeshCommand::Bake {
            scene,
            radius_m,
            height_m,
            climb_m,
            slope_deg,
            cell_m,
            cell_height_m,
            output,
            json,
            import,
        } => {
            let s = load_scene(&scene, &import.options())?;
            let config = NavConfig {
                agent_radius_m: radius_m,
                agent_height_m: height_m,
                max_climb_m: climb_m,
                max_slope_deg: slope_deg,
                cell_size_m: cell_m,
                cell_height_m: cell_height_m.unwrap_or(cell_m),
                ..NavConfig::default()
            };
            let (mesh, report) = build_navmesh(&scene_triangles(&s), &config)
                .with_context(|| format!("baking {}", scene.display()))?;
            mesh.save(&output)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            }
            let stages: Vec<String> = report
                .stages
                .iter()
                .map(|t| format!("{} {:.1}", t.stage, t.ms))
                .collect();
            eprintln!(
                "wrote {}: {} polygons, {} islands, {:.1} m2 walkable, grid {}x{}, {:.1} ms ({})",
                output.display(),
                report.polygons,
                mesh.island_count(),
                mesh.area_m2(),
                report.grid_width,
                report.grid_depth,
                report.total_ms,
                stages.join(", ")
            );
            Ok(ExitCode::SUCCESS)
        }
        NavmeshCommand::Export { navmesh, output } => {
            let mesh = NavMesh::load(&navmesh)?;
            mesh.export(&output)?;
            eprintln!(
                "wrote {} ({} polygons)",
                output.display(),
                mesh.poly_count()
            );
            Ok(ExitCode::SUCCESS)
        }
        NavmeshCommand::Path {
            navmesh,
            from,
            to,
            mode,
            json,
        } => {
            let mesh = NavMesh::load(&navmesh)?;
            let (a, b) = (parse_point(&from)?, parse_point(&to)?);
            let mut query = NavQuery::new();
            query.mode = match mode.as_str() {
                "shortest" => PathMode::Shortest,
                "corridor" => PathMode::Corridor,
                other => bail!("--mode must be shortest or corridor, not `{other}`"),
            };
            let mut path = Path::default();
            let answer = match query.find_path(&mesh, a, b, &mut path) {
                Ok(len) => PathAnswer::Found {
                    found: true,
                    waypoints: path.waypoints.iter().map(|p| p.to_array()).collect(),
                    length_m: len,
                },
                Err(e) => PathAnswer::NotFound {
                    found: false,
                    reason: e.reason(),
                    message: e.to_string(),
                },
            };
            if json {
                println!("{}", serde_json::to_string(&answer)?);
            } else {
                match &answer {
                    PathAnswer::Found {
                        waypoints,
                        length_m,
                        ..
                    } => {
                        println!("{length_m:.3} m through {} waypoints", waypoints.len());
                        for w in waypoints {
                            println!("{:.3},{:.3},{:.3}", w[0], w[1], w[2]);
                        }
                    }
                    PathAnswer::NotFound { message, .. } => println!("no path: {message}"),
                }
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
