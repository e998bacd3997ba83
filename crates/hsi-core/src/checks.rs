//! Independent checks of a scene's physical plausibility: pieces that overlap, pieces that do
//! not stand on the floor, anchors with no support under them, and anchors a character cannot
//! reach. The room generator uses [`WalkGrid`] to reject layouts; tests and `hsi scene check`
//! use [`check_scene`] on any scene.
//!
//! Reachability works on the scene's actual triangles, not on the generator's footprints: a
//! floor cell is blocked when any triangle of a non-floor object that spans the agent's height
//! band comes closer (horizontally) than the agent radius to the cell centre.

use crate::anchor::Anchor;
use crate::category::Category;
use crate::geometry::OrientedBox;
use crate::scene::{ObjectId, Scene};
use glam::{Vec2, Vec3};
use serde::Serialize;

/// The cylinder a character occupies, and the grid resolution of the reachability test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AgentSpec {
    pub radius_m: f32,
    pub height_m: f32,
    /// Geometry lower than this (rugs, thresholds) does not block.
    pub step_height_m: f32,
    pub cell_m: f32,
}

impl Default for AgentSpec {
    /// The default navmesh agent: radius 0.3 m, height 1.8 m, on a 5 cm grid.
    fn default() -> Self {
        AgentSpec {
            radius_m: 0.3,
            height_m: 1.8,
            step_height_m: 0.05,
            cell_m: 0.05,
        }
    }
}

/// A floor occupancy grid with connected components of free cells.
#[derive(Debug, Clone)]
pub struct WalkGrid {
    origin: Vec2,
    cell_m: f32,
    nx: usize,
    nz: usize,
    /// Component id per cell; `u32::MAX` for blocked cells.
    component: Vec<u32>,
    main: Option<u32>,
}

impl WalkGrid {
    /// Rasterises the floor objects and obstacles of `scene`.
    pub fn build(scene: &Scene, agent: &AgentSpec) -> WalkGrid {
        let floor = scene
            .objects()
            .iter()
            .filter(|o| o.category == Category::Floor)
            .fold(crate::geometry::Aabb::EMPTY, |b, o| {
                b.union(&o.world_aabb())
            });
        let cell = agent.cell_m;
        if floor.is_empty() {
            return WalkGrid {
                origin: Vec2::ZERO,
                cell_m: cell,
                nx: 0,
                nz: 0,
                component: Vec::new(),
                main: None,
            };
        }
        let origin = Vec2::new(floor.min.x, floor.min.z);
        let nx = ((floor.max.x - floor.min.x) / cell).ceil().max(1.0) as usize;
        let nz = ((floor.max.z - floor.min.z) / cell).ceil().max(1.0) as usize;
        let floor_top = floor.max.y;
        // Like Recast's border erosion: the agent's centre stays a radius inside the floor.
        let mut blocked = vec![false; nx * nz];
        let edge = (agent.radius_m / cell).ceil() as usize;
        for k in 0..nz {
            for i in 0..nx {
                if i < edge || k < edge || i + edge >= nx || k + edge >= nz {
                    blocked[k * nx + i] = true;
                }
            }
        }
        let lo = floor_top + agent.step_height_m;
        let hi = floor_top + agent.height_m;
        let r = agent.radius_m;
        for tri in scene.world_triangles() {
            if tri.category == Category::Floor {
                continue;
            }
            let p = tri.positions;
            let (ymin, ymax) = (
                p[0].y.min(p[1].y).min(p[2].y),
                p[0].y.max(p[1].y).max(p[2].y),
            );
            if ymax < lo || ymin > hi {
                continue;
            }
            let t2 = p.map(|v| Vec2::new(v.x, v.z));
            let bmin = t2[0].min(t2[1]).min(t2[2]) - Vec2::splat(r);
            let bmax = t2[0].max(t2[1]).max(t2[2]) + Vec2::splat(r);
            let i0 = (((bmin.x - origin.x) / cell).floor().max(0.0)) as usize;
            let k0 = (((bmin.y - origin.y) / cell).floor().max(0.0)) as usize;
            let i1 = (((bmax.x - origin.x) / cell).ceil().max(0.0) as usize).min(nx);
            let k1 = (((bmax.y - origin.y) / cell).ceil().max(0.0) as usize).min(nz);
            for k in k0..k1 {
                for i in i0..i1 {
                    let idx = k * nx + i;
                    if blocked[idx] {
                        continue;
                    }
                    let c = origin + Vec2::new((i as f32 + 0.5) * cell, (k as f32 + 0.5) * cell);
                    if point_triangle_distance_2d(c, t2) < r {
                        blocked[idx] = true;
                    }
                }
            }
        }
        let (component, main) = label_components(&blocked, nx, nz);
        WalkGrid {
            origin,
            cell_m: cell,
            nx,
            nz,
            component,
            main,
        }
    }

    fn cell_of(&self, p: Vec3) -> Option<usize> {
        let q = (Vec2::new(p.x, p.z) - self.origin) / self.cell_m;
        if q.x < 0.0 || q.y < 0.0 {
            return None;
        }
        let (i, k) = (q.x as usize, q.y as usize);
        (i < self.nx && k < self.nz).then_some(k * self.nx + i)
    }

    /// Whether a character standing at `p` is on the largest connected free area.
    pub fn is_reachable(&self, p: Vec3) -> bool {
        match (self.cell_of(p), self.main) {
            (Some(c), Some(m)) => self.component[c] == m,
            _ => false,
        }
    }

    /// Whether any stand point of a world-space anchor is reachable.
    pub fn anchor_reachable(&self, anchor: &Anchor) -> bool {
        anchor.stand_points().iter().any(|&p| self.is_reachable(p))
    }

    /// Number of free cells on the main component.
    pub fn reachable_cells(&self) -> usize {
        match self.main {
            Some(m) => self.component.iter().filter(|&&c| c == m).count(),
            None => 0,
        }
    }
}

fn point_triangle_distance_2d(p: Vec2, t: [Vec2; 3]) -> f32 {
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    if area.abs() > 1e-12 {
        let s = area.signum();
        let inside = (0..3).all(|i| s * (t[(i + 1) % 3] - t[i]).perp_dot(p - t[i]) >= 0.0);
        if inside {
            return 0.0;
        }
    }
    (0..3)
        .map(|i| {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            let ab = b - a;
            let u = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
            p.distance(a + ab * u)
        })
        .fold(f32::INFINITY, f32::min)
}

/// 4-connected components of free cells; returns labels and the largest component.
fn label_components(blocked: &[bool], nx: usize, nz: usize) -> (Vec<u32>, Option<u32>) {
    let mut label = vec![u32::MAX; blocked.len()];
    let mut sizes: Vec<usize> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..blocked.len() {
        if blocked[start] || label[start] != u32::MAX {
            continue;
        }
        let id = sizes.len() as u32;
        let mut size = 0;
        label[start] = id;
        stack.push(start);
        while let Some(c) = stack.pop() {
            size += 1;
            let (i, k) = (c % nx, c / nx);
            let mut visit = |n: usize| {
                if !blocked[n] && label[n] == u32::MAX {
                    label[n] = id;
                    stack.push(n);
                }
            };
            if i > 0 {
                visit(c - 1);
            }
            if i + 1 < nx {
                visit(c + 1);
            }
            if k > 0 {
                visit(c - nx);
            }
            if k + 1 < nz {
                visit(c + nx);
            }
        }
        sizes.push(size);
    }
    let main = sizes
        .iter()
        .enumerate()
        .max_by_key(|(_, s)| **s)
        .map(|(i, _)| i as u32);
    (label, main)
}

/// Whether two oriented boxes intersect (separating-axis test over the 15 candidate axes).
/// Boxes that only touch within `tolerance_m` do not count.
pub fn boxes_overlap(a: &OrientedBox, b: &OrientedBox, tolerance_m: f32) -> bool {
    let aa = a.axes();
    let ba = b.axes();
    let a_axes = [aa.x_axis, aa.y_axis, aa.z_axis];
    let b_axes = [ba.x_axis, ba.y_axis, ba.z_axis];
    let d = b.center - a.center;
    let mut axes: Vec<Vec3> = Vec::with_capacity(15);
    axes.extend(a_axes);
    axes.extend(b_axes);
    for x in a_axes {
        for y in b_axes {
            let c = x.cross(y);
            if c.length_squared() > 1e-8 {
                axes.push(c.normalize());
            }
        }
    }
    let ha = a.half_extents_m.to_array();
    let hb = b.half_extents_m.to_array();
    for axis in axes {
        let ra: f32 = (0..3).map(|i| ha[i] * a_axes[i].dot(axis).abs()).sum();
        let rb: f32 = (0..3).map(|i| hb[i] * b_axes[i].dot(axis).abs()).sum();
        if d.dot(axis).abs() > ra + rb - tolerance_m {
            return false;
        }
    }
    true
}

/// One problem found by [`check_scene`].
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "problem", rename_all = "snake_case")]
pub enum Problem {
    Overlap {
        a: ObjectId,
        b: ObjectId,
    },
    NotOnFloor {
        object: ObjectId,
        gap_m: f32,
    },
    UnsupportedAnchor {
        object: ObjectId,
        anchor: usize,
        height_m: Option<f32>,
    },
    UnreachableAnchor {
        object: ObjectId,
        anchor: usize,
    },
}

/// Totals of a check, for reports.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct CheckReport {
    pub pieces: usize,
    pub anchors: usize,
    pub sit_anchors: usize,
    /// Largest height of a sit anchor above the surface under it.
    pub max_sit_height_above_support_m: f32,
    pub problems: Vec<Problem>,
}

/// How far above a support surface an anchor may be.
pub const MAX_ANCHOR_SUPPORT_GAP_M: f32 = 0.02;

/// Runs every check on `scene`. Pieces are the objects that are neither floor nor wall.
pub fn check_scene(scene: &Scene, agent: &AgentSpec) -> CheckReport {
    let mut report = CheckReport::default();
    let is_piece = |c: Category| !matches!(c, Category::Floor | Category::Wall);
    let floor_top = scene
        .objects()
        .iter()
        .filter(|o| o.category == Category::Floor)
        .map(|o| o.world_aabb().max.y)
        .fold(f32::NEG_INFINITY, f32::max);
    let boxes: Vec<_> = scene
        .objects()
        .iter()
        .map(|o| (o.id, o.category, o.oriented_box()))
        .collect();
    for (i, (ia, ca, ba)) in boxes.iter().enumerate() {
        for (ib, cb, bb) in &boxes[i + 1..] {
            let relevant = (is_piece(*ca) || is_piece(*cb))
                && *ca != Category::Floor
                && *cb != Category::Floor;
            if relevant && boxes_overlap(ba, bb, 1e-4) {
                report.problems.push(Problem::Overlap { a: *ia, b: *ib });
            }
        }
    }
    let grid = WalkGrid::build(scene, agent);
    for o in scene.objects().iter().filter(|o| is_piece(o.category)) {
        report.pieces += 1;
        let gap = o.world_aabb().min.y - floor_top;
        if !gap.is_finite() || gap.abs() > 1e-3 {
            report.problems.push(Problem::NotOnFloor {
                object: o.id,
                gap_m: gap,
            });
        }
        for (k, a) in o.world_anchors().iter().enumerate() {
            report.anchors += 1;
            let points: Vec<Vec3> = match *a {
                Anchor::Sit { pelvis, .. } => vec![pelvis],
                Anchor::Lie { pelvis, head } => vec![pelvis, head],
                Anchor::Grab { .. } => Vec::new(),
            };
            for p in points {
                let lift = 0.005;
                let h = scene
                    .raycast(p + Vec3::Y * lift, Vec3::NEG_Y, 2.0)
                    .filter(|hit| hit.normal.y.abs() > 0.7)
                    .map(|hit| hit.t - lift);
                if matches!(a, Anchor::Sit { .. }) {
                    report.max_sit_height_above_support_m = report
                        .max_sit_height_above_support_m
                        .max(h.unwrap_or(f32::INFINITY));
                }
                if !h.is_some_and(|h| (-1e-4..=MAX_ANCHOR_SUPPORT_GAP_M).contains(&h)) {
                    report.problems.push(Problem::UnsupportedAnchor {
                        object: o.id,
                        anchor: k,
                        height_m: h,
                    });
                }
            }
            if matches!(a, Anchor::Sit { .. }) {
                report.sit_anchors += 1;
            }
            if !grid.anchor_reachable(a) {
                report.problems.push(Problem::UnreachableAnchor {
                    object: o.id,
                    anchor: k,
                });
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Transform;
    use crate::procedural::FurnitureSpec;
    use crate::procedural::furniture::{BoxParams, FloorParams, WallParams};
    use glam::Quat;

    fn room_with_divider(gap_m: f32) -> Scene {
        let mut s = Scene::new("t");
        s.add_procedural(
            "floor",
            FurnitureSpec::Floor(FloorParams {
                size_x_m: 4.0,
                size_z_m: 4.0,
            }),
            Transform::IDENTITY,
        )
        .unwrap();
        // A wall across the room at x = 0 with a door of `gap_m` at the +Z side.
        let len = 4.0 - gap_m;
        s.add_procedural(
            "divider",
            FurnitureSpec::Wall(WallParams {
                length_m: len,
                height_m: 2.0,
                thickness_m: 0.1,
            }),
            Transform::from_translation_yaw(
                Vec3::new(0.0, 0.0, -2.0 + len / 2.0),
                std::f32::consts::FRAC_PI_2,
            ),
        )
        .unwrap();
        s
    }

    #[test]
    fn flood_fill_sees_doors_wide_enough_for_the_agent() {
        let agent = AgentSpec::default();
        let open = WalkGrid::build(&room_with_divider(0.8), &agent);
        assert!(open.is_reachable(Vec3::new(-1.0, 0.0, -1.0)));
        assert!(open.is_reachable(Vec3::new(1.0, 0.0, -1.0)));
        // A 0.5 m door is narrower than the 0.6 m agent: the two halves split.
        let closed = WalkGrid::build(&room_with_divider(0.5), &agent);
        let left = closed.is_reachable(Vec3::new(-1.0, 0.0, -1.0));
        let right = closed.is_reachable(Vec3::new(1.0, 0.0, -1.0));
        assert!(left != right);
        // Next to the divider (closer than the radius) is never reachable.
        assert!(!open.is_reachable(Vec3::new(0.2, 0.0, -1.0)));
    }

    #[test]
    fn obb_overlap_agrees_with_rotated_boxes() {
        let a = OrientedBox {
            center: Vec3::ZERO,
            half_extents_m: Vec3::new(1.0, 0.5, 0.5),
            rotation: Quat::IDENTITY,
        };
        let mut b = OrientedBox {
            center: Vec3::new(2.05, 0.0, 0.0),
            half_extents_m: Vec3::new(1.0, 0.5, 0.5),
            rotation: Quat::IDENTITY,
        };
        assert!(!boxes_overlap(&a, &b, 0.0));
        // Rotated by 45 degrees its corner reaches x = 2.05 - 1.06 < 1.
        b.rotation = Quat::from_rotation_y(std::f32::consts::FRAC_PI_4);
        assert!(boxes_overlap(&a, &b, 0.0));
    }

    #[test]
    fn check_finds_overlap_and_floating_pieces() {
        let mut s = room_with_divider(1.0);
        let bx = FurnitureSpec::Box(BoxParams {
            size_m: Vec3::new(0.5, 0.35, 0.3),
        });
        s.add_procedural(
            "a",
            bx.clone(),
            Transform::from_translation_yaw(Vec3::new(-1.0, 0.0, 0.0), 0.0),
        )
        .unwrap();
        s.add_procedural(
            "b",
            bx.clone(),
            Transform::from_translation_yaw(Vec3::new(-0.9, 0.0, 0.1), 0.0),
        )
        .unwrap();
        s.add_procedural(
            "c",
            bx,
            Transform::from_translation_yaw(Vec3::new(1.0, 0.3, 0.0), 0.0),
        )
        .unwrap();
        let r = check_scene(&s, &AgentSpec::default());
        assert!(
            r.problems
                .iter()
                .any(|p| matches!(p, Problem::Overlap { .. }))
        );
        assert!(
            r.problems
                .iter()
                .any(|p| matches!(p, Problem::NotOnFloor { object, .. } if object.0 == 5))
        );
    }

    #[test]
    fn anchor_above_or_inside_its_seat_is_unsupported() {
        let mut s = room_with_divider(1.0);
        let stool = FurnitureSpec::LowStool(crate::procedural::furniture::StoolParams {
            seat_height_m: 0.45,
            top_size_m: 0.35,
            leg_size_m: 0.035,
        });
        let at = Transform::from_translation_yaw(Vec3::new(-1.0, 0.0, 0.0), 0.0);
        let id = s.add_procedural("stool", stool, at).unwrap();
        assert!(check_scene(&s, &AgentSpec::default()).problems.is_empty());
        for dy in [0.05, -0.01] {
            let mut moved = s.clone();
            let o = &mut moved.objects_mut()[id.0 as usize - 1];
            if let Anchor::Sit { pelvis, .. } = &mut o.anchors[0] {
                pelvis.y += dy;
            }
            let r = check_scene(&moved, &AgentSpec::default());
            assert!(
                r.problems
                    .iter()
                    .any(|p| matches!(p, Problem::UnsupportedAnchor { .. })),
                "dy {dy}: {:?}",
                r.problems
            );
        }
    }
}
