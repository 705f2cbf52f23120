//! [`LinearSolver`]: a PETSc `KSP` with its preconditioner `PC`; MUMPS LU/Cholesky and the
//! inertia of the factor (`MatGetInertia`).
use super::context::Petsc;
use super::error::{check, converged, Error, Result};
use super::ffi;
use super::matrix::Matrix;
use super::vector::Vector;
use super::Int;
use std::ffi::CString;

/// A direct factorisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Factor {
    /// `PCLU`.
    Lu,
    /// `PCCHOLESKY` (LDL^T for indefinite matrices with MUMPS); gives the inertia.
    Cholesky,
}

/// Numbers of negative, zero and positive eigenvalues (Sylvester's law, from the LDL^T factor).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Inertia {
    pub negative: usize,
    pub zero: usize,
    pub positive: usize,
}

/// How a converged solve went.
#[derive(Clone, Debug, PartialEq)]
pub struct KspReport {
    pub iterations: usize,
    pub reason: String,
}

/// Solves `A x = b`. restube's defaults are set by the constructors and setters; PETSc's options
/// (`-ksp_type`, `-pc_type`, `-ksp_view`, ...) are applied after them, at the first solve.
pub struct LinearSolver {
    raw: ffi::KSP,
    petsc: Petsc,
    mumps_icntl: Vec<(Int, Int)>,
    configured: bool,
}

pub(crate) fn cstring(s: &str) -> Result<CString> {
    CString::new(s).map_err(|_| Error::Usage(format!("{s:?} contains NUL")))
}

/// The inertia of the factor of a set-up direct `ksp` (`MatGetInertia`).
pub(crate) fn factor_inertia(ksp: ffi::KSP) -> Result<Inertia> {
    let mut pc = std::ptr::null_mut();
    let mut f = std::ptr::null_mut();
    let (mut neg, mut zero, mut pos) = (0, 0, 0);
    // SAFETY: live, set-up KSP; the factor matrix belongs to the PC.
    check(unsafe { ffi::KSPGetPC(ksp, &mut pc) })?;
    check(unsafe { ffi::PCFactorGetMatrix(pc, &mut f) })?;
    check(unsafe { ffi::MatGetInertia(f, &mut neg, &mut zero, &mut pos) })?;
    Ok(Inertia {
        negative: neg as usize,
        zero: zero as usize,
        positive: pos as usize,
    })
}

/// Sets `ksp` to `preonly` + `factor` by MUMPS.
pub(crate) fn configure_direct(ksp: ffi::KSP, factor: Factor) -> Result<()> {
    let mut pc = std::ptr::null_mut();
    // SAFETY: live KSP; PC and type names are valid C strings.
    check(unsafe { ffi::KSPSetType(ksp, c"preonly".as_ptr()) })?;
    check(unsafe { ffi::KSPGetPC(ksp, &mut pc) })?;
    let pc_type = match factor {
        Factor::Lu => c"lu",
        Factor::Cholesky => c"cholesky",
    };
    check(unsafe { ffi::PCSetType(pc, pc_type.as_ptr()) })?;
    check(unsafe { ffi::PCFactorSetMatSolverType(pc, c"mumps".as_ptr()) })
}

impl LinearSolver {
    /// A solver for `a` with PETSc's defaults (GMRES + block Jacobi/ILU) unless changed.
    pub fn new(a: &Matrix) -> Result<LinearSolver> {
        let petsc = a.petsc().clone();
        let mut raw = std::ptr::null_mut();
        // SAFETY: valid communicator and out-pointer; the KSP is owned below.
        check(unsafe { ffi::KSPCreate(petsc.raw_comm(), &mut raw) })?;
        let s = LinearSolver {
            raw,
            petsc,
            mumps_icntl: Vec::new(),
            configured: false,
        };
        // SAFETY: live KSP and Mat (the KSP takes a reference).
        check(unsafe { ffi::KSPSetOperators(s.raw, a.raw, a.raw) })?;
        Ok(s)
    }

    /// A direct solver: `preonly` + `factor` by MUMPS.
    pub fn direct(a: &Matrix, factor: Factor) -> Result<LinearSolver> {
        let s = LinearSolver::new(a)?;
        configure_direct(s.raw, factor)?;
        Ok(s)
    }

    /// Replaces the operator (the next solve refactors).
    pub fn set_operator(&mut self, a: &Matrix) -> Result<()> {
        // SAFETY: live KSP and Mat.
        check(unsafe { ffi::KSPSetOperators(self.raw, a.raw, a.raw) })
    }

    /// The Krylov method by PETSc name (`KSPSetType`: "cg", "gmres", "minres", "preonly", ...).
    pub fn set_ksp_type(&mut self, name: &str) -> Result<()> {
        let c = cstring(name)?;
        // SAFETY: live KSP, valid C string.
        check(unsafe { ffi::KSPSetType(self.raw, c.as_ptr()) })
    }

    /// The preconditioner by PETSc name (`PCSetType`: "jacobi", "ilu", "gamg", "lu", ...).
    pub fn set_pc_type(&mut self, name: &str) -> Result<()> {
        let c = cstring(name)?;
        let mut pc = std::ptr::null_mut();
        // SAFETY: live KSP, valid C string.
        check(unsafe { ffi::KSPGetPC(self.raw, &mut pc) })?;
        check(unsafe { ffi::PCSetType(pc, c.as_ptr()) })
    }

    /// Relative and absolute residual tolerances and the iteration cap (`KSPSetTolerances`).
    pub fn set_tolerances(&mut self, rtol: f64, atol: f64, max_iterations: usize) -> Result<()> {
        // SAFETY: live KSP.
        check(unsafe {
            ffi::KSPSetTolerances(
                self.raw,
                rtol,
                atol,
                ffi::PETSC_DEFAULT as f64,
                max_iterations as Int,
            )
        })
    }

    /// A prefix for this solver's options, e.g. "stiff_" reads `-stiff_ksp_type`.
    pub fn set_options_prefix(&mut self, prefix: &str) -> Result<()> {
        let c = cstring(prefix)?;
        // SAFETY: live KSP, valid C string.
        check(unsafe { ffi::KSPSetOptionsPrefix(self.raw, c.as_ptr()) })
    }

    /// Asks MUMPS for null-pivot detection (ICNTL(24)=1) and no ScaLAPACK root (ICNTL(13)=1),
    /// which [`LinearSolver::inertia`] needs. Use with [`Factor::Cholesky`].
    pub fn enable_inertia(&mut self) {
        self.mumps_icntl.extend([(24, 1), (13, 1)]);
    }

    /// Applies options (`KSPSetFromOptions`, after restube's defaults) and the MUMPS controls the
    /// first time, then factors or refactors if the operator changed since (`KSPSetUp`). Called
    /// by `solve` and `inertia`; call it to factor early.
    pub fn set_up(&mut self) -> Result<()> {
        if !self.configured {
            // SAFETY: live KSP.
            check(unsafe { ffi::KSPSetFromOptions(self.raw) })?;
            if !self.mumps_icntl.is_empty() {
                let mut pc = std::ptr::null_mut();
                let mut f = std::ptr::null_mut();
                // SAFETY: live KSP; the factor matrix exists after PCFactorSetUpMatSolverType.
                check(unsafe { ffi::KSPGetPC(self.raw, &mut pc) })?;
                check(unsafe { ffi::PCFactorSetUpMatSolverType(pc) })?;
                check(unsafe { ffi::PCFactorGetMatrix(pc, &mut f) })?;
                for &(i, v) in &self.mumps_icntl {
                    check(unsafe { ffi::MatMumpsSetIcntl(f, i, v) })?;
                }
            }
            self.configured = true;
        }
        // KSPSetUp alone keeps an old factor after the operator's values change: hand the
        // operators over again, and PCSetUp refactors only if their state moved.
        let (mut a, mut p) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: live, configured KSP; the operators it returns are live.
        check(unsafe { ffi::KSPGetOperators(self.raw, &mut a, &mut p) })?;
        check(unsafe { ffi::KSPSetOperators(self.raw, a, p) })?;
        check(unsafe { ffi::KSPSetUp(self.raw) })
    }

    /// Solves `A x = b` (`KSPSolve`); `x` is the initial guess only if PETSc is told so.
    /// A solve that stops without converging is an [`Error::NotConverged`]. Beware: a direct
    /// (`preonly`) solve of a singular matrix by MUMPS reports success with a huge `x`; detect
    /// singularity by [`LinearSolver::inertia`] (its zero count) or by checking `b - A x`.
    pub fn solve(&mut self, b: &Vector, x: &mut Vector) -> Result<KspReport> {
        self.set_up()?;
        // SAFETY: live KSP and Vecs of the operator's layout.
        check(unsafe { ffi::KSPSolve(self.raw, b.raw, x.raw) })?;
        let (mut reason, mut its, mut text) = (0, 0, std::ptr::null());
        check(unsafe { ffi::KSPGetConvergedReason(self.raw, &mut reason) })?;
        check(unsafe { ffi::KSPGetIterationNumber(self.raw, &mut its) })?;
        check(unsafe { ffi::KSPGetConvergedReasonString(self.raw, &mut text) })?;
        let reason = converged("KSP", reason, its as usize, text)?;
        let report = KspReport {
            iterations: its as usize,
            reason,
        };
        Ok(report)
    }

    /// Solves `A x_j = b_j` for every pair of `b` and `x` at once (`KSPMatSolve` on dense
    /// blocks of the vectors): with a direct solver, one pass of MUMPS's solve phase over the
    /// factor for all right-hand sides (blocked triangular solves) instead of one per vector.
    /// Refactors first if the operator changed, like [`LinearSolver::solve`]. Collective.
    pub fn solve_many(&mut self, b: &[&Vector], x: &mut [Vector]) -> Result<()> {
        if b.len() != x.len() {
            return Err(Error::Usage(format!(
                "{} right-hand sides for {} solutions",
                b.len(),
                x.len()
            )));
        }
        match b.len() {
            0 => return Ok(()),
            1 => return self.solve(b[0], &mut x[0]).map(|_| ()),
            _ => {}
        }
        self.set_up()?;
        /// A dense block, destroyed on every path out.
        struct Dense(ffi::Mat);
        impl Drop for Dense {
            fn drop(&mut self) {
                // SAFETY: we own the Mat (or it is null, which MatDestroy accepts).
                unsafe { ffi::MatDestroy(&mut self.0) };
            }
        }
        let (local, global) = (b[0].local_size()? as Int, b[0].global_size()? as Int);
        let columns = b.len() as Int;
        let dense = || -> Result<Dense> {
            let mut m = Dense(std::ptr::null_mut());
            // SAFETY: valid communicator and out-pointer; PETSc allocates the storage.
            check(unsafe {
                ffi::MatCreateDense(
                    self.petsc.raw_comm(),
                    local,
                    ffi::PETSC_DECIDE as Int,
                    global,
                    columns,
                    std::ptr::null_mut(),
                    &mut m.0,
                )
            })?;
            Ok(m)
        };
        let (rhs, sol) = (dense()?, dense()?);
        for (j, v) in b.iter().enumerate() {
            let mut col = std::ptr::null_mut();
            // SAFETY: live dense Mat with `columns` columns of `v`'s layout; the column is
            // returned before the next is taken.
            check(unsafe { ffi::MatDenseGetColumnVecWrite(rhs.0, j as Int, &mut col) })?;
            let copied = check(unsafe { ffi::VecCopy(v.raw, col) });
            check(unsafe { ffi::MatDenseRestoreColumnVecWrite(rhs.0, j as Int, &mut col) })?;
            copied?;
        }
        // SAFETY: live, set-up KSP and dense blocks of the operator's row layout.
        check(unsafe { ffi::KSPMatSolve(self.raw, rhs.0, sol.0) })?;
        let (mut reason, mut text) = (0, std::ptr::null());
        check(unsafe { ffi::KSPGetConvergedReason(self.raw, &mut reason) })?;
        check(unsafe { ffi::KSPGetConvergedReasonString(self.raw, &mut text) })?;
        converged("KSP", reason, 0, text)?;
        for (j, v) in x.iter_mut().enumerate() {
            let mut col = std::ptr::null_mut();
            // SAFETY: as above, read access.
            check(unsafe { ffi::MatDenseGetColumnVecRead(sol.0, j as Int, &mut col) })?;
            let copied = check(unsafe { ffi::VecCopy(col, v.raw) });
            check(unsafe { ffi::MatDenseRestoreColumnVecRead(sol.0, j as Int, &mut col) })?;
            copied?;
        }
        Ok(())
    }

    /// The inertia of the operator from its MUMPS Cholesky (LDL^T) factor (`MatGetInertia`),
    /// refactoring first if the operator's values changed. Needs [`Factor::Cholesky`] and
    /// [`LinearSolver::enable_inertia`]. Collective.
    pub fn inertia(&mut self) -> Result<Inertia> {
        self.set_up()?;
        factor_inertia(self.raw)
    }

    /// The handle this solver was created with.
    pub fn petsc(&self) -> &Petsc {
        &self.petsc
    }
}

impl Drop for LinearSolver {
    fn drop(&mut self) {
        // SAFETY: we own the KSP.
        unsafe { ffi::KSPDestroy(&mut self.raw) };
    }
}
