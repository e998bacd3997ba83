//! Shared helpers of the cross-crate integration tests in `tests/tests/`.

use std::path::PathBuf;

/// The shared open data folder (`../shared/data` beside the repository), or `HSI_SHARED_DATA`.
/// Returns `None`, after printing why, when it is absent, so tests can skip with a reason.
pub fn shared_data() -> Option<PathBuf> {
    let dir = match std::env::var_os("HSI_SHARED_DATA") {
        Some(d) => PathBuf::from(d),
        None => PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"),
    };
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIP: shared data folder {} not found (set HSI_SHARED_DATA to point at it)",
            dir.display()
        );
        None
    }
}

pub mod nav_baseline;
