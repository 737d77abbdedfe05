//! Shared helpers of the fuzz targets: a scratch folder and the fixed companion files.
#![deny(missing_docs)]

use std::path::PathBuf;

/// A per-process scratch folder (in /dev/shm where there is one: no disk I/O per input).
pub fn scratch() -> PathBuf {
    let base = if std::path::Path::new("/dev/shm").is_dir() {
        PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    let d = base.join(format!("soe-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    d
}

/// Writes `bytes` to `name` in the scratch folder and returns its path.
pub fn put(name: &str, bytes: &[u8]) -> PathBuf {
    let p = scratch().join(name);
    let _ = std::fs::write(&p, bytes);
    p
}
