//! Binary glTF export of a scene: one node per object with its name, placement and a material
//! per category; `extras` carry `category`, `category_id`, `instance_id` and the object-frame
//! `anchors`, which Blender shows as custom properties and [`super::load_scene`] reads back.

use crate::error::Result;
use crate::scene::Scene;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::Path;

use super::glb_builder::{
    ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, FLOAT, GlbBuilder, UNSIGNED_INT, f32_bytes,
};

/// Writes `scene` to `path` as `.glb` (atomically).
pub fn export_glb(scene: &Scene, path: &Path) -> Result<()> {
    super::write_atomic(path, &glb_bytes(scene))
}

/// The `.glb` bytes of `scene`.
pub fn glb_bytes(scene: &Scene) -> Vec<u8> {
    let mut glb = GlbBuilder::default();
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut materials = Vec::new();
    let mut material_of: BTreeMap<u8, usize> = BTreeMap::new();
    for o in scene.objects() {
        let m = &o.mesh;
        let pos = f32_bytes(m.positions.iter().flat_map(|p| p.to_array()));
        let nrm = f32_bytes(m.normals.iter().flat_map(|p| p.to_array()));
        let idx: Vec<u8> = m
            .indices
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let b = m.aabb();
        let pa = glb.accessor(
            &pos,
            Some(ARRAY_BUFFER),
            FLOAT,
            m.positions.len(),
            "VEC3",
            json!({"min": b.min.to_array(), "max": b.max.to_array()}),
        );
        let na = glb.accessor(
            &nrm,
            Some(ARRAY_BUFFER),
            FLOAT,
            m.normals.len(),
            "VEC3",
            json!({}),
        );
        let ia = glb.accessor(
            &idx,
            Some(ELEMENT_ARRAY_BUFFER),
            UNSIGNED_INT,
            m.indices.len() * 3,
            "SCALAR",
            json!({}),
        );
        let material = *material_of.entry(o.category.id()).or_insert_with(|| {
            let [r, g, b] = o.category.colour();
            materials.push(json!({"name": o.category.name(), "pbrMetallicRoughness": {
                "baseColorFactor": [r, g, b, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.8}}));
            materials.len() - 1
        });
        meshes.push(
            json!({"name": o.name, "primitives": [{"attributes": {"POSITION": pa, "NORMAL": na},
            "indices": ia, "material": material}]}),
        );
        let t = &o.world_from_object;
        nodes.push(json!({
            "name": o.name,
            "mesh": meshes.len() - 1,
            "translation": t.translation.to_array(),
            "rotation": t.rotation.to_array(),
            "scale": t.scale.to_array(),
            "extras": {
                "category": o.category.name(),
                "category_id": o.category.id(),
                "instance_id": o.id.0,
                "anchors": serde_json::to_value(&o.anchors).unwrap_or(Value::Null),
            }
        }));
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("hsi ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": scene.name, "nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
    });
    glb.finish(doc)
}
