//! Where assembled element contributions go.
//!
//! The assembler hands each cell's local matrix (row-major, `rows.len() x cols.len()`) or local
//! vector to a target with global indices, as PETSc's `MatSetValues(ADD_VALUES)` and
//! `VecSetValues(ADD_VALUES)` take them. Tests use a dense nalgebra matrix or [`CsrMatrix`];
//! the PETSc bridge implements [`MatrixTarget`] for its `Mat`.

use nalgebra::DMatrix;

/// A matrix that accumulates element matrices.
pub trait MatrixTarget {
    /// Adds `values[i * cols.len() + j]` to entry `(rows[i], cols[j])`.
    fn add_matrix(&mut self, rows: &[usize], cols: &[usize], values: &[f64]);
}

/// A vector that accumulates element vectors.
pub trait VectorTarget {
    /// Adds `values[i]` to entry `rows[i]`.
    fn add_vector(&mut self, rows: &[usize], values: &[f64]);
}

impl VectorTarget for [f64] {
    #[inline]
    fn add_vector(&mut self, rows: &[usize], values: &[f64]) {
        for (&r, &v) in rows.iter().zip(values) {
            self[r] += v;
        }
    }
}

impl VectorTarget for Vec<f64> {
    #[inline]
    fn add_vector(&mut self, rows: &[usize], values: &[f64]) {
        self.as_mut_slice().add_vector(rows, values)
    }
}

impl MatrixTarget for DMatrix<f64> {
    fn add_matrix(&mut self, rows: &[usize], cols: &[usize], values: &[f64]) {
        let n = cols.len();
        for (i, &r) in rows.iter().enumerate() {
            for (j, &c) in cols.iter().enumerate() {
                self[(r, c)] += values[i * n + j];
            }
        }
    }
}

/// Read access to the state's dof values by global index: the whole vector in serial, or one
/// part's owned and ghost values ([`GhostedValues`]) when each part assembles its own cells.
pub trait DofValues {
    /// The global number of dofs.
    fn num_dofs(&self) -> usize;
    /// The value of global dof `d` (only dofs the assembling cells touch are read).
    fn value(&self, d: usize) -> f64;
}

impl DofValues for [f64] {
    fn num_dofs(&self) -> usize {
        self.len()
    }
    #[inline(always)]
    fn value(&self, d: usize) -> f64 {
        self[d]
    }
}

impl DofValues for Vec<f64> {
    fn num_dofs(&self) -> usize {
        self.len()
    }
    #[inline(always)]
    fn value(&self, d: usize) -> f64 {
        self[d]
    }
}

/// One part's view of the state, laid out like a PETSc ghosted vector's local form: the owned
/// range's values, then the values of the part's (sorted) ghost dofs.
#[derive(Debug, Clone)]
pub struct GhostedValues<'a> {
    pub num_dofs: usize,
    pub owned: std::ops::Range<usize>,
    pub owned_values: &'a [f64],
    pub ghosts: &'a [usize],
    pub ghost_values: &'a [f64],
}

impl DofValues for GhostedValues<'_> {
    fn num_dofs(&self) -> usize {
        self.num_dofs
    }
    /// NaN for a dof the part neither owns nor ghosts (so a missing ghost cannot pass unnoticed).
    #[inline]
    fn value(&self, d: usize) -> f64 {
        if self.owned.contains(&d) {
            self.owned_values[d - self.owned.start]
        } else {
            self.ghosts
                .binary_search(&d)
                .map_or(f64::NAN, |k| self.ghost_values[k])
        }
    }
}

/// The sparsity pattern of a square matrix: sorted column indices per row.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CsrPattern {
    pub row_ptr: Vec<usize>,
    pub col: Vec<usize>,
}

impl CsrPattern {
    pub fn num_rows(&self) -> usize {
        self.row_ptr.len() - 1
    }

    pub fn nnz(&self) -> usize {
        self.col.len()
    }

    /// The columns of row `r`.
    pub fn row(&self, r: usize) -> &[usize] {
        &self.col[self.row_ptr[r]..self.row_ptr[r + 1]]
    }

    /// Per row of `owned`, the number of columns inside and outside `owned`: the exact
    /// diagonal/off-diagonal preallocation of a PETSc MPIAIJ matrix whose rank owns that range.
    pub fn block_counts(&self, owned: std::ops::Range<usize>) -> (Vec<usize>, Vec<usize>) {
        owned
            .clone()
            .map(|r| {
                let inside = self.row(r).iter().filter(|c| owned.contains(c)).count();
                (inside, self.row(r).len() - inside)
            })
            .unzip()
    }
}

/// A compressed-sparse-row matrix with a fixed pattern.
#[derive(Debug, Clone, PartialEq)]
pub struct CsrMatrix {
    pub pattern: CsrPattern,
    pub values: Vec<f64>,
}

impl CsrMatrix {
    /// The zero matrix with `pattern`.
    pub fn zeros(pattern: CsrPattern) -> Self {
        let nnz = pattern.nnz();
        CsrMatrix {
            pattern,
            values: vec![0.0; nnz],
        }
    }

    /// Entry (r, c), zero outside the pattern.
    pub fn get(&self, r: usize, c: usize) -> f64 {
        let row = self.pattern.row(r);
        row.binary_search(&c)
            .map_or(0.0, |k| self.values[self.pattern.row_ptr[r] + k])
    }

    pub fn to_dense(&self) -> DMatrix<f64> {
        let n = self.pattern.num_rows();
        let mut m = DMatrix::zeros(n, n);
        for r in 0..n {
            for k in self.pattern.row_ptr[r]..self.pattern.row_ptr[r + 1] {
                m[(r, self.pattern.col[k])] = self.values[k];
            }
        }
        m
    }

    /// y = A x.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        (0..self.pattern.num_rows())
            .map(|r| {
                (self.pattern.row_ptr[r]..self.pattern.row_ptr[r + 1])
                    .map(|k| self.values[k] * x[self.pattern.col[k]])
                    .sum()
            })
            .collect()
    }
}

/// Largest local system the merge-insertion path handles on the stack.
const MAX_LOCAL: usize = 32;

impl MatrixTarget for CsrMatrix {
    /// Sorts the local columns once, then walks each global row once (merge), so adding an
    /// element matrix costs O(rows x (row length + local size)) without searching.
    fn add_matrix(&mut self, rows: &[usize], cols: &[usize], values: &[f64]) {
        let n = cols.len();
        if n > MAX_LOCAL {
            for (i, &r) in rows.iter().enumerate() {
                for (j, &c) in cols.iter().enumerate() {
                    let row = self.pattern.row(r);
                    let k = row
                        .binary_search(&c)
                        .expect("entry outside the CSR pattern");
                    self.values[self.pattern.row_ptr[r] + k] += values[i * n + j];
                }
            }
            return;
        }
        let mut order = [0usize; MAX_LOCAL];
        for (j, o) in order.iter_mut().enumerate().take(n) {
            *o = j;
        }
        order[..n].sort_unstable_by_key(|&j| cols[j]);
        for (i, &r) in rows.iter().enumerate() {
            let (start, end) = (self.pattern.row_ptr[r], self.pattern.row_ptr[r + 1]);
            let row_cols = &self.pattern.col[start..end];
            let row_vals = &mut self.values[start..end];
            let local = &values[i * n..(i + 1) * n];
            let mut k = 0;
            for &j in &order[..n] {
                let c = cols[j];
                while row_cols[k] < c {
                    k += 1;
                }
                debug_assert_eq!(row_cols[k], c, "entry outside the CSR pattern");
                row_vals[k] += local[j];
            }
        }
    }
}
