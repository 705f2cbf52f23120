use crate::mesh::MeshError;
use crate::model::ModelError;
use thiserror::Error;

/// What can go wrong setting up or assembling a finite-element problem.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FemError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("state vector has {got} entries, the problem has {expected} dofs")]
    StateLength { got: usize, expected: usize },
    #[error("part {part} does not exist (the partition has {parts} parts)")]
    Part { part: usize, parts: usize },
    #[error("the {0} face cannot be clamped: use inner, outer or a cut edge that the mesh has")]
    Clamp(&'static str),
    #[error("{0}")]
    Unsupported(&'static str),
}
