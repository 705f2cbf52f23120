//! Why a distributed assembly could not be done.
use crate::fem::FemError;

#[derive(Debug, thiserror::Error)]
pub enum DistributedError {
    #[error("PETSc: {0}")]
    Petsc(#[from] crate::petsc::Error),
    #[error(transparent)]
    Fem(#[from] FemError),
    /// The problem's partition or a vector's layout does not fit the communicator.
    #[error("layout: {0}")]
    Layout(String),
}
