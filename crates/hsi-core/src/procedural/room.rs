//! Seeded furnished rooms: a floor, four walls and 3-12 pieces placed without overlaps, with
//! walkable gaps of at least [`MIN_GAP_M`] between pieces and to the walls, and every anchor
//! reachable by the default agent (checked with [`crate::checks`]).

use super::furniture::{
    BedParams, BoxParams, ChairParams, FloorParams, FurnitureKind, FurnitureSpec, SofaParams,
    TableParams, WallParams,
};
use crate::checks::{AgentSpec, WalkGrid};
use crate::error::{HsiError, Result};
use crate::geometry::Transform;
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The promised minimum walkable gap between pieces, and between a piece and a wall.
pub const MIN_GAP_M: f32 = 0.6;
/// The gap the generator actually keeps: a margin over [`MIN_GAP_M`] so that a 0.3 m-radius
/// agent fits through every gap on a 5 cm grid.
pub const PLACEMENT_GAP_M: f32 = 0.7;
/// Wall height and thickness of generated rooms.
pub const WALL_HEIGHT_M: f32 = 2.6;
pub const WALL_THICKNESS_M: f32 = 0.1;
/// Number of pieces (furniture and boxes) in a generated room.
pub const PIECES: (usize, usize) = (3, 12);

/// The kinds of generated rooms.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomKind {
    Living,
    Bedroom,
    Office,
    Cluttered,
}

impl RoomKind {
    pub const ALL: [RoomKind; 4] = [
        RoomKind::Living,
        RoomKind::Bedroom,
        RoomKind::Office,
        RoomKind::Cluttered,
    ];

    pub fn name(self) -> &'static str {
        match self {
            RoomKind::Living => "living",
            RoomKind::Bedroom => "bedroom",
            RoomKind::Office => "office",
            RoomKind::Cluttered => "cluttered",
        }
    }

    /// Floor size ranges (x, z) in metres.
    fn floor_ranges(self) -> ((f32, f32), (f32, f32)) {
        match self {
            RoomKind::Living => ((5.5, 7.5), (5.0, 7.0)),
            RoomKind::Bedroom => ((4.5, 6.0), (4.5, 6.0)),
            RoomKind::Office => ((6.0, 8.0), (5.0, 7.0)),
            RoomKind::Cluttered => ((6.5, 8.5), (6.0, 8.0)),
        }
    }

    /// The pieces to place, in a kind-specific mix.
    fn draw_pieces(self, rng: &mut impl Rng) -> Vec<FurnitureKind> {
        use FurnitureKind as K;
        let mut v = Vec::new();
        let add = |v: &mut Vec<K>, k: K, lo: usize, hi: usize, rng: &mut dyn rand::RngCore| {
            let n = rng.random_range(lo..=hi);
            v.extend(std::iter::repeat_n(k, n));
        };
        match self {
            RoomKind::Living => {
                v.push(if rng.random_bool(0.5) {
                    K::Sofa
                } else {
                    K::LSofa
                });
                add(&mut v, K::Armchair, 0, 2, rng);
                add(&mut v, K::Chair, 0, 3, rng);
                v.push(K::Table);
                add(&mut v, K::LowStool, 0, 1, rng);
                add(&mut v, K::BedSingle, 0, 1, rng);
                add(&mut v, K::Box, 0, 2, rng);
            }
            RoomKind::Bedroom => {
                v.push(if rng.random_bool(0.5) {
                    K::BedSingle
                } else {
                    K::BedDouble
                });
                add(&mut v, K::Chair, 0, 2, rng);
                add(&mut v, K::Table, 0, 1, rng);
                add(&mut v, K::Armchair, 0, 1, rng);
                add(&mut v, K::LowStool, 0, 1, rng);
                add(&mut v, K::Box, 0, 2, rng);
            }
            RoomKind::Office => {
                add(&mut v, K::Table, 1, 2, rng);
                add(&mut v, K::Chair, 2, 5, rng);
                add(&mut v, K::HighStool, 0, 2, rng);
                add(&mut v, K::Sofa, 0, 1, rng);
                add(&mut v, K::Box, 0, 3, rng);
            }
            RoomKind::Cluttered => {
                let n = rng.random_range(8..=PIECES.1);
                const MIX: [FurnitureKind; 14] = [
                    K::Chair,
                    K::Chair,
                    K::Armchair,
                    K::Sofa,
                    K::LSofa,
                    K::BedSingle,
                    K::BedDouble,
                    K::Table,
                    K::LowStool,
                    K::HighStool,
                    K::Box,
                    K::Box,
                    K::Box,
                    K::Chair,
                ];
                for _ in 0..n {
                    v.push(MIX[rng.random_range(0..MIX.len())]);
                }
            }
        }
        while v.len() < PIECES.0 {
            v.push(K::Box);
        }
        v.truncate(PIECES.1);
        v
    }
}

impl std::str::FromStr for RoomKind {
    type Err = HsiError;
    fn from_str(s: &str) -> Result<Self> {
        RoomKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| HsiError::Unknown {
                what: "room kind",
                value: s.to_string(),
                expected: "living, bedroom, office, cluttered".to_string(),
            })
    }
}

/// A piece's footprint: an oriented rectangle on the floor.
#[derive(Debug, Clone, Copy)]
struct Footprint {
    corners: [Vec2; 4],
}

impl Footprint {
    fn new(center: Vec2, half: Vec2, yaw_rad: f32) -> Footprint {
        // Rotation about +Y by yaw maps local (x, z) to (x cos + z sin, -x sin + z cos).
        let (s, c) = yaw_rad.sin_cos();
        let rot = |p: Vec2| Vec2::new(p.x * c + p.y * s, -p.x * s + p.y * c);
        let corners = [
            Vec2::new(-half.x, -half.y),
            Vec2::new(half.x, -half.y),
            Vec2::new(half.x, half.y),
            Vec2::new(-half.x, half.y),
        ]
        .map(|p| center + rot(p));
        Footprint { corners }
    }

    fn edges(&self) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
        (0..4).map(|i| (self.corners[i], self.corners[(i + 1) % 4]))
    }

    fn contains(&self, p: Vec2) -> bool {
        self.edges().all(|(a, b)| (b - a).perp_dot(p - a) >= 0.0)
    }

    /// Distance between two rectangles (0 when they overlap).
    fn distance(&self, other: &Footprint) -> f32 {
        if self.corners.iter().any(|&p| other.contains(p))
            || other.corners.iter().any(|&p| self.contains(p))
        {
            return 0.0;
        }
        let mut d = f32::INFINITY;
        for (a, b) in self.edges() {
            for (c, e) in other.edges() {
                if segments_cross(a, b, c, e) {
                    return 0.0;
                }
                d = d
                    .min(point_segment(a, c, e))
                    .min(point_segment(b, c, e))
                    .min(point_segment(c, a, b))
                    .min(point_segment(e, a, b));
            }
        }
        d
    }
}

fn point_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

fn segments_cross(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let d1 = (b - a).perp_dot(c - a);
    let d2 = (b - a).perp_dot(d - a);
    let d3 = (d - c).perp_dot(a - c);
    let d4 = (d - c).perp_dot(b - c);
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// Generates a furnished room of `kind` from `seed`. The same arguments give the same scene,
/// bit for bit.
pub fn generate_room(kind: RoomKind, seed: u64) -> Result<Scene> {
    let salt = match kind {
        RoomKind::Living => 0x11,
        RoomKind::Bedroom => 0x22,
        RoomKind::Office => 0x33,
        RoomKind::Cluttered => 0x44,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ salt);
    let agent = AgentSpec::default();
    for _attempt in 0..50 {
        if let Some(scene) = try_room(kind, seed, &mut rng, &agent)? {
            return Ok(scene);
        }
    }
    Err(HsiError::Generation(format!(
        "no valid {} layout found for seed {seed}",
        kind.name()
    )))
}

struct Placed {
    spec: FurnitureSpec,
    transform: Transform,
}

fn try_room(
    kind: RoomKind,
    seed: u64,
    rng: &mut ChaCha8Rng,
    agent: &AgentSpec,
) -> Result<Option<Scene>> {
    let ((x0, x1), (z0, z1)) = kind.floor_ranges();
    let size = Vec2::new(
        (rng.random_range(x0..=x1) * 10.0f32).round() / 10.0,
        (rng.random_range(z0..=z1) * 10.0f32).round() / 10.0,
    );
    let wanted = kind.draw_pieces(rng);
    // Build all pieces first so the largest are placed first.
    let mut pieces: Vec<(FurnitureSpec, Vec2, f32)> = Vec::new();
    for k in wanted {
        let spec = FurnitureSpec::sample(k, rng);
        let b = spec.build()?.mesh.aabb();
        let half = Vec2::new(b.size().x, b.size().z) * 0.5;
        pieces.push((spec, half, half.x * half.y));
    }
    pieces.sort_by(|a, b| b.2.total_cmp(&a.2));
    let free_half = size * 0.5 - Vec2::splat(PLACEMENT_GAP_M);
    let mut placed: Vec<(Placed, Footprint)> = Vec::new();
    for (spec, half, _) in pieces {
        for _try in 0..300 {
            let yaw = match kind {
                RoomKind::Cluttered => rng.random_range(0.0..std::f32::consts::TAU),
                _ => rng.random_range(0..4) as f32 * std::f32::consts::FRAC_PI_2,
            };
            let center = Vec2::new(
                rng.random_range(-size.x * 0.5..=size.x * 0.5),
                rng.random_range(-size.y * 0.5..=size.y * 0.5),
            );
            let center = (center * 100.0).round() / 100.0;
            let fp = Footprint::new(center, half, yaw);
            let inside = fp
                .corners
                .iter()
                .all(|p| p.x.abs() <= free_half.x && p.y.abs() <= free_half.y);
            if !inside {
                continue;
            }
            if placed
                .iter()
                .any(|(_, other)| fp.distance(other) < PLACEMENT_GAP_M)
            {
                continue;
            }
            placed.push((
                Placed {
                    spec: spec.clone(),
                    transform: Transform::from_translation_yaw(
                        Vec3::new(center.x, 0.0, center.y),
                        yaw,
                    ),
                },
                fp,
            ));
            break;
        }
    }
    loop {
        if placed.len() < PIECES.0 {
            return Ok(None);
        }
        let scene = assemble(
            &format!("{}_{seed}", kind.name()),
            size,
            placed.iter().map(|(p, _)| p),
        )?;
        let grid = WalkGrid::build(&scene, agent);
        let unreachable: Vec<usize> = scene
            .objects()
            .iter()
            .filter(|o| o.world_anchors().iter().any(|a| !grid.anchor_reachable(a)))
            .filter_map(|o| o.id.0.checked_sub(ROOM_SHELL_OBJECTS + 1))
            .map(|i| i as usize)
            .collect();
        if unreachable.is_empty() {
            return Ok(Some(scene));
        }
        // Dropping a piece only frees floor, so the others stay reachable.
        let drop = unreachable[unreachable.len() - 1];
        placed.remove(drop);
    }
}

/// Floor plus four walls come first in every generated scene.
const ROOM_SHELL_OBJECTS: u32 = 5;

fn assemble<'a>(name: &str, size: Vec2, pieces: impl Iterator<Item = &'a Placed>) -> Result<Scene> {
    let mut scene = Scene::new(name);
    add_shell(&mut scene, size)?;
    let mut counts: std::collections::BTreeMap<&'static str, usize> = Default::default();
    for p in pieces {
        let label = p.spec.label();
        let n = counts.entry(label).or_default();
        scene.add_procedural(format!("{label}_{n}"), p.spec.clone(), p.transform)?;
        *n += 1;
    }
    Ok(scene)
}

/// Adds the floor (top at y = 0) and four walls whose inner faces are the floor's edges.
fn add_shell(scene: &mut Scene, size: Vec2) -> Result<()> {
    scene.add_procedural(
        "floor",
        FurnitureSpec::Floor(FloorParams {
            size_x_m: size.x,
            size_z_m: size.y,
        }),
        Transform::IDENTITY,
    )?;
    let t = WALL_THICKNESS_M;
    let walls = [
        (
            "wall_north",
            size.x + 2.0 * t,
            Vec3::new(0.0, 0.0, -(size.y + t) / 2.0),
            0.0,
        ),
        (
            "wall_south",
            size.x + 2.0 * t,
            Vec3::new(0.0, 0.0, (size.y + t) / 2.0),
            0.0,
        ),
        (
            "wall_west",
            size.y,
            Vec3::new(-(size.x + t) / 2.0, 0.0, 0.0),
            std::f32::consts::FRAC_PI_2,
        ),
        (
            "wall_east",
            size.y,
            Vec3::new((size.x + t) / 2.0, 0.0, 0.0),
            std::f32::consts::FRAC_PI_2,
        ),
    ];
    for (name, length, pos, yaw) in walls {
        scene.add_procedural(
            name,
            FurnitureSpec::Wall(WallParams {
                length_m: length,
                height_m: WALL_HEIGHT_M,
                thickness_m: t,
            }),
            Transform::from_translation_yaw(pos, yaw),
        )?;
    }
    Ok(())
}

/// The default living room of the viewer and the CLI: a 7 x 6 m room with a sofa, an
/// armchair, two chairs at a table, a daybed (single bed) and two boxes. Hand-placed, so it
/// does not change when the generator does.
pub fn default_living_room() -> Result<Scene> {
    use std::f32::consts::FRAC_PI_2;
    let size = Vec2::new(7.0, 6.0);
    let sofa = SofaParams {
        seats: 3,
        seat_width_m: 0.6,
        depth_m: 0.9,
        seat_height_m: 0.44,
        arm_width_m: 0.17,
        arm_height_m: 0.2,
        back_thickness_m: 0.2,
        back_height_m: 0.42,
        leg_height_m: 0.08,
    };
    let armchair = SofaParams {
        seats: 1,
        seat_width_m: 0.58,
        depth_m: 0.85,
        arm_width_m: 0.15,
        ..sofa
    };
    let chair = ChairParams {
        seat_height_m: 0.46,
        seat_width_m: 0.45,
        seat_depth_m: 0.44,
        seat_thickness_m: 0.04,
        back_height_m: 0.42,
        leg_size_m: 0.04,
    };
    let table = TableParams {
        height_m: 0.75,
        width_m: 1.2,
        depth_m: 0.7,
        top_thickness_m: 0.04,
        leg_size_m: 0.06,
    };
    let daybed = BedParams {
        double: false,
        width_m: 0.95,
        length_m: 2.0,
        mattress_top_m: 0.5,
        mattress_thickness_m: 0.2,
        headboard_height_m: 0.4,
        leg_height_m: 0.1,
    };
    let pieces = [
        (FurnitureSpec::Sofa(sofa), Vec3::new(-1.0, 0.0, -1.8), 0.0),
        (FurnitureSpec::Table(table), Vec3::new(-1.0, 0.0, -0.2), 0.0),
        (
            FurnitureSpec::Armchair(armchair),
            Vec3::new(1.35, 0.0, -1.6),
            0.0,
        ),
        (
            FurnitureSpec::Chair(chair),
            Vec3::new(-2.65, 0.0, -0.2),
            FRAC_PI_2,
        ),
        (
            FurnitureSpec::Chair(chair),
            Vec3::new(0.85, 0.0, -0.2),
            -FRAC_PI_2,
        ),
        (FurnitureSpec::Bed(daybed), Vec3::new(2.3, 0.0, 1.2), 0.0),
        (
            FurnitureSpec::Box(BoxParams {
                size_m: Vec3::new(0.5, 0.35, 0.3),
            }),
            Vec3::new(-2.0, 0.0, 2.0),
            0.0,
        ),
        (
            FurnitureSpec::Box(BoxParams {
                size_m: Vec3::new(0.4, 0.28, 0.24),
            }),
            Vec3::new(0.0, 0.0, 2.1),
            0.3,
        ),
    ];
    let placed: Vec<Placed> = pieces
        .into_iter()
        .map(|(spec, pos, yaw)| Placed {
            spec,
            transform: Transform::from_translation_yaw(pos, yaw),
        })
        .collect();
    assemble("default_living", size, placed.iter())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn footprint_distance_matches_axis_aligned_case() {
        let a = Footprint::new(Vec2::ZERO, Vec2::new(1.0, 0.5), 0.0);
        let b = Footprint::new(Vec2::new(3.0, 0.0), Vec2::new(0.5, 0.5), 0.0);
        assert!((a.distance(&b) - 1.5).abs() < 1e-6);
        let c = Footprint::new(Vec2::new(1.2, 0.0), Vec2::new(0.5, 0.5), 0.7);
        assert_eq!(a.distance(&c), 0.0);
    }

    #[test]
    fn same_seed_same_scene() {
        for kind in RoomKind::ALL {
            let a = generate_room(kind, 42).unwrap();
            let b = generate_room(kind, 42).unwrap();
            assert_eq!(a, b);
            let c = generate_room(kind, 43).unwrap();
            assert_ne!(a, c);
        }
    }

    #[test]
    fn unknown_kind_is_a_clear_error() {
        let e = "garage".parse::<RoomKind>().unwrap_err().to_string();
        assert!(e.contains("garage") && e.contains("living"), "{e}");
    }
}
