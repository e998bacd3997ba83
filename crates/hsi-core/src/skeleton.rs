//! The canonical 22-joint skeleton (SMPL-X body order, as SAMP uses it) shared by the body
//! model, motion clips, the controllers and the physics humanoid mapping.

/// Joints in order; index = joint id.
pub const JOINT_NAMES: [&str; 22] = [
    "pelvis",
    "left_hip",
    "left_knee",
    "left_ankle",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_ankle",
    "right_foot",
    "spine1",
    "spine2",
    "spine3",
    "left_collar",
    "left_shoulder",
    "left_elbow",
    "left_wrist",
    "neck",
    "head",
    "right_collar",
    "right_shoulder",
    "right_elbow",
    "right_wrist",
];

/// Parent of each joint (`-1` for the pelvis); parents always come first.
pub const PARENTS: [i8; 22] = [
    -1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 12, 13, 14, 11, 16, 11, 18, 19, 20,
];

pub const JOINT_COUNT: usize = 22;

/// Joints whose contacts SAMP labels.
pub const CONTACT_JOINTS: [usize; 5] = [0, 21, 15, 7, 3];

/// The index of a joint by name.
pub fn joint_index(name: &str) -> Option<usize> {
    JOINT_NAMES.iter().position(|&n| n == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_come_first_and_names_are_unique() {
        for (j, &p) in PARENTS.iter().enumerate() {
            assert!(p < j as i8);
        }
        assert_eq!(PARENTS.iter().filter(|&&p| p < 0).count(), 1);
        for (i, a) in JOINT_NAMES.iter().enumerate() {
            assert_eq!(joint_index(a), Some(i));
        }
    }
}
