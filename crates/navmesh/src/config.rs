//! The one build configuration, in world units, and its conversion to voxels.
//!
//! Every stage reads [`VoxelConfig`]; nothing else converts metres to cells, so a
//! rounding rule lives in exactly one place (Recast's: height and radius round up, climb down).

use serde::{Deserialize, Serialize};

/// How a navigation mesh is baked, in metres and degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavConfig {
    /// Radius of the agent's cylinder; walkable area keeps this much from walls.
    pub agent_radius_m: f32,
    /// Height of the agent's cylinder; spans with less headroom are not walkable.
    pub agent_height_m: f32,
    /// Largest step the agent climbs (stairs, thresholds).
    pub max_climb_m: f32,
    /// Steepest walkable slope, in degrees from horizontal.
    pub max_slope_deg: f32,
    /// Horizontal voxel size (x and z).
    pub cell_size_m: f32,
    /// Vertical voxel size.
    pub cell_height_m: f32,
    /// Walkable islands smaller than this (square metres) are dropped (table tops, sills).
    pub min_island_area_m2: f32,
    /// How far a simplified wall edge may stray from the voxel outline, in cells.
    pub edge_max_error_cells: f32,
    /// Most vertices in one convex polygon (3..=6).
    pub max_verts_per_poly: usize,
}

impl Default for NavConfig {
    /// The agent of the product: 0.3 m radius, 1.8 m tall, 0.3 m climb, 45 degree slopes,
    /// on a 5 cm grid.
    fn default() -> Self {
        NavConfig {
            agent_radius_m: 0.3,
            agent_height_m: 1.8,
            max_climb_m: 0.3,
            max_slope_deg: 45.0,
            cell_size_m: 0.05,
            cell_height_m: 0.05,
            min_island_area_m2: 0.25,
            edge_max_error_cells: 1.3,
            max_verts_per_poly: 6,
        }
    }
}

/// A configuration that cannot be baked, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{field} must be a finite number, got {value}")]
    NotFinite { field: &'static str, value: f32 },
    #[error("{field} must be > 0, got {value}")]
    NotPositive { field: &'static str, value: f32 },
    #[error("max_slope_deg must be in [0, 90), got {0}")]
    Slope(f32),
    #[error("max_verts_per_poly must be in 3..=6, got {0}")]
    VertsPerPoly(usize),
    #[error(
        "agent_height_m {height_m} is only {cells} cells of {cell_height_m} m; need at least 3 \
         (lower cell_height_m)"
    )]
    TooShort {
        height_m: f32,
        cell_height_m: f32,
        cells: u32,
    },
    #[error("max_climb_m {climb_m} must be below agent_height_m {height_m}")]
    ClimbAboveHeight { climb_m: f32, height_m: f32 },
    #[error("{field} is {cells} cells; at most {max} supported (use larger cells)")]
    TooManyCells {
        field: &'static str,
        cells: u32,
        max: u32,
    },
}

/// [`NavConfig`] in voxel units, the only form the build stages read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoxelConfig {
    pub cell_size_m: f32,
    pub cell_height_m: f32,
    /// Headroom in cells (rounded up).
    pub walkable_height: u32,
    /// Climb in cells (rounded down).
    pub walkable_climb: u32,
    /// Erosion radius in cells (rounded up).
    pub walkable_radius: u32,
    /// cos(max slope): a triangle is walkable when its unit normal's y exceeds this.
    pub walkable_slope_cos: f32,
    pub min_island_cells: u32,
    pub edge_max_error_cells: f32,
    pub max_verts_per_poly: usize,
}

impl NavConfig {
    /// Checks every field and converts to voxels.
    pub fn voxelize(&self) -> Result<VoxelConfig, ConfigError> {
        let fields = [
            ("agent_radius_m", self.agent_radius_m),
            ("agent_height_m", self.agent_height_m),
            ("max_climb_m", self.max_climb_m),
            ("max_slope_deg", self.max_slope_deg),
            ("cell_size_m", self.cell_size_m),
            ("cell_height_m", self.cell_height_m),
            ("min_island_area_m2", self.min_island_area_m2),
            ("edge_max_error_cells", self.edge_max_error_cells),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(ConfigError::NotFinite { field, value });
            }
        }
        for (field, value) in [
            ("agent_height_m", self.agent_height_m),
            ("cell_size_m", self.cell_size_m),
            ("cell_height_m", self.cell_height_m),
        ] {
            if value <= 0.0 {
                return Err(ConfigError::NotPositive { field, value });
            }
        }
        for (field, value) in [
            ("agent_radius_m", self.agent_radius_m),
            ("max_climb_m", self.max_climb_m),
            ("min_island_area_m2", self.min_island_area_m2),
            ("edge_max_error_cells", self.edge_max_error_cells),
        ] {
            if value < 0.0 {
                return Err(ConfigError::NotPositive { field, value });
            }
        }
        if !(0.0..90.0).contains(&self.max_slope_deg) {
            return Err(ConfigError::Slope(self.max_slope_deg));
        }
        if !(3..=6).contains(&self.max_verts_per_poly) {
            return Err(ConfigError::VertsPerPoly(self.max_verts_per_poly));
        }
        if self.max_climb_m >= self.agent_height_m {
            return Err(ConfigError::ClimbAboveHeight {
                climb_m: self.max_climb_m,
                height_m: self.agent_height_m,
            });
        }
        let walkable_height = (self.agent_height_m / self.cell_height_m).ceil() as u32;
        if walkable_height < 3 {
            return Err(ConfigError::TooShort {
                height_m: self.agent_height_m,
                cell_height_m: self.cell_height_m,
                cells: walkable_height,
            });
        }
        let walkable_climb = (self.max_climb_m / self.cell_height_m).floor() as u32;
        let walkable_radius = (self.agent_radius_m / self.cell_size_m).ceil() as u32;
        // Erosion distances are stored as u8 in half-cell units.
        if walkable_radius > 120 {
            return Err(ConfigError::TooManyCells {
                field: "agent_radius_m / cell_size_m",
                cells: walkable_radius,
                max: 120,
            });
        }
        if walkable_height > 1000 {
            return Err(ConfigError::TooManyCells {
                field: "agent_height_m / cell_height_m",
                cells: walkable_height,
                max: 1000,
            });
        }
        let cell_area = self.cell_size_m * self.cell_size_m;
        Ok(VoxelConfig {
            cell_size_m: self.cell_size_m,
            cell_height_m: self.cell_height_m,
            walkable_height,
            walkable_climb,
            walkable_radius,
            walkable_slope_cos: self.max_slope_deg.to_radians().cos(),
            min_island_cells: (self.min_island_area_m2 / cell_area).round() as u32,
            edge_max_error_cells: self.edge_max_error_cells,
            max_verts_per_poly: self.max_verts_per_poly,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_agent_in_cells() {
        let v = NavConfig::default().voxelize().unwrap();
        assert_eq!(v.walkable_height, 36);
        assert_eq!(v.walkable_climb, 6);
        assert_eq!(v.walkable_radius, 6);
        assert!((v.walkable_slope_cos - 0.70710677).abs() < 1e-6);
        assert_eq!(v.min_island_cells, 100);
    }

    #[test]
    fn rejects_bad_configs_with_reasons() {
        let base = NavConfig::default();
        let cases = [
            NavConfig {
                cell_size_m: 0.0,
                ..base
            },
            NavConfig {
                cell_height_m: f32::NAN,
                ..base
            },
            NavConfig {
                agent_radius_m: -0.1,
                ..base
            },
            NavConfig {
                max_slope_deg: 90.0,
                ..base
            },
            NavConfig {
                max_verts_per_poly: 7,
                ..base
            },
            NavConfig {
                max_climb_m: 2.0,
                ..base
            },
            NavConfig {
                agent_height_m: 0.1,
                ..base
            },
        ];
        for cfg in cases {
            let err = cfg.voxelize().unwrap_err();
            assert!(!err.to_string().is_empty());
        }
    }
}
