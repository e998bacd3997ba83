//! Stage 7: triangulate each contour and merge triangles into convex polygons.
//!
//! All arithmetic is on integer cell corners, so orientation tests are exact. Contours arrive
//! clockwise seen from above; they are reversed to counter-clockwise in (x, z) (positive
//! `area2`) before ear clipping, which is the convention of every test here.

use super::contour::Contour;
use std::collections::HashMap;

/// Polygons over welded integer vertices (cell units).
#[derive(Debug, Clone, Default)]
pub struct PolyMesh {
    /// `(x, y, z)` in cells.
    pub verts: Vec<[i32; 3]>,
    /// Vertex indices, counter-clockwise in (x, z).
    pub polys: Vec<Vec<u32>>,
}

#[inline]
fn area2(a: [i32; 3], b: [i32; 3], c: [i32; 3]) -> i64 {
    let (abx, abz) = ((b[0] - a[0]) as i64, (b[2] - a[2]) as i64);
    let (acx, acz) = ((c[0] - a[0]) as i64, (c[2] - a[2]) as i64);
    abx * acz - acx * abz
}

#[inline]
fn left(a: [i32; 3], b: [i32; 3], c: [i32; 3]) -> bool {
    area2(a, b, c) > 0
}

#[inline]
fn left_on(a: [i32; 3], b: [i32; 3], c: [i32; 3]) -> bool {
    area2(a, b, c) >= 0
}

#[inline]
fn same_xz(a: [i32; 3], b: [i32; 3]) -> bool {
    a[0] == b[0] && a[2] == b[2]
}

fn between(a: [i32; 3], b: [i32; 3], c: [i32; 3]) -> bool {
    if area2(a, b, c) != 0 {
        return false;
    }
    if a[0] != b[0] {
        (a[0] <= c[0] && c[0] <= b[0]) || (a[0] >= c[0] && c[0] >= b[0])
    } else {
        (a[2] <= c[2] && c[2] <= b[2]) || (a[2] >= c[2] && c[2] >= b[2])
    }
}

fn intersect(a: [i32; 3], b: [i32; 3], c: [i32; 3], d: [i32; 3]) -> bool {
    let proper = {
        let (abc, abd, cda, cdb) = (
            area2(a, b, c),
            area2(a, b, d),
            area2(c, d, a),
            area2(c, d, b),
        );
        abc != 0
            && abd != 0
            && cda != 0
            && cdb != 0
            && ((abc > 0) ^ (abd > 0))
            && ((cda > 0) ^ (cdb > 0))
    };
    proper || between(a, b, c) || between(a, b, d) || between(c, d, a) || between(c, d, b)
}

/// Ear clipping state over one polygon's vertex positions.
struct Ears<'a> {
    pts: &'a [[i32; 3]],
    ring: Vec<usize>,
}

impl Ears<'_> {
    fn p(&self, k: usize) -> [i32; 3] {
        self.pts[self.ring[k % self.ring.len()]]
    }

    /// Segment k..j does not cross any edge of the remaining ring.
    fn diagonalie(&self, i: usize, j: usize) -> bool {
        let n = self.ring.len();
        let (d0, d1) = (self.p(i), self.p(j));
        for k in 0..n {
            let k1 = (k + 1) % n;
            if k == i || k1 == i || k == j || k1 == j {
                continue;
            }
            let (p0, p1) = (self.p(k), self.p(k1));
            if same_xz(d0, p0) || same_xz(d1, p0) || same_xz(d0, p1) || same_xz(d1, p1) {
                continue;
            }
            if intersect(d0, d1, p0, p1) {
                return false;
            }
        }
        true
    }

    fn in_cone(&self, i: usize, j: usize) -> bool {
        let n = self.ring.len();
        let (pi, pj) = (self.p(i), self.p(j));
        let (p_prev, p_next) = (self.p(i + n - 1), self.p(i + 1));
        if left_on(p_prev, pi, p_next) {
            left(pi, pj, p_prev) && left(pj, pi, p_next)
        } else {
            !(left_on(pi, pj, p_next) && left_on(pj, pi, p_prev))
        }
    }

    fn is_ear(&self, i: usize) -> bool {
        let n = self.ring.len();
        let (a, b) = ((i + n - 1) % n, (i + 1) % n);
        self.in_cone(a, b) && self.diagonalie(a, b)
    }
}

/// Triangulates a simple counter-clockwise polygon; picks the ear with the shortest diagonal
/// (Recast's rule, which avoids slivers). Returns index triples into `pts`, or the
/// triangles found before it got stuck.
pub fn triangulate(pts: &[[i32; 3]]) -> (Vec<[usize; 3]>, bool) {
    let mut ears = Ears {
        pts,
        ring: (0..pts.len()).collect(),
    };
    let mut flags: Vec<bool> = (0..pts.len()).map(|i| ears.is_ear(i)).collect();
    let mut tris = Vec::with_capacity(pts.len().saturating_sub(2));
    while ears.ring.len() > 3 {
        let n = ears.ring.len();
        let mut best = usize::MAX;
        let mut best_len = i64::MAX;
        for i in 0..n {
            if flags[i] {
                let (a, b) = (ears.p(i + n - 1), ears.p(i + 1));
                let (dx, dz) = ((b[0] - a[0]) as i64, (b[2] - a[2]) as i64);
                let len = dx * dx + dz * dz;
                if len < best_len {
                    best_len = len;
                    best = i;
                }
            }
        }
        if best == usize::MAX {
            return (tris, false);
        }
        let i = best;
        let (a, c) = ((i + n - 1) % n, (i + 1) % n);
        tris.push([ears.ring[a], ears.ring[i], ears.ring[c]]);
        ears.ring.remove(i);
        flags.remove(i);
        let n = ears.ring.len();
        let a = if i == 0 { n - 1 } else { i - 1 };
        let c = i % n;
        flags[a] = ears.is_ear(a);
        flags[c] = ears.is_ear(c);
    }
    if ears.ring.len() == 3 {
        tris.push([ears.ring[0], ears.ring[1], ears.ring[2]]);
    }
    (tris, true)
}

/// Merges `b` into `a` across their shared edge if the result is convex and small enough.
fn try_merge(a: &[u32], b: &[u32], verts: &[[i32; 3]], max_verts: usize) -> Option<Vec<u32>> {
    let (na, nb) = (a.len(), b.len());
    if na + nb - 2 > max_verts {
        return None;
    }
    for i in 0..na {
        let (u, v) = (a[i], a[(i + 1) % na]);
        for j in 0..nb {
            if b[j] == v && b[(j + 1) % nb] == u {
                let mut merged = Vec::with_capacity(na + nb - 2);
                for k in 0..na {
                    merged.push(a[(i + 1 + k) % na]);
                }
                for k in 2..nb {
                    merged.push(b[(j + k) % nb]);
                }
                return is_strictly_convex(&merged, verts).then_some(merged);
            }
        }
    }
    None
}

fn is_strictly_convex(poly: &[u32], verts: &[[i32; 3]]) -> bool {
    let n = poly.len();
    (0..n).all(|k| {
        let a = verts[poly[(k + n - 1) % n] as usize];
        let b = verts[poly[k] as usize];
        let c = verts[poly[(k + 1) % n] as usize];
        left(a, b, c)
    })
}

/// Welds vertices on the same corner whose heights are within 2 cells.
#[derive(Default)]
struct Welder {
    map: HashMap<(i32, i32), Vec<u32>>,
}

impl Welder {
    fn add(&mut self, mesh: &mut PolyMesh, v: [i32; 3]) -> u32 {
        let list = self.map.entry((v[0], v[2])).or_default();
        for &k in list.iter() {
            if (mesh.verts[k as usize][1] - v[1]).abs() <= 2 {
                return k;
            }
        }
        let k = mesh.verts.len() as u32;
        mesh.verts.push(v);
        list.push(k);
        k
    }
}

/// Statistics of the polygon stage.
#[derive(Debug, Clone, Copy, Default)]
pub struct PolyStats {
    pub contours_failed: usize,
    pub triangles: usize,
}

/// Triangulates every contour and greedily merges triangles across their longest shared
/// edges into convex polygons of at most `max_verts` vertices.
pub fn build_poly_mesh(contours: &[Contour], max_verts: usize) -> (PolyMesh, PolyStats) {
    let mut mesh = PolyMesh::default();
    let mut welder = Welder::default();
    let mut stats = PolyStats::default();
    let mut pts: Vec<[i32; 3]> = Vec::new();
    for contour in contours {
        pts.clear();
        // Clockwise from above is counter-clockwise in (x, z) with this area sign? Check and
        // normalise rather than assume.
        pts.extend(contour.verts.iter().map(|v| [v.x, v.y, v.z]));
        let mut signed: i64 = 0;
        for k in 0..pts.len() {
            let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
            signed += a[0] as i64 * b[2] as i64 - b[0] as i64 * a[2] as i64;
        }
        if signed == 0 {
            stats.contours_failed += 1;
            continue;
        }
        if signed < 0 {
            pts.reverse();
        }
        let (tris, complete) = triangulate(&pts);
        if !complete {
            stats.contours_failed += 1;
        }
        stats.triangles += tris.len();
        let ids: Vec<u32> = pts.iter().map(|&p| welder.add(&mut mesh, p)).collect();
        let mut polys: Vec<Option<Vec<u32>>> = tris
            .iter()
            .filter_map(|t| {
                let p = vec![ids[t[0]], ids[t[1]], ids[t[2]]];
                // Welding can collapse a sliver; drop it.
                (p[0] != p[1]
                    && p[1] != p[2]
                    && p[0] != p[2]
                    && area2(
                        mesh.verts[p[0] as usize],
                        mesh.verts[p[1] as usize],
                        mesh.verts[p[2] as usize],
                    ) > 0)
                    .then_some(Some(p))
            })
            .collect();
        merge_polys(&mut polys, &mesh.verts, max_verts);
        mesh.polys.extend(polys.into_iter().flatten());
    }
    (mesh, stats)
}

fn merge_polys(polys: &mut [Option<Vec<u32>>], verts: &[[i32; 3]], max_verts: usize) {
    loop {
        let mut owner: HashMap<(u32, u32), usize> = HashMap::new();
        for (pi, p) in polys.iter().enumerate() {
            if let Some(p) = p {
                for k in 0..p.len() {
                    owner.insert((p[k], p[(k + 1) % p.len()]), pi);
                }
            }
        }
        // Interior edges, longest first.
        let mut edges: Vec<(i64, u32, u32)> = owner
            .keys()
            .filter(|&&(u, v)| u < v && owner.contains_key(&(v, u)))
            .map(|&(u, v)| {
                let (a, b) = (verts[u as usize], verts[v as usize]);
                let (dx, dz) = ((a[0] - b[0]) as i64, (a[2] - b[2]) as i64);
                (dx * dx + dz * dz, u, v)
            })
            .collect();
        edges.sort_unstable_by(|x, y| y.cmp(x));
        let mut merged_any = false;
        let mut touched = vec![false; polys.len()];
        for (_, u, v) in edges {
            let (Some(&pa), Some(&pb)) = (owner.get(&(u, v)), owner.get(&(v, u))) else {
                continue;
            };
            if pa == pb || touched[pa] || touched[pb] {
                continue;
            }
            let (Some(a), Some(b)) = (&polys[pa], &polys[pb]) else {
                continue;
            };
            if let Some(m) = try_merge(a, b, verts, max_verts) {
                polys[pa] = Some(m);
                polys[pb] = None;
                touched[pa] = true;
                touched[pb] = true;
                merged_any = true;
            }
        }
        if !merged_any {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: i32, z: i32) -> [i32; 3] {
        [x, 0, z]
    }

    #[test]
    fn triangulates_a_concave_l_shape_into_n_minus_2_triangles() {
        // Counter-clockwise in (x, z) with area2 > 0.
        let pts = [v(0, 0), v(4, 0), v(4, 2), v(2, 2), v(2, 4), v(0, 4)];
        let (tris, complete) = triangulate(&pts);
        assert!(complete);
        assert_eq!(tris.len(), 4);
        let area: i64 = tris
            .iter()
            .map(|t| area2(pts[t[0]], pts[t[1]], pts[t[2]]))
            .sum();
        assert_eq!(area, 2 * 12);
        assert!(
            tris.iter()
                .all(|t| area2(pts[t[0]], pts[t[1]], pts[t[2]]) > 0)
        );
    }

    #[test]
    fn merges_into_convex_polygons_only() {
        let pts = [v(0, 0), v(4, 0), v(4, 2), v(2, 2), v(2, 4), v(0, 4)];
        let (tris, _) = triangulate(&pts);
        let mut polys: Vec<Option<Vec<u32>>> = tris
            .iter()
            .map(|t| Some(t.iter().map(|&i| i as u32).collect()))
            .collect();
        merge_polys(&mut polys, &pts, 6);
        let polys: Vec<Vec<u32>> = polys.into_iter().flatten().collect();
        // An L needs at least two convex pieces.
        assert!(polys.len() >= 2 && polys.len() <= 3, "{polys:?}");
        for p in &polys {
            assert!(is_strictly_convex(p, &pts), "{p:?}");
        }
    }
}
