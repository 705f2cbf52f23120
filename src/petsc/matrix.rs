//! [`Matrix`]: a distributed sparse PETSc `Mat` (`MATMPIAIJ`) with exact preallocation.
use super::context::Petsc;
use super::error::{check, Error, Result};
use super::ffi;
use super::vector::Vector;
use super::Int;
use mpi::traits::*;
use std::ops::Range;

/// A sparse matrix whose rows are split over the ranks. Values go in on global indices
/// ([`Matrix::add_values`]), then [`Matrix::assemble`].
pub struct Matrix {
    pub(crate) raw: ffi::Mat,
    petsc: Petsc,
    /// A `Mat` PETSc lends for the duration of a callback: not destroyed on drop.
    borrowed: bool,
    /// The first error of [`Matrix::add_block`], reported by [`Matrix::assemble`].
    pending: Option<Error>,
    /// Index conversion buffer of `add_block`.
    scratch: Vec<Int>,
}

impl Matrix {
    /// A `local_rows x local_cols` block per rank (`MatCreateAIJ`), preallocated exactly: row `i`
    /// of this rank has `diagonal_nnz[i]` entries in this rank's own columns and `off_diagonal_nnz[i]`
    /// in other ranks' columns.
    pub fn new(
        petsc: &Petsc,
        local_rows: usize,
        local_cols: usize,
        diagonal_nnz: &[usize],
        off_diagonal_nnz: &[usize],
    ) -> Result<Matrix> {
        if diagonal_nnz.len() != local_rows || off_diagonal_nnz.len() != local_rows {
            return Err(Error::Usage(format!(
                "nonzero counts for {local_rows} rows expected"
            )));
        }
        let diagonal_nnz = to_int(diagonal_nnz)?;
        let off_diagonal_nnz = to_int(off_diagonal_nnz)?;
        let mut raw = std::ptr::null_mut();
        // SAFETY: the count arrays have `local_rows` entries; valid communicator and out-pointer.
        check(unsafe {
            ffi::MatCreateAIJ(
                petsc.raw_comm(),
                local_rows as Int,
                local_cols as Int,
                ffi::PETSC_DETERMINE,
                ffi::PETSC_DETERMINE,
                0,
                diagonal_nnz.as_ptr(),
                0,
                off_diagonal_nnz.as_ptr(),
                &mut raw,
            )
        })?;
        let m = Matrix {
            raw,
            petsc: petsc.clone(),
            borrowed: false,
            pending: None,
            scratch: Vec::new(),
        };
        // An entry outside the pattern is a bug in the caller: make it an error, not a slow malloc.
        check(unsafe {
            ffi::MatSetOption(m.raw, ffi::MAT_NEW_NONZERO_ALLOCATION_ERR, ffi::PETSC_TRUE)
        })?;
        Ok(m)
    }

    /// A zero matrix of the same layout and nonzero pattern, which it shares (`MatDuplicate`,
    /// `MAT_SHARE_NONZERO_PATTERN`: only the values are new, 8 B per stored entry). Collective.
    pub fn duplicate_pattern(&self) -> Result<Matrix> {
        let mut raw = std::ptr::null_mut();
        // SAFETY: live, assembled Mat; `raw` receives a new Mat owned by the result.
        check(unsafe { ffi::MatDuplicate(self.raw, ffi::MAT_SHARE_NONZERO_PATTERN, &mut raw) })?;
        Ok(Matrix {
            raw,
            petsc: self.petsc.clone(),
            borrowed: false,
            pending: None,
            scratch: Vec::new(),
        })
    }

    /// Like [`Matrix::new`], with the counts taken from a sparsity pattern: `pattern[i]` lists the
    /// global columns of this rank's `i`-th row (duplicates allowed). Collective.
    pub fn from_pattern<R: AsRef<[Int]>>(
        petsc: &Petsc,
        local_rows: usize,
        local_cols: usize,
        pattern: &[R],
    ) -> Result<Matrix> {
        if pattern.len() != local_rows {
            return Err(Error::Usage(format!(
                "pattern has {} rows, expected {local_rows}",
                pattern.len()
            )));
        }
        let cols = local_range(petsc, local_cols);
        let (mut d, mut o) = (
            Vec::with_capacity(local_rows),
            Vec::with_capacity(local_rows),
        );
        for row in pattern {
            let mut c = row.as_ref().to_vec();
            c.retain(|&j| j >= 0); // PETSc ignores negative indices
            c.sort_unstable();
            c.dedup();
            let inside = c.iter().filter(|&&j| cols.contains(&(j as usize))).count();
            d.push(inside);
            o.push(c.len() - inside);
        }
        Matrix::new(petsc, local_rows, local_cols, &d, &o)
    }

    /// Wraps a `Mat` PETSc lends for the duration of a callback.
    pub(crate) fn borrowed(petsc: &Petsc, raw: ffi::Mat) -> Matrix {
        Matrix {
            raw,
            petsc: petsc.clone(),
            borrowed: true,
            pending: None,
            scratch: Vec::new(),
        }
    }

    /// The handle this matrix was created with.
    pub fn petsc(&self) -> &Petsc {
        &self.petsc
    }

    /// Global rows `[start, end)` owned by this rank (`MatGetOwnershipRange`).
    pub fn ownership_range(&self) -> Result<Range<usize>> {
        let (mut lo, mut hi) = (0, 0);
        // SAFETY: live Mat, valid out-pointers.
        check(unsafe { ffi::MatGetOwnershipRange(self.raw, &mut lo, &mut hi) })?;
        Ok(lo as usize..hi as usize)
    }

    /// Global columns `[start, end)` of this rank's diagonal block (`MatGetOwnershipRangeColumn`).
    pub fn column_ownership_range(&self) -> Result<Range<usize>> {
        let (mut lo, mut hi) = (0, 0);
        // SAFETY: live Mat, valid out-pointers.
        check(unsafe { ffi::MatGetOwnershipRangeColumn(self.raw, &mut lo, &mut hi) })?;
        Ok(lo as usize..hi as usize)
    }

    /// Global (rows, columns) (`MatGetSize`).
    pub fn global_size(&self) -> Result<(usize, usize)> {
        let (mut m, mut n) = (0, 0);
        // SAFETY: live Mat, valid out-pointers.
        check(unsafe { ffi::MatGetSize(self.raw, &mut m, &mut n) })?;
        Ok((m as usize, n as usize))
    }

    /// Adds the dense block `values` (row-major, `rows.len() x cols.len()`) at global indices.
    /// Rows owned by other ranks are sent there at [`Matrix::assemble`].
    pub fn add_values(&mut self, rows: &[Int], cols: &[Int], values: &[f64]) -> Result<()> {
        self.values(rows, cols, values, ffi::ADD_VALUES)
    }

    /// Inserts the dense block `values` (row-major) at global indices, replacing what was there.
    pub fn set_values(&mut self, rows: &[Int], cols: &[Int], values: &[f64]) -> Result<()> {
        self.values(rows, cols, values, ffi::INSERT_VALUES)
    }

    fn values(
        &mut self,
        rows: &[Int],
        cols: &[Int],
        values: &[f64],
        mode: ffi::InsertMode,
    ) -> Result<()> {
        if values.len() != rows.len() * cols.len() {
            return Err(Error::Usage(format!(
                "{}x{} block but {} values",
                rows.len(),
                cols.len(),
                values.len()
            )));
        }
        // SAFETY: the slices have the lengths passed.
        check(unsafe {
            ffi::MatSetValues(
                self.raw,
                rows.len() as Int,
                rows.as_ptr(),
                cols.len() as Int,
                cols.as_ptr(),
                values.as_ptr(),
                mode,
            )
        })
    }

    /// [`Matrix::add_values`] with `usize` indices that never fails on the spot: the first error
    /// is kept and returned by the next [`Matrix::assemble`] (on every rank). For element loops
    /// behind an infallible "add element matrix" interface.
    pub fn add_block(&mut self, rows: &[usize], cols: &[usize], values: &[f64]) {
        if self.pending.is_some() {
            return;
        }
        let mut idx = std::mem::take(&mut self.scratch);
        idx.clear();
        // PETSc would silently skip an index that wrapped to a negative value: refuse it.
        let converted = rows
            .iter()
            .chain(cols)
            .try_for_each(|&i| Int::try_from(i).map(|i| idx.push(i)));
        let added = match converted {
            Ok(()) => self.add_values(&idx[..rows.len()], &idx[rows.len()..], values),
            Err(_) => Err(Error::Usage("index exceeds PetscInt".into())),
        };
        self.pending = added.err();
        self.scratch = idx;
    }

    /// Overwrites every stored value of the owned global rows `first, first + 1, ...`
    /// (`MatSetValuesRow`): row `first + i` gets `values[offsets[i]..offsets[i + 1]]`, in storage
    /// order, which for an assembled MPIAIJ matrix is the row's stored columns in increasing
    /// global order, all of them. A memory copy per row, for matrices whose pattern was set by an
    /// earlier assembly (every row length is checked first). Local; then [`Matrix::flush`] before
    /// adding values, or [`Matrix::assemble`].
    pub fn set_rows(&mut self, first: usize, offsets: &[usize], values: &[f64]) -> Result<()> {
        let rows = offsets.len().saturating_sub(1);
        let row = |i: usize| {
            Int::try_from(first + i)
                .map_err(|_| Error::Usage(format!("{} exceeds PetscInt", first + i)))
        };
        if offsets.last().is_some_and(|&e| e > values.len())
            || offsets.windows(2).any(|w| w[0] > w[1])
        {
            return Err(Error::Usage("row offsets beyond the values".into()));
        }
        // The stored lengths, while the matrix is assembled (MatSetValuesRow marks it not).
        for i in 0..rows {
            let (r, mut n, mut cols): (Int, Int, *const Int) = (row(i)?, 0, std::ptr::null());
            // SAFETY: live Mat; the columns are lent until MatRestoreRow (PETSc counts nothing
            // unless asked for columns or values).
            check(unsafe { ffi::MatGetRow(self.raw, r, &mut n, &mut cols, std::ptr::null_mut()) })?;
            let stored = n as usize; // MatRestoreRow sets the count to zero
            check(unsafe {
                ffi::MatRestoreRow(self.raw, r, &mut n, &mut cols, std::ptr::null_mut())
            })?;
            if stored != offsets[i + 1] - offsets[i] {
                return Err(Error::Usage(format!(
                    "row {} stores {stored} values, {} given",
                    first + i,
                    offsets[i + 1] - offsets[i]
                )));
            }
        }
        for i in 0..rows {
            // SAFETY: PETSc reads exactly the row's stored count of values, checked above.
            check(unsafe {
                ffi::MatSetValuesRow(self.raw, row(i)?, values[offsets[i]..].as_ptr())
            })?;
        }
        Ok(())
    }

    /// Lends this rank's rows of an assembled AIJ matrix in PETSc's own storage, values writable:
    /// the diagonal block (`MatMPIAIJGetSeqAIJ`'s `A`, or the matrix itself on one rank) and the
    /// off-diagonal block (`B`, with `garray`, the global numbers of its compacted columns), each
    /// as CSR arrays (`MatGetRowIJ`, `MatSeqAIJGetArray`), restored when `f` returns. For summing
    /// straight into the matrix; the structure cannot change. Local; then [`Matrix::assemble`]
    /// (entries added for other ranks' rows in between go through the stash as usual).
    pub fn with_local_rows<T>(&mut self, f: impl FnOnce(LocalRows<'_>) -> T) -> Result<T> {
        let mut assembled: ffi::PetscBool = ffi::PETSC_FALSE;
        // SAFETY: live Mat, valid out-pointer.
        check(unsafe { ffi::MatAssembled(self.raw, &mut assembled) })?;
        if assembled != ffi::PETSC_TRUE {
            return Err(Error::Usage("the matrix must be assembled".into()));
        }
        let is = |name: &[u8]| -> Result<bool> {
            let mut same: ffi::PetscBool = ffi::PETSC_FALSE;
            // SAFETY: live Mat (a PetscObject); `name` is NUL-terminated.
            check(unsafe {
                ffi::PetscObjectTypeCompare(
                    self.raw as ffi::PetscObject,
                    name.as_ptr().cast(),
                    &mut same,
                )
            })?;
            Ok(same == ffi::PETSC_TRUE)
        };
        let (diagonal, off) = if is(ffi::MATMPIAIJ)? {
            let (mut a, mut b, mut garray) =
                (std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null());
            // SAFETY: live MPIAIJ Mat; the blocks and garray stay the matrix's (not referenced).
            check(unsafe { ffi::MatMPIAIJGetSeqAIJ(self.raw, &mut a, &mut b, &mut garray) })?;
            (a, Some((b, garray)))
        } else if is(ffi::MATSEQAIJ)? {
            (self.raw, None)
        } else {
            return Err(Error::Usage("with_local_rows needs an AIJ matrix".into()));
        };
        let mut d = LentBlock::lend(diagonal)?;
        let mut o = match off {
            Some((b, garray)) => {
                let block = LentBlock::lend(b)?;
                let (mut rows, mut cols) = (0, 0);
                // SAFETY: live Mat, valid out-pointers.
                check(unsafe { ffi::MatGetSize(b, &mut rows, &mut cols) })?;
                let garray: &[Int] = if cols > 0 {
                    // SAFETY: after assembly B has one column per entry of garray.
                    unsafe { std::slice::from_raw_parts(garray, cols as usize) }
                } else {
                    &[]
                };
                Some((block, garray))
            }
            None => None,
        };
        let rows = LocalRows {
            diagonal: d.block(),
            off_diagonal: o.as_mut().map(|(b, g)| (b.block(), *g)),
        };
        Ok(f(rows))
    }

    /// An intermediate assembly (`MAT_FLUSH_ASSEMBLY`): sends stashed entries, and allows
    /// switching between inserting ([`Matrix::set_values`], [`Matrix::set_rows`]) and adding.
    /// Collective.
    pub fn flush(&mut self) -> Result<()> {
        // SAFETY: live Mat.
        check(unsafe { ffi::MatAssemblyBegin(self.raw, ffi::MAT_FLUSH_ASSEMBLY) })?;
        check(unsafe { ffi::MatAssemblyEnd(self.raw, ffi::MAT_FLUSH_ASSEMBLY) })
    }

    /// Finishes insertion (`MatAssemblyBegin/End`, final assembly); then reports, on every rank,
    /// an error kept by [`Matrix::add_block`] on any rank. Collective.
    pub fn assemble(&mut self) -> Result<()> {
        // SAFETY: live Mat.
        let assembled = check(unsafe { ffi::MatAssemblyBegin(self.raw, ffi::MAT_FINAL_ASSEMBLY) })
            .and_then(|()| {
                check(unsafe { ffi::MatAssemblyEnd(self.raw, ffi::MAT_FINAL_ASSEMBLY) })
            });
        self.petsc.agree_pending(self.pending.take())?;
        assembled
    }

    /// Sets every stored entry to zero, keeping the pattern (`MatZeroEntries`).
    pub fn zero_entries(&mut self) -> Result<()> {
        // SAFETY: live Mat.
        check(unsafe { ffi::MatZeroEntries(self.raw) })
    }

    /// `A += alpha B` for a matrix `B` of the same pattern (`MatAXPY`, `SAME_NONZERO_PATTERN`).
    /// Collective.
    pub fn axpy(&mut self, alpha: f64, b: &Matrix) -> Result<()> {
        // SAFETY: two live, assembled Mats.
        check(unsafe { ffi::MatAXPY(self.raw, alpha, b.raw, ffi::SAME_NONZERO_PATTERN) })
    }

    /// `A *= alpha` (`MatScale`).
    pub fn scale(&mut self, alpha: f64) -> Result<()> {
        // SAFETY: live, assembled Mat.
        check(unsafe { ffi::MatScale(self.raw, alpha) })
    }

    /// Symmetric Dirichlet conditions (`MatZeroRowsColumns`): zeroes the given global rows and
    /// columns, puts `diag` on their diagonal; with `x` (the prescribed values) and `b`, moves the
    /// known columns to `b` and sets `b[rows] = diag * x[rows]`. Collective; assembled matrix.
    pub fn zero_rows_columns(
        &mut self,
        rows: &[Int],
        diag: f64,
        x_b: Option<(&Vector, &mut Vector)>,
    ) -> Result<()> {
        let (x, b) = match x_b {
            Some((x, b)) => (x.raw, b.raw),
            None => (std::ptr::null_mut(), std::ptr::null_mut()),
        };
        // SAFETY: live Mat and Vecs (or null, which PETSc accepts).
        check(unsafe {
            ffi::MatZeroRowsColumns(self.raw, rows.len() as Int, rows.as_ptr(), diag, x, b)
        })
    }

    /// Declares the matrix symmetric (`MAT_SYMMETRIC`, kept through value changes), which Cholesky
    /// and SLEPc's symmetric solvers rely on.
    pub fn set_symmetric(&mut self, symmetric: bool) -> Result<()> {
        let flag = if symmetric {
            ffi::PETSC_TRUE
        } else {
            ffi::PETSC_FALSE
        };
        // SAFETY: live Mat.
        check(unsafe { ffi::MatSetOption(self.raw, ffi::MAT_SYMMETRIC, flag) })?;
        check(unsafe { ffi::MatSetOption(self.raw, ffi::MAT_SYMMETRY_ETERNAL, flag) })
    }

    /// Attaches a null space (`MatNullSpaceCreate` + `MatSetNullSpace`): the constant vector if
    /// `constant`, plus `vectors` (orthonormal). Krylov solvers then project it out.
    pub fn set_nullspace(&mut self, constant: bool, vectors: &[&Vector]) -> Result<()> {
        let raws: Vec<ffi::Vec> = vectors.iter().map(|v| v.raw).collect();
        let flag = if constant {
            ffi::PETSC_TRUE
        } else {
            ffi::PETSC_FALSE
        };
        let mut sp = std::ptr::null_mut();
        // SAFETY: `raws` holds live Vecs; the Mat keeps its own reference to the null space.
        check(unsafe {
            ffi::MatNullSpaceCreate(
                self.petsc.raw_comm(),
                flag,
                raws.len() as Int,
                raws.as_ptr(),
                &mut sp,
            )
        })?;
        let set = check(unsafe { ffi::MatSetNullSpace(self.raw, sp) });
        check(unsafe { ffi::MatNullSpaceDestroy(&mut sp) })?;
        set
    }

    /// Vectors laid out for `y = A x`: (x like the columns, y like the rows) (`MatCreateVecs`).
    pub fn create_vectors(&self) -> Result<(Vector, Vector)> {
        let (mut r, mut l) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: live Mat, valid out-pointers; both Vecs are owned below.
        check(unsafe { ffi::MatCreateVecs(self.raw, &mut r, &mut l) })?;
        Ok((
            Vector::from_raw(&self.petsc, r),
            Vector::from_raw(&self.petsc, l),
        ))
    }

    /// The stored columns and values of global row `row`, which this rank must own
    /// (`MatGetRow`/`MatRestoreRow`; assembled matrix).
    pub fn row(&self, row: usize) -> Result<(Vec<usize>, Vec<f64>)> {
        let r = Int::try_from(row).map_err(|_| Error::Usage(format!("{row} exceeds PetscInt")))?;
        let (mut n, mut cols, mut vals): (Int, *const Int, *const f64) =
            (0, std::ptr::null(), std::ptr::null());
        // SAFETY: live, assembled Mat; PETSc lends `n` columns and values until MatRestoreRow.
        check(unsafe { ffi::MatGetRow(self.raw, r, &mut n, &mut cols, &mut vals) })?;
        let copied = if n > 0 {
            let (c, v) = unsafe {
                (
                    std::slice::from_raw_parts(cols, n as usize),
                    std::slice::from_raw_parts(vals, n as usize),
                )
            };
            (c.iter().map(|&j| j as usize).collect(), v.to_vec())
        } else {
            (Vec::new(), Vec::new())
        };
        check(unsafe { ffi::MatRestoreRow(self.raw, r, &mut n, &mut cols, &mut vals) })?;
        Ok(copied)
    }

    /// Storage statistics summed over the ranks (`MatGetInfo`, `MAT_GLOBAL_SUM`): after exact
    /// preallocation `mallocs` is 0 and `nonzeros_allocated == nonzeros_used`. Collective.
    pub fn info(&self) -> Result<MatrixInfo> {
        // SAFETY: MatInfo is plain old data; live Mat, valid out-pointer.
        let mut info: ffi::MatInfo = unsafe { std::mem::zeroed() };
        check(unsafe { ffi::MatGetInfo(self.raw, ffi::MAT_GLOBAL_SUM, &mut info) })?;
        Ok(MatrixInfo {
            nonzeros_allocated: info.nz_allocated as u64,
            nonzeros_used: info.nz_used as u64,
            mallocs: info.mallocs as u64,
            memory_bytes: info.memory as u64,
        })
    }

    /// `y = A x` (`MatMult`). Collective.
    pub fn mult(&self, x: &Vector, y: &mut Vector) -> Result<()> {
        // SAFETY: live Mat and Vecs.
        check(unsafe { ffi::MatMult(self.raw, x.raw, y.raw) })
    }
}

/// One block of this rank's rows in CSR form (PETSc's own arrays): row `i`'s columns are
/// `col[row_ptr[i]..row_ptr[i + 1]]`, increasing, and its values the same range of `values`.
pub struct BlockMut<'a> {
    pub row_ptr: &'a [Int],
    pub col: &'a [Int],
    pub values: &'a mut [f64],
}

/// [`Matrix::with_local_rows`]: this rank's rows of an AIJ matrix.
pub struct LocalRows<'a> {
    /// The columns of this rank's column range, numbered from its start.
    pub diagonal: BlockMut<'a>,
    /// The other columns, numbered as positions in the slice beside it (their global numbers,
    /// increasing); `None` on one rank.
    pub off_diagonal: Option<(BlockMut<'a>, &'a [Int])>,
}

/// A SeqAIJ block's arrays, lent until drop (`MatRestoreRowIJ`, `MatSeqAIJRestoreArray`).
struct LentBlock {
    mat: ffi::Mat,
    rows: Int,
    row_ptr: *const Int,
    col: *const Int,
    values: *mut f64,
}

impl LentBlock {
    fn lend(mat: ffi::Mat) -> Result<LentBlock> {
        let (mut rows, mut row_ptr, mut col, mut done) =
            (0, std::ptr::null(), std::ptr::null(), ffi::PETSC_FALSE);
        // SAFETY: live SeqAIJ Mat; unshifted, non-symmetric, uncompressed: PETSc lends its own
        // arrays (no copy) until MatRestoreRowIJ.
        check(unsafe {
            ffi::MatGetRowIJ(
                mat,
                0,
                ffi::PETSC_FALSE,
                ffi::PETSC_FALSE,
                &mut rows,
                &mut row_ptr,
                &mut col,
                &mut done,
            )
        })?;
        if done != ffi::PETSC_TRUE {
            return Err(Error::Usage("MatGetRowIJ gave no rows".into()));
        }
        let mut lent = LentBlock {
            mat,
            rows,
            row_ptr,
            col,
            values: std::ptr::null_mut(),
        };
        // SAFETY: live SeqAIJ Mat; restored in drop.
        check(unsafe { ffi::MatSeqAIJGetArray(mat, &mut lent.values) })?;
        Ok(lent)
    }

    fn block(&mut self) -> BlockMut<'_> {
        let n = self.rows as usize;
        // SAFETY: PETSc lent n + 1 row offsets and row_ptr[n] columns and values, alive until
        // drop; the values are written through this one borrow only.
        unsafe {
            let row_ptr = std::slice::from_raw_parts(self.row_ptr, n + 1);
            let nnz = row_ptr[n] as usize;
            let (col, values): (&[Int], &mut [f64]) = if nnz > 0 {
                (
                    std::slice::from_raw_parts(self.col, nnz),
                    std::slice::from_raw_parts_mut(self.values, nnz),
                )
            } else {
                (&[], &mut [])
            };
            BlockMut {
                row_ptr,
                col,
                values,
            }
        }
    }
}

impl Drop for LentBlock {
    fn drop(&mut self) {
        let mut done = ffi::PETSC_FALSE;
        // SAFETY: returns what `lend` borrowed from the live Mat.
        unsafe {
            if !self.values.is_null() {
                ffi::MatSeqAIJRestoreArray(self.mat, &mut self.values);
            }
            ffi::MatRestoreRowIJ(
                self.mat,
                0,
                ffi::PETSC_FALSE,
                ffi::PETSC_FALSE,
                &mut self.rows,
                &mut self.row_ptr,
                &mut self.col,
                &mut done,
            );
        }
    }
}

/// [`Matrix::info`]: global storage statistics of a matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MatrixInfo {
    pub nonzeros_allocated: u64,
    pub nonzeros_used: u64,
    /// Allocations during `MatSetValues` (0 when the preallocation was exact).
    pub mallocs: u64,
    pub memory_bytes: u64,
}

/// Counts or indices as `PetscInt`, refusing values beyond its (32-bit) range.
fn to_int(v: &[usize]) -> Result<Vec<Int>> {
    v.iter()
        .map(|&x| Int::try_from(x).map_err(|_| Error::Usage(format!("{x} exceeds PetscInt"))))
        .collect()
}

/// This rank's block `[start, end)` when each rank has `local` consecutive indices (rsmpi exscan).
pub fn local_range(petsc: &Petsc, local: usize) -> Range<usize> {
    let mine = local as u64;
    let mut before = 0u64;
    petsc
        .comm()
        .exclusive_scan_into(&mine, &mut before, mpi::collective::SystemOperation::sum());
    // MPI leaves the result on rank 0 undefined.
    let start = if petsc.rank() == 0 {
        0
    } else {
        before as usize
    };
    start..start + local
}

impl Drop for Matrix {
    fn drop(&mut self) {
        if !self.borrowed {
            // SAFETY: we own this reference; PETSc frees the Mat when its count reaches zero.
            unsafe { ffi::MatDestroy(&mut self.raw) };
        }
    }
}
