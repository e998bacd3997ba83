//! Overlay geometry: unlit lines (depth-tested, or drawn on top) and unlit triangles, built on
//! the CPU each frame from what the panels switch on.

use super::Vertex;
use glam::Vec3;

/// Lines and triangles without normals (the shader draws them unlit).
#[derive(Debug, Clone, Default)]
pub struct Overlay {
    /// Line list, hidden behind geometry.
    pub lines: Vec<Vertex>,
    /// Line list, drawn over everything (skeletons, goals).
    pub on_top: Vec<Vertex>,
    /// Triangle list (the SDF slice).
    pub triangles: Vec<Vertex>,
}

fn v(p: Vec3, color: [f32; 3]) -> Vertex {
    Vertex {
        position: p.to_array(),
        normal: [0.0; 3],
        color,
    }
}

impl Overlay {
    pub fn clear(&mut self) {
        self.lines.clear();
        self.on_top.clear();
        self.triangles.clear();
    }

    pub fn line(&mut self, a: Vec3, b: Vec3, color: [f32; 3], on_top: bool) {
        let list = if on_top {
            &mut self.on_top
        } else {
            &mut self.lines
        };
        list.push(v(a, color));
        list.push(v(b, color));
    }

    /// A horizontal circle.
    pub fn circle(&mut self, centre: Vec3, radius: f32, color: [f32; 3], on_top: bool) {
        self.ring(centre, Vec3::X * radius, Vec3::Z * radius, color, on_top);
    }

    /// A wire sphere (three great circles).
    pub fn sphere(&mut self, centre: Vec3, radius: f32, color: [f32; 3], on_top: bool) {
        let (x, y, z) = (Vec3::X * radius, Vec3::Y * radius, Vec3::Z * radius);
        for (u, v) in [(x, y), (y, z), (x, z)] {
            self.ring(centre, u, v, color, on_top);
        }
    }

    /// The ellipse `centre + u cos a + v sin a`, in 24 segments.
    fn ring(&mut self, centre: Vec3, u: Vec3, v: Vec3, color: [f32; 3], on_top: bool) {
        let n = 24;
        let p = |k: usize| {
            let a = k as f32 / n as f32 * std::f32::consts::TAU;
            centre + u * a.cos() + v * a.sin()
        };
        for k in 0..n {
            self.line(p(k), p(k + 1), color, on_top);
        }
    }

    /// An arrow from `from` along `dir` (its length is the arrow's).
    pub fn arrow(&mut self, from: Vec3, dir: Vec3, color: [f32; 3], on_top: bool) {
        let to = from + dir;
        self.line(from, to, color, on_top);
        let side = dir.cross(Vec3::Y).normalize_or_zero() * dir.length() * 0.2;
        let back = -dir * 0.3;
        self.line(to, to + back + side, color, on_top);
        self.line(to, to + back - side, color, on_top);
    }

    /// An axis-aligned wire box.
    pub fn wire_box(&mut self, min: Vec3, max: Vec3, color: [f32; 3], on_top: bool) {
        let c = |i: u32| {
            Vec3::new(
                if i & 1 == 0 { min.x } else { max.x },
                if i & 2 == 0 { min.y } else { max.y },
                if i & 4 == 0 { min.z } else { max.z },
            )
        };
        for (a, b) in [
            (0, 1),
            (2, 3),
            (4, 5),
            (6, 7),
            (0, 2),
            (1, 3),
            (4, 6),
            (5, 7),
            (0, 4),
            (1, 5),
            (2, 6),
            (3, 7),
        ] {
            self.line(c(a), c(b), color, on_top);
        }
    }

    /// An unlit quad `a b c d` (counter-clockwise), per-corner colours.
    pub fn quad(&mut self, p: [Vec3; 4], colors: [[f32; 3]; 4]) {
        for i in [0, 1, 2, 0, 2, 3] {
            self.triangles.push(v(p[i], colors[i]));
        }
    }
}

/// A diverging colour map for signed distances: blue inside, white at the surface band's
/// edge, red far outside; the zero level is drawn dark by the caller's contour.
pub fn distance_colour(d: f32) -> [f32; 3] {
    let t = (d / 0.5).clamp(-1.0, 1.0);
    if t < 0.0 {
        let s = -t;
        [1.0 - 0.8 * s, 1.0 - 0.6 * s, 1.0]
    } else {
        [1.0, 1.0 - 0.7 * t, 1.0 - 0.85 * t]
    }
}
