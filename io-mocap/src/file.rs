//! Writing files so that they are never lost: the content goes to a temporary file in the
//! destination's directory, renamed over the destination only once complete. A failure (a full
//! disk, a killed process) leaves an existing file as it was and no partial file under its
//! name. (The `gpdm` crate has the same function for its saved models; this crate stands
//! alone, so it keeps its own.)

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: to a new hidden temporary file (`.XXXXXX.part`, via
/// `tempfile`: a unique name, removed again if anything fails) in the same directory, flushed
/// to disk, then renamed into place (an atomic replacement on one file system). A new file
/// gets the permissions of any new file (0666 less the umask); a replaced one keeps its own.
///
/// # Errors
/// The I/O error of creating, writing or renaming the temporary file (the directory does not
/// exist or is not writable, the destination is a directory); `path` is then untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = temporary_beside(path)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// A new temporary file in `path`'s directory that will replace `path` (with its permissions if
/// it exists): creating it is also the check that the directory exists and is writable.
///
/// # Errors
/// The I/O error of creating it.
pub fn temporary_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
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
    Ok(tmp)
}

#[cfg(test)]
mod tests {
    use super::*;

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
