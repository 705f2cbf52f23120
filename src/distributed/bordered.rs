//! The bordered system of continuation: the unknowns `X = (x, alpha)` and one more equation (a
//! constraint on the path), `n + 1` rows of which row and column `n` live on the last rank:
//!
//! ```text
//! J = [ K(x)  c ]      X = [ x     ]     K: the problem's tangent (this assembler's local sums)
//!     [ w^T   d ]          [ alpha ]     c: a column (dR/dalpha), w: a row, d: the corner
//! ```
//! J's pattern is the tangent's with column n added to every row, plus the dense row n. Each
//! assembly takes the same fast path as [`Assembler::tangent`]: an owned row, now with its border
//! entry last (column n is the largest), is one copy into PETSc's storage; ghost rows go through
//! the stash, and so do the other ranks' pieces of w into row n. MUMPS orders the dense row and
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
        if self.numbering.is_some() {
            return Err(DistributedError::Layout(
                "the bordered system is built for whole problems, not pieces".into(),
            ));
        }
        let n = self.problem.num_dofs();
        let border = self.owns_border();
        let rows = self.bordered_rows();
        let mut diagonal: Vec<usize> = self
            .diagonal_nnz
            .iter()
            .map(|d| d + usize::from(border))
            .collect();
        let mut off: Vec<usize> = self
            .off_diagonal_nnz
            .iter()
            .map(|o| o + usize::from(!border))
            .collect();
        if border {
            diagonal.push(self.owned.len() + 1);
            off.push(n - self.owned.len());
        }
        let mut j = Matrix::new(&self.petsc, rows, rows, &diagonal, &off)?;
        let mut cols: Vec<Int> = Vec::new();
        for r in self.owned.clone() {
            cols.clear();
            cols.extend(self.local.pattern.row(r).iter().map(|&c| c as Int));
            cols.push(n as Int);
            j.add_values(&[r as Int], &cols, &vec![0.0; cols.len()])?;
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
        if self.numbering.is_some() {
            return Err(DistributedError::Layout(
                "the bordered system is built for whole problems, not pieces".into(),
            ));
        }
        self.check_layout(c)?;
        self.check_layout(w)?;
        let n = self.problem.num_dofs();
        if j.ownership_range()? != (self.owned.start..self.owned.start + self.bordered_rows()) {
            return Err(DistributedError::Layout(
                "the matrix is not this assembler's bordered one".into(),
            ));
        }
        let summed = self.sum_tangent(x);
        let owned = self.owned.clone();
        let copied = summed.and_then(|()| {
            let pattern = &self.local.pattern;
            let values = &self.local.values;
            let start = pattern.row_ptr[owned.start];
            let stored = pattern.row_ptr[owned.end] - start + owned.len();
            let mut buffer =
                Vec::with_capacity(stored + if self.owns_border() { n + 1 } else { 0 });
            let mut offsets = Vec::with_capacity(owned.len() + 2);
            offsets.push(0);
            c.read(|cs| {
                for (i, r) in owned.clone().enumerate() {
                    buffer.extend_from_slice(&values[pattern.row_ptr[r]..pattern.row_ptr[r + 1]]);
                    buffer.push(cs[i]);
                    offsets.push(buffer.len());
                }
            })?;
            if self.owns_border() {
                let base = buffer.len();
                buffer.resize(base + n + 1, 0.0);
                w.read(|ws| buffer[base + owned.start..base + owned.end].copy_from_slice(ws))?;
                buffer[base + n] = d;
                offsets.push(buffer.len());
            }
            Ok(j.set_rows(owned.start, &offsets, &buffer)?)
        });
        let flushed = j.flush();
        let added = match (&copied, flushed) {
            (Ok(()), Ok(())) => self.add_ghost_rows(j).and_then(|()| {
                if self.owns_border() {
                    return Ok(());
                }
                let cols: Vec<Int> = owned.clone().map(|c| c as Int).collect();
                Ok(w.read(|ws| j.add_values(&[n as Int], &cols, ws))??)
            }),
            (_, Err(e)) => Err(e.into()),
            (Err(_), _) => Ok(()),
        };
        let copied = copied.and(added);
        let finished = j.assemble();
        self.agree(copied)?;
        Ok(finished?)
    }
}
