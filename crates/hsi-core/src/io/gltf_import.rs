//! glTF 2.0 import (`.gltf` with external or embedded buffers, `.glb`): every node with a mesh
//! becomes a scene object, placed by its accumulated node transform. Node extras written by
//! [`super::export_glb`] (`category`, `anchors`) are read back.

use super::{
    ImportOptions, ImportedPart, add_imported, file_correction, read_nonempty, resolve_options,
};
use crate::anchor::Anchor;
use crate::category::Category;
use crate::error::{HsiError, Result};
use crate::mesh::TriMesh;
use crate::scene::{ObjectSource, Scene};
use glam::{Mat4, Vec3};
use serde::Deserialize;
use std::path::Path;

/// Node extras hsi understands.
#[derive(Debug, Default, Deserialize)]
struct Extras {
    #[serde(default)]
    category: Option<String>,
    #[serde(default)]
    anchors: Option<Vec<Anchor>>,
}

const MAX_DEPTH: usize = 64;

pub(crate) fn load(path: &Path, options: &ImportOptions) -> Result<Scene> {
    let err = |reason: String| HsiError::Gltf {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = read_nonempty(path)?;
    if bytes.starts_with(b"glTF") {
        let declared = bytes
            .get(8..12)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
        match declared {
            Some(n) if n > bytes.len() => {
                return Err(err(format!(
                    "truncated: the header declares {n} bytes, the file has {}",
                    bytes.len()
                )));
            }
            None => return Err(err("truncated: incomplete GLB header".to_string())),
            _ => {}
        }
    }
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| err(e.to_string()))?;
    let (unit_scale, z_up, sidecar) = resolve_options(path, options)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = load_buffers(&gltf.document, gltf.blob.clone(), base).map_err(err)?;
    let doc = &gltf.document;
    let root_scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| err("has no scene".to_string()))?;
    let mut scene = Scene::new(
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
    );
    let mut stack: Vec<(gltf::Node, Mat4, usize)> = root_scene
        .nodes()
        .map(|n| (n, file_correction(unit_scale, z_up), 0))
        .collect();
    stack.reverse();
    let mut parts = Vec::new();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > MAX_DEPTH {
            return Err(err(format!("node hierarchy deeper than {MAX_DEPTH}")));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if !world.is_finite() {
            return Err(err(format!(
                "node {} has a non-finite transform",
                node.index()
            )));
        }
        if let Some(mesh) = node.mesh() {
            let name = node
                .name()
                .or(mesh.name())
                .map(str::to_string)
                .unwrap_or_else(|| format!("node_{}", node.index()));
            let tri = read_mesh(&mesh, &buffers)
                .map_err(|r| err(format!("mesh of node `{name}`: {r}")))?;
            if !tri.is_empty() {
                let extras: Extras = node
                    .extras()
                    .as_ref()
                    .and_then(|raw| serde_json::from_str(raw.get()).ok())
                    .unwrap_or_default();
                parts.push(ImportedPart {
                    name,
                    mesh: tri,
                    world_from_mesh: world,
                    extras_category: extras.category.as_deref().and_then(Category::from_name),
                    extras_anchors: extras.anchors,
                });
            }
        }
        let children: Vec<_> = node.children().collect();
        for child in children.into_iter().rev() {
            stack.push((child, world, depth + 1));
        }
    }
    for part in parts {
        let source = ObjectSource::MeshFile {
            path: path.to_string_lossy().into_owned(),
            node: Some(part.name.clone()),
            unit_scale,
            z_up,
        };
        add_imported(&mut scene, part, sidecar.as_ref(), source).map_err(|e| err(e.to_string()))?;
    }
    if scene.is_empty() {
        return Err(err("contains no triangle meshes".to_string()));
    }
    Ok(scene)
}

/// Checks that an accessor's bytes lie inside its buffer, before the reader touches them.
fn accessor_in_bounds(acc: &gltf::Accessor, buffers: &[Vec<u8>]) -> Result<(), String> {
    let view = acc.view().ok_or_else(|| {
        format!(
            "accessor {} has no buffer view (sparse accessors are not supported)",
            acc.index()
        )
    })?;
    let buf = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer {} is missing", view.buffer().index()))?;
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem).max(elem);
    let needed = if acc.count() == 0 {
        0
    } else {
        stride * (acc.count() - 1) + elem
    };
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|e| e > buf.len()) {
        return Err(format!(
            "buffer view {} runs past the end of its buffer ({} bytes)",
            view.index(),
            buf.len()
        ));
    }
    if acc.offset() + needed > view.length() {
        return Err(format!(
            "accessor {} runs past the end of buffer view {}",
            acc.index(),
            view.index()
        ));
    }
    Ok(())
}

fn read_mesh(mesh: &gltf::Mesh, buffers: &[Vec<u8>]) -> Result<TriMesh, String> {
    let mut out = TriMesh::default();
    for prim in mesh.primitives() {
        if prim.mode() != gltf::mesh::Mode::Triangles {
            continue;
        }
        let pos_acc = prim
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| "primitive without POSITION".to_string())?;
        accessor_in_bounds(&pos_acc, buffers)?;
        if let Some(n) = prim.get(&gltf::Semantic::Normals) {
            accessor_in_bounds(&n, buffers)?;
        }
        if let Some(i) = prim.indices() {
            accessor_in_bounds(&i, buffers)?;
        }
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d[..]));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| "unreadable POSITION".to_string())?
            .map(Vec3::from_array)
            .collect();
        let n = positions.len();
        let normals: Option<Vec<Vec3>> = reader.read_normals().map(|it| {
            it.map(|v| Vec3::from_array(v).normalize_or(Vec3::Y))
                .collect()
        });
        let flat: Vec<u32> = match reader.read_indices() {
            Some(ix) => ix.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if !flat.len().is_multiple_of(3) {
            return Err(format!("{} indices is not a multiple of 3", flat.len()));
        }
        if let Some(&bad) = flat.iter().find(|&&i| i as usize >= n) {
            return Err(format!("index {bad} out of range ({n} vertices)"));
        }
        if let Some(v) = positions.iter().position(|p| !p.is_finite()) {
            return Err(format!("vertex {v} has a non-finite coordinate"));
        }
        let mut part = TriMesh {
            positions,
            normals: normals.filter(|v| v.len() == n).unwrap_or_default(),
            indices: flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        };
        if part.normals.is_empty() {
            part.recompute_normals();
        }
        out.append_transformed(&part, &crate::geometry::Transform::IDENTITY);
    }
    Ok(out)
}

/// The bytes of every buffer: the GLB's BIN chunk, a base64 `data:` URI, or a file next to the
/// glTF (percent-encoded names decoded). Images are never loaded; hsi reads geometry only.
pub(crate) fn load_buffers(
    doc: &gltf::Document,
    mut blob: Option<Vec<u8>>,
    base: &Path,
) -> Result<Vec<Vec<u8>>, String> {
    use base64::Engine as _;
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let i = buffer.index();
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                format!("buffer {i} refers to a BIN chunk the file does not have")
            })?,
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                let (_, payload) = uri
                    .split_once(";base64,")
                    .ok_or_else(|| format!("buffer {i}: only base64 data URIs are supported"))?;
                base64::engine::general_purpose::STANDARD
                    .decode(payload)
                    .map_err(|e| format!("buffer {i}: bad base64 data: {e}"))?
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = base.join(percent_decode(uri));
                std::fs::read(&file).map_err(|e| format!("buffer {i} ({}): {e}", file.display()))?
            }
        };
        if data.len() < buffer.length() {
            return Err(format!(
                "buffer {i} has {} bytes, the file declares {}",
                data.len(),
                buffer.length()
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// Decodes `%XX` escapes in a relative URI (`my%20chair.bin` -> `my chair.bin`).
fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percent_escapes_are_decoded() {
        assert_eq!(percent_decode("my%20chair.bin"), "my chair.bin");
        assert_eq!(percent_decode("plain.bin"), "plain.bin");
        assert_eq!(percent_decode("odd%2"), "odd%2");
    }

    #[test]
    fn data_uri_buffers_load() {
        use base64::Engine as _;
        let mut bin = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        let b64 = base64::engine::general_purpose::STANDARD.encode(&bin);
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{{"name":"stool","mesh":0}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,0,1]}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}}],
            "buffers":[{{"byteLength":36,"uri":"data:application/octet-stream;base64,{b64}"}}]}}"#
        );
        let dir = std::env::temp_dir().join(format!("hsi-datauri-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("tri.gltf");
        std::fs::write(&path, json).unwrap();
        let scene = load(&path, &ImportOptions::default()).unwrap();
        assert_eq!(scene.objects()[0].mesh.triangle_count(), 1);
        assert_eq!(scene.objects()[0].category, crate::Category::Stool);
    }
}
