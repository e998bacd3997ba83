//! A BVH over a scene's world triangles (built by obvhs' PLOC builder) with the queries obvhs
//! does not have: exact closest point (nodes ordered by box distance, fixed-size stack), fast
//! generalized winding numbers (Barill et al. 2018: a first-order dipole per node, exact
//! solid angles near the query) and angle-weighted pseudo-normals (Baerentzen and Aanaes 2005).

use crate::error::{Result, SdfError};
use crate::triangle::{Feature, closest_point, winding_contribution};
use glam::{Vec3, Vec3A, Vec4};
use hsi_core::{Category, ObjectId, Scene};
use std::collections::HashMap;

/// Depth limit of the traversal stack; PLOC trees over millions of triangles stay far below.
const STACK: usize = 64;
/// Barill's accuracy parameter: a node is far when the query is `BETA` node radii away.
pub const WINDING_BETA: f32 = 2.0;

#[derive(Debug, Clone, Copy)]
struct Node {
    min: Vec3A,
    max: Vec3A,
    /// Leaf: first triangle (in BVH order); inner: first child node.
    first: u32,
    /// 0 for inner nodes.
    count: u32,
}

/// A 4-wide node for closest-point queries: the binary tree collapsed two levels at a time,
/// child boxes stored per axis so one query tests four boxes with a few vector operations.
/// Empty lanes have an inverted box, whose distance is infinite.
#[derive(Debug, Clone, Copy)]
struct Node4 {
    min: [Vec4; 3],
    max: [Vec4; 3],
    /// Leaf lane: first triangle slot; inner lane: index of the child `Node4`.
    child: [u32; 4],
    /// Triangles in a leaf lane; 0 for inner and empty lanes.
    count: [u32; 4],
}

const EMPTY_LANE: u32 = u32::MAX;

/// The closest surface point to a query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closest {
    pub distance_m: f32,
    pub point: Vec3,
    /// Index of the triangle in the order of [`Scene::world_triangles`].
    pub triangle: u32,
    pub object: ObjectId,
    pub category: Category,
    pub(crate) slot: u32,
    pub(crate) feature: Feature,
}

/// Immutable acceleration structure over a scene; shared between threads.
#[derive(Debug, Clone)]
pub struct SceneBvh {
    nodes: Vec<Node>,
    wide: Vec<Node4>,
    /// Corners and unit face normal (one cache line per triangle).
    tris: Vec<[Vec3A; 4]>,
    original: Vec<u32>,
    object: Vec<ObjectId>,
    category: Vec<Category>,
    /// Per node: area-weighted normal sum, area-weighted centroid, radius around it.
    dipole: Vec<(Vec3A, Vec3A, f32)>,
    /// Per triangle (BVH order): face, three vertex and three edge pseudo-normals.
    pseudo: Vec<[Vec3A; 7]>,
    /// Per triangle (BVH order): borders a hole.
    open: Vec<bool>,
}

impl SceneBvh {
    /// Builds the BVH over all world triangles of `scene`.
    pub fn build(scene: &Scene) -> Result<SceneBvh> {
        let mut tris = Vec::with_capacity(scene.triangle_count());
        let mut object = Vec::with_capacity(tris.capacity());
        let mut category = Vec::with_capacity(tris.capacity());
        for t in scene.world_triangles() {
            if t.positions.iter().any(|p| !p.is_finite()) {
                let name = scene
                    .object(t.object)
                    .map(|o| o.name.clone())
                    .unwrap_or_default();
                return Err(SdfError::NonFinite { object: name });
            }
            tris.push(t.positions);
            object.push(t.object);
            category.push(t.category);
        }
        Self::from_triangles(&tris, &object, &category)
    }

    /// Builds from raw triangles with their object ids and categories.
    pub fn from_triangles(
        tris: &[[Vec3; 3]],
        object: &[ObjectId],
        category: &[Category],
    ) -> Result<SceneBvh> {
        if tris.is_empty() {
            return Err(SdfError::EmptyScene);
        }
        if tris.iter().flatten().any(|p| !p.is_finite()) {
            return Err(SdfError::NonFinite {
                object: "<triangles>".to_string(),
            });
        }
        let obv: Vec<obvhs::triangle::Triangle> = tris
            .iter()
            .map(|t| obvhs::triangle::Triangle {
                v0: t[0].into(),
                v1: t[1].into(),
                v2: t[2].into(),
            })
            .collect();
        let mut build_time = std::time::Duration::ZERO;
        let bvh = obvhs::bvh2::builder::build_bvh2_from_tris(
            &obv,
            obvhs::BvhBuildParams {
                max_prims_per_leaf: 4,
                ..obvhs::BvhBuildParams::slow_build()
            },
            &mut build_time,
        );
        let nodes: Vec<Node> = bvh
            .nodes
            .iter()
            .map(|n| Node {
                min: n.aabb.min,
                max: n.aabb.max,
                first: n.first_index,
                count: n.prim_count,
            })
            .collect();
        let original: Vec<u32> = bvh.primitive_indices.clone();
        let ordered: Vec<[Vec3A; 4]> = original
            .iter()
            .map(|&i| {
                let [a, b, c] = tris[i as usize].map(Vec3A::from);
                [a, b, c, (b - a).cross(c - a).normalize_or_zero()]
            })
            .collect();
        let mut out = SceneBvh {
            wide: Vec::new(),
            nodes,
            original: original.clone(),
            object: original.iter().map(|&i| object[i as usize]).collect(),
            category: original.iter().map(|&i| category[i as usize]).collect(),
            tris: ordered,
            dipole: Vec::new(),
            pseudo: Vec::new(),
            open: Vec::new(),
        };
        out.wide = out.collapse_to_wide();
        out.dipole = out.compute_dipoles();
        (out.pseudo, out.open) = out.compute_pseudo_normals();
        Ok(out)
    }

    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Heap bytes held by the BVH and its per-triangle data.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        self.nodes.len() * (size_of::<Node>() + size_of::<(Vec3A, Vec3A, f32)>())
            + self.wide.len() * size_of::<Node4>()
            + self.tris.len()
                * (size_of::<[Vec3A; 3]>()
                    + size_of::<[Vec3A; 7]>()
                    + size_of::<bool>()
                    + size_of::<u32>()
                    + size_of::<ObjectId>()
                    + size_of::<Category>())
    }

    /// Collapses the binary tree into 4-wide nodes (root first).
    fn collapse_to_wide(&self) -> Vec<Node4> {
        let mut wide = Vec::with_capacity(self.nodes.len() / 2 + 1);
        // A single-leaf tree still gets one wide node holding that leaf.
        self.collapse_node(0, &mut wide);
        wide
    }

    fn collapse_node(&self, root: usize, wide: &mut Vec<Node4>) -> u32 {
        let area = |n: &Node| {
            let d = n.max - n.min;
            d.x * d.y + d.y * d.z + d.z * d.x
        };
        let mut lanes: Vec<usize> = if self.nodes[root].count > 0 {
            vec![root]
        } else {
            let f = self.nodes[root].first as usize;
            vec![f, f + 1]
        };
        while lanes.len() < 4 {
            let Some((pos, _)) = lanes
                .iter()
                .enumerate()
                .filter(|(_, i)| self.nodes[**i].count == 0)
                .max_by(|a, b| area(&self.nodes[*a.1]).total_cmp(&area(&self.nodes[*b.1])))
            else {
                break;
            };
            let f = self.nodes[lanes[pos]].first as usize;
            lanes[pos] = f;
            lanes.push(f + 1);
        }
        let me = wide.len();
        wide.push(Node4 {
            min: [Vec4::splat(f32::INFINITY); 3],
            max: [Vec4::splat(f32::NEG_INFINITY); 3],
            child: [EMPTY_LANE; 4],
            count: [0; 4],
        });
        for (lane, &i) in lanes.iter().enumerate() {
            let n = self.nodes[i];
            let (child, count) = if n.count > 0 {
                (n.first, n.count)
            } else {
                (self.collapse_node(i, wide), 0)
            };
            let w = &mut wide[me];
            for a in 0..3 {
                w.min[a][lane] = n.min[a];
                w.max[a][lane] = n.max[a];
            }
            w.child[lane] = child;
            w.count[lane] = count;
        }
        me as u32
    }

    fn compute_dipoles(&self) -> Vec<(Vec3A, Vec3A, f32)> {
        let mut out = vec![(Vec3A::ZERO, Vec3A::ZERO, 0.0); self.nodes.len()];
        // Children come after parents in obvhs' layout? Not guaranteed: recurse explicitly.
        fn visit(b: &SceneBvh, i: usize, out: &mut [(Vec3A, Vec3A, f32)]) -> (Vec3A, Vec3A, f32) {
            let n = b.nodes[i];
            let (normal, weighted, area) = if n.count > 0 {
                let mut normal = Vec3A::ZERO;
                let mut weighted = Vec3A::ZERO;
                let mut area = 0.0;
                for t in &b.tris[n.first as usize..(n.first + n.count) as usize] {
                    let cross = (t[1] - t[0]).cross(t[2] - t[0]);
                    let a = 0.5 * cross.length();
                    normal += 0.5 * cross;
                    weighted += (t[0] + t[1] + t[2]) / 3.0 * a;
                    area += a;
                }
                (normal, weighted, area)
            } else {
                let l = visit(b, n.first as usize, out);
                let r = visit(b, n.first as usize + 1, out);
                (l.0 + r.0, l.1 + r.1, l.2 + r.2)
            };
            let centre = if area > 0.0 {
                weighted / area
            } else {
                (n.min + n.max) * 0.5
            };
            // Radius: farthest box corner from the centre.
            let radius = (centre - n.min).abs().max((n.max - centre).abs()).length();
            out[i] = (normal, centre, radius);
            (normal, weighted, area)
        }
        visit(self, 0, &mut out);
        out
    }

    /// Pseudo-normals per triangle, and whether the triangle has an open edge (one used by an
    /// odd number of triangles after welding): such triangles border holes.
    fn compute_pseudo_normals(&self) -> (Vec<[Vec3A; 7]>, Vec<bool>) {
        // Weld corners by exact position, so separate objects and split vertices share.
        let key = |p: Vec3A| (p.x.to_bits(), p.y.to_bits(), p.z.to_bits());
        let mut ids: HashMap<(u32, u32, u32), u32> = HashMap::new();
        let corner_ids: Vec<[u32; 3]> = self
            .tris
            .iter()
            .map(|t| {
                [t[0], t[1], t[2]].map(|p| {
                    let next = ids.len() as u32;
                    *ids.entry(key(p)).or_insert(next)
                })
            })
            .collect();
        let mut vertex_n = vec![Vec3A::ZERO; ids.len()];
        let mut edge_n: HashMap<(u32, u32), (Vec3A, u32)> = HashMap::new();
        let face: Vec<Vec3A> = self
            .tris
            .iter()
            .map(|t| (t[1] - t[0]).cross(t[2] - t[0]).normalize_or_zero())
            .collect();
        for (ti, t) in self.tris.iter().enumerate() {
            let c = corner_ids[ti];
            for k in 0..3 {
                let (a, b, o) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let angle = (b - a)
                    .normalize_or_zero()
                    .dot((o - a).normalize_or_zero())
                    .clamp(-1.0, 1.0)
                    .acos();
                vertex_n[c[k] as usize] += face[ti] * angle;
                let e = (c[k].min(c[(k + 1) % 3]), c[k].max(c[(k + 1) % 3]));
                let entry = edge_n.entry(e).or_insert((Vec3A::ZERO, 0));
                entry.0 += face[ti];
                entry.1 += 1;
            }
        }
        let edge = |ti: usize, k: usize| {
            let c = corner_ids[ti];
            let key = (c[k].min(c[(k + 1) % 3]), c[k].max(c[(k + 1) % 3]));
            edge_n.get(&key).copied().unwrap_or((face[ti], 1))
        };
        let pseudo = (0..self.tris.len())
            .map(|ti| {
                let c = corner_ids[ti];
                [
                    face[ti],
                    vertex_n[c[0] as usize],
                    vertex_n[c[1] as usize],
                    vertex_n[c[2] as usize],
                    edge(ti, 0).0,
                    edge(ti, 1).0,
                    edge(ti, 2).0,
                ]
            })
            .collect();
        let open = (0..self.tris.len())
            .map(|ti| (0..3).any(|k| edge(ti, k).1 % 2 == 1))
            .collect();
        (pseudo, open)
    }

    /// Whether the triangle in BVH slot `slot` borders a hole (has an open edge).
    pub(crate) fn slot_is_open(&self, slot: u32) -> bool {
        self.open[slot as usize]
    }

    /// Whether every edge is shared by an even number of triangles (no holes).
    pub fn is_closed(&self) -> bool {
        !self.open.iter().any(|&o| o)
    }

    /// The exact closest surface point to `p`.
    pub fn closest(&self, p: Vec3) -> Closest {
        // A tree with at least one triangle always yields a hit.
        self.closest_within(p, f32::INFINITY)
            .unwrap_or_else(|| self.closest_brute_force(p))
    }

    /// The closest surface point within `max_distance_m`, if any.
    pub fn closest_within(&self, p: Vec3, max_distance_m: f32) -> Option<Closest> {
        self.closest_from(p, max_distance_m, None)
    }

    /// Closest points of many queries into `out` (same order as `points`). Queries run in
    /// Morton order, each starting from the previous answer's triangle as an upper bound, so
    /// nearby queries share cache lines and prune early; the answers are those of
    /// [`SceneBvh::closest`].
    pub fn closest_batch(&self, points: &[Vec3], out: &mut Vec<Closest>) {
        out.clear();
        if points.is_empty() {
            return;
        }
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in points.iter().filter(|p| p.is_finite()) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let scale = 1023.0 / (hi - lo).max_element().max(1e-6);
        let spread = |v: u32| -> u64 {
            let mut x = v as u64 & 0x3ff;
            x = (x | (x << 16)) & 0x0300_00ff;
            x = (x | (x << 8)) & 0x0300_f00f;
            x = (x | (x << 4)) & 0x030c_30c3;
            (x | (x << 2)) & 0x0924_9249
        };
        let mut order: Vec<(u64, u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let c = ((*p - lo) * scale).max(Vec3::ZERO).min(Vec3::splat(1023.0));
                let code = if p.is_finite() {
                    spread(c.x as u32) | (spread(c.y as u32) << 1) | (spread(c.z as u32) << 2)
                } else {
                    u64::MAX
                };
                (code, i as u32)
            })
            .collect();
        order.sort_unstable();
        let placeholder = self.closest_brute_force(points[0]);
        out.resize(points.len(), placeholder);
        let mut seed = None;
        for &(_, i) in &order {
            let c = self
                .closest_from(points[i as usize], f32::INFINITY, seed)
                .unwrap_or_else(|| self.closest_brute_force(points[i as usize]));
            seed = Some(c.slot);
            out[i as usize] = c;
        }
    }

    /// The traversal, optionally seeded with a triangle whose distance bounds the answer.
    fn closest_from(&self, p: Vec3, max_distance_m: f32, seed: Option<u32>) -> Option<Closest> {
        let q = Vec3A::from(p);
        let (qx, qy, qz) = (Vec4::splat(q.x), Vec4::splat(q.y), Vec4::splat(q.z));
        let mut best_d2 = if max_distance_m.is_finite() {
            max_distance_m * max_distance_m
        } else {
            f32::INFINITY
        };
        let mut best: Option<(u32, Vec3A, Feature)> = None;
        if let Some(slot) = seed {
            let t = &self.tris[slot as usize];
            let (c, f) = closest_point(q, t[0], t[1], t[2]);
            let d2 = (c - q).length_squared();
            if d2 < best_d2 {
                best_d2 = d2;
                best = Some((slot, c, f));
            }
        }
        // Entries carry their box distance so a popped node is pruned without recomputing it.
        let mut stack = [(0u32, 0.0f32); STACK];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let (i, d2) = stack[top];
            if d2 >= best_d2 {
                continue;
            }
            let w = &self.wide[i as usize];
            let dx = (w.min[0] - qx).max(qx - w.max[0]).max(Vec4::ZERO);
            let dy = (w.min[1] - qy).max(qy - w.max[1]).max(Vec4::ZERO);
            let dz = (w.min[2] - qz).max(qz - w.max[2]).max(Vec4::ZERO);
            let lane_d2 = (dx * dx + dy * dy + dz * dz).to_array();
            // Ties (the query inside several boxes, common on flat, finely meshed floors)
            // are broken by the distance to the box centre.
            let (cx, cy, cz) = (
                (w.min[0] + w.max[0]) * 0.5 - qx,
                (w.min[1] + w.max[1]) * 0.5 - qy,
                (w.min[2] + w.max[2]) * 0.5 - qz,
            );
            let key = (Vec4::from(lane_d2) + (cx * cx + cy * cy + cz * cz) * 1e-3).to_array();
            // Lanes nearest first.
            let mut order = [0usize, 1, 2, 3];
            // A five-comparator sorting network for four lanes.
            for (a, b) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
                if key[order[b]] < key[order[a]] {
                    order.swap(a, b);
                }
            }
            let mut inner = [(0u32, 0.0f32); 4];
            let mut n_inner = 0;
            for &lane in &order {
                let d = lane_d2[lane];
                if d >= best_d2 || w.child[lane] == EMPTY_LANE {
                    continue;
                }
                let count = w.count[lane];
                if count == 0 {
                    inner[n_inner] = (w.child[lane], d);
                    n_inner += 1;
                    continue;
                }
                let first = w.child[lane];
                for slot in first..first + count {
                    let t = &self.tris[slot as usize];
                    // The plane is never farther than the triangle: a cheap reject.
                    let plane = t[3].dot(q - t[0]);
                    if plane * plane >= best_d2 {
                        continue;
                    }
                    let (c, f) = closest_point(q, t[0], t[1], t[2]);
                    let d2 = (c - q).length_squared();
                    if d2 < best_d2 {
                        best_d2 = d2;
                        best = Some((slot, c, f));
                    }
                }
            }
            if top + n_inner > STACK {
                // Pathologically deep tree: answer by brute force rather than overflow.
                let c = self.closest_brute_force(p);
                return (c.distance_m <= max_distance_m).then_some(c);
            }
            // Push far to near so the nearest is popped next.
            for &(child, d) in inner[..n_inner].iter().rev() {
                if d < best_d2 {
                    stack[top] = (child, d);
                    top += 1;
                }
            }
        }
        best.map(|(slot, c, f)| self.make_closest(slot, c, f, best_d2.sqrt()))
    }

    fn make_closest(&self, slot: u32, c: Vec3A, feature: Feature, d: f32) -> Closest {
        let s = slot as usize;
        Closest {
            distance_m: d,
            point: c.into(),
            triangle: self.original[s],
            object: self.object[s],
            category: self.category[s],
            slot,
            feature,
        }
    }

    /// Reference answer: every triangle tested (for tests and baselines).
    pub fn closest_brute_force(&self, p: Vec3) -> Closest {
        let q = Vec3A::from(p);
        let mut best = (f32::INFINITY, 0u32, q, Feature::Face);
        for (slot, t) in self.tris.iter().enumerate() {
            let (c, f) = closest_point(q, t[0], t[1], t[2]);
            let d2 = (c - q).length_squared();
            if d2 < best.0 {
                best = (d2, slot as u32, c, f);
            }
        }
        self.make_closest(best.1, best.2, best.3, best.0.sqrt())
    }

    /// Distance from `p` to the triangle in BVH slot `slot`.
    pub(crate) fn distance_to_slot(&self, p: Vec3A, slot: u32) -> f32 {
        let t = &self.tris[slot as usize];
        (closest_point(p, t[0], t[1], t[2]).0 - p).length()
    }

    pub(crate) fn slot_category(&self, slot: u32) -> Category {
        self.category[slot as usize]
    }

    pub(crate) fn slot_triangles(&self) -> &[[Vec3A; 4]] {
        &self.tris
    }

    /// Generalized winding number at `p` (about 1 inside closed surfaces, 0 outside, and a
    /// smooth value in between around holes), with Barill's far-field approximation.
    pub fn winding_number(&self, p: Vec3) -> f32 {
        let q = Vec3A::from(p);
        let mut w = 0.0f32;
        let mut stack = [0u32; STACK];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let i = stack[top] as usize;
            let (normal, centre, radius) = self.dipole[i];
            let d = centre - q;
            let dist = d.length();
            if dist > WINDING_BETA * radius {
                w += normal.dot(d) / (4.0 * std::f32::consts::PI * dist * dist * dist);
                continue;
            }
            let n = self.nodes[i];
            if n.count > 0 || top + 2 > STACK {
                w += self.exact_winding_of_node(i, q);
                continue;
            }
            stack[top] = n.first;
            stack[top + 1] = n.first + 1;
            top += 2;
        }
        w
    }

    fn exact_winding_of_node(&self, i: usize, q: Vec3A) -> f32 {
        let n = self.nodes[i];
        if n.count > 0 {
            return self.tris[n.first as usize..(n.first + n.count) as usize]
                .iter()
                .map(|t| winding_contribution(q, t[0], t[1], t[2]))
                .sum();
        }
        self.exact_winding_of_node(n.first as usize, q)
            + self.exact_winding_of_node(n.first as usize + 1, q)
    }

    /// Exact winding number summed over every triangle (reference for tests).
    pub fn winding_number_exact(&self, p: Vec3) -> f32 {
        let q = Vec3A::from(p);
        self.tris
            .iter()
            .map(|t| winding_contribution(q, t[0], t[1], t[2]))
            .sum()
    }

    /// Whether `p` is outside according to the pseudo-normal of the closest feature.
    pub fn outside_by_pseudo_normal(&self, p: Vec3, closest: &Closest) -> bool {
        let n = self.pseudo[closest.slot as usize];
        let normal = match closest.feature {
            Feature::Face => n[0],
            Feature::Vertex(k) => n[1 + k as usize],
            Feature::Edge(k) => n[4 + k as usize],
        };
        normal.dot(Vec3A::from(p) - Vec3A::from(closest.point)) >= 0.0
    }

    /// Pseudo-normal outside test against one triangle (by BVH slot).
    pub(crate) fn outside_by_pseudo_normal_slot(&self, p: Vec3, slot: u32) -> bool {
        let t = &self.tris[slot as usize];
        let (c, feature) = closest_point(Vec3A::from(p), t[0], t[1], t[2]);
        let closest = self.make_closest(slot, c, feature, 0.0);
        self.outside_by_pseudo_normal(p, &closest)
    }
}
