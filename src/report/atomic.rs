//! Files appear whole or not at all: everything is written to a temporary name in the
//! destination folder and renamed into place once complete.
use std::io::Write;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Run `render` on a temporary path next to `path` (same extension, so format
/// detection by extension still works), then rename it into place. The embedded font
/// is registered first ([`super::register_fonts`]), so `render` may draw text.
pub fn render_atomic<E: std::fmt::Display>(
    path: &Path,
    render: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), String> {
    super::register_fonts();
    let tmp = temp_path(path);
    match render(&tmp) {
        Ok(()) => std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display())),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(format!("{}: {e}", path.display()))
        }
    }
}

static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// A fresh temporary path next to `path`, keeping its extension:
/// `.<stem>.partial-<pid>-<n>.<ext>` in the same folder (same file system, so the final
/// rename is atomic; the counter keeps parallel writers apart).
pub fn temp_path(path: &Path) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
    let ext = path
        .extension()
        .and_then(|s| s.to_str())
        .map(|e| format!(".{e}"))
        .unwrap_or_default();
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    path.with_file_name(format!(".{stem}.partial-{}-{n}{ext}", std::process::id()))
}
