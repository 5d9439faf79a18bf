//! Helpers of the unit tests: the shared data folder and temporary directories.

use std::path::{Path, PathBuf};

/// `$ORIENT_SHARED_DATA/<rel>` or `$CARGO_MANIFEST_DIR/../../shared/data/<rel>`; `None` (after
/// printing that the test skipped) if absent, unless `ORIENT_REQUIRE_SHARED_DATA=1`, then a
/// panic.
pub(crate) fn shared_file(rel: &str) -> Option<PathBuf> {
    let data = std::env::var_os("ORIENT_SHARED_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let path = data.join(rel);
    if path.is_file() {
        return Some(path);
    }
    if std::env::var("ORIENT_REQUIRE_SHARED_DATA").is_ok_and(|v| v == "1") {
        panic!(
            "{} not found and ORIENT_REQUIRE_SHARED_DATA=1",
            path.display()
        );
    }
    eprintln!("skipped: {} not found", path.display());
    None
}

/// A fresh, empty directory under the system temporary directory.
pub(crate) fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("orient-io-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `files` (name → content) into a fresh temporary directory and returns it.
pub(crate) fn temp_files(name: &str, files: &[(&str, &str)]) -> PathBuf {
    let dir = temp_dir(name);
    for (file, content) in files {
        let path = dir.join(file);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(path, content).unwrap();
    }
    dir
}
