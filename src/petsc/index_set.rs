//! [`IndexSet`]: a distributed list of global indices (PETSc `IS`), e.g. one field's dofs for a
//! fieldsplit preconditioner or a submatrix.
use super::context::Petsc;
use super::error::{check, Error, Result};
use super::ffi;
use super::Int;

/// This rank's share of a set of global indices (`ISCreateGeneral`, values copied).
pub struct IndexSet {
    pub(crate) raw: ffi::IS,
}

impl IndexSet {
    /// The indices `local` (this rank's, global numbering) in blocks of `block_size` consecutive
    /// entries (e.g. 2 for a node's (ux, uy)). Collective.
    pub fn new(petsc: &Petsc, local: &[usize], block_size: usize) -> Result<IndexSet> {
        if block_size == 0 || local.len() % block_size != 0 {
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
