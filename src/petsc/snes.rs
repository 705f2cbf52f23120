//! [`Snes`]: PETSc's Newton solver (`SNES`) with the residual and the Jacobian as Rust closures.
//!
//! The closures run inside PETSc's callbacks. A panic is caught there (it never crosses the C
//! boundary); an `Err` or a panic on any rank makes every rank's callback return an error code,
//! decided collectively, so `SNESSolve` stops on all ranks together and [`Snes::solve`] returns
//! the same [`Error::Callback`] everywhere: no abort, no hang.
use super::block_preconditioner::BlockPreconditioner;
use super::context::Petsc;
use super::error::{check, clear_traceback, converged, Error, Result, CALLBACK_FAILED};
use super::ffi;
use super::linear_solver::{configure_direct, cstring, Factor};
use super::matrix::Matrix;
use super::vector::Vector;
use super::Int;
use std::ffi::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// What a residual or Jacobian closure returns: any error type (its `Display` text is reported).
pub type CallbackResult = std::result::Result<(), Box<dyn std::error::Error + Send + Sync>>;
/// `F(x)`: reads `x`, writes the residual (zeroed before the call, assembled after).
type Residual<'a> = Box<dyn FnMut(&Vector, &mut Vector) -> CallbackResult + 'a>;
/// `J(x)`: reads `x`, adds/sets the Jacobian (zeroed before the call, assembled after).
type Jacobian<'a> = Box<dyn FnMut(&Vector, &mut Matrix) -> CallbackResult + 'a>;

/// What the callbacks need; boxed so PETSc can hold a stable pointer to it.
struct Callbacks<'a> {
    petsc: Petsc,
    residual: Residual<'a>,
    jacobian: Jacobian<'a>,
    /// The agreed error of a failed callback, taken by `solve`.
    error: Option<Error>,
    /// `P(x)`, the preconditioning matrix (Pmat) when it is not the Jacobian (Amat).
    preconditioner: Option<Jacobian<'a>>,
}

/// How a converged solve went.
#[derive(Clone, Debug, PartialEq)]
pub struct SnesReport {
    pub iterations: usize,
    /// Linear (KSP) iterations summed over the Newton steps (a direct solve counts 1 each).
    pub linear_iterations: usize,
    /// `||F||` at the start and after each Newton step.
    pub residual_norms: Vec<f64>,
    pub reason: String,
}

/// Solves `F(x) = 0` by Newton's method with line search (PETSc's `newtonls` unless changed).
/// The closures may call collective operations (e.g. [`super::Scatter::gather`]), but must then
/// reach them on every rank: return an error only after the last collective call. A parameter
/// that changes between solves (a load step) is best captured as a `&Cell`.
pub struct Snes<'a> {
    raw: ffi::SNES,
    callbacks: Box<Callbacks<'a>>,
    history: Vec<f64>,
    history_its: Vec<Int>,
    residual_vec: Vector,
    jacobian: Matrix,
    configured: bool,
    /// Fields for a fieldsplit preconditioner, attached after the options.
    block: Option<BlockPreconditioner>,
}

const HISTORY: usize = 1000;

impl<'a> Snes<'a> {
    /// A Newton solver whose residual lives in vectors like `residual_template` and whose
    /// Jacobian is assembled into `jacobian` (preallocated). PETSc's options are applied at the
    /// first solve, after restube's defaults.
    pub fn new(
        residual_template: &Vector,
        jacobian: Matrix,
        residual: impl FnMut(&Vector, &mut Vector) -> CallbackResult + 'a,
        jacobian_fn: impl FnMut(&Vector, &mut Matrix) -> CallbackResult + 'a,
    ) -> Result<Snes<'a>> {
        let petsc = residual_template.petsc().clone();
        let r = residual_template.duplicate()?;
        let mut raw = std::ptr::null_mut();
        // SAFETY: valid communicator and out-pointer; the SNES is owned by `Snes` below.
        check(unsafe { ffi::SNESCreate(petsc.raw_comm(), &mut raw) })?;
        let callbacks = Box::new(Callbacks {
            petsc,
            residual: Box::new(residual),
            jacobian: Box::new(jacobian_fn),
            error: None,
            preconditioner: None,
        });
        let mut s = Snes {
            raw,
            callbacks,
            history: vec![0.0; HISTORY],
            history_its: vec![0; HISTORY],
            residual_vec: r,
            jacobian,
            configured: false,
            block: None,
        };
        let ctx = &mut *s.callbacks as *mut Callbacks as *mut c_void;
        // SAFETY: `ctx` points into a Box that lives as long as the SNES; the trampolines match
        // PETSc's callback signatures; the history buffers outlive the SNES too.
        check(unsafe {
            ffi::SNESSetFunction(s.raw, s.residual_vec.raw, Some(residual_trampoline), ctx)
        })?;
        check(unsafe {
            ffi::SNESSetJacobian(
                s.raw,
                s.jacobian.raw,
                s.jacobian.raw,
                Some(jacobian_trampoline),
                ctx,
            )
        })?;
        check(unsafe {
            ffi::SNESSetConvergenceHistory(
                s.raw,
                s.history.as_mut_ptr(),
                s.history_its.as_mut_ptr(),
                HISTORY as Int,
                ffi::PETSC_TRUE,
            )
        })?;
        Ok(s)
    }

    /// The Jacobian matrix, as last assembled (e.g. at the converged state, for its inertia).
    pub fn jacobian(&self) -> &Matrix {
        &self.jacobian
    }

    /// The Jacobian matrix, to assemble into it outside a solve (e.g. at the converged state,
    /// before [`Snes::linear_solve`]).
    pub fn jacobian_mut(&mut self) -> &mut Matrix {
        &mut self.jacobian
    }

    /// Solves `J x = b` with the solver's own linear solver (KSP/PC, e.g. its MUMPS factor) and
    /// the Jacobian matrix as it now holds (refactored if its values changed since the last
    /// factorisation). PETSc's options are applied first if no solve has run yet. Collective.
    pub fn linear_solve(&mut self, b: &Vector, x: &mut Vector) -> Result<()> {
        self.configure()?;
        let mut ksp = std::ptr::null_mut();
        let (mut reason, mut its) = (0, 0);
        // SAFETY: live SNES; its KSP belongs to it; the Jacobian and the Vecs are live.
        check(unsafe { ffi::SNESGetKSP(self.raw, &mut ksp) })?;
        check(unsafe { ffi::KSPSetOperators(ksp, self.jacobian.raw, self.jacobian.raw) })?;
        check(unsafe { ffi::KSPSolve(ksp, b.raw, x.raw) })?;
        check(unsafe { ffi::KSPGetConvergedReason(ksp, &mut reason) })?;
        check(unsafe { ffi::KSPGetIterationNumber(ksp, &mut its) })?;
        converged("KSP", reason, its as usize, std::ptr::null()).map(|_| ())
    }

    /// The line search by PETSc name (`SNESLineSearchSetType`: "bt", "basic", "l2", "cp").
    pub fn set_line_search(&mut self, name: &str) -> Result<()> {
        let c = cstring(name)?;
        let mut ls = std::ptr::null_mut();
        // SAFETY: live SNES; the line search belongs to it; valid C string.
        check(unsafe { ffi::SNESGetLineSearch(self.raw, &mut ls) })?;
        check(unsafe { ffi::SNESLineSearchSetType(ls, c.as_ptr()) })
    }

    fn configure(&mut self) -> Result<()> {
        if !self.configured {
            // SAFETY: live SNES.
            check(unsafe { ffi::SNESSetFromOptions(self.raw) })?;
            if let Some(block) = &self.block {
                block.attach(self.ksp()?)?;
            }
            self.configured = true;
        }
        Ok(())
    }

    /// Relative/absolute residual tolerances, step tolerance and the iteration cap.
    pub fn set_tolerances(
        &mut self,
        rtol: f64,
        atol: f64,
        stol: f64,
        max_iterations: usize,
    ) -> Result<()> {
        // SAFETY: live SNES.
        check(unsafe {
            ffi::SNESSetTolerances(
                self.raw,
                atol,
                rtol,
                stol,
                max_iterations as Int,
                ffi::PETSC_DEFAULT,
            )
        })
    }

    fn ksp(&self) -> Result<ffi::KSP> {
        let mut ksp = std::ptr::null_mut();
        // SAFETY: live SNES; its KSP belongs to it.
        check(unsafe { ffi::SNESGetKSP(self.raw, &mut ksp) })?;
        Ok(ksp)
    }

    /// Newton steps by restube's iterative path (MINRES + the block preconditioner,
    /// [`super::ITERATIVE_OPTIONS`]) with `block.matrix` as the preconditioning matrix, which
    /// `preconditioner(x, p)` assembles (zeroed before, assembled after) at every Jacobian
    /// evaluation; PETSc's options still override (see [`BlockPreconditioner`]). Call before
    /// the first solve.
    pub fn use_block_preconditioner(
        &mut self,
        block: BlockPreconditioner,
        preconditioner: impl FnMut(&Vector, &mut Matrix) -> CallbackResult + 'a,
    ) -> Result<()> {
        block.configure(&self.callbacks.petsc, self.ksp()?)?;
        let ctx = &mut *self.callbacks as *mut Callbacks as *mut c_void;
        // SAFETY: as in `new`; the preconditioning matrix is kept alive in `self.block` (PETSc
        // also holds a reference).
        check(unsafe {
            ffi::SNESSetJacobian(
                self.raw,
                self.jacobian.raw,
                block.matrix.raw,
                Some(jacobian_trampoline),
                ctx,
            )
        })?;
        self.callbacks.preconditioner = Some(Box::new(preconditioner));
        self.block = Some(block);
        Ok(())
    }

    /// Newton steps by a MUMPS direct solve (`-ksp_type preonly -pc_type lu|cholesky`).
    pub fn use_direct_solver(&mut self, factor: Factor) -> Result<()> {
        let mut ksp = std::ptr::null_mut();
        // SAFETY: live SNES; its KSP belongs to it.
        check(unsafe { ffi::SNESGetKSP(self.raw, &mut ksp) })?;
        configure_direct(ksp, factor)
    }

    /// The SNES type by PETSc name (`SNESSetType`: "newtonls", "newtontr", ...).
    pub fn set_type(&mut self, name: &str) -> Result<()> {
        let c = cstring(name)?;
        // SAFETY: live SNES, valid C string.
        check(unsafe { ffi::SNESSetType(self.raw, c.as_ptr()) })
    }

    /// A prefix for this solver's options, e.g. "eq_" reads `-eq_snes_monitor`.
    pub fn set_options_prefix(&mut self, prefix: &str) -> Result<()> {
        let c = cstring(prefix)?;
        // SAFETY: live SNES, valid C string.
        check(unsafe { ffi::SNESSetOptionsPrefix(self.raw, c.as_ptr()) })
    }

    /// Solves `F(x) = 0` from the initial guess `x` (`SNESSolve`). A closure error comes back as
    /// [`Error::Callback`] on every rank; divergence as [`Error::NotConverged`]. Collective.
    pub fn solve(&mut self, x: &mut Vector) -> Result<SnesReport> {
        self.configure()?;
        self.callbacks.error = None;
        // SAFETY: live SNES and a Vec of the residual's layout.
        let code = unsafe { ffi::SNESSolve(self.raw, std::ptr::null_mut(), x.raw) };
        if let Some(e) = self.callbacks.error.take() {
            clear_traceback(); // PETSc's traceback of our own error code adds nothing.
            return Err(e);
        }
        check(code)?;
        let (mut reason, mut its, mut lits, mut text) = (0, 0, 0, std::ptr::null());
        let (mut hist, mut hist_its, mut n) = (std::ptr::null_mut(), std::ptr::null_mut(), 0);
        check(unsafe { ffi::SNESGetConvergedReason(self.raw, &mut reason) })?;
        check(unsafe { ffi::SNESGetIterationNumber(self.raw, &mut its) })?;
        check(unsafe { ffi::SNESGetLinearSolveIterations(self.raw, &mut lits) })?;
        check(unsafe { ffi::SNESGetConvergedReasonString(self.raw, &mut text) })?;
        check(unsafe {
            ffi::SNESGetConvergenceHistory(self.raw, &mut hist, &mut hist_its, &mut n)
        })?;
        let n = (n.max(0) as usize).min(HISTORY);
        let reason = converged("SNES", reason, its as usize, text)?;
        let report = SnesReport {
            iterations: its as usize,
            linear_iterations: lits as usize,
            residual_norms: self.history[..n].to_vec(),
            reason,
        };
        Ok(report)
    }
}

impl Drop for Snes<'_> {
    fn drop(&mut self) {
        // SAFETY: we own the SNES; the callbacks box is dropped after it.
        unsafe { ffi::SNESDestroy(&mut self.raw) };
    }
}

/// Runs `body` (no collective calls besides the closure's) with panics caught, then agrees over
/// the communicator whether any rank failed. Returns 0, or the error code every rank hands back
/// to PETSc (the error is kept in `cb`).
fn run_agreed(
    cb: &mut Callbacks,
    body: impl FnOnce(&mut Callbacks) -> CallbackResult,
) -> ffi::PetscErrorCode {
    let local: std::result::Result<(), String> = match catch_unwind(AssertUnwindSafe(|| body(cb))) {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(e.to_string()),
        Err(panic) => Err(panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .map_or_else(
                || "panic in callback".to_string(),
                |s| format!("panic: {s}"),
            )),
    };
    match cb.petsc.agree(local) {
        None => 0,
        Some((rank, message)) => {
            cb.error = Some(Error::Callback { rank, message });
            CALLBACK_FAILED
        }
    }
}

/// After the agreed closure: the collective assembly, on every rank even when the closure
/// failed, so the object is in the same state everywhere for the next solve (a half-filled
/// matrix on one rank hangs the next factorisation). A PETSc error here is kept for `solve`.
fn finish(
    cb: &mut Callbacks,
    agreed: ffi::PetscErrorCode,
    assemble: impl FnOnce() -> Result<()>,
) -> ffi::PetscErrorCode {
    let assembled = assemble();
    if agreed != 0 {
        return agreed;
    }
    match assembled {
        Ok(()) => 0,
        Err(e) => {
            let code = if let Error::Petsc { code, .. } = e {
                code
            } else {
                CALLBACK_FAILED
            };
            cb.error = Some(e);
            code
        }
    }
}

unsafe extern "C" fn residual_trampoline(
    _snes: ffi::SNES,
    x: ffi::Vec,
    f: ffi::Vec,
    ctx: *mut c_void,
) -> ffi::PetscErrorCode {
    // SAFETY: `ctx` is the `Callbacks` box registered in `Snes::new`, alive while the SNES is.
    let cb = unsafe { &mut *(ctx as *mut Callbacks) };
    let xv = Vector::borrowed(&cb.petsc, x);
    let mut fv = Vector::borrowed(&cb.petsc, f);
    let agreed = run_agreed(cb, |cb| {
        fv.set(0.0)?;
        (cb.residual)(&xv, &mut fv)
    });
    finish(cb, agreed, || fv.assemble())
}

unsafe extern "C" fn jacobian_trampoline(
    _snes: ffi::SNES,
    x: ffi::Vec,
    j: ffi::Mat,
    p: ffi::Mat,
    ctx: *mut c_void,
) -> ffi::PetscErrorCode {
    // SAFETY: as in `residual_trampoline`.
    let cb = unsafe { &mut *(ctx as *mut Callbacks) };
    let xv = Vector::borrowed(&cb.petsc, x);
    if cb.preconditioner.is_none() {
        // The Jacobian is both operators (or Amat is matrix-free: -snes_mf_operator).
        let mut pm = Matrix::borrowed(&cb.petsc, p);
        let agreed = run_agreed(cb, |cb| {
            pm.zero_entries()?;
            (cb.jacobian)(&xv, &mut pm)
        });
        return finish(cb, agreed, || pm.assemble());
    }
    let mut jm = Matrix::borrowed(&cb.petsc, j);
    let agreed = run_agreed(cb, |cb| {
        jm.zero_entries()?;
        (cb.jacobian)(&xv, &mut jm)
    });
    let code = finish(cb, agreed, || jm.assemble());
    if code != 0 {
        return code;
    }
    let mut pm = Matrix::borrowed(&cb.petsc, p);
    let agreed = run_agreed(cb, |cb| {
        pm.zero_entries()?;
        (cb.preconditioner.as_mut().expect("checked above"))(&xv, &mut pm)
    });
    finish(cb, agreed, || pm.assemble())
}
