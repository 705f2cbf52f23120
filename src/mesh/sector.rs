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
                if start.len() != end.len() {
                    return Err(MeshError::Cut(format!(
                        "{} vertices on cut_start but {} on cut_end",
                        start.len(),
                        end.len()
                    )));
                }
                let radius = |v: usize| mesh.points[v][0].hypot(mesh.points[v][1]);
                let by_radius = |mut s: Vec<usize>| {
                    s.sort_by(|&a, &b| radius(a).total_cmp(&radius(b)));
                    s
                };
                let (start, end) = (by_radius(start), by_radius(end));
                let tol = 1e-8 * start.iter().map(|&v| radius(v)).fold(0.0, f64::max);
                let mut partner = vec![usize::MAX; n];
                for (&s, &e) in start.iter().zip(&end) {
                    if (radius(s) - radius(e)).abs() > tol {
                        return Err(MeshError::Cut(format!(
                            "cut_end vertex {e} at radius {} has no cut_start partner (nearest {})",
                            radius(e),
                            radius(s)
                        )));
                    }
                    partner[e] = s;
                }
                // A cell touching both cuts would see one node twice (or an edge twice).
                let on_start = {
                    let mut f = vec![false; n];
                    start.iter().for_each(|&v| f[v] = true);
                    f
                };
                if let Some(c) = mesh.cells.iter().position(|t| {
                    t.iter().any(|&v| on_start[v]) && t.iter().any(|&v| partner[v] != usize::MAX)
                }) {
                    return Err(MeshError::Cut(format!(
                        "cell {c} touches both cut edges: use at least two cells across the sector"
                    )));
                }
                let mut node_of_vertex = vec![usize::MAX; n];
                let mut count = 0;
                for v in 0..n {
                    if partner[v] == usize::MAX {
                        node_of_vertex[v] = count;
                        count += 1;
                    }
                }
                let mut angle_of_vertex = vec![0.0; n];
                for v in 0..n {
                    if partner[v] != usize::MAX {
                        node_of_vertex[v] = node_of_vertex[partner[v]];
                        angle_of_vertex[v] = phi;
                    }
                }
                Ok(NodeFrames {
                    node_of_vertex,
                    angle_of_vertex,
                    num_nodes: count,
                    normal_constrained: Vec::new(),
                })
            }
        }
    }
}
