//! Mesh checks with clear errors: vertex indices in range, no inverted or degenerate triangle,
//! every boundary edge tagged and every tagged facet on the boundary, both faces present, and
//! (given a tube) the faces at the tube's radii.

use super::{BoundaryTag, Mesh, MeshError};
use crate::model::Tube;
use std::collections::HashMap;

/// Relative tolerance on face radii (Gmsh writes coordinates to about 16 digits).
pub const RADIUS_TOL: f64 = 1e-8;

/// Checks `mesh` (and, if given, that its faces lie at `tube`'s radii).
pub fn validate(mesh: &Mesh, tube: Option<&Tube>) -> Result<(), MeshError> {
    let count = validate_cells(mesh)?;
    let mut tagged: HashMap<[usize; 2], BoundaryTag> = HashMap::with_capacity(mesh.facets.len());
    for f in &mesh.facets {
        let [a, b] = f.vertices;
        tagged.insert([a.min(b), a.max(b)], f.tag);
    }
    let mut boundary: Vec<[usize; 2]> = count
        .iter()
        .filter(|(_, &c)| c == 1)
        .map(|(&e, _)| e)
        .collect();
    boundary.sort_unstable();
    if let Some(e) = boundary.iter().find(|e| !tagged.contains_key(*e)) {
        return Err(MeshError::UntaggedBoundary(e[0], e[1]));
    }
    for tag in [BoundaryTag::Inner, BoundaryTag::Outer] {
        if !mesh.facets.iter().any(|f| f.tag == tag) {
            return Err(MeshError::MissingFace(tag.name()));
        }
    }
    if mesh.sector.is_some() {
        for tag in [BoundaryTag::CutStart, BoundaryTag::CutEnd] {
            if !mesh.facets.iter().any(|f| f.tag == tag) {
                return Err(MeshError::MissingFace(tag.name()));
            }
        }
    }
    if let Some(tube) = tube {
        check_radii(mesh, tube)?;
    }
    Ok(())
}

/// The checks a piece of a mesh ([`super::LocalMesh`]) can make alone: vertex indices, no
/// inverted or degenerate cell, every facet on the piece's boundary. Returns the number of
/// cells of each edge.
pub fn validate_cells(mesh: &Mesh) -> Result<HashMap<[usize; 2], u32>, MeshError> {
    if mesh.cells.is_empty() {
        return Err(MeshError::Empty);
    }
    let n = mesh.num_vertices();
    for (c, t) in mesh.cells.iter().enumerate() {
        if let Some(&v) = t.iter().find(|&&v| v >= n) {
            return Err(MeshError::VertexIndex {
                cell: c,
                vertex: v,
                count: n,
            });
        }
        let p = mesh.cell_points(c);
        let h = (0..3)
            .map(|i| (p[(i + 1) % 3][0] - p[i][0]).hypot(p[(i + 1) % 3][1] - p[i][1]))
            .fold(0.0, f64::max);
        let area = mesh.signed_area(c);
        if area.is_nan() || area.abs() <= 1e-10 * h * h {
            return Err(MeshError::Degenerate { cell: c, area, h });
        }
        if area < 0.0 {
            return Err(MeshError::Inverted { cell: c, area });
        }
    }
    // Boundary edges = edges of exactly one cell; they must be exactly the tagged facets.
    let mut count: HashMap<[usize; 2], u32> = HashMap::with_capacity(3 * mesh.cells.len());
    for t in &mesh.cells {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            *count.entry([a.min(b), a.max(b)]).or_default() += 1;
        }
    }
    for f in &mesh.facets {
        let [a, b] = f.vertices;
        if count.get(&[a.min(b), a.max(b)]) != Some(&1) {
            return Err(MeshError::FacetNotOnBoundary(a, b));
        }
    }
    Ok(count)
}

/// The inner and outer face vertices lie at `tube.r_inner` and `tube.r_outer`.
pub fn check_radii(mesh: &Mesh, tube: &Tube) -> Result<(), MeshError> {
    let tol = RADIUS_TOL;
    for (tag, expected) in [
        (BoundaryTag::Inner, tube.r_inner),
        (BoundaryTag::Outer, tube.r_outer),
    ] {
        for v in mesh.face_vertices(tag) {
            let radius = mesh.points[v][0].hypot(mesh.points[v][1]);
            if (radius - expected).abs() > tol * tube.r_outer {
                return Err(MeshError::Radius {
                    face: tag.name(),
                    vertex: v,
                    radius,
                    expected,
                    tol,
                });
            }
        }
    }
    Ok(())
}
