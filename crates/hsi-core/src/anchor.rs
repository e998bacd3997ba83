//! Interaction anchors: where a body can sit, lie or grab on an object.
//!
//! Anchors are stored in the object's frame and carried into the world with the object.
//! Procedural furniture computes them exactly from its parameters; imported meshes get them
//! from a sidecar JSON or from [`estimate_anchors`], which looks for the largest upward-facing
//! surface in the seat band (0.30-0.70 m above the object's base) or the bed band
//! (0.30-0.80 m).

use crate::category::Category;
use crate::geometry::{Aabb, ray_triangle, triangle_area};
use crate::mesh::TriMesh;
use glam::{Mat4, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Height band above the object's base searched for seats.
pub const SEAT_BAND_M: (f32, f32) = (0.30, 0.70);
/// Height band above the object's base searched for mattresses.
pub const BED_BAND_M: (f32, f32) = (0.30, 0.80);
/// Horizontal pelvis-to-head distance of a lying adult (SMPL-X-sized body).
pub const PELVIS_TO_HEAD_M: f32 = 0.60;
/// Distances in front of a seat's pelvis target where a character may stand before sitting.
pub const SIT_STAND_DISTANCES_M: (f32, f32) = (0.45, 1.20);

/// One way a body can use an object. Positions are in the object frame (Y up).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Anchor {
    /// `pelvis`: the point of the seat surface under the pelvis (controllers add their own
    /// skeleton's pelvis-over-seat offset); `facing`: horizontal unit direction the seated
    /// body faces.
    Sit { pelvis: Vec3, facing: Vec3 },
    /// Lying on the back (facing up): `pelvis` and `head` are points on the lying surface.
    Lie { pelvis: Vec3, head: Vec3 },
    /// A box to pick up: its centre, full size, and the height (y in the anchor's frame) of
    /// the hands when grasping it.
    Grab {
        center: Vec3,
        size_m: Vec3,
        grasp_height_m: f32,
    },
}

/// The kind of an anchor, for menus and filters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AnchorKind {
    Sit,
    Lie,
    Grab,
}

impl Anchor {
    pub fn kind(&self) -> AnchorKind {
        match self {
            Anchor::Sit { .. } => AnchorKind::Sit,
            Anchor::Lie { .. } => AnchorKind::Lie,
            Anchor::Grab { .. } => AnchorKind::Grab,
        }
    }

    /// The anchor carried by an affine map (e.g. `world_from_object`). Directions are mapped
    /// and re-normalised; a grab box's size is scaled by the map's axis lengths.
    pub fn transformed(&self, m: &Mat4) -> Anchor {
        match *self {
            Anchor::Sit { pelvis, facing } => Anchor::Sit {
                pelvis: m.transform_point3(pelvis),
                facing: m.transform_vector3(facing).normalize_or(Vec3::Z),
            },
            Anchor::Lie { pelvis, head } => Anchor::Lie {
                pelvis: m.transform_point3(pelvis),
                head: m.transform_point3(head),
            },
            Anchor::Grab {
                center,
                size_m,
                grasp_height_m,
            } => {
                let axis_len = Vec3::new(
                    m.x_axis.truncate().length(),
                    m.y_axis.truncate().length(),
                    m.z_axis.truncate().length(),
                );
                let grasp = Vec3::new(center.x, grasp_height_m, center.z);
                Anchor::Grab {
                    center: m.transform_point3(center),
                    size_m: size_m * axis_len,
                    grasp_height_m: m.transform_point3(grasp).y,
                }
            }
        }
    }

    /// Whether every number is finite and directions are usable.
    pub fn is_valid(&self) -> bool {
        match self {
            Anchor::Sit { pelvis, facing } => {
                pelvis.is_finite() && facing.is_finite() && facing.length() > 0.5
            }
            Anchor::Lie { pelvis, head } => {
                pelvis.is_finite() && head.is_finite() && pelvis.distance(*head) > 0.1
            }
            Anchor::Grab {
                center,
                size_m,
                grasp_height_m,
            } => center.is_finite() && size_m.min_element() > 0.0 && grasp_height_m.is_finite(),
        }
    }

    /// The main point of the anchor: the pelvis target, or the box centre.
    pub fn point(&self) -> Vec3 {
        match *self {
            Anchor::Sit { pelvis, .. } | Anchor::Lie { pelvis, .. } => pelvis,
            Anchor::Grab { center, .. } => center,
        }
    }

    /// Candidate floor points (y = 0 in the anchor's frame) where a character can stand before
    /// using the anchor: in front of a seat; beside a lying surface (both sides); around a box.
    /// An anchor is reachable when one of them is reachable.
    pub fn stand_points(&self) -> Vec<Vec3> {
        let flat = |p: Vec3| Vec3::new(p.x, 0.0, p.z);
        let mut out = Vec::new();
        match *self {
            Anchor::Sit { pelvis, facing } => {
                let (lo, hi) = SIT_STAND_DISTANCES_M;
                let steps = ((hi - lo) / 0.05).round() as usize;
                for i in 0..=steps {
                    out.push(flat(pelvis + facing * (lo + 0.05 * i as f32)));
                }
            }
            Anchor::Lie { pelvis, head } => {
                let along = flat(head - pelvis).normalize_or(Vec3::Z);
                let side = Vec3::Y.cross(along);
                let mid = flat((pelvis + head) * 0.5);
                for s in [1.0, -1.0] {
                    for i in 0..=24 {
                        out.push(mid + side * s * (0.3 + 0.05 * i as f32));
                    }
                }
            }
            Anchor::Grab { center, size_m, .. } => {
                for (dir, half) in [
                    (Vec3::X, size_m.x),
                    (Vec3::NEG_X, size_m.x),
                    (Vec3::Z, size_m.z),
                    (Vec3::NEG_Z, size_m.z),
                ] {
                    for i in 0..=8 {
                        out.push(flat(center) + dir * (half * 0.5 + 0.3 + 0.05 * i as f32));
                    }
                }
            }
        }
        out
    }
}

/// A connected upward-facing patch of a mesh.
#[derive(Debug, Clone)]
struct Surface {
    area_m2: f32,
    centroid: Vec3,
    bounds: Aabb,
}

/// Estimates anchors for an upright mesh (Y up, in metres, world-aligned) from its geometry,
/// by category: seats (chair, sofa, stool, seating) get sit anchors, beds a lie anchor, long
/// sofas a lie anchor too. Returns an empty list when no plausible surface exists.
///
/// Method: triangles facing up (normal within 25 degrees of +Y) whose corners all lie in the
/// band are grouped into height layers (3 cm) and connected patches; the layer with the
/// largest area wins, and each of its patches of at least a quarter of the largest patch's
/// area (and at least 0.04 m^2) becomes a seat. The facing is away from the geometry that
/// rises above the seat (the backrest), snapped to the nearest axis within 25 degrees; +Z when
/// there is none. Anchor heights come from a ray cast onto the mesh.
pub fn estimate_anchors(mesh: &TriMesh, category: Category) -> Vec<Anchor> {
    if mesh.is_empty() {
        return Vec::new();
    }
    let base = mesh.aabb().min.y;
    let mut out = Vec::new();
    let is_bed = category == Category::Bed;
    if category.is_seat() || is_bed {
        let band = if is_bed { BED_BAND_M } else { SEAT_BAND_M };
        let patches = up_surfaces(mesh, base + band.0, base + band.1);
        if patches.is_empty() {
            return out;
        }
        if is_bed {
            if let Some(a) = lie_anchor(mesh, &patches) {
                out.push(a);
            }
            return out;
        }
        let largest = patches[0].area_m2;
        for patch in patches
            .iter()
            .filter(|p| p.area_m2 >= 0.25 * largest && p.area_m2 >= 0.04)
        {
            let facing = seat_facing(mesh, patch);
            let across = Vec3::Y.cross(facing);
            let size = patch.bounds.size();
            let width = (across.x * size.x).abs() + (across.z * size.z).abs();
            let seats = ((width / 0.6).floor() as usize).clamp(1, 4);
            for i in 0..seats {
                let offset = (i as f32 + 0.5) / seats as f32 - 0.5;
                let xz = patch.centroid + across * (offset * width);
                if let Some(pelvis) = surface_point(mesh, xz, patch.bounds.max.y) {
                    out.push(Anchor::Sit { pelvis, facing });
                }
            }
            if category == Category::Sofa && width >= 1.6 {
                let head_xz = patch.centroid + across * (width * 0.5 - 0.25);
                let pelvis_xz = head_xz - across * PELVIS_TO_HEAD_M;
                if let (Some(head), Some(pelvis)) = (
                    surface_point(mesh, head_xz, patch.bounds.max.y),
                    surface_point(mesh, pelvis_xz, patch.bounds.max.y),
                ) {
                    out.push(Anchor::Lie { pelvis, head });
                }
            }
        }
    }
    out
}

/// Upward patches inside the height band, best layer first, largest patch first.
fn up_surfaces(mesh: &TriMesh, lo: f32, hi: f32) -> Vec<Surface> {
    let cos_max = 25f32.to_radians().cos();
    let mut tris: Vec<(usize, f32)> = Vec::new();
    for (i, tri) in mesh.triangles().enumerate() {
        let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
        let len = n.length();
        if len < 1e-12 || n.y / len < cos_max {
            continue;
        }
        if tri.iter().all(|p| p.y >= lo && p.y <= hi) {
            tris.push((i, (tri[0].y + tri[1].y + tri[2].y) / 3.0));
        }
    }
    if tris.is_empty() {
        return Vec::new();
    }
    tris.sort_by(|a, b| a.1.total_cmp(&b.1));
    // Height layers: consecutive triangles closer than 3 cm in height.
    let mut layers: Vec<Vec<usize>> = vec![vec![tris[0].0]];
    for w in tris.windows(2) {
        if w[1].1 - w[0].1 > 0.03 {
            layers.push(Vec::new());
        }
        if let Some(last) = layers.last_mut() {
            last.push(w[1].0);
        }
    }
    let layer_area =
        |l: &Vec<usize>| -> f32 { l.iter().map(|&i| triangle_area(mesh.triangle(i))).sum() };
    let best = layers
        .iter()
        .max_by(|a, b| layer_area(a).total_cmp(&layer_area(b)));
    let Some(best) = best else {
        return Vec::new();
    };
    let mut patches = connected_patches(mesh, best);
    patches.sort_by(|a, b| b.area_m2.total_cmp(&a.area_m2));
    patches
}

/// Splits triangles into patches that share a vertex position (quantised to 1 mm).
fn connected_patches(mesh: &TriMesh, tris: &[usize]) -> Vec<Surface> {
    let key = |p: Vec3| {
        let q = (p * 1000.0).round();
        (q.x as i64, q.y as i64, q.z as i64)
    };
    let mut parent: Vec<usize> = (0..tris.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut owner: std::collections::HashMap<(i64, i64, i64), usize> = Default::default();
    for (slot, &t) in tris.iter().enumerate() {
        for p in mesh.triangle(t) {
            let k = key(p);
            match owner.get(&k) {
                Some(&other) => {
                    let (a, b) = (find(&mut parent, slot), find(&mut parent, other));
                    if a != b {
                        parent[a] = b;
                    }
                }
                None => {
                    owner.insert(k, slot);
                }
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<[Vec3; 3]>> = Default::default();
    for (slot, &t) in tris.iter().enumerate() {
        let root = find(&mut parent, slot);
        groups.entry(root).or_default().push(mesh.triangle(t));
    }
    groups
        .into_values()
        .map(|triangles| {
            let mut area = 0.0;
            let mut weighted = Vec3::ZERO;
            let mut bounds = Aabb::EMPTY;
            for tri in &triangles {
                let a = triangle_area(*tri);
                area += a;
                weighted += (tri[0] + tri[1] + tri[2]) / 3.0 * a;
                for p in tri {
                    bounds.grow(*p);
                }
            }
            Surface {
                centroid: if area > 0.0 {
                    weighted / area
                } else {
                    bounds.center()
                },
                area_m2: area,
                bounds,
            }
        })
        .collect()
}

/// Facing of a seat: away from the area-weighted centre of the geometry above it.
fn seat_facing(mesh: &TriMesh, seat: &Surface) -> Vec3 {
    let above = seat.bounds.max.y + 0.15;
    let mut weighted = Vec2::ZERO;
    let mut total = 0.0;
    for tri in mesh.triangles() {
        let c = (tri[0] + tri[1] + tri[2]) / 3.0;
        if c.y < above {
            continue;
        }
        let a = triangle_area(tri);
        weighted += Vec2::new(c.x, c.z) * a;
        total += a;
    }
    if total <= 0.0 {
        return Vec3::Z;
    }
    let back = weighted / total - Vec2::new(seat.centroid.x, seat.centroid.z);
    if back.length() < 0.05 {
        return Vec3::Z;
    }
    let f = (-back).normalize();
    let facing = Vec3::new(f.x, 0.0, f.y);
    for axis in [Vec3::X, Vec3::NEG_X, Vec3::Z, Vec3::NEG_Z] {
        if facing.dot(axis) >= 25f32.to_radians().cos() {
            return axis;
        }
    }
    facing
}

/// Lie anchor on a mattress: the head end is the side where geometry rises above the
/// lying surface (headboard, pillows), snapped to the nearest axis; without such geometry, the
/// -Z end of the longer axis. The line runs through the centre of the layer's bounds.
fn lie_anchor(mesh: &TriMesh, layer: &[Surface]) -> Option<Anchor> {
    let mut bounds = Aabb::EMPTY;
    for p in layer {
        bounds = bounds.union(&p.bounds);
    }
    let center = bounds.center();
    let above = bounds.max.y + 0.10;
    let mut weighted = Vec2::ZERO;
    let mut total = 0.0;
    for tri in mesh.triangles() {
        let c = (tri[0] + tri[1] + tri[2]) / 3.0;
        if c.y >= above {
            let a = triangle_area(tri);
            weighted += Vec2::new(c.x - center.x, c.z - center.z) * a;
            total += a;
        }
    }
    let size = bounds.size();
    let to_head = if total > 0.0 && (weighted / total).length() > 0.05 {
        let d = weighted / total;
        if d.x.abs() > d.y.abs() {
            Vec3::X * d.x.signum()
        } else {
            Vec3::Z * d.y.signum()
        }
    } else if size.x > size.z {
        Vec3::NEG_X
    } else {
        Vec3::NEG_Z
    };
    let length = to_head.abs().dot(size);
    if length < 1.2 {
        return None;
    }
    let head_xz = center + to_head * (length * 0.5 - 0.25);
    let pelvis_xz = head_xz - to_head * PELVIS_TO_HEAD_M;
    let top_y = mesh.aabb().max.y + 0.01;
    let head = surface_point(mesh, head_xz, top_y)?;
    let pelvis = surface_point(mesh, pelvis_xz, bounds.max.y)?;
    Some(Anchor::Lie { pelvis, head })
}

/// The first surface hit by a ray cast down at `xz` from just above `from_y`.
fn surface_point(mesh: &TriMesh, xz: Vec3, from_y: f32) -> Option<Vec3> {
    let origin = Vec3::new(xz.x, from_y + 0.01, xz.z);
    mesh.triangles()
        .filter_map(|tri| ray_triangle(origin, Vec3::NEG_Y, tri))
        .map(|h| h.t)
        .min_by(f32::total_cmp)
        .map(|t| origin - Vec3::Y * t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stool-like block with a seat at 0.45 m and a backrest at -Z.
    fn chair_mesh() -> TriMesh {
        let mut m = TriMesh::cuboid(Vec3::new(-0.25, 0.0, -0.25), Vec3::new(0.25, 0.45, 0.25));
        m.push_cuboid(Vec3::new(-0.25, 0.45, -0.25), Vec3::new(0.25, 0.95, -0.2));
        m
    }

    #[test]
    fn chair_gets_one_seat_facing_away_from_backrest() {
        let anchors = estimate_anchors(&chair_mesh(), Category::Chair);
        assert_eq!(anchors.len(), 1, "{anchors:?}");
        let Anchor::Sit { pelvis, facing } = anchors[0] else {
            panic!("not a sit anchor")
        };
        assert!((pelvis.y - 0.45).abs() < 1e-4);
        assert_eq!(facing, Vec3::Z);
    }

    #[test]
    fn bed_gets_lie_anchor_with_head_at_headboard() {
        let mut m = TriMesh::cuboid(Vec3::new(-0.5, 0.0, -1.0), Vec3::new(0.5, 0.5, 1.0));
        m.push_cuboid(Vec3::new(-0.5, 0.0, -1.05), Vec3::new(0.5, 1.0, -1.0));
        let anchors = estimate_anchors(&m, Category::Bed);
        let Some(Anchor::Lie { pelvis, head }) = anchors.first().copied() else {
            panic!("no lie anchor: {anchors:?}")
        };
        assert!(head.z < pelvis.z, "head {head} pelvis {pelvis}");
        assert!((pelvis.y - 0.5).abs() < 1e-4);
    }

    #[test]
    fn no_anchor_without_a_surface_in_band() {
        let m = TriMesh::cuboid(Vec3::ZERO, Vec3::new(1.0, 0.1, 1.0));
        assert!(estimate_anchors(&m, Category::Chair).is_empty());
        assert!(estimate_anchors(&chair_mesh(), Category::Table).is_empty());
    }

    #[test]
    fn transform_moves_anchor_with_object() {
        let a = Anchor::Sit {
            pelvis: Vec3::new(0.0, 0.45, 0.0),
            facing: Vec3::Z,
        };
        let m = Mat4::from_rotation_translation(
            glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
            Vec3::new(1.0, 0.0, 2.0),
        );
        let Anchor::Sit { pelvis, facing } = a.transformed(&m) else {
            unreachable!()
        };
        assert!((pelvis - Vec3::new(1.0, 0.45, 2.0)).length() < 1e-6);
        assert!((facing - Vec3::X).length() < 1e-6);
    }
}
