//! CSV tables (plain comma-separated, one header line, full precision).
//!
//! Cells are real numbers (shortest round-trip form, `2.5133628987` or `1e-7`), integers (`40`),
//! or one of two markers: `none` (no threshold below alpha_max: stable that far) and `failed` (the
//! computation failed; the reason is in the JSON beside the CSV). Read with e.g.
//! `pandas.read_csv(path, na_values=["none", "failed"])`.

use super::{write_text, OutputError};
use std::path::Path;

/// One CSV cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Cell {
    Real(f64),
    Int(i64),
    /// No threshold below alpha_max (the tube is stable that far).
    None,
    /// The computation failed.
    Failed,
    /// An infinite integer (the critical m of a scan whose critical mode is m -> infinity).
    Inf,
}

impl Cell {
    /// A threshold: the number, or `none` / `failed`.
    pub fn threshold(alpha: Option<f64>, failed: bool) -> Cell {
        match (alpha, failed) {
            (Some(a), _) => Cell::Real(a),
            (None, true) => Cell::Failed,
            (None, false) => Cell::None,
        }
    }

    /// The cell as CSV text.
    pub fn text(&self) -> String {
        match self {
            // Rust's shortest round-trip form; non-finite values are never written.
            Cell::Real(v) if v.is_finite() => format!("{v:?}"),
            Cell::Real(_) => "failed".into(),
            Cell::Int(i) => i.to_string(),
            Cell::None => "none".into(),
            Cell::Failed => "failed".into(),
            Cell::Inf => "inf".into(),
        }
    }
}

/// Writes a CSV with `header` columns.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<Cell>]) -> Result<(), OutputError> {
    let mut s = header.join(",");
    s.push('\n');
    for row in rows {
        let cells: Vec<String> = row.iter().map(Cell::text).collect();
        s += &cells.join(",");
        s.push('\n');
    }
    write_text(path, &s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_reals_and_markers_are_distinct() {
        let dir = std::env::temp_dir().join(format!("restube-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("t.csv");
        let rows = vec![vec![
            Cell::Real(2.5),
            Cell::Int(40),
            Cell::threshold(None, false),
            Cell::threshold(None, true),
            Cell::Real(1e-7),
        ]];
        write_csv(&f, &["a", "b", "c", "d", "e"], &rows).unwrap();
        assert_eq!(
            std::fs::read_to_string(&f).unwrap(),
            "a,b,c,d,e\n2.5,40,none,failed,1e-7\n"
        );
    }
}
