//! Post-buckling continuation: from the wrinkling threshold to folds and creases
//! (`restube buckle`; the paper's section 4).
//!
//! The discrete equilibria `R(x, alpha) = 0` of the mixed FE model form branches in
//! `(x, alpha)`. On the trivial branch `x = 0` the tube is stable up to the threshold alpha_c,
//! where a branch of wrinkled states bifurcates (a pitchfork on the reflection-symmetric subspace:
//! the cos member of the critical cos/sin pair, or a mirror sector of half a wavelength, where the
//! critical eigenvalue is simple). Near alpha_c, `alpha - alpha_c ~ c A^2` with A the wrinkle
//! amplitude; `c < 0` (subcritical) sends the branch back below alpha_c to a fold, beyond which it
//! rises with large amplitude until the free face folds onto itself (a crease).
//!
//! The split follows BifurcationKit: the **problem** ([`branch`]: residual, tangent, dR/dalpha,
//! energies and the unstable count on each rank's part), the **algorithm** ([`corrector`]: Newton
//! by SNES, natural or pseudo-arclength with the full bordered matrix; [`path`]: predictor,
//! step control, events located by secant/bisection, stop conditions) and its **settings**
//! ([`path::PathSettings`], from the scene's `[buckle]` table and the flags); [`measures`] and
//! [`contact`] say what each state looks like; [`run`] composes them with the eigen threshold
//! (branch switching) or the paper's imperfection, and writes every completed step to HDF5.

pub mod branch;
pub mod contact;
pub mod corrector;
pub mod measures;
pub mod paper_figures;
pub mod path;
pub mod run;

pub use branch::{BranchProblem, StabilityCount};
pub use corrector::{Corrector, LinearSolverChoice, NewtonSettings, Point, Shared, Tangent};
pub use path::{Event, EventKind, PathSettings, Stop};

/// A failure of the continuation driver.
#[derive(Debug, thiserror::Error)]
pub enum ContinuationError {
    #[error(transparent)]
    Petsc(#[from] crate::petsc::Error),
    #[error(transparent)]
    Distributed(#[from] crate::distributed::DistributedError),
    #[error(transparent)]
    Fem(#[from] crate::fem::FemError),
    #[error(transparent)]
    Mesh(#[from] crate::mesh::MeshError),
    #[error(transparent)]
    Eigen(#[from] crate::eigen::EigenError),
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// A Newton iterate or tangent that is not finite.
    #[error("{0}")]
    Diverged(String),
    /// Bad settings or an impossible request (exit code 2).
    #[error("{0}")]
    Input(String),
    /// A run file that cannot be resumed.
    #[error("cannot resume: {0}")]
    Resume(String),
}

impl ContinuationError {
    /// Whether the error is the user's input (exit code 2) rather than a failed computation.
    pub fn is_input(&self) -> bool {
        match self {
            ContinuationError::Input(_)
            | ContinuationError::Model(_)
            | ContinuationError::Resume(_) => true,
            ContinuationError::Eigen(e) => e.is_input(),
            _ => false,
        }
    }
}
