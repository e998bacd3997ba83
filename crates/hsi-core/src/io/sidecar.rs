//! Sidecar JSON: per-file overrides for imported meshes, stored next to the mesh as
//! `<file stem>.hsi.json` (`couch.gltf` -> `couch.hsi.json`).
//!
//! ```json
//! {
//!   "unit_scale": 0.01,
//!   "z_up": false,
//!   "objects": {
//!     "couch": {
//!       "category": "sofa",
//!       "anchors": [{ "kind": "sit", "pelvis": [0.0, 0.45, -0.1], "facing": [0.0, 0.0, 1.0] }]
//!     }
//!   }
//! }
//! ```
//!
//! Object keys are node names (glTF) or object/group names (OBJ). Anchors are in that object's
//! own frame, in file units (the node's local frame before `unit_scale` and `z_up`).

use crate::anchor::Anchor;
use crate::category::Category;
use crate::error::{HsiError, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The contents of a sidecar file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unit_scale: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_up: Option<bool>,
    #[serde(default)]
    pub objects: BTreeMap<String, SidecarObject>,
}

/// Overrides for one object.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SidecarObject {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub category: Option<Category>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub anchors: Option<Vec<Anchor>>,
}

/// Where the sidecar of `mesh_path` lives.
pub fn sidecar_path(mesh_path: &Path) -> PathBuf {
    let stem = mesh_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    mesh_path.with_file_name(format!("{stem}.hsi.json"))
}

impl Sidecar {
    /// Loads the sidecar of `mesh_path` if there is one.
    pub fn load_for(mesh_path: &Path) -> Result<Option<Sidecar>> {
        let path = sidecar_path(mesh_path);
        if !path.exists() {
            return Ok(None);
        }
        Sidecar::load(&path).map(Some)
    }

    pub fn load(path: &Path) -> Result<Sidecar> {
        let bytes = super::read_nonempty(path)?;
        let sidecar: Sidecar = serde_json::from_slice(&bytes).map_err(|e| HsiError::Sidecar {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        for (name, o) in &sidecar.objects {
            if let Some(bad) = o.anchors.iter().flatten().position(|a| !a.is_valid()) {
                return Err(HsiError::Sidecar {
                    path: path.to_path_buf(),
                    reason: format!("object `{name}`: anchor {bad} has invalid numbers"),
                });
            }
        }
        Ok(sidecar)
    }
}
