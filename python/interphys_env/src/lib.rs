//! `hsi_interphys`: the Rust environments as a Python module for the trainer in
//! `python/train/interphys`. Buffers cross as float32 numpy arrays; all stepping happens in
//! Rust on its own threads, with the GIL released.

use hsi_physics_policy::objects::FurnitureKind;
use hsi_physics_policy::reference::ReferenceMotion;
use hsi_physics_policy::state::CHAR_OBJ_OBS;
use hsi_physics_policy::{EnvConfig, TaskKind, humanoid::DOF_COUNT};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use std::sync::Arc;

fn err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn matrix<'py>(py: Python<'py>, v: &[f32], cols: usize) -> PyResult<Bound<'py, PyArray2<f32>>> {
    PyArray1::from_slice(py, v).reshape([v.len() / cols.max(1), cols])
}

/// Vectorised InterPhys environments.
#[pyclass(unsendable)]
struct VecEnv {
    inner: hsi_physics_policy::VecEnv,
    reference: Arc<ReferenceMotion>,
    rng: u64,
}

#[pymethods]
impl VecEnv {
    #[new]
    #[pyo3(signature = (task, num_envs, seed=0, threads=0, perturb=false, held_out=false, rsi_probability=0.5, episode_s=None, distance_m=None, interaction_start=0.0, interaction_clips=None, tracking=false, track_gait_starts=false, gait_aim=1.0, arrival=0.0, arrival_turn_rad=std::f32::consts::PI, observe_within_m=f32::INFINITY, object_kinds=None, sit_depth_max_m=f32::INFINITY, front_approach_m=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        task: &str,
        num_envs: usize,
        seed: u64,
        threads: usize,
        perturb: bool,
        held_out: bool,
        rsi_probability: f32,
        episode_s: Option<f32>,
        distance_m: Option<(f32, f32)>,
        interaction_start: f32,
        interaction_clips: Option<Vec<String>>,
        tracking: bool,
        track_gait_starts: bool,
        gait_aim: f32,
        arrival: f32,
        arrival_turn_rad: f32,
        observe_within_m: f32,
        object_kinds: Option<Vec<String>>,
        sit_depth_max_m: f32,
        front_approach_m: f32,
    ) -> PyResult<VecEnv> {
        let kind = TaskKind::parse(task).ok_or_else(|| {
            err(format!(
                "unknown task `{task}` (sit, lie, carry, carry-weights)"
            ))
        })?;
        let mut c = EnvConfig::new(kind, seed);
        c.perturb = perturb;
        c.rsi_probability = rsi_probability;
        c.interaction_start_probability = interaction_start;
        c.interaction_clips = interaction_clips.unwrap_or_default();
        c.tracking = tracking;
        c.track_gait_starts = track_gait_starts;
        c.gait_aim_probability = gait_aim;
        c.arrival_probability = arrival;
        c.arrival_turn_rad = arrival_turn_rad;
        c.observe_within_m = observe_within_m;
        c.sit_depth_max_m = sit_depth_max_m;
        c.front_approach_m = front_approach_m;
        for name in object_kinds.unwrap_or_default() {
            let k = FurnitureKind::parse(&name).ok_or_else(|| {
                let known: Vec<&str> = FurnitureKind::ALL.iter().map(|k| k.name()).collect();
                err(format!(
                    "unknown object kind `{name}` ({})",
                    known.join(", ")
                ))
            })?;
            c.object_kinds.push(k);
        }
        c.objects = hsi_physics_policy::objects::ObjectSource::Procedural { held_out };
        if let Some(s) = episode_s {
            c.episode_s = s;
        }
        if let Some(d) = distance_m {
            c.distance_m = d;
        }
        let reference = Arc::new(ReferenceMotion::shipped().map_err(err)?);
        let inner = hsi_physics_policy::VecEnv::new(&c, num_envs, threads, reference.clone())
            .map_err(err)?;
        Ok(VecEnv {
            inner,
            reference,
            rng: seed,
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.len()
    }
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }
    #[getter]
    fn action_dim(&self) -> usize {
        DOF_COUNT
    }
    /// Size of one state's discriminator features (character 105 + object 9).
    #[getter]
    fn amp_dim(&self) -> usize {
        CHAR_OBJ_OBS
    }

    /// Strength of the training helper (an upright torque and partial weight support on the
    /// pelvis, faded to zero by the trainer); 0 switches it off.
    fn set_assist(&mut self, assist: f32) {
        self.inner.set_assist(assist);
    }

    /// Sets the object distance range `(lo, hi)` in metres for later resets (a curriculum).
    fn set_distance(&mut self, distance_m: (f32, f32)) -> PyResult<()> {
        self.inner.set_distance(distance_m).map_err(err)
    }

    /// Resets every environment; returns the observations `(n, obs_dim)`.
    fn reset<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        py.detach(|| self.inner.reset());
        matrix(py, &self.inner.obs, self.inner.obs_dim())
    }

    /// Current observations.
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        matrix(py, &self.inner.obs, self.inner.obs_dim())
    }

    /// One control step. Returns `(obs, reward, done, truncated, amp)`: observations after
    /// automatic resets, and the discriminator features of the states reached (before resets).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyArray1<f32>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f32>>,
    )> {
        if actions.shape() != [self.inner.len(), DOF_COUNT] {
            return Err(err(format!(
                "actions have shape {:?}, expected [{}, {DOF_COUNT}]",
                actions.shape(),
                self.inner.len()
            )));
        }
        let a = actions.as_slice().map_err(err)?.to_vec();
        py.detach(|| self.inner.step(&a)).map_err(err)?;
        Ok((
            matrix(py, &self.inner.obs, self.inner.obs_dim())?,
            PyArray1::from_slice(py, &self.inner.reward),
            PyArray1::from_slice(py, &self.inner.done),
            PyArray1::from_slice(py, &self.inner.truncated),
            matrix(py, &self.inner.amp, CHAR_OBJ_OBS)?,
        ))
    }

    /// Per-environment step details: success (bool), first_success_s (nan if none),
    /// goal_distance_m, exploded (bool), interaction_start (bool: the episode began on the
    /// object), tracking (the tracking reward, 0 unless `tracking` and an interaction start).
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let d = pyo3::types::PyDict::new(py);
        let i = &self.inner.info;
        d.set_item(
            "success",
            PyArray1::from_vec(py, i.iter().map(|x| x.success).collect()),
        )?;
        d.set_item(
            "first_success_s",
            PyArray1::from_vec(
                py,
                i.iter()
                    .map(|x| x.first_success_s.unwrap_or(f32::NAN))
                    .collect(),
            ),
        )?;
        d.set_item(
            "goal_distance_m",
            PyArray1::from_vec(py, i.iter().map(|x| x.goal_distance_m).collect()),
        )?;
        d.set_item(
            "exploded",
            PyArray1::from_vec(py, i.iter().map(|x| x.exploded).collect()),
        )?;
        d.set_item(
            "interaction_start",
            PyArray1::from_vec(py, i.iter().map(|x| x.interaction_start).collect()),
        )?;
        d.set_item(
            "tracking",
            PyArray1::from_vec(py, i.iter().map(|x| x.tracking).collect()),
        )?;
        Ok(d)
    }

    /// `(n, 28)` actions that drive each environment's PD targets to the next frame of the clip
    /// its episode started in (NaN rows for episodes that did not start on the object).
    fn reference_actions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let mut out = vec![f32::NAN; self.inner.len() * DOF_COUNT];
        for (e, row) in self.inner.envs().iter().zip(out.chunks_mut(DOF_COUNT)) {
            let mut a = [0.0; DOF_COUNT];
            if e.reference_action(&mut a) {
                row.copy_from_slice(&a);
            }
        }
        matrix(py, &out, DOF_COUNT)
    }

    /// `count` demonstration transitions for the discriminator, `(count, 2 * amp_dim)`: two
    /// consecutive reference frames' features with the object placed as the clip implies,
    /// observed within the environments' `observe_within_m`.
    fn demo_transitions<'py>(
        &mut self,
        py: Python<'py>,
        count: usize,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        self.rng = self.rng.wrapping_add(1);
        let out = hsi_physics_policy::reference::demo_transitions(
            &self.reference,
            self.inner.envs()[0].config.task,
            count,
            self.rng,
            self.inner.envs()[0].config.observe_within_m,
        );
        matrix(py, &out, 2 * CHAR_OBJ_OBS)
    }
}

#[pymodule]
fn hsi_interphys(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<VecEnv>()?;
    m.add("ACTION_DIM", DOF_COUNT)?;
    m.add("AMP_DIM", CHAR_OBJ_OBS)?;
    Ok(())
}
