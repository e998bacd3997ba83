//! The scene description file: JSON listing objects with their source (a procedural spec or
//! a mesh file), placement, category and anchors. Writing and reading it round-trips exactly.
//!
//! ```json
//! { "format": "hsi-scene", "version": 1, "name": "living_7",
//!   "objects": [ { "name": "sofa_0", "category": "sofa",
//!                  "world_from_object": { "translation": [0,0,0], "rotation": [0,0,0,1], "scale": [1,1,1] },
//!                  "source": { "procedural": { "kind": "sofa", "seats": 3, ... } },
//!                  "anchors": [ { "kind": "sit", "pelvis": [..], "facing": [..] } ] } ] }
//! ```
//! Anchors are in the object frame. Mesh paths are relative to the scene file's folder.

use crate::anchor::Anchor;
use crate::category::Category;
use crate::error::{HsiError, Result};
use crate::geometry::Transform;
use crate::mesh::TriMesh;
use crate::scene::{ObjectSource, Scene};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub const SCENE_FORMAT: &str = "hsi-scene";
pub const SCENE_VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    format: String,
    version: u32,
    name: String,
    objects: Vec<ObjectEntry>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectEntry {
    name: String,
    category: Category,
    world_from_object: Transform,
    source: ObjectSource,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    anchors: Option<Vec<Anchor>>,
}

/// The JSON text of `scene` (pretty-printed, stable field order).
pub fn scene_to_json(scene: &Scene) -> String {
    let file = SceneFile {
        format: SCENE_FORMAT.to_string(),
        version: SCENE_VERSION,
        name: scene.name.clone(),
        objects: scene
            .objects()
            .iter()
            .map(|o| ObjectEntry {
                name: o.name.clone(),
                category: o.category,
                world_from_object: o.world_from_object,
                source: o.source.clone(),
                anchors: Some(o.anchors.clone()),
            })
            .collect(),
    };
    let mut s = serde_json::to_string_pretty(&file).unwrap_or_default();
    s.push('\n');
    s
}

/// Writes `scene` as JSON to `path` (atomically).
pub fn save_scene_json(scene: &Scene, path: &Path) -> Result<()> {
    super::write_atomic(path, scene_to_json(scene).as_bytes())
}

/// Loads a scene description file.
pub fn load_scene_json(path: &Path) -> Result<Scene> {
    let bytes = super::read_nonempty(path)?;
    let text = std::str::from_utf8(&bytes).map_err(|_| HsiError::SceneFile {
        path: path.to_path_buf(),
        reason: "not UTF-8 text".to_string(),
    })?;
    scene_from_json(text, path)
}

/// Parses scene JSON; `path` names the file in errors and anchors relative mesh paths.
pub fn scene_from_json(text: &str, path: &Path) -> Result<Scene> {
    let bad = |reason: String| HsiError::SceneFile {
        path: path.to_path_buf(),
        reason,
    };
    let file: SceneFile = serde_json::from_str(text).map_err(|e| bad(e.to_string()))?;
    if file.format != SCENE_FORMAT {
        return Err(bad(format!(
            "format is `{}`, expected `{SCENE_FORMAT}`",
            file.format
        )));
    }
    if file.version != SCENE_VERSION {
        return Err(bad(format!(
            "version {} is not supported (this build reads version {SCENE_VERSION})",
            file.version
        )));
    }
    let base = path.parent().unwrap_or(Path::new("."));
    let mut cache: HashMap<(PathBuf, u32, bool), Scene> = HashMap::new();
    let mut scene = Scene::new(file.name);
    for (i, entry) in file.objects.into_iter().enumerate() {
        let ctx = |e: HsiError| bad(format!("object {i} (`{}`): {e}", entry.name));
        if !entry.world_from_object.is_valid() {
            return Err(ctx(HsiError::invalid_param(
                "world_from_object",
                format!("{:?}", entry.world_from_object),
                "needs finite values, a unit rotation and positive scale",
            )));
        }
        let (mesh, built_anchors) = match &entry.source {
            ObjectSource::Procedural(spec) => {
                let built = spec.build().map_err(ctx)?;
                (Arc::new(built.mesh), built.anchors)
            }
            ObjectSource::MeshFile {
                path: mesh_path,
                node,
                unit_scale,
                z_up,
            } => {
                let full = base.join(mesh_path);
                let key = (full.clone(), unit_scale.to_bits(), *z_up);
                let source_scene = match cache.entry(key) {
                    Entry::Occupied(e) => e.into_mut(),
                    Entry::Vacant(e) => {
                        let options = super::ImportOptions {
                            unit_scale: Some(*unit_scale),
                            z_up: Some(*z_up),
                            ignore_sidecar: false,
                        };
                        e.insert(super::load_scene(&full, &options).map_err(ctx)?)
                    }
                };
                pick_mesh(source_scene, node.as_deref()).map_err(ctx)?
            }
        };
        let anchors = entry.anchors.unwrap_or(built_anchors);
        if let Some(k) = anchors.iter().position(|a| !a.is_valid()) {
            return Err(bad(format!(
                "object {i} (`{}`): anchor {k} has invalid numbers",
                entry.name
            )));
        }
        scene.add(
            entry.name,
            entry.category,
            entry.world_from_object,
            mesh,
            anchors,
            entry.source,
        );
    }
    Ok(scene)
}

/// The mesh (and anchors) of one node of an imported file, or all of it merged.
fn pick_mesh(source: &Scene, node: Option<&str>) -> Result<(Arc<TriMesh>, Vec<Anchor>)> {
    match node {
        Some(name) => source
            .objects()
            .iter()
            .find(|o| o.name == name)
            .map(|o| (o.mesh.clone(), o.anchors.clone()))
            .ok_or_else(|| HsiError::Unknown {
                what: "node",
                value: name.to_string(),
                expected: source
                    .objects()
                    .iter()
                    .map(|o| o.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        None => {
            let mut merged = TriMesh::default();
            for o in source.objects() {
                merged.append_transformed(&o.mesh, &o.world_from_object);
            }
            Ok((Arc::new(merged), Vec::new()))
        }
    }
}
