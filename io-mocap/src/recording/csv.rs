//! CSV recordings: a header row of column names, then one row of numbers per frame; an optional
//! column naming the sequence of each row.

use std::path::Path;

use super::{Format, ReadOptions, Recording, RecordingError, RecordingKind, file_name};

/// The largest magnitude a CSV value may have. No recording holds numbers beyond it, and
/// squares and products of larger ones overflow in a likelihood (a cell `1e308` would otherwise
/// surface much later as a non-finite objective).
pub const MAX_ABS_VALUE: f64 = 1e15;

/// One CSV file (see [`super::read_recording`]).
pub(super) fn read(path: &Path, opts: &ReadOptions) -> Result<Recording, RecordingError> {
    let bytes = std::fs::read(path).map_err(|source| RecordingError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let invalid = |message: String| RecordingError::Invalid {
        path: path.to_path_buf(),
        message,
    };
    let text = String::from_utf8(bytes).map_err(|e| {
        invalid(format!(
            "not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
    // A byte-order mark (spreadsheet exports write one) is not part of the first name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let at = |line: usize, msg: String| invalid(format!("line {line}: {msg}"));
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (header_line, header) = lines
        .next()
        .ok_or_else(|| invalid("empty CSV file (no header row)".into()))?;
    let all_names: Vec<String> = header
        .split(',')
        .map(|s| s.trim().trim_matches('"').to_string())
        .collect();
    for (i, n) in all_names.iter().enumerate() {
        if n.is_empty() {
            return Err(at(
                header_line,
                format!("header column {} has no name", i + 1),
            ));
        }
        if all_names[..i].contains(n) {
            return Err(at(header_line, format!("header names column `{n}` twice")));
        }
    }
    let seq_col = match &opts.sequence_column {
        Some(s) => Some(all_names.iter().position(|n| n == s).ok_or_else(|| {
            at(
                header_line,
                format!(
                    "no sequence column `{s}` (columns: {})",
                    all_names.join(", ")
                ),
            )
        })?),
        None => None,
    };
    let names: Vec<String> = all_names
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != seq_col)
        .map(|(_, n)| n.clone())
        .collect();
    if names.is_empty() {
        return Err(at(header_line, "no data columns".into()));
    }
    // Rows of each contiguous sequence: (key, rows, first line).
    let mut seqs: Vec<(String, Vec<Vec<f64>>, usize)> = Vec::new();
    let mut skipped: Vec<(String, usize)> = Vec::new();
    for (row_number, (line, l)) in lines.enumerate() {
        let row_number = row_number + 1;
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        if fields.len() != all_names.len() {
            return Err(at(
                line,
                format!(
                    "{} fields, the header has {}",
                    fields.len(),
                    all_names.len()
                ),
            ));
        }
        let key = seq_col.map_or(String::new(), |c| fields[c].trim_matches('"').to_string());
        let mut row = Vec::with_capacity(names.len());
        for (i, f) in fields.iter().enumerate() {
            if Some(i) == seq_col {
                continue;
            }
            let cell = |why: &str| {
                at(
                    line,
                    format!(
                        "data row {row_number}, column `{}`: `{f}` {why}",
                        all_names[i]
                    ),
                )
            };
            let v: f64 = f.parse().map_err(|_| cell("is not a number"))?;
            if !v.is_finite() {
                return Err(cell("is not finite"));
            }
            if v.abs() > MAX_ABS_VALUE {
                return Err(cell(&format!(
                    "is beyond ±{MAX_ABS_VALUE:e}, more than any recording holds"
                )));
            }
            row.push(v);
        }
        // `skip` drops the first rows of every sequence.
        match skipped.iter_mut().find(|(k, _)| *k == key) {
            Some((_, n)) if *n < opts.skip => {
                *n += 1;
                continue;
            }
            Some(_) => {}
            None if opts.skip > 0 => {
                skipped.push((key, 1));
                continue;
            }
            None => {}
        }
        match seqs.last_mut() {
            Some((k, rows, _)) if *k == key => rows.push(row),
            _ => {
                if let Some((_, _, first)) = seqs.iter().find(|(k, _, _)| *k == key) {
                    return Err(at(
                        line,
                        format!(
                            "sequence `{key}` continues here after other sequences (it started at line {first}); \
                             the rows of a sequence must be contiguous"
                        ),
                    ));
                }
                seqs.push((key, vec![row], line));
            }
        }
    }
    if seqs.is_empty() {
        return Err(invalid("no data rows after the header".into()));
    }
    let step = opts.downsample.max(1);
    let base = file_name(path);
    let mut values = Vec::new();
    let mut lengths = Vec::new();
    let mut seq_names = Vec::new();
    for (key, rows, _) in seqs {
        let mut n = 0;
        for row in rows.iter().step_by(step) {
            values.extend_from_slice(row);
            n += 1;
        }
        lengths.push(n);
        seq_names.push(if seq_col.is_some() {
            format!("{base}:{key}")
        } else {
            base.clone()
        });
    }
    Ok(Recording {
        kind: RecordingKind::Csv,
        files: vec![path.to_path_buf()],
        names,
        values,
        sequence_lengths: lengths,
        sequence_names: seq_names,
        frame_time: opts.frame_time * step as f64,
        format: Format::Csv,
        default_split: None,
        glitches: Vec::new(),
        notes: Vec::new(),
    })
}

/// CSV text: the header, then one row per frame (shortest round-trip numbers).
pub(super) fn encode(names: &[String], values: &[f64]) -> Vec<u8> {
    use std::fmt::Write as _;
    let c = names.len();
    let mut s = names.join(",");
    s.push('\n');
    for row in values.chunks(c.max(1)) {
        for (j, v) in row.iter().enumerate() {
            if j > 0 {
                s.push(',');
            }
            let _ = write!(s, "{v}");
        }
        s.push('\n');
    }
    s.into_bytes()
}
