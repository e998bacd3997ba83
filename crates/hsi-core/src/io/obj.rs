//! Wavefront OBJ import (tobj): each object (`o`) or group (`g`) becomes a scene object.

use super::{
    ImportOptions, ImportedPart, add_imported, file_correction, read_nonempty, resolve_options,
};
use crate::error::{HsiError, Result};
use crate::mesh::TriMesh;
use crate::scene::{ObjectSource, Scene};
use glam::Vec3;
use std::path::Path;

pub(crate) fn load(path: &Path, options: &ImportOptions) -> Result<Scene> {
    let bytes = read_nonempty(path)?;
    let (unit_scale, z_up, sidecar) = resolve_options(path, options)?;
    let load_options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let err = |reason: String| HsiError::Obj {
        path: path.to_path_buf(),
        reason,
    };
    let mut reader = std::io::BufReader::new(&bytes[..]);
    // Materials are not needed for geometry; a missing .mtl is not an error.
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &load_options, |_| {
        Err(tobj::LoadError::OpenFileFailed)
    })
    .map_err(|e| err(e.to_string()))?;
    let correction = file_correction(unit_scale, z_up);
    let mut scene = Scene::new(
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    for (i, model) in models.iter().enumerate() {
        let m = &model.mesh;
        if m.indices.is_empty() {
            continue;
        }
        if !m.positions.len().is_multiple_of(3) || !m.indices.len().is_multiple_of(3) {
            return Err(err(format!("object {i} has malformed arrays")));
        }
        let positions: Vec<Vec3> = m
            .positions
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        let indices: Vec<[u32; 3]> = m
            .indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let mut mesh = TriMesh {
            normals: Vec::new(),
            positions,
            indices,
        };
        if m.normals.len() == m.positions.len() {
            mesh.normals = m
                .normals
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]).normalize_or(Vec3::Y))
                .collect();
        }
        let name = if model.name.is_empty() || model.name == "unnamed_object" {
            format!("object_{i}")
        } else {
            model.name.clone()
        };
        // Check before computing normals, so NaNs and bad indices are reported as such.
        let n = mesh.positions.len();
        if let Some((t, bad)) = mesh
            .indices
            .iter()
            .enumerate()
            .find_map(|(t, tri)| tri.iter().find(|&&v| v as usize >= n).map(|&v| (t, v)))
        {
            return Err(err(format!(
                "object `{name}`: face {t} uses vertex {bad}, but there are only {n} vertices"
            )));
        }
        if let Some(v) = mesh.positions.iter().position(|p| !p.is_finite()) {
            return Err(err(format!(
                "object `{name}`: vertex {v} has a non-finite coordinate"
            )));
        }
        if mesh.normals.is_empty() {
            mesh.recompute_normals();
        }
        let source = ObjectSource::MeshFile {
            path: path.to_string_lossy().into_owned(),
            node: Some(name.clone()),
            unit_scale,
            z_up,
        };
        add_imported(
            &mut scene,
            ImportedPart {
                name,
                mesh,
                world_from_mesh: correction,
                extras_category: None,
                extras_anchors: None,
            },
            sidecar.as_ref(),
            source,
        )
        .map_err(|e| err(e.to_string()))?;
    }
    if scene.is_empty() {
        return Err(err("contains no triangles".to_string()));
    }
    Ok(scene)
}
