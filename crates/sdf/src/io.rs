//! SDF files. hsi's own format is one file: the 8-byte magic `HSISDF01`, a little-endian u32
//! header length, a JSON header (`dims`, `min`, `max`, `spacing`, `has_labels`), the distances
//! as little-endian float32 in the grid's order (z fastest), then one u8 label per node when
//! `has_labels`. PROX's format is a `.json` with `min`, `max` and `dim` beside a float32
//! `dim^3` `.npy` indexed `[x, y, z]`, corners aligned (same order as ours).

use crate::error::{Result, SdfError};
use crate::grid::SdfGrid;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"HSISDF01";

#[derive(Debug, Serialize, Deserialize)]
struct Header {
    dims: [usize; 3],
    min: [f32; 3],
    max: [f32; 3],
    spacing: [f32; 3],
    has_labels: bool,
}

fn fmt_err(path: &Path, reason: impl Into<String>) -> SdfError {
    SdfError::Format {
        path: path.to_path_buf(),
        reason: reason.into(),
    }
}

/// The bytes of `grid` in hsi's format.
pub fn to_bytes(grid: &SdfGrid) -> Vec<u8> {
    let header = Header {
        dims: grid.dims(),
        min: grid.min().to_array(),
        max: grid.max().to_array(),
        spacing: grid.spacing().to_array(),
        has_labels: grid.labels().is_some(),
    };
    let json = serde_json::to_vec(&header).unwrap_or_default();
    let mut out = Vec::with_capacity(12 + json.len() + grid.memory_bytes());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&json);
    for d in grid.distances() {
        out.extend_from_slice(&d.to_le_bytes());
    }
    if let Some(l) = grid.labels() {
        out.extend_from_slice(l);
    }
    out
}

/// Writes `grid` to `path` (atomically).
pub fn save(grid: &SdfGrid, path: &Path) -> Result<()> {
    hsi_core::io::write_atomic(path, &to_bytes(grid))?;
    Ok(())
}

/// Reads a grid written by [`save`].
pub fn load(path: &Path) -> Result<SdfGrid> {
    let bytes = std::fs::read(path).map_err(|error| SdfError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    from_bytes(&bytes, path)
}

/// Parses hsi's format; `path` names the source in errors.
pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<SdfGrid> {
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(fmt_err(path, "missing the HSISDF01 magic"));
    }
    let hlen = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
    let body = 12usize
        .checked_add(hlen)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| fmt_err(path, "truncated header"))?;
    let header: Header =
        serde_json::from_slice(&bytes[12..body]).map_err(|e| fmt_err(path, e.to_string()))?;
    crate::grid::validate_dims(header.dims).map_err(|e| fmt_err(path, e.to_string()))?;
    let n = header.dims.iter().product::<usize>();
    let need = body + n * 4 + if header.has_labels { n } else { 0 };
    if bytes.len() != need {
        return Err(fmt_err(
            path,
            format!(
                "expected {need} bytes for dims {:?}, found {}",
                header.dims,
                bytes.len()
            ),
        ));
    }
    let distances: Vec<f32> = bytes[body..body + n * 4]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if distances.iter().any(|d| !d.is_finite()) {
        return Err(fmt_err(path, "contains non-finite distances"));
    }
    let labels = header.has_labels.then(|| bytes[body + n * 4..].to_vec());
    SdfGrid::new(
        header.dims,
        Vec3::from_array(header.min),
        Vec3::from_array(header.max),
        distances,
        labels,
    )
    .map_err(|e| fmt_err(path, e.to_string()))
}

#[derive(Debug, Serialize, Deserialize)]
struct ProxJson {
    min: [f32; 3],
    max: [f32; 3],
    dim: usize,
}

/// The `.npy` beside a PROX `.json`: `<stem>_sdf.npy` (PROX names them `<scene>.json` and
/// `<scene>_sdf.npy`).
pub fn prox_npy_path(json: &Path) -> PathBuf {
    let stem = json
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    json.with_file_name(format!("{stem}_sdf.npy"))
}

/// Writes PROX's pair of files (cubic grids only).
pub fn save_prox(grid: &SdfGrid, json: &Path) -> Result<()> {
    let [a, b, c] = grid.dims();
    if a != b || b != c {
        return Err(SdfError::InvalidConfig {
            name: "dims",
            value: format!("{:?}", grid.dims()),
            reason: "PROX's format needs a cubic grid",
        });
    }
    let header = ProxJson {
        min: grid.min().to_array(),
        max: grid.max().to_array(),
        dim: a,
    };
    let mut npy = Vec::new();
    npy.extend_from_slice(b"\x93NUMPY\x01\x00");
    let mut dict =
        format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({a}, {a}, {a}), }}");
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    npy.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    npy.extend_from_slice(dict.as_bytes());
    for d in grid.distances() {
        npy.extend_from_slice(&d.to_le_bytes());
    }
    hsi_core::io::write_atomic(&prox_npy_path(json), &npy)?;
    let text = serde_json::to_string_pretty(&header).unwrap_or_default();
    hsi_core::io::write_atomic(json, text.as_bytes())?;
    Ok(())
}

/// Reads PROX's pair of files.
pub fn load_prox(json: &Path) -> Result<SdfGrid> {
    let read = |p: &Path| {
        std::fs::read(p).map_err(|error| SdfError::Io {
            path: p.to_path_buf(),
            error,
        })
    };
    let header: ProxJson =
        serde_json::from_slice(&read(json)?).map_err(|e| fmt_err(json, e.to_string()))?;
    let npy_path = prox_npy_path(json);
    let npy = read(&npy_path)?;
    if npy.len() < 10 || &npy[..6] != b"\x93NUMPY" {
        return Err(fmt_err(&npy_path, "not a .npy file"));
    }
    let (hlen, start) = match npy[6] {
        1 => (u16::from_le_bytes([npy[8], npy[9]]) as usize, 10),
        2 | 3 if npy.len() >= 12 => (
            u32::from_le_bytes([npy[8], npy[9], npy[10], npy[11]]) as usize,
            12,
        ),
        v => return Err(fmt_err(&npy_path, format!("unsupported .npy version {v}"))),
    };
    let body = start + hlen;
    let dict = npy
        .get(start..body)
        .map(String::from_utf8_lossy)
        .ok_or_else(|| fmt_err(&npy_path, "truncated header"))?;
    if !dict.contains("'<f4'") || dict.contains("'fortran_order': True") {
        return Err(fmt_err(
            &npy_path,
            "expected little-endian float32 in C order",
        ));
    }
    let n = header.dim.pow(3);
    if npy.len() != body + 4 * n {
        return Err(fmt_err(
            &npy_path,
            format!("expected {} float32 values for dim {}", n, header.dim),
        ));
    }
    let distances: Vec<f32> = npy[body..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    SdfGrid::new(
        [header.dim; 3],
        Vec3::from_array(header.min),
        Vec3::from_array(header.max),
        distances,
        None,
    )
    .map_err(|e| fmt_err(json, e.to_string()))
}
