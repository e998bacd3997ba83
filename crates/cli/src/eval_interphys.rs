//! `hsi eval interphys`: the InterPhys policy's closed-loop evaluation (success rate,
//! execution time, precision; the dissertation's Tables 6.1 and 6.2) on held-out objects,
//! optionally under perturbations.

use anyhow::{Context, Result, bail};
use clap::ValueEnum;
use hsi_physics_policy::eval::{EVAL_EPISODE_S, ObjectSummary, evaluate};
use hsi_physics_policy::objects::{ObjectAsset, ObjectSource};
use hsi_physics_policy::policy::{OnnxPolicy, Policy, ZeroPolicy, shipped_dir};
use hsi_physics_policy::reference::ReferenceMotion;
use hsi_physics_policy::{EnvConfig, TaskKind};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PhysTaskArg {
    Sit,
    Lie,
    Carry,
    CarryWeights,
}

impl PhysTaskArg {
    fn kind(self) -> TaskKind {
        match self {
            PhysTaskArg::Sit => TaskKind::Sit,
            PhysTaskArg::Lie => TaskKind::Lie,
            PhysTaskArg::Carry => TaskKind::Carry,
            PhysTaskArg::CarryWeights => TaskKind::CarryWeights,
        }
    }
}

/// The arguments of `hsi eval interphys`.
#[derive(Debug, clap::Args)]
pub struct InterphysArgs {
    /// Sit on a seat, lie on a bed, carry a box to a target (with weights: the mass observed).
    #[arg(long, value_enum, default_value_t = PhysTaskArg::Sit)]
    pub task: PhysTaskArg,
    /// Trials, one episode of up to 20 s each.
    #[arg(long, default_value_t = 4096)]
    pub trials: usize,
    /// Seeds objects, starts and perturbations; same seed, same report.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// 20 projectiles of 1.2 kg per trial and the object moved once mid-task.
    #[arg(long)]
    pub perturb: bool,
    /// `heldout` (procedural furniture from the evaluation stream, never trained on) or a
    /// folder of OBJ/glTF furniture (sit and lie; anchors estimated when missing).
    #[arg(long, default_value = "heldout")]
    pub objects: String,
    /// Range of the object's distance from the character's start, metres, as `LO,HI` (the
    /// dissertation's 1-10 m by default; a nearer range is a diagnostic, not Table 6.1).
    #[arg(long, default_value = "1,10", value_parser = parse_range)]
    pub distance: (f32, f32),
    /// Sit: move targets deeper than this behind their seat's front edge (metres) forward to
    /// it. Off by default (the benchmark: targets where the furniture's anchors put them, up
    /// to 0.6 m deep on sofas); `0.35` is where the shipped seated clip's legs fit
    /// (`SEATED_CLIP_DEPTH_M`), a second benchmark for deep seats.
    #[arg(long)]
    pub sit_depth_max: Option<f32>,
    /// The furniture folder's files are in centimetres.
    #[arg(long)]
    pub scale_cm: bool,
    /// Policy folder (`policy.onnx` + `model_card.json`); default: the shipped policy of the
    /// task. `zero` runs the zero action (a baseline).
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// Objects farther than this from the pelvis (metres) are observed at this distance in
    /// their true direction, so a policy trained on near objects walks on towards far ones;
    /// default: the policy card's `observe_within_m` (none: objects as they are; `inf` turns it
    /// off).
    #[arg(long)]
    pub observe_within: Option<f32>,
    /// Stepping threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Also write every trial's outcome here (JSON).
    #[arg(long)]
    pub output: Option<PathBuf>,
    /// Print the report as JSON (success_rate, execution_time_s, precision_cm, trials, seed, ...).
    #[arg(long)]
    pub json: bool,
}

fn parse_range(s: &str) -> std::result::Result<(f32, f32), String> {
    let bad = || format!("`{s}`: expected LO,HI in metres, e.g. 1,10");
    let (lo, hi) = s.split_once(',').ok_or_else(bad)?;
    let lo: f32 = lo.trim().parse().map_err(|_| bad())?;
    let hi: f32 = hi.trim().parse().map_err(|_| bad())?;
    Ok((lo, hi))
}

fn user_objects(dir: &Path, scale_cm: bool) -> Result<Vec<ObjectAsset>> {
    let objects = crate::eval_cmd::furniture_with_anchors(dir, scale_cm)?;
    Ok(objects.iter().map(ObjectAsset::from_scene_object).collect())
}

pub fn run(a: InterphysArgs) -> Result<ExitCode> {
    let task = a.task.kind();
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let mut config = EnvConfig::new(task, a.seed);
    config.perturb = a.perturb;
    config.distance_m = a.distance;
    if let Some(d) = a.sit_depth_max {
        if task != TaskKind::Sit {
            bail!("--sit-depth-max applies to the sit task only");
        }
        config.sit_depth_max_m = d;
    }
    config.objects = if a.objects == "heldout" {
        ObjectSource::Procedural { held_out: true }
    } else {
        if task.is_carry() {
            bail!("--objects DIR applies to sit and lie; carry uses generated boxes");
        }
        ObjectSource::Assets(user_objects(Path::new(&a.objects), a.scale_cm)?)
    };
    let (mut policy, policy_name): (Box<dyn Policy>, String) = match a.policy.as_deref() {
        Some(p) if p == Path::new("zero") => {
            (Box::new(ZeroPolicy(task.obs_dim())), "zero action".into())
        }
        other => {
            let dir = other
                .map(Path::to_path_buf)
                .unwrap_or_else(|| shipped_dir(task));
            if other.is_none() && !dir.exists() {
                bail!(
                    "no {} policy is shipped ({} does not exist): pass --policy DIR (a trained \
                     policy.onnx + model_card.json) or --policy zero",
                    task.name(),
                    dir.display()
                );
            }
            let p = OnnxPolicy::load(&dir, 1).map_err(|e| anyhow::anyhow!("{e}"))?;
            if p.task != task {
                bail!(
                    "{}: the policy is for task {}, not {}",
                    dir.display(),
                    p.task.name(),
                    task.name()
                );
            }
            (Box::new(p), dir.display().to_string())
        }
    };
    config.observe_within_m = a.observe_within.unwrap_or(policy.observe_within_m());
    config.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
    let reference = Arc::new(ReferenceMotion::shipped().map_err(|e| anyhow::anyhow!("{e}"))?);
    let bar = indicatif::ProgressBar::new(a.trials as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} trials ({eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_message(format!("interphys {}", task.name()));
    let (report, trials) = evaluate(
        &config,
        policy.as_mut(),
        a.trials,
        a.threads,
        reference,
        &mut |done, _| bar.set_position(done as u64),
    )
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    bar.finish_and_clear();
    if let Some(p) = &a.output {
        let body = serde_json::json!({ "report": &report, "trials": trials });
        hsi_core::io::write_atomic(p, &serde_json::to_vec_pretty(&body)?)
            .with_context(|| format!("{}", p.display()))?;
    }
    if a.json {
        let mut v = serde_json::to_value(&report)?;
        if let Some(o) = v.as_object_mut() {
            o.insert("policy".into(), policy_name.into());
            o.insert("time_limit_s".into(), EVAL_EPISODE_S.into());
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let opt = |v: Option<f64>, unit: &str| {
            v.map(|x| format!("{x:.2} {unit}"))
                .unwrap_or_else(|| "n/a".into())
        };
        println!(
            "interphys {}{}{}: {} trials, seed {}, objects {} at {}-{} m, policy {policy_name}",
            report.task,
            if report.perturb { " (perturbed)" } else { "" },
            report
                .sit_depth_max_m
                .map(|d| format!(" (targets at most {d} m deep)"))
                .unwrap_or_default(),
            report.trials,
            report.seed,
            report.objects,
            report.distance_m.0,
            report.distance_m.1
        );
        println!(
            "success {:.1} %, execution time {}, precision {}, falls {:.1} % (up {:.2} s on average), mean final distance {:.1} cm ({:.0} s)",
            100.0 * report.success_rate,
            opt(report.execution_time_s, "s"),
            opt(report.precision_cm, "cm"),
            100.0 * report.fall_rate,
            report.mean_episode_s,
            report.final_distance_cm,
            report.wall_s
        );
        let parts: Vec<String> = report
            .by_start
            .iter()
            .map(|b| rates_text(b.start.name(), b.trials, b.success_rate, b.fall_rate))
            .collect();
        println!("by start: {}", parts.join("; "));
        println!("by object: {}", by_object_line(&report.by_object));
    }
    Ok(ExitCode::SUCCESS)
}

/// The per-object rates on one line: the first [`OBJECTS_SHOWN`] names, then how many more
/// (a folder of meshes can hold dozens; `--json` lists them all).
fn by_object_line(by: &[ObjectSummary]) -> String {
    let mut parts: Vec<String> = by
        .iter()
        .take(OBJECTS_SHOWN)
        .map(|b| {
            let depth = b.seat_depth_m.map_or(String::new(), |d| {
                format!(", target {d:.2} m behind the seat's edge")
            });
            format!(
                "{}, final distance {:.0} cm{depth}",
                rates_text(&b.object, b.trials, b.success_rate, b.fall_rate),
                b.final_distance_cm
            )
        })
        .collect();
    if by.len() > OBJECTS_SHOWN {
        parts.push(format!(
            "and {} more (see --json)",
            by.len() - OBJECTS_SHOWN
        ));
    }
    parts.join("; ")
}

/// `NAME N trials: success S %, falls F %`, one group of the "by" lines.
fn rates_text(name: &str, trials: usize, success_rate: f64, fall_rate: f64) -> String {
    format!(
        "{name} {trials} trials: success {:.1} %, falls {:.1} %",
        100.0 * success_rate,
        100.0 * fall_rate
    )
}

/// Objects named on the text output's "by object" line.
const OBJECTS_SHOWN: usize = 8;
