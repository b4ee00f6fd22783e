//! Writing files so that they are never lost: the content goes to a temporary file in the
//! destination's directory, renamed over the destination only once complete. A failure (a full
//! disk, a killed process) leaves an existing file as it was and no partial file under its
//! name. (The `gpdm` crate has the same function for its saved models; this crate stands
//! alone, so it keeps its own.)

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically ([`PendingFile`]: a temporary file beside it, renamed
/// into place once complete).
///
/// # Errors
/// The I/O error of creating, writing or renaming the temporary file (the directory does not
/// exist or is not writable, the destination is a directory); `path` is then untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut file = PendingFile::new(path)?;
    file.write_all(bytes)?;
    file.commit()
}

/// A file being written: a new hidden temporary file (`.XXXXXX.part`, via `tempfile`: a unique
/// name) in the destination's directory, which [`PendingFile::commit`] flushes to disk and
/// renames over the destination (an atomic replacement on one file system). Dropped without a
/// commit (an error, a panic), it is removed and the destination stays as it was.
///
/// Creating one is also the check that the destination's directory exists and is writable, so a
/// program can make every output pending before it starts any work. A new file gets the
/// permissions of any new file (0666 less the umask); a replaced one keeps its own.
#[derive(Debug)]
pub struct PendingFile {
    path: PathBuf,
    tmp: tempfile::NamedTempFile,
}

impl PendingFile {
    /// A pending replacement of `path`.
    ///
    /// # Errors
    /// The I/O error of creating the temporary file (no such directory, not writable).
    pub fn new(path: &Path) -> std::io::Result<PendingFile> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let mut builder = tempfile::Builder::new();
        builder.prefix(".").suffix(".part");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let tmp = builder.tempfile_in(dir)?;
        if let Ok(meta) = std::fs::metadata(path) {
            if meta.is_file() {
                tmp.as_file().set_permissions(meta.permissions())?;
            }
        }
        Ok(PendingFile {
            path: path.to_path_buf(),
            tmp,
        })
    }

    /// The destination.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `bytes` to the temporary file.
    ///
    /// # Errors
    /// The write's I/O error.
    pub fn write_all(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.tmp.write_all(bytes)
    }

    /// Flushes the temporary file to disk and renames it over the destination.
    ///
    /// # Errors
    /// The I/O error of flushing or renaming (the temporary file is then removed).
    pub fn commit(self) -> std::io::Result<()> {
        self.tmp.as_file().sync_all()?;
        self.tmp.persist(&self.path).map_err(|e| e.error)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pending_file_dropped_without_commit_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        std::fs::write(&path, "old").unwrap();
        let mut p = PendingFile::new(&path).unwrap();
        p.write_all(b"half").unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
        drop(p);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        assert!(PendingFile::new(&dir.path().join("missing/out.csv")).is_err());
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_a_good_one_replaces_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("walk.bvh");
        std::fs::write(&path, "old").unwrap();
        assert!(write_atomic(&dir.path().join("no/such/dir/x.bvh"), b"new").is_err());
        // The destination is a directory: the rename fails and the temporary file goes.
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("keep"), "x").unwrap();
        assert!(write_atomic(&sub, b"new").is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        let mut names: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(
            names,
            ["sub", "walk.bvh"],
            "no temporary file is left behind"
        );
    }
}
