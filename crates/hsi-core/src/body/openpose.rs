//! OpenPose BODY_25 keypoints from the body's COCO-17 + 6 foot keypoints: PROX fits to
//! OpenPose detections. Neck and mid-hip, which COCO lacks, are the means of the shoulders
//! and of the hips (PROX gives them no weight anyway).

use glam::Vec3;

pub const BODY25_NAMES: [&str; 25] = [
    "nose",
    "neck",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "mid_hip",
    "right_hip",
    "right_knee",
    "right_ankle",
    "left_hip",
    "left_knee",
    "left_ankle",
    "right_eye",
    "left_eye",
    "right_ear",
    "left_ear",
    "left_big_toe",
    "left_small_toe",
    "left_heel",
    "right_big_toe",
    "right_small_toe",
    "right_heel",
];

/// BODY_25 from keypoints in the body model's order (`BodyModel::keypoint_names`, COCO-17 then
/// big toe, small toe, heel per side, left before right). `None` when a name is missing.
pub fn body25_from_coco(names: &[String], keypoints: &[Vec3]) -> Option<[Vec3; 25]> {
    let get = |n: &str| {
        names
            .iter()
            .position(|x| x == n)
            .and_then(|i| keypoints.get(i).copied())
    };
    let mut out = [Vec3::ZERO; 25];
    for (i, name) in BODY25_NAMES.iter().enumerate() {
        out[i] = match *name {
            "neck" => (get("left_shoulder")? + get("right_shoulder")?) * 0.5,
            "mid_hip" => (get("left_hip")? + get("right_hip")?) * 0.5,
            n => get(n)?,
        };
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_names_and_derives_neck_and_mid_hip() {
        let names: Vec<String> = [
            "nose",
            "left_eye",
            "right_eye",
            "left_ear",
            "right_ear",
            "left_shoulder",
            "right_shoulder",
            "left_elbow",
            "right_elbow",
            "left_wrist",
            "right_wrist",
            "left_hip",
            "right_hip",
            "left_knee",
            "right_knee",
            "left_ankle",
            "right_ankle",
            "left_big_toe",
            "right_big_toe",
            "left_small_toe",
            "right_small_toe",
            "left_heel",
            "right_heel",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let kps: Vec<Vec3> = (0..23).map(|i| Vec3::splat(i as f32)).collect();
        let b = body25_from_coco(&names, &kps).unwrap();
        assert_eq!(b[0], Vec3::splat(0.0));
        assert_eq!(b[1], Vec3::splat(5.5));
        assert_eq!(b[8], Vec3::splat(11.5));
        assert_eq!(b[2], Vec3::splat(6.0));
        assert_eq!(b[24], Vec3::splat(22.0));
        assert!(body25_from_coco(&names[..5], &kps).is_none());
    }
}
