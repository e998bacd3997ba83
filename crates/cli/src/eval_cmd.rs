//! `hsi eval samp`: the SAMP controller's closed-loop evaluation (success, time, goal
//! errors, penetration, skating, diversity) on rooms it never saw, with a picture of the
//! root trajectories.

use crate::plan::{self, Overlay, View};
use anyhow::{Context, Result, bail};
use clap::{Subcommand, ValueEnum};
use hsi_core::Scene;
use hsi_core::body::{BodyModel, BodyShape};
use hsi_core::glam::Vec3;
use hsi_motionnet::controller::{ControllerConfig, SampController};
use hsi_motionnet::dataset::rooms::FurniturePool;
use hsi_motionnet::eval::{EvalConfig, EvalReport, Task, eval_room, evaluate};
use hsi_motionnet::runtime::SampModels;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TaskArg {
    Sit,
    Lie,
    Locomotion,
}

/// The arguments of `hsi eval samp`.
#[derive(Debug, clap::Args)]
pub struct SampArgs {
    /// What each trial asks: sit on a seat, lie on a bed or sofa, or walk to a point.
    #[arg(long, value_enum, default_value_t = TaskArg::Sit)]
    pub task: TaskArg,
    /// Trials (4 per generated room).
    #[arg(long, default_value_t = 100)]
    pub trials: usize,
    /// Seeds the rooms, starts, goals and latent samples; same seed, same report.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// `heldout` (procedural furniture in rooms of evaluation seeds) or a folder of
    /// OBJ/glTF furniture swapped into those rooms (anchors estimated when missing).
    #[arg(long, default_value = "heldout")]
    pub objects: String,
    /// The furniture folder's files are in centimetres.
    #[arg(long)]
    pub scale_cm: bool,
    /// Model folder (SAMP layout); default: the shipped models.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Time limit per trial, seconds.
    #[arg(long, default_value_t = 30.0)]
    pub max_seconds: f32,
    /// Intra-op threads of ONNX Runtime.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// PNG of the root trajectories in the first rooms.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also write the full report (per trial) here.
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Print the summary as JSON (success_rate, execution_time_s, position_error_cm,
    /// rotation_error_deg, penetration_frames_pct, penetration_mean_cm, foot_skating_cm,
    /// apd, trials, seed, ...).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Subcommand)]
pub enum EvalCommand {
    /// Evaluate the SAMP controller in generated rooms never used for training: goal mode to
    /// a sit or lie target (GoalNet goal, navmesh path) or a walk to a point.
    Samp(SampArgs),
    /// Evaluate an InterPhys policy (physics humanoid) on held-out objects: success rate,
    /// execution time and precision over trials of up to 20 s, optionally perturbed.
    Interphys(crate::eval_interphys::InterphysArgs),
}

/// The objects of every OBJ/glTF file in `dir` that have (or get, by estimation) a seat or
/// bed anchor; the others are reported and skipped.
pub fn furniture_with_anchors(dir: &Path, scale_cm: bool) -> Result<Vec<hsi_core::SceneObject>> {
    let files = crate::dataset_cmd::furniture_files(dir)?;
    let options = hsi_core::io::ImportOptions {
        unit_scale: scale_cm.then_some(0.01),
        ..Default::default()
    };
    let mut objects = Vec::new();
    let mut skipped = Vec::new();
    for f in &files {
        let scene =
            hsi_core::io::load_scene(f, &options).with_context(|| format!("{}", f.display()))?;
        for o in scene.objects() {
            let mut o = o.clone();
            if o.anchors.is_empty() {
                o.anchors = hsi_core::anchor::estimate_anchors(&o.mesh, o.category);
            }
            if o.anchors.is_empty() {
                let file = f.file_name().unwrap_or_default().to_string_lossy();
                skipped.push(format!("{file}: {} ({})", o.name, o.category.name()));
                continue;
            }
            objects.push(o);
        }
    }
    if !skipped.is_empty() {
        // One line, not one per object: a furniture pack holds many non-seat meshes.
        const SHOWN: usize = 5;
        let more = skipped.len().saturating_sub(SHOWN);
        eprintln!(
            "{}: skipped {} objects with no seat or bed surface: {}{}",
            dir.display(),
            skipped.len(),
            skipped[..skipped.len().min(SHOWN)].join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        );
    }
    if objects.is_empty() {
        bail!(
            "{}: no OBJ/glTF furniture with a seat or bed surface",
            dir.display()
        );
    }
    Ok(objects)
}

fn user_pool(dir: &Path, scale_cm: bool) -> Result<FurniturePool> {
    let objects = furniture_with_anchors(dir, scale_cm)?;
    let pool = FurniturePool::new(objects, |_| true);
    if pool.is_empty() {
        bail!(
            "{}: no OBJ/glTF furniture with a seat or bed surface",
            dir.display()
        );
    }
    eprintln!(
        "evaluation furniture: {} models from {}",
        pool.objects.len(),
        dir.display()
    );
    Ok(pool)
}

/// The first rooms side by side (top view) with each trial's root path and goal marker
/// (green: success, red: failure).
fn draw_trajectories(report: &EvalReport, pool: &FurniturePool, path: &Path) -> Result<()> {
    let rooms: Vec<usize> = {
        let mut r: Vec<usize> = report.per_trial.iter().map(|t| t.room).collect();
        r.dedup();
        r.into_iter().take(4).collect()
    };
    let mut scene = Scene::new("trajectories");
    let mut overlay = Overlay::default();
    let mut x_offset = 0.0f32;
    for &index in &rooms {
        let room = eval_room(
            report.seed,
            index,
            pool,
            report.config.swap_probability,
            0.2,
        )?;
        let b = room.scene.world_aabb();
        let shift = Vec3::new(x_offset - b.min.x, 0.0, -b.min.z);
        for o in room.scene.objects() {
            let mut t = o.world_from_object;
            t.translation += shift;
            scene.add(
                o.name.clone(),
                o.category,
                t,
                o.mesh.clone(),
                Vec::new(),
                o.source.clone(),
            );
        }
        for t in report.per_trial.iter().filter(|t| t.room == index) {
            let line: Vec<Vec3> = t
                .trajectory
                .iter()
                .map(|p| Vec3::new(p[0], 2.9, p[1]) + shift)
                .collect();
            if line.len() > 1 {
                overlay.paths.push(line);
            }
            let g = Vec3::from_array(t.goal) + shift;
            let colour = if t.success {
                [0.1, 0.8, 0.2]
            } else {
                [0.9, 0.1, 0.1]
            };
            let s = 0.12;
            let y = 3.0;
            overlay.triangles.push((
                [
                    Vec3::new(g.x - s, y, g.z - s),
                    Vec3::new(g.x + s, y, g.z - s),
                    Vec3::new(g.x, y, g.z + s),
                ],
                colour,
            ));
        }
        x_offset += b.size().x + 1.0;
    }
    let png = plan::draw(&scene, 60.0, View::Top, &overlay)?;
    std::fs::write(path, png).with_context(|| format!("{}", path.display()))?;
    Ok(())
}

pub fn run(cmd: EvalCommand) -> Result<ExitCode> {
    let a = match cmd {
        EvalCommand::Interphys(a) => return crate::eval_interphys::run(a),
        EvalCommand::Samp(a) => a,
    };
    let SampArgs {
        task,
        trials,
        seed,
        objects,
        scale_cm,
        models,
        max_seconds,
        threads,
        plot,
        output,
        json,
    } = a;
    let task = match task {
        TaskArg::Sit => Task::Sit,
        TaskArg::Lie => Task::Lie,
        TaskArg::Locomotion => Task::Locomotion,
    };
    let pool = if objects == "heldout" {
        FurniturePool::default()
    } else {
        user_pool(Path::new(&objects), scale_cm)?
    };
    let dir = models.unwrap_or_else(hsi_motionnet::runtime::models::shipped_dir);
    let models = SampModels::load(&dir, threads)
        .with_context(|| format!("loading models from {}", dir.display()))?;
    let mut ctrl = SampController::new(models, ControllerConfig::default());
    let body = BodyModel::load(&BodyModel::default_path())?;
    let mut shape = BodyShape::default();
    body.shape(&[], &mut shape)?;
    let config = EvalConfig {
        task,
        trials,
        seed,
        max_seconds,
        ..Default::default()
    };
    let bar = indicatif::ProgressBar::new(trials as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{msg:>6} [{bar:30}] {pos}/{len} trials done {elapsed}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message("eval");
    let t0 = std::time::Instant::now();
    let report = evaluate(&mut ctrl, &body, &shape, &pool, &config, &|done, _| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    if let Some(p) = &plot {
        draw_trajectories(&report, &pool, p)?;
    }
    if let Some(p) = &output {
        let tmp = p.with_extension("json.part");
        std::fs::write(&tmp, serde_json::to_vec_pretty(&report)?)
            .with_context(|| format!("{}", tmp.display()))?;
        std::fs::rename(&tmp, p).with_context(|| format!("{}", p.display()))?;
    }
    if json {
        let mut v = serde_json::to_value(&report)?;
        if let Some(o) = v.as_object_mut() {
            o.remove("per_trial");
            o.insert("wall_s".into(), wall_s.into());
            o.insert("models".into(), dir.display().to_string().into());
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let opt = |v: Option<f32>, unit: &str| {
            v.map(|x| format!("{x:.2} {unit}"))
                .unwrap_or_else(|| "n/a".into())
        };
        println!(
            "{:?}: {} trials in {} rooms, seed {}: success {:.1} %, time {}, position error {}, rotation error {}",
            report.task,
            report.trials,
            report.rooms,
            report.seed,
            report.success_rate * 100.0,
            opt(report.execution_time_s, "s"),
            opt(report.position_error_cm, "cm"),
            opt(report.rotation_error_deg, "deg")
        );
        println!(
            "penetration {:.2} % of frames (> {:.0} cm), mean depth {:.2} cm; foot skating {:.2} cm/frame; APD {:.3} m; GoalNet APD {} / {}",
            report.penetration_frames_pct,
            report.config.penetration_threshold_m * 100.0,
            report.penetration_mean_cm,
            report.foot_skating_cm,
            report.apd,
            opt(report.goal_apd_position_cm, "cm"),
            opt(report.goal_apd_rotation_deg, "deg")
        );
        println!(
            "{:.0} s, {:.3} ms per character step",
            wall_s, report.step_ms_per_character
        );
    }
    Ok(ExitCode::SUCCESS)
}
