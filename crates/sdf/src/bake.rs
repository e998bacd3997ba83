//! The grid bake, a pipeline of named stages with timers:
//!
//! 1. `bvh`: build the [`SceneBvh`].
//! 2. `band`: every triangle scatters exact distances into the nodes within `band` of it
//!    (parallel over x-slabs). A node closer than the band to the surface gets the exact
//!    distance, because its closest triangle always reaches it.
//! 3. `sign`: the sign of every band node, from the generalized winding number (default;
//!    evaluated on samples of each connected same-side component of the band, and node by node
//!    only where the samples disagree) or the pseudo-normal of the closest feature.
//! 4. `propagate`: a separable exact Euclidean distance transform (Felzenszwalb and
//!    Huttenlocher) carries the nearest band node to every other node; the node takes that
//!    seed's triangle and sign, and then the best triangle among its six neighbours'. Far from
//!    the surface the distance is the exact distance to a nearly-closest triangle.
//! 5. `labels`: the category of each node's triangle.
//!
//! The cost is dominated by the grid size: the band stage touches each triangle's neighbourhood
//! once, and everything else is a fixed number of passes over the nodes.

use crate::SignMode;
use crate::bvh::SceneBvh;
use crate::error::{Result, SdfError};
use crate::grid::{SdfGrid, validate_dims};
use crate::triangle::closest_point;
use glam::{Vec3, Vec3A};
use hsi_core::Scene;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// One validated set of bake settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BakeConfig {
    /// Nodes per axis (2..=1024).
    pub dims: [usize; 3],
    /// Margin added around the scene's box on every side.
    pub padding_m: f32,
    pub sign: SignMode,
    /// Half-width of the exact band, in voxels (of the largest spacing).
    pub band_voxels: f32,
    /// Also bake the semantic label grid.
    pub labels: bool,
}

impl Default for BakeConfig {
    fn default() -> Self {
        BakeConfig {
            dims: [256; 3],
            padding_m: 0.2,
            sign: SignMode::Winding,
            band_voxels: 2.0,
            labels: true,
        }
    }
}

impl BakeConfig {
    pub fn validate(&self) -> Result<()> {
        validate_dims(self.dims)?;
        if !(self.padding_m.is_finite() && self.padding_m >= 0.0) {
            return Err(SdfError::InvalidConfig {
                name: "padding_m",
                value: self.padding_m.to_string(),
                reason: "must be a finite, non-negative number of metres",
            });
        }
        if !(self.band_voxels.is_finite() && (1.0..=16.0).contains(&self.band_voxels)) {
            return Err(SdfError::InvalidConfig {
                name: "band_voxels",
                value: self.band_voxels.to_string(),
                reason: "must lie in [1, 16]",
            });
        }
        Ok(())
    }
}

/// Per-stage wall times and counts of a bake.
#[derive(Debug, Clone, Default, Serialize)]
pub struct BakeReport {
    pub dims: [usize; 3],
    pub triangles: usize,
    pub band_nodes: usize,
    pub bvh_s: f32,
    pub band_s: f32,
    pub sign_s: f32,
    pub propagate_s: f32,
    pub labels_s: f32,
    pub total_s: f32,
    pub grid_bytes: usize,
    pub bvh_bytes: usize,
}

/// Stage names, in order, as reported to the progress callback.
pub const STAGES: [&str; 5] = ["bvh", "band", "sign", "propagate", "labels"];

/// Bakes `scene` into a grid. `progress` is told when each stage starts.
pub fn bake(
    scene: &Scene,
    config: &BakeConfig,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<(SdfGrid, BakeReport)> {
    config.validate()?;
    let t0 = Instant::now();
    progress("bvh");
    let bvh = SceneBvh::build(scene)?;
    let bvh_s = t0.elapsed().as_secs_f32();
    let b = scene.world_aabb();
    let pad = Vec3::splat(config.padding_m.max(1e-3));
    let (grid, mut report) = bake_with_bvh(&bvh, b.min - pad, b.max + pad, config, progress)?;
    report.bvh_s = bvh_s;
    report.total_s = t0.elapsed().as_secs_f32();
    Ok((grid, report))
}

/// Bakes over explicit bounds with a prebuilt BVH.
pub fn bake_with_bvh(
    bvh: &SceneBvh,
    min: Vec3,
    max: Vec3,
    config: &BakeConfig,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<(SdfGrid, BakeReport)> {
    config.validate()?;
    let t0 = Instant::now();
    let dims = config.dims;
    let [nx, ny, nz] = dims;
    let n = nx * ny * nz;
    let spacing = (max - min) / Vec3::new(nx as f32 - 1.0, ny as f32 - 1.0, nz as f32 - 1.0);
    if !spacing.is_finite() || spacing.min_element() <= 0.0 {
        return Err(SdfError::InvalidConfig {
            name: "bounds",
            value: format!("{min}..{max}"),
            reason: "needs max > min on every axis",
        });
    }
    let band = config.band_voxels * spacing.max_element();
    let pos = |idx: usize| -> Vec3A {
        let k = idx % nz;
        let j = (idx / nz) % ny;
        let i = idx / (ny * nz);
        Vec3A::from(min + Vec3::new(i as f32, j as f32, k as f32) * spacing)
    };

    // Stage: band.
    progress("band");
    let t = Instant::now();
    let mut dist = vec![f32::INFINITY; n];
    let mut slot = vec![u32::MAX; n];
    let plane = ny * nz;
    let slabs = (rayon::current_num_threads() * 8).clamp(1, nx);
    let slab_len = nx.div_ceil(slabs);
    let tris = bvh.slot_triangles();
    dist.par_chunks_mut(slab_len * plane)
        .zip(slot.par_chunks_mut(slab_len * plane))
        .enumerate()
        .for_each(|(s, (dist, slot))| {
            let i_lo = s * slab_len;
            let i_hi = (i_lo + slab_len).min(nx);
            for (ti, t) in tris.iter().enumerate() {
                let tmin = t[0].min(t[1]).min(t[2]) - Vec3A::splat(band);
                let tmax = t[0].max(t[1]).max(t[2]) + Vec3A::splat(band);
                let lo = ((Vec3::from(tmin) - min) / spacing).ceil().max(Vec3::ZERO);
                let hi = ((Vec3::from(tmax) - min) / spacing).floor();
                if hi.x < 0.0 || hi.y < 0.0 || hi.z < 0.0 {
                    continue;
                }
                let (i0, i1) = ((lo.x as usize).max(i_lo), (hi.x as usize + 1).min(i_hi));
                let (j0, j1) = (lo.y as usize, (hi.y as usize + 1).min(ny));
                let (k0, k1) = (lo.z as usize, (hi.z as usize + 1).min(nz));
                if i0 >= i1 || j0 >= j1 || k0 >= k1 {
                    continue;
                }
                // t[3] is the unit normal (zero for degenerate triangles).
                let normal = t[3];
                let has_plane = normal != Vec3A::ZERO;
                for i in i0..i1 {
                    for j in j0..j1 {
                        for k in k0..k1 {
                            let idx = ((i - i_lo) * ny + j) * nz + k;
                            let p = Vec3A::from(
                                min + Vec3::new(i as f32, j as f32, k as f32) * spacing,
                            );
                            if has_plane && normal.dot(p - t[0]).abs() >= band {
                                continue;
                            }
                            let d = (closest_point(p, t[0], t[1], t[2]).0 - p).length();
                            if d < dist[idx] {
                                dist[idx] = d;
                                slot[idx] = ti as u32;
                            }
                        }
                    }
                }
            }
        });
    let band_s = t.elapsed().as_secs_f32();

    // Stage: sign of the band nodes.
    progress("sign");
    let t = Instant::now();
    let band_nodes: Vec<u32> = (0..n as u32)
        .into_par_iter()
        .filter(|&i| dist[i as usize] < band)
        .collect();
    if band_nodes.is_empty() {
        return Err(SdfError::InvalidConfig {
            name: "bounds",
            value: format!("{min}..{max}"),
            reason: "no surface lies inside the grid",
        });
    }
    let inside: Vec<bool> = match config.sign {
        SignMode::Winding => winding_signs(bvh, &band_nodes, &dist, &slot, dims, spacing, &pos),
        SignMode::PseudoNormal => band_nodes
            .par_iter()
            .map(|&i| {
                let p = Vec3::from(pos(i as usize));
                !bvh.outside_by_pseudo_normal_slot(p, slot[i as usize])
            })
            .collect(),
    };
    let mut negative = vec![false; n];
    for (&i, &inn) in band_nodes.iter().zip(&inside) {
        negative[i as usize] = inn;
    }
    let sign_s = t.elapsed().as_secs_f32();

    // Stage: propagate outside the band.
    progress("propagate");
    let t = Instant::now();
    let mut seed = vec![u32::MAX; n];
    let mut f = vec![f32::INFINITY; n];
    for &i in &band_nodes {
        seed[i as usize] = i;
        f[i as usize] = 0.0;
    }
    edt_pass_z(&mut f, &mut seed, dims, spacing.z);
    edt_pass_y(&mut f, &mut seed, dims, spacing.y);
    edt_pass_x(&mut f, &mut seed, dims, spacing.x);
    // Each node takes its seed's triangle and sign (band nodes are their own seed).
    let seeded_slot: Vec<u32> = seed.par_iter().map(|&s| slot[s as usize]).collect();
    let seeded_negative: Vec<bool> = seed.par_iter().map(|&s| negative[s as usize]).collect();
    drop(f);
    let mut out = vec![0.0f32; n];
    let mut out_slot = seeded_slot.clone();
    out.par_chunks_mut(plane)
        .zip(out_slot.par_chunks_mut(plane))
        .enumerate()
        .for_each(|(i, (row, row_slot))| {
            for j in 0..ny {
                for k in 0..nz {
                    let idx = (i * ny + j) * nz + k;
                    let local = j * nz + k;
                    let p = pos(idx);
                    if dist[idx] < band {
                        row[local] = dist[idx];
                        continue;
                    }
                    let mut best_slot = seeded_slot[idx];
                    let mut best = bvh.distance_to_slot(p, best_slot);
                    // Neighbours' triangles: a cheap correction where seeds switch.
                    let mut try_slot = |s: u32| {
                        if s != best_slot {
                            let d = bvh.distance_to_slot(p, s);
                            if d < best {
                                best = d;
                                best_slot = s;
                            }
                        }
                    };
                    if i > 0 {
                        try_slot(seeded_slot[idx - plane]);
                    }
                    if i + 1 < nx {
                        try_slot(seeded_slot[idx + plane]);
                    }
                    if j > 0 {
                        try_slot(seeded_slot[idx - nz]);
                    }
                    if j + 1 < ny {
                        try_slot(seeded_slot[idx + nz]);
                    }
                    if k > 0 {
                        try_slot(seeded_slot[idx - 1]);
                    }
                    if k + 1 < nz {
                        try_slot(seeded_slot[idx + 1]);
                    }
                    row[local] = best;
                    row_slot[local] = best_slot;
                }
            }
        });
    out.par_iter_mut()
        .zip(seeded_negative.par_iter())
        .for_each(|(d, &neg)| {
            if neg {
                *d = -*d;
            }
        });
    let propagate_s = t.elapsed().as_secs_f32();

    // Stage: labels.
    progress("labels");
    let t = Instant::now();
    let labels = config.labels.then(|| {
        out_slot
            .par_iter()
            .map(|&s| bvh.slot_category(s).id())
            .collect::<Vec<u8>>()
    });
    let labels_s = t.elapsed().as_secs_f32();
    let grid = SdfGrid::new(dims, min, max, out, labels)?;
    let report = BakeReport {
        dims,
        triangles: bvh.triangle_count(),
        band_nodes: band_nodes.len(),
        bvh_s: 0.0,
        band_s,
        sign_s,
        propagate_s,
        labels_s,
        total_s: t0.elapsed().as_secs_f32(),
        grid_bytes: grid.memory_bytes(),
        bvh_bytes: bvh.memory_bytes(),
    };
    Ok((grid, report))
}

/// Winding-number signs of the band nodes without evaluating every node.
///
/// Two neighbouring nodes whose unsigned distances add up to more than the distance between
/// them (plus a small margin for rounding) cannot have the surface between them, so they share
/// a sign. The band splits into
/// connected components of such pairs. A component that touches a triangle with an open edge
/// (a hole or the border of an open mesh) is evaluated node by node, because the winding
/// number can cross 0.5 across the hole without any surface in between. Any other component
/// is sampled (up to [`SIGN_SAMPLES`] nodes spread over it) and takes the samples' sign when
/// they agree, or is evaluated node by node when they do not.
fn winding_signs(
    bvh: &SceneBvh,
    band_nodes: &[u32],
    dist: &[f32],
    slot: &[u32],
    [nx, ny, nz]: [usize; 3],
    spacing: Vec3,
    pos: &(dyn Fn(usize) -> Vec3A + Sync),
) -> Vec<bool> {
    let n = nx * ny * nz;
    let mut band_index = vec![u32::MAX; n];
    for (b, &i) in band_nodes.iter().enumerate() {
        band_index[i as usize] = b as u32;
    }
    let mut parent: Vec<u32> = (0..band_nodes.len() as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            let up = parent[parent[x as usize] as usize];
            parent[x as usize] = up;
            x = up;
        }
        x
    }
    let plane = ny * nz;
    let steps = [
        (plane, spacing.x, nx),
        (nz, spacing.y, ny),
        (1, spacing.z, nz),
    ];
    for (b, &i) in band_nodes.iter().enumerate() {
        let i = i as usize;
        let coord = [i / plane, (i / nz) % ny, i % nz];
        for (axis, &(stride, step, len)) in steps.iter().enumerate() {
            if coord[axis] + 1 >= len {
                continue;
            }
            let j = i + stride;
            let nb = band_index[j];
            if nb != u32::MAX && dist[i] + dist[j] > step + (1e-3 * step).max(SAME_SIDE_MARGIN_M) {
                let (ra, rb) = (find(&mut parent, b as u32), find(&mut parent, nb));
                if ra != rb {
                    parent[ra as usize] = rb;
                }
            }
        }
    }
    // Members of each component, in band order.
    let roots: Vec<u32> = (0..band_nodes.len() as u32)
        .map(|b| find(&mut parent, b))
        .collect();
    let mut members: std::collections::HashMap<u32, Vec<u32>> = std::collections::HashMap::new();
    for (b, &r) in roots.iter().enumerate() {
        members.entry(r).or_default().push(b as u32);
    }
    let inside_at =
        |b: u32| bvh.winding_number(Vec3::from(pos(band_nodes[b as usize] as usize))) >= 0.5;
    // Work is flattened over nodes, not components, so one huge component cannot serialise it.
    let mut full: Vec<u32> = Vec::new();
    let mut sampled: Vec<Vec<u32>> = Vec::new();
    for (_, list) in members {
        // A component next to a hole can hold both signs without any surface between them
        // (the winding number passes 0.5 across the hole): evaluate it fully.
        let near_hole = list
            .iter()
            .any(|&b| bvh.slot_is_open(slot[band_nodes[b as usize] as usize]));
        if near_hole {
            full.extend_from_slice(&list);
        } else {
            sampled.push(list);
        }
    }
    let samples: Vec<(usize, u32)> = sampled
        .iter()
        .enumerate()
        .flat_map(|(c, list)| {
            let stride = list.len().div_ceil(SIGN_SAMPLES).max(1);
            list.iter().step_by(stride).map(move |&b| (c, b))
        })
        .collect();
    let sample_inside: Vec<bool> = samples.par_iter().map(|&(_, b)| inside_at(b)).collect();
    let mut votes = vec![(0usize, 0usize); sampled.len()];
    for (&(c, _), &s) in samples.iter().zip(&sample_inside) {
        if s {
            votes[c].0 += 1;
        } else {
            votes[c].1 += 1;
        }
    }
    let mut inside = vec![false; band_nodes.len()];
    for (list, &(yes, no)) in sampled.iter().zip(&votes) {
        if yes > 0 && no > 0 {
            full.extend_from_slice(list);
        } else {
            for &b in list {
                inside[b as usize] = yes > 0;
            }
        }
    }
    let full_inside: Vec<bool> = full.par_iter().map(|&b| inside_at(b)).collect();
    for (&b, s) in full.iter().zip(full_inside) {
        inside[b as usize] = s;
    }
    inside
}

/// Absolute slack in the same-side test: f32 point-triangle distances carry errors of a few
/// micrometres at room-sized coordinates, and a pair exactly straddling a face must not join.
const SAME_SIDE_MARGIN_M: f32 = 1e-4;

/// Winding-number samples per band component in [`winding_signs`].
pub const SIGN_SAMPLES: usize = 64;

/// Reference bake: an exact BVH query and sign at every node (tests and baselines).
pub fn bake_exact(
    bvh: &SceneBvh,
    min: Vec3,
    max: Vec3,
    dims: [usize; 3],
    sign: SignMode,
) -> Result<SdfGrid> {
    validate_dims(dims)?;
    let [nx, ny, nz] = dims;
    let spacing = (max - min) / Vec3::new(nx as f32 - 1.0, ny as f32 - 1.0, nz as f32 - 1.0);
    let values: Vec<f32> = (0..nx * ny * nz)
        .into_par_iter()
        .map(|idx| {
            let (i, j, k) = (idx / (ny * nz), (idx / nz) % ny, idx % nz);
            let p = min + Vec3::new(i as f32, j as f32, k as f32) * spacing;
            crate::signed_distance(bvh, p, sign).0
        })
        .collect();
    SdfGrid::new(dims, min, max, values, None)
}

/// 1D lower envelope of parabolas: `d[p] = min_q s2 (p - q)^2 + f[q]`, with the argmin.
fn edt_1d(
    f: &[f32],
    s2: f32,
    d: &mut [f32],
    arg: &mut [u32],
    v: &mut Vec<usize>,
    z: &mut Vec<f32>,
) {
    let n = f.len();
    v.clear();
    z.clear();
    for q in 0..n {
        if !f[q].is_finite() {
            continue;
        }
        let fq = f[q] + s2 * (q * q) as f32;
        loop {
            let Some(&r) = v.last() else {
                v.push(q);
                z.push(f32::NEG_INFINITY);
                break;
            };
            let fr = f[r] + s2 * (r * r) as f32;
            let s = (fq - fr) / (2.0 * s2 * (q as f32 - r as f32));
            if z.last().is_some_and(|&zl| s <= zl) {
                v.pop();
                z.pop();
                continue;
            }
            v.push(q);
            z.push(s);
            break;
        }
    }
    if v.is_empty() {
        d.fill(f32::INFINITY);
        arg.fill(u32::MAX);
        return;
    }
    let mut k = 0;
    for p in 0..n {
        while k + 1 < v.len() && z[k + 1] < p as f32 {
            k += 1;
        }
        let q = v[k];
        let dp = p as f32 - q as f32;
        d[p] = s2 * dp * dp + f[q];
        arg[p] = q as u32;
    }
}

fn edt_pass_z(f: &mut [f32], seed: &mut [u32], [_, _, nz]: [usize; 3], s: f32) {
    f.par_chunks_mut(nz)
        .zip(seed.par_chunks_mut(nz))
        .for_each_init(
            || {
                (
                    vec![0.0; nz],
                    vec![0u32; nz],
                    Vec::new(),
                    Vec::new(),
                    vec![0.0; nz],
                    vec![0u32; nz],
                )
            },
            |(d, arg, v, z, fin, sin), (frow, srow)| {
                fin.copy_from_slice(frow);
                sin.copy_from_slice(srow);
                edt_1d(fin, s * s, d, arg, v, z);
                for p in 0..nz {
                    frow[p] = d[p];
                    srow[p] = if arg[p] == u32::MAX {
                        u32::MAX
                    } else {
                        sin[arg[p] as usize]
                    };
                }
            },
        );
}

fn edt_pass_y(f: &mut [f32], seed: &mut [u32], [_, ny, nz]: [usize; 3], s: f32) {
    f.par_chunks_mut(ny * nz)
        .zip(seed.par_chunks_mut(ny * nz))
        .for_each_init(
            || {
                (
                    vec![0.0; ny],
                    vec![0u32; ny],
                    Vec::new(),
                    Vec::new(),
                    vec![0.0; ny],
                    vec![0u32; ny],
                )
            },
            |(d, arg, v, z, fin, sin), (fplane, splane)| {
                for k in 0..nz {
                    for j in 0..ny {
                        fin[j] = fplane[j * nz + k];
                        sin[j] = splane[j * nz + k];
                    }
                    edt_1d(fin, s * s, d, arg, v, z);
                    for j in 0..ny {
                        fplane[j * nz + k] = d[j];
                        splane[j * nz + k] = if arg[j] == u32::MAX {
                            u32::MAX
                        } else {
                            sin[arg[j] as usize]
                        };
                    }
                }
            },
        );
}

fn edt_pass_x(f: &mut [f32], seed: &mut [u32], [nx, ny, nz]: [usize; 3], s: f32) {
    let plane = ny * nz;
    // Lines along x are strided; compute per y-row in parallel, then scatter.
    let results: Vec<(Vec<f32>, Vec<u32>)> = (0..ny)
        .into_par_iter()
        .map_init(
            || {
                (
                    vec![0.0; nx],
                    vec![0u32; nx],
                    Vec::new(),
                    Vec::new(),
                    vec![0.0; nx],
                    vec![0u32; nx],
                )
            },
            |(d, arg, v, z, fin, sin), j| {
                let mut fo = vec![0.0f32; nx * nz];
                let mut so = vec![0u32; nx * nz];
                for k in 0..nz {
                    for i in 0..nx {
                        fin[i] = f[i * plane + j * nz + k];
                        sin[i] = seed[i * plane + j * nz + k];
                    }
                    edt_1d(fin, s * s, d, arg, v, z);
                    for i in 0..nx {
                        fo[i * nz + k] = d[i];
                        so[i * nz + k] = if arg[i] == u32::MAX {
                            u32::MAX
                        } else {
                            sin[arg[i] as usize]
                        };
                    }
                }
                (fo, so)
            },
        )
        .collect();
    for (j, (fo, so)) in results.into_iter().enumerate() {
        for i in 0..nx {
            let dst = i * plane + j * nz;
            f[dst..dst + nz].copy_from_slice(&fo[i * nz..(i + 1) * nz]);
            seed[dst..dst + nz].copy_from_slice(&so[i * nz..(i + 1) * nz]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edt_1d_matches_brute_force() {
        let f = [
            f32::INFINITY,
            0.0,
            f32::INFINITY,
            f32::INFINITY,
            0.0,
            f32::INFINITY,
            f32::INFINITY,
            f32::INFINITY,
            0.0,
        ];
        let (mut d, mut arg) = (vec![0.0; 9], vec![0u32; 9]);
        edt_1d(&f, 0.25, &mut d, &mut arg, &mut Vec::new(), &mut Vec::new());
        for p in 0..9 {
            let brute = (0..9)
                .filter(|&q| f[q].is_finite())
                .map(|q| 0.25 * ((p as f32 - q as f32).powi(2)) + f[q])
                .fold(f32::INFINITY, f32::min);
            assert!((d[p] - brute).abs() < 1e-6, "{p}");
            assert!(f[arg[p] as usize].is_finite());
        }
    }

    #[test]
    fn invalid_configs_are_rejected() {
        for bad in [
            BakeConfig {
                dims: [0, 8, 8],
                ..Default::default()
            },
            BakeConfig {
                dims: [2000, 8, 8],
                ..Default::default()
            },
            BakeConfig {
                padding_m: f32::NAN,
                ..Default::default()
            },
            BakeConfig {
                band_voxels: 0.1,
                ..Default::default()
            },
        ] {
            assert!(bad.validate().is_err(), "{bad:?}");
        }
    }
}
