//! PROX's evaluation errors: mean per-joint and vertex-to-vertex distances, raw and after a
//! similarity Procrustes alignment (Umeyama 1991), in millimetres.

use glam::{DMat3, DVec3, Vec3};

/// Mean distance between corresponding points, millimetres.
pub fn mean_error_mm(a: &[Vec3], b: &[Vec3]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    a.iter()
        .zip(b)
        .map(|(p, q)| (p.as_dvec3() - q.as_dvec3()).length())
        .sum::<f64>()
        / n as f64
        * 1000.0
}

/// `pred` aligned to `gt` by the best scale, rotation and translation.
pub fn procrustes_aligned(pred: &[Vec3], gt: &[Vec3]) -> Vec<Vec3> {
    let n = pred.len().min(gt.len());
    if n == 0 {
        return Vec::new();
    }
    let mp = pred[..n].iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n as f64;
    let mg = gt[..n].iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n as f64;
    let mut cov = DMat3::ZERO;
    let mut var = 0.0;
    for (p, g) in pred.iter().zip(gt) {
        let (x, y) = (p.as_dvec3() - mp, g.as_dvec3() - mg);
        cov += DMat3::from_cols(y * x.x, y * x.y, y * x.z);
        var += x.length_squared();
    }
    let (u, s, v) = svd3(cov);
    let mut d = DVec3::ONE;
    if (u * v.transpose()).determinant() < 0.0 {
        d.z = -1.0;
    }
    let r = u * DMat3::from_diagonal(d) * v.transpose();
    let scale = if var > 0.0 {
        (s * d).element_sum() / var
    } else {
        1.0
    };
    pred[..n]
        .iter()
        .map(|p| (mg + r * (p.as_dvec3() - mp) * scale).as_vec3())
        .collect()
}

/// SVD of a 3x3 matrix by Jacobi eigen-decomposition of AᵀA: `A = U diag(s) Vᵀ`.
fn svd3(a: DMat3) -> (DMat3, DVec3, DMat3) {
    let mut m = a.transpose() * a;
    let mut v = DMat3::IDENTITY;
    for _ in 0..60 {
        for (p, q) in [(0usize, 1usize), (0, 2), (1, 2)] {
            let apq = m.col(q)[p];
            if apq.abs() < 1e-300 {
                continue;
            }
            let (app, aqq) = (m.col(p)[p], m.col(q)[q]);
            let theta = 0.5 * (aqq - app) / apq;
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            let mut j = DMat3::IDENTITY;
            let mut cols = j.to_cols_array_2d();
            cols[p][p] = c;
            cols[q][q] = c;
            cols[q][p] = s;
            cols[p][q] = -s;
            j = DMat3::from_cols_array_2d(&cols);
            m = j.transpose() * m * j;
            v *= j;
        }
    }
    let eig = DVec3::new(m.x_axis.x, m.y_axis.y, m.z_axis.z);
    // Sort descending.
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| eig[j].total_cmp(&eig[i]));
    let vs = DMat3::from_cols(v.col(idx[0]), v.col(idx[1]), v.col(idx[2]));
    let s = DVec3::new(
        eig[idx[0]].max(0.0).sqrt(),
        eig[idx[1]].max(0.0).sqrt(),
        eig[idx[2]].max(0.0).sqrt(),
    );
    let mut u_cols = [DVec3::ZERO; 3];
    for k in 0..3 {
        let av = a * vs.col(k);
        u_cols[k] = if s[k] > 1e-12 { av / s[k] } else { DVec3::ZERO };
    }
    // Complete U to an orthonormal basis where singular values vanish.
    if s[2] <= 1e-12 {
        u_cols[2] = u_cols[0].cross(u_cols[1]).normalize_or_zero();
        if s[1] <= 1e-12 {
            u_cols[1] = u_cols[2].cross(u_cols[0]).normalize_or_zero();
        }
    }
    (DMat3::from_cols(u_cols[0], u_cols[1], u_cols[2]), s, vs)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use glam::Quat;

    #[test]
    fn procrustes_undoes_a_similarity_exactly() {
        let gt: Vec<Vec3> = (0..40)
            .map(|i| {
                let f = i as f32;
                Vec3::new(
                    (f * 0.7).sin(),
                    (f * 0.3).cos() * 1.5,
                    (f * 1.1).sin() * 0.4,
                )
            })
            .collect();
        let q = Quat::from_euler(glam::EulerRot::YXZ, 0.8, -0.4, 1.9);
        let pred: Vec<Vec3> = gt
            .iter()
            .map(|p| q * *p * 1.3 + Vec3::new(2.0, -1.0, 0.5))
            .collect();
        assert!(mean_error_mm(&pred, &gt) > 100.0);
        let aligned = procrustes_aligned(&pred, &gt);
        assert!(
            mean_error_mm(&aligned, &gt) < 1e-3,
            "{}",
            mean_error_mm(&aligned, &gt)
        );
        // A reflection is not a rotation: the best proper fit of a mirrored cloud errs.
        let mirrored: Vec<Vec3> = gt.iter().map(|p| Vec3::new(-p.x, p.y, p.z)).collect();
        assert!(mean_error_mm(&procrustes_aligned(&mirrored, &gt), &gt) > 10.0);
    }
}
