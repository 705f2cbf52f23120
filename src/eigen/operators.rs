//! K(alpha) and M in PETSc: each rank assembles the cells of its part into MPIAIJ matrices whose
//! rows it owns are the contiguous dof range [`crate::fem::DofMap`] gives the part,
//!
//! ```text
//! K = sum_T K_T(u = 0, q = 0; alpha)   (clamped rows/columns zeroed, 1 on their diagonal)
//!     + kappa ∫ div u div v             (Taylor–Hood: the augmented-Lagrangian penalty)
//! M = sum_T M_T                         (displacement mass, zero pressure block, 0 on clamped rows)
//! ```
//! so the clamped dofs give infinite eigenvalues far from a target near 0. Off-part rows go
//! through PETSc's stash. M does not depend on alpha and is assembled once.

use super::{EigenError, FeModel};
use crate::distributed::targets::MatrixBlocks as PetscTarget;
use crate::petsc::{Int, Matrix, Petsc, Vector};

/// The model with its distributed K and M.
pub struct Operators {
    pub model: FeModel,
    pub k: Matrix,
    pub m: Matrix,
    part: usize,
    zeros: Vec<f64>,
    /// The alpha K currently holds.
    pub alpha: f64,
}

impl Operators {
    /// Preallocates K and M from the FE pattern of this rank's rows, assembles M and K(alpha).
    /// The model must have one part per rank. Collective.
    pub fn new(petsc: &Petsc, model: FeModel) -> Result<Operators, EigenError> {
        let parts = model.problem.partition.parts;
        if parts != petsc.size() as usize {
            return Err(EigenError::Search(format!(
                "the mesh has {parts} parts for {} ranks",
                petsc.size()
            )));
        }
        let part = petsc.rank() as usize;
        let owned = model.problem.dofs.owned[part].clone();
        let pattern = model.problem.pattern();
        let rows: Vec<Vec<Int>> = owned
            .clone()
            .map(|r| {
                pattern.col[pattern.row_ptr[r]..pattern.row_ptr[r + 1]]
                    .iter()
                    .map(|&c| c as Int)
                    .collect()
            })
            .collect();
        let n = owned.len();
        let mut k = Matrix::from_pattern(petsc, n, n, &rows)?;
        let mut m = Matrix::from_pattern(petsc, n, n, &rows)?;
        drop(rows);
        model
            .problem
            .mass(Some(part), 0.0, &mut PetscTarget(&mut m))?;
        m.assemble()?;
        m.set_symmetric(true)?;
        k.set_symmetric(true)?;
        let alpha = model.material.alpha;
        let zeros = vec![0.0; model.problem.num_dofs()];
        let mut ops = Operators {
            model,
            k,
            m,
            part,
            zeros,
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
        self.k.zero_entries()?;
        // With Taylor–Hood the problem carries the divergence penalty (its tangent at u = 0).
        self.model
            .problem
            .tangent(&self.zeros, Some(self.part), &mut PetscTarget(&mut self.k))?;
        self.k.assemble()?;
        self.alpha = alpha;
        Ok(())
    }

    /// The PETSc vector (K's layout) of a global state `x` (every rank holds all of it).
    pub fn vector_from(&self, x: &[f64]) -> Result<Vector, EigenError> {
        let (mut v, _) = self.k.create_vectors()?;
        let range = v.ownership_range()?;
        v.write(|local| local.copy_from_slice(&x[range]))?;
        Ok(v)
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
