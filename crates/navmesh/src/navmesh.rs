//! The baked, immutable navigation mesh: convex polygons, their neighbours across shared
//! edges, connected islands, and a bucket grid for point lookups.

use crate::build::polymesh::PolyMesh;
use crate::config::{NavConfig, VoxelConfig};
use glam::Vec3;
use std::collections::HashMap;

/// A polygon of a [`NavMesh`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PolyId(pub u32);

/// No neighbour across this edge (a wall or drop).
pub const NO_POLY: u32 = u32::MAX;

/// Convex walkable polygons (counter-clockwise in x-z, `area2 > 0`), edge `k` running from
/// vertex `k` to `k + 1`.
#[derive(Debug, Clone)]
pub struct NavMesh {
    pub(crate) config: NavConfig,
    pub(crate) verts: Vec<Vec3>,
    /// `poly_start[p]..poly_start[p + 1]` indexes `indices` and `neighbours`.
    pub(crate) poly_start: Vec<u32>,
    pub(crate) indices: Vec<u32>,
    pub(crate) neighbours: Vec<u32>,
    // Derived on build and load.
    pub(crate) centroids: Vec<Vec3>,
    pub(crate) poly_min: Vec<Vec3>,
    pub(crate) poly_max: Vec<Vec3>,
    pub(crate) island: Vec<u32>,
    pub(crate) grid: PolyGrid,
    /// Per vertex, `fan_start[v]..fan_start[v + 1]` indexes `fan`: the polygons around it.
    pub(crate) fan_start: Vec<u32>,
    pub(crate) fan: Vec<u32>,
    /// Reflex wall corners: the only places a shortest path can bend.
    pub(crate) corner: Vec<bool>,
    /// Per corner, the far ends of its two wall edges (`u32::MAX` when not exactly two).
    pub(crate) corner_walls: Vec<[u32; 2]>,
}

/// Polygons bucketed by their x-z bounds.
#[derive(Debug, Clone, Default)]
pub(crate) struct PolyGrid {
    pub origin_x: f32,
    pub origin_z: f32,
    pub cell_m: f32,
    pub width: usize,
    pub depth: usize,
    pub starts: Vec<u32>,
    pub items: Vec<u32>,
}

impl NavMesh {
    pub(crate) fn from_poly_mesh(
        poly: &PolyMesh,
        origin: Vec3,
        vox: &VoxelConfig,
        config: NavConfig,
    ) -> NavMesh {
        let verts = poly
            .verts
            .iter()
            .map(|v| {
                origin
                    + Vec3::new(
                        v[0] as f32 * vox.cell_size_m,
                        v[1] as f32 * vox.cell_height_m,
                        v[2] as f32 * vox.cell_size_m,
                    )
            })
            .collect();
        let mut poly_start = Vec::with_capacity(poly.polys.len() + 1);
        let mut indices = Vec::new();
        poly_start.push(0);
        for p in &poly.polys {
            indices.extend_from_slice(p);
            poly_start.push(indices.len() as u32);
        }
        let neighbours = vec![NO_POLY; indices.len()];
        let mut mesh = NavMesh::from_parts(config, verts, poly_start, indices, neighbours);
        mesh.link_neighbours();
        mesh.derive();
        mesh
    }

    /// The stored arrays, with derived data still empty (call `derive`).
    pub(crate) fn from_parts(
        config: NavConfig,
        verts: Vec<Vec3>,
        poly_start: Vec<u32>,
        indices: Vec<u32>,
        neighbours: Vec<u32>,
    ) -> NavMesh {
        NavMesh {
            config,
            verts,
            poly_start,
            indices,
            neighbours,
            centroids: Vec::new(),
            poly_min: Vec::new(),
            poly_max: Vec::new(),
            island: Vec::new(),
            grid: PolyGrid::default(),
            fan_start: Vec::new(),
            fan: Vec::new(),
            corner: Vec::new(),
            corner_walls: Vec::new(),
        }
    }

    /// Directed edges `(slot, from vertex, to vertex)` of polygon `p`.
    fn edges_of(&self, p: usize) -> impl Iterator<Item = (usize, u32, u32)> + '_ {
        let r = self.range(p);
        let n = r.len();
        (0..n).map(move |k| {
            (
                r.start + k,
                self.indices[r.start + k],
                self.indices[r.start + (k + 1) % n],
            )
        })
    }

    /// Neighbours are polygons that share an edge with reversed direction.
    fn link_neighbours(&mut self) {
        let mut edges: HashMap<(u32, u32), u32> = HashMap::with_capacity(self.indices.len());
        for p in 0..self.poly_count() {
            for (_, u, v) in self.edges_of(p) {
                edges.insert((u, v), p as u32);
            }
        }
        let mut links = Vec::new();
        for p in 0..self.poly_count() {
            for (slot, u, v) in self.edges_of(p) {
                if let Some(&q) = edges.get(&(v, u))
                    && q != p as u32
                {
                    links.push((slot, q));
                }
            }
        }
        for (slot, q) in links {
            self.neighbours[slot] = q;
        }
    }

    /// Centroids, bounds, islands and the bucket grid; everything not stored in files.
    pub(crate) fn derive(&mut self) {
        let np = self.poly_count();
        self.centroids = Vec::with_capacity(np);
        self.poly_min = Vec::with_capacity(np);
        self.poly_max = Vec::with_capacity(np);
        for p in 0..np {
            let r = self.range(p);
            let mut c = Vec3::ZERO;
            let mut lo = Vec3::splat(f32::INFINITY);
            let mut hi = Vec3::splat(f32::NEG_INFINITY);
            for &i in &self.indices[r.clone()] {
                let v = self.verts[i as usize];
                c += v;
                lo = lo.min(v);
                hi = hi.max(v);
            }
            self.centroids.push(c / r.len() as f32);
            self.poly_min.push(lo);
            self.poly_max.push(hi);
        }
        // Islands by flood fill over neighbour links.
        self.island = vec![u32::MAX; np];
        let mut next = 0;
        let mut stack = Vec::new();
        for s in 0..np {
            if self.island[s] != u32::MAX {
                continue;
            }
            self.island[s] = next;
            stack.push(s);
            while let Some(p) = stack.pop() {
                for k in self.range(p) {
                    let q = self.neighbours[k];
                    if q != NO_POLY && self.island[q as usize] == u32::MAX {
                        self.island[q as usize] = next;
                        stack.push(q as usize);
                    }
                }
            }
            next += 1;
        }
        self.build_grid();
        self.build_fans();
    }

    fn build_fans(&mut self) {
        let nv = self.verts.len();
        let mut counts = vec![0u32; nv + 1];
        for &i in &self.indices {
            counts[i as usize] += 1;
        }
        let mut fan_start = vec![0u32; nv + 1];
        for v in 0..nv {
            fan_start[v + 1] = fan_start[v] + counts[v];
        }
        let mut fill = fan_start.clone();
        let mut fan = vec![0u32; self.indices.len()];
        // Walkable angle at each vertex, and whether a wall edge touches it.
        let mut angle = vec![0f32; nv];
        let mut on_wall = vec![false; nv];
        let mut walls = vec![[u32::MAX; 2]; nv];
        let mut wall_count = vec![0u8; nv];
        let mut add_wall = |v: usize, other: u32| {
            if (wall_count[v] as usize) < 2 {
                walls[v][wall_count[v] as usize] = other;
            }
            wall_count[v] = wall_count[v].saturating_add(1);
        };
        for p in 0..self.poly_count() {
            let r = self.range(p);
            let n = r.len();
            for k in 0..n {
                let v = self.indices[r.start + k] as usize;
                fan[fill[v] as usize] = p as u32;
                fill[v] += 1;
                let prev = self.verts[self.indices[r.start + (k + n - 1) % n] as usize];
                let next = self.verts[self.indices[r.start + (k + 1) % n] as usize];
                let c = self.verts[v];
                let (a, b) = (
                    glam::Vec2::new(prev.x - c.x, prev.z - c.z),
                    glam::Vec2::new(next.x - c.x, next.z - c.z),
                );
                angle[v] += a.angle_to(b).abs();
                if self.neighbours[r.start + k] == NO_POLY {
                    let w = self.indices[r.start + (k + 1) % n] as usize;
                    on_wall[v] = true;
                    on_wall[w] = true;
                    add_wall(v, w as u32);
                    add_wall(w, v as u32);
                }
            }
        }
        self.corner = (0..nv)
            .map(|v| on_wall[v] && angle[v] > std::f32::consts::PI + 1e-3)
            .collect();
        self.corner_walls = (0..nv)
            .map(|v| {
                if wall_count[v] == 2 {
                    walls[v]
                } else {
                    [u32::MAX; 2]
                }
            })
            .collect();
        self.fan_start = fan_start;
        self.fan = fan;
    }

    fn build_grid(&mut self) {
        let np = self.poly_count();
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in 0..np {
            lo = lo.min(self.poly_min[p]);
            hi = hi.max(self.poly_max[p]);
        }
        if np == 0 {
            self.grid = PolyGrid::default();
            return;
        }
        // About two polygons per bucket on average, never finer than 0.25 m.
        let area = ((hi.x - lo.x) * (hi.z - lo.z)).max(1e-6);
        let cell_m = (area / np as f32 * 2.0).sqrt().max(0.25);
        let width = (((hi.x - lo.x) / cell_m).floor() as usize + 1).min(4096);
        let depth = (((hi.z - lo.z) / cell_m).floor() as usize + 1).min(4096);
        let cell_of = |x: f32, z: f32| -> (usize, usize) {
            (
                (((x - lo.x) / cell_m).floor().max(0.0) as usize).min(width - 1),
                (((z - lo.z) / cell_m).floor().max(0.0) as usize).min(depth - 1),
            )
        };
        let mut counts = vec![0u32; width * depth + 1];
        for p in 0..np {
            let (x0, z0) = cell_of(self.poly_min[p].x, self.poly_min[p].z);
            let (x1, z1) = cell_of(self.poly_max[p].x, self.poly_max[p].z);
            for z in z0..=z1 {
                for x in x0..=x1 {
                    counts[x + z * width] += 1;
                }
            }
        }
        let mut starts = vec![0u32; width * depth + 1];
        for c in 0..width * depth {
            starts[c + 1] = starts[c] + counts[c];
        }
        let mut fill = starts.clone();
        let mut items = vec![0u32; starts[width * depth] as usize];
        for p in 0..np {
            let (x0, z0) = cell_of(self.poly_min[p].x, self.poly_min[p].z);
            let (x1, z1) = cell_of(self.poly_max[p].x, self.poly_max[p].z);
            for z in z0..=z1 {
                for x in x0..=x1 {
                    let c = x + z * width;
                    items[fill[c] as usize] = p as u32;
                    fill[c] += 1;
                }
            }
        }
        self.grid = PolyGrid {
            origin_x: lo.x,
            origin_z: lo.z,
            cell_m,
            width,
            depth,
            starts,
            items,
        };
    }

    #[inline]
    pub(crate) fn range(&self, p: usize) -> std::ops::Range<usize> {
        self.poly_start[p] as usize..self.poly_start[p + 1] as usize
    }

    pub fn config(&self) -> &NavConfig {
        &self.config
    }

    pub fn poly_count(&self) -> usize {
        self.poly_start.len().saturating_sub(1)
    }

    pub fn vertices(&self) -> &[Vec3] {
        &self.verts
    }

    /// Vertex indices of polygon `p`, counter-clockwise in x-z.
    pub fn poly_indices(&self, p: PolyId) -> &[u32] {
        &self.indices[self.range(p.0 as usize)]
    }

    /// Neighbour across each edge of `p` ([`NO_POLY`] for walls).
    pub fn poly_neighbours(&self, p: PolyId) -> &[u32] {
        &self.neighbours[self.range(p.0 as usize)]
    }

    pub fn centroid(&self, p: PolyId) -> Vec3 {
        self.centroids[p.0 as usize]
    }

    /// Connected island of `p`: two polygons are mutually reachable iff their islands match.
    pub fn island(&self, p: PolyId) -> u32 {
        self.island[p.0 as usize]
    }

    pub fn island_count(&self) -> usize {
        self.island.iter().max().map_or(0, |&m| m as usize + 1)
    }

    /// Walkable area in square metres (x-z projection).
    pub fn area_m2(&self) -> f32 {
        (0..self.poly_count())
            .map(|p| {
                let idx = &self.indices[self.range(p)];
                let v0 = self.verts[idx[0] as usize];
                let mut a = 0.0;
                for k in 1..idx.len() - 1 {
                    let (b, c) = (self.verts[idx[k] as usize], self.verts[idx[k + 1] as usize]);
                    a += ((b.x - v0.x) * (c.z - v0.z) - (c.x - v0.x) * (b.z - v0.z)) * 0.5;
                }
                a
            })
            .sum()
    }

    /// Fan triangles of every polygon, for drawing and export.
    pub fn triangles(&self) -> impl Iterator<Item = [u32; 3]> + '_ {
        (0..self.poly_count()).flat_map(move |p| {
            let idx = &self.indices[self.range(p)];
            (1..idx.len() - 1).map(move |k| [idx[0], idx[k], idx[k + 1]])
        })
    }

    /// Polygons whose bucket overlaps the x-z box `[lo, hi]` (may repeat a polygon).
    pub(crate) fn for_each_candidate(
        &self,
        lo_x: f32,
        lo_z: f32,
        hi_x: f32,
        hi_z: f32,
        mut f: impl FnMut(usize),
    ) {
        let g = &self.grid;
        if g.width == 0 {
            return;
        }
        let cx =
            |x: f32| (((x - g.origin_x) / g.cell_m).floor().max(0.0) as usize).min(g.width - 1);
        let cz =
            |z: f32| (((z - g.origin_z) / g.cell_m).floor().max(0.0) as usize).min(g.depth - 1);
        for z in cz(lo_z)..=cz(hi_z) {
            for x in cx(lo_x)..=cx(hi_x) {
                let c = x + z * g.width;
                for &p in &g.items[g.starts[c] as usize..g.starts[c + 1] as usize] {
                    f(p as usize);
                }
            }
        }
    }

    /// Closest point to `p` on polygon `poly` (inside: straight below/above, on its plane
    /// by fan triangles; outside: on the nearest edge).
    pub fn closest_point_on_poly(&self, poly: PolyId, p: Vec3) -> (Vec3, bool) {
        let idx = &self.indices[self.range(poly.0 as usize)];
        let n = idx.len();
        let v = |k: usize| self.verts[idx[k] as usize];
        let mut inside = true;
        for k in 0..n {
            let (a, b) = (v(k), v((k + 1) % n));
            // Points within 0.1 mm of an edge count as on it, so a path running along a
            // shared or wall edge is not lost to rounding.
            let cross = (b.x - a.x) * (p.z - a.z) - (p.x - a.x) * (b.z - a.z);
            if cross < -1e-4 * (b.x - a.x).hypot(b.z - a.z) {
                inside = false;
                break;
            }
        }
        if inside {
            let v0 = v(0);
            for k in 1..n - 1 {
                let (b, c) = (v(k), v(k + 1));
                if let Some(h) = height_in_triangle(p, v0, b, c) {
                    return (Vec3::new(p.x, h, p.z), true);
                }
            }
            // Degenerate fan triangles: fall through to edges.
        }
        let mut best = v(0);
        let mut best_d = f32::INFINITY;
        for k in 0..n {
            let (a, b) = (v(k), v((k + 1) % n));
            let ab = Vec3::new(b.x - a.x, 0.0, b.z - a.z);
            let len2 = ab.length_squared();
            let t = if len2 > 0.0 {
                (((p.x - a.x) * ab.x + (p.z - a.z) * ab.z) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = a + (b - a) * t;
            let d = (q - p).length_squared();
            if d < best_d {
                best_d = d;
                best = q;
            }
        }
        (best, false)
    }

    /// Height of the mesh under `p` in polygon `poly`, if `p` is inside it in x-z.
    pub fn poly_height(&self, poly: PolyId, p: Vec3) -> Option<f32> {
        let (q, inside) = self.closest_point_on_poly(poly, p);
        inside.then_some(q.y)
    }
}

/// Height on triangle `abc` at `p`'s x-z, if `p` lies inside it (edges included).
fn height_in_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
    let v0 = (c.x - a.x, c.z - a.z);
    let v1 = (b.x - a.x, b.z - a.z);
    let v2 = (p.x - a.x, p.z - a.z);
    let denom = v0.0 * v1.1 - v0.1 * v1.0;
    if denom.abs() < 1e-12 {
        return None;
    }
    let u = (v1.1 * v2.0 - v1.0 * v2.1) / denom;
    let w = (v0.0 * v2.1 - v0.1 * v2.0) / denom;
    const EPS: f32 = 1e-4;
    if u >= -EPS && w >= -EPS && u + w <= 1.0 + EPS {
        Some(a.y + (c.y - a.y) * u + (b.y - a.y) * w)
    } else {
        None
    }
}
