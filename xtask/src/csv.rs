//! Writing numbers as CSV (comma-separated, header row, `.` decimal point, full precision).

use std::fmt::Write as _;
use std::path::Path;

/// A table to be written as CSV.
#[derive(Clone, Debug, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

/// Quotes a cell if it holds a comma, a quote or a line break (RFC 4180).
fn quote(cell: &str) -> String {
    if cell.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", cell.replace('"', "\"\""))
    } else {
        cell.to_string()
    }
}

impl Table {
    /// An empty table with these column names.
    pub fn new<S: AsRef<str>>(header: &[S]) -> Self {
        Table {
            header: header.iter().map(|s| s.as_ref().to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row of text cells.
    pub fn row<S: ToString>(&mut self, cells: &[S]) -> &mut Self {
        self.rows
            .push(cells.iter().map(ToString::to_string).collect());
        self
    }

    /// Appends a row whose first cell is a label and the rest numbers.
    pub fn labelled(&mut self, label: &str, values: &[f64]) -> &mut Self {
        let mut cells = vec![label.to_string()];
        cells.extend(values.iter().map(|v| format!("{v}")));
        self.rows.push(cells);
        self
    }

    /// A table whose columns are the given named series (padded with empty cells).
    pub fn from_columns(names: &[&str], columns: &[&[f64]]) -> Self {
        let mut t = Table::new(names);
        let n = columns.iter().map(|c| c.len()).max().unwrap_or(0);
        for i in 0..n {
            let cells: Vec<String> = columns
                .iter()
                .map(|c| c.get(i).map(|v| format!("{v}")).unwrap_or_default())
                .collect();
            t.rows.push(cells);
        }
        t
    }

    /// The CSV text.
    pub fn to_csv(&self) -> String {
        let mut out = String::new();
        let line = |cells: &[String]| cells.iter().map(|c| quote(c)).collect::<Vec<_>>().join(",");
        let _ = writeln!(out, "{}", line(&self.header));
        for r in &self.rows {
            let _ = writeln!(out, "{}", line(r));
        }
        out
    }

    /// Writes the CSV text to `path`.
    pub fn write(&self, path: &Path) -> Result<(), String> {
        std::fs::write(path, self.to_csv()).map_err(|e| format!("writing {}: {e}", path.display()))
    }
}

/// A square matrix with row and column labels (first column: the row label).
pub fn matrix_table(corner: &str, labels: &[String], values: &[f64]) -> Table {
    let n = labels.len();
    let mut header = vec![corner.to_string()];
    header.extend(labels.iter().cloned());
    let mut t = Table::new(&header);
    for (i, label) in labels.iter().enumerate() {
        t.labelled(label, &values[i * n..(i + 1) * n]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_with_commas_and_quotes_are_quoted() {
        let mut t = Table::new(&["a", "b,c"]);
        t.row(&["x\"y", "1"]);
        assert_eq!(t.to_csv(), "a,\"b,c\"\n\"x\"\"y\",1\n");
    }

    #[test]
    fn numbers_round_trip_at_full_precision() {
        let v = [0.1 + 0.2, 1.0 / 3.0, -2.5e-300];
        let t = Table::from_columns(&["v"], &[&v]);
        let parsed: Vec<f64> = t
            .to_csv()
            .lines()
            .skip(1)
            .map(|l| l.parse().unwrap())
            .collect();
        assert_eq!(parsed, v);
    }

    #[test]
    fn ragged_columns_are_padded() {
        let t = Table::from_columns(&["a", "b"], &[&[1.0, 2.0], &[3.0]]);
        assert_eq!(t.to_csv(), "a,b\n1,3\n2,\n");
    }

    #[test]
    fn matrix_rows_carry_their_labels() {
        let labels = vec!["u".to_string(), "l".to_string()];
        let t = matrix_table("from\\to", &labels, &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(t.to_csv(), "from\\to,u,l\nu,1,2\nl,3,4\n");
    }
}
