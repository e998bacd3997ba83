//! Scene pictures without a GPU: an orthographic z-buffer rasteriser, coloured by category and
//! Lambert-shaded, with anchors drawn on top. `top` looks straight down; `iso` looks from 45
//! degrees of yaw and 35 degrees of pitch with walls cut away at 0.3 m so the room stays
//! visible. Used for the README pictures and for quick looks at generated rooms.

use anyhow::{Result, bail};
use hsi_core::glam::{Mat3, Vec2, Vec3};
use hsi_core::{Anchor, Category, Scene};

/// Which way the picture looks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum View {
    Top,
    Iso,
}

/// Wall height kept in the cut-away `iso` view.
const WALL_CUT_M: f32 = 0.3;

/// Extra things drawn over the scene: navmesh polygons and paths.
#[derive(Debug, Clone, Default)]
pub struct Overlay {
    /// Convex polygons (world positions), filled translucent green and outlined.
    pub polygons: Vec<Vec<Vec3>>,
    /// Polylines, drawn thick in orange.
    pub paths: Vec<Vec<Vec3>>,
    /// Extra triangles with their own colours (linear RGB), depth-tested with the scene.
    pub triangles: Vec<([Vec3; 3], [f32; 3])>,
}

/// A scene holding only a floor slab from `min` to `max` (its top at `max.y`), to draw bodies
/// on.
pub fn floor_scene(name: &str, min: Vec3, max: Vec3) -> Scene {
    let mut scene = Scene::new(name);
    scene.add(
        "floor",
        hsi_core::Category::Floor,
        hsi_core::Transform::IDENTITY,
        std::sync::Arc::new(hsi_core::TriMesh::cuboid(min, max)),
        Vec::new(),
        hsi_core::ObjectSource::MeshFile {
            path: "floor".into(),
            node: None,
            unit_scale: 1.0,
            z_up: false,
        },
    );
    scene
}

/// Renders `scene` to PNG bytes.
pub fn draw(scene: &Scene, pixels_per_m: f32, view: View, overlay: &Overlay) -> Result<Vec<u8>> {
    let mut b = scene.world_aabb();
    for (tri, _) in &overlay.triangles {
        for p in tri {
            b.min = b.min.min(*p);
            b.max = b.max.max(*p);
        }
    }
    if b.is_empty() {
        bail!("scene `{}` is empty: nothing to draw", scene.name);
    }
    // view_from_world: rows are the screen right, screen up and towards-the-viewer axes.
    let view_from_world = match view {
        View::Top => Mat3::from_cols(Vec3::X, Vec3::NEG_Z, Vec3::Y).transpose(),
        View::Iso => {
            let yaw = Mat3::from_rotation_y(45f32.to_radians());
            let pitch = Mat3::from_rotation_x(-35f32.to_radians());
            (yaw * pitch).transpose()
        }
    };
    let cut = |c: Category| view == View::Iso && c == Category::Wall;
    let project = |p: Vec3| view_from_world * p;
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    for c in b.corners() {
        let q = project(Vec3::new(c.x, c.y.min(b.min.y + 2.0), c.z));
        lo = lo.min(q.truncate());
        hi = hi.max(q.truncate());
    }
    let margin = 0.2;
    let w = (((hi.x - lo.x + 2.0 * margin) * pixels_per_m).ceil() as u32).max(1);
    let h = (((hi.y - lo.y + 2.0 * margin) * pixels_per_m).ceil() as u32).max(1);
    if u64::from(w) * u64::from(h) > 64_000_000 {
        bail!("picture would be {w}x{h} pixels; lower --pixels-per-m");
    }
    // Screen: x to the right, y down.
    let to_px = |p: Vec3| {
        let q = project(p);
        Vec3::new(
            (q.x - lo.x + margin) * pixels_per_m,
            (hi.y - q.y + margin) * pixels_per_m,
            q.z,
        )
    };
    let mut depth = vec![f32::NEG_INFINITY; (w * h) as usize];
    let mut colour = vec![[245u8, 245, 245]; (w * h) as usize];
    let light = Vec3::new(-0.4, 1.0, 0.3).normalize();
    let scene_tris = scene
        .world_triangles()
        .map(|t| (t.positions, t.category.colour(), cut(t.category)));
    let extra = overlay.triangles.iter().map(|&(p, c)| (p, c, false));
    for (p, base, is_cut) in scene_tris.chain(extra) {
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        if n.length_squared() < 1e-14 {
            continue;
        }
        let n = n.normalize();
        let height = (p[0].y + p[1].y + p[2].y) / 3.0 - b.min.y;
        let shade = (0.35 + 0.55 * n.dot(light).abs()) * (0.8 + 0.2 * (height / 1.2).min(1.0));
        let c = base.map(|v| ((v * shade).clamp(0.0, 1.0) * 255.0) as u8);
        let q = p.map(to_px);
        let q2 = q.map(|v| v.truncate());
        let lo_px = q2[0].min(q2[1]).min(q2[2]).floor().max(Vec2::ZERO);
        let hi_px = q2[0]
            .max(q2[1])
            .max(q2[2])
            .ceil()
            .min(Vec2::new(w as f32, h as f32));
        let area = (q2[1] - q2[0]).perp_dot(q2[2] - q2[0]);
        if area.abs() < 1e-9 {
            continue;
        }
        for y in lo_px.y as u32..hi_px.y as u32 {
            for x in lo_px.x as u32..hi_px.x as u32 {
                let s = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w0 = (q2[2] - q2[1]).perp_dot(s - q2[1]) / area;
                let w1 = (q2[0] - q2[2]).perp_dot(s - q2[2]) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                if is_cut && w0 * p[0].y + w1 * p[1].y + w2 * p[2].y > WALL_CUT_M {
                    continue;
                }
                let z = w0 * q[0].z + w1 * q[1].z + w2 * q[2].z;
                let i = (y * w + x) as usize;
                if z > depth[i] {
                    depth[i] = z;
                    colour[i] = c;
                }
            }
        }
    }
    let mut img = image::RgbImage::new(w, h);
    for (i, px) in img.pixels_mut().enumerate() {
        *px = image::Rgb(colour[i]);
    }
    let dot = |img: &mut image::RgbImage, p: Vec3, r: f32, rgb: [u8; 3]| {
        let c = to_px(p).truncate();
        let (x0, y0) = (
            (c.x - r).floor().max(0.0) as u32,
            (c.y - r).floor().max(0.0) as u32,
        );
        for y in y0..((c.y + r).ceil().max(0.0) as u32).min(h) {
            for x in x0..((c.x + r).ceil().max(0.0) as u32).min(w) {
                if Vec2::new(x as f32 + 0.5, y as f32 + 0.5).distance(c) <= r {
                    img.put_pixel(x, y, image::Rgb(rgb));
                }
            }
        }
    };
    let line = |img: &mut image::RgbImage, a: Vec3, b: Vec3, r: f32, rgb: [u8; 3]| {
        let (p, q) = (to_px(a).truncate(), to_px(b).truncate());
        let n = (p.distance(q) / (0.5 * r.max(0.5))).ceil().max(1.0) as usize;
        for k in 0..=n {
            let c = a.lerp(b, k as f32 / n as f32);
            dot(img, c, r, rgb);
        }
    };
    for poly in &overlay.polygons {
        let q: Vec<Vec2> = poly.iter().map(|&p| to_px(p).truncate()).collect();
        let lo_px = q
            .iter()
            .fold(Vec2::splat(f32::INFINITY), |a, &b| a.min(b))
            .floor()
            .max(Vec2::ZERO);
        let hi_px = q
            .iter()
            .fold(Vec2::splat(f32::NEG_INFINITY), |a, &b| a.max(b))
            .ceil()
            .min(Vec2::new(w as f32, h as f32));
        let n = q.len();
        for y in lo_px.y as u32..hi_px.y.max(0.0) as u32 {
            for x in lo_px.x as u32..hi_px.x.max(0.0) as u32 {
                let s = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let sides: Vec<f32> = (0..n)
                    .map(|k| (q[(k + 1) % n] - q[k]).perp_dot(s - q[k]))
                    .collect();
                if sides.iter().all(|&v| v >= 0.0) || sides.iter().all(|&v| v <= 0.0) {
                    let px = img.get_pixel_mut(x, y);
                    for (c, t) in px.0.iter_mut().zip([60u8, 200, 90]) {
                        *c = ((*c as f32) * 0.55 + t as f32 * 0.45) as u8;
                    }
                }
            }
        }
        for k in 0..n {
            line(&mut img, poly[k], poly[(k + 1) % n], 0.5, [30, 110, 50]);
        }
    }
    for path in &overlay.paths {
        let r = (0.03 * pixels_per_m).max(1.5);
        for wp in path.windows(2) {
            line(&mut img, wp[0], wp[1], r, [240, 120, 0]);
        }
        for &p in path {
            dot(&mut img, p, r * 1.8, [200, 60, 0]);
        }
    }
    let r = (0.05 * pixels_per_m).max(2.0);
    for o in scene.objects() {
        for a in o.world_anchors() {
            match a {
                Anchor::Sit { pelvis, facing } => {
                    for k in 0..8 {
                        dot(
                            &mut img,
                            pelvis + facing * (k as f32 * 0.04),
                            r * 0.45,
                            [20, 20, 20],
                        );
                    }
                    dot(&mut img, pelvis, r, [230, 30, 30]);
                }
                Anchor::Lie { pelvis, head } => {
                    for k in 0..=8 {
                        dot(
                            &mut img,
                            pelvis.lerp(head, k as f32 / 8.0),
                            r * 0.45,
                            [20, 20, 20],
                        );
                    }
                    dot(&mut img, pelvis, r, [230, 30, 30]);
                    dot(&mut img, head, r, [30, 30, 230]);
                }
                Anchor::Grab { center, size_m, .. } => dot(
                    &mut img,
                    center + Vec3::Y * (size_m.y * 0.5),
                    r,
                    [250, 200, 20],
                ),
            }
        }
    }
    let mut out = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)?;
    Ok(out)
}
