//! The `report.md` of the output folder: headings, text, tables, images.

use std::fmt::Write as _;
use std::path::Path;

use crate::plot::format_number;

/// A Markdown document built in order.
#[derive(Clone, Debug, Default)]
pub struct Report {
    text: String,
}

impl Report {
    /// An empty report.
    pub fn new() -> Self {
        Report::default()
    }

    /// A heading of the given level (1 = `#`).
    pub fn heading(&mut self, level: usize, title: &str) -> &mut Self {
        let _ = writeln!(self.text, "{} {title}\n", "#".repeat(level.clamp(1, 6)));
        self
    }

    /// A paragraph (any Markdown).
    pub fn paragraph(&mut self, text: &str) -> &mut Self {
        let _ = writeln!(self.text, "{}\n", text.trim_end());
        self
    }

    /// A bullet list.
    pub fn bullets<S: AsRef<str>>(&mut self, items: &[S]) -> &mut Self {
        for item in items {
            let _ = writeln!(self.text, "- {}", item.as_ref());
        }
        self.text.push('\n');
        self
    }

    /// A table; `|` in cells is escaped.
    pub fn table<S: AsRef<str>>(&mut self, header: &[S], rows: &[Vec<String>]) -> &mut Self {
        let esc = |s: &str| s.replace('|', "\\|");
        let head: Vec<String> = header.iter().map(|h| esc(h.as_ref())).collect();
        let _ = writeln!(self.text, "| {} |", head.join(" | "));
        let _ = writeln!(self.text, "|{}", "---|".repeat(head.len()));
        for r in rows {
            let cells: Vec<String> = r.iter().map(|c| esc(c)).collect();
            let _ = writeln!(self.text, "| {} |", cells.join(" | "));
        }
        self.text.push('\n');
        self
    }

    /// An image (path relative to the report).
    pub fn image(&mut self, alt: &str, path: &str) -> &mut Self {
        let _ = writeln!(self.text, "![{alt}]({path})\n");
        self
    }

    /// Appends another report's text.
    pub fn append(&mut self, other: &Report) -> &mut Self {
        self.text.push_str(&other.text);
        self
    }

    /// The Markdown text.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Writes the report to `path`.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        std::fs::write(path, &self.text).map_err(|e| format!("writing {}: {e}", path.display()))
    }
}

/// Rows of a Markdown table for a square matrix: each row starts with its label in bold,
/// followed by the entries as [`format_number`] writes them.
pub fn labelled_matrix_rows<S: AsRef<str>>(m: &[Vec<f64>], labels: &[S]) -> Vec<Vec<String>> {
    m.iter()
        .zip(labels)
        .map(|(row, label)| {
            let mut cells = vec![format!("**{}**", label.as_ref())];
            cells.extend(row.iter().map(|v| format_number(*v)));
            cells
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_have_a_separator_row_and_escaped_pipes() {
        let mut r = Report::new();
        r.heading(2, "T")
            .table(&["a", "b"], &[vec!["1|2".into(), "3".into()]]);
        assert_eq!(
            r.as_str(),
            "## T\n\n| a | b |\n|---|---|\n| 1\\|2 | 3 |\n\n"
        );
    }
}
