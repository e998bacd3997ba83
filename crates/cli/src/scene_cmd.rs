//! `hsi scene ...`: generate, inspect, export, check and draw scenes.

use anyhow::{Context as _, Result, bail};
use clap::{Args, Subcommand};
use hsi_core::checks::{AgentSpec, CheckReport, check_scene};
use hsi_core::io::{self, ImportOptions};
use hsi_core::procedural::{RoomKind, default_living_room, generate_room};
use hsi_core::{Anchor, Scene};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// Generate a seeded furnished room and write it as a scene file (.json) or .glb.
    Gen {
        /// Room kind: living, bedroom, office, cluttered, or `default` for the shipped room.
        #[arg(long, default_value = "living")]
        kind: String,
        /// Seed; the same seed gives the same room, bit for bit.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output path (.json scene description or .glb).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Export any scene to binary glTF (.glb) with object names and categories in extras.
    Export {
        /// Input scene (.json, .glb, .gltf, .obj).
        scene: PathBuf,
        /// Output .glb path.
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        import: ImportArgs,
    },
    /// Print objects with categories, triangle counts, bounds and anchors.
    Info {
        /// Scene (.json, .glb, .gltf, .obj); the default living room when omitted.
        scene: Option<PathBuf>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        import: ImportArgs,
    },
    /// Check scenes for overlapping pieces, pieces off the floor, anchors without support
    /// and anchors a 0.3 m agent cannot reach. Exits non-zero when a problem is found.
    Check {
        /// Scene to check; omit it and pass --generate to check generated rooms.
        scene: Option<PathBuf>,
        /// Generate and check this many rooms (seeds seed..seed+N per kind).
        #[arg(long)]
        generate: Option<u64>,
        /// Room kind for --generate: living, bedroom, office, cluttered or all.
        #[arg(long, default_value = "all")]
        kind: String,
        /// First seed for --generate.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Print a JSON report.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        import: ImportArgs,
    },
    /// Draw a picture of a scene (categories coloured; sit anchors red with a facing tick,
    /// lie anchors red pelvis to blue head, boxes yellow) to a PNG, without a GPU.
    Plan {
        /// Scene; the default living room when omitted.
        scene: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        /// Pixels per metre.
        #[arg(long, default_value_t = 80.0)]
        pixels_per_m: f32,
        /// `top` looks straight down; `iso` looks at 45 degrees with walls cut away.
        #[arg(long, value_enum, default_value = "top")]
        view: crate::plan::View,
        /// Draw this navmesh (from `hsi navmesh bake`) over the scene.
        #[arg(long)]
        navmesh: Option<PathBuf>,
        /// With --navmesh: also draw the path between two points, `x,y,z:x,y,z` (repeatable).
        #[arg(long, allow_hyphen_values = true)]
        path: Vec<String>,
        #[command(flatten)]
        import: ImportArgs,
    },
}

/// How to read imported meshes.
#[derive(Debug, Args, Clone, Copy)]
pub struct ImportArgs {
    /// Multiply file units by this to get metres (0.01 for centimetre OBJs).
    #[arg(long)]
    unit_scale: Option<f32>,
    /// The file is Z up.
    #[arg(long)]
    z_up: bool,
    /// Ignore a `<name>.hsi.json` sidecar next to the file.
    #[arg(long)]
    no_sidecar: bool,
}

impl ImportArgs {
    pub fn options(&self) -> ImportOptions {
        ImportOptions {
            unit_scale: self.unit_scale,
            z_up: self.z_up.then_some(true),
            ignore_sidecar: self.no_sidecar,
        }
    }
}

pub fn run(cmd: SceneCommand) -> Result<ExitCode> {
    match cmd {
        SceneCommand::Gen { kind, seed, output } => {
            let scene = if kind == "default" {
                default_living_room()?
            } else {
                generate_room(kind.parse()?, seed)?
            };
            save(&scene, &output)?;
            eprintln!(
                "wrote {} ({} objects, {} triangles)",
                output.display(),
                scene.objects().len(),
                scene.triangle_count()
            );
            Ok(ExitCode::SUCCESS)
        }
        SceneCommand::Export {
            scene,
            output,
            import,
        } => {
            let s = load(Some(&scene), &import)?;
            if output.extension().and_then(|e| e.to_str()) != Some("glb") {
                bail!(
                    "{}: export writes binary glTF; use a .glb path",
                    output.display()
                );
            }
            io::export_glb(&s, &output)?;
            eprintln!("wrote {} ({} objects)", output.display(), s.objects().len());
            Ok(ExitCode::SUCCESS)
        }
        SceneCommand::Info {
            scene,
            json,
            import,
        } => {
            let s = load(scene.as_deref(), &import)?;
            let info = SceneInfo::of(&s);
            if json {
                println!("{}", serde_json::to_string_pretty(&info)?);
            } else {
                print_info(&s.name, &info);
            }
            Ok(ExitCode::SUCCESS)
        }
        SceneCommand::Check {
            scene,
            generate,
            kind,
            seed,
            json,
            import,
        } => check(scene, generate, &kind, seed, json, &import),
        SceneCommand::Plan {
            scene,
            output,
            pixels_per_m,
            view,
            navmesh,
            path,
            import,
        } => {
            let s = load(scene.as_deref(), &import)?;
            if !(pixels_per_m.is_finite() && (1.0..=1000.0).contains(&pixels_per_m)) {
                bail!("--pixels-per-m must be between 1 and 1000");
            }
            let mut overlay = crate::plan::Overlay::default();
            if let Some(nav) = navmesh {
                let mesh = hsi_navmesh::NavMesh::load(&nav)?;
                for p in 0..mesh.poly_count() {
                    let id = hsi_navmesh::PolyId(p as u32);
                    overlay.polygons.push(
                        mesh.poly_indices(id)
                            .iter()
                            .map(|&i| mesh.vertices()[i as usize])
                            .collect(),
                    );
                }
                let mut query = hsi_navmesh::NavQuery::new();
                for spec in &path {
                    let (a, b) = spec
                        .split_once(':')
                        .with_context(|| format!("--path `{spec}` is not `x,y,z:x,y,z`"))?;
                    let (a, b) = (
                        crate::navmesh_cmd::parse_point(a)?,
                        crate::navmesh_cmd::parse_point(b)?,
                    );
                    let mut p = hsi_navmesh::Path::default();
                    query
                        .find_path(&mesh, a, b, &mut p)
                        .with_context(|| format!("path {spec}"))?;
                    overlay.paths.push(p.waypoints.clone());
                }
            } else if !path.is_empty() {
                bail!("--path needs --navmesh");
            }
            let png = crate::plan::draw(&s, pixels_per_m, view, &overlay)?;
            io::write_atomic(&output, &png)?;
            eprintln!("wrote {}", output.display());
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn load(path: Option<&Path>, import: &ImportArgs) -> Result<Scene> {
    match path {
        None => Ok(default_living_room()?),
        Some(p) => Ok(io::load_scene(p, &import.options())?),
    }
}

fn save(scene: &Scene, output: &Path) -> Result<()> {
    match output.extension().and_then(|e| e.to_str()) {
        Some("json") => io::save_scene_json(scene, output)?,
        Some("glb") => io::export_glb(scene, output)?,
        _ => bail!("{}: output must end in .json or .glb", output.display()),
    }
    Ok(())
}

/// The JSON shape of `hsi scene info --json`.
#[derive(Debug, Serialize)]
pub struct SceneInfo {
    pub name: String,
    pub objects: Vec<ObjectInfo>,
    pub triangles: usize,
    pub aabb_min: [f32; 3],
    pub aabb_max: [f32; 3],
}

#[derive(Debug, Serialize)]
pub struct ObjectInfo {
    pub name: String,
    pub category: String,
    pub category_id: u8,
    pub instance_id: u32,
    pub triangles: usize,
    pub aabb_min: [f32; 3],
    pub aabb_max: [f32; 3],
    /// World-frame anchors.
    pub anchors: Vec<Anchor>,
}

impl SceneInfo {
    fn of(scene: &Scene) -> SceneInfo {
        let b = scene.world_aabb();
        SceneInfo {
            name: scene.name.clone(),
            objects: scene
                .objects()
                .iter()
                .map(|o| {
                    let b = o.world_aabb();
                    ObjectInfo {
                        name: o.name.clone(),
                        category: o.category.name().to_string(),
                        category_id: o.category.id(),
                        instance_id: o.id.0,
                        triangles: o.mesh.triangle_count(),
                        aabb_min: b.min.to_array(),
                        aabb_max: b.max.to_array(),
                        anchors: o.world_anchors(),
                    }
                })
                .collect(),
            triangles: scene.triangle_count(),
            aabb_min: b.min.to_array(),
            aabb_max: b.max.to_array(),
        }
    }
}

fn print_info(name: &str, info: &SceneInfo) {
    println!(
        "scene `{name}`: {} objects, {} triangles",
        info.objects.len(),
        info.triangles
    );
    println!(
        "{:<24} {:<18} {:>9}  {:<26} anchors",
        "object", "category", "triangles", "size (m)"
    );
    for o in &info.objects {
        let size: Vec<String> = (0..3)
            .map(|i| format!("{:.2}", o.aabb_max[i] - o.aabb_min[i]))
            .collect();
        let anchors: Vec<String> = o
            .anchors
            .iter()
            .map(|a| match a {
                Anchor::Sit { pelvis, .. } => format!("sit@{:.2}m", pelvis.y),
                Anchor::Lie { pelvis, .. } => format!("lie@{:.2}m", pelvis.y),
                Anchor::Grab { size_m, .. } => {
                    format!(
                        "grab {:.0}x{:.0}x{:.0}cm",
                        size_m.x * 100.0,
                        size_m.y * 100.0,
                        size_m.z * 100.0
                    )
                }
            })
            .collect();
        println!(
            "{:<24} {:<18} {:>9}  {:<26} {}",
            o.name,
            o.category,
            o.triangles,
            size.join(" x "),
            anchors.join(", ")
        );
    }
}

/// Report of `hsi scene check`.
#[derive(Debug, Serialize)]
struct CheckSummary {
    scenes: usize,
    pieces: usize,
    anchors: usize,
    sit_anchors: usize,
    max_sit_height_above_support_m: f32,
    problems: usize,
    failures: Vec<Failure>,
}

#[derive(Debug, Serialize)]
struct Failure {
    scene: String,
    report: CheckReport,
}

fn check(
    scene: Option<PathBuf>,
    generate: Option<u64>,
    kind: &str,
    seed: u64,
    json: bool,
    import: &ImportArgs,
) -> Result<ExitCode> {
    let agent = AgentSpec::default();
    let mut summary = CheckSummary {
        scenes: 0,
        pieces: 0,
        anchors: 0,
        sit_anchors: 0,
        max_sit_height_above_support_m: 0.0,
        problems: 0,
        failures: Vec::new(),
    };
    let mut add = |name: String, report: CheckReport| {
        summary.scenes += 1;
        summary.pieces += report.pieces;
        summary.anchors += report.anchors;
        summary.sit_anchors += report.sit_anchors;
        summary.max_sit_height_above_support_m = summary
            .max_sit_height_above_support_m
            .max(report.max_sit_height_above_support_m);
        summary.problems += report.problems.len();
        if !report.problems.is_empty() {
            summary.failures.push(Failure {
                scene: name,
                report,
            });
        }
    };
    match (scene, generate) {
        (Some(_), Some(_)) => bail!("pass either a scene or --generate, not both"),
        (None, None) => {
            let s = default_living_room()?;
            add(s.name.clone(), check_scene(&s, &agent));
        }
        (Some(path), None) => {
            let s = load(Some(&path), import)?;
            add(path.display().to_string(), check_scene(&s, &agent));
        }
        (None, Some(n)) => {
            let kinds: Vec<RoomKind> = if kind == "all" {
                RoomKind::ALL.to_vec()
            } else {
                vec![kind.parse()?]
            };
            let total = n as usize;
            for i in 0..n {
                let k = kinds[(i as usize) % kinds.len()];
                let s = seed.wrapping_add(i);
                let room = generate_room(k, s).with_context(|| format!("{} seed {s}", k.name()))?;
                add(format!("{}:{s}", k.name()), check_scene(&room, &agent));
                if !json && (i + 1) % 100 == 0 {
                    eprintln!("checked {}/{total}", i + 1);
                }
            }
        }
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{} scenes, {} pieces, {} anchors ({} sit; highest sit anchor {:.4} m above its support): {} problems",
            summary.scenes,
            summary.pieces,
            summary.anchors,
            summary.sit_anchors,
            summary.max_sit_height_above_support_m,
            summary.problems
        );
        for f in &summary.failures {
            for p in &f.report.problems {
                println!("  {}: {}", f.scene, serde_json::to_string(p)?);
            }
        }
    }
    Ok(if summary.problems == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
