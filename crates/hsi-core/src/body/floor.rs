//! Keeping a retargeted clip's body above the floor.
//!
//! Retargeting copies joint rotations and the pelvis path, not the source body's thickness:
//! Mesh2Motion's `Sleeping` puts the pelvis 7 cm above the floor, which suits its slim
//! mannequin but sinks Anny's back and elbows into it. Raising the whole clip by the deepest
//! penetration fixes that without changing its contacts' timing. Feet are left out: a toe
//! bending through the floor at push-off is a foot-IK matter, and lifting a walk for it would
//! make every stance float.

use super::{BodyModel, BodyOutput, BodyPose, BodyShape};
use crate::error::Result;
use crate::motion::MotionClip;

impl BodyModel {
    /// Raises `clip` so no vertex of `shape` outside the feet goes below `floor_y` in any
    /// frame; returns the lift (0 when nothing penetrates). Clips never move down.
    pub fn lift_clip_above_floor(
        &self,
        shape: &BodyShape,
        clip: &mut MotionClip,
        floor_y: f32,
    ) -> Result<f32> {
        let feet: Vec<bool> = self
            .parts
            .iter()
            .map(|&p| {
                self.part_names
                    .get(p as usize)
                    .is_some_and(|n| n.ends_with("foot"))
            })
            .collect();
        let mut out = BodyOutput::default();
        let mut lowest = f32::INFINITY;
        for p in &clip.poses {
            let pose = BodyPose {
                rotations: p.rotations.map(|q| q.to_scaled_axis()),
                translation: p.root_translation,
            };
            self.pose(shape, &pose, &mut out)?;
            lowest = out
                .vertices
                .iter()
                .zip(&feet)
                .filter(|(_, foot)| !**foot)
                .map(|(v, _)| v.y)
                .fold(lowest, f32::min);
        }
        let lift = (floor_y - lowest).max(0.0);
        if lift > 0.0 && lift.is_finite() {
            for p in &mut clip.poses {
                p.root_translation.y += lift;
            }
        }
        Ok(if lift.is_finite() { lift } else { 0.0 })
    }
}
