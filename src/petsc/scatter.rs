//! [`Scatter`]: gathers chosen global entries of a distributed [`Vector`] onto this rank
//! (`VecScatter` from an `IS` of global indices into a sequential `Vec`): the ghost values an
//! element loop needs.
use super::context::{comm_self, Petsc};
use super::error::{check, Result};
use super::ffi;
use super::vector::Vector;
use super::Int;

/// A reusable gather of `indices.len()` global entries. Build once per layout, apply per vector.
pub struct Scatter {
    raw: ffi::VecScatter,
    local: Vector,
    _petsc: Petsc,
}

impl Scatter {
    /// Prepares gathering the entries at global `indices` of vectors laid out like `template`.
    /// Collective.
    pub fn new(template: &Vector, indices: &[Int]) -> Result<Scatter> {
        let petsc = template.petsc();
        let mut seq = std::ptr::null_mut();
        // SAFETY: PETSC_COMM_SELF and valid out-pointers; objects are owned below.
        check(unsafe { ffi::VecCreateSeq(comm_self(), indices.len() as Int, &mut seq) })?;
        let local = Vector::from_raw(petsc, seq);
        let mut is = std::ptr::null_mut();
        check(unsafe {
            ffi::ISCreateGeneral(
                comm_self(),
                indices.len() as Int,
                indices.as_ptr(),
                ffi::PETSC_COPY_VALUES,
                &mut is,
            )
        })?;
        let mut raw = std::ptr::null_mut();
        let made = check(unsafe {
            ffi::VecScatterCreate(template.raw, is, local.raw, std::ptr::null_mut(), &mut raw)
        });
        // SAFETY: the scatter keeps what it needs of `is`.
        check(unsafe { ffi::ISDestroy(&mut is) })?;
        made?;
        Ok(Scatter {
            raw,
            local,
            _petsc: petsc.clone(),
        })
    }

    /// The entries of `x` at the indices given to [`Scatter::new`], in that order. Collective.
    pub fn gather(&mut self, x: &Vector) -> Result<Vec<f64>> {
        // SAFETY: live scatter and Vecs of the layouts it was made for.
        scatter_forward(self.raw, x, &self.local)?;
        self.local.local_values()
    }
}

/// `to = from` through `ctx` (`VecScatterBegin/End`, `INSERT_VALUES`, forward). Collective.
pub(crate) fn scatter_forward(ctx: ffi::VecScatter, from: &Vector, to: &Vector) -> Result<()> {
    // SAFETY: a live scatter and Vecs of the layouts it was made for.
    check(unsafe {
        ffi::VecScatterBegin(
            ctx,
            from.raw,
            to.raw,
            ffi::INSERT_VALUES,
            ffi::SCATTER_FORWARD,
        )
    })?;
    check(unsafe {
        ffi::VecScatterEnd(
            ctx,
            from.raw,
            to.raw,
            ffi::INSERT_VALUES,
            ffi::SCATTER_FORWARD,
        )
    })
}

impl Drop for Scatter {
    fn drop(&mut self) {
        // SAFETY: we own the scatter.
        unsafe { ffi::VecScatterDestroy(&mut self.raw) };
    }
}
