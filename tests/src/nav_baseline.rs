//! An independent fine-grid shortest path for checking navmesh paths.
//!
//! It reads only the eroded walkable cells of the bake (what the agent may stand on) and
//! searches them with its own Dijkstra over 16 neighbours (straight, diagonal and knight
//! moves, each only when every cell its straight line crosses is walkable and linked), so it
//! shares no code with regions, contours, polygons, A* or the funnel. In open space a
//! 16-neighbour path is at most 2.7 % longer than the straight line.

use hsi_core::glam::Vec3;
use hsi_navmesh::build::compact::CompactHeightfield;
use hsi_navmesh::build::heightfield::AREA_NULL;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Walkable cells and their 16-neighbour moves, weighted by horizontal (x-z) length.
pub struct GridGraph {
    pub centers: Vec<Vec3>,
    /// `(to, metres)` per cell.
    pub edges: Vec<Vec<(u32, f32)>>,
    /// Connected component per cell.
    pub component: Vec<u32>,
    columns: Vec<(u32, u8)>,
    width: usize,
    depth: usize,
    origin: Vec3,
    cell_size_m: f32,
}

/// Direction sequences of each move, written for the first octant and mirrored: each step
/// follows a span link, so a move exists only if every crossed cell is walkable and linked.
fn moves() -> Vec<Vec<usize>> {
    // Directions: 0 = -x, 1 = +z, 2 = +x, 3 = -z.
    let mut out = Vec::new();
    for &(ax, az) in &[(2usize, 1usize), (2, 3), (0, 1), (0, 3)] {
        out.push(vec![ax]);
        out.push(vec![az]);
        // Diagonal: both L-shaped routes must exist (no corner cutting).
        out.push(vec![ax, az]);
        // Knight moves: the cells their straight line crosses, in order.
        out.push(vec![ax, az, ax]);
        out.push(vec![az, ax, az]);
    }
    out
}

impl GridGraph {
    pub fn build(chf: &CompactHeightfield) -> GridGraph {
        let (w, d) = (chf.width, chf.depth);
        let n = chf.spans.len();
        let mut cell_xz = vec![(0usize, 0usize); n];
        for z in 0..d {
            for x in 0..w {
                let (first, count) = chf.cells[x + z * w];
                for c in &mut cell_xz[first as usize..first as usize + count as usize] {
                    *c = (x, z);
                }
            }
        }
        let walk = |i: usize| chf.areas[i] != AREA_NULL;
        let step = |i: usize, dir: usize| -> Option<usize> {
            let (x, z) = cell_xz[i];
            chf.neighbour(x, z, i, dir).filter(|&j| walk(j))
        };
        let follow = |i: usize, dirs: &[usize]| -> Option<usize> {
            let mut c = i;
            for &dir in dirs {
                c = step(c, dir)?;
            }
            Some(c)
        };
        let centers: Vec<Vec3> = (0..n)
            .map(|i| chf.span_center(cell_xz[i].0, cell_xz[i].1, i))
            .collect();
        let mv = moves();
        let mut edges = vec![Vec::new(); n];
        for i in 0..n {
            if !walk(i) {
                continue;
            }
            for m in &mv {
                let Some(j) = follow(i, m) else { continue };
                if m.len() == 2 {
                    // The other L must also be open and reach the same cell.
                    if follow(i, &[m[1], m[0]]) != Some(j) {
                        continue;
                    }
                }
                let (a, b) = (centers[i], centers[j]);
                edges[i].push((j as u32, (a.x - b.x).hypot(a.z - b.z)));
            }
        }
        let mut component = vec![u32::MAX; n];
        let mut next = 0;
        for s in 0..n {
            if !walk(s) || component[s] != u32::MAX {
                continue;
            }
            let mut stack = vec![s];
            component[s] = next;
            while let Some(c) = stack.pop() {
                for &(j, _) in &edges[c] {
                    if component[j as usize] == u32::MAX {
                        component[j as usize] = next;
                        stack.push(j as usize);
                    }
                }
            }
            next += 1;
        }
        GridGraph {
            centers,
            edges,
            component,
            columns: chf.cells.clone(),
            width: w,
            depth: d,
            origin: chf.origin,
            cell_size_m: chf.cell_size_m,
        }
    }

    /// Floor height of the cell at `(x, z)` nearest to `y` (any open span: erosion only
    /// limits where the agent's centre may be, not where its feet are).
    pub fn floor_near(&self, x: f32, z: f32, y: f32) -> Option<f32> {
        let cx = ((x - self.origin.x) / self.cell_size_m).floor();
        let cz = ((z - self.origin.z) / self.cell_size_m).floor();
        if cx < 0.0 || cz < 0.0 || cx as usize >= self.width || cz as usize >= self.depth {
            return None;
        }
        let (first, count) = self.columns[cx as usize + cz as usize * self.width];
        (first as usize..first as usize + count as usize)
            .map(|i| self.centers[i].y)
            .min_by(|a, b| (a - y).abs().total_cmp(&(b - y).abs()))
    }

    /// Indices of walkable cells.
    pub fn walkable(&self) -> Vec<usize> {
        (0..self.centers.len())
            .filter(|&i| self.component[i] != u32::MAX)
            .collect()
    }

    /// Shortest distances from `start` to every cell (`f32::INFINITY` when unreachable).
    pub fn dijkstra(&self, start: usize) -> Vec<f32> {
        let mut dist = vec![f32::INFINITY; self.centers.len()];
        let mut heap = BinaryHeap::new();
        dist[start] = 0.0;
        heap.push(Reverse((0u32, start as u32)));
        while let Some(Reverse((dbits, c))) = heap.pop() {
            let dc = f32::from_bits(dbits);
            if dc > dist[c as usize] {
                continue;
            }
            for &(j, w) in &self.edges[c as usize] {
                let nd = dc + w;
                if nd < dist[j as usize] {
                    dist[j as usize] = nd;
                    heap.push(Reverse((nd.to_bits(), j)));
                }
            }
        }
        dist
    }
}
