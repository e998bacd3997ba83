//! A small safetensors writer (little-endian F32 and U32 tensors, the header padded to 8
//! bytes), so shards load with `safetensors.numpy.load_file` or the stdlib loader in
//! `python/train/samp`.

use serde_json::{Map, Value, json};

/// One tensor to write.
pub struct Tensor<'a> {
    pub name: &'a str,
    pub shape: Vec<usize>,
    pub data: TensorData<'a>,
}

pub enum TensorData<'a> {
    F32(&'a [f32]),
    U32(&'a [u32]),
}

impl TensorData<'_> {
    fn len(&self) -> usize {
        match self {
            TensorData::F32(d) => d.len(),
            TensorData::U32(d) => d.len(),
        }
    }
}

/// The bytes of a safetensors file holding `tensors` and string `metadata`.
pub fn to_bytes(tensors: &[Tensor<'_>], metadata: &[(&str, String)]) -> Vec<u8> {
    let mut header = Map::new();
    if !metadata.is_empty() {
        let m: Map<String, Value> = metadata
            .iter()
            .map(|(k, v)| (k.to_string(), Value::String(v.clone())))
            .collect();
        header.insert("__metadata__".into(), Value::Object(m));
    }
    let mut offset = 0usize;
    for t in tensors {
        debug_assert_eq!(t.shape.iter().product::<usize>(), t.data.len());
        let bytes = t.data.len() * 4;
        let dtype = match t.data {
            TensorData::F32(_) => "F32",
            TensorData::U32(_) => "U32",
        };
        header.insert(
            t.name.to_string(),
            json!({"dtype": dtype, "shape": t.shape, "data_offsets": [offset, offset + bytes]}),
        );
        offset += bytes;
    }
    let mut text = Value::Object(header).to_string().into_bytes();
    while !text.len().is_multiple_of(8) {
        text.push(b' ');
    }
    let mut out = Vec::with_capacity(8 + text.len() + offset);
    out.extend_from_slice(&(text.len() as u64).to_le_bytes());
    out.extend_from_slice(&text);
    for t in tensors {
        match t.data {
            TensorData::F32(d) => d
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
            TensorData::U32(d) => d
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes())),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_core_reader_reads_what_this_writes() {
        let x = [1.0f32, -2.5, 3.25, 4.0, 5.0, 6.0];
        let ids = [7u32, 8];
        let bytes = to_bytes(
            &[
                Tensor {
                    name: "X",
                    shape: vec![2, 3],
                    data: TensorData::F32(&x),
                },
                Tensor {
                    name: "seq",
                    shape: vec![2],
                    data: TensorData::U32(&ids),
                },
            ],
            &[("format", "hsi-samp".into())],
        );
        let st = hsi_core::body::safetensors::SafeTensors::parse(&bytes)
            .unwrap_or_else(|e| panic!("{e}"));
        let (v, shape) = st.f32("X").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((v.as_slice(), shape.as_slice()), (&x[..], &[2usize, 3][..]));
        let (v, _) = st.u32("seq").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(v, ids);
    }
}
