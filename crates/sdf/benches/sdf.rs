//! `cargo bench -p hsi-sdf --bench sdf`: bake and query speed against baselines measured in the
//! same run on the same machine, printed as a table and written as JSON to
//! `target/bench-sdf.json`.
//!
//! Baselines: the `mesh_to_sdf` crate (BVH + raycast sign, 256^3), a brute-force bake (every
//! node against every triangle, exact winding sign; 64^3, on a node sample when the full grid
//! would take minutes, extrapolated and marked so), and an exact BVH query per node (256^3).
//! Scenes: Recast's `dungeon.obj` (from `../shared/data`, skipped when absent) and a generated
//! living room subdivided to at least 100k triangles. `HSI_BENCH_QUICK=1` skips the slow
//! baselines.
#![allow(clippy::unwrap_used)]

use hsi_core::body::{BodyModel, BodyOutput, BodyPose, BodyShape};
use hsi_core::glam::{Vec3, Vec3A};
use hsi_core::io::{ImportOptions, load_scene};
use hsi_core::procedural::{RoomKind, generate_room};
use hsi_core::{Category, ObjectId, Scene};
use hsi_sdf::{BakeConfig, SceneBvh, SignMode, bake_exact};
use rayon::prelude::*;
use serde_json::json;
use std::time::Instant;

fn subdivide(tris: &[[Vec3; 3]]) -> Vec<[Vec3; 3]> {
    tris.iter()
        .flat_map(|&[a, b, c]| {
            let (ab, bc, ca) = ((a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5);
            [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
        })
        .collect()
}

struct Case {
    name: String,
    tris: Vec<[Vec3; 3]>,
    min: Vec3,
    max: Vec3,
}

/// The scene's triangles, with whole objects subdivided (4-way, in order, repeatedly) until
/// there are at least `min_tris`; subdividing whole closed objects keeps them watertight.
fn case(name: &str, scene: &Scene, min_tris: usize) -> Case {
    let mut objects: Vec<Vec<[Vec3; 3]>> = scene
        .objects()
        .iter()
        .map(|o| o.world_triangles().collect())
        .collect();
    let total = |o: &Vec<Vec<[Vec3; 3]>>| o.iter().map(Vec::len).sum::<usize>();
    'outer: while total(&objects) < min_tris {
        for i in 0..objects.len() {
            if total(&objects) >= min_tris {
                break 'outer;
            }
            objects[i] = subdivide(&objects[i]);
        }
    }
    let tris = objects.concat();
    let b = scene.world_aabb();
    Case {
        name: name.into(),
        tris,
        min: b.min - Vec3::splat(0.2),
        max: b.max + Vec3::splat(0.2),
    }
}

fn secs(f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let quick = std::env::var_os("HSI_BENCH_QUICK").is_some();
    let threads = rayon::current_num_threads();
    let mut cases = Vec::new();
    let dungeon = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/scenes/recast/dungeon.obj");
    match load_scene(&dungeon, &ImportOptions::default()) {
        Ok(s) => cases.push(case("dungeon.obj", &s, 0)),
        Err(e) => eprintln!("SKIP dungeon: {e}"),
    }
    let room = generate_room(RoomKind::Living, 7).unwrap();
    cases.push(case("living_7 subdivided", &room, 100_000));
    // (whole objects subdivided until at least 100k triangles)
    let mut report = Vec::new();
    for c in &cases {
        let ids = vec![ObjectId(1); c.tris.len()];
        let cats = vec![Category::Misc; c.tris.len()];
        let mut bvh = None;
        let bvh_s = secs(|| bvh = Some(SceneBvh::from_triangles(&c.tris, &ids, &cats).unwrap()));
        let bvh = bvh.unwrap();
        let config = BakeConfig {
            dims: [256; 3],
            ..Default::default()
        };
        let mut times = Vec::new();
        let mut grid = None;
        for _ in 0..3 {
            times.push(
                secs(|| {
                    let (g, _) =
                        hsi_sdf::bake_with_bvh(&bvh, c.min, c.max, &config, &|_| {}).unwrap();
                    grid = Some(g);
                }) + bvh_s,
            );
        }
        let grid = grid.unwrap();
        let ours_256 = median(times);
        let c64 = BakeConfig {
            dims: [64; 3],
            ..Default::default()
        };
        println!(
            "{}: {} triangles, {threads} threads, closed: {}",
            c.name,
            c.tris.len(),
            bvh.is_closed()
        );
        let pn = BakeConfig {
            sign: SignMode::PseudoNormal,
            ..config
        };
        let ours_256_pn = median(
            (0..3)
                .map(|_| {
                    secs(|| {
                        hsi_sdf::bake_with_bvh(&bvh, c.min, c.max, &pn, &|_| {}).unwrap();
                    }) + bvh_s
                })
                .collect(),
        );
        println!("  hsi bake 256^3 pseudonormal {ours_256_pn:7.2} s");
        let (_, stages) = hsi_sdf::bake_with_bvh(&bvh, c.min, c.max, &config, &|_| {}).unwrap();
        println!(
            "  stages: band {:.2} s, sign {:.2} s, propagate {:.2} s, labels {:.2} s ({} band nodes)",
            stages.band_s, stages.sign_s, stages.propagate_s, stages.labels_s, stages.band_nodes
        );
        let ours_64 = median(
            (0..3)
                .map(|_| {
                    secs(|| {
                        hsi_sdf::bake_with_bvh(&bvh, c.min, c.max, &c64, &|_| {}).unwrap();
                    }) + bvh_s
                })
                .collect(),
        );
        println!("  hsi bake 256^3             {ours_256:8.2} s");
        println!("  hsi bake 64^3              {ours_64:8.3} s");

        // Throughput, one thread: exact closest point near the surface, trilinear lookups.
        let mut seed = 1u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let near: Vec<Vec3> = (0..200_000)
            .map(|i| {
                let t = c.tris[(i * 7919) % c.tris.len()];
                let (u, v) = (rnd(), rnd());
                let (u, v) = if u + v > 1.0 {
                    (1.0 - u, 1.0 - v)
                } else {
                    (u, v)
                };
                t[0] + (t[1] - t[0]) * u
                    + (t[2] - t[0]) * v
                    + Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 0.1
            })
            .collect();
        let mut acc = 0.0f32;
        let q_s = median(
            (0..5)
                .map(|_| {
                    secs(|| {
                        for p in &near {
                            acc += bvh.closest(*p).distance_m;
                        }
                    })
                })
                .collect(),
        );
        let closest_per_s = near.len() as f64 / q_s;
        let mut batch_out = Vec::new();
        let qb_s = median(
            (0..5)
                .map(|_| secs(|| bvh.closest_batch(&near, &mut batch_out)))
                .collect(),
        );
        let closest_batch_per_s = near.len() as f64 / qb_s;
        let lookups: Vec<Vec3> = (0..2_000_000)
            .map(|_| c.min + (c.max - c.min) * Vec3::new(rnd(), rnd(), rnd()))
            .collect();
        let mut out = vec![0.0f32; lookups.len()];
        let l_s = median(
            (0..5)
                .map(|_| secs(|| grid.distances_into(&lookups, &mut out)))
                .collect(),
        );
        let lookups_per_s = lookups.len() as f64 / l_s;
        let mut gout = vec![Vec3::ZERO; lookups.len()];
        let g_s = median(
            (0..5)
                .map(|_| secs(|| grid.gradients_into(&lookups, &mut out, &mut gout)))
                .collect(),
        );
        println!(
            "  exact closest point        {:8.2} M queries/s/core (near the surface, one at a time, random order)",
            closest_per_s / 1e6
        );
        println!(
            "  exact closest point        {:8.2} M queries/s/core (same points, closest_batch: Morton order, seeded)",
            closest_batch_per_s / 1e6
        );
        println!(
            "  trilinear distance         {:8.1} M lookups/s/core (random over the whole grid)",
            lookups_per_s / 1e6
        );
        // Coherent: a body-sized cloud (10k points in 1.8 x 0.6 x 0.5 m) queried in order.
        let centre = (c.min + c.max) * 0.5;
        let body: Vec<Vec3> = (0..10_000)
            .map(|_| centre + Vec3::new(rnd() - 0.5, rnd(), rnd() - 0.5) * Vec3::new(0.6, 1.8, 0.5))
            .collect();
        let mut bout = vec![0.0f32; body.len()];
        let b_s = median(
            (0..5)
                .map(|_| {
                    secs(|| {
                        for _ in 0..200 {
                            grid.distances_into(&body, &mut bout)
                        }
                    })
                })
                .collect(),
        );
        let coherent_per_s = 200.0 * body.len() as f64 / b_s;
        println!(
            "  trilinear distance         {:8.1} M lookups/s/core (body-sized point set, cache-resident)",
            coherent_per_s / 1e6
        );
        // The workload PROX's penetration term has: the posed body's vertices, in mesh order,
        // standing at the scene's centre (Anny, 13,718 vertices), distance and gradient.
        let model = BodyModel::load(&BodyModel::default_path()).unwrap();
        let mut shape = BodyShape::default();
        model.shape(&[], &mut shape).unwrap();
        let mut posed = BodyOutput::default();
        let pose = BodyPose {
            translation: Vec3::new(centre.x, c.min.y + 0.95, centre.z),
            ..BodyPose::default()
        };
        model.pose(&shape, &pose, &mut posed).unwrap();
        let mut vd = vec![0.0f32; posed.vertices.len()];
        let mut vg = vec![Vec3::ZERO; posed.vertices.len()];
        let v_s = median(
            (0..5)
                .map(|_| {
                    secs(|| {
                        for _ in 0..100 {
                            grid.distances_into(&posed.vertices, &mut vd)
                        }
                    })
                })
                .collect(),
        );
        let vg_s = median(
            (0..5)
                .map(|_| {
                    secs(|| {
                        for _ in 0..100 {
                            grid.gradients_into(&posed.vertices, &mut vd, &mut vg)
                        }
                    })
                })
                .collect(),
        );
        let body_per_s = 100.0 * posed.vertices.len() as f64 / v_s;
        let body_grad_per_s = 100.0 * posed.vertices.len() as f64 / vg_s;
        println!(
            "  trilinear distance         {:8.1} M lookups/s/core (Anny body vertices, mesh order)",
            body_per_s / 1e6
        );
        println!(
            "  trilinear distance+grad    {:8.1} M lookups/s/core (Anny body vertices, mesh order)",
            body_grad_per_s / 1e6
        );
        println!(
            "  trilinear distance+grad    {:8.1} M lookups/s/core (random over the whole grid)",
            lens(g_s, lookups.len()) / 1e6
        );
        println!(
            "  memory: grid 256^3 {:.1} MB (with labels), BVH {:.1} MB",
            grid.memory_bytes() as f64 / 1e6,
            bvh.memory_bytes() as f64 / 1e6
        );

        let mut entry = json!({
            "scene": c.name, "triangles": c.tris.len(), "threads": threads,
            "hsi_bake_256_s": ours_256, "hsi_bake_256_pseudonormal_s": ours_256_pn, "hsi_bake_64_s": ours_64,
            "closest_queries_per_s_per_core": closest_per_s,
            "closest_batch_queries_per_s_per_core": closest_batch_per_s,
            "trilinear_lookups_per_s_per_core_random": lookups_per_s,
            "trilinear_lookups_per_s_per_core_coherent": coherent_per_s,
            "trilinear_lookups_per_s_per_core_body_vertices": body_per_s,
            "trilinear_grad_lookups_per_s_per_core_body_vertices": body_grad_per_s,
            "grid_256_bytes": grid.memory_bytes(), "bvh_bytes": bvh.memory_bytes(),
            "checksum": acc,
        });
        if !quick {
            // Exact BVH query at every node.
            let exact_s = secs(|| {
                bake_exact(&bvh, c.min, c.max, [256; 3], SignMode::Winding).unwrap();
            }) + bvh_s;
            println!(
                "  exact BVH query per node   {exact_s:8.2} s   (hsi {:.1}x faster)",
                exact_s / ours_256
            );
            // Brute force at 64^3: all triangles per node, exact winding sign.
            let n64 = 64usize.pow(3);
            let sample = if c.tris.len() > 20_000 { 64 } else { 1 };
            let nodes: Vec<usize> = (0..n64).step_by(sample).collect();
            let sp = (c.max - c.min) / 63.0;
            let brute_sample_s = secs(|| {
                let _: Vec<f32> = nodes
                    .par_iter()
                    .map(|&idx| {
                        let (i, j, k) = (idx / 4096, (idx / 64) % 64, idx % 64);
                        let p = Vec3A::from(c.min + Vec3::new(i as f32, j as f32, k as f32) * sp);
                        let mut best = f32::INFINITY;
                        let mut w = 0.0;
                        for t in &c.tris {
                            let (a, b, cc) =
                                (Vec3A::from(t[0]), Vec3A::from(t[1]), Vec3A::from(t[2]));
                            best = best.min(hsi_sdf::triangle::distance_squared(p, a, b, cc));
                            w += hsi_sdf::triangle::winding_contribution(p, a, b, cc);
                        }
                        if w >= 0.5 { -best.sqrt() } else { best.sqrt() }
                    })
                    .collect();
            });
            let brute_s = brute_sample_s * sample as f64;
            let note = if sample > 1 {
                format!(" (measured on 1/{sample} of the nodes, scaled)")
            } else {
                String::new()
            };
            println!(
                "  brute-force bake 64^3      {brute_s:8.2} s{note}   (hsi 64^3 {:.0}x faster)",
                brute_s / ours_64
            );
            // mesh_to_sdf at 256^3 (cell-centred grid of the same box).
            let verts: Vec<[f32; 3]> = c.tris.iter().flatten().map(|p| p.to_array()).collect();
            let idx: Vec<u32> = (0..verts.len() as u32).collect();
            let g = mesh_to_sdf::Grid::from_bounding_box(
                &c.min.to_array(),
                &c.max.to_array(),
                [256, 256, 256],
            );
            let m2s_s = secs(|| {
                let v = mesh_to_sdf::generate_grid_sdf(
                    &verts,
                    mesh_to_sdf::Topology::TriangleList(Some(&idx)),
                    &g,
                    mesh_to_sdf::SignMethod::Raycast,
                );
                assert_eq!(v.len(), 256usize.pow(3));
            });
            println!(
                "  mesh_to_sdf 256^3          {m2s_s:8.2} s   (hsi {:.1}x faster)",
                m2s_s / ours_256
            );
            entry["exact_bvh_per_node_256_s"] = json!(exact_s);
            entry["brute_force_64_s"] = json!(brute_s);
            entry["brute_force_64_sampled_every"] = json!(sample);
            entry["mesh_to_sdf_256_s"] = json!(m2s_s);
            entry["speedup_vs_mesh_to_sdf"] = json!(m2s_s / ours_256);
            entry["speedup_vs_brute_force_64"] = json!(brute_s / ours_64);
        }
        report.push(entry);
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/bench-sdf.json");
    let text = serde_json::to_string_pretty(
        &json!({"machine": format!("{threads} threads"), "results": report}),
    )
    .unwrap();
    std::fs::write(&path, text).unwrap();
    println!("wrote {}", path.display());
}

fn lens(s: f64, n: usize) -> f64 {
    n as f64 / s
}
