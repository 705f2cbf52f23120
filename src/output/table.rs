//! CSV tables (plain comma-separated, one header line, full precision).

use super::{write_text, OutputError};
use std::path::Path;

/// Writes a CSV with `header` columns; `None` cells are left empty.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<Option<f64>>]) -> Result<(), OutputError> {
    let mut s = header.join(",");
    s.push('\n');
    for row in rows {
        let cells: Vec<String> = row.iter().map(|c| c.map(|v| format!("{v:.15e}")).unwrap_or_default()).collect();
        s += &cells.join(",");
        s.push('\n');
    }
    write_text(path, &s)
}
