//! Shortest any-angle paths over the mesh, in the manner of Polyanya (Cui, Harabor and
//! Grastien, IJCAI 2017): search nodes are intervals of polygon edges seen from a root (the
//! start or a wall corner), so the first path popped at the goal is the shortest one on the
//! mesh in x-z, not just the best polygon corridor.
//!
//! Simplifications against the paper, all on the safe side (more nodes, same answer): a turn
//! is allowed at every reflex wall corner inside the visible wedge, and a turn expands the
//! corner's whole polygon fan. Each corner keeps only its best cost (root-level pruning).

use crate::navmesh::{NO_POLY, NavMesh};
use glam::{Vec2, Vec3};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

const NONE: u32 = u32::MAX;
/// Tolerance of orientation tests, in square metres.
const EPS_AREA: f32 = 1e-7;

#[derive(Clone, Copy)]
struct Root {
    p: Vec3,
    parent: u32,
    g: f32,
}

#[derive(Clone, Copy)]
enum Kind {
    /// The part `right..left` of an edge into `poly` (from `from`), seen from the root.
    Interval {
        left: Vec2,
        right: Vec2,
        poly: u32,
        from: u32,
    },
    /// Bend at mesh vertex `vertex`; `g` is the cost there. `side` (+1 or -1, 0 when
    /// unknown) is the side of the line from the previous root where the corner's walls
    /// are: a taut path turns towards them, so only that side is searched from here.
    Turn { vertex: u32, side: i8 },
    /// The goal, seen from the root; `g` is the total.
    Goal,
}

#[derive(Clone, Copy)]
struct Node {
    kind: Kind,
    root: u32,
    g: f32,
}

/// Reusable search state.
#[derive(Clone, Default)]
pub(crate) struct Search {
    roots: Vec<Root>,
    nodes: Vec<Node>,
    open: BinaryHeap<Reverse<(u32, u32)>>,
    best: Vec<f32>,
    best_stamp: Vec<u32>,
    expanded: Vec<u32>,
    stamp: u32,
    goal: Vec2,
    goal_poly: u32,
    /// Nodes whose lower bound exceeds this are never pushed (a known path's length).
    bound: f32,
}

#[inline]
fn xz(p: Vec3) -> Vec2 {
    Vec2::new(p.x, p.z)
}

/// Twice the signed area of `abc` in x-z; positive when `c` is left of `a -> b`.
#[inline]
fn area2(a: Vec2, b: Vec2, c: Vec2) -> f32 {
    (b - a).perp_dot(c - a)
}

/// `x` is inside the wedge from `apex` between the rays through `right` and `left`.
#[inline]
fn in_wedge(apex: Vec2, right: Vec2, left: Vec2, x: Vec2) -> bool {
    area2(apex, right, x) >= -EPS_AREA && area2(apex, left, x) <= EPS_AREA
}

/// The sub-range `[t0, t1]` of segment `a -> b` inside the wedge.
fn clip_to_wedge(apex: Vec2, right: Vec2, left: Vec2, a: Vec2, b: Vec2) -> Option<(f32, f32)> {
    let (mut t0, mut t1) = (0.0f32, 1.0f32);
    // area2(apex, right, x) >= 0 and -area2(apex, left, x) >= 0, both linear in t.
    for (c0, c1) in [
        (area2(apex, right, a), area2(apex, right, b)),
        (-area2(apex, left, a), -area2(apex, left, b)),
    ] {
        let (c0, c1) = (c0 + EPS_AREA, c1 + EPS_AREA);
        if c0 < 0.0 && c1 < 0.0 {
            return None;
        }
        if c0 < 0.0 {
            t0 = t0.max(c0 / (c0 - c1));
        } else if c1 < 0.0 {
            t1 = t1.min(c0 / (c0 - c1));
        }
    }
    (t1 > t0).then_some((t0, t1))
}

/// Lower bound of a path from `root` through the interval to `goal`.
fn heuristic(root: Vec2, right: Vec2, left: Vec2, goal: Vec2) -> f32 {
    // A goal on the root's side of the interval is mirrored across it.
    let (sr, sg) = (area2(right, left, root), area2(right, left, goal));
    let goal = if sr * sg > 0.0 {
        let d = left - right;
        let len2 = d.length_squared();
        if len2 > 0.0 {
            let foot = right + d * ((goal - right).dot(d) / len2);
            2.0 * foot - goal
        } else {
            goal
        }
    } else {
        goal
    };
    if in_wedge(root, right, left, goal) {
        root.distance(goal)
    } else {
        (root.distance(left) + left.distance(goal)).min(root.distance(right) + right.distance(goal))
    }
}

impl Search {
    /// Shortest path from `s` (in polygon `sp`) to `g` (in `gp`), as waypoints; `false` when
    /// the search gave up after `max_nodes` nodes or found nothing.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn shortest(
        &mut self,
        mesh: &NavMesh,
        sp: u32,
        s: Vec3,
        gp: u32,
        g: Vec3,
        max_nodes: usize,
        bound: f32,
        out: &mut Vec<Vec3>,
    ) -> bool {
        out.clear();
        if sp == gp {
            out.push(s);
            out.push(g);
            return true;
        }
        let nv = mesh.verts.len();
        if self.best.len() < nv {
            self.best.resize(nv, f32::INFINITY);
            self.best_stamp.resize(nv, 0);
            self.expanded.resize(nv, 0);
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.best_stamp.iter_mut().for_each(|x| *x = 0);
            self.expanded.iter_mut().for_each(|x| *x = 0);
            self.stamp = 1;
        }
        self.roots.clear();
        self.nodes.clear();
        self.open.clear();
        self.goal = xz(g);
        self.goal_poly = gp;
        // Slack for rounding: the bound is a path found by another search, in 3D.
        self.bound = bound * (1.0 + 1e-5) + 1e-4;
        self.roots.push(Root {
            p: s,
            parent: NONE,
            g: 0.0,
        });
        self.expand_fan_poly(mesh, 0, sp, NONE, None);
        while let Some(Reverse((_, ni))) = self.open.pop() {
            if self.nodes.len() > max_nodes {
                return false;
            }
            let node = self.nodes[ni as usize];
            match node.kind {
                Kind::Goal => {
                    out.push(g);
                    let mut r = node.root;
                    while r != NONE {
                        out.push(self.roots[r as usize].p);
                        r = self.roots[r as usize].parent;
                    }
                    out.reverse();
                    return true;
                }
                Kind::Turn { vertex, side } => {
                    let v = vertex as usize;
                    if self.expanded[v] == self.stamp || node.g > self.best[v] {
                        continue;
                    }
                    self.expanded[v] = self.stamp;
                    let r = self.roots.len() as u32;
                    self.roots.push(Root {
                        p: mesh.verts[v],
                        parent: node.root,
                        g: node.g,
                    });
                    let from = xz(self.roots[node.root as usize].p);
                    let shadow = (side != 0).then(|| (from, xz(mesh.verts[v]), side as f32));
                    for fi in mesh.fan_start[v]..mesh.fan_start[v + 1] {
                        let f = mesh.fan[fi as usize];
                        self.expand_fan_poly(mesh, r, f, vertex, shadow);
                    }
                }
                Kind::Interval {
                    left,
                    right,
                    poly,
                    from,
                } => self.expand_interval(mesh, node.root, left, right, poly, from),
            }
        }
        false
    }

    fn push(&mut self, kind: Kind, root: u32, g: f32, f: f32) {
        if f > self.bound {
            return;
        }
        let i = self.nodes.len() as u32;
        self.nodes.push(Node { kind, root, g });
        self.open.push(Reverse((f.max(0.0).to_bits(), i)));
    }

    fn push_turn(&mut self, mesh: &NavMesh, vertex: u32, root: u32, g: f32) {
        let v = vertex as usize;
        // Only a corner the line from the root grazes (both its walls on one side) can be
        // where a shortest path bends.
        let [a, b] = mesh.corner_walls[v];
        if a != u32::MAX {
            let (rp, w) = (xz(self.roots[root as usize].p), xz(mesh.verts[v]));
            let (pa, pb) = (xz(mesh.verts[a as usize]), xz(mesh.verts[b as usize]));
            let (sa, sb) = (area2(rp, w, pa), area2(rp, w, pb));
            // Nearly collinear walls count as grazing (relative tolerance, 1e-4 rad).
            let (ta, tb) = (
                1e-4 * rp.distance(w) * w.distance(pa),
                1e-4 * rp.distance(w) * w.distance(pb),
            );
            if (sa > ta && sb < -tb) || (sa < -ta && sb > tb) {
                return;
            }
        }
        let side = if a == u32::MAX {
            0
        } else {
            let (rp, w) = (xz(self.roots[root as usize].p), xz(mesh.verts[v]));
            let sum =
                area2(rp, w, xz(mesh.verts[a as usize])) + area2(rp, w, xz(mesh.verts[b as usize]));
            if sum > 0.0 {
                1
            } else if sum < 0.0 {
                -1
            } else {
                0
            }
        };
        if self.best_stamp[v] == self.stamp && g >= self.best[v] {
            return;
        }
        self.best_stamp[v] = self.stamp;
        self.best[v] = g;
        let f = g + xz(mesh.verts[v]).distance(self.goal);
        self.push(Kind::Turn { vertex, side }, root, g, f);
    }

    fn push_interval(&mut self, root: u32, left: Vec2, right: Vec2, poly: u32, from: u32) {
        let r = self.roots[root as usize];
        let rp = xz(r.p);
        // A root on the interval's line sees nothing through it.
        if area2(rp, right, left) <= EPS_AREA || left.distance_squared(right) < 1e-10 {
            return;
        }
        let f = r.g + heuristic(rp, right, left, self.goal);
        self.push(
            Kind::Interval {
                left,
                right,
                poly,
                from,
            },
            root,
            r.g,
            f,
        );
    }

    /// From a point that sees all of convex polygon `poly` (the start inside it, or a corner
    /// that is one of its vertices): every edge is visible, every corner a possible turn.
    fn expand_fan_poly(
        &mut self,
        mesh: &NavMesh,
        root: u32,
        poly: u32,
        at_vertex: u32,
        shadow: Option<(Vec2, Vec2, f32)>,
    ) {
        let r = self.roots[root as usize];
        let rp = xz(r.p);
        // Keeps the part of segment a -> b on the shadow side of the line into the corner.
        let keep = |a: Vec2, b: Vec2| -> Option<(f32, f32)> {
            let Some((from, w, side)) = shadow else {
                return Some((0.0, 1.0));
            };
            let (ca, cb) = (
                side * area2(from, w, a) + EPS_AREA,
                side * area2(from, w, b) + EPS_AREA,
            );
            match (ca >= 0.0, cb >= 0.0) {
                (true, true) => Some((0.0, 1.0)),
                (false, false) => None,
                (true, false) => Some((0.0, ca / (ca - cb))),
                (false, true) => Some((ca / (ca - cb), 1.0)),
            }
        };
        if poly == self.goal_poly && keep(self.goal, self.goal).is_some() {
            let total = r.g + rp.distance(self.goal);
            self.push(Kind::Goal, root, total, total);
        }
        let range = mesh.range(poly as usize);
        let n = range.len();
        for k in 0..n {
            let a = mesh.indices[range.start + k];
            let b = mesh.indices[range.start + (k + 1) % n];
            let (pa, pb) = (xz(mesh.verts[a as usize]), xz(mesh.verts[b as usize]));
            if a != at_vertex && mesh.corner[a as usize] && keep(pa, pa).is_some() {
                self.push_turn(mesh, a, root, r.g + rp.distance(pa));
            }
            let q = mesh.neighbours[range.start + k];
            if q == NO_POLY || a == at_vertex || b == at_vertex {
                continue;
            }
            // Counter-clockwise edge a -> b: seen from inside, b is on the left.
            if let Some((t0, t1)) = keep(pa, pb) {
                self.push_interval(root, pa.lerp(pb, t1), pa.lerp(pb, t0), q, poly);
            }
        }
    }

    fn expand_interval(
        &mut self,
        mesh: &NavMesh,
        root: u32,
        left: Vec2,
        right: Vec2,
        poly: u32,
        from: u32,
    ) {
        let r = self.roots[root as usize];
        let rp = xz(r.p);
        if poly == self.goal_poly && in_wedge(rp, right, left, self.goal) {
            let total = r.g + rp.distance(self.goal);
            self.push(Kind::Goal, root, total, total);
        }
        let range = mesh.range(poly as usize);
        let n = range.len();
        for k in 0..n {
            let a = mesh.indices[range.start + k];
            let b = mesh.indices[range.start + (k + 1) % n];
            let (pa, pb) = (xz(mesh.verts[a as usize]), xz(mesh.verts[b as usize]));
            // Any visible corner may be a bend (Polyanya only turns at interval ends; that
            // loses turns where a portal at the corner is collinear with the root).
            if mesh.corner[a as usize]
                && pa.distance_squared(rp) > 1e-12
                && in_wedge(rp, right, left, pa)
            {
                self.push_turn(mesh, a, root, r.g + rp.distance(pa));
            }
            let q = mesh.neighbours[range.start + k];
            if q == NO_POLY || q == from {
                continue;
            }
            if let Some((t0, t1)) = clip_to_wedge(rp, right, left, pa, pb) {
                // Unclipped ends stay bit-exact vertices, so the bend test above sees them.
                let x0 = if t0 <= 0.0 { pa } else { pa.lerp(pb, t0) };
                let x1 = if t1 >= 1.0 { pb } else { pa.lerp(pb, t1) };
                self.push_interval(root, x1, x0, q, poly);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wedge_clipping_keeps_the_visible_part() {
        let apex = Vec2::ZERO;
        // Wedge opening towards +y between x = -1 and x = +1 at y = 1 (right is +x when
        // looking along +y? left of the ray towards (1,1) is the side of (-1,1)).
        let (right, left) = (Vec2::new(1.0, 1.0), Vec2::new(-1.0, 1.0));
        assert!(area2(apex, right, left) > 0.0);
        let (t0, t1) =
            clip_to_wedge(apex, right, left, Vec2::new(-4.0, 2.0), Vec2::new(4.0, 2.0)).unwrap();
        assert!(
            (t0 - 0.25).abs() < 1e-5 && (t1 - 0.75).abs() < 1e-5,
            "{t0} {t1}"
        );
        assert!(
            clip_to_wedge(apex, right, left, Vec2::new(3.0, 2.0), Vec2::new(4.0, 2.0)).is_none()
        );
    }

    #[test]
    fn heuristic_is_straight_when_the_goal_is_visible_and_bends_otherwise() {
        let root = Vec2::ZERO;
        let (right, left) = (Vec2::new(1.0, 1.0), Vec2::new(-1.0, 1.0));
        assert!((heuristic(root, right, left, Vec2::new(0.0, 5.0)) - 5.0).abs() < 1e-6);
        let g = Vec2::new(5.0, 2.0);
        let via = right.length() + right.distance(g);
        assert!((heuristic(root, right, left, g) - via).abs() < 1e-5);
    }
}
