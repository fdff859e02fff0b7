//! Output files written whole or not at all.
//!
//! An [`AtomicFile`] is opened before the long work (so a missing directory
//! or a read-only one fails at once), written into a temporary file beside
//! the target (`.NAME.XXXXXX.tmp`, same directory, so the rename cannot cross
//! file systems), and only [`AtomicFile::commit`] moves it over the target:
//! flushed, fsynced, renamed, the directory fsynced. A run that fails late,
//! or is stopped by SIGINT/SIGTERM (the temporary file is registered with
//! [`crate::cleanup`]), leaves the old file as it was and no temporary file.
//! The new file takes the old one's permissions, or 0644.
//!
//! Sweeps are the exception: they append row by row so that a killed sweep
//! resumes ([`crate::sweep`]), and lock their output instead.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use tempfile::NamedTempFile;

use crate::cleanup::PathGuard;
use crate::error::{Result, TrimerError};

/// The directory a file goes into ("." for a bare file name).
pub fn dir_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// A file being written; the target changes only at [`AtomicFile::commit`].
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    // field order: the temporary file is removed before it is unregistered
    writer: BufWriter<NamedTempFile>,
    _guard: PathGuard,
}

impl AtomicFile {
    /// Checks that the target's directory exists and is writable, and that
    /// the target is not a directory, by creating the temporary file.
    pub fn create(path: impl AsRef<Path>) -> Result<AtomicFile> {
        let path = path.as_ref().to_path_buf();
        let dir = dir_of(&path);
        if !dir.is_dir() {
            return Err(TrimerError::invalid("out", path.display(), format!("the directory {} does not exist (create it first)", dir.display())));
        }
        if path.is_dir() {
            return Err(TrimerError::invalid("out", path.display(), "is a directory; give a file name"));
        }
        let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let tmp = tempfile::Builder::new().prefix(&format!(".{name}.")).suffix(".tmp").tempfile_in(dir).map_err(|e| TrimerError::io(&path, e))?;
        let guard = PathGuard::new(tmp.path());
        Ok(AtomicFile { path, writer: BufWriter::new(tmp), _guard: guard })
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where to write the content (buffered).
    pub fn writer(&mut self) -> &mut dyn Write {
        &mut self.writer
    }

    /// Makes the written content the target file, durably.
    pub fn commit(self) -> Result<()> {
        use std::os::unix::fs::PermissionsExt;
        let AtomicFile { path, writer, _guard } = self;
        let io = |e| TrimerError::io(&path, e);
        let tmp = writer.into_inner().map_err(|e| io(e.into_error()))?;
        let mode = std::fs::metadata(&path).map(|m| m.permissions().mode() & 0o7777).unwrap_or(0o644);
        tmp.as_file().set_permissions(std::fs::Permissions::from_mode(mode)).map_err(io)?;
        tmp.as_file().sync_all().map_err(io)?;
        tmp.persist(&path).map_err(|e| io(e.error))?;
        let dir = dir_of(&path);
        File::open(dir).and_then(|d| d.sync_all()).map_err(|e| TrimerError::io(dir, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_changes_only_on_commit() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("out.csv");
        std::fs::write(&p, "old\n").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        f.writer().write_all(b"new\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old\n");
        drop(f); // a failed run
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "old\n");
        assert_eq!(std::fs::read_dir(t.path()).unwrap().count(), 1, "no temporary file is left");
        let mut f = AtomicFile::create(&p).unwrap();
        f.writer().write_all(b"new\n").unwrap();
        f.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new\n");
        assert_eq!(std::fs::read_dir(t.path()).unwrap().count(), 1);
        assert!(AtomicFile::create(t.path().join("missing/out.csv")).is_err());
    }
}
