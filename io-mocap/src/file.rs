//! Writing files so that they are never lost: the content goes to a temporary file in the
//! destination's directory, renamed over the destination only once complete
//! (`atomic_write_file`, which also keeps a replaced file's permissions and owner and syncs the
//! directory). A failure (a full disk, a killed process) leaves an existing file as it was and no
//! partial file under its name.

use std::io::Write;
use std::path::{Path, PathBuf};

use atomic_write_file::AtomicWriteFile;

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

/// A file being written: a temporary file in the destination's directory, which
/// [`PendingFile::commit`] flushes to disk and renames over the destination (an atomic
/// replacement on one file system). Dropped without a commit (an error, a panic), it is removed
/// and the destination stays as it was.
///
/// Creating one is also the check that the destination's directory exists and is writable, so a
/// program can make every output pending before it starts any work.
#[derive(Debug)]
pub struct PendingFile {
    path: PathBuf,
    file: AtomicWriteFile,
}

impl PendingFile {
    /// A pending replacement of `path`.
    ///
    /// # Errors
    /// The I/O error of creating the temporary file (no such directory, not writable), or
    /// `IsADirectory` when `path` is a directory.
    pub fn new(path: &Path) -> std::io::Result<PendingFile> {
        // A directory cannot be replaced: refused before a temporary file exists (a rename that
        // fails at commit would leave the temporary file behind).
        if path.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory",
            ));
        }
        Ok(PendingFile {
            path: path.to_path_buf(),
            file: AtomicWriteFile::open(path)?,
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
        self.file.write_all(bytes)
    }

    /// Flushes the temporary file to disk and renames it over the destination.
    ///
    /// # Errors
    /// The I/O error of flushing or renaming (the temporary file is then removed).
    pub fn commit(self) -> std::io::Result<()> {
        self.file.commit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("io-mocap-file-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_pending_file_dropped_without_commit_leaves_nothing() {
        let dir = scratch("drop");
        let path = dir.join("out.csv");
        std::fs::write(&path, "old").unwrap();
        let mut p = PendingFile::new(&path).unwrap();
        p.write_all(b"half").unwrap();
        drop(p);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(listing(&dir), ["out.csv"]);
        assert!(PendingFile::new(&dir.join("missing/out.csv")).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_a_good_one_replaces_it() {
        let dir = scratch("replace");
        let path = dir.join("walk.bvh");
        std::fs::write(&path, "old").unwrap();
        assert!(write_atomic(&dir.join("no/such/dir/x.bvh"), b"new").is_err());
        // The destination is a directory: refused, no temporary file is made.
        let sub = dir.join("sub");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("keep"), "x").unwrap();
        assert!(write_atomic(&sub, b"new").is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        assert_eq!(
            listing(&dir),
            ["sub", "walk.bvh"],
            "no temporary file is left"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
