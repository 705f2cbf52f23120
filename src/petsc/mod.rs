//! The bridge to PETSc 3.18 and SLEPc 3.18: the only module with FFI and `unsafe`.
//!
//! Safe RAII wrappers (drop destroys) over the bindings bindgen generates in `build.rs`:
//! [`Petsc`] (initialisation, tied to rsmpi's Universe), [`Vector`], [`Scatter`], [`Matrix`],
//! [`LinearSolver`] (KSP/PC, MUMPS, inertia), [`IndexSet`] and [`BlockPreconditioner`] (fieldsplit),
//! [`Snes`] (Newton with Rust closures) and
//! [`Eigensolver`] (SLEPc EPS/ST). Every PETSc error code becomes a [`Result`] carrying PETSc's
//! message. PETSc's options database passes through: [`options_after_dashdash`] feeds the words
//! after `--` to [`Petsc::initialize`], and every solver calls `*SetFromOptions` after restube's
//! defaults, so `-ksp_type`, `-snes_monitor`, `-eps_view`, `-log_view` override or inspect them.
//!
//! ```no_run
//! use restube::petsc::{Factor, LinearSolver, Matrix, Petsc};
//! # fn main() -> restube::petsc::Result<()> {
//! let petsc = Petsc::from_command_line()?; // MPI, then PETSc; finalised when the last handle drops
//! let n = petsc.split_ownership(100); // this rank's rows
//! let rows = restube::petsc::local_range(&petsc, n);
//! let pattern: Vec<Vec<i32>> = rows.clone().map(|i| vec![i as i32]).collect();
//! let mut a = Matrix::from_pattern(&petsc, n, n, &pattern)?;
//! for i in rows {
//!     a.add_values(&[i as i32], &[i as i32], &[2.0])?;
//! }
//! a.assemble()?;
//! let (mut x, mut b) = a.create_vectors()?;
//! b.set(1.0)?;
//! LinearSolver::direct(&a, Factor::Lu)?.solve(&b, &mut x)?; // -ksp_type/-pc_type still override
//! # Ok(()) }
//! ```
pub(crate) mod ffi;

mod block_preconditioner;
mod context;
mod eigensolver;
mod error;
mod index_set;
mod linear_solver;
mod matrix;
mod scatter;
mod snes;
mod vector;

pub use block_preconditioner::{BlockPreconditioner, ITERATIVE_OPTIONS, ITERATIVE_RTOL};
pub use context::{options_after_dashdash, Petsc};
pub use eigensolver::{Eigensolver, Eigenvalue, ProblemType};
pub use error::{Error, Result};
pub use index_set::IndexSet;
pub use linear_solver::{Factor, Inertia, KspReport, LinearSolver};
pub use matrix::{local_range, BlockMut, LocalRows, Matrix, MatrixInfo};
pub use scatter::Scatter;
pub use snes::{CallbackResult, Snes, SnesReport};
pub use vector::Vector;

/// PETSc's index type (`PetscInt`, 32-bit in Debian's build): global row/column indices.
pub type Int = ffi::PetscInt;
