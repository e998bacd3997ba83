//! The pinhole camera of PROX (`PerspectiveCamera`, fixed, no distortion) with OpenCV axes
//! (x right, y down, z forward), placed in the scene by `world_from_camera`.

use crate::error::{FitError, Result};
use glam::{DMat3, DVec2, DVec3, Mat4};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Intrinsics in pixels and the camera's pose in the scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
    /// Column-major 4x4 rigid transform, OpenCV camera axes to scene axes.
    pub world_from_camera: [[f64; 4]; 4],
}

impl Camera {
    /// PROX's Kinect v2 colour intrinsics (1920x1080).
    pub fn kinect_v2(world_from_camera: Mat4) -> Camera {
        Camera {
            fx: 1060.53,
            fy: 1060.38,
            cx: 951.30,
            cy: 536.77,
            width: 1920,
            height: 1080,
            world_from_camera: world_from_camera.as_dmat4().to_cols_array_2d(),
        }
    }

    /// A camera at `eye` looking at `target` (scene Y up).
    pub fn looking_at(eye: glam::Vec3, target: glam::Vec3) -> Mat4 {
        let f = (target - eye).normalize();
        let right = f.cross(glam::Vec3::Y).normalize();
        let down = f.cross(right);
        Mat4::from_cols(
            right.extend(0.0),
            down.extend(0.0),
            f.extend(0.0),
            eye.extend(1.0),
        )
    }

    fn world_from_camera(&self) -> glam::DMat4 {
        glam::DMat4::from_cols_array_2d(&self.world_from_camera)
    }

    /// Rotation and translation of `camera_from_world`.
    pub fn camera_from_world(&self) -> (DMat3, DVec3) {
        let w = self.world_from_camera();
        let r = DMat3::from_mat4(w).transpose();
        let t = -(r * w.w_axis.truncate());
        (r, t)
    }

    pub fn position(&self) -> DVec3 {
        self.world_from_camera().w_axis.truncate()
    }

    /// Pixel of a camera-frame point, `None` behind the camera.
    pub fn project_camera(&self, p: DVec3) -> Option<DVec2> {
        (p.z > 1e-6)
            .then(|| DVec2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// Pixel of a scene point.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        let (r, t) = self.camera_from_world();
        self.project_camera(r * p + t)
    }

    /// Scene-frame ray direction through pixel `(u, v)` (unit length).
    pub fn ray(&self, u: f64, v: f64) -> DVec3 {
        let d = DVec3::new((u - self.cx) / self.fx, (v - self.cy) / self.fy, 1.0);
        (DMat3::from_mat4(self.world_from_camera()) * d).normalize()
    }

    /// Checks intrinsics and the pose.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |reason: &str| FitError::Input {
            path: path.to_path_buf(),
            reason: reason.into(),
        };
        let vals = [self.fx, self.fy, self.cx, self.cy];
        if vals.iter().any(|v| !v.is_finite())
            || self
                .world_from_camera
                .iter()
                .flatten()
                .any(|v| !v.is_finite())
        {
            return Err(bad("a camera value is not finite"));
        }
        if self.fx <= 0.0 || self.fy <= 0.0 || self.width == 0 || self.height == 0 {
            return Err(bad("focal lengths and image size must be positive"));
        }
        let r = DMat3::from_mat4(self.world_from_camera());
        if (r.transpose() * r - DMat3::IDENTITY)
            .to_cols_array()
            .iter()
            .any(|v| v.abs() > 1e-3)
        {
            return Err(bad("world_from_camera is not a rigid transform"));
        }
        Ok(())
    }

    pub fn load(path: &Path) -> Result<Camera> {
        let text = std::fs::read_to_string(path).map_err(|e| FitError::io(path, e))?;
        let cam: Camera = serde_json::from_str(&text).map_err(|e| FitError::Input {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        cam.validate(path)?;
        Ok(cam)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn projects_and_unprojects_consistently() {
        let w = Camera::looking_at(
            glam::Vec3::new(1.0, 1.5, -3.0),
            glam::Vec3::new(0.0, 0.8, 0.5),
        );
        let cam = Camera::kinect_v2(w);
        let target = DVec3::new(0.0, 0.8, 0.5);
        let px = cam.project(target).unwrap();
        assert!((px - DVec2::new(cam.cx, cam.cy)).length() < 1e-3, "{px}");
        let p = DVec3::new(0.4, 1.2, 0.9);
        let px = cam.project(p).unwrap();
        let ray = cam.ray(px.x, px.y);
        let to = (p - cam.position()).normalize();
        assert!((ray - to).length() < 1e-6);
        // Scene up is image up (smaller v).
        let up = cam.project(target + DVec3::Y * 0.1).unwrap();
        assert!(up.y < cam.cy);
        assert!(
            cam.project(cam.position() - w.z_axis.truncate().as_dvec3())
                .is_none()
        );
    }
}
