//! Stage 5: partition the walkable cells into regions that contour tracing can outline.
//!
//! Monotone partitioning (Recast's `rcBuildRegionsMonotone`): row by row, runs of cells merge
//! with the single region above them when that region continues into only this run. It is the
//! fastest partitioner and makes regions without holes, so every region is one simple
//! polygon; its cost is long thin regions, which polygon merging partly repairs. Watershed
//! (nicer tessellation, slower, can make holes) is not implemented.

use super::compact::CompactHeightfield;
use super::heightfield::AREA_NULL;

/// Region id per open span; 0 means not walkable.
#[derive(Debug, Clone)]
pub struct Regions {
    pub ids: Vec<u16>,
    pub count: u16,
}

#[derive(Clone, Copy, Default)]
struct Sweep {
    id: u16,
    /// Number of cells in this run whose -z neighbour is in `nei`.
    samples: u32,
    /// Region above (-z), 0 for none, `u16::MAX` when more than one.
    nei: u16,
}

const MANY: u16 = u16::MAX;

/// Monotone regions, then walkable islands with fewer than `min_island_cells` cells removed.
pub fn build_regions(
    chf: &mut CompactHeightfield,
    min_island_cells: u32,
) -> Result<Regions, RegionOverflow> {
    drop_small_islands(chf, min_island_cells);
    let (w, d) = (chf.width, chf.depth);
    let mut ids = vec![0u16; chf.spans.len()];
    let mut next_id: u32 = 1;
    let mut sweeps: Vec<Sweep> = vec![Sweep::default(); w + 1];
    let mut prev_count: Vec<u32> = Vec::new();
    for z in 0..d {
        // Row-local run ids start at 1.
        let mut run: usize = 1;
        prev_count.clear();
        prev_count.resize(next_id as usize + 1, 0);
        sweeps.clear();
        sweeps.push(Sweep::default());
        for x in 0..w {
            let (first, count) = chf.cells[x + z * w];
            for i in first as usize..first as usize + count as usize {
                if chf.areas[i] == AREA_NULL {
                    continue;
                }
                let mut prev_run = 0usize;
                if let Some(a) = chf.neighbour(x, z, i, 0)
                    && chf.areas[a] != AREA_NULL
                    && ids[a] != 0
                {
                    prev_run = ids[a] as usize;
                }
                if prev_run == 0 {
                    prev_run = run;
                    run += 1;
                    sweeps.push(Sweep::default());
                }
                if let Some(a) = chf.neighbour(x, z, i, 3)
                    && chf.areas[a] != AREA_NULL
                {
                    let above = ids[a];
                    if above != 0 {
                        let sw = &mut sweeps[prev_run];
                        if sw.nei == 0 || sw.nei == above {
                            sw.nei = above;
                            sw.samples += 1;
                            prev_count[above as usize] += 1;
                        } else {
                            sw.nei = MANY;
                        }
                    }
                }
                // Run ids are row-local until remapped below.
                ids[i] = prev_run as u16;
                if run >= u16::MAX as usize - 1 {
                    return Err(RegionOverflow);
                }
            }
        }
        for sw in sweeps.iter_mut().skip(1) {
            if sw.nei != 0 && sw.nei != MANY && prev_count[sw.nei as usize] == sw.samples {
                sw.id = sw.nei;
            } else {
                if next_id >= u16::MAX as u32 - 1 {
                    return Err(RegionOverflow);
                }
                sw.id = next_id as u16;
                next_id += 1;
            }
        }
        for x in 0..w {
            let (first, count) = chf.cells[x + z * w];
            for i in first as usize..first as usize + count as usize {
                if ids[i] != 0 {
                    ids[i] = sweeps[ids[i] as usize].id;
                }
            }
        }
        if prev_count.len() < next_id as usize + 1 {
            prev_count.resize(next_id as usize + 1, 0);
        }
    }
    Ok(Regions {
        ids,
        count: (next_id - 1) as u16,
    })
}

/// More regions than a u16 id holds.
#[derive(Debug, Clone, Copy, thiserror::Error)]
#[error("more than 65534 regions; use larger cells or a smaller scene")]
pub struct RegionOverflow;

/// Clears connected walkable components smaller than `min_cells` (a table top, a shelf).
fn drop_small_islands(chf: &mut CompactHeightfield, min_cells: u32) {
    if min_cells == 0 {
        return;
    }
    let (w, d) = (chf.width, chf.depth);
    let mut seen = vec![false; chf.spans.len()];
    let mut stack: Vec<(usize, usize, usize)> = Vec::new();
    let mut members: Vec<usize> = Vec::new();
    for z in 0..d {
        for x in 0..w {
            let (first, count) = chf.cells[x + z * w];
            for i in first as usize..first as usize + count as usize {
                if seen[i] || chf.areas[i] == AREA_NULL {
                    continue;
                }
                members.clear();
                seen[i] = true;
                stack.push((x, z, i));
                while let Some((cx, cz, ci)) = stack.pop() {
                    members.push(ci);
                    for dir in 0..4 {
                        if let Some(ni) = chf.neighbour(cx, cz, ci, dir)
                            && !seen[ni]
                            && chf.areas[ni] != AREA_NULL
                        {
                            seen[ni] = true;
                            let nx = (cx as i32 + super::compact::DIR_X[dir]) as usize;
                            let nz = (cz as i32 + super::compact::DIR_Z[dir]) as usize;
                            stack.push((nx, nz, ni));
                        }
                    }
                }
                if (members.len() as u32) < min_cells {
                    for &m in &members {
                        chf.areas[m] = AREA_NULL;
                    }
                }
            }
        }
    }
}
