//! `.npy` files, including the pickled-object kind that poselib's `SkeletonMotion.to_file`
//! writes (`np.save` of a dict: a 0-d object array whose payload is a pickle). The pickle
//! is read by a small stack machine that knows the opcodes `pickle` protocols 2-4 use for
//! dicts, lists, tuples, strings, numbers and numpy arrays; it builds values and never runs
//! code, so an untrusted file can at worst fail to parse.

use std::fmt;

/// A value from a pickle.
#[derive(Debug, Clone, PartialEq)]
pub enum PyValue {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Bytes(Vec<u8>),
    Tuple(Vec<PyValue>),
    List(Vec<PyValue>),
    Dict(Vec<(PyValue, PyValue)>),
    /// `module.name`, as `GLOBAL` names it.
    Global(String, String),
    /// `callable(*args)` with the state `BUILD` gave it.
    Object {
        callable: Box<PyValue>,
        args: Box<PyValue>,
        state: Option<Box<PyValue>>,
    },
    /// A numpy array (`_reconstruct` + `BUILD`, or a plain `.npy` body).
    Array(NdArray),
}

/// A numpy array's raw little-endian data.
#[derive(Debug, Clone, PartialEq)]
pub struct NdArray {
    /// numpy's type code without the byte order: `f4`, `f8`, `i4`, `i8`, `O`...
    pub dtype: String,
    pub shape: Vec<usize>,
    pub data: Vec<u8>,
    /// For object arrays, the elements.
    pub objects: Vec<PyValue>,
}

impl NdArray {
    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The elements as `f32` (from `f4` or `f8`).
    pub fn to_f32(&self) -> Result<Vec<f32>, String> {
        let n = self.len();
        match self.dtype.as_str() {
            "f4" if self.data.len() == n * 4 => Ok(self
                .data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()),
            "f8" if self.data.len() == n * 8 => Ok(self
                .data
                .chunks_exact(8)
                .map(|b| {
                    f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]) as f32
                })
                .collect()),
            d => Err(format!(
                "array of {d} with {} bytes is not {n} floats",
                self.data.len()
            )),
        }
    }

    /// The elements as `i64` (from `i4`, `i8`, `u1`).
    pub fn to_i64(&self) -> Result<Vec<i64>, String> {
        let n = self.len();
        match self.dtype.as_str() {
            "i4" if self.data.len() == n * 4 => Ok(self
                .data
                .chunks_exact(4)
                .map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64)
                .collect()),
            "i8" if self.data.len() == n * 8 => Ok(self
                .data
                .chunks_exact(8)
                .map(|b| i64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))
                .collect()),
            "u1" if self.data.len() == n => Ok(self.data.iter().map(|&b| b as i64).collect()),
            d => Err(format!(
                "array of {d} with {} bytes is not {n} integers",
                self.data.len()
            )),
        }
    }
}

impl PyValue {
    /// `self[key]` for a dict with string keys.
    pub fn get(&self, key: &str) -> Option<&PyValue> {
        match self {
            PyValue::Dict(items) => items
                .iter()
                .find(|(k, _)| matches!(k, PyValue::Str(s) if s == key))
                .map(|(_, v)| v),
            _ => None,
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match self {
            PyValue::Str(s) => Some(s),
            _ => None,
        }
    }
}

impl fmt::Display for PyValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PyValue::Array(a) => write!(f, "array({}, {:?})", a.dtype, a.shape),
            PyValue::Dict(d) => write!(f, "dict of {}", d.len()),
            other => write!(f, "{other:?}"),
        }
    }
}

/// Parses a `.npy` file: a plain array, or the pickled object an object array holds.
pub fn parse_npy(bytes: &[u8]) -> Result<PyValue, String> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err("not a .npy file (no \\x93NUMPY magic)".into());
    }
    let (header_len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => return Err(format!("unsupported .npy version {v}")),
    };
    let header = bytes
        .get(start..start + header_len)
        .ok_or("truncated .npy header")?;
    let header = String::from_utf8_lossy(header);
    let field = |name: &str| -> Option<String> {
        let at = header.find(&format!("'{name}'"))? + name.len() + 2;
        let rest = header[at..].trim_start().strip_prefix(':')?.trim_start();
        let end = if rest.starts_with('(') {
            rest.find(')')? + 1
        } else {
            rest.find(',')?
        };
        Some(rest[..end].trim().trim_matches('\'').to_string())
    };
    let descr = field("descr").ok_or("the .npy header has no descr")?;
    if field("fortran_order").as_deref() == Some("True") {
        return Err("Fortran-ordered arrays are not supported".into());
    }
    let shape: Vec<usize> = field("shape")
        .ok_or("the .npy header has no shape")?
        .trim_matches(|c| c == '(' || c == ')')
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>()
                .map_err(|_| format!("bad shape entry `{s}`"))
        })
        .collect::<Result<_, _>>()?;
    let body = &bytes[start + header_len..];
    if descr.starts_with('>') {
        return Err(format!("big-endian arrays ({descr}) are not supported"));
    }
    let dtype = descr.trim_start_matches(['<', '|', '=']).to_string();
    if dtype == "O" {
        let value = Unpickler::new(body).run()?;
        return Ok(match (shape.is_empty(), value) {
            // `np.save` of a dict pickles the 0-d object array that holds it.
            (true, PyValue::Array(a)) if a.shape.is_empty() && a.objects.len() == 1 => {
                a.objects.into_iter().next().unwrap_or(PyValue::None)
            }
            (true, v) => v,
            (false, PyValue::List(items)) => PyValue::Array(NdArray {
                dtype,
                shape,
                data: Vec::new(),
                objects: items,
            }),
            (false, v) => v,
        });
    }
    Ok(PyValue::Array(NdArray {
        dtype,
        shape,
        data: body.to_vec(),
        objects: Vec::new(),
    }))
}

struct Unpickler<'a> {
    data: &'a [u8],
    at: usize,
    stack: Vec<PyValue>,
    marks: Vec<usize>,
    memo: Vec<Option<PyValue>>,
}

/// A generous bound on memo slots, against absurd indices in corrupt files.
const MAX_MEMO: usize = 1 << 20;

impl<'a> Unpickler<'a> {
    fn new(data: &'a [u8]) -> Self {
        Unpickler {
            data,
            at: 0,
            stack: Vec::new(),
            marks: Vec::new(),
            memo: Vec::new(),
        }
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let s = self
            .data
            .get(self.at..self.at + n)
            .ok_or_else(|| format!("pickle truncated at byte {}", self.at))?;
        self.at += n;
        Ok(s)
    }

    fn u8(&mut self) -> Result<usize, String> {
        Ok(self.take(1)?[0] as usize)
    }

    fn u32(&mut self) -> Result<usize, String> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    }

    fn line(&mut self) -> Result<String, String> {
        let rest = &self.data[self.at.min(self.data.len())..];
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .ok_or("pickle: unterminated line")?;
        self.at += end + 1;
        Ok(String::from_utf8_lossy(&rest[..end]).into_owned())
    }

    fn pop(&mut self) -> Result<PyValue, String> {
        self.stack
            .pop()
            .ok_or_else(|| "pickle: stack underflow".into())
    }

    fn pop_mark(&mut self) -> Result<Vec<PyValue>, String> {
        let m = self.marks.pop().ok_or("pickle: no MARK")?;
        if m > self.stack.len() {
            return Err("pickle: MARK above the stack".into());
        }
        Ok(self.stack.split_off(m))
    }

    fn top(&mut self) -> Result<&mut PyValue, String> {
        self.stack
            .last_mut()
            .ok_or_else(|| "pickle: empty stack".into())
    }

    fn put(&mut self, index: usize) -> Result<(), String> {
        if index >= MAX_MEMO {
            return Err(format!("pickle: memo index {index} too large"));
        }
        let v = self
            .stack
            .last()
            .cloned()
            .ok_or("pickle: PUT on empty stack")?;
        if self.memo.len() <= index {
            self.memo.resize(index + 1, None);
        }
        self.memo[index] = Some(v);
        Ok(())
    }

    fn get(&mut self, index: usize) -> Result<(), String> {
        let v = self
            .memo
            .get(index)
            .cloned()
            .flatten()
            .ok_or_else(|| format!("pickle: memo {index} is empty"))?;
        self.stack.push(v);
        Ok(())
    }

    fn set_items(target: &mut PyValue, items: Vec<PyValue>) -> Result<(), String> {
        let PyValue::Dict(d) = target else {
            return Err("pickle: SETITEMS on a non-dict".into());
        };
        let mut it = items.into_iter();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            d.push((k, v));
        }
        Ok(())
    }

    fn run(mut self) -> Result<PyValue, String> {
        loop {
            let op = self.u8()? as u8;
            match op {
                0x80 => {
                    self.u8()?; // PROTO
                }
                0x95 => {
                    self.take(8)?; // FRAME
                }
                b'.' => return self.pop(), // STOP
                b'(' => self.marks.push(self.stack.len()),
                b'N' => self.stack.push(PyValue::None),
                0x88 => self.stack.push(PyValue::Bool(true)),
                0x89 => self.stack.push(PyValue::Bool(false)),
                b'K' => {
                    let v = self.u8()? as i64;
                    self.stack.push(PyValue::Int(v));
                }
                b'M' => {
                    let b = self.take(2)?;
                    self.stack
                        .push(PyValue::Int(u16::from_le_bytes([b[0], b[1]]) as i64));
                }
                b'J' => {
                    let b = self.take(4)?;
                    self.stack.push(PyValue::Int(
                        i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as i64
                    ));
                }
                0x8a => {
                    // LONG1: little-endian two's complement of n bytes.
                    let n = self.u8()?;
                    let b = self.take(n)?;
                    if n > 8 {
                        return Err("pickle: integer wider than 64 bits".into());
                    }
                    let mut v: i64 = 0;
                    for (i, &x) in b.iter().enumerate() {
                        v |= (x as i64) << (8 * i);
                    }
                    if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
                        v -= 1i64 << (8 * n);
                    }
                    self.stack.push(PyValue::Int(v));
                }
                b'G' => {
                    let b = self.take(8)?;
                    let mut a = [0u8; 8];
                    a.copy_from_slice(b);
                    self.stack.push(PyValue::Float(f64::from_be_bytes(a)));
                }
                b'X' | 0x8c | b'U' | b'T' => {
                    // BINUNICODE, SHORT_BINUNICODE, SHORT_BINSTRING, BINSTRING
                    let n = if op == b'X' || op == b'T' {
                        self.u32()?
                    } else {
                        self.u8()?
                    };
                    let b = self.take(n)?;
                    self.stack
                        .push(PyValue::Str(String::from_utf8_lossy(b).into_owned()));
                }
                b'C' | b'B' => {
                    // SHORT_BINBYTES, BINBYTES
                    let n = if op == b'B' { self.u32()? } else { self.u8()? };
                    let b = self.take(n)?.to_vec();
                    self.stack.push(PyValue::Bytes(b));
                }
                b'c' => {
                    let module = self.line()?;
                    let name = self.line()?;
                    self.stack.push(PyValue::Global(module, name));
                }
                0x93 => {
                    // STACK_GLOBAL
                    let name = self.pop()?;
                    let module = self.pop()?;
                    match (module, name) {
                        (PyValue::Str(m), PyValue::Str(n)) => {
                            self.stack.push(PyValue::Global(m, n))
                        }
                        _ => return Err("pickle: STACK_GLOBAL without names".into()),
                    }
                }
                b'q' => {
                    let i = self.u8()?;
                    self.put(i)?;
                }
                b'r' => {
                    let i = self.u32()?;
                    self.put(i)?;
                }
                0x94 => {
                    let i = self.memo.len();
                    self.put(i)?;
                }
                b'h' => {
                    let i = self.u8()?;
                    self.get(i)?;
                }
                b'j' => {
                    let i = self.u32()?;
                    self.get(i)?;
                }
                b')' => self.stack.push(PyValue::Tuple(Vec::new())),
                b']' => self.stack.push(PyValue::List(Vec::new())),
                b'}' => self.stack.push(PyValue::Dict(Vec::new())),
                b't' => {
                    let items = self.pop_mark()?;
                    self.stack.push(PyValue::Tuple(items));
                }
                b'l' => {
                    let items = self.pop_mark()?;
                    self.stack.push(PyValue::List(items));
                }
                b'd' => {
                    let items = self.pop_mark()?;
                    let mut d = PyValue::Dict(Vec::new());
                    Self::set_items(&mut d, items)?;
                    self.stack.push(d);
                }
                0x85..=0x87 => {
                    let n = (op - 0x84) as usize;
                    if self.stack.len() < n {
                        return Err("pickle: stack underflow in TUPLEn".into());
                    }
                    let items = self.stack.split_off(self.stack.len() - n);
                    self.stack.push(PyValue::Tuple(items));
                }
                b'a' => {
                    let v = self.pop()?;
                    match self.top()? {
                        PyValue::List(l) => l.push(v),
                        _ => return Err("pickle: APPEND to a non-list".into()),
                    }
                }
                b'e' => {
                    let items = self.pop_mark()?;
                    match self.top()? {
                        PyValue::List(l) => l.extend(items),
                        _ => return Err("pickle: APPENDS to a non-list".into()),
                    }
                }
                b's' => {
                    let v = self.pop()?;
                    let k = self.pop()?;
                    Self::set_items(self.top()?, vec![k, v])?;
                }
                b'u' => {
                    let items = self.pop_mark()?;
                    Self::set_items(self.top()?, items)?;
                }
                b'R' => {
                    let args = self.pop()?;
                    let callable = self.pop()?;
                    self.stack.push(reduce(callable, args));
                }
                b'b' => {
                    let state = self.pop()?;
                    let target = self.top()?;
                    *target = build(std::mem::replace(target, PyValue::None), state)?;
                }
                other => {
                    return Err(format!(
                        "pickle: unsupported opcode 0x{other:02x} at byte {}",
                        self.at - 1
                    ));
                }
            }
        }
    }
}

fn is_global(v: &PyValue, module: &str, name: &str) -> bool {
    matches!(v, PyValue::Global(m, n) if n == name && (m == module || m.ends_with(module)))
}

/// `callable(*args)`, for the few callables pickles of arrays and dicts use.
fn reduce(callable: PyValue, args: PyValue) -> PyValue {
    if is_global(&callable, "collections", "OrderedDict") {
        return PyValue::Dict(Vec::new());
    }
    PyValue::Object {
        callable: Box::new(callable),
        args: Box::new(args),
        state: None,
    }
}

/// `BUILD`: an array gets its shape, dtype and data; a dict is updated; other objects keep
/// the state.
fn build(target: PyValue, state: PyValue) -> Result<PyValue, String> {
    match target {
        PyValue::Object { callable, args, .. }
            if is_global(&callable, "multiarray", "_reconstruct") =>
        {
            // state = (version, shape, dtype, is_fortran, data)
            let PyValue::Tuple(s) = state else {
                return Err("pickle: array state is not a tuple".into());
            };
            let [_, PyValue::Tuple(shape), dtype, fortran, data] = s.as_slice() else {
                return Err("pickle: array state has an unexpected layout".into());
            };
            if *fortran == PyValue::Bool(true) {
                return Err("pickle: Fortran-ordered arrays are not supported".into());
            }
            let shape = shape
                .iter()
                .map(|d| match d {
                    PyValue::Int(n) if *n >= 0 => Ok(*n as usize),
                    _ => Err("pickle: bad array shape".to_string()),
                })
                .collect::<Result<Vec<_>, _>>()?;
            let (code, big_endian) = dtype_code(dtype)?;
            if big_endian {
                return Err(format!(
                    "pickle: big-endian {code} arrays are not supported"
                ));
            }
            let _ = args;
            let (data, objects) = match data {
                PyValue::Bytes(b) => (b.clone(), Vec::new()),
                PyValue::Str(s) => (s.chars().map(|c| c as u32 as u8).collect(), Vec::new()),
                PyValue::List(items) => (Vec::new(), items.clone()),
                _ => return Err("pickle: array data is not bytes".into()),
            };
            Ok(PyValue::Array(NdArray {
                dtype: code,
                shape,
                data,
                objects,
            }))
        }
        PyValue::Dict(mut d) => {
            if let PyValue::Dict(items) = state {
                d.extend(items);
            }
            Ok(PyValue::Dict(d))
        }
        PyValue::Object { callable, args, .. } => Ok(PyValue::Object {
            callable,
            args,
            state: Some(Box::new(state)),
        }),
        other => Ok(other),
    }
}

/// A numpy dtype object's type code (`f4`...) and whether it is big-endian.
fn dtype_code(dtype: &PyValue) -> Result<(String, bool), String> {
    let PyValue::Object { args, state, .. } = dtype else {
        return Err("pickle: array dtype is not a dtype".into());
    };
    let code = match args.as_ref() {
        PyValue::Tuple(a) => a.first().and_then(PyValue::as_str).map(str::to_string),
        _ => None,
    }
    .ok_or("pickle: dtype without a type code")?;
    let big = match state.as_deref() {
        Some(PyValue::Tuple(s)) => s.get(1).and_then(PyValue::as_str) == Some(">"),
        _ => false,
    };
    Ok((code, big))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(descr: &str, shape: &str, body: &[u8]) -> Vec<u8> {
        let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
        while !(10 + h.len() + 1).is_multiple_of(64) {
            h.push(' ');
        }
        h.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(h.len() as u16).to_le_bytes());
        out.extend_from_slice(h.as_bytes());
        out.extend_from_slice(body);
        out
    }

    #[test]
    fn plain_arrays_read_back() {
        let body: Vec<u8> = [1.0f32, 2.5, -3.0, 4.0, 5.0, 6.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let PyValue::Array(a) = parse_npy(&npy("<f4", "(2, 3)", &body)).unwrap() else {
            panic!()
        };
        assert_eq!(a.shape, [2, 3]);
        assert_eq!(a.to_f32().unwrap(), [1.0, 2.5, -3.0, 4.0, 5.0, 6.0]);
        assert!(a.to_i64().is_err());
    }

    #[test]
    fn a_pickled_dict_of_arrays_reads_back() {
        // Protocol 3 bytes of {'a': _reconstruct(ndarray, (0,), b'b') BUILT as a f4 (2,)
        // array [1, 2], 'n': [1, 'x']}, written by hand with the opcodes numpy uses.
        let mut p: Vec<u8> = vec![0x80, 3, b'}', b'q', 0, b'('];
        let s = |p: &mut Vec<u8>, t: &str| {
            p.push(b'X');
            p.extend_from_slice(&(t.len() as u32).to_le_bytes());
            p.extend_from_slice(t.as_bytes());
        };
        s(&mut p, "a");
        p.extend_from_slice(b"cnumpy.core.multiarray\n_reconstruct\n");
        p.extend_from_slice(b"cnumpy\nndarray\n");
        p.extend_from_slice(&[b'K', 0, 0x85, b'C', 1, b'b', 0x87, b'R']);
        p.extend_from_slice(&[b'(', b'K', 1, b'K', 2, 0x85]);
        p.extend_from_slice(b"cnumpy\ndtype\n");
        s(&mut p, "f4");
        p.extend_from_slice(&[0x89, 0x88, 0x87, b'R', b'(', b'K', 3]);
        s(&mut p, "<");
        p.extend_from_slice(b"NNNJ");
        p.extend_from_slice(&(-1i32).to_le_bytes());
        p.extend_from_slice(b"J");
        p.extend_from_slice(&(-1i32).to_le_bytes());
        p.extend_from_slice(&[b'K', 0, b't', b'b', 0x89, b'C', 8]);
        p.extend_from_slice(&1.0f32.to_le_bytes());
        p.extend_from_slice(&2.0f32.to_le_bytes());
        p.extend_from_slice(b"tb");
        s(&mut p, "n");
        p.extend_from_slice(&[b']', b'(', b'K', 1]);
        s(&mut p, "x");
        p.extend_from_slice(b"eu.");
        let v = parse_npy(&npy("|O", "()", &p)).unwrap();
        let PyValue::Array(a) = v.get("a").unwrap() else {
            panic!("{v:?}")
        };
        assert_eq!(a.shape, [2]);
        assert_eq!(a.to_f32().unwrap(), [1.0, 2.0]);
        assert_eq!(
            v.get("n"),
            Some(&PyValue::List(vec![
                PyValue::Int(1),
                PyValue::Str("x".into())
            ]))
        );
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(parse_npy(b"hello").is_err());
        let mut p = npy("|O", "()", &[0x80, 3, b'}', b'(', b'u']);
        assert!(parse_npy(&p).is_err());
        p.truncate(p.len() - 1);
        assert!(parse_npy(&p).is_err());
        assert!(parse_npy(&npy("|O", "()", &[0x80, 3, b'K'])).is_err());
        assert!(parse_npy(&npy("|O", "()", &[b'h', 200])).is_err());
        assert!(parse_npy(&npy("|O", "()", &[0xff])).is_err());
    }
}
