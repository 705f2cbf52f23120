//! Sectors `0 <= Theta <= 2 pi / k` of the annulus and the conditions on their cut edges.
//!
//! A mode `cos(m Theta)` with `m` a multiple of `k` is captured by the sector alone:
//! - **periodic**: the displacement at the end cut is the start-cut displacement rotated by the
//!   sector angle, `u(R, 2 pi/k) = Q(2 pi/k) u(R, 0)` (and `p` equal). Each end-cut vertex is
//!   identified with the start-cut vertex at the same radius; its node carries the start frame.
//! - **mirror**: `u . e_Theta = 0` on both cuts, which holds for the modes `u_R ~ cos(m Theta)`,
//!   `u_Theta ~ sin(m Theta)` with `m` a multiple of `k / 2`. Cut vertices get a local frame
//!   rotated by their cut's angle whose second component is the normal one, constrained to zero.
//!
//! [`NodeFrames`] records, for every vertex, its node and the rotation angle phi of the node's
//! frame: `u_vertex = Q(phi) u_node` in Cartesian components.

use super::{BoundaryTag, Mesh, MeshError};
use std::f64::consts::PI;

/// What holds on the two cut edges of a sector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CutCondition {
    Periodic,
    Mirror,
}

/// The sector `0 <= Theta <= 2 pi / k`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sector {
    pub k: usize,
    pub cut: CutCondition,
}

impl Sector {
    pub fn new(k: usize, cut: CutCondition) -> Result<Self, MeshError> {
        let s = Sector { k, cut };
        s.validate()?;
        Ok(s)
    }

    pub fn validate(&self) -> Result<(), MeshError> {
        if self.k < 2 {
            return Err(MeshError::Parameter {
                name: "sector k",
                value: self.k as f64,
                why: "a sector needs k >= 2 (k = 1 is the full annulus: use no sector)",
            });
        }
        Ok(())
    }

    /// The sector angle 2 pi / k.
    pub fn angle(&self) -> f64 {
        2.0 * PI / self.k as f64
    }
}

/// Vertex -> node identification and node frames (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct NodeFrames {
    /// The node each vertex belongs to.
    pub node_of_vertex: Vec<usize>,
    /// The rotation phi with `u_vertex = Q(phi) u_node` (0 except on sector cuts).
    pub angle_of_vertex: Vec<f64>,
    pub num_nodes: usize,
    /// Nodes whose second frame component (the cut normal) is constrained to zero (mirror cuts).
    pub normal_constrained: Vec<usize>,
}

impl NodeFrames {
    /// The frames of `mesh`: the identity without a sector.
    pub fn new(mesh: &Mesh) -> Result<Self, MeshError> {
        let n = mesh.num_vertices();
        let identity = NodeFrames {
            node_of_vertex: (0..n).collect(),
            angle_of_vertex: vec![0.0; n],
            num_nodes: n,
            normal_constrained: Vec::new(),
        };
        let Some(sector) = mesh.sector else {
            return Ok(identity);
        };
        let (start, end) = (
            mesh.face_vertices(BoundaryTag::CutStart),
            mesh.face_vertices(BoundaryTag::CutEnd),
        );
        // A piece of a mirror sector ([`super::LocalMesh`]) may touch one cut or none; a periodic
        // sector pairs the two.
        if sector.cut == CutCondition::Periodic && (start.is_empty() || end.is_empty()) {
            return Err(MeshError::MissingFace(if start.is_empty() {
                "cut_start"
            } else {
                "cut_end"
            }));
        }
        let phi = sector.angle();
        match sector.cut {
            CutCondition::Mirror => {
                let mut f = identity;
                for &v in &end {
                    f.angle_of_vertex[v] = phi;
                }
                let mut c: Vec<usize> = start.iter().chain(&end).copied().collect();
                c.sort_unstable();
                c.dedup();
                f.normal_constrained = c;
                Ok(f)
            }
            CutCondition::Periodic => {
                let node_vertex = periodic_node_vertices(mesh, &start, &end)?;
                let ids: Vec<usize> = (0..n).collect();
                NodeFrames::periodic(mesh, &ids, &node_vertex, phi)
            }
        }
    }

    /// The frames of a periodic sector's vertices (a whole sector, or a piece of one, see
    /// [`super::LocalMesh`]) from their ids `ids` (increasing: a piece's global ids) and, for
    /// each, the id of the vertex standing for its node, `node_vertex` (itself, or on the end cut
    /// its start-cut partner): nodes numbered in the order of the vertices standing for them,
    /// end-cut vertices rotated by `phi`.
    pub fn periodic(
        mesh: &Mesh,
        ids: &[usize],
        node_vertex: &[usize],
        phi: f64,
    ) -> Result<Self, MeshError> {
        let n = mesh.num_vertices();
        if ids.len() != n || node_vertex.len() != n {
            return Err(MeshError::Cut(format!(
                "{} vertices but {} ids and {} node vertices",
                n,
                ids.len(),
                node_vertex.len()
            )));
        }
        let mut standing: Vec<usize> = node_vertex.to_vec();
        standing.sort_unstable();
        standing.dedup();
        let node = |v: usize| {
            standing
                .binary_search(&node_vertex[v])
                .unwrap_or(usize::MAX)
        };
        let node_of_vertex: Vec<usize> = (0..n).map(node).collect();
        let rotated = |v: usize| node_vertex[v] != ids[v];
        // A start-cut vertex whose partner is here; a cell touching one of them and an end-cut
        // vertex would see one node twice (or an edge twice).
        let mut paired = vec![false; standing.len()];
        for v in (0..n).filter(|&v| rotated(v)) {
            paired[node_of_vertex[v]] = true;
        }
        if let Some(c) = mesh.cells.iter().position(|t| {
            t.iter().any(|&v| !rotated(v) && paired[node_of_vertex[v]])
                && t.iter().any(|&v| rotated(v))
        }) {
            return Err(MeshError::Cut(format!(
                "cell {c} touches both cut edges: use at least two cells across the sector"
            )));
        }
        Ok(NodeFrames {
            node_of_vertex,
            angle_of_vertex: (0..n).map(|v| if rotated(v) { phi } else { 0.0 }).collect(),
            num_nodes: standing.len(),
            normal_constrained: Vec::new(),
        })
    }

    /// For each vertex, the vertex standing for its node: the one of its class with frame angle
    /// 0 (itself, except on a periodic sector's end cut).
    pub fn node_vertices(&self) -> Vec<usize> {
        let mut standing = vec![usize::MAX; self.num_nodes];
        for (v, &n) in self.node_of_vertex.iter().enumerate() {
            if self.angle_of_vertex[v] == 0.0 || standing[n] == usize::MAX {
                standing[n] = v;
            }
        }
        self.node_of_vertex.iter().map(|&n| standing[n]).collect()
    }
}

/// A periodic sector's identification: for each vertex of `mesh`, the vertex standing for its
/// node (itself, or for a vertex of the end cut `end` the vertex of the start cut `start` at the
/// same radius).
pub(crate) fn periodic_node_vertices(
    mesh: &Mesh,
    start: &[usize],
    end: &[usize],
) -> Result<Vec<usize>, MeshError> {
    if start.len() != end.len() {
        return Err(MeshError::Cut(format!(
            "{} vertices on cut_start but {} on cut_end",
            start.len(),
            end.len()
        )));
    }
    let radius = |v: usize| mesh.points[v][0].hypot(mesh.points[v][1]);
    let by_radius = |s: &[usize]| {
        let mut s = s.to_vec();
        s.sort_by(|&a, &b| radius(a).total_cmp(&radius(b)));
        s
    };
    let (start, end) = (by_radius(start), by_radius(end));
    let tol = 1e-8 * start.iter().map(|&v| radius(v)).fold(0.0, f64::max);
    let mut node_vertex: Vec<usize> = (0..mesh.num_vertices()).collect();
    for (&s, &e) in start.iter().zip(&end) {
        if (radius(s) - radius(e)).abs() > tol {
            return Err(MeshError::Cut(format!(
                "cut_end vertex {e} at radius {} has no cut_start partner (nearest {})",
                radius(e),
                radius(s)
            )));
        }
        node_vertex[e] = s;
    }
    Ok(node_vertex)
}
