//! [`BlockPreconditioner`]: the fields of a saddle-point system (displacement, pressure) and a
//! preconditioning matrix for PETSc's `PCFIELDSPLIT`.
//!
//! restube's iterative path ([`BlockPreconditioner::configure`], before PETSc's options, so every
//! `-ksp_*`/`-pc_*`/`-fieldsplit_*` option overrides it) is [`ITERATIVE_OPTIONS`]: MINRES on
//! `K` preconditioned by the block-diagonal `P = diag(P_u, P_p)` (additive fieldsplit, `P` given
//! as the preconditioning matrix): one AMG V-cycle (PETSc's smoothed-aggregation GAMG, with the
//! rigid-body modes of the displacement nodes as its near-null space, composed with the `u` index
//! set) on `P_u` (the tangent's displacement block augmented by a grad-div term) and one Jacobi sweep on `P_p` (the pressure mass matrix / mu, the classical
//! stand-in for the Schur complement `-S = B A^-1 B^T - C`). `P` is positive definite, as MINRES
//! needs, even where `K`'s displacement block is not; PETSc sets its AMG hierarchy up again
//! whenever `P` changes (every Newton step). [`BlockPreconditioner::attach`] (after the options)
//! hands a fieldsplit PC that has no fields yet the two index sets.
use super::error::{check, Result};
use super::ffi;
use super::index_set::IndexSet;
use super::matrix::Matrix;
use super::Petsc;
use std::ffi::CStr;

/// restube's iterative solver as PETSc options (the settings [`BlockPreconditioner::configure`]
/// makes; shown in `--help` and the README).
pub const ITERATIVE_OPTIONS: &str = "-ksp_type minres -ksp_rtol 1e-8 -pc_type fieldsplit \
     -pc_fieldsplit_type additive -fieldsplit_u_ksp_type preonly -fieldsplit_u_pc_type gamg \
     -fieldsplit_p_ksp_type preonly -fieldsplit_p_pc_type jacobi";

/// The sub-solvers' defaults, inserted into the options database unless set there.
const SUB_SOLVER_DEFAULTS: [(&str, &str); 4] = [
    ("-fieldsplit_u_ksp_type", "preonly"),
    // GAMG with the rigid-body near-null space: 334 -> 369 -> 365 MINRES iterations per Newton
    // step at 1.1e4, 4.2e4, 1.0e5 dofs (hypre BoomerAMG: 157 -> 181 -> 195) and 2.7x faster at 1e5
    // (README "Iterative Newton solves").
    ("-fieldsplit_u_pc_type", "gamg"),
    ("-fieldsplit_p_ksp_type", "preonly"),
    ("-fieldsplit_p_pc_type", "jacobi"),
];

/// The relative tolerance of the iterative path's linear solves.
pub const ITERATIVE_RTOL: f64 = 1e-8;

/// The two fields of a saddle-point matrix and its preconditioning matrix.
pub struct BlockPreconditioner {
    /// This rank's displacement rows (blocks of 2: ux, uy), field `u`.
    pub displacement: IndexSet,
    /// This rank's pressure rows, field `p`.
    pub pressure: IndexSet,
    /// The preconditioning matrix (layout of the system matrix).
    pub matrix: Matrix,
}

fn pc_of(ksp: ffi::KSP) -> Result<ffi::PC> {
    let mut pc = std::ptr::null_mut();
    // SAFETY: live KSP; the PC belongs to it.
    check(unsafe { ffi::KSPGetPC(ksp, &mut pc) })?;
    Ok(pc)
}

impl BlockPreconditioner {
    /// Sets `ksp` to restube's iterative path ([`ITERATIVE_OPTIONS`]); the sub-solvers' defaults
    /// go into PETSc's options database unless already there. Call before `*SetFromOptions`.
    pub(crate) fn configure(&self, petsc: &Petsc, ksp: ffi::KSP) -> Result<()> {
        for (name, value) in SUB_SOLVER_DEFAULTS {
            if !petsc.has_option(name)? {
                petsc.insert_options(&format!("{name} {value}"))?;
            }
        }
        let pc = pc_of(ksp)?;
        // SAFETY: live KSP and PC; the type names are valid C strings.
        check(unsafe { ffi::KSPSetType(ksp, c"minres".as_ptr()) })?;
        check(unsafe {
            ffi::KSPSetTolerances(
                ksp,
                ITERATIVE_RTOL,
                ffi::PETSC_DEFAULT as f64,
                ffi::PETSC_DEFAULT as f64,
                ffi::PETSC_DEFAULT,
            )
        })?;
        check(unsafe { ffi::PCSetType(pc, c"fieldsplit".as_ptr()) })?;
        check(unsafe { ffi::PCFieldSplitSetType(pc, ffi::PC_COMPOSITE_ADDITIVE) })
    }

    /// Gives `ksp`'s PC, if it is a fieldsplit without fields, the displacement and pressure
    /// index sets. Call after `*SetFromOptions`, before the first set-up.
    pub(crate) fn attach(&self, ksp: ffi::KSP) -> Result<()> {
        let pc = pc_of(ksp)?;
        let mut name = std::ptr::null();
        // SAFETY: live PC; the type name is PETSc's static string (null before a type is set).
        check(unsafe { ffi::PCGetType(pc, &mut name) })?;
        if name.is_null() || unsafe { CStr::from_ptr(name) } != c"fieldsplit" {
            return Ok(());
        }
        let mut is = std::ptr::null_mut();
        // SAFETY: live fieldsplit PC; the split names are valid C strings; the PC takes its own
        // references to the index sets.
        check(unsafe { ffi::PCFieldSplitGetIS(pc, c"u".as_ptr(), &mut is) })?;
        if is.is_null() {
            check(unsafe { ffi::PCFieldSplitSetIS(pc, c"u".as_ptr(), self.displacement.raw) })?;
            check(unsafe { ffi::PCFieldSplitSetIS(pc, c"p".as_ptr(), self.pressure.raw) })?;
        }
        Ok(())
    }
}
