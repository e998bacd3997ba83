//! Self-penetration on the CPU: triangle pairs that intersect (a uniform grid over triangle
//! boxes, then edge-triangle tests), filtered by body part, and a conical local distance
//! penalty on the vertices that went through (after torch-mesh-isect's
//! `DistanceFieldPenetrationLoss`; differences in [`pair_penalty`]).
//!
//! Detection runs once per optimiser step (the pairs are an active set fixed during its line
//! searches); the penalty and its gradient run every evaluation.

use glam::Vec3;

/// Faces, their part, which part pairs may collide, and each face's rest-pose radius.
#[derive(Debug, Clone)]
pub struct SelfContactModel {
    pub faces: Vec<[u32; 3]>,
    face_part: Vec<u8>,
    /// `allowed[a * parts + b]`: part pairs tested (not the same part, not touching at rest).
    allowed: Vec<bool>,
    parts: usize,
    /// Cone base radius per face: distance from the centroid to its farthest corner at rest.
    radius: Vec<f32>,
}

impl SelfContactModel {
    /// `parts[v]` labels each vertex; a face's part is its first vertex's. Parts that share a
    /// mesh edge at rest are neighbours (a thigh and the gluteus) and are never tested.
    pub fn new(faces: &[[u32; 3]], parts: &[u8], part_count: usize, rest: &[Vec3]) -> Self {
        let face_part: Vec<u8> = faces.iter().map(|f| parts[f[0] as usize]).collect();
        let mut allowed = vec![true; part_count * part_count];
        for (fi, f) in faces.iter().enumerate() {
            let a = face_part[fi] as usize;
            for &v in f {
                let b = parts[v as usize] as usize;
                allowed[a * part_count + b] = false;
                allowed[b * part_count + a] = false;
            }
        }
        for p in 0..part_count {
            allowed[p * part_count + p] = false;
        }
        let radius = faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| rest[i as usize]);
                let m = (a + b + c) / 3.0;
                (a - m).length().max((b - m).length()).max((c - m).length())
            })
            .collect();
        SelfContactModel {
            faces: faces.to_vec(),
            face_part,
            allowed,
            parts: part_count,
            radius,
        }
    }

    /// Whether faces `f` and `g` belong to parts that are tested against each other.
    pub fn may_collide(&self, f: usize, g: usize) -> bool {
        let (a, b) = (self.face_part[f] as usize, self.face_part[g] as usize);
        self.allowed[a * self.parts + b]
    }

    /// Intersecting face pairs of the posed `verts` (each unordered pair once) into `out`.
    pub fn detect(&self, verts: &[Vec3], cell_m: f32, out: &mut Vec<(u32, u32)>) {
        out.clear();
        let nf = self.faces.len();
        if nf == 0 {
            return;
        }
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        let boxes: Vec<(Vec3, Vec3)> = self
            .faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| verts[i as usize]);
                let (mn, mx) = (a.min(b).min(c), a.max(b).max(c));
                lo = lo.min(mn);
                hi = hi.max(mx);
                (mn, mx)
            })
            .collect();
        if !lo.is_finite() || !hi.is_finite() {
            return;
        }
        let dims = ((hi - lo) / cell_m).floor().as_uvec3() + glam::UVec3::ONE;
        let cell = |p: Vec3| -> glam::UVec3 {
            ((p - lo) / cell_m)
                .floor()
                .as_uvec3()
                .min(dims - glam::UVec3::ONE)
        };
        let index = |c: glam::UVec3| ((c.x * dims.y + c.y) * dims.z + c.z) as usize;
        let ncell = (dims.x * dims.y * dims.z) as usize;
        // Counting sort of (cell, face) entries.
        let mut count = vec![0u32; ncell + 1];
        for (mn, mx) in &boxes {
            let (a, b) = (cell(*mn), cell(*mx));
            for x in a.x..=b.x {
                for y in a.y..=b.y {
                    for z in a.z..=b.z {
                        count[index(glam::UVec3::new(x, y, z)) + 1] += 1;
                    }
                }
            }
        }
        for i in 0..ncell {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut entries = vec![0u32; count[ncell] as usize];
        for (f, (mn, mx)) in boxes.iter().enumerate() {
            let (a, b) = (cell(*mn), cell(*mx));
            for x in a.x..=b.x {
                for y in a.y..=b.y {
                    for z in a.z..=b.z {
                        let i = index(glam::UVec3::new(x, y, z));
                        entries[fill[i] as usize] = f as u32;
                        fill[i] += 1;
                    }
                }
            }
        }
        for c in 0..ncell {
            let list = &entries[count[c] as usize..count[c + 1] as usize];
            for (i, &f) in list.iter().enumerate() {
                for &g in &list[i + 1..] {
                    let (f, g) = (f as usize, g as usize);
                    if !self.may_collide(f, g) {
                        continue;
                    }
                    let (bf, bg) = (boxes[f], boxes[g]);
                    let omin = bf.0.max(bg.0);
                    let omax = bf.1.min(bg.1);
                    if omin.cmpgt(omax).any() {
                        continue;
                    }
                    // Report each pair only in the cell holding its overlap's low corner.
                    if index(cell(omin)) != c {
                        continue;
                    }
                    let tf = self.faces[f].map(|i| verts[i as usize]);
                    let tg = self.faces[g].map(|i| verts[i as usize]);
                    if triangles_intersect(tf, tg) {
                        out.push((f as u32, g as u32));
                    }
                }
            }
        }
    }

    /// Energy of the active pairs at `verts`; adds `∂E/∂v` into `grad` (one per vertex).
    pub fn energy(&self, verts: &[Vec3], pairs: &[(u32, u32)], grad: &mut [Vec3]) -> f64 {
        let mut e = 0.0;
        for &(f, g) in pairs {
            for (recv, intr) in [(f as usize, g as usize), (g as usize, f as usize)] {
                let rf = self.faces[recv];
                for &u in &self.faces[intr] {
                    if rf.contains(&u) {
                        continue;
                    }
                    e += pair_penalty(verts, rf, u, self.radius[recv], grad);
                }
            }
        }
        e
    }
}

/// `Ψ = [min(h, 0) · max(0, 1 - ρ/r)]²` for vertex `u` against receiver face `f`: `h` is the
/// signed distance of `u` along the face normal from its centroid, `ρ` the distance from the
/// normal axis, `r` the face's rest radius. Zero outside the cone and in front of the face.
/// torch-mesh-isect uses the circumcircle and a quadratic-then-linear height profile;
/// this is the same cone with a plain squared depth, in metres. Adds the exact gradient
/// (through `u` and the face's three corners).
pub fn pair_penalty(verts: &[Vec3], f: [u32; 3], u: u32, r: f32, grad: &mut [Vec3]) -> f64 {
    let [a, b, c] = f.map(|i| verts[i as usize].as_dvec3());
    let p = verts[u as usize].as_dvec3();
    let e1 = b - a;
    let e2 = c - a;
    let m = e1.cross(e2);
    let mlen = m.length();
    if mlen < 1e-14 {
        return 0.0;
    }
    let n = m / mlen;
    let centroid = (a + b + c) / 3.0;
    let d = p - centroid;
    let h = n.dot(d);
    if h >= 0.0 {
        return 0.0;
    }
    let inplane = d - n * h;
    let rho = inplane.length();
    let r = r as f64;
    let s = 1.0 - rho / r;
    if s <= 0.0 {
        return 0.0;
    }
    let q = h;
    let val = (q * s).powi(2);
    let ehat = if rho > 1e-12 {
        inplane / rho
    } else {
        glam::DVec3::ZERO
    };
    let k = 2.0 * q * s;
    let g_d = (n * s - ehat * (q / r)) * k;
    let g_n = (d * s + ehat * (q * h / r)) * k;
    let g_m = (g_n - n * n.dot(g_n)) / mlen;
    let ga = (e1 - e2).cross(g_m) - g_d / 3.0;
    let gb = e2.cross(g_m) - g_d / 3.0;
    let gc = g_m.cross(e1) - g_d / 3.0;
    grad[u as usize] += g_d.as_vec3();
    grad[f[0] as usize] += ga.as_vec3();
    grad[f[1] as usize] += gb.as_vec3();
    grad[f[2] as usize] += gc.as_vec3();
    val
}

/// Segment `p`–`q` against triangle `t`: the ray test, within the segment's length.
fn segment_hits(p: Vec3, q: Vec3, t: [Vec3; 3]) -> bool {
    hsi_core::geometry::ray_triangle(p, q - p, t).is_some_and(|hit| hit.t <= 1.0)
}

/// Whether two triangles intersect: an edge of one crosses the other (coplanar contact does
/// not count).
pub fn triangles_intersect(a: [Vec3; 3], b: [Vec3; 3]) -> bool {
    (0..3).any(|i| segment_hits(a[i], a[(i + 1) % 3], b))
        || (0..3).any(|i| segment_hits(b[i], b[(i + 1) % 3], a))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn penalty_gradient_matches_finite_differences() {
        let mut verts = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.05, 0.001, 0.0),
            Vec3::new(0.01, 0.04, 0.003),
            Vec3::new(0.018, 0.012, -0.006),
        ];
        let f = [0u32, 1, 2];
        let r = 0.04;
        let mut g = vec![Vec3::ZERO; 4];
        let e0 = pair_penalty(&verts, f, 3, r, &mut g);
        assert!(e0 > 0.0);
        let h = 1e-4f32;
        for v in 0..4 {
            for k in 0..3 {
                let orig = verts[v][k];
                verts[v][k] = orig + h;
                let ep = pair_penalty(&verts, f, 3, r, &mut [Vec3::ZERO; 4]);
                verts[v][k] = orig - h;
                let em = pair_penalty(&verts, f, 3, r, &mut [Vec3::ZERO; 4]);
                verts[v][k] = orig;
                let fd = (ep - em) / (2.0 * h as f64);
                let an = g[v][k] as f64;
                assert!(
                    (fd - an).abs() <= 2e-3 * an.abs().max(1e-4),
                    "vertex {v} axis {k}: {fd:e} vs {an:e}"
                );
            }
        }
        // In front of the face: nothing.
        verts[3].z = 0.01;
        assert_eq!(pair_penalty(&verts, f, 3, r, &mut g), 0.0);
    }

    #[test]
    fn detection_finds_crossing_triangles_of_other_parts_only() {
        // Two crossing triangles (parts 0 and 2), one far away (part 1).
        let verts = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.1, 0.0, 0.0),
            Vec3::new(0.0, 0.1, 0.0),
            Vec3::new(0.02, 0.02, -0.05),
            Vec3::new(0.02, 0.02, 0.05),
            Vec3::new(0.08, 0.08, 0.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.1, 1.0, 1.0),
            Vec3::new(1.0, 1.1, 1.0),
        ];
        let faces = vec![[0u32, 1, 2], [3, 4, 5], [6, 7, 8]];
        let parts = vec![0u8, 0, 0, 2, 2, 2, 1, 1, 1];
        let m = SelfContactModel::new(&faces, &parts, 3, &verts);
        let mut pairs = Vec::new();
        m.detect(&verts, 0.03, &mut pairs);
        assert_eq!(pairs, vec![(0, 1)]);
        let mut g = vec![Vec3::ZERO; verts.len()];
        assert!(m.energy(&verts, &pairs, &mut g) > 0.0);
        // Same part: filtered.
        let same = SelfContactModel::new(&faces, &[0, 0, 0, 0, 0, 0, 1, 1, 1], 3, &verts);
        same.detect(&verts, 0.03, &mut pairs);
        assert!(pairs.is_empty());
        // Brute force agrees on a random soup.
        let mut s = 7u32;
        let mut rnd = || {
            s = s.wrapping_mul(1664525).wrapping_add(1013904223);
            (s >> 8) as f32 / (1u32 << 24) as f32
        };
        let soup: Vec<Vec3> = (0..300)
            .map(|_| Vec3::new(rnd(), rnd(), rnd()) * 0.3)
            .collect();
        let sf: Vec<[u32; 3]> = (0..100).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
        let sp: Vec<u8> = (0..300).map(|v| (v / 3 % 4) as u8).collect();
        // Rest radii from a shrunken copy so parts never touch at rest.
        let m = SelfContactModel::new(&sf, &sp, 4, &soup);
        m.detect(&soup, 0.05, &mut pairs);
        let mut brute = Vec::new();
        for f in 0..100usize {
            for g in f + 1..100 {
                if sp[3 * f] != sp[3 * g]
                    && triangles_intersect(
                        sf[f].map(|i| soup[i as usize]),
                        sf[g].map(|i| soup[i as usize]),
                    )
                {
                    brute.push((f as u32, g as u32));
                }
            }
        }
        pairs.sort_unstable();
        assert_eq!(pairs, brute);
        assert!(!brute.is_empty());
    }
}
