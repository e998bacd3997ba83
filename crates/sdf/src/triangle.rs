//! Exact point-triangle distance (Ericson, *Real-Time Collision Detection* 5.1.5), with the
//! feature of the triangle the closest point lies on (for pseudo-normal signs).

use glam::Vec3A;

/// Where on a triangle the closest point lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    Vertex(u8),
    /// Edge `i` runs from vertex `i` to vertex `(i + 1) % 3`.
    Edge(u8),
    Face,
}

/// The closest point of triangle `(a, b, c)` to `p`, and its feature.
#[inline]
pub fn closest_point(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> (Vec3A, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Feature::Face)
}

/// Squared distance from `p` to the triangle.
#[inline]
pub fn distance_squared(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> f32 {
    (closest_point(p, a, b, c).0 - p).length_squared()
}

/// Signed solid angle of triangle `(a, b, c)` seen from `p` (van Oosterom and Strackee),
/// divided by 4 pi: the triangle's contribution to the winding number at `p`.
#[inline]
pub fn winding_contribution(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> f32 {
    let (x, y, z) = (a - p, b - p, c - p);
    let (lx, ly, lz) = (x.length(), y.length(), z.length());
    let det = x.dot(y.cross(z));
    let denom = lx * ly * lz + x.dot(y) * lz + y.dot(z) * lx + z.dot(x) * ly;
    det.atan2(denom) / (2.0 * std::f32::consts::PI)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the minimum over a fine barycentric sampling.
    fn sampled_distance(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> f32 {
        let n = 200;
        let mut best = f32::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
                let q = a + (b - a) * u + (c - a) * v;
                best = best.min((q - p).length());
            }
        }
        best
    }

    #[test]
    fn closest_point_matches_sampling_in_every_region() {
        let (a, b, c) = (
            Vec3A::new(0.0, 0.0, 0.0),
            Vec3A::new(1.0, 0.0, 0.0),
            Vec3A::new(0.2, 0.0, 1.0),
        );
        let mut seed = 1u32;
        let mut rnd = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 * 3.0 - 1.0
        };
        for _ in 0..300 {
            let p = Vec3A::new(rnd(), rnd() * 0.5, rnd());
            let exact = distance_squared(p, a, b, c).sqrt();
            let sampled = sampled_distance(p, a, b, c);
            assert!(
                exact <= sampled + 1e-5 && sampled - exact < 0.01,
                "{p}: {exact} vs {sampled}"
            );
        }
    }

    #[test]
    fn winding_of_a_closed_tetrahedron_is_one_inside_zero_outside() {
        let v = [
            Vec3A::new(0.0, 0.0, 0.0),
            Vec3A::new(1.0, 0.0, 0.0),
            Vec3A::new(0.0, 1.0, 0.0),
            Vec3A::new(0.0, 0.0, 1.0),
        ];
        // Outward-facing faces.
        let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let w = |p: Vec3A| -> f32 {
            faces
                .iter()
                .map(|f| winding_contribution(p, v[f[0]], v[f[1]], v[f[2]]))
                .sum()
        };
        assert!((w(Vec3A::splat(0.1)) - 1.0).abs() < 1e-5);
        assert!(w(Vec3A::splat(2.0)).abs() < 1e-5);
    }
}
