//! `cargo bench -p hsi-navmesh --bench navmesh`: bake and query speed, with baselines run in
//! the same process on the same data, printed as a table and written as JSON to
//! `target/bench-navmesh.json`.
//!
//! Baselines here: a brute-force nearest polygon (every polygon tested) and a fine-grid A*
//! (16 neighbours over the bake's own walkable cells, Euclidean heuristic), the search a
//! navmesh replaces. Recast/Detour themselves are measured by `bench/recast-baseline`
//! (C++, needs libclang; `scripts/bench-navmesh.sh` runs both).
#![allow(clippy::unwrap_used)]

use hsi_core::glam::Vec3;
use hsi_core::io::{ImportOptions, load_scene};
use hsi_core::procedural::{RoomKind, generate_room};
use hsi_navmesh::build::compact::{CompactHeightfield, DIR_X, DIR_Z};
use hsi_navmesh::build::heightfield::AREA_NULL;
use hsi_navmesh::{
    NavConfig, NavMesh, NavQuery, Path, PathMode, PolyId, build_navmesh,
    build_navmesh_with_intermediates, scene_triangles,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A point inside a random polygon, by area-unweighted polygon choice.
fn random_point(mesh: &NavMesh, rng: &mut ChaCha8Rng) -> Vec3 {
    let p = PolyId(rng.random_range(0..mesh.poly_count()) as u32);
    let idx = mesh.poly_indices(p);
    let k = rng.random_range(1..idx.len() - 1);
    let (a, b, c) = (
        mesh.vertices()[idx[0] as usize],
        mesh.vertices()[idx[k] as usize],
        mesh.vertices()[idx[k + 1] as usize],
    );
    let (mut u, mut v) = (rng.random::<f32>(), rng.random::<f32>());
    if u + v > 1.0 {
        (u, v) = (1.0 - u, 1.0 - v);
    }
    a + (b - a) * u + (c - a) * v
}

/// Fine-grid A* over walkable open spans, 8 neighbours plus knight moves.
struct Grid {
    cells: Vec<(u32, u8)>,
    width: usize,
    pos: Vec<Vec3>,
    xz: Vec<(usize, usize)>,
    walk: Vec<bool>,
    chf: CompactHeightfield,
}

impl Grid {
    fn new(chf: CompactHeightfield) -> Grid {
        let n = chf.spans.len();
        let mut xz = vec![(0, 0); n];
        for z in 0..chf.depth {
            for x in 0..chf.width {
                let (f, c) = chf.cells[x + z * chf.width];
                for s in &mut xz[f as usize..f as usize + c as usize] {
                    *s = (x, z);
                }
            }
        }
        let pos = (0..n)
            .map(|i| chf.span_center(xz[i].0, xz[i].1, i))
            .collect();
        let walk = chf.areas.iter().map(|&a| a != AREA_NULL).collect();
        Grid {
            cells: chf.cells.clone(),
            width: chf.width,
            pos,
            xz,
            walk,
            chf,
        }
    }

    fn cell_at(&self, p: Vec3) -> Option<usize> {
        let x = ((p.x - self.chf.origin.x) / self.chf.cell_size_m).floor() as usize;
        let z = ((p.z - self.chf.origin.z) / self.chf.cell_size_m).floor() as usize;
        if x >= self.chf.width || z >= self.chf.depth {
            return None;
        }
        let (f, c) = self.cells[x + z * self.width];
        (f as usize..f as usize + c as usize)
            .filter(|&i| self.walk[i])
            .min_by(|&a, &b| {
                (self.pos[a].y - p.y)
                    .abs()
                    .total_cmp(&(self.pos[b].y - p.y).abs())
            })
    }

    fn step(&self, i: usize, dir: usize) -> Option<usize> {
        let (x, z) = self.xz[i];
        self.chf.neighbour(x, z, i, dir).filter(|&j| self.walk[j])
    }

    fn astar(
        &self,
        s: usize,
        g: usize,
        dist: &mut Vec<f32>,
        heap: &mut BinaryHeap<Reverse<(u32, u32)>>,
    ) -> f32 {
        dist.clear();
        dist.resize(self.pos.len(), f32::INFINITY);
        heap.clear();
        dist[s] = 0.0;
        let goal = self.pos[g];
        heap.push(Reverse((self.pos[s].distance(goal).to_bits(), s as u32)));
        let _ = (DIR_X, DIR_Z);
        let moves: [&[usize]; 16] = [
            &[0],
            &[1],
            &[2],
            &[3],
            &[0, 1],
            &[1, 2],
            &[2, 3],
            &[3, 0],
            &[0, 1, 0],
            &[1, 0, 1],
            &[1, 2, 1],
            &[2, 1, 2],
            &[2, 3, 2],
            &[3, 2, 3],
            &[3, 0, 3],
            &[0, 3, 0],
        ];
        while let Some(Reverse((_, c))) = heap.pop() {
            let c = c as usize;
            if c == g {
                return dist[g];
            }
            for m in moves {
                let mut j = Some(c);
                for &d in m {
                    j = j.and_then(|k| self.step(k, d));
                }
                let Some(j) = j else { continue };
                if m.len() == 2 && (self.step(c, m[1]).and_then(|k| self.step(k, m[0])) != Some(j))
                {
                    continue;
                }
                let nd = dist[c] + self.pos[c].distance(self.pos[j]);
                if nd < dist[j] {
                    dist[j] = nd;
                    heap.push(Reverse((
                        (nd + self.pos[j].distance(goal)).to_bits(),
                        j as u32,
                    )));
                }
            }
        }
        f32::INFINITY
    }
}

fn bench_scene(
    name: &str,
    tris: &[[Vec3; 3]],
    cfg: &NavConfig,
    reps: usize,
    out: &mut Vec<serde_json::Value>,
) {
    let mut times = Vec::new();
    let mut stage_ms: Vec<(String, Vec<f64>)> = Vec::new();
    let mut mesh = None;
    for _ in 0..reps {
        let t = Instant::now();
        let (m, report) = build_navmesh(tris, cfg).unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e3);
        for (k, s) in report.stages.iter().enumerate() {
            if stage_ms.len() <= k {
                stage_ms.push((s.stage.to_string(), Vec::new()));
            }
            stage_ms[k].1.push(s.ms);
        }
        mesh = Some(m);
    }
    let mesh = mesh.unwrap();
    let bake_ms = median(times);
    let stages: Vec<(String, f64)> = stage_ms.into_iter().map(|(s, v)| (s, median(v))).collect();
    println!(
        "{name}: {} triangles, cell {} m, agent r {} h {} climb {}",
        tris.len(),
        cfg.cell_size_m,
        cfg.agent_radius_m,
        cfg.agent_height_m,
        cfg.max_climb_m
    );
    println!(
        "  bake                      {bake_ms:8.1} ms  ({} polygons, median of {reps})",
        mesh.poly_count()
    );
    println!(
        "  stages: {}",
        stages
            .iter()
            .map(|(s, m)| format!("{s} {m:.1}"))
            .collect::<Vec<_>>()
            .join(", ")
    );

    // Queries over random pairs of points on the mesh (same island).
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut q = NavQuery::new();
    let mut pairs = Vec::new();
    while pairs.len() < 2000 {
        let (a, b) = (random_point(&mesh, &mut rng), random_point(&mesh, &mut rng));
        let (Some((pa, _)), Some((pb, _))) = (q.nearest_poly(&mesh, a), q.nearest_poly(&mesh, b))
        else {
            continue;
        };
        if mesh.island(pa) == mesh.island(pb) {
            pairs.push((a, b));
        }
    }
    let mut path = Path::default();
    let time_us = |q: &mut NavQuery, path: &mut Path, mode: PathMode| {
        q.mode = mode;
        let mut best = f64::INFINITY;
        let mut total_len = 0.0;
        for _ in 0..3 {
            total_len = 0.0;
            let t = Instant::now();
            for &(a, b) in &pairs {
                total_len += q.find_path(&mesh, a, b, path).unwrap() as f64;
            }
            best = best.min(t.elapsed().as_secs_f64() * 1e6 / pairs.len() as f64);
        }
        (best, total_len)
    };
    let (shortest_us, shortest_len) = time_us(&mut q, &mut path, PathMode::Shortest);
    let (corridor_us, corridor_len) = time_us(&mut q, &mut path, PathMode::Corridor);
    q.mode = PathMode::Shortest;
    let points: Vec<Vec3> = pairs.iter().map(|p| p.0 + Vec3::Y * 0.1).collect();
    let t = Instant::now();
    let mut found = 0;
    for _ in 0..5 {
        for &p in &points {
            found += q.nearest_poly(&mesh, p).is_some() as usize;
        }
    }
    let nearest_us = t.elapsed().as_secs_f64() * 1e6 / (5 * points.len()) as f64;
    assert_eq!(found, 5 * points.len());
    let t = Instant::now();
    for &p in &points {
        let _ = (0..mesh.poly_count())
            .map(|i| {
                mesh.closest_point_on_poly(PolyId(i as u32), p)
                    .0
                    .distance_squared(p)
            })
            .fold(f32::INFINITY, f32::min);
    }
    let brute_nearest_us = t.elapsed().as_secs_f64() * 1e6 / points.len() as f64;
    let t = Instant::now();
    for &(a, b) in &pairs {
        let _ = q.raycast(&mesh, a, b).unwrap();
    }
    let raycast_us = t.elapsed().as_secs_f64() * 1e6 / pairs.len() as f64;

    // The fine-grid A* the navmesh replaces, on 200 of the pairs.
    let (_, _, inter) = build_navmesh_with_intermediates(tris, cfg).unwrap();
    let grid = Grid::new(inter.compact);
    let (mut dist, mut heap) = (Vec::new(), BinaryHeap::new());
    let sub: Vec<(usize, usize, Vec3, Vec3)> = pairs
        .iter()
        .filter_map(|&(a, b)| Some((grid.cell_at(a)?, grid.cell_at(b)?, a, b)))
        .take(200)
        .collect();
    let t = Instant::now();
    let mut grid_found = 0;
    for &(s, g, _, _) in &sub {
        grid_found += grid.astar(s, g, &mut dist, &mut heap).is_finite() as usize;
    }
    let grid_us = t.elapsed().as_secs_f64() * 1e6 / sub.len().max(1) as f64;
    let t = Instant::now();
    for &(_, _, a, b) in &sub {
        q.find_path(&mesh, a, b, &mut path).unwrap();
    }
    let sub_us = t.elapsed().as_secs_f64() * 1e6 / sub.len().max(1) as f64;

    println!("  path, shortest            {shortest_us:8.2} us  (any-angle, exact on the mesh)");
    println!(
        "  path, corridor            {corridor_us:8.2} us  (A* + funnel; paths {:.2} % longer in total)",
        (corridor_len / shortest_len - 1.0) * 100.0
    );
    println!(
        "  nearest polygon           {nearest_us:8.2} us  (brute force {brute_nearest_us:.2} us: {:.0}x)",
        brute_nearest_us / nearest_us
    );
    println!("  raycast                   {raycast_us:8.2} us");
    println!(
        "  fine-grid A*              {grid_us:8.1} us  ({grid_found}/{} found; navmesh shortest on the same pairs {sub_us:.2} us: {:.0}x)",
        sub.len(),
        grid_us / sub_us
    );
    out.push(json!({
        "scene": name, "triangles": tris.len(), "config": cfg, "bake_ms": bake_ms,
        "stages_ms": stages.iter().map(|(s, m)| json!({"stage": s, "ms": m})).collect::<Vec<_>>(),
        "polygons": mesh.poly_count(), "path_shortest_us": shortest_us, "path_corridor_us": corridor_us,
        "corridor_excess_pct": (corridor_len / shortest_len - 1.0) * 100.0,
        "nearest_us": nearest_us, "nearest_brute_us": brute_nearest_us, "raycast_us": raycast_us,
        "grid_astar_us": grid_us, "grid_pairs": sub.len(), "navmesh_same_pairs_us": sub_us,
    }));
}

fn main() {
    let mut out = Vec::new();
    let dungeon = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/scenes/recast/dungeon.obj");
    if dungeon.exists() {
        let scene = load_scene(&dungeon, &ImportOptions::default()).unwrap();
        let cfg = NavConfig {
            cell_size_m: 0.1,
            cell_height_m: 0.1,
            max_climb_m: 0.4,
            ..NavConfig::default()
        };
        bench_scene("dungeon.obj", &scene_triangles(&scene), &cfg, 7, &mut out);
    } else {
        println!("SKIP dungeon.obj: {} not found", dungeon.display());
    }
    let room = generate_room(RoomKind::Living, 7).unwrap();
    bench_scene(
        "living_7",
        &scene_triangles(&room),
        &NavConfig::default(),
        21,
        &mut out,
    );
    let room = generate_room(RoomKind::Cluttered, 7).unwrap();
    bench_scene(
        "cluttered_7",
        &scene_triangles(&room),
        &NavConfig::default(),
        21,
        &mut out,
    );
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-navmesh.json");
    std::fs::write(
        &path,
        serde_json::to_string_pretty(&json!({"cases": out})).unwrap(),
    )
    .unwrap();
    println!("wrote {}", path.display());
}
