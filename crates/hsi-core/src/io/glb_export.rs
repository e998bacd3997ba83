//! Binary glTF export of a scene: one node per object with its name, placement and a material
//! per category; `extras` carry `category`, `category_id`, `instance_id` and the object-frame
//! `anchors`, which Blender shows as custom properties and [`super::load_scene`] reads back.

use crate::error::Result;
use crate::scene::Scene;
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::path::Path;

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// Writes `scene` to `path` as `.glb` (atomically).
pub fn export_glb(scene: &Scene, path: &Path) -> Result<()> {
    super::write_atomic(path, &glb_bytes(scene))
}

/// The `.glb` bytes of `scene`.
pub fn glb_bytes(scene: &Scene) -> Vec<u8> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut materials = Vec::new();
    let mut material_of: BTreeMap<u8, usize> = BTreeMap::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: u32| -> usize {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let offset = bin.len();
        bin.extend_from_slice(bytes);
        views.push(
            json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target}),
        );
        views.len() - 1
    };
    for o in scene.objects() {
        let m = &o.mesh;
        let pos: Vec<u8> = m
            .positions
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let nrm: Vec<u8> = m
            .normals
            .iter()
            .flat_map(|p| p.to_array())
            .flat_map(f32::to_le_bytes)
            .collect();
        let idx: Vec<u8> = m
            .indices
            .iter()
            .flatten()
            .flat_map(|i| i.to_le_bytes())
            .collect();
        let b = m.aabb();
        let pv = push_view(&mut bin, &pos, ARRAY_BUFFER);
        accessors.push(
            json!({"bufferView": pv, "componentType": FLOAT, "count": m.positions.len(),
            "type": "VEC3", "min": b.min.to_array(), "max": b.max.to_array()}),
        );
        let pa = accessors.len() - 1;
        let nv = push_view(&mut bin, &nrm, ARRAY_BUFFER);
        accessors.push(json!({"bufferView": nv, "componentType": FLOAT, "count": m.normals.len(), "type": "VEC3"}));
        let na = accessors.len() - 1;
        let iv = push_view(&mut bin, &idx, ELEMENT_ARRAY_BUFFER);
        accessors.push(json!({"bufferView": iv, "componentType": UNSIGNED_INT, "count": m.indices.len() * 3, "type": "SCALAR"}));
        let ia = accessors.len() - 1;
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
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("hsi ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": scene.name, "nodes": (0..nodes.len()).collect::<Vec<_>>()}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    let mut json_bytes = doc.to_string().into_bytes();
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
}
