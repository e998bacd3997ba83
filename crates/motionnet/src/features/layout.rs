//! SAMP's feature layout, defined once: every offset the codec, the dataset export, the
//! metadata JSON and the Python loader use comes from here
//! (`../shared/reference/samp-nsm.md` §1(c)).

use hsi_core::skeleton::JOINT_COUNT;

/// Trajectory keys: 6 past, the pivot, 6 future, 1/6 s apart (-1 s .. +1 s).
pub const KEYS: usize = 13;
/// Index of the pivot (current frame) among the keys.
pub const PIVOT_KEY: usize = 6;
/// Frames between keys at 30 fps.
pub const KEY_STEP_FRAMES: usize = 5;
/// Frames a state looks back and ahead (1 s at 30 fps).
pub const WINDOW_FRAMES: usize = PIVOT_KEY * KEY_STEP_FRAMES;
/// Styles and goal actions, in this order.
pub const ACTIONS: [&str; 5] = ["idle", "walk", "run", "sit", "liedown"];
pub const ACTION_COUNT: usize = 5;
/// Contact labels, in SAMP's order (canonical joint indices: `skeleton::CONTACT_JOINTS`).
pub const CONTACTS: [&str; 5] = [
    "pelvis",
    "right_wrist",
    "left_wrist",
    "right_ankle",
    "left_ankle",
];

/// Per joint: position 3, forward axis 3, up axis 3, velocity 3.
pub const JOINT_FEATURES: usize = 12;
pub const POSE_OFFSET: usize = 0;
pub const INVERSE_POSE_OFFSET: usize = POSE_OFFSET + JOINT_COUNT * JOINT_FEATURES;
/// Per key: root position xz 2, root direction xz 2, style 5.
pub const TRAJECTORY_KEY_FEATURES: usize = 4 + ACTION_COUNT;
pub const TRAJECTORY_OFFSET: usize = INVERSE_POSE_OFFSET + JOINT_COUNT * 3;
pub const CONTACT_OFFSET: usize = TRAJECTORY_OFFSET + KEYS * TRAJECTORY_KEY_FEATURES;
pub const INVERSE_TRAJECTORY_OFFSET: usize = CONTACT_OFFSET + CONTACTS.len();
/// Per key: goal position 3, goal forward 3, action 5.
pub const GOAL_KEY_FEATURES: usize = 6 + ACTION_COUNT;
pub const GOAL_OFFSET: usize = INVERSE_TRAJECTORY_OFFSET + KEYS * 4;
/// Size of MotionNet's state X (and output Y).
pub const STATE_DIM: usize = GOAL_OFFSET + KEYS * GOAL_KEY_FEATURES;

/// Interaction cuboid: cells per axis and features per cell (centre relative to the root 3,
/// occupancy 1).
pub const VOXEL_CELLS: usize = 8;
pub const VOXEL_CELL_FEATURES: usize = 4;
pub const VOXEL_DIM: usize = VOXEL_CELLS * VOXEL_CELLS * VOXEL_CELLS * VOXEL_CELL_FEATURES;
/// GoalNet's output: pelvis target position 3 and forward 3, in the object frame.
pub const GOAL_NET_OUTPUT_DIM: usize = 6;

/// One named block of the state, for metadata and loaders.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Section {
    pub name: &'static str,
    pub offset: usize,
    pub len: usize,
    /// What one repeated group holds (e.g. per joint, per key).
    pub group: &'static str,
}

/// The state's sections in order; they tile `0..STATE_DIM`.
pub const SECTIONS: [Section; 6] = [
    Section {
        name: "pose",
        offset: POSE_OFFSET,
        len: JOINT_COUNT * JOINT_FEATURES,
        group: "per joint (canonical order): position xyz, forward axis xyz, up axis xyz, velocity xyz; current root frame",
    },
    Section {
        name: "inverse_pose",
        offset: INVERSE_POSE_OFFSET,
        len: JOINT_COUNT * 3,
        group: "per joint: position xyz in the root frame of the last trajectory key (+1 s)",
    },
    Section {
        name: "trajectory",
        offset: TRAJECTORY_OFFSET,
        len: KEYS * TRAJECTORY_KEY_FEATURES,
        group: "per key (-1 s .. +1 s): root position xz, root direction xz, style idle walk run sit liedown; current root frame",
    },
    Section {
        name: "contacts",
        offset: CONTACT_OFFSET,
        len: CONTACTS.len(),
        group: "pelvis right_wrist left_wrist right_ankle left_ankle at the pivot",
    },
    Section {
        name: "inverse_trajectory",
        offset: INVERSE_TRAJECTORY_OFFSET,
        len: KEYS * 4,
        group: "per key: root position xz, root direction xz in the pivot goal's frame",
    },
    Section {
        name: "goal",
        offset: GOAL_OFFSET,
        len: KEYS * GOAL_KEY_FEATURES,
        group: "per key: goal position xyz, goal forward xyz, action idle walk run sit liedown; current root frame",
    },
];

/// Per-dimension names (`pose.pelvis.position.x`, `trajectory.k06.style.sit`, ...), as SAMP's
/// `InputLabels.txt`.
pub fn state_labels() -> Vec<String> {
    use hsi_core::skeleton::JOINT_NAMES;
    let xyz = ["x", "y", "z"];
    let mut out = Vec::with_capacity(STATE_DIM);
    for j in JOINT_NAMES {
        for part in ["position", "forward", "up", "velocity"] {
            for a in xyz {
                out.push(format!("pose.{j}.{part}.{a}"));
            }
        }
    }
    for j in JOINT_NAMES {
        for a in xyz {
            out.push(format!("inverse_pose.{j}.{a}"));
        }
    }
    for k in 0..KEYS {
        for f in ["position.x", "position.z", "direction.x", "direction.z"] {
            out.push(format!("trajectory.k{k:02}.{f}"));
        }
        for a in ACTIONS {
            out.push(format!("trajectory.k{k:02}.style.{a}"));
        }
    }
    for c in CONTACTS {
        out.push(format!("contacts.{c}"));
    }
    for k in 0..KEYS {
        for f in ["position.x", "position.z", "direction.x", "direction.z"] {
            out.push(format!("inverse_trajectory.k{k:02}.{f}"));
        }
    }
    for k in 0..KEYS {
        for p in ["position", "forward"] {
            for a in xyz {
                out.push(format!("goal.k{k:02}.{p}.{a}"));
            }
        }
        for a in ACTIONS {
            out.push(format!("goal.k{k:02}.action.{a}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_is_samps() {
        // Offsets of samp-nsm.md §1(c): 0, 264, 330, 447, 452, 504; 647 in all.
        assert_eq!(
            [INVERSE_POSE_OFFSET, TRAJECTORY_OFFSET, CONTACT_OFFSET],
            [264, 330, 447]
        );
        assert_eq!([INVERSE_TRAJECTORY_OFFSET, GOAL_OFFSET], [452, 504]);
        assert_eq!(STATE_DIM, 647);
        assert_eq!(VOXEL_DIM, 2048);
        let mut end = 0;
        for s in SECTIONS {
            assert_eq!(s.offset, end, "{}", s.name);
            end += s.len;
        }
        assert_eq!(end, STATE_DIM);
        let labels = state_labels();
        assert_eq!(labels.len(), STATE_DIM);
        assert_eq!(labels[CONTACT_OFFSET], "contacts.pelvis");
        assert_eq!(
            labels[GOAL_OFFSET - 1],
            "inverse_trajectory.k12.direction.z"
        );
    }
}
