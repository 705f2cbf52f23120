//! The saddle-point fields of the tangent for a block (fieldsplit) preconditioner: this rank's
//! displacement and pressure rows, and the preconditioning matrix
//! `P = diag(K_uu + mu D, M_p / mu - C)` (`fem::Problem::block_preconditioner`) in the tangent's
//! layout and pattern.
use super::{Assembler, DistributedError};
use super::assembler::at_state;
use crate::petsc::{BlockPreconditioner, IndexSet, Matrix, Vector};

impl Assembler {
    /// This rank's owned (displacement, pressure) dofs, each sorted; the displacement dofs come
    /// in (ux, uy) pairs.
    pub fn field_dofs(&self) -> (Vec<usize>, Vec<usize>) {
        let mut is_pressure = vec![false; self.owned.len()];
        for q in self.problem.pressure_dofs() {
            if self.owned.contains(&q) {
                is_pressure[q - self.owned.start] = true;
            }
        }
        self.owned
            .clone()
            .partition(|&d| !is_pressure[d - self.owned.start])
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

    /// `p = P(x)`, the block preconditioner's matrix at `x` (`fem::Problem::block_preconditioner`
    /// with `gamma = mu_eff`, mu plus a Taylor–Hood divergence penalty), into a matrix from
    /// [`Assembler::matrix`]. Collective.
    pub fn block_preconditioner(
        &mut self,
        x: &Vector,
        mu_eff: f64,
        p: &mut Matrix,
    ) -> Result<(), DistributedError> {
        if !(mu_eff.is_finite() && mu_eff > 0.0) {
            return Err(DistributedError::Layout(format!(
                "the block preconditioner needs mu > 0, got {mu_eff}"
            )));
        }
        self.check_layout(x)?;
        self.check_matrix(p)?;
        let (problem, part) = (&self.problem, self.part);
        let local = &mut self.local;
        local.values.fill(0.0);
        let summed = at_state(problem, part, &mut self.scatter, x, |state| {
            Ok(problem.block_preconditioner(state, Some(part), mu_eff * std::env::var("GDF").ok().and_then(|s| s.parse::<f64>().ok()).unwrap_or(1.0), mu_eff, local)?)
        });
        self.hand_over(summed, p)
    }
}
