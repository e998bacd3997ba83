//! MotionNet and GoalNet sessions with SAMP's interface (MotionNet `z`, `x1`, `x2` -> `Y_hat`;
//! GoalNet `Z`, `Cond` -> `Y_hat`) and SAMP's normalisation files (raw little-endian float32,
//! `norm_data/MotionNet/{x1,x2,Y}{mean,std}.bin`, `norm_data/GoalNet/{X,Y}{mean,std}.bin`).
//! Inputs are normalised and outputs un-normalised here, in buffers the model owns, so a step
//! allocates nothing once the largest batch has been seen.

use crate::error::{MotionNetError, Result};
use crate::features::layout::{GOAL_NET_OUTPUT_DIM, STATE_DIM, VOXEL_DIM};
use hsi_onnx::OrtLibrary;
use hsi_onnx::ort::session::Session;
use std::path::{Path, PathBuf};

/// Mean and standard deviation per dimension (a std of 0 reads as 1, as SAMP_Training).
#[derive(Debug, Clone, PartialEq)]
pub struct Norm {
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

fn read_f32(path: &Path, dim: usize) -> Result<Vec<f32>> {
    let bytes = std::fs::read(path).map_err(|e| MotionNetError::File {
        path: path.into(),
        reason: e.to_string(),
    })?;
    if bytes.len() != dim * 4 {
        return Err(MotionNetError::File {
            path: path.into(),
            reason: format!(
                "{} bytes, expected {dim} float32 ({} bytes)",
                bytes.len(),
                dim * 4
            ),
        });
    }
    let v: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(MotionNetError::File {
            path: path.into(),
            reason: format!("value {i} is not finite"),
        });
    }
    Ok(v)
}

impl Norm {
    pub fn load(folder: &Path, stem: &str, dim: usize) -> Result<Norm> {
        let mean = read_f32(&folder.join(format!("{stem}mean.bin")), dim)?;
        let std = read_f32(&folder.join(format!("{stem}std.bin")), dim)?
            .into_iter()
            .map(|s| if s == 0.0 { 1.0 } else { s })
            .collect();
        Ok(Norm { mean, std })
    }

    fn normalise(&self, raw: &[f32], out: &mut [f32]) {
        let d = self.mean.len();
        for (r, o) in raw.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            for (((o, r), m), s) in o.iter_mut().zip(r).zip(&self.mean).zip(&self.std) {
                *o = (r - m) / s;
            }
        }
    }

    fn denormalise(&self, v: &mut [f32]) {
        let d = self.mean.len();
        for row in v.chunks_exact_mut(d) {
            for ((x, m), s) in row.iter_mut().zip(&self.mean).zip(&self.std) {
                *x = *x * s + m;
            }
        }
    }
}

/// Where a model comes from, for error messages.
#[derive(Debug, Clone)]
enum Source {
    File(PathBuf),
}

impl Source {
    fn name(&self) -> String {
        match self {
            Source::File(p) => p.display().to_string(),
        }
    }
}

fn model_err(src: &Source, reason: impl Into<String>) -> MotionNetError {
    MotionNetError::Model {
        model: src.name(),
        reason: reason.into(),
    }
}

fn open(lib: &OrtLibrary, src: &Source, threads: usize) -> Result<Session> {
    match src {
        Source::File(p) => hsi_onnx::open_session(lib, p, threads).map_err(|e| model_err(src, e)),
    }
}

/// Checks input `index` is named `name`, float, rank 2 with last dim `dim` (or dynamic) and
/// returns the last dim as declared.
fn check_input(
    session: &Session,
    src: &Source,
    index: usize,
    name: &str,
    dim: Option<usize>,
) -> Result<usize> {
    hsi_onnx::input_width(session, index, name, dim).map_err(|e| model_err(src, e))
}

fn run_into(
    session: &mut Session,
    src: &Source,
    inputs: Vec<(&'static str, [usize; 2], &[f32])>,
    out: &mut [f32],
) -> Result<()> {
    hsi_onnx::run_into(session, inputs, out).map_err(|e| model_err(src, e))
}

/// MotionNet's decoder: (z, X, I) -> Y, batched.
pub struct MotionNet {
    session: Session,
    src: Source,
    /// Width of z (SAMP: 64).
    pub latent: usize,
    pub x1: Norm,
    pub x2: Norm,
    pub y: Norm,
    x1n: Vec<f32>,
    x2n: Vec<f32>,
}

impl MotionNet {
    fn new(session: Session, src: Source, norm_dir: &Path) -> Result<MotionNet> {
        let latent = check_input(&session, &src, 0, "z", None)?;
        check_input(&session, &src, 1, "x1", Some(STATE_DIM))?;
        check_input(&session, &src, 2, "x2", Some(VOXEL_DIM))?;
        Ok(MotionNet {
            session,
            src,
            latent,
            x1: Norm::load(norm_dir, "x1", STATE_DIM)?,
            x2: Norm::load(norm_dir, "x2", VOXEL_DIM)?,
            y: Norm::load(norm_dir, "Y", STATE_DIM)?,
            x1n: Vec::new(),
            x2n: Vec::new(),
        })
    }

    /// One step for `batch` characters: `z` [batch x latent] (already scaled, e.g. by
    /// SAMP's 0.1), raw `x1` [batch x 647] and `x2` [batch x 2048]; writes raw Y into `out`.
    pub fn predict(
        &mut self,
        batch: usize,
        z: &[f32],
        x1: &[f32],
        x2: &[f32],
        out: &mut [f32],
    ) -> Result<()> {
        let want = [
            ("z", z.len(), batch * self.latent),
            ("x1", x1.len(), batch * STATE_DIM),
            ("x2", x2.len(), batch * VOXEL_DIM),
            ("Y", out.len(), batch * STATE_DIM),
        ];
        for (what, got, expected) in want {
            if got != expected {
                return Err(MotionNetError::Shape {
                    what: format!("MotionNet {what}"),
                    expected,
                    got,
                });
            }
        }
        if batch == 0 {
            return Ok(());
        }
        self.x1n.resize(x1.len(), 0.0);
        self.x2n.resize(x2.len(), 0.0);
        self.x1.normalise(x1, &mut self.x1n);
        self.x2.normalise(x2, &mut self.x2n);
        run_into(
            &mut self.session,
            &self.src,
            vec![
                ("z", [batch, self.latent], z),
                ("x1", [batch, STATE_DIM], &self.x1n),
                ("x2", [batch, VOXEL_DIM], &self.x2n),
            ],
            out,
        )?;
        self.y.denormalise(out);
        Ok(())
    }
}

/// GoalNet's decoder: (Z, object-frame cuboid) -> pelvis goal (position, forward).
pub struct GoalNet {
    session: Session,
    src: Source,
    pub latent: usize,
    pub x: Norm,
    pub y: Norm,
    xn: Vec<f32>,
}

impl GoalNet {
    fn new(session: Session, src: Source, norm_dir: &Path) -> Result<GoalNet> {
        let latent = check_input(&session, &src, 0, "Z", None)?;
        check_input(&session, &src, 1, "Cond", Some(VOXEL_DIM))?;
        Ok(GoalNet {
            session,
            src,
            latent,
            x: Norm::load(norm_dir, "X", VOXEL_DIM)?,
            y: Norm::load(norm_dir, "Y", GOAL_NET_OUTPUT_DIM)?,
            xn: Vec::new(),
        })
    }

    /// Samples for `batch` conditions: `z` [batch x latent] (SAMP: N(0, 1)), raw `cond`
    /// [batch x 2048]; writes raw goals [batch x 6] into `out`.
    pub fn sample(&mut self, batch: usize, z: &[f32], cond: &[f32], out: &mut [f32]) -> Result<()> {
        for (what, got, expected) in [
            ("Z", z.len(), batch * self.latent),
            ("Cond", cond.len(), batch * VOXEL_DIM),
            ("Y", out.len(), batch * GOAL_NET_OUTPUT_DIM),
        ] {
            if got != expected {
                return Err(MotionNetError::Shape {
                    what: format!("GoalNet {what}"),
                    expected,
                    got,
                });
            }
        }
        if batch == 0 {
            return Ok(());
        }
        self.xn.resize(cond.len(), 0.0);
        self.x.normalise(cond, &mut self.xn);
        run_into(
            &mut self.session,
            &self.src,
            vec![
                ("Z", [batch, self.latent], z),
                ("Cond", [batch, VOXEL_DIM], &self.xn),
            ],
            out,
        )?;
        self.y.denormalise(out);
        Ok(())
    }
}

/// Both networks of a SAMP model folder.
pub struct SampModels {
    pub motion: MotionNet,
    pub goal: GoalNet,
    /// A 647-D X characters start from (`start_state.json`, a standing frame of the training
    /// data); the x1 mean when the folder has none (e.g. SAMP's own models).
    pub start_state: Vec<f32>,
    /// `model_card.json` if the folder has one.
    pub card: Option<serde_json::Value>,
}

/// The models shipped in `assets/models/samp` (see its model card).
pub fn shipped_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/samp")
}

fn first_existing(folder: &Path, names: &[&str]) -> Result<PathBuf> {
    names
        .iter()
        .map(|n| folder.join(n))
        .find(|p| p.is_file())
        .ok_or_else(|| MotionNetError::File {
            path: folder.into(),
            reason: format!("no {} in this model folder", names.join(" or ")),
        })
}

impl SampModels {
    /// Loads `motionnet.onnx`/`MotionNet.onnx`, `goalnet.onnx`/`GoalNet.onnx` and
    /// `norm_data/` from `folder` (SAMP's names work), with `threads` intra-op threads.
    pub fn load(folder: &Path, threads: usize) -> Result<SampModels> {
        let lib = OrtLibrary::load().map_err(|e| MotionNetError::Runtime(e.0))?;
        let mpath = first_existing(folder, &["motionnet.onnx", "MotionNet.onnx"])?;
        let gpath = first_existing(folder, &["goalnet.onnx", "GoalNet.onnx"])?;
        let norm = folder.join("norm_data");
        let msrc = Source::File(mpath);
        let gsrc = Source::File(gpath);
        let motion = MotionNet::new(open(&lib, &msrc, threads)?, msrc, &norm.join("MotionNet"))?;
        let goal = GoalNet::new(open(&lib, &gsrc, threads)?, gsrc, &norm.join("GoalNet"))?;
        let card = std::fs::read_to_string(folder.join("model_card.json"))
            .ok()
            .and_then(|s| serde_json::from_str(&s).ok());
        let start_path = folder.join("start_state.json");
        let start_state = if start_path.is_file() {
            let bad = |reason: String| MotionNetError::File {
                path: start_path.clone(),
                reason,
            };
            let text = std::fs::read_to_string(&start_path).map_err(|e| bad(e.to_string()))?;
            #[derive(serde::Deserialize)]
            struct Start {
                x1: Vec<f32>,
            }
            let s: Start = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
            if s.x1.len() != STATE_DIM || s.x1.iter().any(|v| !v.is_finite()) {
                return Err(bad(format!(
                    "x1 must be {STATE_DIM} finite values, got {}",
                    s.x1.len()
                )));
            }
            s.x1
        } else {
            motion.x1.mean.clone()
        };
        Ok(SampModels {
            motion,
            goal,
            start_state,
            card,
        })
    }

    /// [`SampModels::load`] on [`shipped_dir`].
    pub fn shipped(threads: usize) -> Result<SampModels> {
        SampModels::load(&shipped_dir(), threads)
    }
}
