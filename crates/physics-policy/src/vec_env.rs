//! Many environments stepped together over flat, caller-visible buffers (the layout a
//! learner wants: `n x obs_dim` observations, `n x 28` actions), in parallel on a private
//! thread pool. Environment `i` uses seed `mix(seed, i)`.

use crate::env::{Env, EnvConfig, StepInfo, mix};
use crate::error::{PolicyError, Result};
use crate::humanoid::DOF_COUNT;
use crate::reference::ReferenceMotion;
use crate::state::CHAR_OBJ_OBS;
use rayon::prelude::*;
use std::sync::Arc;

/// The environments and their buffers.
pub struct VecEnv {
    envs: Vec<Env>,
    pool: rayon::ThreadPool,
    obs_dim: usize,
    /// `n x obs_dim`: the observation to act on (after automatic resets).
    pub obs: Vec<f32>,
    /// `n x 114`: character and object features of the state each step reached (before
    /// resets): the discriminator pairs `obs[i][..114]` before the step with this.
    pub amp: Vec<f32>,
    pub reward: Vec<f32>,
    pub done: Vec<bool>,
    pub truncated: Vec<bool>,
    pub info: Vec<StepInfo>,
}

impl VecEnv {
    /// `n` environments of `config` (seeds derived from `config.seed`), stepped on `threads`
    /// threads (0: one per core).
    pub fn new(
        config: &EnvConfig,
        n: usize,
        threads: usize,
        reference: Arc<ReferenceMotion>,
    ) -> Result<VecEnv> {
        if n == 0 {
            return Err(PolicyError::Config(
                "a VecEnv needs at least one environment".into(),
            ));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| PolicyError::Config(format!("thread pool: {e}")))?;
        let envs = pool.install(|| {
            (0..n)
                .into_par_iter()
                .map(|i| {
                    let mut c = config.clone();
                    c.seed = mix(config.seed, i as u64);
                    Env::new(c, reference.clone())
                })
                .collect::<Result<Vec<Env>>>()
        })?;
        let obs_dim = config.task.obs_dim();
        let mut v = VecEnv {
            envs,
            pool,
            obs_dim,
            obs: vec![0.0; n * obs_dim],
            amp: vec![0.0; n * CHAR_OBJ_OBS],
            reward: vec![0.0; n],
            done: vec![false; n],
            truncated: vec![false; n],
            info: vec![StepInfo::default(); n],
        };
        v.observe();
        Ok(v)
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    pub fn envs(&self) -> &[Env] {
        &self.envs
    }

    /// Writes every environment's observation into `obs`.
    pub fn observe(&mut self) {
        let d = self.obs_dim;
        for (e, o) in self.envs.iter().zip(self.obs.chunks_mut(d)) {
            e.observe(o);
        }
    }

    /// Sets the training helper's strength in every environment (0 switches it off).
    pub fn set_assist(&mut self, assist: f32) {
        for e in &mut self.envs {
            e.config.assist = assist.max(0.0);
            if assist <= 0.0 {
                e.clear_assist();
            }
        }
    }

    /// Sets the range of object (or carry target) distances that later resets draw from: a
    /// curriculum widens it while training. Episodes under way keep their object.
    pub fn set_distance(&mut self, distance_m: (f32, f32)) -> Result<()> {
        let mut c = match self.envs.first() {
            Some(e) => e.config.clone(),
            None => return Ok(()),
        };
        c.distance_m = distance_m;
        c.validate()?;
        for e in &mut self.envs {
            e.config.distance_m = distance_m;
        }
        Ok(())
    }

    /// Resets every environment.
    pub fn reset(&mut self) {
        self.envs.iter_mut().for_each(Env::reset);
        self.observe();
    }

    /// One control step of every environment with `actions` (`n x 28`).
    pub fn step(&mut self, actions: &[f32]) -> Result<()> {
        let n = self.envs.len();
        if actions.len() != n * DOF_COUNT {
            return Err(PolicyError::Buffer {
                what: "actions",
                got: actions.len(),
                want: n * DOF_COUNT,
            });
        }
        let d = self.obs_dim;
        let envs = &mut self.envs;
        let obs = &mut self.obs;
        let amp = &mut self.amp;
        let info = &mut self.info;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(obs.par_chunks_mut(d))
                .zip(amp.par_chunks_mut(CHAR_OBJ_OBS))
                .zip(actions.par_chunks(DOF_COUNT))
                .zip(info.par_iter_mut())
                .try_for_each(|((((e, o), a), act), inf)| {
                    *inf = e.step(act, o, a)?;
                    Ok::<(), PolicyError>(())
                })
        })?;
        for i in 0..n {
            self.reward[i] = self.info[i].reward;
            self.done[i] = self.info[i].done;
            self.truncated[i] = self.info[i].truncated;
        }
        Ok(())
    }
}
