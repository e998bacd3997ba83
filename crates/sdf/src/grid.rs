//! The baked signed distance grid and its queries.
//!
//! Samples sit on grid nodes, corners aligned with the bounds (PROX's convention): node
//! `(i, j, k)` is at `min + (i, j, k) * spacing` with `spacing = (max - min) / (dims - 1)`,
//! stored with `z` fastest (`index = (i * ny + j) * nz + k`, numpy's C order for `[x, y, z]`).
//! Inside the bounds a query is the trilinear interpolation of the eight surrounding nodes;
//! outside it is the value at the nearest point `c` of the box plus the distance to it,
//! `f(c) + |p - c|`, which is continuous and never underestimates how far the box is.

use crate::error::{Result, SdfError};
use glam::Vec3;
use hsi_core::Category;

/// Largest accepted size of one grid axis.
pub const MAX_DIM: usize = 1024;

/// A signed distance grid with optional semantic labels (category of the nearest surface).
#[derive(Debug, Clone, PartialEq)]
pub struct SdfGrid {
    dims: [usize; 3],
    min: Vec3,
    max: Vec3,
    spacing: Vec3,
    inv_spacing: Vec3,
    /// Index of the last cell per axis (`dims - 2`), as floats for clamping.
    last_cell: Vec3,
    distances: Vec<f32>,
    labels: Option<Vec<u8>>,
}

impl SdfGrid {
    /// Checks and wraps baked data.
    pub fn new(
        dims: [usize; 3],
        min: Vec3,
        max: Vec3,
        distances: Vec<f32>,
        labels: Option<Vec<u8>>,
    ) -> Result<SdfGrid> {
        validate_dims(dims)?;
        if !(min.is_finite() && max.is_finite() && max.cmpgt(min).all()) {
            return Err(SdfError::InvalidConfig {
                name: "bounds",
                value: format!("{min}..{max}"),
                reason: "needs finite bounds with max > min on every axis",
            });
        }
        let n = dims[0] * dims[1] * dims[2];
        if distances.len() != n || labels.as_ref().is_some_and(|l| l.len() != n) {
            return Err(SdfError::InvalidConfig {
                name: "distances",
                value: distances.len().to_string(),
                reason: "length differs from the product of the dims",
            });
        }
        let spacing = (max - min)
            / Vec3::new(
                dims[0] as f32 - 1.0,
                dims[1] as f32 - 1.0,
                dims[2] as f32 - 1.0,
            );
        Ok(SdfGrid {
            dims,
            min,
            max,
            spacing,
            inv_spacing: Vec3::ONE / spacing,
            last_cell: Vec3::new(
                dims[0] as f32 - 2.0,
                dims[1] as f32 - 2.0,
                dims[2] as f32 - 2.0,
            ),
            distances,
            labels,
        })
    }

    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }
    pub fn min(&self) -> Vec3 {
        self.min
    }
    pub fn max(&self) -> Vec3 {
        self.max
    }
    /// Distance between neighbouring nodes along each axis.
    pub fn spacing(&self) -> Vec3 {
        self.spacing
    }
    pub fn distances(&self) -> &[f32] {
        &self.distances
    }
    pub fn labels(&self) -> Option<&[u8]> {
        self.labels.as_deref()
    }

    #[inline]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (i * self.dims[1] + j) * self.dims[2] + k
    }

    #[inline]
    pub fn node_position(&self, i: usize, j: usize, k: usize) -> Vec3 {
        self.min + Vec3::new(i as f32, j as f32, k as f32) * self.spacing
    }

    /// Heap bytes of distances and labels.
    pub fn memory_bytes(&self) -> usize {
        self.distances.len() * 4 + self.labels.as_ref().map_or(0, Vec::len)
    }

    /// Trilinear signed distance at `p`.
    #[inline]
    pub fn distance(&self, p: Vec3) -> f32 {
        let c = p.clamp(self.min, self.max);
        let (cell, t) = self.cell(c);
        let v = self.corners(cell);
        let x00 = v[0] + (v[4] - v[0]) * t.x;
        let x01 = v[1] + (v[5] - v[1]) * t.x;
        let x10 = v[2] + (v[6] - v[2]) * t.x;
        let x11 = v[3] + (v[7] - v[3]) * t.x;
        let y0 = x00 + (x10 - x00) * t.y;
        let y1 = x01 + (x11 - x01) * t.y;
        let inside = y0 + (y1 - y0) * t.z;
        if c == p {
            inside
        } else {
            inside + (p - c).length()
        }
    }

    /// Signed distance and its analytic gradient at `p` (see the module doc outside the box).
    #[inline]
    pub fn distance_and_gradient(&self, p: Vec3) -> (f32, Vec3) {
        let c = p.clamp(self.min, self.max);
        let (cell, t) = self.cell(c);
        let v = self.corners(cell);
        let (tx, ty, tz) = (t.x, t.y, t.z);
        let lerp = |a: f32, b: f32, s: f32| a + (b - a) * s;
        // Values at the eight corners: v[(dx << 2) | (dy << 1) | dz].
        let d = lerp(
            lerp(lerp(v[0], v[4], tx), lerp(v[2], v[6], tx), ty),
            lerp(lerp(v[1], v[5], tx), lerp(v[3], v[7], tx), ty),
            tz,
        );
        let gx = lerp(
            lerp(v[4] - v[0], v[6] - v[2], ty),
            lerp(v[5] - v[1], v[7] - v[3], ty),
            tz,
        );
        let gy = lerp(
            lerp(v[2] - v[0], v[6] - v[4], tx),
            lerp(v[3] - v[1], v[7] - v[5], tx),
            tz,
        );
        let gz = lerp(
            lerp(v[1] - v[0], v[5] - v[4], tx),
            lerp(v[3] - v[2], v[7] - v[6], tx),
            ty,
        );
        let mut grad = Vec3::new(gx, gy, gz) * self.inv_spacing;
        if c == p {
            return (d, grad);
        }
        // Outside: clamped axes do not move c, and |p - c| adds its own gradient.
        let off = p - c;
        let clamped = off.abs().cmpgt(Vec3::ZERO);
        grad = Vec3::select(clamped, Vec3::ZERO, grad);
        let len = off.length();
        (d + len, grad + off / len)
    }

    /// Batched [`SdfGrid::distance`] into a caller-owned buffer.
    pub fn distances_into(&self, points: &[Vec3], out: &mut [f32]) {
        for (p, o) in points.iter().zip(out.iter_mut()) {
            *o = self.distance(*p);
        }
    }

    /// Batched [`SdfGrid::distance_and_gradient`] into caller-owned buffers.
    pub fn gradients_into(&self, points: &[Vec3], distance: &mut [f32], gradient: &mut [Vec3]) {
        for ((p, d), g) in points
            .iter()
            .zip(distance.iter_mut())
            .zip(gradient.iter_mut())
        {
            (*d, *g) = self.distance_and_gradient(*p);
        }
    }

    /// Category of the surface nearest to the node nearest to `p`, if labels were baked.
    pub fn label(&self, p: Vec3) -> Option<Category> {
        let labels = self.labels.as_ref()?;
        let u = ((p.clamp(self.min, self.max) - self.min) * self.inv_spacing).round();
        let i = (u.x as usize).min(self.dims[0] - 1);
        let j = (u.y as usize).min(self.dims[1] - 1);
        let k = (u.z as usize).min(self.dims[2] - 1);
        Category::from_id(labels[self.index(i, j, k)])
    }

    /// The cell containing clamped point `c` and the position inside it (0..1 per axis).
    #[inline]
    fn cell(&self, c: Vec3) -> ([usize; 3], Vec3) {
        let u = (c - self.min) * self.inv_spacing;
        let f = u.floor().max(Vec3::ZERO).min(self.last_cell);
        let t = (u - f).clamp(Vec3::ZERO, Vec3::ONE);
        ([f.x as usize, f.y as usize, f.z as usize], t)
    }

    #[inline]
    fn corners(&self, [i, j, k]: [usize; 3]) -> [f32; 8] {
        let (ny, nz) = (self.dims[1], self.dims[2]);
        let base = (i * ny + j) * nz + k;
        let (sx, sy) = (ny * nz, nz);
        let d = &self.distances;
        [
            d[base],
            d[base + 1],
            d[base + sy],
            d[base + sy + 1],
            d[base + sx],
            d[base + sx + 1],
            d[base + sx + sy],
            d[base + sx + sy + 1],
        ]
    }
}

pub(crate) fn validate_dims(dims: [usize; 3]) -> Result<()> {
    if dims.iter().any(|&d| !(2..=MAX_DIM).contains(&d)) {
        return Err(SdfError::InvalidDims { dims });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear_grid() -> SdfGrid {
        // f(x, y, z) = x + 2y - z is reproduced exactly by trilinear interpolation.
        let dims = [4, 5, 6];
        let (min, max) = (Vec3::new(-1.0, 0.0, 1.0), Vec3::new(2.0, 1.0, 3.0));
        let sp = (max - min) / Vec3::new(3.0, 4.0, 5.0);
        let mut d = Vec::new();
        for i in 0..4 {
            for j in 0..5 {
                for k in 0..6 {
                    let p = min + Vec3::new(i as f32, j as f32, k as f32) * sp;
                    d.push(p.x + 2.0 * p.y - p.z);
                }
            }
        }
        SdfGrid::new(dims, min, max, d, None).unwrap()
    }

    #[test]
    fn trilinear_reproduces_linear_fields_and_their_gradient() {
        let g = linear_grid();
        for p in [
            Vec3::new(0.3, 0.7, 2.2),
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(2.0, 1.0, 3.0),
        ] {
            let (d, grad) = g.distance_and_gradient(p);
            assert!((d - (p.x + 2.0 * p.y - p.z)).abs() < 1e-5);
            assert!((grad - Vec3::new(1.0, 2.0, -1.0)).length() < 1e-4, "{grad}");
            assert_eq!(d, g.distance(p));
        }
    }

    #[test]
    fn outside_adds_the_distance_to_the_box_continuously() {
        let g = linear_grid();
        let edge = Vec3::new(2.0, 0.5, 2.0);
        let out = edge + Vec3::X * 0.5;
        assert!((g.distance(out) - (g.distance(edge) + 0.5)).abs() < 1e-5);
        // Continuity across the boundary.
        let just_in = edge - Vec3::X * 1e-4;
        assert!((g.distance(just_in) - g.distance(edge + Vec3::X * 1e-4)).abs() < 1e-3);
        let (_, grad) = g.distance_and_gradient(out);
        assert!((grad - Vec3::new(1.0, 2.0, -1.0)).length() < 1e-4, "{grad}");
    }

    #[test]
    fn bad_dims_and_sizes_are_rejected() {
        assert!(matches!(
            SdfGrid::new([1, 2, 2], Vec3::ZERO, Vec3::ONE, vec![0.0; 4], None),
            Err(SdfError::InvalidDims { .. })
        ));
        assert!(SdfGrid::new([2, 2, 2], Vec3::ZERO, Vec3::ONE, vec![0.0; 7], None).is_err());
        assert!(SdfGrid::new([2, 2, 2], Vec3::ONE, Vec3::ZERO, vec![0.0; 8], None).is_err());
        assert!(validate_dims([MAX_DIM + 1, 2, 2]).is_err());
    }
}
