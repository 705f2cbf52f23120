//! The errors of restube's commands and the exit codes they map to (`main.rs` prints them,
//! [`crate::cli`] and the drivers return them).

use crate::model::ModelError;
use crate::output::OutputError;
use crate::scene::SceneError;
use crate::stability::mode::ModeError;
use crate::stability::ThresholdError;

/// Any failure of a command, with the exit code it maps to.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Threshold(#[from] ThresholdError),
    #[error(transparent)]
    Mode(#[from] ModeError),
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The command ran but some wavenumbers failed: `output` is still printed (exit code 1).
    #[error("{failures} wavenumber(s) could not be computed; their reasons are in the output")]
    Incomplete { output: String, failures: usize },
    #[error(transparent)]
    Eigen(crate::eigen::EigenError),
    #[error(transparent)]
    Continuation(crate::continuation::ContinuationError),
    /// The command ran but missed the accuracy asked, or a part of it run as a child process
    /// (the post-buckling runs of `restube run`) failed: `output` is still printed (exit code 1).
    #[error("{message}")]
    Missed { output: String, message: String },
    #[error(transparent)]
    Plan(crate::plan::PlanError),
    /// A failure another MPI rank reports: this rank exits with the code and prints nothing.
    #[error("")]
    Quiet(u8),
    /// On rank 0: the failure of another rank (its message and exit code), printed once.
    #[error("rank {rank}: {message}")]
    OtherRank {
        rank: i32,
        message: String,
        code: u8,
    },
}

impl From<crate::eigen::EigenError> for AppError {
    fn from(e: crate::eigen::EigenError) -> Self {
        if e.is_input() {
            AppError::Input(e.to_string())
        } else {
            AppError::Eigen(e)
        }
    }
}

impl From<crate::continuation::ContinuationError> for AppError {
    fn from(e: crate::continuation::ContinuationError) -> Self {
        if e.is_input() {
            AppError::Input(e.to_string())
        } else {
            AppError::Continuation(e)
        }
    }
}

impl From<crate::plan::PlanError> for AppError {
    fn from(e: crate::plan::PlanError) -> Self {
        match e {
            crate::plan::PlanError::Eigen(e) => e.into(),
            e if e.is_input() => AppError::Input(e.to_string()),
            e => AppError::Plan(e),
        }
    }
}

impl From<ModelError> for AppError {
    fn from(e: ModelError) -> Self {
        AppError::Input(e.to_string())
    }
}

impl From<SceneError> for AppError {
    fn from(e: SceneError) -> Self {
        AppError::Input(e.to_string())
    }
}

impl AppError {
    /// 2 for bad input (as clap does for bad flags) or an output directory that cannot be
    /// written (checked before the work), 1 for a failed computation or write.
    pub fn exit_code(&self) -> u8 {
        match self {
            AppError::Input(_) | AppError::Output(OutputError::Unusable { .. }) => 2,
            AppError::Quiet(code) | AppError::OtherRank { code, .. } => *code,
            _ => 1,
        }
    }
}

/// The exit codes of every command, for `--help` and the README.
pub const EXIT_CODES: &str = "Exit codes:
  0  success
  1  the computation failed, in part or whole (e.g. a wall too stiff to integrate at some m):
     everything that was computed is still printed and written, and the failures are named
  2  bad input (flags, scene file, expression, limits) or an --out that cannot be written;
     one message on stderr, nothing computed
Under mpirun every rank exits with the same code, and rank 0 prints the one message.";

/// `Ok(output)`, or `Incomplete` when some wavenumbers failed.
pub fn complete_or(output: String, failures: usize) -> Result<String, AppError> {
    if failures == 0 {
        Ok(output)
    } else {
        Err(AppError::Incomplete { output, failures })
    }
}
