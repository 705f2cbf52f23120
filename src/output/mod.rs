//! The formats restube writes: JSON reports, CSV tables, PNG/SVG figures.

pub mod branch_figures;
pub mod branch_file;
pub mod buckle_report;
pub mod eigen_report;
pub mod fields;
pub mod figures;
pub mod report;
pub mod table;

/// Failure to write an output.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: {source}")]
    Io { path: std::path::PathBuf, source: std::io::Error },
    #[error("cannot draw figure {path}: {message}")]
    Figure { path: std::path::PathBuf, message: String },
}

/// Creates `dir` (and parents).
pub fn ensure_dir(dir: &std::path::Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io { path: dir.into(), source })
}

/// Writes `text` to `path`.
pub fn write_text(path: &std::path::Path, text: &str) -> Result<(), OutputError> {
    std::fs::write(path, text).map_err(|source| OutputError::Io { path: path.into(), source })
}
