//! The formats restube writes: JSON reports, CSV tables, PNG/SVG figures.

pub mod branch_figures;
pub mod branch_file;
pub mod buckle_report;
pub mod eigen_report;
pub mod fe_validation;
pub mod fields;
pub mod figures;
pub mod plan_report;
pub mod profiles;
pub mod progress;
pub mod report;
pub mod table;
pub mod trade;

/// Failure to write an output.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    /// The output directory cannot be created or written (checked before the work starts).
    #[error("cannot write to the output directory {path}: {source} (choose another --out)")]
    Unusable {
        path: std::path::PathBuf,
        source: std::io::Error,
    },
    #[error("cannot draw figure {path}: {message}")]
    Figure {
        path: std::path::PathBuf,
        message: String,
    },
}

/// Creates `dir` (and parents).
pub fn ensure_dir(dir: &std::path::Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io {
        path: dir.into(),
        source,
    })
}

/// Checks, before any work, that `dir` can take the outputs: creates it (and its parents) and
/// writes and removes a probe file, so that an unwritable `--out` (a read-only place, an existing
/// file, `/proc/...`) fails in a second instead of after the computation. Serial commands call it
/// directly; MPI commands through [`crate::cli::prepare_output`], which agrees on it over the ranks.
pub fn check_output_dir(dir: &std::path::Path) -> Result<(), OutputError> {
    let unusable = |source: std::io::Error| OutputError::Unusable {
        path: dir.into(),
        source,
    };
    if dir.exists() && !dir.is_dir() {
        return Err(unusable(std::io::Error::other(
            "it exists and is not a directory",
        )));
    }
    std::fs::create_dir_all(dir).map_err(unusable)?;
    let probe = dir.join(format!(".restube-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"restube").map_err(unusable)?;
    std::fs::remove_file(&probe).map_err(unusable)
}

/// Writes `text` to `path`.
pub fn write_text(path: &std::path::Path, text: &str) -> Result<(), OutputError> {
    std::fs::write(path, text).map_err(|source| OutputError::Io {
        path: path.into(),
        source,
    })
}
