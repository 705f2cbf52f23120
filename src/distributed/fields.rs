//! The saddle-point fields of the tangent for a block (fieldsplit) preconditioner: this rank's
//! displacement and pressure rows, and the preconditioning matrix
//! `P = diag(K_uu + gamma D, M_p / (mu + kappa) - C)` (`fem::Problem::block_preconditioner`) in the tangent's
//! layout and pattern.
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

    /// The reference coordinates of this rank's owned displacement dofs, (x, y) for each (ux, uy)
    /// pair in the order of [`Assembler::field_dofs`]: the vertex of a node, the midpoint of an
    /// edge (Taylor–Hood), the centroid of a bubble (Mini). For the displacement block's
    /// rigid-body modes (the AMG's near-null space); they are in Cartesian components, also for
    /// the few nodes of a sector cut whose frame is rotated (there they are only approximate).
    pub fn displacement_coordinates(&self) -> Vec<f64> {
        let problem = &self.problem;
        let (points, dofs) = (&problem.mesh.points, &problem.dofs);
        let (nl, ns) = (dofs.kind.local_dofs(), dofs.kind.slots());
        let mut at = vec![[f64::NAN; 2]; self.owned.len()];
        for (c, t) in problem.mesh.cells.iter().enumerate() {
            let p = |v: usize| points[t[v]];
            for s in 0..ns {
                let d = dofs.cell_dofs[nl * c + 2 * s] as usize;
                if !self.owned.contains(&d) {
                    continue;
                }
                let x = match s {
                    0..=2 => p(s),
                    // Mini's bubble: the centroid.
                    3 if ns == 4 => {
                        let (a, b, e) = (p(0), p(1), p(2));
                        [(a[0] + b[0] + e[0]) / 3.0, (a[1] + b[1] + e[1]) / 3.0]
                    }
                    // Taylor–Hood's edge i, opposite vertex i.
                    _ => {
                        let (a, b) = (p((s - 2) % 3), p((s - 1) % 3));
                        [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0]
                    }
                };
                at[d - self.owned.start] = x;
                at[d + 1 - self.owned.start] = x;
            }
        }
        let (u, _) = self.field_dofs();
        u.iter()
            .step_by(2)
            .flat_map(|&g| at[g - self.owned_global.start])
            .collect()
    }

    /// The fields (the displacement set carrying its rigid-body modes from
    /// [`Assembler::displacement_coordinates`] as the AMG's near-null space), and a matrix of the
    /// tangent's layout for [`Assembler::block_preconditioner`] (one more matrix of the tangent's
    /// size). Collective.
    pub fn block_fields(&self) -> Result<BlockPreconditioner, DistributedError> {
        let (u, p) = self.field_dofs();
        let mut matrix = self.matrix()?;
        matrix.set_symmetric(true)?;
        let displacement = IndexSet::new(&self.petsc, &u, 2)?;
        displacement.set_rigid_body_modes(&self.petsc, &self.displacement_coordinates())?;
        Ok(BlockPreconditioner {
            displacement,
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
        let summed = self.sum_at(x, p, |problem, part, state, target| {
            problem.block_preconditioner(state, Some(part), gamma, mu, target)
        });
        self.hand_over(summed, p)
    }
}
