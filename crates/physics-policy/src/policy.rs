//! Policies: anything that maps a batch of observations to actions. [`OnnxPolicy`] runs an
//! exported InterPhys policy (`obs [n, obs_dim] -> action [n, 28]`, the observation
//! normaliser inside the graph) through ONNX Runtime.

use crate::error::{PolicyError, Result};
use crate::humanoid::DOF_COUNT;
use crate::task::TaskKind;
use hsi_onnx::ort::session::Session;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A batched policy.
pub trait Policy {
    /// Observation width it expects.
    fn obs_dim(&self) -> usize;
    /// Writes `batch x 28` actions for `batch x obs_dim` observations.
    fn act(&mut self, obs: &[f32], batch: usize, actions: &mut [f32]) -> Result<()>;
    /// The range its objects are observed within ([`crate::EnvConfig::observe_within_m`]);
    /// infinite unless its card says otherwise.
    fn observe_within_m(&self) -> f32 {
        f32::INFINITY
    }
}

/// The zero action (AMP's mid-range PD targets): a baseline and a test double.
pub struct ZeroPolicy(pub usize);

impl Policy for ZeroPolicy {
    fn obs_dim(&self) -> usize {
        self.0
    }
    fn act(&mut self, _obs: &[f32], batch: usize, actions: &mut [f32]) -> Result<()> {
        actions[..batch * DOF_COUNT].fill(0.0);
        Ok(())
    }
}

/// What the exporter writes next to `policy.onnx`.
#[derive(Debug, Clone, Deserialize)]
pub struct PolicyCard {
    pub task: String,
    pub obs_dim: usize,
    #[serde(default)]
    pub action_dim: Option<usize>,
    /// Objects farther than this (metres) are observed at this distance
    /// ([`crate::state::shift_within`]); absent: observed as they are.
    #[serde(default)]
    pub observe_within_m: Option<f32>,
}

/// An exported policy.
pub struct OnnxPolicy {
    session: Session,
    path: PathBuf,
    obs_dim: usize,
    observe_within_m: f32,
    pub task: TaskKind,
}

fn model_err(path: &Path, reason: impl Into<String>) -> PolicyError {
    PolicyError::Model {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

impl OnnxPolicy {
    /// Loads `dir/policy.onnx` with `dir/model_card.json` (its task), checking the interface.
    pub fn load(dir: &Path, threads: usize) -> Result<OnnxPolicy> {
        let card_path = dir.join("model_card.json");
        let text = std::fs::read_to_string(&card_path)
            .map_err(|e| model_err(&card_path, e.to_string()))?;
        let card: PolicyCard =
            serde_json::from_str(&text).map_err(|e| model_err(&card_path, e.to_string()))?;
        let task = TaskKind::parse(&card.task)
            .ok_or_else(|| model_err(&card_path, format!("unknown task `{}`", card.task)))?;
        if card.obs_dim != task.obs_dim() {
            return Err(model_err(
                &card_path,
                format!(
                    "obs_dim {} does not match task {} ({})",
                    card.obs_dim,
                    task.name(),
                    task.obs_dim()
                ),
            ));
        }
        let observe_within_m = card.observe_within_m.unwrap_or(f32::INFINITY);
        if observe_within_m.is_nan() || observe_within_m <= 0.0 {
            return Err(model_err(
                &card_path,
                format!("observe_within_m {observe_within_m} must be positive"),
            ));
        }
        let path = dir.join("policy.onnx");
        if !path.is_file() {
            return Err(model_err(&path, "no such file"));
        }
        let lib = hsi_onnx::OrtLibrary::load().map_err(|e| model_err(&path, e.0))?;
        let session =
            hsi_onnx::open_session(&lib, &path, threads).map_err(|e| model_err(&path, e))?;
        let obs_dim = hsi_onnx::input_width(&session, 0, "obs", Some(task.obs_dim()))
            .map_err(|e| model_err(&path, e))?;
        let mut p = OnnxPolicy {
            session,
            path,
            obs_dim,
            observe_within_m,
            task,
        };
        // One probe: the output must be [1, 28] and finite on zeros.
        let mut a = [0.0f32; DOF_COUNT];
        p.act(&vec![0.0; obs_dim], 1, &mut a)?;
        if a.iter().any(|x| !x.is_finite()) {
            return Err(model_err(
                &p.path,
                "produces non-finite actions on a zero observation",
            ));
        }
        Ok(p)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Policy for OnnxPolicy {
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    fn act(&mut self, obs: &[f32], batch: usize, actions: &mut [f32]) -> Result<()> {
        if obs.len() != batch * self.obs_dim {
            return Err(PolicyError::Buffer {
                what: "observations",
                got: obs.len(),
                want: batch * self.obs_dim,
            });
        }
        hsi_onnx::run_into(
            &mut self.session,
            vec![("obs", [batch, self.obs_dim], obs)],
            &mut actions[..batch * DOF_COUNT],
        )
        .map_err(|e| model_err(&self.path, e))
    }

    fn observe_within_m(&self) -> f32 {
        self.observe_within_m
    }
}

/// Where the shipped policies live: `assets/models/interphys/<task>/`.
pub fn shipped_dir(task: TaskKind) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/models/interphys")
        .join(task.name())
}
