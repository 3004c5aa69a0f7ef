//! Writing report files: always atomically (temporary file, then rename), so an interrupted
//! run leaves no half-written file.

use anyhow::Context;
use spikelane_datasets::DataError;
use std::path::Path;

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    write_bytes(path, text.as_bytes())
}

/// Writes `bytes` to `path` atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    spikelane_datasets::io::write_atomic::<DataError>(path, |w| {
        w.write_all(bytes).map_err(|e| DataError::io(path, e))
    })
    .with_context(|| format!("writing {}", path.display()))
}
