//! The one error type of the PETSc bridge. Every `PetscErrorCode` becomes a [`Result`] whose
//! error carries PETSc's own text: the message of the code (`PetscErrorMessage`) and the traceback
//! lines PETSc reports through the error handler restube installs (`PetscPushErrorHandler`).
use super::ffi;
use std::cell::RefCell;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::fmt;

/// An error from PETSc/SLEPc, from a Rust callback (residual, Jacobian), or a solver that did not
/// converge.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A PETSc function returned a nonzero `PetscErrorCode`.
    Petsc {
        code: i32,
        message: String,
        traceback: String,
    },
    /// A Rust callback handed to PETSc (SNES residual or Jacobian) returned an error or panicked;
    /// `rank` is the first rank where it happened. Every rank of the solve reports it.
    Callback { rank: i32, message: String },
    /// A solver stopped without converging (`KSPConvergedReason`/`SNESConvergedReason` < 0).
    NotConverged {
        solver: &'static str,
        reason: String,
        iterations: usize,
    },
    /// A request the bridge refuses before calling PETSc (wrong sizes, bad index, ...).
    Usage(String),
}

/// The bridge's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Petsc {
                code,
                message,
                traceback,
            } => {
                write!(f, "PETSc error {code}: {message}")?;
                if !traceback.is_empty() {
                    write!(f, "\n{traceback}")?;
                }
                Ok(())
            }
            Error::Callback { rank, message } => {
                write!(f, "callback failed on rank {rank}: {message}")
            }
            Error::NotConverged {
                solver,
                reason,
                iterations,
            } => {
                write!(
                    f,
                    "{solver} did not converge: {reason} after {iterations} iterations"
                )
            }
            Error::Usage(m) => write!(f, "PETSc bridge: {m}"),
        }
    }
}

impl std::error::Error for Error {}

thread_local! {
    /// Traceback lines PETSc reported since the last error was taken.
    static TRACEBACK: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Copies a C string PETSc owns (may be null).
pub(crate) fn c_text(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: PETSc hands out NUL-terminated strings that live at least for this call.
        unsafe { CStr::from_ptr(p) }
            .to_string_lossy()
            .trim()
            .to_string()
    }
}

/// PETSc error handler: records one traceback line and passes the code on. Never panics.
pub(crate) unsafe extern "C" fn record_error(
    _comm: ffi::MPI_Comm,
    line: c_int,
    func: *const c_char,
    file: *const c_char,
    code: ffi::PetscErrorCode,
    kind: ffi::PetscErrorType,
    mess: *const c_char,
    _ctx: *mut c_void,
) -> ffi::PetscErrorCode {
    let entry = format!("  {}() at {}:{line}", c_text(func), c_text(file));
    let mess = c_text(mess);
    let _ = TRACEBACK.try_with(|t| {
        if let Ok(mut t) = t.try_borrow_mut() {
            if kind == ffi::PETSC_ERROR_INITIAL {
                t.clear(); // a new error: drop lines of one PETSc recovered from
            }
            if !mess.is_empty() {
                t.push_str(&mess);
                t.push('\n');
            }
            t.push_str(&entry);
            t.push('\n');
        }
    });
    code
}

/// Discards recorded traceback lines (before a call whose failure is handled another way).
pub(crate) fn clear_traceback() {
    TRACEBACK.with(|t| t.borrow_mut().clear());
}

/// Turns a `PetscErrorCode` into a `Result`, with PETSc's message and the recorded traceback.
pub(crate) fn check(code: ffi::PetscErrorCode) -> Result<()> {
    if code == 0 {
        return Ok(());
    }
    let mut text: *const c_char = std::ptr::null();
    // SAFETY: PetscErrorMessage only writes the static message pointer; no PETSc state is needed.
    unsafe { ffi::PetscErrorMessage(code, &mut text, std::ptr::null_mut()) };
    let traceback = TRACEBACK.with(|t| std::mem::take(&mut *t.borrow_mut()));
    Err(Error::Petsc {
        code,
        message: c_text(text),
        traceback: traceback.trim_end().to_string(),
    })
}

/// The code a Rust callback returns to PETSc when the closure failed.
pub(crate) const CALLBACK_FAILED: ffi::PetscErrorCode = ffi::PETSC_ERR_USER as ffi::PetscErrorCode;

/// A solver's outcome: `reason < 0` (PETSc's diverged reasons) is [`Error::NotConverged`];
/// otherwise the reason's name (`text`, from `*GetConvergedReasonString`).
pub(crate) fn converged(
    solver: &'static str,
    reason: i32,
    iterations: usize,
    text: *const c_char,
) -> Result<String> {
    let reason_text = c_text(text);
    if reason < 0 {
        return Err(Error::NotConverged {
            solver,
            reason: reason_text,
            iterations,
        });
    }
    Ok(reason_text)
}
