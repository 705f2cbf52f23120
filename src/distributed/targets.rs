//! fem's element targets on PETSc objects.
//!
//! - [`MatrixBlocks`]: element matrices into a `Mat` by `MatSetValues(ADD_VALUES)`; rows of other
//!   ranks go through PETSc's stash, errors are kept until `Matrix::assemble`.
//! - [`OwnedAndStash`]: element vectors into this rank's array of a `Vec` directly, entries of
//!   other ranks' rows collected into one buffer and added (through the stash) once at the end:
//!   no per-element FFI call or allocation.
use crate::fem::{MatrixTarget, VectorTarget};
use crate::petsc::{Int, Matrix};
use std::ops::Range;

/// The fem matrix target on a PETSc matrix.
pub struct MatrixBlocks<'a>(pub &'a mut Matrix);

impl MatrixTarget for MatrixBlocks<'_> {
    #[inline]
    fn add_matrix(&mut self, rows: &[usize], cols: &[usize], values: &[f64]) {
        self.0.add_block(rows, cols, values);
    }
}

/// The fem vector target on this rank's entries `local` (global rows `owned`) of a PETSc vector;
/// other rows go to `(off_rows, off_values)`.
pub struct OwnedAndStash<'a> {
    pub owned: Range<usize>,
    pub local: &'a mut [f64],
    pub off_rows: &'a mut Vec<Int>,
    pub off_values: &'a mut Vec<f64>,
}

impl VectorTarget for OwnedAndStash<'_> {
    #[inline]
    fn add_vector(&mut self, rows: &[usize], values: &[f64]) {
        for (&r, &v) in rows.iter().zip(values) {
            if self.owned.contains(&r) {
                self.local[r - self.owned.start] += v;
            } else {
                // Dof numbers were checked against PetscInt when the assembler was made.
                self.off_rows.push(r as Int);
                self.off_values.push(v);
            }
        }
    }
}
