//! The bordered system of continuation: the unknowns `X = (x, alpha)` and one more equation (a
//! constraint on the path), `n + 1` rows of which row and column `n` live on the last rank:
//!
//! ```text
//! J = [ K(x)  c ]      X = [ x     ]     K: the problem's tangent
//!     [ w^T   d ]          [ alpha ]     c: a column (dR/dalpha), w: a row, d: the corner
//! ```
//! J's pattern is the tangent's with column n added to every row, plus the dense row n. Each
//! assembly takes the same path as [`Assembler::tangent`]: K summed straight into PETSc's storage
//! of the owned rows (the border entry is each row's last: column n is the largest), then c, w
//! and d written there; ghost rows go through the stash, and so do the other ranks' pieces of w
//! into row n. On a piece ([`Assembler::on_piece`]) the pattern's columns are the owned rows'
//! cells' dofs in the global numbering (a piece's owned dofs are one global range, so the
//! diagonal block is the same test), and n is the number of dofs of the whole problem. MUMPS orders the dense row and
//! column last; they add one dense row and column to the factor.
use super::{Assembler, DistributedError};
use crate::petsc::{Int, Matrix, Vector};

impl Assembler {
    /// Whether this rank owns the border (row and column n).
    pub fn owns_border(&self) -> bool {
        self.part + 1 == self.problem.partition.parts
    }

    /// Rows of the bordered system on this rank: the owned dofs, and row n on the last rank.
    fn bordered_rows(&self) -> usize {
        self.owned.len() + usize::from(self.owns_border())
    }

    /// A zero vector of the bordered layout `(x, alpha)`. Collective.
    pub fn bordered_vector(&self) -> Result<Vector, DistributedError> {
        let mut v = Vector::new(&self.petsc, self.bordered_rows())?;
        v.set(0.0)?;
        Ok(v)
    }

    /// `X <- (x, alpha)`: `x` in the dof layout, `alpha` the same on every rank. Collective.
    pub fn join(&self, x: &Vector, alpha: f64, big: &mut Vector) -> Result<(), DistributedError> {
        self.check_layout(x)?;
        let n = self.owned.len();
        x.read(|xs| {
            big.write(|b| {
                b[..n].copy_from_slice(xs);
                if b.len() > n {
                    b[n] = alpha;
                }
            })
        })??;
        Ok(())
    }

    /// `(x, alpha) <- X`: the dof part into `x`, and alpha (from the last rank, on every rank).
    /// Collective.
    pub fn split(&self, big: &Vector, x: &mut Vector) -> Result<f64, DistributedError> {
        self.check_layout(x)?;
        let n = self.owned.len();
        let last = big.read(|b| {
            x.write(|xs| xs.copy_from_slice(&b[..n]))?;
            Ok::<f64, crate::petsc::Error>(b.get(n).copied().unwrap_or(0.0))
        })??;
        Ok(self.petsc.sum(if self.owns_border() { last } else { 0.0 }))
    }

    /// The bordered matrix, preallocated exactly and assembled once with zeros (so that its
    /// storage order is the pattern's). Collective.
    pub fn bordered_matrix(&self) -> Result<Matrix, DistributedError> {
        let n = self.num_global_dofs();
        let border = self.owns_border();
        let rows = self.bordered_rows();
        let cells_of = self.problem.cells_of_dofs();
        let mut scratch = Vec::new();
        let (mut diagonal, mut off) = (Vec::with_capacity(rows), Vec::with_capacity(rows));
        for r in self.owned.clone() {
            let row = cells_of.row(&self.problem, r, &mut scratch);
            let inside = row.iter().filter(|c| self.owned.contains(c)).count();
            diagonal.push(inside + usize::from(border));
            off.push(row.len() - inside + usize::from(!border));
        }
        if border {
            diagonal.push(self.owned.len() + 1);
            off.push(n - self.owned.len());
        }
        let mut j = Matrix::new(&self.petsc, rows, rows, &diagonal, &off)?;
        let mut cols: Vec<Int> = Vec::new();
        for r in self.owned.clone() {
            cols.clear();
            cols.extend(
                cells_of
                    .row(&self.problem, r, &mut scratch)
                    .iter()
                    .map(|&c| self.global(c) as Int),
            );
            cols.push(n as Int);
            j.add_values(&[self.global(r) as Int], &cols, &vec![0.0; cols.len()])?;
        }
        if border {
            cols.clear();
            cols.extend(0..=n as Int);
            j.add_values(&[n as Int], &cols, &vec![0.0; n + 1])?;
        }
        j.assemble()?;
        Ok(j)
    }

    /// `J = [K(x) c; w^T d]` into a matrix from [`Assembler::bordered_matrix`]; `c` and `w` are in
    /// the dof layout, `d` the same on every rank. Collective.
    pub fn bordered_tangent(
        &mut self,
        x: &Vector,
        c: &Vector,
        w: &Vector,
        d: f64,
        j: &mut Matrix,
    ) -> Result<(), DistributedError> {
        self.check_layout(c)?;
        self.check_layout(w)?;
        let n = self.num_global_dofs();
        let first = self.owned_global.start;
        if j.ownership_range()? != (first..first + self.bordered_rows()) {
            return Err(DistributedError::Layout(
                "the matrix is not this assembler's bordered one".into(),
            ));
        }
        let border = self.owns_border();
        let written = c.read(|cs| {
            w.read(|ws| {
                self.sum_at_then(
                    x,
                    j,
                    |problem, part, state, target| problem.tangent(state, Some(part), target),
                    |rows, owned| {
                        // Column n: the last stored entry of each owned row, in the diagonal block
                        // (column owned.len()) on the border's rank, else the off-diagonal block's
                        // (global column n, the largest).
                        let misplaced = || {
                            DistributedError::Layout(
                                "the border is not where J's pattern has it".into(),
                            )
                        };
                        for (i, &ci) in cs.iter().enumerate() {
                            let block = if border {
                                &mut rows.diagonal
                            } else {
                                match &mut rows.off_diagonal {
                                    Some((block, garray)) if garray.last() == Some(&(n as Int)) => {
                                        block
                                    }
                                    _ => return Err(misplaced()),
                                }
                            };
                            let end = block.row_ptr[i + 1] as usize;
                            let last = end
                                .checked_sub(1)
                                .filter(|&e| e >= block.row_ptr[i] as usize);
                            match last {
                                Some(e) if !border || block.col[e] == owned.len() as Int => {
                                    block.values[e] = ci;
                                }
                                _ => return Err(misplaced()),
                            }
                        }
                        if border {
                            // Row n's diagonal-block columns: the owned ones, then n.
                            let i = owned.len();
                            let block = &mut rows.diagonal;
                            let (start, end) =
                                (block.row_ptr[i] as usize, block.row_ptr[i + 1] as usize);
                            if end - start != owned.len() + 1 {
                                return Err(misplaced());
                            }
                            block.values[start..end - 1].copy_from_slice(ws);
                            block.values[end - 1] = d;
                        }
                        Ok(())
                    },
                )
            })
        });
        let summed = match written {
            Ok(Ok(r)) => r,
            Ok(Err(e)) | Err(e) => Err(e.into()),
        };
        let added = summed.and_then(|()| {
            self.add_ghost_rows(j)?;
            if !border {
                let cols: Vec<Int> = self.owned_global.clone().map(|c| c as Int).collect();
                w.read(|ws| j.add_values(&[n as Int], &cols, ws))??;
            }
            Ok(())
        });
        let finished = j.assemble();
        self.agree(added)?;
        Ok(finished?)
    }
}
