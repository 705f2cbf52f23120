//! [`Vector`]: a PETSc `Vec` distributed over the communicator (`VECMPI`).
use super::context::Petsc;
use super::error::{check, Error, Result};
use super::ffi;
use super::Int;
use std::ops::Range;

/// A distributed vector of `f64`. Each rank owns a contiguous block ([`Vector::ownership_range`]).
pub struct Vector {
    pub(crate) raw: ffi::Vec,
    petsc: Petsc,
    /// A `Vec` PETSc lent to a callback: not destroyed on drop.
    borrowed: bool,
    /// The first error of [`Vector::add_block`], reported by [`Vector::assemble`].
    pending: Option<Error>,
}

/// Restores an array taken with `VecGetArray[Read]` even if the closure using it panics.
struct ArrayGuard {
    vec: ffi::Vec,
    ptr: *mut f64,
    read_only: bool,
}

impl Drop for ArrayGuard {
    fn drop(&mut self) {
        // SAFETY: `ptr` came from the matching VecGetArray[Read] on `vec`.
        unsafe {
            if self.read_only {
                let mut p = self.ptr as *const f64;
                ffi::VecRestoreArrayRead(self.vec, &mut p);
            } else {
                ffi::VecRestoreArray(self.vec, &mut self.ptr);
            }
        }
    }
}

impl Vector {
    /// A vector with `local` entries on this rank (`VecCreateMPI`, global size summed).
    pub fn new(petsc: &Petsc, local: usize) -> Result<Vector> {
        let mut raw = std::ptr::null_mut();
        // SAFETY: valid communicator and out-pointer.
        check(unsafe {
            ffi::VecCreateMPI(
                petsc.raw_comm(),
                local as Int,
                ffi::PETSC_DETERMINE,
                &mut raw,
            )
        })?;
        Ok(Vector::from_raw(petsc, raw))
    }

    /// A vector of `global` entries split by PETSc (`PETSC_DECIDE` local sizes).
    pub fn with_global_size(petsc: &Petsc, global: usize) -> Result<Vector> {
        let mut raw = std::ptr::null_mut();
        // SAFETY: valid communicator and out-pointer.
        check(unsafe {
            ffi::VecCreateMPI(petsc.raw_comm(), ffi::PETSC_DECIDE, global as Int, &mut raw)
        })?;
        Ok(Vector::from_raw(petsc, raw))
    }

    /// Takes ownership of a `Vec` created by PETSc.
    pub(crate) fn from_raw(petsc: &Petsc, raw: ffi::Vec) -> Vector {
        Vector {
            raw,
            petsc: petsc.clone(),
            borrowed: false,
            pending: None,
        }
    }

    /// Wraps a `Vec` PETSc lends for the duration of a callback.
    pub(crate) fn borrowed(petsc: &Petsc, raw: ffi::Vec) -> Vector {
        Vector {
            raw,
            petsc: petsc.clone(),
            borrowed: true,
            pending: None,
        }
    }

    /// The handle this vector was created with.
    pub fn petsc(&self) -> &Petsc {
        &self.petsc
    }

    /// A new vector with the same layout, entries zero (`VecDuplicate`).
    pub fn duplicate(&self) -> Result<Vector> {
        let mut raw = std::ptr::null_mut();
        // SAFETY: self.raw is a live Vec.
        check(unsafe { ffi::VecDuplicate(self.raw, &mut raw) })?;
        let mut v = Vector::from_raw(&self.petsc, raw);
        v.set(0.0)?;
        Ok(v)
    }

    /// Global indices `[start, end)` owned by this rank (`VecGetOwnershipRange`).
    pub fn ownership_range(&self) -> Result<Range<usize>> {
        let (mut lo, mut hi) = (0, 0);
        // SAFETY: live Vec, valid out-pointers.
        check(unsafe { ffi::VecGetOwnershipRange(self.raw, &mut lo, &mut hi) })?;
        Ok(lo as usize..hi as usize)
    }

    /// The global size (`VecGetSize`).
    pub fn global_size(&self) -> Result<usize> {
        let mut n = 0;
        // SAFETY: live Vec, valid out-pointer.
        check(unsafe { ffi::VecGetSize(self.raw, &mut n) })?;
        Ok(n as usize)
    }

    /// Sets every entry to `alpha` (`VecSet`).
    pub fn set(&mut self, alpha: f64) -> Result<()> {
        // SAFETY: live Vec.
        check(unsafe { ffi::VecSet(self.raw, alpha) })
    }

    /// Inserts `values` at global `indices` (any rank's); call [`Vector::assemble`] afterwards.
    pub fn set_values(&mut self, indices: &[Int], values: &[f64]) -> Result<()> {
        self.values(indices, values, ffi::INSERT_VALUES)
    }

    /// Adds `values` at global `indices` (any rank's); call [`Vector::assemble`] afterwards.
    pub fn add_values(&mut self, indices: &[Int], values: &[f64]) -> Result<()> {
        self.values(indices, values, ffi::ADD_VALUES)
    }

    fn values(&mut self, indices: &[Int], values: &[f64], mode: ffi::InsertMode) -> Result<()> {
        if indices.len() != values.len() {
            return Err(Error::Usage(format!(
                "{} indices but {} values",
                indices.len(),
                values.len()
            )));
        }
        // SAFETY: both slices have `indices.len()` entries.
        check(unsafe {
            ffi::VecSetValues(
                self.raw,
                indices.len() as Int,
                indices.as_ptr(),
                values.as_ptr(),
                mode,
            )
        })
    }

    /// [`Vector::add_values`] with `usize` indices that never fails on the spot: the first error
    /// is kept and returned by the next [`Vector::assemble`] (on every rank).
    pub fn add_block(&mut self, indices: &[usize], values: &[f64]) {
        if self.pending.is_none() {
            // PETSc would silently skip an index that wrapped to a negative value: refuse it.
            let added = match indices
                .iter()
                .map(|&i| Int::try_from(i))
                .collect::<std::result::Result<Vec<Int>, _>>()
            {
                Ok(idx) => self.add_values(&idx, values),
                Err(_) => Err(Error::Usage("index exceeds PetscInt".into())),
            };
            self.pending = added.err();
        }
    }

    /// Sends off-rank entries to their owners (`VecAssemblyBegin/End`); then reports, on every
    /// rank, an error kept by [`Vector::add_block`] on any rank. Collective.
    pub fn assemble(&mut self) -> Result<()> {
        // SAFETY: live Vec.
        let assembled = check(unsafe { ffi::VecAssemblyBegin(self.raw) })
            .and_then(|()| check(unsafe { ffi::VecAssemblyEnd(self.raw) }));
        self.petsc.agree_pending(self.pending.take())?;
        assembled
    }

    /// Runs `f` on this rank's entries (`VecGetArrayRead`).
    pub fn read<R>(&self, f: impl FnOnce(&[f64]) -> R) -> Result<R> {
        let n = self.local_size()?;
        let mut p: *const f64 = std::ptr::null();
        // SAFETY: live Vec; the guard restores the array.
        check(unsafe { ffi::VecGetArrayRead(self.raw, &mut p) })?;
        let guard = ArrayGuard {
            vec: self.raw,
            ptr: p as *mut f64,
            read_only: true,
        };
        // SAFETY: PETSc's local array has `n` entries and stays valid until restored.
        let slice = if n == 0 {
            &[][..]
        } else {
            unsafe { std::slice::from_raw_parts(guard.ptr, n) }
        };
        Ok(f(slice))
    }

    /// Runs `f` on this rank's entries, writable (`VecGetArray`).
    pub fn write<R>(&mut self, f: impl FnOnce(&mut [f64]) -> R) -> Result<R> {
        let n = self.local_size()?;
        let mut p: *mut f64 = std::ptr::null_mut();
        // SAFETY: live Vec, borrowed mutably; the guard restores the array.
        check(unsafe { ffi::VecGetArray(self.raw, &mut p) })?;
        let guard = ArrayGuard {
            vec: self.raw,
            ptr: p,
            read_only: false,
        };
        // SAFETY: as in `read`, and `&mut self` makes the access exclusive.
        let slice = if n == 0 {
            &mut [][..]
        } else {
            unsafe { std::slice::from_raw_parts_mut(guard.ptr, n) }
        };
        Ok(f(slice))
    }

    /// A copy of this rank's entries.
    pub fn local_values(&self) -> Result<Vec<f64>> {
        self.read(|s| s.to_vec())
    }

    /// Number of entries on this rank (`VecGetLocalSize`).
    pub fn local_size(&self) -> Result<usize> {
        let mut n = 0;
        // SAFETY: live Vec, valid out-pointer.
        check(unsafe { ffi::VecGetLocalSize(self.raw, &mut n) })?;
        Ok(n as usize)
    }

    /// All entries on every rank (`VecScatterCreateToAll`). Collective; for small vectors.
    pub fn to_vec_all(&self) -> Result<Vec<f64>> {
        let (mut ctx, mut all) = (std::ptr::null_mut(), std::ptr::null_mut());
        // SAFETY: live Vec; `ctx` and `all` are destroyed below on every path.
        check(unsafe { ffi::VecScatterCreateToAll(self.raw, &mut ctx, &mut all) })?;
        let all = Vector::from_raw(&self.petsc, all);
        let result =
            super::scatter::scatter_forward(ctx, self, &all).and_then(|()| all.local_values());
        // SAFETY: ctx was created above and is not used after.
        check(unsafe { ffi::VecScatterDestroy(&mut ctx) })?;
        result
    }

    /// Copies `other`'s entries into this vector (`VecCopy`; same layout).
    pub fn copy_from(&mut self, other: &Vector) -> Result<()> {
        // SAFETY: two live Vecs.
        check(unsafe { ffi::VecCopy(other.raw, self.raw) })
    }

    /// `self += alpha * x` (`VecAXPY`).
    pub fn axpy(&mut self, alpha: f64, x: &Vector) -> Result<()> {
        // SAFETY: two live Vecs.
        check(unsafe { ffi::VecAXPY(self.raw, alpha, x.raw) })
    }

    /// `self *= alpha` (`VecScale`).
    pub fn scale(&mut self, alpha: f64) -> Result<()> {
        // SAFETY: live Vec.
        check(unsafe { ffi::VecScale(self.raw, alpha) })
    }

    /// The dot product with `other` (`VecDot`). Collective.
    pub fn dot(&self, other: &Vector) -> Result<f64> {
        let mut d = 0.0;
        // SAFETY: two live Vecs, valid out-pointer.
        check(unsafe { ffi::VecDot(self.raw, other.raw, &mut d) })?;
        Ok(d)
    }

    /// The 2-norm (`VecNorm`, `NORM_2`). Collective.
    pub fn norm(&self) -> Result<f64> {
        let mut n = 0.0;
        // SAFETY: live Vec, valid out-pointer.
        check(unsafe { ffi::VecNorm(self.raw, ffi::NORM_2, &mut n) })?;
        Ok(n)
    }
}

impl Drop for Vector {
    fn drop(&mut self) {
        if !self.borrowed {
            // SAFETY: we own this reference; PETSc frees the Vec when its count reaches zero.
            unsafe { ffi::VecDestroy(&mut self.raw) };
        }
    }
}
