//! K(alpha) and M in PETSc: each rank assembles the cells of its part into MPIAIJ matrices whose
//! rows it owns are the contiguous dof range [`crate::fem::DofMap`] gives the part,
//!
//! ```text
//! K = sum_T K_T(u = 0, q = 0; alpha)   (clamped rows/columns zeroed, 1 on their diagonal)
//!     + kappa ∫ div u div v             (Taylor–Hood: the augmented-Lagrangian penalty)
//! M = sum_T M_T                         (displacement mass, zero pressure block, 0 on clamped rows)
//! ```
//! so the clamped dofs give infinite eigenvalues far from a target near 0. Both come from the
//! model's [`crate::distributed::Assembler`] (exact preallocation), on pieces or on the whole
//! problem alike: M shares K's nonzero pattern, and both are summed straight into PETSc's storage
//! (other ranks' rows through the stash; the assembler keeps no copy of the pattern).

use super::{EigenError, FeModel};
use crate::petsc::{Matrix, Petsc, Vector};

/// The model with its distributed K and M.
pub struct Operators {
    pub model: FeModel,
    pub k: Matrix,
    pub m: Matrix,
    /// The ground state u = 0, q = 0 (K's layout).
    zero: Vector,
    /// The alpha K currently holds.
    pub alpha: f64,
}

impl Operators {
    /// K and M from the model's assembler: M assembled, K at the model's alpha. Collective.
    pub fn new(petsc: &Petsc, mut model: FeModel) -> Result<Operators, EigenError> {
        let parts = model.problem().partition.parts;
        if parts != petsc.size() as usize {
            return Err(EigenError::Search(format!(
                "the mesh has {parts} parts for {} ranks",
                petsc.size()
            )));
        }
        let mut k = model.asm.matrix()?;
        // M shares K's pattern (its values only).
        let mut m = k.duplicate_pattern()?;
        model.asm.mass(0.0, &mut m)?;
        m.set_symmetric(true)?;
        k.set_symmetric(true)?;
        let alpha = model.material.alpha;
        let zero = model.asm.vector()?;
        let mut ops = Operators {
            model,
            k,
            m,
            zero,
            alpha,
        };
        ops.assemble_tangent(alpha)?;
        Ok(ops)
    }

    /// The model, K and M dropped.
    pub fn into_model(self) -> FeModel {
        self.model
    }

    /// Reassembles K at `alpha` (signed). Collective.
    pub fn assemble_tangent(&mut self, alpha: f64) -> Result<(), EigenError> {
        self.model.set_alpha(alpha);
        // With Taylor–Hood the problem carries the divergence penalty (its tangent at u = 0).
        self.model.asm.tangent(&self.zero, &mut self.k)?;
        self.alpha = alpha;
        Ok(())
    }

    /// The PETSc vector (K's layout) of a global state `x` (every rank holds all of it).
    pub fn vector_from(&self, x: &[f64]) -> Result<Vector, EigenError> {
        Ok(self.model.asm.vector_from(x)?)
    }

    /// The PETSc vector (K's layout) of a state `x` in this rank's problem's numbering (e.g. an
    /// interpolant on its piece).
    pub fn vector_from_local(&self, x: &[f64]) -> Result<Vector, EigenError> {
        Ok(self.model.asm.vector_from_local(x)?)
    }
    /// The Rayleigh quotients `x^T K x / x^T M x` of the current K, for vectors `x`. Collective.
    pub fn rayleigh(&self, x: &Vector) -> Result<f64, EigenError> {
        let mut y = x.duplicate()?;
        self.k.mult(x, &mut y)?;
        let xkx = x.dot(&y)?;
        self.m.mult(x, &mut y)?;
        Ok(xkx / x.dot(&y)?)
    }
}
