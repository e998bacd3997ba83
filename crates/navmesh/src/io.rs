//! Navmesh files (`.bin`, magic `HSINAV01`) and debug exports (OBJ, glTF binary).
//!
//! Layout: 8-byte magic, u32 header length, a JSON header (`version`, `config`, counts),
//! then little-endian arrays: vertices (f32 x 3), polygon starts (u32, polys + 1), vertex
//! indices (u32), neighbours (u32, `u32::MAX` for walls). Derived data (islands, bucket grid)
//! is rebuilt on load, so files stay small and cannot disagree with themselves.

use crate::config::NavConfig;
use crate::error::NavError;
use crate::navmesh::{NO_POLY, NavMesh};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::Path;

const MAGIC: &[u8; 8] = b"HSINAV01";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
struct Header {
    version: u32,
    config: NavConfig,
    vertices: usize,
    polygons: usize,
    indices: usize,
}

fn bad(path: &Path, reason: impl Into<String>) -> NavError {
    NavError::File {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

impl NavMesh {
    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let header = Header {
            version: VERSION,
            config: self.config,
            vertices: self.verts.len(),
            polygons: self.poly_count(),
            indices: self.indices.len(),
        };
        let json = serde_json::to_vec(&header).unwrap_or_default();
        let mut out =
            Vec::with_capacity(16 + json.len() + self.verts.len() * 12 + self.indices.len() * 8);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(&json);
        for v in &self.verts {
            for c in v.to_array() {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
        for arr in [&self.poly_start, &self.indices, &self.neighbours] {
            for x in arr.iter() {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out
    }

    /// Writes the file atomically (a crash leaves the old file or none, never half of one).
    pub fn save(&self, path: &Path) -> Result<(), NavError> {
        hsi_core::io::write_atomic(path, &self.to_bytes()).map_err(|e| bad(path, e.to_string()))
    }

    pub fn load(path: &Path) -> Result<NavMesh, NavError> {
        let bytes = std::fs::read(path).map_err(|source| NavError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        NavMesh::from_bytes(&bytes).map_err(|reason| bad(path, reason))
    }

    /// Parses and validates a file's bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<NavMesh, String> {
        if bytes.len() < 12 || &bytes[..8] != MAGIC {
            return Err("not an hsi navmesh (missing HSINAV01 magic)".into());
        }
        let hlen = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
        let body = bytes.get(12..).ok_or("truncated")?;
        let hjson = body.get(..hlen).ok_or("truncated header")?;
        let h: Header = serde_json::from_slice(hjson).map_err(|e| format!("bad header: {e}"))?;
        if h.version != VERSION {
            return Err(format!(
                "unsupported version {} (this build reads {VERSION})",
                h.version
            ));
        }
        h.config
            .voxelize()
            .map_err(|e| format!("bad config: {e}"))?;
        let data = &body[hlen..];
        let want = h
            .vertices
            .checked_mul(12)
            .and_then(|v| v.checked_add(h.polygons.checked_add(1)?.checked_mul(4)?))
            .and_then(|v| v.checked_add(h.indices.checked_mul(8)?))
            .ok_or("sizes overflow")?;
        if data.len() != want {
            return Err(format!("body is {} bytes, header says {want}", data.len()));
        }
        let mut words = data.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]);
        let mut verts = Vec::with_capacity(h.vertices);
        for i in 0..h.vertices {
            let mut v = [0f32; 3];
            for c in &mut v {
                *c = f32::from_le_bytes(words.next().ok_or("truncated")?);
            }
            let v = Vec3::from_array(v);
            if !v.is_finite() {
                return Err(format!("vertex {i} is not finite"));
            }
            verts.push(v);
        }
        let mut read_u32 = |n: usize| -> Result<Vec<u32>, String> {
            (0..n)
                .map(|_| {
                    words
                        .next()
                        .map(u32::from_le_bytes)
                        .ok_or_else(|| "truncated".to_string())
                })
                .collect()
        };
        let poly_start = read_u32(h.polygons + 1)?;
        let indices = read_u32(h.indices)?;
        let neighbours = read_u32(h.indices)?;
        if poly_start.first() != Some(&0) || poly_start.last().copied() != Some(h.indices as u32) {
            return Err("polygon ranges do not cover the index array".into());
        }
        for (p, w) in poly_start.windows(2).enumerate() {
            if w[1] < w[0] + 3 || w[1] - w[0] > 6 {
                return Err(format!(
                    "polygon {p} has {} vertices (need 3..=6)",
                    w[1].wrapping_sub(w[0])
                ));
            }
        }
        if let Some(i) = indices.iter().position(|&i| i as usize >= h.vertices) {
            return Err(format!("index {i} points past the {} vertices", h.vertices));
        }
        if let Some(i) = neighbours
            .iter()
            .position(|&n| n != NO_POLY && n as usize >= h.polygons)
        {
            return Err(format!(
                "neighbour {i} points past the {} polygons",
                h.polygons
            ));
        }
        let mut mesh = NavMesh::from_parts(h.config, verts, poly_start, indices, neighbours);
        mesh.derive();
        Ok(mesh)
    }

    /// Wavefront OBJ text: one face per polygon.
    pub fn to_obj(&self) -> String {
        use std::fmt::Write as _;
        let mut s = String::from("# hsi navmesh\n");
        for v in &self.verts {
            let _ = writeln!(s, "v {} {} {}", v.x, v.y, v.z);
        }
        for p in 0..self.poly_count() {
            s.push('f');
            for &i in &self.indices[self.range(p)] {
                let _ = write!(s, " {}", i + 1);
            }
            s.push('\n');
        }
        s
    }

    /// Writes OBJ, or glTF binary when the path ends in `.glb`.
    pub fn export(&self, path: &Path) -> Result<(), NavError> {
        let is_glb = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
        let bytes = if is_glb {
            hsi_core::io::glb_bytes(&self.as_scene())
        } else {
            self.to_obj().into_bytes()
        };
        hsi_core::io::write_atomic(path, &bytes).map_err(|e| bad(path, e.to_string()))
    }

    /// The mesh as a one-object scene (category floor), lifted 2 cm so it draws over the floor.
    pub fn as_scene(&self) -> hsi_core::Scene {
        let mut mesh = hsi_core::TriMesh {
            positions: self.verts.iter().map(|v| *v + Vec3::Y * 0.02).collect(),
            normals: Vec::new(),
            // Counter-clockwise in x-z is clockwise seen from +Y; flip for outward normals.
            indices: self.triangles().map(|t| [t[0], t[2], t[1]]).collect(),
        };
        mesh.recompute_normals();
        let mut scene = hsi_core::Scene::new("navmesh");
        scene.add(
            "navmesh",
            hsi_core::Category::Floor,
            hsi_core::Transform::IDENTITY,
            std::sync::Arc::new(mesh),
            Vec::new(),
            hsi_core::ObjectSource::MeshFile {
                path: "navmesh".into(),
                node: None,
                unit_scale: 1.0,
                z_up: false,
            },
        );
        scene
    }
}
