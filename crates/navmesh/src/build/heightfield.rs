//! Stage 1-2: rasterise triangles into a column heightfield and filter its spans.
//!
//! A span is a solid interval of one column `[smin, smax)` in cell-height units; its top is
//! where the agent would stand. Columns are singly linked lists in one pool (no per-column
//! allocation), kept sorted and non-overlapping, as in Recast.

use crate::config::VoxelConfig;
use glam::Vec3;

/// Span area codes.
pub const AREA_NULL: u8 = 0;
pub const AREA_WALKABLE: u8 = 1;

/// Largest span height; the open sky above the top span.
pub const SPAN_MAX: u32 = u16::MAX as u32;
const NONE: u32 = u32::MAX;

#[derive(Debug, Clone, Copy)]
pub struct Span {
    pub smin: u16,
    pub smax: u16,
    pub area: u8,
    pub next: u32,
}

/// Solid voxels of a scene: `width * depth` columns of spans.
#[derive(Debug, Clone)]
pub struct Heightfield {
    pub width: usize,
    pub depth: usize,
    /// World position of the grid's min corner.
    pub origin: Vec3,
    /// Height of the grid's top above `origin.y`, metres.
    pub height_m: f32,
    pub cell_size_m: f32,
    pub cell_height_m: f32,
    heads: Vec<u32>,
    pool: Vec<Span>,
    free: u32,
}

/// A convex polygon being clipped; a triangle cut by two slabs has at most 7 vertices.
#[derive(Clone, Copy)]
struct ClipPoly {
    v: [Vec3; 12],
    n: usize,
}

impl ClipPoly {
    const EMPTY: ClipPoly = ClipPoly {
        v: [Vec3::ZERO; 12],
        n: 0,
    };
    fn push(&mut self, p: Vec3) {
        if self.n < self.v.len() {
            self.v[self.n] = p;
            self.n += 1;
        }
    }
}

/// Splits `poly` by the plane `p[axis] = at` into the part below and the part above.
fn split(poly: &ClipPoly, at: f32, axis: usize) -> (ClipPoly, ClipPoly) {
    let mut below = ClipPoly::EMPTY;
    let mut above = ClipPoly::EMPTY;
    if poly.n == 0 {
        return (below, above);
    }
    let mut delta = [0.0f32; 12];
    for i in 0..poly.n {
        delta[i] = at - poly.v[i][axis];
    }
    let mut b = poly.n - 1;
    for a in 0..poly.n {
        let (da, db) = (delta[a], delta[b]);
        if (da >= 0.0) != (db >= 0.0) {
            let s = db / (db - da);
            let p = poly.v[b] + (poly.v[a] - poly.v[b]) * s;
            below.push(p);
            above.push(p);
            if da > 0.0 {
                below.push(poly.v[a]);
            } else if da < 0.0 {
                above.push(poly.v[a]);
            }
        } else {
            if da >= 0.0 {
                below.push(poly.v[a]);
            }
            if da <= 0.0 {
                above.push(poly.v[a]);
            }
        }
        b = a;
    }
    (below, above)
}

impl Heightfield {
    /// An empty heightfield covering `[min, max]`.
    pub fn new(min: Vec3, max: Vec3, cfg: &VoxelConfig) -> Heightfield {
        let size = max - min;
        let width = ((size.x / cfg.cell_size_m).ceil() as usize).max(1);
        let depth = ((size.z / cfg.cell_size_m).ceil() as usize).max(1);
        Heightfield {
            width,
            depth,
            origin: min,
            height_m: size.y.max(0.0),
            cell_size_m: cfg.cell_size_m,
            cell_height_m: cfg.cell_height_m,
            heads: vec![NONE; width * depth],
            pool: Vec::new(),
            free: NONE,
        }
    }

    pub fn column_count(&self) -> usize {
        self.heads.len()
    }

    pub fn span_count(&self) -> usize {
        let mut n = 0;
        for &h in &self.heads {
            let mut s = h;
            while s != NONE {
                n += 1;
                s = self.pool[s as usize].next;
            }
        }
        n
    }

    /// Spans of column `(x, z)`, bottom to top.
    pub fn column(&self, x: usize, z: usize) -> ColumnIter<'_> {
        ColumnIter {
            hf: self,
            cur: self.heads[x + z * self.width],
        }
    }

    fn alloc(&mut self, span: Span) -> u32 {
        if self.free != NONE {
            let i = self.free;
            self.free = self.pool[i as usize].next;
            self.pool[i as usize] = span;
            i
        } else {
            self.pool.push(span);
            (self.pool.len() - 1) as u32
        }
    }

    fn release(&mut self, i: u32) {
        self.pool[i as usize].next = self.free;
        self.free = i;
    }

    /// Adds a solid interval to a column, merging it with the spans it overlaps. Where the
    /// merged tops are within `merge_climb` cells the walkable flag survives (Recast's rule).
    pub fn add_span(
        &mut self,
        x: usize,
        z: usize,
        smin: u16,
        smax: u16,
        area: u8,
        merge_climb: u32,
    ) {
        let col = x + z * self.width;
        let mut new = Span {
            smin,
            smax,
            area,
            next: NONE,
        };
        let mut prev = NONE;
        let mut cur = self.heads[col];
        while cur != NONE {
            let s = self.pool[cur as usize];
            if s.smin > new.smax {
                break;
            }
            if s.smax < new.smin {
                prev = cur;
                cur = s.next;
                continue;
            }
            new.smin = new.smin.min(s.smin);
            new.smax = new.smax.max(s.smax);
            if (new.smax as i32 - s.smax as i32).unsigned_abs() <= merge_climb {
                new.area = new.area.max(s.area);
            }
            let next = s.next;
            self.release(cur);
            if prev == NONE {
                self.heads[col] = next;
            } else {
                self.pool[prev as usize].next = next;
            }
            cur = next;
        }
        new.next = if prev == NONE {
            self.heads[col]
        } else {
            self.pool[prev as usize].next
        };
        let i = self.alloc(new);
        if prev == NONE {
            self.heads[col] = i;
        } else {
            self.pool[prev as usize].next = i;
        }
    }

    /// Conservatively voxelises one triangle: every cell the triangle crosses gets a span
    /// from its lowest to its highest point inside that cell.
    pub fn rasterize_triangle(&mut self, tri: [Vec3; 3], area: u8, merge_climb: u32) {
        let cs = self.cell_size_m;
        let ics = 1.0 / cs;
        let ich = 1.0 / self.cell_height_m;
        let tmin = tri[0].min(tri[1]).min(tri[2]);
        let tmax = tri[0].max(tri[1]).max(tri[2]);
        let gmax = self.origin
            + Vec3::new(
                self.width as f32 * cs,
                self.height_m,
                self.depth as f32 * cs,
            );
        if tmin.x > gmax.x || tmin.z > gmax.z || tmax.x < self.origin.x || tmax.z < self.origin.z {
            return;
        }
        if tmin.y > gmax.y || tmax.y < self.origin.y {
            return;
        }
        let w = self.width as i64;
        let d = self.depth as i64;
        let z0 = (((tmin.z - self.origin.z) * ics).floor() as i64).clamp(-1, d - 1);
        let z1 = (((tmax.z - self.origin.z) * ics).floor() as i64).clamp(0, d - 1);
        let mut rest = ClipPoly::EMPTY;
        for p in tri {
            rest.push(p);
        }
        for z in z0..=z1 {
            let cell_z = self.origin.z + z as f32 * cs;
            let (row, above) = split(&rest, cell_z + cs, 2);
            rest = above;
            if row.n < 3 || z < 0 {
                continue;
            }
            let mut min_x = row.v[0].x;
            let mut max_x = row.v[0].x;
            for p in &row.v[1..row.n] {
                min_x = min_x.min(p.x);
                max_x = max_x.max(p.x);
            }
            let x0 = ((min_x - self.origin.x) * ics).floor() as i64;
            let x1 = ((max_x - self.origin.x) * ics).floor() as i64;
            if x1 < 0 || x0 >= w {
                continue;
            }
            let (x0, x1) = (x0.clamp(-1, w - 1), x1.clamp(0, w - 1));
            let mut row_rest = row;
            for x in x0..=x1 {
                let cell_x = self.origin.x + x as f32 * cs;
                let (cell, right) = split(&row_rest, cell_x + cs, 0);
                row_rest = right;
                if cell.n < 3 || x < 0 {
                    continue;
                }
                let mut smin = cell.v[0].y;
                let mut smax = cell.v[0].y;
                for p in &cell.v[1..cell.n] {
                    smin = smin.min(p.y);
                    smax = smax.max(p.y);
                }
                smin -= self.origin.y;
                smax -= self.origin.y;
                if smax < 0.0 || smin > self.height_m {
                    continue;
                }
                let smin = smin.max(0.0);
                let smax = smax.min(self.height_m);
                let ismin = ((smin * ich).floor() as u32).min(SPAN_MAX);
                let ismax = ((smax * ich).ceil() as u32).clamp(ismin + 1, SPAN_MAX);
                self.add_span(
                    x as usize,
                    z as usize,
                    ismin as u16,
                    ismax as u16,
                    area,
                    merge_climb,
                );
            }
        }
    }

    /// Walkable for obstacles that a walkable span below can step onto (kerbs, low steps).
    pub fn filter_low_hanging_obstacles(&mut self, climb: u32) {
        for col in 0..self.heads.len() {
            let mut prev_walkable = false;
            let mut prev_area = AREA_NULL;
            let mut prev_top = 0u16;
            let mut cur = self.heads[col];
            while cur != NONE {
                let s = self.pool[cur as usize];
                let walkable = s.area != AREA_NULL;
                if !walkable
                    && prev_walkable
                    && (s.smax as i32 - prev_top as i32).unsigned_abs() <= climb
                {
                    self.pool[cur as usize].area = prev_area;
                }
                prev_walkable = walkable;
                prev_area = s.area;
                prev_top = s.smax;
                cur = s.next;
            }
        }
    }

    /// Unwalkable where a neighbour drops more than `climb` (a ledge), or where the
    /// reachable neighbours differ in height by more than `climb` (too steep across cells).
    pub fn filter_ledges(&mut self, height: u32, climb: u32) {
        let (w, d) = (self.width as i64, self.depth as i64);
        let climb = climb as i64;
        let height = height as i64;
        let mut to_clear = Vec::new();
        for z in 0..d {
            for x in 0..w {
                let mut cur = self.heads[(x + z * w) as usize];
                while cur != NONE {
                    let s = self.pool[cur as usize];
                    let next = s.next;
                    if s.area == AREA_NULL {
                        cur = next;
                        continue;
                    }
                    let bot = s.smax as i64;
                    let top = if next != NONE {
                        self.pool[next as usize].smin as i64
                    } else {
                        SPAN_MAX as i64
                    };
                    let mut min_drop = SPAN_MAX as i64;
                    let mut acc_min = bot;
                    let mut acc_max = bot;
                    for (dx, dz) in [(-1i64, 0i64), (0, 1), (1, 0), (0, -1)] {
                        let (nx, nz) = (x + dx, z + dz);
                        if nx < 0 || nz < 0 || nx >= w || nz >= d {
                            min_drop = min_drop.min(-climb - bot);
                            continue;
                        }
                        let mut ns = self.heads[(nx + nz * w) as usize];
                        // The open space below the neighbour's first span.
                        let nbot = -climb;
                        let ntop = if ns != NONE {
                            self.pool[ns as usize].smin as i64
                        } else {
                            SPAN_MAX as i64
                        };
                        if top.min(ntop) - bot.max(nbot) > height {
                            min_drop = min_drop.min(nbot - bot);
                        }
                        while ns != NONE {
                            let n = self.pool[ns as usize];
                            let nbot = n.smax as i64;
                            let ntop = if n.next != NONE {
                                self.pool[n.next as usize].smin as i64
                            } else {
                                SPAN_MAX as i64
                            };
                            if top.min(ntop) - bot.max(nbot) > height {
                                min_drop = min_drop.min(nbot - bot);
                                if (nbot - bot).abs() <= climb {
                                    acc_min = acc_min.min(nbot);
                                    acc_max = acc_max.max(nbot);
                                }
                            }
                            ns = n.next;
                        }
                    }
                    if min_drop < -climb || acc_max - acc_min > climb {
                        to_clear.push(cur);
                    }
                    cur = next;
                }
            }
        }
        for i in to_clear {
            self.pool[i as usize].area = AREA_NULL;
        }
    }

    /// Unwalkable where the gap to the span above is lower than the agent.
    pub fn filter_low_headroom(&mut self, height: u32) {
        for col in 0..self.heads.len() {
            let mut cur = self.heads[col];
            while cur != NONE {
                let s = self.pool[cur as usize];
                let top = if s.next != NONE {
                    self.pool[s.next as usize].smin as u32
                } else {
                    SPAN_MAX
                };
                if top.saturating_sub(s.smax as u32) < height {
                    self.pool[cur as usize].area = AREA_NULL;
                }
                cur = s.next;
            }
        }
    }
}

pub struct ColumnIter<'a> {
    hf: &'a Heightfield,
    cur: u32,
}

impl Iterator for ColumnIter<'_> {
    type Item = Span;
    fn next(&mut self) -> Option<Span> {
        if self.cur == NONE {
            return None;
        }
        let s = self.hf.pool[self.cur as usize];
        self.cur = s.next;
        Some(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::NavConfig;

    fn cfg() -> VoxelConfig {
        NavConfig {
            cell_size_m: 0.1,
            cell_height_m: 0.1,
            ..NavConfig::default()
        }
        .voxelize()
        .unwrap()
    }

    #[test]
    fn flat_quad_fills_every_covered_column_once() {
        let c = cfg();
        let mut hf = Heightfield::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 2.0, 1.0), &c);
        assert_eq!((hf.width, hf.depth), (10, 10));
        let y = 0.25;
        let a = Vec3::new(0.0, y, 0.0);
        let b = Vec3::new(1.0, y, 0.0);
        let cc = Vec3::new(1.0, y, 1.0);
        let d = Vec3::new(0.0, y, 1.0);
        hf.rasterize_triangle([a, b, cc], AREA_WALKABLE, 1);
        hf.rasterize_triangle([a, cc, d], AREA_WALKABLE, 1);
        for z in 0..10 {
            for x in 0..10 {
                let spans: Vec<Span> = hf.column(x, z).collect();
                assert_eq!(spans.len(), 1, "column {x},{z}");
                assert_eq!((spans[0].smin, spans[0].smax), (2, 3));
                assert_eq!(spans[0].area, AREA_WALKABLE);
            }
        }
    }

    #[test]
    fn overlapping_spans_merge_and_keep_walkable_within_climb() {
        let c = cfg();
        let mut hf = Heightfield::new(Vec3::ZERO, Vec3::new(1.0, 5.0, 1.0), &c);
        hf.add_span(0, 0, 0, 10, AREA_NULL, 1);
        hf.add_span(0, 0, 20, 30, AREA_WALKABLE, 1);
        hf.add_span(0, 0, 5, 11, AREA_WALKABLE, 1);
        let spans: Vec<(u16, u16, u8)> =
            hf.column(0, 0).map(|s| (s.smin, s.smax, s.area)).collect();
        assert_eq!(spans, vec![(0, 11, AREA_WALKABLE), (20, 30, AREA_WALKABLE)]);
        hf.add_span(0, 0, 9, 25, AREA_NULL, 1);
        let spans: Vec<(u16, u16, u8)> =
            hf.column(0, 0).map(|s| (s.smin, s.smax, s.area)).collect();
        assert_eq!(spans, vec![(0, 30, AREA_WALKABLE)]);
    }

    #[test]
    fn low_headroom_and_ledges_are_filtered() {
        let c = cfg();
        let mut hf = Heightfield::new(Vec3::ZERO, Vec3::new(0.5, 5.0, 0.5), &c);
        for z in 0..5 {
            for x in 0..5 {
                hf.add_span(x, z, 0, 1, AREA_WALKABLE, 1);
            }
        }
        // A slab 1 m above column (2,2): 0.9 m headroom < 1.8 m.
        hf.add_span(2, 2, 10, 11, AREA_NULL, 1);
        hf.filter_low_headroom(c.walkable_height);
        assert_eq!(hf.column(2, 2).next().unwrap().area, AREA_NULL);
        assert_eq!(hf.column(1, 2).next().unwrap().area, AREA_WALKABLE);
        hf.filter_ledges(c.walkable_height, c.walkable_climb);
        // Border columns drop off the grid: ledges.
        assert_eq!(hf.column(0, 2).next().unwrap().area, AREA_NULL);
        assert_eq!(hf.column(1, 1).next().unwrap().area, AREA_WALKABLE);
    }
}
