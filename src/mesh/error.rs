use thiserror::Error;

/// What can be wrong with a mesh or its description. Messages name the cell, vertex or group.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MeshError {
    #[error("invalid mesh parameter {name} = {value}: {why}")]
    Parameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("cell {cell} refers to vertex {vertex}, but the mesh has only {count} vertices")]
    VertexIndex {
        cell: usize,
        vertex: usize,
        count: usize,
    },
    #[error(
        "cell {cell} is inverted (signed area {area:e} < 0): vertices must be counter-clockwise"
    )]
    Inverted { cell: usize, area: f64 },
    #[error(
        "cell {cell} is degenerate (area {area:e}, edge length {h:e}): its vertices are (nearly) collinear or repeated"
    )]
    Degenerate { cell: usize, area: f64, h: f64 },
    #[error("the mesh has no '{0}' facets: tag the face with a physical group named '{0}'")]
    MissingFace(&'static str),
    #[error("vertex {vertex} of the '{face}' face lies at radius {radius}, but the tube's {face} radius is {expected} (relative tolerance {tol:e})")]
    Radius {
        face: &'static str,
        vertex: usize,
        radius: f64,
        expected: f64,
        tol: f64,
    },
    #[error("the boundary edge ({0}, {1}) is not tagged as a face: every boundary edge must belong to 'inner', 'outer' or a cut edge")]
    UntaggedBoundary(usize, usize),
    #[error("the tagged facet ({0}, {1}) is not a boundary edge of the triangulation")]
    FacetNotOnBoundary(usize, usize),
    #[error("the mesh has no cells")]
    Empty,
    #[error("sector cut edges do not match: {0}")]
    Cut(String),
    #[error("cannot read MSH file {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("MSH file: {0}")]
    Msh(String),
    #[error("cannot write {path}: {reason}")]
    Write { path: String, reason: String },
    #[error("cannot partition {cells} cells into {parts} parts: {why}")]
    Partition {
        cells: usize,
        parts: usize,
        why: &'static str,
    },
}
