//! SAMP's time series: 61 samples at 1/30 s from -1 s to +1 s around the pivot (sample 30),
//! each with the root (floor position, facing), the style, the goal (position, forward) and
//! the goal's action. Every fifth sample is one of MotionNet's 13 keys.

use crate::features::layout::{ACTION_COUNT, KEY_STEP_FRAMES, KEYS, PIVOT_KEY};
use hsi_core::glam::Vec3;

pub const SAMPLES: usize = (KEYS - 1) * KEY_STEP_FRAMES + 1;
pub const PIVOT: usize = PIVOT_KEY * KEY_STEP_FRAMES;

/// One sample of the series (world space).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Root on the floor and its horizontal unit facing.
    pub root_position: Vec3,
    pub root_forward: Vec3,
    pub style: [f32; ACTION_COUNT],
    pub goal_position: Vec3,
    pub goal_forward: Vec3,
    pub action: [f32; ACTION_COUNT],
}

#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub samples: [Sample; SAMPLES],
}

impl Series {
    /// Standing still at `root` with `style` everywhere, the goal where the root is.
    pub fn still(root_position: Vec3, root_forward: Vec3, style: [f32; ACTION_COUNT]) -> Series {
        let s = Sample {
            root_position,
            root_forward,
            style,
            goal_position: root_position,
            goal_forward: root_forward,
            action: style,
        };
        Series {
            samples: [s; SAMPLES],
        }
    }

    /// The sample of key `k`.
    pub fn key(&self, k: usize) -> &Sample {
        &self.samples[k * KEY_STEP_FRAMES]
    }

    /// Moves the past one sample back in time (samples 0..pivot take their successor's).
    pub fn shift_past(&mut self) {
        self.samples.copy_within(1..=PIVOT, 0);
    }

    /// Fills the samples between future keys by linear interpolation (facing renormalised).
    pub fn interpolate_future(&mut self) {
        for k in PIVOT_KEY..KEYS - 1 {
            let (a, b) = (k * KEY_STEP_FRAMES, (k + 1) * KEY_STEP_FRAMES);
            let (sa, sb) = (self.samples[a], self.samples[b]);
            for s in a + 1..b {
                let t = (s - a) as f32 / KEY_STEP_FRAMES as f32;
                let o = &mut self.samples[s];
                o.root_position = sa.root_position.lerp(sb.root_position, t);
                o.root_forward = sa
                    .root_forward
                    .lerp(sb.root_forward, t)
                    .normalize_or(sa.root_forward);
                for i in 0..ACTION_COUNT {
                    o.style[i] = sa.style[i] + (sb.style[i] - sa.style[i]) * t;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shift_moves_the_past_and_keeps_the_pivot() {
        let mut s = Series::still(Vec3::ZERO, Vec3::Z, [1.0, 0.0, 0.0, 0.0, 0.0]);
        for (i, x) in s.samples.iter_mut().enumerate() {
            x.root_position.x = i as f32;
        }
        s.shift_past();
        assert_eq!(s.samples[0].root_position.x, 1.0);
        assert_eq!(s.samples[PIVOT - 1].root_position.x, PIVOT as f32);
        assert_eq!(s.samples[PIVOT].root_position.x, PIVOT as f32);
        assert_eq!(s.samples[SAMPLES - 1].root_position.x, (SAMPLES - 1) as f32);
    }

    #[test]
    fn interpolation_is_linear_between_keys() {
        let mut s = Series::still(Vec3::ZERO, Vec3::Z, [0.0; ACTION_COUNT]);
        s.samples[35].root_position = Vec3::new(5.0, 0.0, 0.0);
        s.samples[35].style[1] = 1.0;
        s.interpolate_future();
        assert!((s.samples[32].root_position.x - 2.0).abs() < 1e-6);
        assert!((s.samples[33].style[1] - 0.6).abs() < 1e-6);
        assert_eq!(SAMPLES, 61);
        assert_eq!(PIVOT, 30);
    }
}
