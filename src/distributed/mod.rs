//! Distributed finite-element assembly: a [`crate::fem::Problem`] partitioned into one part per
//! MPI rank, assembled into PETSc.
//!
//! ```text
//! rank p owns dofs [a_p, b_p) (DofMap::owned[p]) and the cells of part p;
//! x_local = (x[a_p..b_p], x[ghosts_p])         (owned values + a VecScatter of the ghosts)
//! R(x)    = sum_p sum_{T in part p} R_T(x_local)   (off-rank rows through PETSc's stash)
//! K(x)    = sum_p sum_{T in part p} K_T(x_local)   (MPIAIJ, exact d/o preallocation)
//! M       = sum_p sum_{T in part p} M_T            (same pattern)
//! ```
//! The physics modules know nothing of PETSc; this driver composes them: [`Assembler`] holds the
//! rank's layout, the ghost scatter and the preallocation, [`targets`] adapts PETSc's `Vec` and
//! `Mat` to fem's [`crate::fem::VectorTarget`] / [`crate::fem::MatrixTarget`], [`memory`]
//! reads the peak resident set for the benchmarks, and `bordered` extends the tangent by one row
//! and column for continuation (`Assembler::bordered_tangent`), and `fields` gives a block
//! preconditioner its displacement and pressure rows and its matrix
//! (`Assembler::block_preconditioner`).

mod assembler;
mod bordered;
mod error;
mod fields;
pub mod memory;
pub mod numbering;
pub mod pieces;
mod root;
pub mod targets;

pub use assembler::Assembler;
pub use error::DistributedError;
pub use fields::GRAD_DIV;
pub use numbering::Numbering;
