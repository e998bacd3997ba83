//! Top-down plan pictures: an orthographic height-buffer render coloured by category and
//! shaded by surface normal, with anchors drawn on top. No GPU, no window.

use anyhow::{Result, bail};
use hsi_core::glam::{Vec2, Vec3};
use hsi_core::{Anchor, Scene};

/// Renders `scene` seen from above to PNG bytes.
pub fn draw_plan(scene: &Scene, pixels_per_m: f32) -> Result<Vec<u8>> {
    let b = scene.world_aabb();
    if b.is_empty() {
        bail!("scene `{}` is empty: nothing to draw", scene.name);
    }
    let margin = 0.2;
    let w = (((b.size().x + 2.0 * margin) * pixels_per_m).ceil() as u32).max(1);
    let h = (((b.size().z + 2.0 * margin) * pixels_per_m).ceil() as u32).max(1);
    if u64::from(w) * u64::from(h) > 64_000_000 {
        bail!("plan would be {w}x{h} pixels; lower --pixels-per-m");
    }
    let origin = Vec2::new(b.min.x - margin, b.min.z - margin);
    let to_px = |p: Vec3| (Vec2::new(p.x, p.z) - origin) * pixels_per_m;
    let mut depth = vec![f32::NEG_INFINITY; (w * h) as usize];
    let mut colour = vec![[245u8, 245, 245]; (w * h) as usize];
    let light = Vec3::new(-0.4, 1.0, -0.3).normalize();
    for tri in scene.world_triangles() {
        let p = tri.positions;
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        if n.length_squared() < 1e-14 {
            continue;
        }
        let n = n.normalize();
        // Lambert on the normal, brighter with height so stacked parts read apart.
        let height = (p[0].y + p[1].y + p[2].y) / 3.0 - b.min.y;
        let shade = (0.45 + 0.35 * n.dot(light).abs()) * (0.75 + 0.25 * (height / 1.2).min(1.0));
        let c = tri
            .category
            .colour()
            .map(|v| ((v * shade).clamp(0.0, 1.0) * 255.0) as u8);
        let q = p.map(to_px);
        let lo = q[0].min(q[1]).min(q[2]).floor().max(Vec2::ZERO);
        let hi = q[0]
            .max(q[1])
            .max(q[2])
            .ceil()
            .min(Vec2::new(w as f32, h as f32));
        let area = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        if area.abs() < 1e-9 {
            continue;
        }
        for y in lo.y as u32..hi.y as u32 {
            for x in lo.x as u32..hi.x as u32 {
                let s = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w0 = (q[2] - q[1]).perp_dot(s - q[1]) / area;
                let w1 = (q[0] - q[2]).perp_dot(s - q[2]) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let y_world = w0 * p[0].y + w1 * p[1].y + w2 * p[2].y;
                let i = (y * w + x) as usize;
                if y_world > depth[i] {
                    depth[i] = y_world;
                    colour[i] = c;
                }
            }
        }
    }
    let mut img = image::RgbImage::new(w, h);
    for (i, px) in img.pixels_mut().enumerate() {
        *px = image::Rgb(colour[i]);
    }
    let dot = |img: &mut image::RgbImage, c: Vec2, r: f32, rgb: [u8; 3]| {
        let (x0, y0) = (
            (c.x - r).floor().max(0.0) as u32,
            (c.y - r).floor().max(0.0) as u32,
        );
        for y in y0..((c.y + r).ceil() as u32).min(h) {
            for x in x0..((c.x + r).ceil() as u32).min(w) {
                if Vec2::new(x as f32 + 0.5, y as f32 + 0.5).distance(c) <= r {
                    img.put_pixel(x, y, image::Rgb(rgb));
                }
            }
        }
    };
    let r = (0.06 * pixels_per_m).max(2.0);
    for o in scene.objects() {
        for a in o.world_anchors() {
            match a {
                Anchor::Sit { pelvis, facing } => {
                    for k in 0..8 {
                        let t = k as f32 / 8.0 * 0.3;
                        dot(&mut img, to_px(pelvis + facing * t), r * 0.45, [20, 20, 20]);
                    }
                    dot(&mut img, to_px(pelvis), r, [230, 30, 30]);
                }
                Anchor::Lie { pelvis, head } => {
                    for k in 0..=8 {
                        let p = pelvis.lerp(head, k as f32 / 8.0);
                        dot(&mut img, to_px(p), r * 0.45, [20, 20, 20]);
                    }
                    dot(&mut img, to_px(pelvis), r, [230, 30, 30]);
                    dot(&mut img, to_px(head), r, [30, 30, 230]);
                }
                Anchor::Grab { center, .. } => dot(&mut img, to_px(center), r, [250, 200, 20]),
            }
        }
    }
    let mut out = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)?;
    Ok(out)
}
