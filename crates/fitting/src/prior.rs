//! Pose and bending priors.
//!
//! VPoser is licence-gated, so the body-pose prior is SMPLify's other option: a Gaussian
//! mixture over the 21 non-root joint rotations (63-D axis-angle), scored as the negative
//! log-likelihood of its best component ("max-mixture", SMPLify's `MaxMixturePrior`). It is
//! trained on open motion clips by `python/train/prior/train_gmm.py` and shipped as
//! `assets/models/prior/gmm.json`.

use crate::error::{FitError, Result};
use glam::Vec3;
use hsi_core::skeleton::{JOINT_COUNT, joint_index};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Dimensions of the prior: the 21 joints after the pelvis, three each.
pub const POSE_DIM: usize = 3 * (JOINT_COUNT - 1);

/// A max-mixture Gaussian prior on body pose.
#[derive(Debug, Clone)]
pub struct GmmPrior {
    means: Vec<[f64; POSE_DIM]>,
    /// Row-major precision matrices.
    precisions: Vec<Vec<f64>>,
    /// `-log w_k + 0.5 log det Σ_k` per component.
    offsets: Vec<f64>,
}

#[derive(Deserialize)]
struct GmmFile {
    format: String,
    dim: usize,
    weights: Vec<f64>,
    means: Vec<Vec<f64>>,
    covariances: Vec<Vec<Vec<f64>>>,
}

/// Inverse and log-determinant of a symmetric positive-definite matrix (Cholesky).
fn spd_inverse(a: &[Vec<f64>]) -> Option<(Vec<f64>, f64)> {
    let n = a.len();
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if s <= 0.0 || !s.is_finite() {
                    return None;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    let logdet = 2.0 * (0..n).map(|i| l[i * n + i].ln()).sum::<f64>();
    // Inverse column by column: solve L Lᵀ x = e_c.
    let mut inv = vec![0.0; n * n];
    let mut y = vec![0.0; n];
    for c in 0..n {
        for i in 0..n {
            let mut s = if i == c { 1.0 } else { 0.0 };
            for k in 0..i {
                s -= l[i * n + k] * y[k];
            }
            y[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = y[i];
            for k in i + 1..n {
                s -= l[k * n + i] * inv[k * n + c];
            }
            inv[i * n + c] = s / l[i * n + i];
        }
    }
    Some((inv, logdet))
}

impl GmmPrior {
    /// The shipped prior: `$HSI_POSE_PRIOR` or `assets/models/prior/gmm.json`.
    pub fn default_path() -> PathBuf {
        std::env::var_os("HSI_POSE_PRIOR").map_or_else(
            || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/prior/gmm.json"),
            PathBuf::from,
        )
    }

    pub fn load(path: &Path) -> Result<GmmPrior> {
        let text = std::fs::read_to_string(path).map_err(|e| FitError::io(path, e))?;
        let file: GmmFile =
            serde_json::from_str(&text).map_err(|e| FitError::input(path, e.to_string()))?;
        Self::from_file(file).map_err(|r| FitError::input(path, r))
    }

    fn from_file(f: GmmFile) -> std::result::Result<GmmPrior, String> {
        if f.format != "hsi-pose-gmm" {
            return Err(format!(
                "format is {:?}, expected \"hsi-pose-gmm\"",
                f.format
            ));
        }
        if f.dim != POSE_DIM {
            return Err(format!("dim is {}, expected {POSE_DIM}", f.dim));
        }
        let k = f.weights.len();
        if k == 0 || f.means.len() != k || f.covariances.len() != k {
            return Err(format!(
                "{k} weights, {} means and {} covariances: need the same non-zero count",
                f.means.len(),
                f.covariances.len()
            ));
        }
        let mut prior = GmmPrior {
            means: Vec::new(),
            precisions: Vec::new(),
            offsets: Vec::new(),
        };
        for c in 0..k {
            let w = f.weights[c];
            if !(w > 0.0 && w.is_finite()) {
                return Err(format!("weight {c} is {w}"));
            }
            let m: [f64; POSE_DIM] = f.means[c]
                .as_slice()
                .try_into()
                .map_err(|_| format!("mean {c} has {} entries", f.means[c].len()))?;
            if m.iter().any(|v| !v.is_finite()) {
                return Err(format!("mean {c} is not finite"));
            }
            let cov = &f.covariances[c];
            if cov.len() != POSE_DIM || cov.iter().any(|r| r.len() != POSE_DIM) {
                return Err(format!("covariance {c} is not {POSE_DIM}x{POSE_DIM}"));
            }
            let (inv, logdet) = spd_inverse(cov)
                .ok_or_else(|| format!("covariance {c} is not positive definite"))?;
            prior.means.push(m);
            prior.precisions.push(inv);
            prior.offsets.push(-w.ln() + 0.5 * logdet);
        }
        Ok(prior)
    }

    pub fn component_count(&self) -> usize {
        self.means.len()
    }

    /// Energy of `pose` (the 63 values) and, when `grad` is given, adds its gradient.
    pub fn energy(&self, pose: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let mut best = (f64::INFINITY, 0usize);
        let mut d = [0.0; POSE_DIM];
        for c in 0..self.means.len() {
            for i in 0..POSE_DIM {
                d[i] = pose[i] - self.means[c][i];
            }
            let p = &self.precisions[c];
            let mut q = 0.0;
            for i in 0..POSE_DIM {
                let row = &p[i * POSE_DIM..(i + 1) * POSE_DIM];
                q += d[i] * row.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>();
            }
            let e = 0.5 * q + self.offsets[c];
            if e < best.0 {
                best = (e, c);
            }
        }
        if let Some(g) = grad {
            let c = best.1;
            for i in 0..POSE_DIM {
                d[i] = pose[i] - self.means[c][i];
            }
            let p = &self.precisions[c];
            for i in 0..POSE_DIM {
                let row = &p[i * POSE_DIM..(i + 1) * POSE_DIM];
                g[i] += row.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>();
            }
        }
        best.0
    }
}

/// SMPLify's elbow and knee prior: `Σ exp(-θ·n_j)` over the natural flexion axis `n_j` of
/// each elbow and knee, large when a joint bends backwards. PROX sums it unsquared (its
/// `.pow(2)` is commented out); so do we. SMPL picks one axis-angle component per joint
/// because its T-pose aligns the flexion axes with coordinate axes; Anny's A-pose does not,
/// so the axes come from the rest skeleton.
#[derive(Debug, Clone)]
pub struct BendingPrior {
    /// (joint, unit flexion axis)
    pub axes: Vec<(usize, Vec3)>,
}

impl BendingPrior {
    /// Axes from rest joints: knees flex about +X (the shin swings back), elbows about the
    /// axis that swings the forearm forward (+Z).
    pub fn from_rest(rest: &[Vec3; JOINT_COUNT]) -> BendingPrior {
        let mut axes = Vec::new();
        for knee in ["left_knee", "right_knee"] {
            if let Some(j) = joint_index(knee) {
                axes.push((j, Vec3::X));
            }
        }
        for (elbow, wrist) in [("left_elbow", "left_wrist"), ("right_elbow", "right_wrist")] {
            if let (Some(e), Some(w)) = (joint_index(elbow), joint_index(wrist)) {
                let bone = (rest[w] - rest[e]).normalize_or_zero();
                axes.push((e, bone.cross(Vec3::Z).normalize_or(Vec3::X)));
            }
        }
        BendingPrior { axes }
    }

    /// Energy over the full rotation vector (`3 * 22`, pelvis first); adds the gradient.
    pub fn energy(&self, rotations: &[f64], grad: Option<&mut [f64]>) -> f64 {
        let mut e = 0.0;
        let mut g = grad;
        for &(j, n) in &self.axes {
            let th = &rotations[3 * j..3 * j + 3];
            let proj = th[0] * n.x as f64 + th[1] * n.y as f64 + th[2] * n.z as f64;
            let v = (-proj).exp();
            e += v;
            if let Some(g) = g.as_deref_mut() {
                g[3 * j] -= v * n.x as f64;
                g[3 * j + 1] -= v * n.y as f64;
                g[3 * j + 2] -= v * n.z as f64;
            }
        }
        e
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn tiny() -> GmmPrior {
        let mut covs = Vec::new();
        let mut means = Vec::new();
        for c in 0..2 {
            let mut cov = vec![vec![0.0; POSE_DIM]; POSE_DIM];
            for i in 0..POSE_DIM {
                cov[i][i] = 0.1 + 0.01 * (i % 7) as f64 + 0.05 * c as f64;
                if i > 0 {
                    cov[i][i - 1] = 0.01;
                    cov[i - 1][i] = 0.01;
                }
            }
            covs.push(cov);
            means.push(
                (0..POSE_DIM)
                    .map(|i| 0.1 * ((i + c) as f64).sin())
                    .collect(),
            );
        }
        GmmPrior::from_file(GmmFile {
            format: "hsi-pose-gmm".into(),
            dim: POSE_DIM,
            weights: vec![0.3, 0.7],
            means,
            covariances: covs,
        })
        .unwrap()
    }

    #[test]
    fn gmm_gradient_matches_finite_differences() {
        let p = tiny();
        let x: Vec<f64> = (0..POSE_DIM)
            .map(|i| 0.3 * (i as f64 * 0.77).cos())
            .collect();
        let mut g = vec![0.0; POSE_DIM];
        p.energy(&x, Some(&mut g));
        for i in 0..POSE_DIM {
            let h = 1e-6;
            let (mut a, mut b) = (x.clone(), x.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (p.energy(&a, None) - p.energy(&b, None)) / (2.0 * h);
            assert!(
                (fd - g[i]).abs() < 1e-5 * (1.0 + fd.abs()),
                "{i}: {fd} vs {}",
                g[i]
            );
        }
        // The Cholesky inverse is an inverse.
        let (inv, _) = spd_inverse(&[vec![4.0, 1.0], vec![1.0, 3.0]]).unwrap();
        let want = [3.0 / 11.0, -1.0 / 11.0, -1.0 / 11.0, 4.0 / 11.0];
        for (a, b) in inv.iter().zip(want) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!(spd_inverse(&[vec![1.0, 2.0], vec![2.0, 1.0]]).is_none());
    }

    #[test]
    fn bending_gradient_matches_finite_differences_and_penalises_hyperextension() {
        let mut rest = [Vec3::ZERO; JOINT_COUNT];
        for (j, r) in rest.iter_mut().enumerate() {
            *r = Vec3::new(j as f32 * 0.1, -(j as f32) * 0.05, 0.0);
        }
        let b = BendingPrior::from_rest(&rest);
        assert_eq!(b.axes.len(), 4);
        let x: Vec<f64> = (0..66).map(|i| 0.2 * (i as f64 * 1.3).sin()).collect();
        let mut g = vec![0.0; 66];
        b.energy(&x, Some(&mut g));
        for i in 0..66 {
            let h = 1e-6;
            let (mut a, mut c) = (x.clone(), x.clone());
            a[i] += h;
            c[i] -= h;
            let fd = (b.energy(&a, None) - b.energy(&c, None)) / (2.0 * h);
            assert!((fd - g[i]).abs() < 1e-6, "{i}");
        }
        let knee = joint_index("left_knee").unwrap();
        let mut bent = vec![0.0; 66];
        bent[3 * knee] = 1.0;
        let mut hyper = vec![0.0; 66];
        hyper[3 * knee] = -1.0;
        assert!(b.energy(&hyper, None) > b.energy(&bent, None));
    }

    #[test]
    fn malformed_files_are_typed_errors() {
        let dir = std::env::temp_dir().join(format!("hsi-gmm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.json");
        std::fs::write(&p, r#"{"format":"hsi-pose-gmm","dim":3,"weights":[1],"means":[[0,0,0]],"covariances":[[[1,0,0],[0,1,0],[0,0,1]]]}"#).unwrap();
        let e = GmmPrior::load(&p).unwrap_err().to_string();
        assert!(e.contains("bad.json") && e.contains("dim"), "{e}");
        std::fs::write(&p, "{").unwrap();
        assert!(
            GmmPrior::load(&p)
                .unwrap_err()
                .to_string()
                .contains("bad.json")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
