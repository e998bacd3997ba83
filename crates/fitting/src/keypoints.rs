//! 2D keypoints: OpenPose JSON in (BODY_25 or the 18-point COCO model), BODY_25 inside, and
//! the linear map from the body model's keypoints to BODY_25 (neck and mid-hip are means).

use crate::error::{FitError, Result};
use hsi_core::body::BODY25_NAMES;
use serde_json::json;
use std::path::Path;

/// BODY_25 detections: `[u px, v px, confidence]`; confidence 0 = missing.
#[derive(Debug, Clone, PartialEq)]
pub struct Keypoints2d {
    pub points: [[f64; 3]; 25],
}

/// OpenPose COCO-18 index of each BODY_25 joint (`None` for mid-hip and the feet).
const COCO18_TO_BODY25: [(usize, usize); 18] = [
    (0, 0),
    (1, 1),
    (2, 2),
    (3, 3),
    (4, 4),
    (5, 5),
    (6, 6),
    (7, 7),
    (8, 9),
    (9, 10),
    (10, 11),
    (11, 12),
    (12, 13),
    (13, 14),
    (14, 15),
    (15, 16),
    (16, 17),
    (17, 18),
];

impl Keypoints2d {
    /// Reads the first person of an OpenPose `*_keypoints.json` (75 values: BODY_25; 54:
    /// COCO-18). Non-finite or negative confidences are errors.
    pub fn load(path: &Path) -> Result<Keypoints2d> {
        let text = std::fs::read_to_string(path).map_err(|e| FitError::io(path, e))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| FitError::input(path, e.to_string()))?;
        let people = v["people"]
            .as_array()
            .ok_or_else(|| FitError::input(path, "no `people` list (OpenPose JSON expected)"))?;
        let first = people
            .first()
            .ok_or_else(|| FitError::input(path, "`people` is empty: no person detected"))?;
        let flat: Vec<f64> = first["pose_keypoints_2d"]
            .as_array()
            .ok_or_else(|| FitError::input(path, "person 0 has no `pose_keypoints_2d`"))?
            .iter()
            .map(|x| x.as_f64().unwrap_or(f64::NAN))
            .collect();
        if flat.iter().any(|x| !x.is_finite()) {
            return Err(FitError::input(
                path,
                "a keypoint value is not a finite number",
            ));
        }
        let mut points = [[0.0; 3]; 25];
        match flat.len() {
            75 => {
                for (i, p) in points.iter_mut().enumerate() {
                    *p = [flat[3 * i], flat[3 * i + 1], flat[3 * i + 2]];
                }
            }
            54 => {
                for (c, b) in COCO18_TO_BODY25 {
                    points[b] = [flat[3 * c], flat[3 * c + 1], flat[3 * c + 2]];
                }
            }
            n => {
                return Err(FitError::input(
                    path,
                    format!(
                        "pose_keypoints_2d has {n} values; expected 75 (BODY_25) or 54 (COCO-18)"
                    ),
                ));
            }
        }
        if points.iter().any(|p| p[2] < 0.0) {
            return Err(FitError::input(path, "a keypoint confidence is negative"));
        }
        Ok(Keypoints2d { points })
    }

    /// OpenPose JSON (BODY_25), written atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let flat: Vec<f64> = self.points.iter().flatten().copied().collect();
        let v = json!({"version": 1.3, "people": [{"person_id": [-1], "pose_keypoints_2d": flat}]});
        let bytes = serde_json::to_vec(&v).map_err(|e| FitError::Invalid(e.to_string()))?;
        hsi_core::io::write_atomic(path, &bytes).map_err(FitError::from)
    }
}

/// Per BODY_25 joint, the model keypoints it averages (index, weight).
#[derive(Debug, Clone)]
pub struct Body25Map {
    pub terms: [Vec<(usize, f64)>; 25],
}

impl Body25Map {
    /// From the model's keypoint names; `None` when one is missing.
    pub fn new(names: &[String]) -> Option<Body25Map> {
        let idx = |n: &str| names.iter().position(|x| x == n);
        let mut terms: [Vec<(usize, f64)>; 25] = Default::default();
        for (i, name) in BODY25_NAMES.iter().enumerate() {
            terms[i] = match *name {
                "neck" => vec![(idx("left_shoulder")?, 0.5), (idx("right_shoulder")?, 0.5)],
                "mid_hip" => vec![(idx("left_hip")?, 0.5), (idx("right_hip")?, 0.5)],
                n => vec![(idx(n)?, 1.0)],
            };
        }
        Some(Body25Map { terms })
    }

    pub fn apply(&self, keypoints: &[glam::Vec3]) -> [glam::DVec3; 25] {
        let mut out = [glam::DVec3::ZERO; 25];
        for (o, t) in out.iter_mut().zip(&self.terms) {
            *o = t.iter().map(|&(k, w)| keypoints[k].as_dvec3() * w).sum();
        }
        out
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn reads_body25_and_coco18_and_rejects_bad_files() {
        let dir = std::env::temp_dir().join(format!("hsi-kp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut k = Keypoints2d {
            points: [[0.0; 3]; 25],
        };
        for (i, p) in k.points.iter_mut().enumerate() {
            *p = [i as f64, 2.0 * i as f64, 0.5];
        }
        let p = dir.join("a_keypoints.json");
        k.save(&p).unwrap();
        assert_eq!(Keypoints2d::load(&p).unwrap(), k);
        let coco: Vec<f64> = (0..18).flat_map(|i| [i as f64, 0.0, 1.0]).collect();
        std::fs::write(
            &p,
            json!({"people":[{"pose_keypoints_2d": coco}]}).to_string(),
        )
        .unwrap();
        let c = Keypoints2d::load(&p).unwrap();
        assert_eq!(c.points[9][0], 8.0); // COCO right hip -> BODY_25 right hip
        assert_eq!(c.points[8][2], 0.0); // no mid-hip in COCO
        for (bad, why) in [
            (json!({"people": []}).to_string(), "empty"),
            (
                json!({"people":[{"pose_keypoints_2d":[1,2]}]}).to_string(),
                "2 values",
            ),
            ("{".to_string(), "EOF"),
            (json!({"frames": 1}).to_string(), "people"),
        ] {
            std::fs::write(&p, bad).unwrap();
            let e = Keypoints2d::load(&p).unwrap_err().to_string();
            assert!(e.contains("a_keypoints.json") && e.contains(why), "{e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
