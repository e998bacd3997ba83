//! The orbit camera: yaw and pitch about a target, a distance, and the projection. Y up, +Z
//! forward, metres, as everywhere in hsi.

use glam::{Mat4, Vec3};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrbitCamera {
    pub target: Vec3,
    /// Rotation about +Y, radians; 0 looks along -Z from the +Z side.
    pub yaw_rad: f32,
    /// Elevation above the horizontal, radians.
    pub pitch_rad: f32,
    pub distance_m: f32,
    pub fov_y_rad: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        OrbitCamera {
            target: Vec3::new(0.0, 0.8, 0.0),
            yaw_rad: 35f32.to_radians(),
            pitch_rad: 35f32.to_radians(),
            distance_m: 9.0,
            fov_y_rad: 45f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    /// Parses `orbit:YAW,PITCH,DIST` (degrees, degrees, metres).
    pub fn parse(text: &str) -> Result<OrbitCamera, String> {
        let rest = text
            .strip_prefix("orbit:")
            .ok_or_else(|| format!("camera `{text}`: expected orbit:YAW,PITCH,DIST"))?;
        let v: Vec<f32> = rest
            .split(',')
            .map(|s| s.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("camera `{text}`: YAW, PITCH and DIST must be numbers"))?;
        match v.as_slice() {
            [yaw, pitch, dist] if v.iter().all(|x| x.is_finite()) && *dist > 0.0 => {
                Ok(OrbitCamera {
                    yaw_rad: yaw.to_radians(),
                    pitch_rad: pitch.clamp(-89.0, 89.0).to_radians(),
                    distance_m: *dist,
                    ..OrbitCamera::default()
                })
            }
            _ => Err(format!(
                "camera `{text}`: expected three finite numbers, DIST > 0"
            )),
        }
    }

    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        self.target + Vec3::new(sy * cp, sp, cy * cp) * self.distance_m
    }

    /// Clip from world, for a viewport of `aspect` = width / height (wgpu depth 0..1).
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let view = glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y);
        let proj = glam::camera::rh::proj::directx::perspective(
            self.fov_y_rad,
            aspect.max(1e-3),
            0.05,
            200.0,
        );
        proj * view
    }

    /// Pixel position of a world point in a `width` x `height` image (origin top left), or
    /// `None` behind the camera.
    pub fn project(&self, p: Vec3, width: u32, height: u32) -> Option<(f32, f32)> {
        let c = self.clip_from_world(width as f32 / height as f32) * p.extend(1.0);
        if c.w <= 0.0 {
            return None;
        }
        let ndc = c.truncate() / c.w;
        Some((
            (ndc.x * 0.5 + 0.5) * width as f32,
            (0.5 - ndc.y * 0.5) * height as f32,
        ))
    }

    /// The world ray through pixel `(x, y)`: origin and unit direction.
    pub fn ray(&self, x: f32, y: f32, width: u32, height: u32) -> (Vec3, Vec3) {
        let inv = self.clip_from_world(width as f32 / height as f32).inverse();
        let ndc_x = x / width as f32 * 2.0 - 1.0;
        let ndc_y = 1.0 - y / height as f32 * 2.0;
        let near = inv.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
        let far = inv.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
        (near, (far - near).normalize_or_zero())
    }

    /// Orbit by a mouse drag of `(dx, dy)` pixels.
    pub fn drag(&mut self, dx: f32, dy: f32) {
        self.yaw_rad -= dx * 0.008;
        self.pitch_rad = (self.pitch_rad + dy * 0.008).clamp(-0.05, 1.5);
    }

    /// Zoom by wheel `steps` (positive zooms in).
    pub fn zoom(&mut self, steps: f32) {
        self.distance_m = (self.distance_m * (-steps * 0.1).exp()).clamp(0.5, 80.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_projects_to_the_centre_and_rays_go_back_through_it() {
        let c = OrbitCamera::default();
        let (x, y) = c.project(c.target, 640, 480).unwrap();
        assert!((x - 320.0).abs() < 1e-3 && (y - 240.0).abs() < 1e-3);
        let (o, d) = c.ray(320.0, 240.0, 640, 480);
        let to_target = (c.target - o).normalize();
        assert!(d.dot(to_target) > 0.99999);
        // A point above the target is above the centre in the image.
        let (_, y_up) = c.project(c.target + Vec3::Y, 640, 480).unwrap();
        assert!(y_up < 240.0);
    }

    #[test]
    fn parse_reads_degrees_and_rejects_junk() {
        let c = OrbitCamera::parse("orbit:90,30,5").unwrap();
        assert!((c.yaw_rad - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert_eq!(c.distance_m, 5.0);
        for bad in ["orbit:1,2", "orbit:a,b,c", "fly:1,2,3", "orbit:1,2,-3"] {
            assert!(OrbitCamera::parse(bad).is_err(), "{bad}");
        }
    }
}
