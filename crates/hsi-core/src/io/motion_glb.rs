//! A motion clip on the skinned Anny body as a `.glb` that Blender (and any glTF viewer)
//! plays: the 22 canonical joints as a node hierarchy with the rest offsets as translations,
//! the body mesh skinned to them, and one animation (every joint's rotation, the pelvis
//! translation) at the clip's frame rate.
//!
//! glTF allows four influences per vertex in a portable file; Anny's skin has up to seven on
//! the canonical joints, so each vertex keeps its four largest weights, renormalised (at most
//! 0.1 of a vertex's weight moves; the round-trip test measures the effect on positions).

use super::glb_builder::{
    ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, FLOAT, GlbBuilder, UNSIGNED_INT, UNSIGNED_SHORT, f32_bytes,
};
use crate::body::{BodyModel, BodyShape};
use crate::error::{HsiError, Result};
use crate::motion::MotionClip;
use crate::skeleton::{JOINT_COUNT, JOINT_NAMES, PARENTS};
use glam::Vec3;
use serde_json::json;
use std::path::Path;

/// Influences per vertex in the exported skin.
pub const GLB_INFLUENCES: usize = 4;

/// Writes `clip` on `shape` to `path` as `.glb` (atomically).
pub fn export_motion_glb(
    model: &BodyModel,
    shape: &BodyShape,
    clip: &MotionClip,
    path: &Path,
) -> Result<()> {
    super::write_atomic(path, &motion_glb_bytes(model, shape, clip)?)
}

/// Area-weighted vertex normals.
fn vertex_normals(vertices: &[Vec3], faces: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; vertices.len()];
    for f in faces {
        let [a, b, c] = f.map(|i| i as usize);
        let fnrm = (vertices[b] - vertices[a]).cross(vertices[c] - vertices[a]);
        for i in [a, b, c] {
            n[i] += fnrm;
        }
    }
    n.into_iter()
        .map(|v| v.try_normalize().unwrap_or(Vec3::Y))
        .collect()
}

/// The `.glb` bytes of `clip` on `shape`.
pub fn motion_glb_bytes(
    model: &BodyModel,
    shape: &BodyShape,
    clip: &MotionClip,
) -> Result<Vec<u8>> {
    let bad = |reason: &str| HsiError::BodyParams(format!("clip `{}`: {reason}", clip.name));
    if clip.poses.is_empty() {
        return Err(bad("has no frames"));
    }
    if !(clip.fps.is_finite() && clip.fps > 0.0) {
        return Err(bad("frame rate is not positive"));
    }
    if shape.rest_vertices.len() != model.vertex_count() {
        return Err(bad("the shape was not made by this body model"));
    }
    let rest = &shape.rest_joints;
    let mut glb = GlbBuilder::default();

    // Mesh: rest vertices, normals, faces, four influences per vertex.
    let verts = &shape.rest_vertices;
    let (lo, hi) = verts.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), v| (lo.min(*v), hi.max(*v)),
    );
    let pos = glb.accessor(
        &f32_bytes(verts.iter().flat_map(|v| v.to_array())),
        Some(ARRAY_BUFFER),
        FLOAT,
        verts.len(),
        "VEC3",
        json!({"min": lo.to_array(), "max": hi.to_array()}),
    );
    let normals = vertex_normals(verts, &model.faces);
    let nrm = glb.accessor(
        &f32_bytes(normals.iter().flat_map(|v| v.to_array())),
        Some(ARRAY_BUFFER),
        FLOAT,
        verts.len(),
        "VEC3",
        json!({}),
    );
    let mut joints_bytes = Vec::with_capacity(verts.len() * GLB_INFLUENCES * 2);
    let mut weights = Vec::with_capacity(verts.len() * GLB_INFLUENCES);
    for v in 0..verts.len() {
        let mut inf: Vec<(usize, f32)> = model.skin_influences(v).collect();
        inf.sort_by(|a, b| b.1.total_cmp(&a.1));
        inf.truncate(GLB_INFLUENCES);
        let sum: f32 = inf.iter().map(|x| x.1).sum();
        for k in 0..GLB_INFLUENCES {
            let (j, w) = inf.get(k).copied().unwrap_or((0, 0.0));
            joints_bytes.extend_from_slice(&(j as u16).to_le_bytes());
            weights.push(if sum > 0.0 { w / sum } else { 0.0 });
        }
    }
    let jnt = glb.accessor(
        &joints_bytes,
        Some(ARRAY_BUFFER),
        UNSIGNED_SHORT,
        verts.len(),
        "VEC4",
        json!({}),
    );
    let wgt = glb.accessor(
        &f32_bytes(weights),
        Some(ARRAY_BUFFER),
        FLOAT,
        verts.len(),
        "VEC4",
        json!({}),
    );
    let idx: Vec<u8> = model
        .faces
        .iter()
        .flatten()
        .flat_map(|i| i.to_le_bytes())
        .collect();
    let ind = glb.accessor(
        &idx,
        Some(ELEMENT_ARRAY_BUFFER),
        UNSIGNED_INT,
        model.faces.len() * 3,
        "SCALAR",
        json!({}),
    );

    // Skin: joints world-aligned at rest, so each inverse bind matrix is a translation.
    let ibm = f32_bytes(
        (0..JOINT_COUNT).flat_map(|j| glam::Mat4::from_translation(-rest[j]).to_cols_array()),
    );
    let ibm = glb.accessor(&ibm, None, FLOAT, JOINT_COUNT, "MAT4", json!({}));

    // Joint nodes 0..22 (indices equal canonical joint indices), then the mesh node.
    let mut nodes: Vec<serde_json::Value> = (0..JOINT_COUNT)
        .map(|j| {
            let t = match PARENTS[j] {
                p if p < 0 => rest[j] + clip.poses[0].root_translation,
                p => rest[j] - rest[p as usize],
            };
            json!({"name": JOINT_NAMES[j], "translation": t.to_array(),
                "rotation": clip.poses[0].rotations[j].normalize().to_array()})
        })
        .collect();
    for (j, node) in nodes.iter_mut().enumerate() {
        let children: Vec<usize> = (0..JOINT_COUNT)
            .filter(|&c| PARENTS[c] == j as i8)
            .collect();
        if !children.is_empty() {
            node["children"] = json!(children);
        }
    }
    nodes.push(json!({"name": "anny", "mesh": 0, "skin": 0}));

    // Animation: key times, every joint's rotation, the pelvis translation.
    let n = clip.poses.len();
    let times: Vec<f32> = (0..n).map(|k| k as f32 / clip.fps).collect();
    let input = glb.accessor(
        &f32_bytes(times.iter().copied()),
        None,
        FLOAT,
        n,
        "SCALAR",
        json!({"min": [0.0], "max": [times[n - 1]]}),
    );
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for j in 0..JOINT_COUNT {
        let q = f32_bytes(
            clip.poses
                .iter()
                .flat_map(|p| p.rotations[j].normalize().to_array()),
        );
        let out = glb.accessor(&q, None, FLOAT, n, "VEC4", json!({}));
        samplers.push(json!({"input": input, "output": out, "interpolation": "LINEAR"}));
        channels.push(
            json!({"sampler": samplers.len() - 1, "target": {"node": j, "path": "rotation"}}),
        );
    }
    let t = f32_bytes(
        clip.poses
            .iter()
            .flat_map(|p| (p.root_translation + rest[0]).to_array()),
    );
    let out = glb.accessor(&t, None, FLOAT, n, "VEC3", json!({}));
    samplers.push(json!({"input": input, "output": out, "interpolation": "LINEAR"}));
    channels
        .push(json!({"sampler": samplers.len() - 1, "target": {"node": 0, "path": "translation"}}));

    let doc = json!({
        "asset": {"version": "2.0", "generator": concat!("hsi ", env!("CARGO_PKG_VERSION"))},
        "scene": 0,
        "scenes": [{"name": clip.name, "nodes": [0, JOINT_COUNT]}],
        "nodes": nodes,
        "meshes": [{"name": "anny", "primitives": [{
            "attributes": {"POSITION": pos, "NORMAL": nrm, "JOINTS_0": jnt, "WEIGHTS_0": wgt},
            "indices": ind, "material": 0}]}],
        "materials": [{"name": "skin", "pbrMetallicRoughness": {
            "baseColorFactor": [0.86, 0.68, 0.55, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.7}}],
        "skins": [{"name": "canonical", "joints": (0..JOINT_COUNT).collect::<Vec<_>>(),
            "inverseBindMatrices": ibm, "skeleton": 0}],
        "animations": [{"name": clip.name, "samplers": samplers, "channels": channels}],
    });
    Ok(glb.finish(doc))
}
