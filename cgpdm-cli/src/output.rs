//! Outputs that are never lost: every output path of a command is checked, and made a pending
//! temporary file beside its destination ([`io_mocap::file::PendingFile`]), before any work;
//! the files are written only when all of them are ready, each renamed into place. An error at
//! any point leaves every existing file as it was.

use std::path::{Path, PathBuf};

use io_mocap::file::PendingFile;

use crate::CliError;

/// One output of a command, checked and pending.
pub struct Output {
    option: &'static str,
    file: PendingFile,
}

/// True when `a` and `b` name the same file (the same canonical path where both exist).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

impl Output {
    /// Checks the output of `option` at `path`: not a directory, not one of `inputs`, in a
    /// directory that exists and is writable (a temporary file is created there now).
    pub fn prepare(
        option: &'static str,
        path: &Path,
        inputs: &[PathBuf],
    ) -> Result<Output, CliError> {
        let bad = |why: String| CliError::new(format!("{option} {}: {why}", path.display()));
        if path.is_dir() {
            return Err(bad("is a directory".into()));
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !dir.is_dir() {
                return Err(bad(format!("directory {} does not exist", dir.display())));
            }
        }
        if let Some(r) = inputs.iter().find(|r| same_file(r, path)) {
            return Err(bad(format!(
                "that is one of the inputs ({}); it would be overwritten",
                r.display()
            )));
        }
        let file = PendingFile::new(path).map_err(|e| bad(format!("cannot write: {e}")))?;
        Ok(Output { option, file })
    }

    /// The destination.
    pub fn path(&self) -> &Path {
        self.file.path()
    }

    /// Checks that no two outputs name the same file.
    pub fn distinct(outputs: &[&Output]) -> Result<(), CliError> {
        for (i, a) in outputs.iter().enumerate() {
            if let Some(b) = outputs[..i].iter().find(|b| same_file(a.path(), b.path())) {
                return Err(CliError::new(format!(
                    "{} and {} both name {}",
                    b.option,
                    a.option,
                    a.path().display()
                )));
            }
        }
        Ok(())
    }

    /// Writes every output's bytes to its temporary file, then renames each into place.
    pub fn commit_all(outputs: Vec<(Output, Vec<u8>)>) -> Result<(), CliError> {
        let mut ready = Vec::with_capacity(outputs.len());
        for (mut out, bytes) in outputs {
            out.file.write_all(&bytes).map_err(|e| out.error(&e))?;
            ready.push(out);
        }
        for out in ready {
            let path = out.path().display().to_string();
            out.file
                .commit()
                .map_err(|e| CliError::new(format!("{path}: cannot write: {e}")))?;
        }
        Ok(())
    }

    fn error(&self, e: &std::io::Error) -> CliError {
        CliError::new(format!("{}: cannot write: {e}", self.path().display()))
    }
}

/// The format of a table written with `-o` (`evaluate`, `stability`), from its extension.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Table {
    /// `.csv`: one row per entry.
    Csv,
    /// `.json`.
    Json,
}

/// The table format of `path`'s extension (case-insensitive), or an error naming `-o`.
pub fn output_format(path: &Path) -> Result<Table, CliError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("csv") => Ok(Table::Csv),
        Some("json") => Ok(Table::Json),
        _ => Err(CliError::new(format!(
            "-o {}: the table must end in .csv or .json",
            path.display()
        ))),
    }
}
