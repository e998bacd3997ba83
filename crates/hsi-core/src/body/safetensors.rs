//! A minimal reader of the safetensors format (8-byte little-endian header length, a JSON
//! header of `{name: {dtype, shape, data_offsets}}`, then the raw little-endian data): enough
//! for the body asset, without a dependency.

use serde_json::Value;
use std::collections::HashMap;

/// One tensor's type, shape and bytes.
pub struct TensorView<'a> {
    pub dtype: String,
    pub shape: Vec<usize>,
    pub data: &'a [u8],
}

/// The tensors of one file, borrowed from its bytes.
pub struct SafeTensors<'a> {
    tensors: HashMap<String, TensorView<'a>>,
}

impl<'a> SafeTensors<'a> {
    pub fn parse(bytes: &'a [u8]) -> Result<SafeTensors<'a>, String> {
        let len_bytes: [u8; 8] = bytes
            .get(..8)
            .and_then(|b| b.try_into().ok())
            .ok_or("shorter than the 8-byte header length")?;
        let n = u64::from_le_bytes(len_bytes) as usize;
        let header = bytes
            .get(8..8usize.saturating_add(n))
            .ok_or("header runs past the end of the file")?;
        let data = &bytes[8 + n..];
        let json: Value = serde_json::from_slice(header).map_err(|e| format!("bad header: {e}"))?;
        let obj = json.as_object().ok_or("header is not a JSON object")?;
        let mut tensors = HashMap::new();
        for (name, info) in obj {
            if name == "__metadata__" {
                continue;
            }
            let dtype = info["dtype"]
                .as_str()
                .ok_or_else(|| format!("{name}: no dtype"))?;
            let shape: Vec<usize> = info["shape"]
                .as_array()
                .ok_or_else(|| format!("{name}: no shape"))?
                .iter()
                .map(|v| v.as_u64().map(|x| x as usize))
                .collect::<Option<_>>()
                .ok_or_else(|| format!("{name}: bad shape"))?;
            let offs = info["data_offsets"]
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or_else(|| format!("{name}: no data_offsets"))?;
            let (a, b) = (
                offs[0].as_u64().unwrap_or(u64::MAX) as usize,
                offs[1].as_u64().unwrap_or(u64::MAX) as usize,
            );
            let slice = data
                .get(a..b)
                .ok_or_else(|| format!("{name}: data {a}..{b} outside the file"))?;
            let elem = match dtype {
                "F32" | "U32" | "I32" => 4,
                "F64" | "U64" | "I64" => 8,
                "U8" | "I8" | "BOOL" => 1,
                "F16" | "U16" | "I16" | "BF16" => 2,
                other => return Err(format!("{name}: unsupported dtype {other}")),
            };
            let count: usize = shape.iter().product();
            if count.checked_mul(elem) != Some(slice.len()) {
                return Err(format!(
                    "{name}: shape {shape:?} does not match {} bytes",
                    slice.len()
                ));
            }
            tensors.insert(
                name.clone(),
                TensorView {
                    dtype: dtype.to_string(),
                    shape,
                    data: slice,
                },
            );
        }
        Ok(SafeTensors { tensors })
    }

    fn get(&self, name: &str, dtype: &str) -> Result<&TensorView<'a>, String> {
        let t = self
            .tensors
            .get(name)
            .ok_or_else(|| format!("missing tensor `{name}`"))?;
        if t.dtype != dtype {
            return Err(format!("tensor `{name}` is {}, expected {dtype}", t.dtype));
        }
        Ok(t)
    }

    /// A float32 tensor with its shape.
    pub fn f32(&self, name: &str) -> Result<(Vec<f32>, Vec<usize>), String> {
        let t = self.get(name, "F32")?;
        let v = t
            .data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok((v, t.shape.clone()))
    }

    pub fn u32(&self, name: &str) -> Result<(Vec<u32>, Vec<usize>), String> {
        let t = self.get(name, "U32")?;
        let v = t
            .data
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok((v, t.shape.clone()))
    }

    pub fn u8(&self, name: &str) -> Result<(Vec<u8>, Vec<usize>), String> {
        let t = self.get(name, "U8")?;
        Ok((t.data.to_vec(), t.shape.clone()))
    }
}
