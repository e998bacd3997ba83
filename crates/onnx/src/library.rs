//! Finding and loading the ONNX Runtime shared library (`ort` with `load-dynamic`). Nothing is
//! downloaded at build time; when the library is missing at run time, the project's
//! `scripts/fetch-onnxruntime.sh` (in a source checkout) unpacks it from the `onnxruntime`
//! PyPI wheel into the cache folder searched here. `HSI_NO_FETCH=1` turns that off.

use crate::{OnnxError, Result};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The version `scripts/fetch-onnxruntime.sh` provisions (ort rc.15 speaks API 31).
pub const ORT_VERSION: &str = "1.31.1";

/// The loaded ONNX Runtime. The library is process-wide by nature (one dlopen), so the
/// environment is created once and shared; sessions hold a handle to it.
#[derive(Clone)]
pub struct OrtLibrary {
    pub env: ort::environment::Environment,
    pub path: PathBuf,
}

static LOADED: OnceLock<std::result::Result<OrtLibrary, String>> = OnceLock::new();

fn cache_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os("HSI_CACHE_DIR") {
        return Some(PathBuf::from(d));
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    Some(base.join("hsi"))
}

fn library_in(dir: &Path) -> Option<PathBuf> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| {
                n.starts_with("libonnxruntime.so")
                    || n == "onnxruntime.dll"
                    || n.starts_with("libonnxruntime") && n.ends_with(".dylib")
            })
        })
        .collect();
    found.sort();
    found.pop()
}

/// Where the library is: `ORT_DYLIB_PATH` if set, else the cache folder
/// (`$HSI_CACHE_DIR`, or `$XDG_CACHE_HOME/hsi`, or `~/.cache/hsi`) `/onnxruntime/<version>/`.
pub fn find_onnxruntime() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH") {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(OnnxError(format!(
                "ORT_DYLIB_PATH={} is not a file",
                p.display()
            )))
        };
    }
    let dir = cache_dir().map(|c| c.join("onnxruntime").join(ORT_VERSION));
    match dir.as_deref().and_then(library_in) {
        Some(p) => Ok(p),
        None => Err(OnnxError(format!(
            "ONNX Runtime library not found in {}; run scripts/fetch-onnxruntime.sh (it takes the \
             onnxruntime {ORT_VERSION} wheel from PyPI) or set ORT_DYLIB_PATH",
            dir.map(|d| d.display().to_string())
                .unwrap_or_else(|| "the cache folder (no HOME)".into())
        ))),
    }
}

/// [`find_onnxruntime`], running `scripts/fetch-onnxruntime.sh` of this source tree once
/// when the library is not there yet (unless `HSI_NO_FETCH` is set).
pub fn find_or_fetch_onnxruntime() -> Result<PathBuf> {
    let missing = match find_onnxruntime() {
        Ok(p) => return Ok(p),
        Err(e) => e,
    };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/fetch-onnxruntime.sh");
    if std::env::var_os("HSI_NO_FETCH").is_some()
        || std::env::var_os("ORT_DYLIB_PATH").is_some()
        || !script.is_file()
    {
        return Err(missing);
    }
    eprintln!(
        "hsi: ONNX Runtime not found; provisioning it with {}",
        script.display()
    );
    let status = std::process::Command::new("bash")
        .arg(&script)
        .stdout(std::process::Stdio::null())
        .status()
        .map_err(|e| OnnxError(format!("{}: {e}", script.display())))?;
    if !status.success() {
        return Err(OnnxError(format!(
            "{} failed ({status}); {missing}",
            script.display()
        )));
    }
    find_onnxruntime()
}

impl OrtLibrary {
    /// Loads the library once per process ([`find_or_fetch_onnxruntime`]); later calls return
    /// the same.
    pub fn load() -> Result<OrtLibrary> {
        LOADED
            .get_or_init(|| {
                let path = find_or_fetch_onnxruntime().map_err(|e| e.to_string())?;
                let builder = ort::init_from(&path)
                    .map_err(|e| format!("{}: cannot load ONNX Runtime: {e}", path.display()))?;
                let env = builder
                    .with_name("hsi")
                    .build()
                    .map_err(|e| format!("{}: ONNX Runtime environment: {e}", path.display()))?;
                Ok(OrtLibrary { env, path })
            })
            .clone()
            .map_err(OnnxError)
    }
}
