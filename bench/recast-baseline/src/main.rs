//! Recast/Detour against hsi-navmesh on the same triangles and the same query points, in one
//! process: bake time (Recast's RecastDemo solo-mesh pipeline, watershed regions, with and
//! without its detail mesh), nearest polygon, and path queries (Detour findPath +
//! findStraightPath against hsi's corridor and shortest modes).
//!
//! `cargo run --release --manifest-path bench/recast-baseline/Cargo.toml -- <scene.obj> [cell_m] [climb_m]`
#![allow(unsafe_code, clippy::unwrap_used)]

use hsi_core::glam::Vec3;
use hsi_navmesh::{
    NavConfig, NavMesh, NavQuery, Path, PathMode, PolyId, build_navmesh, scene_triangles,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recastnavigation_sys::*;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

struct RecastTimes {
    total_ms: f64,
    detail_ms: f64,
    polys: i32,
}

/// RecastDemo's Sample_SoloMesh::handleBuild, with the same agent as hsi.
unsafe fn recast_bake(
    verts: &[f32],
    tris: &[i32],
    cfg: &NavConfig,
) -> (RecastTimes, *mut dtNavMesh) {
    unsafe {
        let ctx = CreateContext(false);
        let nverts = (verts.len() / 3) as i32;
        let ntris = (tris.len() / 3) as i32;
        let t0 = Instant::now();
        let mut bmin = [f32::INFINITY; 3];
        let mut bmax = [f32::NEG_INFINITY; 3];
        for v in verts.chunks(3) {
            for k in 0..3 {
                bmin[k] = bmin[k].min(v[k]);
                bmax[k] = bmax[k].max(v[k]);
            }
        }
        let cs = cfg.cell_size_m;
        let ch = cfg.cell_height_m;
        let walkable_height = (cfg.agent_height_m / ch).ceil() as i32;
        let walkable_climb = (cfg.max_climb_m / ch).floor() as i32;
        let walkable_radius = (cfg.agent_radius_m / cs).ceil() as i32;
        let (mut w, mut h) = (0, 0);
        rcCalcGridSize(bmin.as_ptr(), bmax.as_ptr(), cs, &mut w, &mut h);
        let hf = rcAllocHeightfield();
        assert!(rcCreateHeightfield(
            ctx,
            hf,
            w,
            h,
            bmin.as_ptr(),
            bmax.as_ptr(),
            cs,
            ch
        ));
        let mut areas = vec![0u8; ntris as usize];
        rcMarkWalkableTriangles(
            ctx,
            cfg.max_slope_deg,
            verts.as_ptr(),
            nverts,
            tris.as_ptr(),
            ntris,
            areas.as_mut_ptr(),
        );
        assert!(rcRasterizeTriangles(
            ctx,
            verts.as_ptr(),
            nverts,
            tris.as_ptr(),
            areas.as_ptr(),
            ntris,
            hf,
            walkable_climb
        ));
        rcFilterLowHangingWalkableObstacles(ctx, walkable_climb, hf);
        rcFilterLedgeSpans(ctx, walkable_height, walkable_climb, hf);
        rcFilterWalkableLowHeightSpans(ctx, walkable_height, hf);
        let chf = rcAllocCompactHeightfield();
        assert!(rcBuildCompactHeightfield(
            ctx,
            walkable_height,
            walkable_climb,
            hf,
            chf
        ));
        rcFreeHeightField(hf);
        assert!(rcErodeWalkableArea(ctx, walkable_radius, chf));
        assert!(rcBuildDistanceField(ctx, chf));
        // RecastDemo: regionMinSize 8, regionMergeSize 20 (cells squared).
        assert!(rcBuildRegions(ctx, chf, 0, 8 * 8, 20 * 20));
        let cset = rcAllocContourSet();
        let max_edge_len = (12.0 / cs) as i32;
        assert!(rcBuildContours(
            ctx,
            chf,
            cfg.edge_max_error_cells,
            max_edge_len,
            cset,
            1
        ));
        let pmesh = rcAllocPolyMesh();
        assert!(rcBuildPolyMesh(ctx, cset, 6, pmesh));
        let t_poly = t0.elapsed().as_secs_f64() * 1e3;
        let dmesh = rcAllocPolyMeshDetail();
        assert!(rcBuildPolyMeshDetail(
            ctx,
            pmesh,
            chf,
            cs * 6.0,
            ch * 1.0,
            dmesh
        ));
        let total_ms = t0.elapsed().as_secs_f64() * 1e3;
        let pm = &mut *pmesh;
        for i in 0..pm.npolys as usize {
            *pm.flags.add(i) = 1;
        }
        let dm = &*dmesh;
        let mut params: dtNavMeshCreateParams = std::mem::zeroed();
        params.verts = pm.verts;
        params.vertCount = pm.nverts;
        params.polys = pm.polys;
        params.polyAreas = pm.areas;
        params.polyFlags = pm.flags;
        params.polyCount = pm.npolys;
        params.nvp = pm.nvp;
        params.detailMeshes = dm.meshes;
        params.detailVerts = dm.verts;
        params.detailVertsCount = dm.nverts;
        params.detailTris = dm.tris;
        params.detailTriCount = dm.ntris;
        params.walkableHeight = cfg.agent_height_m;
        params.walkableRadius = cfg.agent_radius_m;
        params.walkableClimb = cfg.max_climb_m;
        params.bmin = pm.bmin;
        params.bmax = pm.bmax;
        params.cs = cs;
        params.ch = ch;
        params.buildBvTree = true;
        let mut data: *mut u8 = std::ptr::null_mut();
        let mut size = 0;
        assert!(dtCreateNavMeshData(&mut params, &mut data, &mut size));
        let nav = dtAllocNavMesh();
        let st = dtNavMesh_init1(nav, data, size, dtTileFlags_DT_TILE_FREE_DATA as i32);
        assert!(st & DT_SUCCESS != 0);
        let polys = pm.npolys;
        rcFreeCompactHeightfield(chf);
        rcFreeContourSet(cset);
        rcFreePolyMesh(pmesh);
        rcFreePolyMeshDetail(dmesh);
        DeleteContext(ctx);
        (
            RecastTimes {
                total_ms,
                detail_ms: total_ms - t_poly,
                polys,
            },
            nav,
        )
    }
}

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

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .expect("usage: recast-baseline <scene> [cell_m] [climb_m]");
    let cell: f32 = args.get(2).map_or(0.1, |s| s.parse().unwrap());
    let climb: f32 = args.get(3).map_or(0.4, |s| s.parse().unwrap());
    let scene = hsi_core::io::load_scene(std::path::Path::new(path), &Default::default()).unwrap();
    let tris = scene_triangles(&scene);
    let cfg = NavConfig {
        cell_size_m: cell,
        cell_height_m: cell,
        max_climb_m: climb,
        ..NavConfig::default()
    };
    let verts: Vec<f32> = tris
        .iter()
        .flat_map(|t| t.iter().flat_map(|p| p.to_array()))
        .collect();
    let idx: Vec<i32> = (0..(tris.len() * 3) as i32).collect();
    let reps = 7;
    let mut rc_total = Vec::new();
    let mut rc_detail = Vec::new();
    let mut hsi_total = Vec::new();
    let mut rc_polys = 0;
    let mut nav: *mut dtNavMesh = std::ptr::null_mut();
    let mut mesh = None;
    for _ in 0..reps {
        // Interleaved, so both see the same machine state.
        let (t, n) = unsafe { recast_bake(&verts, &idx, &cfg) };
        rc_total.push(t.total_ms);
        rc_detail.push(t.detail_ms);
        rc_polys = t.polys;
        if !nav.is_null() {
            unsafe { dtFreeNavMesh(nav) };
        }
        nav = n;
        let t0 = Instant::now();
        mesh = Some(build_navmesh(&tris, &cfg).unwrap().0);
        hsi_total.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let mesh = mesh.unwrap();
    let (rc_ms, rc_detail_ms, hsi_ms) = (median(rc_total), median(rc_detail), median(hsi_total));
    println!(
        "{path}: {} triangles, cell {cell} m, agent r {} h {} climb {climb}",
        tris.len(),
        cfg.agent_radius_m,
        cfg.agent_height_m
    );
    println!(
        "  bake   Recast {rc_ms:7.1} ms (of which detail mesh {rc_detail_ms:.1}; {rc_polys} polys)   hsi {hsi_ms:7.1} ms ({} polys)   Recast/hsi {:.2}x, without detail {:.2}x",
        mesh.poly_count(),
        rc_ms / hsi_ms,
        (rc_ms - rc_detail_ms) / hsi_ms
    );

    // Queries on the same points.
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut q = NavQuery::new();
    let mut pairs = Vec::new();
    while pairs.len() < 2000 {
        let (a, b) = (random_point(&mesh, &mut rng), random_point(&mesh, &mut rng));
        if let (Some((pa, _)), Some((pb, _))) = (q.nearest_poly(&mesh, a), q.nearest_poly(&mesh, b))
            && mesh.island(pa) == mesh.island(pb)
        {
            pairs.push((a, b));
        }
    }
    unsafe {
        let dq = dtAllocNavMeshQuery();
        assert!(dtNavMeshQuery_init(dq, nav, 4096) & DT_SUCCESS != 0);
        let mut filter: dtQueryFilter = std::mem::zeroed();
        dtQueryFilter_dtQueryFilter(&mut filter);
        let ext = [1.0f32, 2.0, 1.0];
        let nearest = |p: Vec3| -> Option<(dtPolyRef, [f32; 3])> {
            let (mut r, mut pt) = (0, [0f32; 3]);
            let st = dtNavMeshQuery_findNearestPoly(
                dq,
                p.to_array().as_ptr(),
                ext.as_ptr(),
                &filter,
                &mut r,
                pt.as_mut_ptr(),
            );
            (st & DT_SUCCESS != 0 && r != 0).then_some((r, pt))
        };
        // Nearest polygon.
        let t0 = Instant::now();
        let mut found = 0;
        for &(a, _) in &pairs {
            found += nearest(a + Vec3::Y * 0.1).is_some() as usize;
        }
        let dt_nearest_us = t0.elapsed().as_secs_f64() * 1e6 / pairs.len() as f64;
        let t0 = Instant::now();
        for &(a, _) in &pairs {
            let _ = q.nearest_poly(&mesh, a + Vec3::Y * 0.1);
        }
        let hsi_nearest_us = t0.elapsed().as_secs_f64() * 1e6 / pairs.len() as f64;
        println!(
            "  nearest polygon   Detour {dt_nearest_us:6.2} us ({found}/{} found)   hsi {hsi_nearest_us:6.2} us   Detour/hsi {:.2}x",
            pairs.len(),
            dt_nearest_us / hsi_nearest_us
        );

        // Paths: Detour findPath + findStraightPath on pairs both meshes hold.
        let mut polys = vec![0 as dtPolyRef; 4096];
        let mut straight = vec![0f32; 3 * 512];
        let mut flags = vec![0u8; 512];
        let mut refs = vec![0 as dtPolyRef; 512];
        let both: Vec<_> = pairs
            .iter()
            .filter_map(|&(a, b)| Some((a, b, nearest(a)?, nearest(b)?)))
            .collect();
        let mut best_find = f64::INFINITY;
        let mut best_full = f64::INFINITY;
        let mut dt_len = 0.0f64;
        for _ in 0..3 {
            let mut find_s = 0.0;
            let t0 = Instant::now();
            dt_len = 0.0;
            for &(_, _, (sr, sp), (er, ep)) in &both {
                let mut n = 0;
                let t1 = Instant::now();
                dtNavMeshQuery_findPath(
                    dq,
                    sr,
                    er,
                    sp.as_ptr(),
                    ep.as_ptr(),
                    &filter,
                    polys.as_mut_ptr(),
                    &mut n,
                    4096,
                );
                find_s += t1.elapsed().as_secs_f64();
                let mut ns = 0;
                dtNavMeshQuery_findStraightPath(
                    dq,
                    sp.as_ptr(),
                    ep.as_ptr(),
                    polys.as_ptr(),
                    n,
                    straight.as_mut_ptr(),
                    flags.as_mut_ptr(),
                    refs.as_mut_ptr(),
                    &mut ns,
                    512,
                    0,
                );
                for k in 1..ns as usize {
                    let a = Vec3::from_slice(&straight[3 * (k - 1)..3 * k]);
                    let b = Vec3::from_slice(&straight[3 * k..3 * k + 3]);
                    dt_len += a.distance(b) as f64;
                }
            }
            best_full = best_full.min(t0.elapsed().as_secs_f64() * 1e6 / both.len() as f64);
            best_find = best_find.min(find_s * 1e6 / both.len() as f64);
        }
        let mut p = Path::default();
        let mut time_mode = |mode: PathMode| {
            q.mode = mode;
            let mut best = f64::INFINITY;
            let mut len = 0.0f64;
            for _ in 0..3 {
                len = 0.0;
                let t0 = Instant::now();
                for &(a, b, _, _) in &both {
                    len += q.find_path(&mesh, a, b, &mut p).unwrap() as f64;
                }
                best = best.min(t0.elapsed().as_secs_f64() * 1e6 / both.len() as f64);
            }
            (best, len)
        };
        let (corr_us, corr_len) = time_mode(PathMode::Corridor);
        let (short_us, short_len) = time_mode(PathMode::Shortest);
        println!(
            "  path ({} pairs)  Detour findPath {best_find:6.2} us, + findStraightPath {best_full:6.2} us",
            both.len()
        );
        println!(
            "                    hsi corridor {corr_us:6.2} us (Detour/hsi {:.2}x)   hsi shortest {short_us:6.2} us (Detour/hsi {:.2}x)",
            best_full / corr_us,
            best_full / short_us
        );
        println!(
            "                    total length: Detour {:.1} m, hsi corridor {:.1} m, hsi shortest {:.1} m (Detour {:+.2} % over shortest)",
            dt_len,
            corr_len,
            short_len,
            (dt_len / short_len - 1.0) * 100.0
        );
        dtFreeNavMeshQuery(dq);
        dtFreeNavMesh(nav);
    }
}
