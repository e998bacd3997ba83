//! Navmesh paths against an independent fine-grid baseline (`hsi_integration_tests::
//! nav_baseline`) and against the scene itself: on the Recast `dungeon.obj` and `nav_test.obj`
//! and on 100 generated rooms, 1000 random reachable pairs each. Every path must be found,
//! stay on the mesh, keep the agent radius from every triangle (exact BVH distance at three
//! heights of the agent's body) and be within 5 % of the baseline's length; pairs the
//! baseline cannot connect must be reported unreachable.
#![allow(clippy::unwrap_used)]

use hsi_core::Scene;
use hsi_core::glam::Vec3;
use hsi_core::io::{ImportOptions, load_scene};
use hsi_core::procedural::{RoomKind, generate_room};
use hsi_integration_tests::nav_baseline::GridGraph;
use hsi_integration_tests::shared_data;
use hsi_navmesh::{
    NavConfig, NavQuery, Path, PathError, build_navmesh_with_intermediates, scene_triangles,
};
use hsi_sdf::SceneBvh;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Tolerances, in cells of the bake: contour simplification may move a wall edge by up to
/// `edge_max_error_cells` (1.3), and the chamfer erosion under-estimates diagonal distances
/// by up to 6 %; 1.5 cells covers both.
const CLEARANCE_SLACK_CELLS: f32 = 1.5;
/// A mesh path may be shorter than the grid's: the mesh outline lies on cell edges, half a
/// cell beyond the centres the grid walks through, and simplification may move a wall edge
/// out by up to `edge_max_error_cells` (1.3), so each corner it rounds can save a little;
/// on short paths that is more than 5 %. Shorter paths get this many cells of slack (longer
/// ones none); that they do not cut through anything is the clearance check's job.
const SHORTER_SLACK_CELLS: f32 = 3.0;
/// Pairs closer than this are skipped: a cell of quantisation is then more than 5 %.
const MIN_PAIR_DISTANCE_M: f32 = 1.0;

#[derive(Debug, Default)]
struct Stats {
    pairs: usize,
    found: usize,
    within_5pct: usize,
    worst_ratio_hi: f32,
    worst_ratio_lo: f32,
    min_clearance_m: f32,
    off_mesh_samples: usize,
    samples: usize,
    unreachable_pairs: usize,
    unreachable_reported: usize,
    uncovered_cells_skipped: usize,
    max_height_error_m: f32,
    outside_corridor_samples: usize,
    too_long: usize,
    too_short: usize,
}

fn check(
    name: &str,
    scene: &Scene,
    cfg: &NavConfig,
    starts: usize,
    goals_per_start: usize,
    seed: u64,
) -> Stats {
    let tris = scene_triangles(scene);
    let (mesh, _report, inter) = build_navmesh_with_intermediates(&tris, cfg).unwrap();
    let bvh = SceneBvh::build(scene).unwrap();
    let graph = GridGraph::build(&inter.compact);
    let walkable = graph.walkable();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut query = NavQuery::new();
    let mut path = Path::default();
    let cell = cfg.cell_size_m;
    let heights = [
        cfg.max_climb_m + cfg.agent_radius_m,
        0.5 * (cfg.max_climb_m + cfg.agent_height_m),
        cfg.agent_height_m - cfg.agent_radius_m,
    ];
    let mut st = Stats {
        worst_ratio_hi: 1.0,
        worst_ratio_lo: 1.0,
        min_clearance_m: f32::INFINITY,
        ..Stats::default()
    };
    // Cells whose centre the mesh covers (the mesh is the simplified outline of the cells).
    let covered = |query: &NavQuery, p: Vec3| {
        query.nearest_poly(&mesh, p).is_some_and(|(_, q)| {
            (q.x - p.x).hypot(q.z - p.z) <= 1e-3 && (q.y - p.y).abs() <= cfg.max_climb_m
        })
    };
    let mut tries = 0;
    while st.pairs < starts * goals_per_start && tries < starts * 50 {
        tries += 1;
        let s = walkable[rng.random_range(0..walkable.len())];
        if !covered(&query, graph.centers[s]) {
            st.uncovered_cells_skipped += 1;
            continue;
        }
        let dist = graph.dijkstra(s);
        let reachable: Vec<usize> = walkable
            .iter()
            .copied()
            .filter(|&g| {
                dist[g].is_finite()
                    && graph.centers[g].distance(graph.centers[s]) >= MIN_PAIR_DISTANCE_M
            })
            .collect();
        // A start on a small island (a bed, a sofa seat) has no goal far enough away.
        if reachable.is_empty() {
            continue;
        }
        let mut got = 0;
        let mut attempts = 0;
        while got < goals_per_start
            && st.pairs < starts * goals_per_start
            && attempts < goals_per_start * 20
        {
            attempts += 1;
            let g = reachable[rng.random_range(0..reachable.len())];
            if !covered(&query, graph.centers[g]) {
                st.uncovered_cells_skipped += 1;
                continue;
            }
            got += 1;
            st.pairs += 1;
            let (a, b) = (graph.centers[s], graph.centers[g]);
            let Ok(len) = query.find_path(&mesh, a, b, &mut path) else {
                eprintln!("{name}: no path {a} -> {b}");
                continue;
            };
            st.found += 1;
            let ratio = xz_length(&path) / dist[g];
            st.worst_ratio_hi = st.worst_ratio_hi.max(ratio);
            st.worst_ratio_lo = st.worst_ratio_lo.min(ratio);
            let len_xz = xz_length(&path);
            if ratio > 1.05 {
                st.too_long += 1;
            }
            if len_xz < dist[g] - (0.05 * dist[g]).max(SHORTER_SLACK_CELLS * cell) {
                st.too_short += 1;
            }
            if (ratio - 1.0).abs() <= 0.05 {
                st.within_5pct += 1;
            } else if st.pairs - st.within_5pct < 5 {
                eprintln!(
                    "{name}: ratio {ratio:.3} for {a} -> {b} (mesh {len:.2} m, grid {:.2} m)",
                    dist[g]
                );
            }
            for w in path.waypoints.windows(2) {
                let steps = ((w[1] - w[0]).length() / (0.5 * cell)).ceil().max(1.0) as usize;
                for k in 0..=steps {
                    let p = w[0].lerp(w[1], k as f32 / steps as f32);
                    st.samples += 1;
                    // On the mesh: inside a polygon of the corridor (x-z); its surface there
                    // is the ground the body stands on.
                    let ground = path
                        .corridor
                        .iter()
                        .filter_map(|&poly| mesh.poly_height(poly, p))
                        .min_by(|a, b| (a - p.y).abs().total_cmp(&(b - p.y).abs()))
                        .or_else(|| {
                            st.outside_corridor_samples += 1;
                            // Levels are at least an agent height apart: half is unambiguous.
                            query
                                .poly_at(&mesh, p, 0.5 * cfg.agent_height_m)
                                .map(|(_, h)| h)
                        });
                    let Some(ground) = ground else {
                        if st.off_mesh_samples < 8 {
                            let near = query.nearest_poly(&mesh, p).unwrap();
                            let (c, inside) = mesh.closest_point_on_poly(near.0, p);
                            eprintln!(
                                "{name}: off mesh {p} (segment {} -> {}), nearest {near:?} {c} {inside} {:?} in corridor {}",
                                w[0],
                                w[1],
                                mesh.poly_indices(near.0)
                                    .iter()
                                    .map(|&i| mesh.vertices()[i as usize])
                                    .collect::<Vec<_>>(),
                                path.corridor.contains(&near.0)
                            );
                        }
                        st.off_mesh_samples += 1;
                        continue;
                    };
                    // The body stands on the real floor, which the polygons only approximate
                    // (no detail mesh): the walkable cell of this column nearest the mesh.
                    let Some(floor) = graph.floor_near(p.x, p.z, ground) else {
                        st.off_mesh_samples += 1;
                        continue;
                    };
                    st.max_height_error_m = st.max_height_error_m.max((floor - ground).abs());
                    let q = Vec3::new(p.x, floor, p.z);
                    for h in heights {
                        let c = bvh.closest(Vec3::new(p.x, q.y + h, p.z));
                        let d = c.distance_m;
                        if d < cfg.agent_radius_m - CLEARANCE_SLACK_CELLS * cfg.cell_size_m
                            && st.min_clearance_m > d
                        {
                            eprintln!(
                                "{name}: close {d} at {p} h {h} ground {} hit {} seg {} -> {}",
                                q.y, c.point, w[0], w[1]
                            );
                        }
                        st.min_clearance_m = st.min_clearance_m.min(d);
                    }
                }
            }
        }
        // Unreachable pairs: a goal in another component of the baseline.
        for _ in 0..5 {
            let g = walkable[rng.random_range(0..walkable.len())];
            if dist[g].is_finite() || !covered(&query, graph.centers[g]) {
                continue;
            }
            st.unreachable_pairs += 1;
            if query.find_path(&mesh, graph.centers[s], graph.centers[g], &mut path)
                == Err(PathError::Unreachable)
            {
                st.unreachable_reported += 1;
            }
        }
    }
    eprintln!("{name}: {st:?}");
    st
}

/// Horizontal length: the grid climbs stairs in steps, the mesh as a ramp, so only the x-z
/// travel is comparable.
fn xz_length(path: &Path) -> f32 {
    path.waypoints
        .windows(2)
        .map(|w| (w[1].x - w[0].x).hypot(w[1].z - w[0].z))
        .sum()
}

fn assert_stats(name: &str, st: &Stats, cfg: &NavConfig) {
    assert!(st.pairs > 0, "{name}: no pairs");
    assert_eq!(
        st.found, st.pairs,
        "{name}: every reachable pair gets a path"
    );
    assert_eq!(st.off_mesh_samples, 0, "{name}: path samples off the mesh");
    assert_eq!(
        st.too_long, 0,
        "{name}: paths more than 5 % longer than the grid baseline"
    );
    assert_eq!(
        st.too_short, 0,
        "{name}: paths shorter than the grid baseline beyond slack"
    );
    let floor = cfg.agent_radius_m - CLEARANCE_SLACK_CELLS * cfg.cell_size_m;
    assert!(
        st.min_clearance_m >= floor,
        "{name}: clearance {} < {floor}",
        st.min_clearance_m
    );
    assert_eq!(
        st.unreachable_reported, st.unreachable_pairs,
        "{name}: unreachable pairs"
    );
}

fn recast_cfg() -> NavConfig {
    NavConfig {
        cell_size_m: 0.1,
        cell_height_m: 0.1,
        max_climb_m: 0.4,
        ..NavConfig::default()
    }
}

#[test]
fn dungeon_paths_match_the_grid_baseline() {
    let Some(data) = shared_data() else { return };
    let scene = load_scene(
        &data.join("scenes/recast/dungeon.obj"),
        &ImportOptions::default(),
    )
    .unwrap();
    let cfg = recast_cfg();
    let st = check("dungeon", &scene, &cfg, 50, 20, 1);
    assert_eq!(st.pairs, 1000);
    assert_stats("dungeon", &st, &cfg);
}

#[test]
fn nav_test_paths_match_the_grid_baseline() {
    let Some(data) = shared_data() else { return };
    let scene = load_scene(
        &data.join("scenes/recast/nav_test.obj"),
        &ImportOptions::default(),
    )
    .unwrap();
    let cfg = recast_cfg();
    let st = check("nav_test", &scene, &cfg, 50, 20, 2);
    assert_eq!(st.pairs, 1000);
    assert_stats("nav_test", &st, &cfg);
}

#[test]
fn generated_room_paths_match_the_grid_baseline() {
    let cfg = NavConfig::default();
    let kinds = [
        RoomKind::Living,
        RoomKind::Bedroom,
        RoomKind::Office,
        RoomKind::Cluttered,
    ];
    let mut total = Stats::default();
    for i in 0..100u64 {
        let kind = kinds[(i % 4) as usize];
        let scene = generate_room(kind, i / 4).unwrap();
        let st = check(
            &format!("room {kind:?} {}", i / 4),
            &scene,
            &cfg,
            10,
            100,
            100 + i,
        );
        assert_eq!(st.pairs, 1000, "room {i}");
        assert_stats(&format!("room {i}"), &st, &cfg);
        total.pairs += st.pairs;
        total.found += st.found;
        total.within_5pct += st.within_5pct;
        total.unreachable_pairs += st.unreachable_pairs;
        total.unreachable_reported += st.unreachable_reported;
        total.samples += st.samples;
        total.worst_ratio_hi = total.worst_ratio_hi.max(st.worst_ratio_hi);
        total.worst_ratio_lo = if i == 0 {
            st.worst_ratio_lo
        } else {
            total.worst_ratio_lo.min(st.worst_ratio_lo)
        };
        total.min_clearance_m = if i == 0 {
            st.min_clearance_m
        } else {
            total.min_clearance_m.min(st.min_clearance_m)
        };
        total.max_height_error_m = total.max_height_error_m.max(st.max_height_error_m);
    }
    eprintln!("rooms total: {total:?}");
}
