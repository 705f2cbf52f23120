//! [`Eigensolver`]: SLEPc's `EPS` with its spectral transformation `ST`, for `A x = λ B x`;
//! shift-and-invert about a target handles a singular `B` (infinite eigenvalues stay away).
use super::context::Petsc;
use super::error::{check, Error, Result};
use super::ffi;
use super::linear_solver::{configure_direct, factor_inertia, Factor, Inertia};
use super::matrix::Matrix;
use super::vector::Vector;
use super::Int;

/// SLEPc's problem types (`EPSProblemType`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProblemType {
    /// `EPS_HEP`: symmetric `A`, no `B`.
    Hermitian,
    /// `EPS_NHEP`.
    NonHermitian,
    /// `EPS_GHEP`: symmetric `A`, symmetric positive (semi-)definite `B`.
    GeneralizedHermitian,
    /// `EPS_GHIEP`: symmetric `A` and `B`, `B` indefinite.
    GeneralizedIndefinite,
    /// `EPS_GNHEP`.
    GeneralizedNonHermitian,
}

/// One eigenvalue `re + i im` and its relative error estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eigenvalue {
    pub re: f64,
    pub im: f64,
    pub relative_error: f64,
}

/// Computes a few eigenpairs. restube's defaults are set by the setters; SLEPc's options
/// (`-eps_nev`, `-eps_target`, `-st_type`, `-eps_view`, ...) are applied after them, at solve.
pub struct Eigensolver {
    raw: ffi::EPS,
    /// The operators (the EPS holds references to them), handed over again at each later solve.
    operators: (ffi::Mat, ffi::Mat),
    petsc: Petsc,
    converged: usize,
    configured: bool,
}

impl Eigensolver {
    /// The problem `A x = λ B x` (`B = None`: standard problem) (`EPSCreate`, `EPSSetOperators`).
    pub fn new(a: &Matrix, b: Option<&Matrix>) -> Result<Eigensolver> {
        let petsc = a.petsc().clone();
        let mut raw = std::ptr::null_mut();
        // SAFETY: valid communicator and out-pointer; the EPS is owned below.
        check(unsafe { ffi::EPSCreate(petsc.raw_comm(), &mut raw) })?;
        let mut e = Eigensolver {
            raw,
            operators: (std::ptr::null_mut(), std::ptr::null_mut()),
            petsc,
            converged: 0,
            configured: false,
        };
        e.set_operators(a, b)?;
        Ok(e)
    }

    /// Replaces the operators (`EPSSetOperators`).
    pub fn set_operators(&mut self, a: &Matrix, b: Option<&Matrix>) -> Result<()> {
        let b = b.map_or(std::ptr::null_mut(), |m| m.raw);
        // SAFETY: live EPS and Mats (the EPS takes references).
        check(unsafe { ffi::EPSSetOperators(self.raw, a.raw, b) })?;
        self.operators = (a.raw, b);
        Ok(())
    }

    /// The problem type (`EPSSetProblemType`).
    pub fn set_problem_type(&mut self, kind: ProblemType) -> Result<()> {
        let t = match kind {
            ProblemType::Hermitian => ffi::EPS_HEP,
            ProblemType::NonHermitian => ffi::EPS_NHEP,
            ProblemType::GeneralizedHermitian => ffi::EPS_GHEP,
            ProblemType::GeneralizedIndefinite => ffi::EPS_GHIEP,
            ProblemType::GeneralizedNonHermitian => ffi::EPS_GNHEP,
        };
        // SAFETY: live EPS.
        check(unsafe { ffi::EPSSetProblemType(self.raw, t) })
    }

    /// How many eigenpairs to compute (`EPSSetDimensions`, nev; ncv/mpd by SLEPc).
    pub fn set_dimensions(&mut self, nev: usize) -> Result<()> {
        // SAFETY: live EPS.
        check(unsafe {
            ffi::EPSSetDimensions(self.raw, nev as Int, ffi::PETSC_DEFAULT, ffi::PETSC_DEFAULT)
        })
    }

    /// How many eigenpairs to compute and the largest subspace to build them in (`EPSSetDimensions`,
    /// nev and ncv >= nev + 1; mpd by SLEPc). A small ncv saves orthogonalisation when a good
    /// initial space is given.
    pub fn set_subspace(&mut self, nev: usize, ncv: usize) -> Result<()> {
        if ncv <= nev {
            return Err(Error::Usage(format!("ncv = {ncv} must exceed nev = {nev}")));
        }
        // SAFETY: live EPS.
        check(unsafe {
            ffi::EPSSetDimensions(self.raw, nev as Int, ncv as Int, ffi::PETSC_DEFAULT)
        })
    }

    /// Convergence tolerance and iteration cap (`EPSSetTolerances`).
    pub fn set_tolerances(&mut self, tol: f64, max_iterations: usize) -> Result<()> {
        // SAFETY: live EPS.
        check(unsafe { ffi::EPSSetTolerances(self.raw, tol, max_iterations as Int) })
    }

    /// Shift-and-invert about `target` (`STSINVERT`, `EPS_TARGET_MAGNITUDE`): the eigenvalues
    /// nearest `target`. `(A - target B)` is factored by MUMPS (`factor`: LU, or Cholesky (LDL^T)
    /// for symmetric problems).
    pub fn shift_and_invert(&mut self, target: f64, factor: Factor) -> Result<()> {
        let (mut st, mut ksp) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: live EPS; ST and KSP belong to it.
        check(unsafe { ffi::EPSGetST(self.raw, &mut st) })?;
        check(unsafe { ffi::STSetType(st, c"sinvert".as_ptr()) })?;
        check(unsafe { ffi::EPSSetTarget(self.raw, target) })?;
        check(unsafe { ffi::EPSSetWhichEigenpairs(self.raw, ffi::EPS_TARGET_MAGNITUDE) })?;
        check(unsafe { ffi::STGetKSP(st, &mut ksp) })?;
        configure_direct(ksp, factor)
    }

    /// Vectors to start from (`EPSSetInitialSpace`), e.g. the previous step's modes.
    pub fn set_initial_space(&mut self, vectors: &[&Vector]) -> Result<()> {
        let mut raws: Vec<ffi::Vec> = vectors.iter().map(|v| v.raw).collect();
        // SAFETY: live EPS and Vecs; SLEPc copies them.
        check(unsafe { ffi::EPSSetInitialSpace(self.raw, raws.len() as Int, raws.as_mut_ptr()) })
    }

    /// Solves (`EPSSetFromOptions` the first time, then `EPSSolve`); returns how many eigenpairs
    /// converged. Fewer than requested is not an error: check the count. Later solves see new
    /// values in the same matrices (SLEPc refuses modified operators: they are handed over again,
    /// so the shift-and-invert factor is redone). Collective.
    pub fn solve(&mut self) -> Result<usize> {
        if !self.configured {
            // SAFETY: live EPS.
            check(unsafe { ffi::EPSSetFromOptions(self.raw) })?;
            self.configured = true;
        } else {
            // SAFETY: the EPS still holds references to these operators, so they are live.
            check(unsafe { ffi::EPSSetOperators(self.raw, self.operators.0, self.operators.1) })?;
        }
        let mut n = 0;
        check(unsafe { ffi::EPSSolve(self.raw) })?;
        check(unsafe { ffi::EPSGetConverged(self.raw, &mut n) })?;
        self.converged = n.max(0) as usize;
        Ok(self.converged)
    }

    fn index(&self, i: usize) -> Result<Int> {
        if i < self.converged {
            Ok(i as Int)
        } else {
            Err(Error::Usage(format!(
                "eigenpair {i} requested, {} converged",
                self.converged
            )))
        }
    }

    /// The `i`-th converged eigenvalue (ordered as SLEPc sorts them: nearest the target first).
    pub fn eigenvalue(&self, i: usize) -> Result<Eigenvalue> {
        let i = self.index(i)?;
        let (mut re, mut im, mut err) = (0.0, 0.0, 0.0);
        // SAFETY: live, solved EPS; `i` is below the converged count.
        check(unsafe { ffi::EPSGetEigenvalue(self.raw, i, &mut re, &mut im) })?;
        check(unsafe { ffi::EPSComputeError(self.raw, i, ffi::EPS_ERROR_RELATIVE, &mut err) })?;
        Ok(Eigenvalue {
            re,
            im,
            relative_error: err,
        })
    }

    /// The `i`-th eigenvalue, with its (real part of the) eigenvector written into `x`
    /// (laid out like the columns of `A`, see [`Matrix::create_vectors`]). Collective.
    pub fn eigenpair(&self, i: usize, x: &mut Vector) -> Result<Eigenvalue> {
        let value = self.eigenvalue(i)?;
        // SAFETY: live, solved EPS; `x` has the operator's layout; the imaginary part is not asked.
        check(unsafe { ffi::EPSGetEigenvector(self.raw, i as Int, x.raw, std::ptr::null_mut()) })?;
        Ok(value)
    }

    /// The inertia of the shifted operator `A - target B` from the spectral transformation's
    /// factor (after a [`Eigensolver::solve`] with [`Eigensolver::shift_and_invert`]): with a
    /// MUMPS Cholesky (LDL^T) factor and `-st_mat_mumps_icntl_24 1 -st_mat_mumps_icntl_13 1`
    /// (platform.md), `negative` counts the eigenvalues below the target (plus those of a
    /// saddle point's constraint block). An error if the factor cannot tell (another solver).
    /// Collective.
    pub fn shift_inertia(&self) -> Result<Inertia> {
        let (mut st, mut ksp) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: live, solved EPS; ST and KSP belong to it.
        check(unsafe { ffi::EPSGetST(self.raw, &mut st) })?;
        check(unsafe { ffi::STGetKSP(st, &mut ksp) })?;
        factor_inertia(ksp)
    }

    /// The handle this solver was created with.
    pub fn petsc(&self) -> &Petsc {
        &self.petsc
    }
}

impl Drop for Eigensolver {
    fn drop(&mut self) {
        // SAFETY: we own the EPS.
        unsafe { ffi::EPSDestroy(&mut self.raw) };
    }
}
