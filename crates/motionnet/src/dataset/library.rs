//! The source clips the composer cuts from, by role, with what it needs to know about each
//! (cycle travel and speed). The default pack is `assets/motions/samp_source.json`.

use crate::error::{MotionNetError, Result};
use hsi_core::glam::Vec3;
use hsi_core::motion::MotionClip;

/// A clip and its horizontal root travel over one play (for loops: one cycle).
#[derive(Debug, Clone)]
pub struct SourceClip {
    pub clip: MotionClip,
    pub travel: Vec3,
}

impl SourceClip {
    fn new(clip: MotionClip) -> SourceClip {
        let d = match (clip.poses.first(), clip.poses.last()) {
            (Some(a), Some(b)) => b.root_translation - a.root_translation,
            _ => Vec3::ZERO,
        };
        SourceClip {
            clip,
            travel: Vec3::new(d.x, 0.0, d.z),
        }
    }

    /// Root speed of a loop, m/s.
    pub fn speed_m_s(&self) -> f32 {
        self.travel.length() / self.clip.duration_s().max(1e-3)
    }
}

/// Clips by role. Styles are alternatives the composer draws from (mirrored copies included).
#[derive(Debug, Clone)]
pub struct ClipLibrary {
    pub idle: Vec<SourceClip>,
    pub walk: Vec<SourceClip>,
    pub run: SourceClip,
    pub sit_enter: SourceClip,
    pub sit_idle: Vec<SourceClip>,
    pub sit_exit: SourceClip,
    pub lie: SourceClip,
    /// The lying clip mirrored: the body on its other side.
    pub lie_mirrored: SourceClip,
}

/// Clip names the library needs, by role; `idle*`, `walk*` and `sit_idle`/`sit_talk` give
/// the style alternatives.
pub const REQUIRED_CLIPS: [&str; 6] = ["idle", "walk", "sit_enter", "sit_idle", "sit_exit", "lie"];

impl ClipLibrary {
    /// Sorts `clips` (30 fps, on the composer's skeleton) into roles. `run` is the `sprint`
    /// clip when present (its root travel is recovered; the jog clip's is not), else `jog`.
    pub fn new(clips: &[MotionClip]) -> Result<ClipLibrary> {
        let find = |name: &str| -> Result<SourceClip> {
            let c = clips
                .iter()
                .find(|c| c.name == name)
                .ok_or_else(|| MotionNetError::Library(format!("no `{name}` clip")))?;
            if c.poses.len() < 2 || (c.fps - 30.0).abs() > 1e-3 {
                return Err(MotionNetError::Library(format!(
                    "clip `{name}` needs at least two frames at 30 fps (has {} at {})",
                    c.poses.len(),
                    c.fps
                )));
            }
            Ok(SourceClip::new(c.clone()))
        };
        // The clips among `names` that exist, each with its mirror image.
        let with_mirrors = |names: &[&str]| -> Vec<SourceClip> {
            let mut out = Vec::new();
            for n in names {
                if let Ok(c) = find(n) {
                    out.push(SourceClip::new(c.clip.mirrored()));
                    out.push(c);
                }
            }
            out
        };
        for name in REQUIRED_CLIPS {
            find(name)?;
        }
        let run = find("sprint").or_else(|_| find("jog"))?;
        let walk = with_mirrors(&["walk", "walk_formal"]);
        for w in walk.iter().chain([&run]) {
            if w.speed_m_s() < 0.3 {
                return Err(MotionNetError::Library(format!(
                    "loop `{}` travels {:.2} m/s; the composer needs root motion",
                    w.clip.name,
                    w.speed_m_s()
                )));
            }
        }
        let lie = find("lie")?;
        Ok(ClipLibrary {
            idle: with_mirrors(&["idle", "idle_talk", "idle_listen"]),
            walk,
            run,
            sit_enter: find("sit_enter")?,
            sit_idle: with_mirrors(&["sit_idle", "sit_talk"]),
            sit_exit: find("sit_exit")?,
            lie_mirrored: SourceClip::new(lie.clip.mirrored()),
            lie,
        })
    }

    /// The shipped pack (`assets/motions/samp_source.json`), embedded.
    pub fn shipped() -> Result<ClipLibrary> {
        let clips: Vec<MotionClip> = serde_json::from_str(SHIPPED_PACK)
            .map_err(|e| MotionNetError::Library(format!("samp_source.json: {e}")))?;
        ClipLibrary::new(&clips)
    }
}

/// `assets/motions/samp_source.json`.
pub const SHIPPED_PACK: &str = include_str!("../../../../assets/motions/samp_source.json");
