//! Writing files so that they are never lost: the whole content goes to a temporary file in
//! the destination's directory, which is renamed over the destination only once it is
//! complete. A failure (a full disk, a killed process) leaves an existing file as it was and no
//! partial file under its name.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: to a new hidden temporary file (`.XXXXXX.part`) in the same
/// directory (`tempfile`: a unique name, removed again if anything fails), flushed to disk,
/// then renamed into place (an atomic replacement on one file system). A new file gets the
/// permissions of any new file (0666 less the umask); a replaced one keeps its own.
///
/// # Errors
/// The I/O error of creating, writing or renaming the temporary file (for example when the
/// directory does not exist or is not writable); `path` is then untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".").suffix(".part");
    // A new file gets the usual permissions (0666 less the umask), not tempfile's private 0600.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(dir)?;
    // A file that is replaced keeps its permissions.
    if let Ok(meta) = std::fs::metadata(path) {
        if meta.is_file() {
            tmp.as_file().set_permissions(meta.permissions())?;
        }
    }
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_old_file_and_a_good_one_replaces_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("model.json");
        std::fs::write(&path, "old").unwrap();
        // A destination in a directory that does not exist fails before anything is written.
        assert!(write_atomic(&dir.path().join("no/such/dir/x.json"), b"new").is_err());
        // A destination that is a directory: the rename fails, the temporary file is removed.
        assert!(write_atomic(dir.path(), b"new").is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        write_atomic(&path, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "no temporary file is left behind");
    }
}
