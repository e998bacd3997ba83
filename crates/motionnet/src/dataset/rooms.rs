//! Rooms, their augmented variants (SAMP's object rescaling, 0.8-1.2 per axis), and the
//! director that scripts one sequence per target object and one free-locomotion sequence per
//! variant on the variant's navmesh.

use super::compose::{
    BodyRig, Composer, Goal, LIE, LieTarget, PELVIS_OVER_SEAT_M, RUN, SIT, SeatTarget, Track, WALK,
};
use super::library::ClipLibrary;
use hsi_core::glam::Vec3;
use hsi_core::{Anchor, Category, Scene, SceneObject};
use hsi_navmesh::{NavMesh, NavQuery, Path, PolyId};
use rand::Rng;

/// Per-axis scale range of the augmentation (SAMP: 0.8-1.2).
pub const SCALE_RANGE: (f32, f32) = (0.8, 1.2);
/// Lying surfaces are not shortened below this: the body (1.75 m) must fit between a
/// headboard and a footboard or sofa arms.
pub const MIN_LIE_LENGTH_M: f32 = 1.95;

/// Rescales every object that has sit or lie anchors by a random per-axis factor, halving
/// the change (up to four times) when the scaled box would hit another object. Returns the
/// scales (1 for untouched objects).
#[allow(clippy::needless_range_loop)] // objects are borrowed mutably and immutably by index
pub fn rescale_objects(scene: &mut Scene, rng: &mut impl Rng) -> Vec<Vec3> {
    let n = scene.objects().len();
    let mut scales = vec![Vec3::ONE; n];
    for i in 0..n {
        let o = &scene.objects()[i];
        if !o
            .anchors
            .iter()
            .any(|a| matches!(a, Anchor::Sit { .. } | Anchor::Lie { .. }))
        {
            continue;
        }
        let base = o.world_from_object.scale;
        let mut s = Vec3::new(
            rng.random_range(SCALE_RANGE.0..=SCALE_RANGE.1),
            rng.random_range(SCALE_RANGE.0..=SCALE_RANGE.1),
            rng.random_range(SCALE_RANGE.0..=SCALE_RANGE.1),
        );
        // Along a lying axis, keep the surface long enough for the body.
        let extent = o.local_aabb().size();
        for a in &o.anchors {
            if let Anchor::Lie { pelvis, head } = *a {
                let d = (head - pelvis).abs();
                let axis = if d.x >= d.z { 0 } else { 2 };
                let min = MIN_LIE_LENGTH_M / extent[axis].max(1e-3);
                s[axis] = s[axis].max(min.min(SCALE_RANGE.1));
            }
        }
        let mut accepted = Vec3::ONE;
        for _ in 0..5 {
            scene.objects_mut()[i].world_from_object.scale = base * s;
            let b = scene.objects()[i].world_aabb();
            let hits = scene.objects().iter().enumerate().any(|(j, other)| {
                j != i && other.category != Category::Floor && {
                    let c = other.world_aabb();
                    let m = 0.02;
                    b.min.x < c.max.x - m
                        && b.max.x > c.min.x + m
                        && b.min.z < c.max.z - m
                        && b.max.z > c.min.z + m
                        && b.min.y < c.max.y - m
                        && b.max.y > c.min.y + m
                }
            });
            if !hits {
                accepted = s;
                break;
            }
            s = (s + Vec3::ONE) * 0.5;
        }
        scene.objects_mut()[i].world_from_object.scale = base * accepted;
        scales[i] = accepted;
    }
    scales
}

/// Replacement furniture (e.g. KayKit models) by category, each assigned to a split so a
/// held-out model never appears in training rooms.
#[derive(Debug, Clone, Default)]
pub struct FurniturePool {
    pub objects: Vec<(SceneObject, bool)>,
}

impl FurniturePool {
    /// `objects` with sit or lie anchors; `held_out(name)` says which go to the test split.
    pub fn new(objects: Vec<SceneObject>, held_out: impl Fn(&str) -> bool) -> FurniturePool {
        FurniturePool {
            objects: objects
                .into_iter()
                .filter(|o| {
                    o.anchors
                        .iter()
                        .any(|a| matches!(a, Anchor::Sit { .. } | Anchor::Lie { .. }))
                })
                .map(|o| {
                    let test = held_out(&o.name);
                    (o, test)
                })
                .collect(),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.objects.is_empty()
    }
}

/// With probability `p`, replaces each seat, sofa or bed by a pool model of the same category
/// (and the slot's split), fitted to the slot's box (per-axis scale) and standing where the
/// original stood. Returns, per object, the name of the model swapped in.
pub fn swap_furniture(
    scene: &mut Scene,
    pool: &FurniturePool,
    p: f64,
    slot_is_test: impl Fn(usize) -> bool,
    rng: &mut impl Rng,
) -> Vec<Option<String>> {
    let n = scene.objects().len();
    let mut swapped = vec![None; n];
    if pool.is_empty() {
        return swapped;
    }
    for (i, slot) in swapped.iter_mut().enumerate() {
        let o = scene.objects()[i].clone();
        let usable = o
            .anchors
            .iter()
            .any(|a| matches!(a, Anchor::Sit { .. } | Anchor::Lie { .. }));
        if !usable || !rng.random_bool(p) {
            continue;
        }
        let test = slot_is_test(i);
        let candidates: Vec<&SceneObject> = pool
            .objects
            .iter()
            .filter(|(c, t)| c.category == o.category && *t == test)
            .map(|(c, _)| c)
            .collect();
        if candidates.is_empty() {
            continue;
        }
        let c = candidates[rng.random_range(0..candidates.len())];
        let (from, to) = (o.local_aabb(), c.local_aabb());
        let scale = (from.size() * o.world_from_object.scale) / to.size().max(Vec3::splat(1e-3));
        let mut t = o.world_from_object;
        t.scale = scale;
        // The new model's base centre lands on the old one's.
        let base = |b: &hsi_core::Aabb| Vec3::new(b.center().x, b.min.y, b.center().z);
        let old = o.world_from_object.to_mat4().transform_point3(base(&from));
        t.translation = Vec3::ZERO;
        let new = t.to_mat4().transform_point3(base(&to));
        t.translation = old - new;
        let replaced = &mut scene.objects_mut()[i];
        replaced.world_from_object = t;
        replaced.mesh = c.mesh.clone();
        replaced.anchors = c.anchors.clone();
        replaced.source = c.source.clone();
        replaced.name = format!("{}<-{}", o.name, c.name);
        *slot = Some(c.name.clone());
    }
    swapped
}

/// Random points on the largest walkable island, by area.
pub struct FloorSampler {
    triangles: Vec<[Vec3; 3]>,
    cumulative: Vec<f32>,
}

impl FloorSampler {
    pub fn new(mesh: &NavMesh) -> FloorSampler {
        let mut island_area = vec![0.0f32; mesh.island_count().max(1)];
        let mut tris = Vec::new();
        for p in 0..mesh.poly_count() {
            let idx = mesh.poly_indices(PolyId(p as u32));
            let v = mesh.vertices();
            for k in 1..idx.len().saturating_sub(1) {
                let t = [
                    v[idx[0] as usize],
                    v[idx[k] as usize],
                    v[idx[k + 1] as usize],
                ];
                let a = 0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length();
                let island = mesh.island(PolyId(p as u32)) as usize;
                if let Some(s) = island_area.get_mut(island) {
                    *s += a;
                }
                tris.push((island, t, a));
            }
        }
        let main = island_area
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, _)| i)
            .unwrap_or(0);
        let mut triangles = Vec::new();
        let mut cumulative = Vec::new();
        let mut total = 0.0;
        for (island, t, a) in tris {
            if island == main {
                total += a;
                triangles.push(t);
                cumulative.push(total);
            }
        }
        FloorSampler {
            triangles,
            cumulative,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    pub fn sample(&self, rng: &mut impl Rng) -> Option<Vec3> {
        let total = *self.cumulative.last()?;
        let x = rng.random_range(0.0..total);
        let i = self
            .cumulative
            .partition_point(|&c| c < x)
            .min(self.triangles.len() - 1);
        let [a, b, c] = self.triangles[i];
        let (mut u, mut v) = (rng.random_range(0.0..1.0f32), rng.random_range(0.0..1.0f32));
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        let p = a + (b - a) * u + (c - a) * v;
        Some(Vec3::new(p.x, 0.0, p.z))
    }
}

/// What a target sequence did, for labels and metrics.
#[derive(Debug, Clone, Copy)]
pub struct Interaction {
    pub seat: SeatTarget,
    pub lie: Option<LieTarget>,
    /// Where the lying pelvis went: the anchor slid clear of a headboard.
    pub lying_at: Option<Vec3>,
    /// Pelvis correction the seat needed (its height and depth against the clip's).
    pub pelvis_correction: Vec3,
}

/// Builds sequences in one room variant.
pub struct Director<'a> {
    pub lib: &'a ClipLibrary,
    pub rig: BodyRig,
    pub scene: &'a Scene,
    pub navmesh: &'a NavMesh,
    pub floor: &'a FloorSampler,
    pub query: NavQuery,
}

fn flat(p: Vec3) -> Vec3 {
    Vec3::new(p.x, 0.0, p.z)
}

impl<'a> Director<'a> {
    fn path(&mut self, from: Vec3, to: Vec3) -> Option<Vec<Vec3>> {
        let mut path = Path::default();
        self.query
            .find_path(self.navmesh, from, to, &mut path)
            .ok()?;
        let end = *path.waypoints.last()?;
        (flat(end).distance(flat(to)) < 0.1)
            .then(|| path.waypoints.iter().map(|&p| flat(p)).collect())
    }

    fn walk_to(
        &mut self,
        c: &mut Composer<'_, impl Rng>,
        to: Vec3,
        speed: f32,
        stop: bool,
    ) -> bool {
        let Some(points) = self.path(c.position, to) else {
            return false;
        };
        c.follow(&points, speed, stop, 60.0);
        flat(c.position).distance(flat(to)) < 0.25
    }

    /// A composer starting at `start` with a random heading, on its own seeded stream.
    fn composer(&self, rng: &mut impl Rng, start: Vec3) -> Composer<'a, rand_chacha::ChaCha8Rng> {
        let own = rand_chacha::ChaCha8Rng::seed_from_u64(rng.random());
        Composer::new(self.lib, self.rig, own, start, rng.random_range(-3.1..3.1))
    }

    fn start_point(&self, rng: &mut impl Rng, away_from: Vec3, min_m: f32) -> Option<Vec3> {
        (0..40)
            .filter_map(|_| self.floor.sample(rng))
            .find(|p| flat(*p).distance(flat(away_from)) >= min_m)
    }

    /// One sequence: idle, walk to object `object`, sit on it (or lie on it when `lie`), get
    /// up, walk away, idle. `None` when the object cannot be reached.
    /// `distance`: the object's signed distance at a point; `clearance`: the smallest signed
    /// distance of a posed body's vertices.
    pub fn interaction(
        &mut self,
        rng: &mut impl Rng,
        object: usize,
        lie: bool,
        distance: &dyn Fn(Vec3) -> f32,
        clearance: &dyn Fn(&hsi_core::motion::Pose) -> f32,
    ) -> Option<(Track, Interaction)> {
        let o = self.scene.objects().get(object)?;
        let anchors = o.world_anchors();
        let sits: Vec<(Vec3, Vec3)> = anchors
            .iter()
            .filter_map(|a| match *a {
                Anchor::Sit { pelvis, facing } => Some((pelvis, facing)),
                _ => None,
            })
            .collect();
        let beds: Vec<LieTarget> = anchors
            .iter()
            .filter_map(|a| match *a {
                Anchor::Lie { pelvis, head } => Some(LieTarget { pelvis, head }),
                _ => None,
            })
            .collect();
        let bed = if lie {
            Some(*beds.get(rng.random_range(0..beds.len().max(1)))?)
        } else {
            None
        };
        // Lying starts from the edge seat nearest the lying pelvis.
        let (pelvis, facing) = match bed {
            Some(b) => *sits
                .iter()
                .min_by(|a, c| a.0.distance(b.pelvis).total_cmp(&c.0.distance(b.pelvis)))?,
            None => *sits.get(rng.random_range(0..sits.len().max(1)))?,
        };
        let seat = SeatTarget {
            pelvis: pelvis + Vec3::Y * PELVIS_OVER_SEAT_M,
            facing,
        };
        let center = o.world_aabb().center();
        let start = self.start_point(rng, center, 2.0)?;
        let mut c = self.composer(rng, start);
        let origin = c.clear_sit_origin(&seat, distance);
        // The reachable stand point nearest where the sit starts.
        let mut stands: Vec<Vec3> = Anchor::Sit { pelvis, facing }.stand_points();
        if let Some(b) = bed {
            let lie = Anchor::Lie {
                pelvis: b.pelvis,
                head: b.head,
            };
            stands.extend(lie.stand_points());
        }
        stands.sort_by(|a, b| a.distance(origin).total_cmp(&b.distance(origin)));
        let stand = stands.into_iter().find(|s| {
            self.query
                .nearest_poly(self.navmesh, *s)
                .is_some_and(|(_, q)| flat(q).distance(flat(*s)) < 0.05)
        })?;
        let goal = Goal {
            position: if let Some(b) = bed {
                b.pelvis
            } else {
                seat.pelvis
            },
            forward: match bed {
                Some(b) => flat(b.head - b.pelvis).normalize_or(facing),
                None => facing,
            },
            action: if lie { LIE } else { SIT },
        };
        c.idle(rng.random_range(0.8..2.5));
        c.set_goal(goal, true);
        let mut points = self.path(c.position, stand)?;
        points.push(origin);
        c.follow(&points, rng.random_range(0.9..1.5), true, 60.0);
        if flat(c.position).distance(origin) > 0.15 {
            return None;
        }
        c.turn_to(facing.x.atan2(facing.z));
        let seated_s = if lie {
            rng.random_range(6.0..14.0)
        } else {
            rng.random_range(3.0..8.0)
        };
        let pelvis_correction = match bed {
            Some(b) => c.lie(&seat, &b, seated_s, distance, clearance),
            None => c.sit(&seat, seated_s, true, distance, clearance),
        };
        let lying_at = c.lying_at;
        // Walk away and rest.
        let away = self.start_point(rng, center, 1.5)?;
        c.set_goal(
            Goal {
                position: away,
                forward: Vec3::Z,
                action: WALK,
            },
            false,
        );
        c.idle_styled(0.3, true);
        self.walk_to(&mut c, away, rng.random_range(0.9..1.5), true);
        c.rest_here(rng.random_range(1.0..2.0));
        Some((
            c.finish(),
            Interaction {
                seat,
                lie: bed,
                lying_at,
                pelvis_correction,
            },
        ))
    }

    /// Free locomotion: legs between random points at walking or running speeds, with stops,
    /// turns and speed changes.
    pub fn locomotion(&mut self, rng: &mut impl Rng, legs: usize) -> Option<Track> {
        let start = self.floor.sample(rng)?;
        let mut c = self.composer(rng, start);
        c.idle(rng.random_range(0.5..2.0));
        for _ in 0..legs {
            let run = rng.random_bool(0.5);
            // Runs need room to speed up and slow down.
            let Some(to) = self.start_point(rng, c.position, if run { 3.5 } else { 2.0 }) else {
                break;
            };
            let speed = if run {
                rng.random_range(2.6..3.6)
            } else {
                rng.random_range(0.8..1.6)
            };
            let stop = rng.random_bool(0.5);
            c.set_goal(
                Goal {
                    position: to,
                    forward: flat(to - c.position).normalize_or(Vec3::Z),
                    action: if run { RUN } else { WALK },
                },
                false,
            );
            self.walk_to(&mut c, to, speed, stop);
            if stop {
                c.rest_here(rng.random_range(0.5..2.5));
            }
        }
        c.idle(1.0);
        Some(c.finish())
    }
}

use rand::SeedableRng as _;
