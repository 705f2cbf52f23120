//! The saddle-point fields of the tangent for a block (fieldsplit) preconditioner: this rank's
//! displacement and pressure rows, and the preconditioning matrix
//! `P = diag(K_uu + mu D, M_p / mu - C)` (`fem::Problem::block_preconditioner`) in the tangent's
//! layout and pattern.
use super::assembler::at_state;
use super::{Assembler, DistributedError};
use crate::petsc::{BlockPreconditioner, IndexSet, Matrix, Vector};

/// The divergence weight of the preconditioner's displacement block, in units of mu. Measured
/// on the paper's tube at alpha = 0.8 alpha_c (condensed Mini, 10 layers, exact block solves):
/// with 1 and 2 the block was still indefinite (MINRES stopped), with 5 it was not (118
/// iterations per Newton step; 20: 111; 100: 212). Taylor–Hood's penalty (10 mu) exceeds it.
pub const GRAD_DIV: f64 = 5.0;

impl Assembler {
    /// This rank's owned (displacement, pressure) dofs in the global (PETSc) numbering, each
    /// sorted; the displacement dofs come in (ux, uy) pairs. (A piece's owned dofs are one range
    /// in global order, so local `owned.start + i` is global `owned_global.start + i`.)
    pub fn field_dofs(&self) -> (Vec<usize>, Vec<usize>) {
        let mut is_pressure = vec![false; self.owned.len()];
        for q in self.problem.pressure_dofs() {
            if self.owned.contains(&q) {
                is_pressure[q - self.owned.start] = true;
            }
        }
        self.owned_global
            .clone()
            .partition(|&g| !is_pressure[g - self.owned_global.start])
    }

    /// The fields, and a matrix of the tangent's layout for [`Assembler::block_preconditioner`]
    /// (one more matrix of the tangent's size). Collective.
    pub fn block_fields(&self) -> Result<BlockPreconditioner, DistributedError> {
        let (u, p) = self.field_dofs();
        let mut matrix = self.matrix()?;
        matrix.set_symmetric(true)?;
        Ok(BlockPreconditioner {
            displacement: IndexSet::new(&self.petsc, &u, 2)?,
            pressure: IndexSet::new(&self.petsc, &p, 1)?,
            matrix,
        })
    }

    /// `p = P(x)`, the block preconditioner's matrix at `x` (`fem::Problem::block_preconditioner`)
    /// for shear modulus `mu` > 0, into a matrix from [`Assembler::matrix`]: the displacement
    /// block's divergence weight is brought to [`GRAD_DIV`] mu (`gamma = GRAD_DIV mu - kappa`,
    /// at least 0, with kappa the Taylor–Hood penalty already in K), the pressure block is
    /// `M_p / (mu + kappa) - C`. Collective.
    pub fn block_preconditioner(
        &mut self,
        x: &Vector,
        mu: f64,
        p: &mut Matrix,
    ) -> Result<(), DistributedError> {
        if !(mu.is_finite() && mu > 0.0) {
            return Err(DistributedError::Layout(format!(
                "the block preconditioner needs mu > 0, got {mu}"
            )));
        }
        let kappa = self.problem.penalty();
        let gamma = (GRAD_DIV * mu - kappa).max(0.0);
        let mu = mu + kappa;
        self.check_layout(x)?;
        self.check_matrix(p)?;
        let (problem, part) = (&self.problem, self.part);
        let local = &mut self.local;
        local.values.fill(0.0);
        let summed = at_state(problem, part, &mut self.scatter, x, |state| {
            Ok(problem.block_preconditioner(state, Some(part), gamma, mu, local)?)
        });
        self.hand_over(summed, p)
    }
}
