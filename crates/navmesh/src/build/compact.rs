//! Stage 3-4: the open space above walkable spans, its 4-neighbour links, and erosion by
//! the agent radius.
//!
//! Directions follow Recast: 0 = -x, 1 = +z, 2 = +x, 3 = -z; rotating `dir + 1` turns
//! clockwise seen from above.

use super::heightfield::{AREA_NULL, Heightfield, SPAN_MAX};
use glam::Vec3;

pub const NOT_CONNECTED: u8 = 0xff;
pub const DIR_X: [i32; 4] = [-1, 0, 1, 0];
pub const DIR_Z: [i32; 4] = [0, 1, 0, -1];

/// One walkable floor cell: standing height `y` and `h` cells of headroom.
#[derive(Debug, Clone, Copy)]
pub struct OpenSpan {
    pub y: u16,
    pub h: u16,
    /// Per direction, the neighbour's index within its column, or [`NOT_CONNECTED`].
    pub con: [u8; 4],
}

/// Columns of walkable floor cells and their links: what regions and contours read.
#[derive(Debug, Clone)]
pub struct CompactHeightfield {
    pub width: usize,
    pub depth: usize,
    pub origin: Vec3,
    pub cell_size_m: f32,
    pub cell_height_m: f32,
    /// Per column, `(first span index, count)`.
    pub cells: Vec<(u32, u8)>,
    pub spans: Vec<OpenSpan>,
    pub areas: Vec<u8>,
}

impl CompactHeightfield {
    /// Builds the open spans over every walkable solid span and links neighbours that the
    /// agent can step between (height difference <= climb, shared headroom >= height).
    pub fn build(
        hf: &Heightfield,
        walkable_height: u32,
        walkable_climb: u32,
    ) -> CompactHeightfield {
        let (w, d) = (hf.width, hf.depth);
        let mut cells = vec![(0u32, 0u8); w * d];
        let mut spans = Vec::new();
        let mut areas = Vec::new();
        for z in 0..d {
            for x in 0..w {
                let first = spans.len() as u32;
                let mut count = 0u32;
                let mut it = hf.column(x, z).peekable();
                while let Some(s) = it.next() {
                    let top = it.peek().map_or(SPAN_MAX, |n| n.smin as u32);
                    if s.area == AREA_NULL || count >= 254 {
                        continue;
                    }
                    let y = s.smax as u32;
                    spans.push(OpenSpan {
                        y: y as u16,
                        h: (top - y).min(SPAN_MAX) as u16,
                        con: [NOT_CONNECTED; 4],
                    });
                    areas.push(s.area);
                    count += 1;
                }
                cells[x + z * w] = (first, count as u8);
            }
        }
        let mut chf = CompactHeightfield {
            width: w,
            depth: d,
            origin: hf.origin,
            cell_size_m: hf.cell_size_m,
            cell_height_m: hf.cell_height_m,
            cells,
            spans,
            areas,
        };
        chf.link(walkable_height, walkable_climb);
        chf
    }

    fn link(&mut self, walkable_height: u32, walkable_climb: u32) {
        let (w, d) = (self.width as i32, self.depth as i32);
        for z in 0..d {
            for x in 0..w {
                let (first, count) = self.cells[(x + z * w) as usize];
                for i in first..first + count as u32 {
                    let s = self.spans[i as usize];
                    for dir in 0..4 {
                        let (nx, nz) = (x + DIR_X[dir], z + DIR_Z[dir]);
                        if nx < 0 || nz < 0 || nx >= w || nz >= d {
                            continue;
                        }
                        let (nfirst, ncount) = self.cells[(nx + nz * w) as usize];
                        for k in 0..ncount as u32 {
                            let n = self.spans[(nfirst + k) as usize];
                            let bot = s.y.max(n.y) as i32;
                            let top = (s.y as i32 + s.h as i32).min(n.y as i32 + n.h as i32);
                            if top - bot >= walkable_height as i32
                                && (n.y as i32 - s.y as i32).unsigned_abs() <= walkable_climb
                            {
                                self.spans[i as usize].con[dir] = k as u8;
                                break;
                            }
                        }
                    }
                }
            }
        }
    }

    pub fn span_count(&self) -> usize {
        self.spans.len()
    }

    /// Index of the neighbour of span `i` (in column `x, z`) in direction `dir`.
    #[inline]
    pub fn neighbour(&self, x: usize, z: usize, i: usize, dir: usize) -> Option<usize> {
        let c = self.spans[i].con[dir];
        if c == NOT_CONNECTED {
            return None;
        }
        let nx = (x as i32 + DIR_X[dir]) as usize;
        let nz = (z as i32 + DIR_Z[dir]) as usize;
        Some(self.cells[nx + nz * self.width].0 as usize + c as usize)
    }

    /// World position of the floor of span `i` in column `(x, z)`, at the cell centre.
    pub fn span_center(&self, x: usize, z: usize, i: usize) -> Vec3 {
        self.origin
            + Vec3::new(
                (x as f32 + 0.5) * self.cell_size_m,
                self.spans[i].y as f32 * self.cell_height_m,
                (z as f32 + 0.5) * self.cell_size_m,
            )
    }

    /// Clears floor cells closer than `radius` cells to a wall or drop, using a two-pass
    /// chamfer distance (2 per straight step, 3 per diagonal, so units are half cells).
    pub fn erode(&mut self, radius: u32) {
        let (w, d) = (self.width, self.depth);
        let n = self.spans.len();
        let mut dist = vec![u8::MAX; n];
        for z in 0..d {
            for x in 0..w {
                let (first, count) = self.cells[x + z * w];
                for i in first as usize..first as usize + count as usize {
                    if self.areas[i] == AREA_NULL {
                        dist[i] = 0;
                        continue;
                    }
                    let linked = (0..4)
                        .filter(|&dir| {
                            self.neighbour(x, z, i, dir)
                                .is_some_and(|ni| self.areas[ni] != AREA_NULL)
                        })
                        .count();
                    if linked != 4 {
                        dist[i] = 0;
                    }
                }
            }
        }
        let relax = |dist: &mut [u8], i: usize, j: usize, cost: u8| {
            let v = dist[j].saturating_add(cost);
            if v < dist[i] {
                dist[i] = v;
            }
        };
        // Forward pass over -x and -z neighbours, backward over +x and +z, each with the
        // diagonal reached by turning once.
        let cells: Vec<(usize, usize)> = (0..d).flat_map(|z| (0..w).map(move |x| (x, z))).collect();
        for (order, steps) in [
            (cells.iter().collect::<Vec<_>>(), [(0usize, 3usize), (3, 2)]),
            (cells.iter().rev().collect(), [(2, 1), (1, 0)]),
        ] {
            for &(x, z) in order {
                let (first, count) = self.cells[x + z * w];
                for i in first as usize..first as usize + count as usize {
                    for (dir, diag) in steps {
                        if let Some(a) = self.neighbour(x, z, i, dir) {
                            relax(&mut dist, i, a, 2);
                            let ax = (x as i32 + DIR_X[dir]) as usize;
                            let az = (z as i32 + DIR_Z[dir]) as usize;
                            if let Some(b) = self.neighbour(ax, az, a, diag) {
                                relax(&mut dist, i, b, 3);
                            }
                        }
                    }
                }
            }
        }
        let threshold = (radius * 2).min(255) as u8;
        for (i, &dv) in dist.iter().enumerate() {
            if dv < threshold {
                self.areas[i] = AREA_NULL;
            }
        }
    }

    pub fn walkable_span_count(&self) -> usize {
        self.areas.iter().filter(|&&a| a != AREA_NULL).count()
    }
}

#[cfg(test)]
mod tests {
    use super::super::heightfield::AREA_WALKABLE;
    use super::*;
    use crate::config::NavConfig;

    #[test]
    fn erosion_keeps_cells_at_least_radius_from_the_border() {
        let cfg = NavConfig {
            cell_size_m: 0.1,
            cell_height_m: 0.1,
            agent_radius_m: 0.3,
            ..NavConfig::default()
        }
        .voxelize()
        .unwrap();
        let mut hf = Heightfield::new(Vec3::ZERO, Vec3::new(2.0, 3.0, 2.0), &cfg);
        for z in 0..20 {
            for x in 0..20 {
                hf.add_span(x, z, 0, 1, AREA_WALKABLE, 1);
            }
        }
        let mut chf = CompactHeightfield::build(&hf, cfg.walkable_height, cfg.walkable_climb);
        assert_eq!(chf.walkable_span_count(), 400);
        chf.erode(cfg.walkable_radius);
        // Border cells have distance 0; a cell k cells in has 2k; keep 2k >= 6: k >= 3.
        for z in 0..20 {
            for x in 0..20 {
                let k = x.min(z).min(19 - x).min(19 - z);
                let (first, _) = chf.cells[x + z * 20];
                let walkable = chf.areas[first as usize] != AREA_NULL;
                assert_eq!(walkable, k >= 3, "cell {x},{z}");
            }
        }
    }
}
