//! Queries on a [`NavMesh`]: nearest polygon, A* over polygons, funnel string pulling and
//! raycasts. A [`NavQuery`] owns the search scratch so repeated queries allocate nothing.

use crate::navmesh::{NO_POLY, NavMesh, PolyId};
use crate::search::Search;
use glam::Vec3;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Why no path was produced.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum PathError {
    #[error("start {0} is not within the search box of any polygon")]
    StartOffMesh(Vec3),
    #[error("goal {0} is not within the search box of any polygon")]
    GoalOffMesh(Vec3),
    #[error("start or goal is NaN or infinite")]
    NonFinite,
    #[error("start and goal are on separate islands of the mesh")]
    Unreachable,
}

impl PathError {
    /// A short machine-readable reason (the CLI's `reason` field).
    pub fn reason(&self) -> &'static str {
        match self {
            PathError::StartOffMesh(_) => "start_off_mesh",
            PathError::GoalOffMesh(_) => "goal_off_mesh",
            PathError::NonFinite => "non_finite",
            PathError::Unreachable => "unreachable",
        }
    }
}

/// A found path: the polygon corridor and the corner waypoints (start and goal included,
/// both snapped onto the mesh).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Path {
    pub corridor: Vec<PolyId>,
    pub waypoints: Vec<Vec3>,
}

impl Path {
    pub fn length_m(&self) -> f32 {
        length_m(&self.waypoints)
    }
}

/// The search's metric: horizontal travel (on stairs the 3D length would favour the path
/// that climbs most steeply).
fn xz_length_m(waypoints: &[Vec3]) -> f32 {
    waypoints
        .windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].z - w[0].z))
        .sum()
}

fn length_m(waypoints: &[Vec3]) -> f32 {
    waypoints.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// Result of [`NavQuery::raycast`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Fraction of the segment travelled before the wall; `None` when the end is reached.
    pub t: Option<f32>,
    /// Normal of the wall hit (x-z), pointing back to the walkable side; zero when none.
    pub normal: Vec3,
    /// The polygon where the ray stopped.
    pub last_poly: PolyId,
}

#[derive(Clone, Copy)]
struct Node {
    g: f32,
    pos: Vec3,
    parent: u32,
    stamp: u32,
    closed: bool,
}

/// Per-caller search state: node pool, open list and funnel buffers.
#[derive(Clone)]
pub struct NavQuery {
    nodes: Vec<Node>,
    stamp: u32,
    open: BinaryHeap<Reverse<(u32, u32)>>,
    portals: Vec<(Vec3, Vec3)>,
    /// Half size of the box searched around start and goal, metres.
    pub search_extents_m: Vec3,
    /// How paths are searched; see [`PathMode`].
    pub mode: PathMode,
    /// [`PathMode::Shortest`] falls back to the corridor search past this many nodes.
    pub max_search_nodes: usize,
    search: Search,
    scratch_waypoints: Vec<Vec3>,
}

/// The path search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PathMode {
    /// The shortest path on the mesh (any-angle interval search, [`crate::search`]).
    #[default]
    Shortest,
    /// Detour's way: A* over polygon portals, then the funnel. Faster; the corridor it picks
    /// is not always the one holding the shortest path.
    Corridor,
}

impl Default for NavQuery {
    fn default() -> Self {
        NavQuery::new()
    }
}

impl NavQuery {
    pub fn new() -> NavQuery {
        NavQuery {
            nodes: Vec::new(),
            stamp: 0,
            open: BinaryHeap::new(),
            portals: Vec::new(),
            search_extents_m: Vec3::new(1.0, 2.0, 1.0),
            mode: PathMode::Shortest,
            max_search_nodes: 200_000,
            search: Search::default(),
            scratch_waypoints: Vec::new(),
        }
    }

    /// The polygon closest to `p` within `search_extents_m`, and the closest point on it.
    pub fn nearest_poly(&self, mesh: &NavMesh, p: Vec3) -> Option<(PolyId, Vec3)> {
        if !p.is_finite() {
            return None;
        }
        let e = self.search_extents_m;
        let (lo, hi) = (p - e, p + e);
        let mut best: Option<(PolyId, Vec3)> = None;
        let mut best_d = f32::INFINITY;
        mesh.for_each_candidate(lo.x, lo.z, hi.x, hi.z, |poly| {
            let (pmin, pmax) = (mesh.poly_min[poly], mesh.poly_max[poly]);
            if pmin.x > hi.x
                || pmax.x < lo.x
                || pmin.z > hi.z
                || pmax.z < lo.z
                || pmin.y > hi.y
                || pmax.y < lo.y
            {
                return;
            }
            // The box is a lower bound on the distance: skip polygons that cannot win.
            if (pmin - p).max(p - pmax).max(Vec3::ZERO).length_squared() >= best_d {
                return;
            }
            let (q, _) = mesh.closest_point_on_poly(PolyId(poly as u32), p);
            let d = (q - p).length_squared();
            if d < best_d {
                best_d = d;
                best = Some((PolyId(poly as u32), q));
            }
        });
        best
    }

    /// The polygon under (or over) `p` in x-z whose surface height is closest to `p.y`,
    /// within `max_dy_m`, and that height: ground snapping for characters.
    pub fn poly_at(&self, mesh: &NavMesh, p: Vec3, max_dy_m: f32) -> Option<(PolyId, f32)> {
        if !p.is_finite() {
            return None;
        }
        let mut best: Option<(PolyId, f32)> = None;
        let mut best_dy = max_dy_m;
        mesh.for_each_candidate(p.x, p.z, p.x, p.z, |poly| {
            let (pmin, pmax) = (mesh.poly_min[poly], mesh.poly_max[poly]);
            // The same 0.1 mm tolerance as the inside test: edge points belong to both sides.
            const TOL: f32 = 1e-4;
            if pmin.x > p.x + TOL || pmax.x < p.x - TOL || pmin.z > p.z + TOL || pmax.z < p.z - TOL
            {
                return;
            }
            if let Some(h) = mesh.poly_height(PolyId(poly as u32), p) {
                let dy = (h - p.y).abs();
                if dy <= best_dy {
                    best_dy = dy;
                    best = Some((PolyId(poly as u32), h));
                }
            }
        });
        best
    }

    /// Shortest corridor by A* (node positions on portals, Euclidean heuristic), then the
    /// corner path through it. Writes into `path`.
    pub fn find_path(
        &mut self,
        mesh: &NavMesh,
        start: Vec3,
        goal: Vec3,
        path: &mut Path,
    ) -> Result<f32, PathError> {
        path.corridor.clear();
        path.waypoints.clear();
        if !start.is_finite() || !goal.is_finite() {
            return Err(PathError::NonFinite);
        }
        let (sp, s) = self
            .nearest_poly(mesh, start)
            .ok_or(PathError::StartOffMesh(start))?;
        let (gp, g) = self
            .nearest_poly(mesh, goal)
            .ok_or(PathError::GoalOffMesh(goal))?;
        if mesh.island(sp) != mesh.island(gp) {
            return Err(PathError::Unreachable);
        }
        self.corridor(mesh, sp, s, gp, g, &mut path.corridor)?;
        self.string_pull(mesh, s, g, &path.corridor, &mut path.waypoints);
        let corridor_len = path.length_m();
        if self.mode == PathMode::Corridor {
            return Ok(corridor_len);
        }
        // The corridor path bounds the exact search, which then only looks at the few
        // alternatives that could be shorter.
        let mut waypoints = std::mem::take(&mut self.scratch_waypoints);
        let max_nodes = self.max_search_nodes;
        if self.search.shortest(
            mesh,
            sp.0,
            s,
            gp.0,
            g,
            max_nodes,
            corridor_len,
            &mut waypoints,
        ) && xz_length_m(&waypoints) < xz_length_m(&path.waypoints)
        {
            std::mem::swap(&mut path.waypoints, &mut waypoints);
            corridor_along(mesh, sp, &path.waypoints, &mut path.corridor);
        }
        self.scratch_waypoints = waypoints;
        Ok(path.length_m())
    }

    /// A* over polygons, Detour's way: each polygon is entered at one point on its portal
    /// (where the line to the goal crosses it, clamped), costs are straight lines between
    /// entry points. Fast, but the corridor is not always the one holding the shortest path;
    /// [`PathMode::Shortest`] corrects that.
    fn corridor(
        &mut self,
        mesh: &NavMesh,
        sp: PolyId,
        s: Vec3,
        gp: PolyId,
        g: Vec3,
        out: &mut Vec<PolyId>,
    ) -> Result<(), PathError> {
        let np = mesh.poly_count();
        if self.nodes.len() < np {
            self.nodes.resize(
                np,
                Node {
                    g: 0.0,
                    pos: Vec3::ZERO,
                    parent: NO_POLY,
                    stamp: 0,
                    closed: false,
                },
            );
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            for n in &mut self.nodes {
                n.stamp = 0;
            }
            self.stamp = 1;
        }
        let stamp = self.stamp;
        self.open.clear();
        if sp == gp {
            out.push(sp);
            return Ok(());
        }
        self.nodes[sp.0 as usize] = Node {
            g: 0.0,
            pos: s,
            parent: NO_POLY,
            stamp,
            closed: false,
        };
        self.open.push(Reverse((s.distance(g).to_bits(), sp.0)));
        let mut found = false;
        while let Some(Reverse((fbits, p))) = self.open.pop() {
            let cur = self.nodes[p as usize];
            if cur.closed
                || f32::from_bits(fbits)
                    > cur.g + cur.pos.distance(g) * (p != gp.0) as u8 as f32 + 1e-5
            {
                continue;
            }
            self.nodes[p as usize].closed = true;
            if p == gp.0 {
                found = true;
                break;
            }
            let r = mesh.range(p as usize);
            let n = r.len();
            for k in 0..n {
                let q = mesh.neighbours[r.start + k];
                if q == NO_POLY {
                    continue;
                }
                let node = self.nodes[q as usize];
                if node.stamp == stamp && node.closed {
                    continue;
                }
                let a = mesh.verts[mesh.indices[r.start + k] as usize];
                let b = mesh.verts[mesh.indices[r.start + (k + 1) % n] as usize];
                let pos = toward_goal_on_segment(cur.pos, g, a, b);
                let mut cost = cur.g + cur.pos.distance(pos);
                let h = if q == gp.0 {
                    cost += pos.distance(g);
                    0.0
                } else {
                    pos.distance(g)
                };
                if node.stamp == stamp && node.g <= cost {
                    continue;
                }
                self.nodes[q as usize] = Node {
                    g: cost,
                    pos,
                    parent: p,
                    stamp,
                    closed: false,
                };
                self.open.push(Reverse(((cost + h).to_bits(), q)));
            }
        }
        if !found {
            return Err(PathError::Unreachable);
        }
        let mut p = gp.0;
        // Parent links form a tree; the bound only guards against a corrupt mesh.
        let mut guard = np + 1;
        while p != NO_POLY && guard > 0 {
            guard -= 1;
            out.push(PolyId(p));
            p = self.nodes[p as usize].parent;
        }
        out.reverse();
        Ok(())
    }

    /// Funnel algorithm over the corridor's portals (x-z), keeping vertex heights.
    fn string_pull(
        &mut self,
        mesh: &NavMesh,
        s: Vec3,
        g: Vec3,
        corridor: &[PolyId],
        out: &mut Vec<Vec3>,
    ) {
        self.portals.clear();
        self.portals.push((s, s));
        for w in corridor.windows(2) {
            let (a, b) = portal(mesh, w[0], w[1]);
            // For counter-clockwise polygons the edge's end is on the traveller's left.
            self.portals.push((b, a));
        }
        self.portals.push((g, g));
        out.push(s);
        let portals = &self.portals;
        let (mut apex, mut left, mut right) = (s, s, s);
        let (mut left_i, mut right_i) = (0usize, 0usize);
        let mut i = 1;
        while i < portals.len() {
            let (l, r) = portals[i];
            if area2(apex, right, r) >= 0.0 {
                if same_xz(apex, right) || area2(apex, left, r) < 0.0 {
                    right = r;
                    right_i = i;
                } else {
                    push_unique(out, left);
                    apex = left;
                    right = apex;
                    right_i = left_i;
                    i = left_i + 1;
                    continue;
                }
            }
            if area2(apex, left, l) <= 0.0 {
                if same_xz(apex, left) || area2(apex, right, l) > 0.0 {
                    left = l;
                    left_i = i;
                } else {
                    push_unique(out, right);
                    apex = right;
                    left = apex;
                    left_i = right_i;
                    i = right_i + 1;
                    continue;
                }
            }
            i += 1;
        }
        push_unique(out, g);
        if out.len() == 1 {
            out.push(g);
        }
    }

    /// Walks the segment `start -> end` across polygons until it leaves the mesh.
    pub fn raycast(&self, mesh: &NavMesh, start: Vec3, end: Vec3) -> Result<RayHit, PathError> {
        if !start.is_finite() || !end.is_finite() {
            return Err(PathError::NonFinite);
        }
        let (poly, s) = self
            .nearest_poly(mesh, start)
            .ok_or(PathError::StartOffMesh(start))?;
        Ok(raycast_from(mesh, poly, s, end))
    }
}

/// Walks `s -> end` from polygon `start` through shared edges (x-z).
fn raycast_from(mesh: &NavMesh, start: PolyId, s: Vec3, end: Vec3) -> RayHit {
    walk_segment(mesh, start, s, end, &mut |_| {})
}

/// [`raycast_from`], calling `visit` with every polygon the segment crosses, in order.
fn walk_segment(
    mesh: &NavMesh,
    start: PolyId,
    s: Vec3,
    end: Vec3,
    visit: &mut impl FnMut(PolyId),
) -> RayHit {
    let mut cur = start;
    visit(cur);
    let d = end - s;
    let mut prev = NO_POLY;
    for _ in 0..mesh.poly_count() + 1 {
        let r = mesh.range(cur.0 as usize);
        let n = r.len();
        let mut t_exit = f32::INFINITY;
        let mut exit_k = usize::MAX;
        for k in 0..n {
            let a = mesh.verts[mesh.indices[r.start + k] as usize];
            let b = mesh.verts[mesh.indices[r.start + (k + 1) % n] as usize];
            // Inward normal of a counter-clockwise edge in x-z.
            let nx = -(b.z - a.z);
            let nz = b.x - a.x;
            let dist = nx * (s.x - a.x) + nz * (s.z - a.z);
            let along = nx * d.x + nz * d.z;
            if along < 0.0 {
                let t = -dist / along;
                // Through a vertex two edges tie; prefer the one that leads on, so a path
                // grazing a corner or running along an edge is not taken for a wall hit.
                let leads_on = |k: usize| {
                    let q = mesh.neighbours[r.start + k];
                    q != NO_POLY && q != prev
                };
                if t < t_exit - 1e-5
                    || (t < t_exit + 1e-5
                        && exit_k != usize::MAX
                        && !leads_on(exit_k)
                        && leads_on(k))
                {
                    t_exit = t;
                    exit_k = k;
                }
            }
        }
        if exit_k == usize::MAX || t_exit >= 1.0 - 1e-5 {
            return RayHit {
                t: None,
                normal: Vec3::ZERO,
                last_poly: cur,
            };
        }
        let next = mesh.neighbours[r.start + exit_k];
        if next == NO_POLY || next == prev {
            let a = mesh.verts[mesh.indices[r.start + exit_k] as usize];
            let b = mesh.verts[mesh.indices[r.start + (exit_k + 1) % n] as usize];
            // Facing back into the walkable side, like the wall's surface normal.
            let normal = Vec3::new(-(b.z - a.z), 0.0, b.x - a.x).normalize_or_zero();
            return RayHit {
                t: Some(t_exit.max(0.0)),
                normal,
                last_poly: cur,
            };
        }
        prev = cur.0;
        cur = PolyId(next);
        visit(cur);
    }
    RayHit {
        t: Some(0.0),
        normal: Vec3::ZERO,
        last_poly: cur,
    }
}

/// The polygons a waypoint path crosses, in order.
fn corridor_along(mesh: &NavMesh, sp: PolyId, waypoints: &[Vec3], out: &mut Vec<PolyId>) {
    out.clear();
    let mut cur = sp;
    let mut push = |p: PolyId| {
        if out.last() != Some(&p) {
            out.push(p);
        }
    };
    for (i, w) in waypoints.windows(2).enumerate() {
        if i > 0 {
            // A corner: start in the polygon of its fan the segment leaves through.
            let d = Vec3::new(w[1].x - w[0].x, 0.0, w[1].z - w[0].z).normalize_or_zero();
            let probe = w[0] + d * 1e-3;
            let mut best = (f32::INFINITY, cur);
            mesh.for_each_candidate(probe.x, probe.z, probe.x, probe.z, |p| {
                if let Some(h) = mesh.poly_height(PolyId(p as u32), probe) {
                    let dy = (h - w[0].y).abs();
                    if dy < best.0 {
                        best = (dy, PolyId(p as u32));
                    }
                }
            });
            cur = best.1;
        }
        let hit = walk_segment(mesh, cur, w[0], w[1], &mut push);
        cur = hit.last_poly;
    }
}

/// The shared edge `(a, b)` of `from` leading to `to`, in `from`'s winding.
fn portal(mesh: &NavMesh, from: PolyId, to: PolyId) -> (Vec3, Vec3) {
    let r = mesh.range(from.0 as usize);
    let n = r.len();
    for k in 0..n {
        if mesh.neighbours[r.start + k] == to.0 {
            return (
                mesh.verts[mesh.indices[r.start + k] as usize],
                mesh.verts[mesh.indices[r.start + (k + 1) % n] as usize],
            );
        }
    }
    let c = mesh.centroids[from.0 as usize];
    (c, c)
}

#[inline]
fn area2(a: Vec3, b: Vec3, c: Vec3) -> f32 {
    (b.x - a.x) * (c.z - a.z) - (c.x - a.x) * (b.z - a.z)
}

#[inline]
fn same_xz(a: Vec3, b: Vec3) -> bool {
    (a.x - b.x).abs() < 1e-6 && (a.z - b.z).abs() < 1e-6
}

fn push_unique(out: &mut Vec<Vec3>, p: Vec3) {
    if out.last().is_none_or(|&q| q.distance_squared(p) > 1e-12) {
        out.push(p);
    }
}

/// Where the line `from -> goal` crosses segment `ab` (clamped to it): the portal point a
/// taut path through this portal would use.
fn toward_goal_on_segment(from: Vec3, goal: Vec3, a: Vec3, b: Vec3) -> Vec3 {
    let (dx, dz) = (goal.x - from.x, goal.z - from.z);
    let (ex, ez) = (b.x - a.x, b.z - a.z);
    let denom = ex * dz - ez * dx;
    if denom.abs() < 1e-9 {
        return closest_on_segment(from, a, b);
    }
    // Solve from + d * s = a + e * t for t (cross both sides with d).
    let t = ((from.x - a.x) * dz - (from.z - a.z) * dx) / denom;
    a + (b - a) * t.clamp(0.0, 1.0)
}

fn closest_on_segment(p: Vec3, a: Vec3, b: Vec3) -> Vec3 {
    let ab = b - a;
    let len2 = ab.x * ab.x + ab.z * ab.z;
    if len2 <= 0.0 {
        return a;
    }
    let t = (((p.x - a.x) * ab.x + (p.z - a.z) * ab.z) / len2).clamp(0.0, 1.0);
    a + ab * t
}
