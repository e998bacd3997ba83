//! The bake pipeline: named stages, each timed, from world triangles to a [`NavMesh`].
//!
//! 1. `rasterize`: walkable-slope marking and conservative voxelisation ([`heightfield`]).
//! 2. `filter`: low obstacles, ledges, low headroom.
//! 3. `compact`: open spans and their links ([`compact`]).
//! 4. `erode`: agent radius.
//! 5. `regions`: island removal and monotone partition ([`regions`]).
//! 6. `contours`: outlines and simplification ([`contour`]).
//! 7. `polymesh`: ear clipping and convex merging ([`polymesh`]).
//! 8. `finalize`: world positions, adjacency, islands, spatial grid ([`crate::NavMesh`]).

pub mod compact;
pub mod contour;
pub mod heightfield;
pub mod polymesh;
pub mod regions;

use crate::config::{NavConfig, VoxelConfig};
use crate::error::NavError;
use crate::navmesh::NavMesh;
use compact::CompactHeightfield;
use glam::Vec3;
use heightfield::{AREA_NULL, AREA_WALKABLE, Heightfield};
use serde::Serialize;
use std::time::Instant;

/// Wall-clock time of one stage.
#[derive(Debug, Clone, Serialize)]
pub struct StageTime {
    pub stage: &'static str,
    pub ms: f64,
}

/// What a bake did and how long each stage took.
#[derive(Debug, Clone, Serialize)]
pub struct BuildReport {
    pub grid_width: usize,
    pub grid_depth: usize,
    pub input_triangles: usize,
    pub walkable_triangles: usize,
    pub solid_spans: usize,
    pub open_spans: usize,
    pub walkable_cells: usize,
    pub regions: usize,
    pub contours: usize,
    pub contours_failed: usize,
    pub polygons: usize,
    pub vertices: usize,
    pub stages: Vec<StageTime>,
    pub total_ms: f64,
}

struct Timer {
    stages: Vec<StageTime>,
    last: Instant,
}

impl Timer {
    fn new() -> Timer {
        Timer {
            stages: Vec::new(),
            last: Instant::now(),
        }
    }
    fn lap(&mut self, stage: &'static str) {
        let now = Instant::now();
        self.stages.push(StageTime {
            stage,
            ms: (now - self.last).as_secs_f64() * 1e3,
        });
        self.last = now;
    }
}

/// Intermediate products kept for debugging and tests (the fine grid baselines read them).
#[derive(Debug, Clone)]
pub struct Intermediates {
    pub voxels: VoxelConfig,
    pub compact: CompactHeightfield,
}

/// Bakes a navigation mesh from world-space triangles (Y up).
pub fn build_navmesh(
    triangles: &[[Vec3; 3]],
    config: &NavConfig,
) -> Result<(NavMesh, BuildReport), NavError> {
    build_navmesh_with_intermediates(triangles, config).map(|(m, r, _)| (m, r))
}

/// [`build_navmesh`], also returning the eroded compact heightfield.
pub fn build_navmesh_with_intermediates(
    triangles: &[[Vec3; 3]],
    config: &NavConfig,
) -> Result<(NavMesh, BuildReport, Intermediates), NavError> {
    let vox = config.voxelize()?;
    if triangles.is_empty() {
        return Err(NavError::EmptyScene);
    }
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    for (i, t) in triangles.iter().enumerate() {
        for p in t {
            if !p.is_finite() {
                return Err(NavError::NonFiniteVertex { triangle: i });
            }
            min = min.min(*p);
            max = max.max(*p);
        }
    }
    let extent = max - min;
    let cells_x = extent.x / vox.cell_size_m;
    let cells_z = extent.z / vox.cell_size_m;
    const MAX_COLUMNS: f32 = 64.0e6;
    if cells_x * cells_z > MAX_COLUMNS || extent.y / vox.cell_height_m > 60000.0 {
        return Err(NavError::GridTooLarge {
            width: cells_x.ceil() as u64,
            depth: cells_z.ceil() as u64,
        });
    }
    // Headroom above the highest floor is open sky.
    let max = max + Vec3::new(0.0, config.agent_height_m, 0.0);

    let mut timer = Timer::new();
    let mut hf = Heightfield::new(min, max, &vox);
    let mut walkable_triangles = 0;
    for t in triangles {
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let len = n.length();
        let walkable = len > 0.0 && n.y / len > vox.walkable_slope_cos;
        walkable_triangles += walkable as usize;
        let area = if walkable { AREA_WALKABLE } else { AREA_NULL };
        hf.rasterize_triangle(*t, area, vox.walkable_climb);
    }
    timer.lap("rasterize");
    hf.filter_low_hanging_obstacles(vox.walkable_climb);
    hf.filter_ledges(vox.walkable_height, vox.walkable_climb);
    hf.filter_low_headroom(vox.walkable_height);
    timer.lap("filter");
    let solid_spans = hf.span_count();
    let mut chf = CompactHeightfield::build(&hf, vox.walkable_height, vox.walkable_climb);
    drop(hf);
    timer.lap("compact");
    chf.erode(vox.walkable_radius);
    timer.lap("erode");
    let regions = regions::build_regions(&mut chf, vox.min_island_cells)?;
    let walkable_cells = chf.walkable_span_count();
    timer.lap("regions");
    if walkable_cells == 0 {
        return Err(NavError::NothingWalkable);
    }
    let contours = contour::build_contours(&chf, &regions, vox.edge_max_error_cells);
    timer.lap("contours");
    let (poly, stats) = polymesh::build_poly_mesh(&contours, vox.max_verts_per_poly);
    timer.lap("polymesh");
    if poly.polys.is_empty() {
        return Err(NavError::NothingWalkable);
    }
    let mesh = NavMesh::from_poly_mesh(&poly, chf.origin, &vox, *config);
    timer.lap("finalize");
    let total_ms = timer.stages.iter().map(|s| s.ms).sum();
    let report = BuildReport {
        grid_width: chf.width,
        grid_depth: chf.depth,
        input_triangles: triangles.len(),
        walkable_triangles,
        solid_spans,
        open_spans: chf.span_count(),
        walkable_cells,
        regions: regions.count as usize,
        contours: contours.len(),
        contours_failed: stats.contours_failed,
        polygons: mesh.poly_count(),
        vertices: mesh.vertices().len(),
        stages: timer.stages,
        total_ms,
    };
    Ok((
        mesh,
        report,
        Intermediates {
            voxels: vox,
            compact: chf,
        },
    ))
}
