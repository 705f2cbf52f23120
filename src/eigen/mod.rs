//! Eigenvalue-based threshold detection: the finite-element threshold of the tube, checked
//! against the in-crate Riccati solver.
//!
//! At the ground state `u = 0, q = 0` (p = 2 Psi1) the tangent of the mixed problem is the
//! symmetric saddle-point matrix
//!
//! ```text
//! K(alpha) = [ A(alpha)  B^T ]      M = [ M_u  0 ]      (clamped dofs: K_ii = 1, M_ii = 0)
//!            [ B         -C  ]          [ 0    0 ]
//! ```
//! (C = 0 for Taylor–Hood; C > 0 for the Mini element with its bubble condensed, exact for
//! the threshold: K is singular exactly when the uncondensed K is). For Taylor–Hood, A includes
//! the augmented-Lagrangian term kappa ∫ div u div v (zero on incompressible fields): without it
//! the weakly divergence-free P2 fields carry local dilations of negative energy
//! `1/2 tr(tau) |div u|^2` and the discrete tube loses stability at a quarter of alpha_c. The finite eigenvalues of
//! `K x = lambda M x` are those of K on the incompressible displacements (the pressure rows and
//! clamped rows give infinite ones), so the ground state is stable while
//!
//! ```text
//! lambda_min(alpha) > 0,   and   alpha_c:  lambda_min(alpha_c) = 0.
//! ```
//! [`operators`] assembles K and M on each rank's part into PETSc MPIAIJ; [`search`] computes
//! lambda_min by SLEPc shift-and-invert (MUMPS LDL^T) about a target just below 0 and finds
//! alpha_c by a safeguarded Newton iteration on lambda_min, started at the Riccati threshold
//! (FE thresholds converge from above as O(h^2), physics.md §5), with
//! `dlambda/dalpha = x^T K'(alpha) x / x^T M x` (K' by a difference of two assemblies), a
//! bracket once the sign changes, and the previous eigenvectors as the next initial space;
//! the inertia of the same factor cross-checks the sign. [`mode`] identifies the critical
//! wavenumber from the eigenvector's radial displacement on the free face and writes the mode.

mod error;
pub mod mode;
pub mod operators;
pub mod run;
pub mod search;
pub mod setup;
pub mod subspace;

pub use error::EigenError;
pub use mode::{identify_mode, ModeId};
pub use operators::Operators;
pub use search::{
    evaluate_at, find_threshold, EigenMethod, EigenSettings, Evaluation, FeThreshold,
};
pub use setup::FeModel;
