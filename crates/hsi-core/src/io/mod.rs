//! Asset IO: OBJ and glTF import, the scene description file, `.glb` export, and sidecar
//! JSON files that override categories and anchors of imported objects. Every writer goes
//! through [`write_atomic`], so a failure never leaves a half-written file.

mod glb_builder;
mod glb_export;
mod gltf_import;
mod motion_glb;
pub mod npy;
mod obj;
mod scene_file;
mod sidecar;

pub use glb_export::{export_glb, glb_bytes};
pub(crate) use gltf_import::load_buffers;
pub use motion_glb::{GLB_INFLUENCES, export_motion_glb, motion_glb_bytes};
pub use scene_file::{
    SCENE_FORMAT, SCENE_VERSION, load_scene_json, save_scene_json, scene_from_json, scene_to_json,
};
pub use sidecar::{Sidecar, SidecarObject, sidecar_path};

use crate::error::{HsiError, Result};
use crate::scene::Scene;
use std::path::Path;

/// How to interpret an imported mesh file. `None` fields fall back to the sidecar, then to
/// the defaults (metres, Y up).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ImportOptions {
    /// Multiply file units by this to get metres (Sweet Home 3D OBJs are centimetres: 0.01).
    pub unit_scale: Option<f32>,
    /// The file is Z up (Blender exports without conversion, Mesh2Motion, PROX).
    pub z_up: Option<bool>,
    /// Skip the sidecar JSON even when one exists.
    pub ignore_sidecar: bool,
}

/// Loads a scene from a scene description (`.json`), a glTF (`.gltf`, `.glb`) or an OBJ.
pub fn load_scene(path: &Path, options: &ImportOptions) -> Result<Scene> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("json") => load_scene_json(path),
        Some("gltf") | Some("glb") => gltf_import::load(path, options),
        Some("obj") => obj::load(path, options),
        _ => Err(HsiError::UnsupportedFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Reads a whole file, rejecting empty files with a clear message.
pub(crate) fn read_nonempty(path: &Path) -> Result<Vec<u8>> {
    let bytes = std::fs::read(path).map_err(|e| HsiError::io(path, e))?;
    if bytes.is_empty() {
        return Err(HsiError::EmptyFile {
            path: path.to_path_buf(),
        });
    }
    Ok(bytes)
}

/// Writes `bytes` to a temporary file beside `path`, syncs it and renames it over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::io::Write as _;
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _removed = std::fs::remove_file(&tmp);
        return Err(HsiError::io(path, e));
    }
    Ok(())
}

/// Builds the world-from-file correction for unit scale and Z-up sources.
pub(crate) fn file_correction(unit_scale: f32, z_up: bool) -> glam::Mat4 {
    let rot = if z_up {
        glam::Mat4::from_rotation_x(-std::f32::consts::FRAC_PI_2)
    } else {
        glam::Mat4::IDENTITY
    };
    rot * glam::Mat4::from_scale(glam::Vec3::splat(unit_scale))
}

/// Resolves the options of an import against its sidecar.
pub(crate) fn resolve_options(
    path: &Path,
    options: &ImportOptions,
) -> Result<(f32, bool, Option<Sidecar>)> {
    let sidecar = if options.ignore_sidecar {
        None
    } else {
        Sidecar::load_for(path)?
    };
    let unit_scale = options
        .unit_scale
        .or(sidecar.as_ref().and_then(|s| s.unit_scale))
        .unwrap_or(1.0);
    let z_up = options
        .z_up
        .or(sidecar.as_ref().and_then(|s| s.z_up))
        .unwrap_or(false);
    if !(unit_scale.is_finite() && unit_scale > 0.0) {
        return Err(HsiError::invalid_param(
            "unit_scale",
            unit_scale,
            "must be a positive number",
        ));
    }
    Ok((unit_scale, z_up, sidecar))
}

/// Turns a mesh with a file-to-world matrix into a scene object: decides category and anchors
/// (sidecar > glTF extras > keyword table / estimate) and the object transform.
pub(crate) struct ImportedPart {
    pub name: String,
    pub mesh: crate::mesh::TriMesh,
    /// World from the mesh's own frame (node transform and file correction).
    pub world_from_mesh: glam::Mat4,
    pub extras_category: Option<crate::category::Category>,
    pub extras_anchors: Option<Vec<crate::anchor::Anchor>>,
}

pub(crate) fn add_imported(
    scene: &mut Scene,
    part: ImportedPart,
    sidecar: Option<&Sidecar>,
    source: crate::scene::ObjectSource,
) -> Result<()> {
    use crate::geometry::Transform;
    part.mesh.validate(&part.name)?;
    let over = sidecar.and_then(|s| s.objects.get(&part.name));
    let category = over
        .and_then(|o| o.category)
        .or(part.extras_category)
        .unwrap_or_else(|| crate::category::Category::from_object_name(&part.name));
    // A transform without shear is kept as the object's placement; otherwise it is baked in.
    let given = over.and_then(|o| o.anchors.clone()).or(part.extras_anchors);
    let (scale, rotation, translation) = part.world_from_mesh.to_scale_rotation_translation();
    let trs = Transform {
        translation,
        rotation,
        scale,
    };
    let keeps_frame = trs.is_valid() && trs.to_mat4().abs_diff_eq(part.world_from_mesh, 1e-4);
    let (mesh, world_from_object) = if keeps_frame {
        (part.mesh, trs)
    } else {
        let m = part.world_from_mesh;
        let mut baked = crate::mesh::TriMesh {
            positions: part
                .mesh
                .positions
                .iter()
                .map(|&p| m.transform_point3(p))
                .collect(),
            normals: Vec::new(),
            indices: part.mesh.indices.clone(),
        };
        baked.recompute_normals();
        (baked, Transform::IDENTITY)
    };
    let anchors = match given {
        Some(a) if keeps_frame => a,
        Some(a) => a
            .iter()
            .map(|x| x.transformed(&part.world_from_mesh))
            .collect(),
        None => {
            // Estimate in the upright world frame, then store in the object frame.
            let world = world_from_object.to_mat4();
            let upright = crate::mesh::TriMesh {
                positions: mesh
                    .positions
                    .iter()
                    .map(|&p| world.transform_point3(p))
                    .collect(),
                normals: Vec::new(),
                indices: mesh.indices.clone(),
            };
            let inv = world.inverse();
            crate::anchor::estimate_anchors(&upright, category)
                .iter()
                .map(|a| a.transformed(&inv))
                .collect()
        }
    };
    scene.add(
        part.name,
        category,
        world_from_object,
        std::sync::Arc::new(mesh),
        anchors,
        source,
    );
    Ok(())
}
