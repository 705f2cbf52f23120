//! [`IndexSet`]: a distributed list of global indices (PETSc `IS`), e.g. one field's dofs for a
//! fieldsplit preconditioner or a submatrix.
use super::context::Petsc;
use super::error::{check, Error, Result};
use super::ffi;
use super::vector::Vector;
use super::Int;

/// This rank's share of a set of global indices (`ISCreateGeneral`, values copied).
pub struct IndexSet {
    pub(crate) raw: ffi::IS,
}

impl IndexSet {
    /// The indices `local` (this rank's, global numbering) in blocks of `block_size` consecutive
    /// entries (e.g. 2 for a node's (ux, uy)). Collective.
    pub fn new(petsc: &Petsc, local: &[usize], block_size: usize) -> Result<IndexSet> {
        if block_size == 0 || !local.len().is_multiple_of(block_size) {
            return Err(Error::Usage(format!(
                "{} indices do not form blocks of {block_size}",
                local.len()
            )));
        }
        let idx = local
            .iter()
            .map(|&i| Int::try_from(i))
            .collect::<std::result::Result<Vec<Int>, _>>()
            .map_err(|_| Error::Usage("an index exceeds PETSc's 32-bit PetscInt".into()))?;
        let mut raw = std::ptr::null_mut();
        // SAFETY: valid communicator, array of `idx.len()` indices (copied), out-pointer.
        check(unsafe {
            ffi::ISCreateGeneral(
                petsc.raw_comm(),
                idx.len() as Int,
                idx.as_ptr(),
                ffi::PETSC_COPY_VALUES,
                &mut raw,
            )
        })?;
        let is = IndexSet { raw };
        // SAFETY: live IS.
        check(unsafe { ffi::ISSetBlockSize(is.raw, block_size as Int) })?;
        Ok(is)
    }

    /// Composes with this set, as PETSc's `"nearnullspace"`, the rigid-body modes of 2-D
    /// elasticity (`MatNullSpaceCreateRigidBody`: the two translations and the rotation) of the
    /// points `coordinates` (x, y for each pair of this rank's indices, in this set's order).
    /// PCFIELDSPLIT hands them to its split's preconditioning matrix (`MatSetNearNullSpace`):
    /// GAMG's near-null space, BoomerAMG's interpolation vectors with
    /// `-pc_hypre_boomeramg_vec_interp_variant`. Collective.
    pub fn set_rigid_body_modes(&self, petsc: &Petsc, coordinates: &[f64]) -> Result<()> {
        let mut n: Int = 0;
        // SAFETY: live IS, valid out-pointer.
        check(unsafe { ffi::ISGetLocalSize(self.raw, &mut n) })?;
        if coordinates.len() != n as usize || n % 2 != 0 {
            return Err(Error::Usage(format!(
                "{} coordinates for {n} indices in pairs",
                coordinates.len()
            )));
        }
        let mut raw = std::ptr::null_mut();
        // SAFETY: valid communicator and out-pointer; the sizes and block size are set before
        // the type, as PETSc requires.
        check(unsafe { ffi::VecCreate(petsc.raw_comm(), &mut raw) })?;
        let mut points = Vector::from_raw(petsc, raw);
        check(unsafe { ffi::VecSetSizes(points.raw, n, ffi::PETSC_DETERMINE) })?;
        check(unsafe { ffi::VecSetBlockSize(points.raw, 2) })?;
        check(unsafe { ffi::VecSetType(points.raw, c"standard".as_ptr()) })?;
        points.write(|x| x.copy_from_slice(coordinates))?;
        let mut sp = std::ptr::null_mut();
        // SAFETY: live Vec of block size 2; the IS takes its own reference to the null space.
        check(unsafe { ffi::MatNullSpaceCreateRigidBody(points.raw, &mut sp) })?;
        let composed = check(unsafe {
            ffi::PetscObjectCompose(
                self.raw as ffi::PetscObject,
                c"nearnullspace".as_ptr(),
                sp as ffi::PetscObject,
            )
        });
        check(unsafe { ffi::MatNullSpaceDestroy(&mut sp) })?;
        composed
    }

    /// The number of indices over every rank.
    pub fn global_len(&self) -> Result<usize> {
        let mut n = 0;
        // SAFETY: live IS, valid out-pointer.
        check(unsafe { ffi::ISGetSize(self.raw, &mut n) })?;
        Ok(n as usize)
    }
}

impl Drop for IndexSet {
    fn drop(&mut self) {
        // SAFETY: we own the IS (PETSc objects that use it hold their own reference).
        unsafe { ffi::ISDestroy(&mut self.raw) };
    }
}
