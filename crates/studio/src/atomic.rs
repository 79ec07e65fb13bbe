//! Files appear whole or not at all: written to a sibling temp file, synced, then renamed.

use anyhow::Context;
use std::io::Write;
use std::path::Path;

/// A sibling temp path for `path` (same directory, so the final rename is atomic).
pub fn temp_path(path: &Path) -> std::path::PathBuf {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    dir.join(format!(".{name}.tmp{}", std::process::id()))
}

/// Write bytes to `path` via a sibling temp file and a rename; the temp file is removed on failure.
pub fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    path.file_name().context("output path has no file name")?;
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)
            .with_context(|| format!("cannot create {}", tmp.display()))?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
