//! Temporary files removed when dropped: a tool's second pass over a stream that came on
//! standard input, and the spill files of [`crate::spill`]. Apart from [`crate::cli`] so
//! that spill files need no part of the tools' main.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A temporary file in the system's temporary directory, removed when dropped (a tool's
/// second pass over a stream that came on standard input).
pub struct TempFile {
    path: PathBuf,
}

impl TempFile {
    /// Create `<tmp>/<prefix>-<pid>-<nanos>.ndjson` and a buffered writer on it.
    pub fn create(prefix: &str) -> Result<(TempFile, BufWriter<File>)> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let path = std::env::temp_dir().join(format!("{prefix}-{}-{nanos}.ndjson", std::process::id()));
        let f = File::create(&path).map_err(|e| Error::io(path.display().to_string(), &e))?;
        Ok((TempFile { path }, BufWriter::with_capacity(1 << 16, f)))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
