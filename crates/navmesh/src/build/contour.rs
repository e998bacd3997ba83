//! Stage 6: trace each region's outline on the cell corners and simplify it.
//!
//! Vertices where the neighbouring region changes are always kept, and edges between two
//! regions stay straight, so two regions' contours share their common edge exactly (same
//! end vertices); this is what lets the polygon mesh find its neighbours by matching edges.
//! Wall edges are refined until no raw corner strays more than `max_error` cells.

use super::compact::{CompactHeightfield, DIR_X, DIR_Z};
use super::regions::Regions;

/// A contour vertex in cell units: corner `x, z`, floor height `y`, and in `r` the region
/// across the edge that starts here (0 = wall).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ContourVertex {
    pub x: i32,
    pub y: i32,
    pub z: i32,
    pub r: u16,
}

#[derive(Debug, Clone)]
pub struct Contour {
    pub region: u16,
    pub verts: Vec<ContourVertex>,
}

/// Outlines of every region.
pub fn build_contours(chf: &CompactHeightfield, regions: &Regions, max_error: f32) -> Vec<Contour> {
    let (w, d) = (chf.width, chf.depth);
    let n = chf.spans.len();
    // Bit `dir` set: the edge in direction `dir` is on the region's boundary.
    let mut flags = vec![0u8; n];
    for z in 0..d {
        for x in 0..w {
            let (first, count) = chf.cells[x + z * w];
            for i in first as usize..first as usize + count as usize {
                let reg = regions.ids[i];
                if reg == 0 {
                    continue;
                }
                let mut same = 0u8;
                for dir in 0..4 {
                    if chf
                        .neighbour(x, z, i, dir)
                        .is_some_and(|ni| regions.ids[ni] == reg)
                    {
                        same |= 1 << dir;
                    }
                }
                let boundary = same ^ 0xf;
                // A lone cell (all four edges open) is too small to outline.
                flags[i] = if boundary == 0xf { 0 } else { boundary };
            }
        }
    }
    let mut contours = Vec::new();
    let mut raw = Vec::new();
    for z in 0..d {
        for x in 0..w {
            let (first, count) = chf.cells[x + z * w];
            for i in first as usize..first as usize + count as usize {
                if flags[i] == 0 {
                    continue;
                }
                raw.clear();
                walk(chf, regions, x, z, i, &mut flags, &mut raw);
                // A strip one or two cells wide collapses under the error bound (its far
                // side is within it); such regions are retried tighter rather than lost,
                // which would cut the walkable area where the agent just fits.
                let raw_area = area2_xz(&raw).abs();
                let mut simple = Vec::new();
                for error in [max_error, 0.5 * max_error.min(1.0), 0.0] {
                    simple = simplify(&raw, error);
                    remove_degenerate(&mut simple);
                    if simple.len() >= 3 && area2_xz(&simple).abs() * 2 >= raw_area {
                        break;
                    }
                }
                if simple.len() >= 3 {
                    contours.push(Contour {
                        region: regions.ids[i],
                        verts: simple,
                    });
                }
            }
        }
    }
    contours
}

/// Highest floor among the four cells around the corner between edges `dir` and `dir + 1`.
fn corner_height(chf: &CompactHeightfield, x: usize, z: usize, i: usize, dir: usize) -> i32 {
    let mut h = chf.spans[i].y as i32;
    let dirp = (dir + 1) & 3;
    for (d1, d2) in [(dir, dirp), (dirp, dir)] {
        if let Some(a) = chf.neighbour(x, z, i, d1) {
            h = h.max(chf.spans[a].y as i32);
            let ax = (x as i32 + DIR_X[d1]) as usize;
            let az = (z as i32 + DIR_Z[d1]) as usize;
            if let Some(b) = chf.neighbour(ax, az, a, d2) {
                h = h.max(chf.spans[b].y as i32);
            }
        }
    }
    h
}

/// Walks the boundary clockwise (seen from above), keeping the region on the right... of
/// each boundary edge it records the edge's end corner and the region across it.
fn walk(
    chf: &CompactHeightfield,
    regions: &Regions,
    mut x: usize,
    mut z: usize,
    mut i: usize,
    flags: &mut [u8],
    out: &mut Vec<ContourVertex>,
) {
    let mut dir = 0usize;
    while flags[i] & (1 << dir) == 0 {
        dir += 1;
    }
    let (start_dir, start_i) = (dir, i);
    // A corrupt link could loop forever; no outline is longer than every edge of every cell.
    let limit = 4 * chf.spans.len() + 8;
    for _ in 0..limit {
        if flags[i] & (1 << dir) != 0 {
            let y = corner_height(chf, x, z, i, dir);
            let (mut px, mut pz) = (x as i32, z as i32);
            match dir {
                0 => pz += 1,
                1 => {
                    px += 1;
                    pz += 1
                }
                2 => px += 1,
                _ => {}
            }
            let r = chf.neighbour(x, z, i, dir).map_or(0, |ni| regions.ids[ni]);
            out.push(ContourVertex { x: px, y, z: pz, r });
            flags[i] &= !(1 << dir);
            dir = (dir + 1) & 3;
        } else {
            let Some(ni) = chf.neighbour(x, z, i, dir) else {
                return;
            };
            x = (x as i32 + DIR_X[dir]) as usize;
            z = (z as i32 + DIR_Z[dir]) as usize;
            i = ni;
            dir = (dir + 3) & 3;
        }
        if i == start_i && dir == start_dir {
            return;
        }
    }
}

fn dist_point_segment_sq(px: i32, pz: i32, ax: i32, az: i32, bx: i32, bz: i32) -> f32 {
    let (pqx, pqz) = ((bx - ax) as f32, (bz - az) as f32);
    let (dx, dz) = ((px - ax) as f32, (pz - az) as f32);
    let len = pqx * pqx + pqz * pqz;
    let mut t = pqx * dx + pqz * dz;
    if len > 0.0 {
        t /= len;
    }
    let t = t.clamp(0.0, 1.0);
    let (ex, ez) = (
        ax as f32 + t * pqx - px as f32,
        az as f32 + t * pqz - pz as f32,
    );
    ex * ex + ez * ez
}

/// Keeps region junctions, then inserts the farthest raw corner of any wall edge until every
/// raw corner is within `max_error` cells. Traversal is in a fixed (lexicographic) direction
/// so both sides of an edge would simplify alike.
fn simplify(raw: &[ContourVertex], max_error: f32) -> Vec<ContourVertex> {
    let n = raw.len();
    // (vertex, index into raw)
    let mut out: Vec<(ContourVertex, usize)> = Vec::new();
    for i in 0..n {
        let next = (i + 1) % n;
        if raw[i].r != raw[next].r {
            out.push((raw[i], i));
        }
    }
    if out.is_empty() {
        // One neighbour all around: seed with the lower-left and upper-right corners.
        let mut ll = 0;
        let mut ur = 0;
        for (i, v) in raw.iter().enumerate() {
            let (l, u) = (&raw[ll], &raw[ur]);
            if v.x < l.x || (v.x == l.x && v.z < l.z) {
                ll = i;
            }
            if v.x > u.x || (v.x == u.x && v.z > u.z) {
                ur = i;
            }
        }
        out.push((raw[ll], ll));
        if ur != ll {
            out.push((raw[ur], ur));
        }
    }
    let max_sq = max_error * max_error;
    let mut i = 0;
    while i < out.len() {
        let ii = (i + 1) % out.len();
        let (a, ai) = out[i];
        let (b, bi) = out[ii];
        let (mut ax, mut az, mut bx, mut bz) = (a.x, a.z, b.x, b.z);
        let (mut ci, cinc, endi);
        if bx > ax || (bx == ax && bz > az) {
            cinc = 1;
            ci = (ai + 1) % n;
            endi = bi;
        } else {
            cinc = n - 1;
            ci = (bi + cinc) % n;
            endi = ai;
            std::mem::swap(&mut ax, &mut bx);
            std::mem::swap(&mut az, &mut bz);
        }
        let mut max_d = 0.0;
        let mut max_i = usize::MAX;
        // Only wall edges are refined; edges between regions stay straight.
        if raw[ci].r == 0 {
            while ci != endi {
                let d = dist_point_segment_sq(raw[ci].x, raw[ci].z, ax, az, bx, bz);
                if d > max_d {
                    max_d = d;
                    max_i = ci;
                }
                ci = (ci + cinc) % n;
            }
        }
        if max_i != usize::MAX && max_d > max_sq {
            out.insert(i + 1, (raw[max_i], max_i));
        } else {
            i += 1;
        }
    }
    // Each kept vertex carries the region of the raw edge that leaves it.
    out.iter()
        .map(|&(v, ri)| ContourVertex {
            r: raw[(ri + 1) % n].r,
            ..v
        })
        .collect()
}

/// Twice the signed area of a contour in cell units.
fn area2_xz(verts: &[ContourVertex]) -> i64 {
    let n = verts.len();
    (0..n)
        .map(|i| {
            let (a, b) = (verts[i], verts[(i + 1) % n]);
            a.x as i64 * b.z as i64 - b.x as i64 * a.z as i64
        })
        .sum()
}

fn remove_degenerate(verts: &mut Vec<ContourVertex>) {
    let mut i = 0;
    while verts.len() > 1 && i < verts.len() {
        let ni = (i + 1) % verts.len();
        if verts[i].x == verts[ni].x && verts[i].z == verts[ni].z {
            verts.remove(ni);
        } else {
            i += 1;
        }
    }
}
