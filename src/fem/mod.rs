//! Mixed finite elements for the residually stressed, incompressible neo-Hookean tube
//! (physics.md §5):
//!
//! ```text
//! Pi(u, q) = ∫ W(F) dX - ∫ p (det F - 1) dX,   F = I + grad u,   p = q + 2 Psi1,
//! W(F) = 1/2 tr(A F^T F) - mu,                 A = tau + 2 Psi1 I,
//! ```
//! so that `u = 0, q = 0` is the ground state for every alpha. Two elements: [`mini`]
//! (P1 + bubble / P1, closed-form kernels on cached material moments; also with the bubble
//! statically condensed, exactly, as [`ElementKind::MiniCondensed`]) and [`taylor_hood`]
//! (P2 / P1, quadrature). [`Problem`] assembles the residual, the consistent (symmetric) tangent,
//! the mass matrix, energies and diagnostics into any [`MatrixTarget`] / [`VectorTarget`];
//! [`DofMap`] numbers the dofs so each part of a partition owns a contiguous range.

pub mod diagnostics;
mod dofmap;
mod error;
pub mod material;
pub mod mini;
mod problem;
pub mod quadrature;
pub mod simplex;
pub mod target;
pub mod taylor_hood;

pub use diagnostics::{fourier_amplitudes, DeformedFace, FaceProfile, NodalFields};
pub use dofmap::{CellDofs, DofMap, ElementKind};
pub use error::FemError;
pub use material::{MaterialField, PointMaterial, ResidualStress, Uniform};
pub use problem::{CellsOfDofs, Deformation, Energy, ErrorNorms, Problem};
pub use target::{CsrMatrix, CsrPattern, DofValues, GhostedValues, MatrixTarget, VectorTarget};
