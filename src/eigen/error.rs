//! Why an eigenvalue threshold could not be computed.
use crate::fem::FemError;
use crate::mesh::MeshError;
use crate::model::ModelError;
use crate::output::OutputError;
use crate::stability::ThresholdError;

#[derive(Debug, thiserror::Error)]
pub enum EigenError {
    #[error("PETSc/SLEPc: {0}")]
    Petsc(#[from] crate::petsc::Error),
    #[error(transparent)]
    Fem(#[from] FemError),
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("Riccati reference: {0}")]
    Riccati(#[from] ThresholdError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error("{0}")]
    Search(String),
    /// The mesh cannot resolve the mode the Riccati reference predicts.
    #[error("{0}")]
    Resolution(String),
}

impl EigenError {
    /// Whether the error is the user's input (exit code 2) rather than a failed computation.
    pub fn is_input(&self) -> bool {
        match self {
            EigenError::Model(_) | EigenError::Resolution(_) => true,
            EigenError::Mesh(e) => !matches!(e, MeshError::Write { .. }),
            EigenError::Fem(FemError::Mesh(_) | FemError::Model(_) | FemError::Clamp(_)) => true,
            _ => false,
        }
    }
}

impl From<crate::distributed::DistributedError> for EigenError {
    fn from(e: crate::distributed::DistributedError) -> Self {
        use crate::distributed::DistributedError as D;
        match e {
            D::Petsc(e) => EigenError::Petsc(e),
            D::Fem(e) => EigenError::Fem(e),
            D::Layout(why) => EigenError::Search(format!("distributed assembly: {why}")),
        }
    }
}
