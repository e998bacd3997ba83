//! Small helpers every model wrapper needs: open a session with a thread count, check an
//! input's name and width, run float inputs into a caller-owned output buffer. Errors are
//! plain messages; callers add the file name.

use crate::OrtLibrary;
use ort::session::Session;
use ort::value::TensorRef;
use std::path::Path;

/// Opens `path` with `threads` intra-op threads (one inter-op thread).
pub fn open_session(lib: &OrtLibrary, path: &Path, threads: usize) -> Result<Session, String> {
    Session::builder(&lib.env)
        .map_err(|e| e.to_string())?
        .with_intra_threads(threads.max(1))
        .map_err(|e| e.to_string())?
        .with_inter_threads(1)
        .map_err(|e| e.to_string())?
        .commit_from_file(path)
        .map_err(|e| e.to_string())
}

/// Checks input `index` is named `name`, a rank-2 tensor `[batch, n]` with `n == dim` when
/// given (a static width either way), and returns `n`.
pub fn input_width(
    session: &Session,
    index: usize,
    name: &str,
    dim: Option<usize>,
) -> Result<usize, String> {
    let inputs = session.inputs();
    let Some(i) = inputs.get(index) else {
        return Err(format!(
            "has {} inputs, expected input {index} `{name}`",
            inputs.len()
        ));
    };
    if i.name() != name {
        return Err(format!(
            "input {index} is `{}`, expected `{name}`",
            i.name()
        ));
    }
    let shape = i
        .dtype()
        .tensor_shape()
        .ok_or_else(|| format!("input `{name}` is not a tensor"))?;
    let dims: Vec<i64> = shape.iter().copied().collect();
    if dims.len() != 2 {
        return Err(format!(
            "input `{name}` has shape {dims:?}, expected [batch, n]"
        ));
    }
    let last = dims[1];
    match dim {
        Some(d) if last != d as i64 => Err(format!(
            "input `{name}` has shape {dims:?}, expected [batch, {d}]"
        )),
        _ if last <= 0 => Err(format!("input `{name}` has a dynamic width {dims:?}")),
        _ => Ok(last as usize),
    }
}

/// Runs named `[rows, cols]` float inputs and copies the first output into `out` (its size
/// must match).
pub fn run_into(
    session: &mut Session,
    inputs: Vec<(&'static str, [usize; 2], &[f32])>,
    out: &mut [f32],
) -> Result<(), String> {
    let mut values = Vec::with_capacity(inputs.len());
    for (name, shape, data) in inputs {
        let t = TensorRef::from_array_view((shape, data)).map_err(|e| e.to_string())?;
        values.push((
            std::borrow::Cow::Borrowed(name),
            ort::session::SessionInputValue::from(t),
        ));
    }
    let outputs = session.run(values).map_err(|e| e.to_string())?;
    let (_, y) = outputs[0]
        .try_extract_tensor::<f32>()
        .map_err(|e| e.to_string())?;
    if y.len() != out.len() {
        return Err(format!(
            "output has {} values, expected {}",
            y.len(),
            out.len()
        ));
    }
    out.copy_from_slice(y);
    Ok(())
}
