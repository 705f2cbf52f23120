//! Diagnostics of a state: the radial displacement of a face, `u_R(Theta) = u . e_R` at the face's
//! vertices, and its Fourier content
//!
//! ```text
//! c_m = (2 - δ_m0) / span ∫_0^span u_R(Theta) e^{-i m Theta} dTheta,   |c_m| the amplitude of mode m
//! ```
//! (span = 2 pi for the full annulus, the sector angle otherwise; trapezoidal rule on the
//! piecewise-linear trace, so resolved for m well below the number of face vertices).

use super::{FemError, Problem};
use crate::mesh::BoundaryTag;
use std::f64::consts::TAU;

/// The radial displacement along one face, sorted by angle.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceProfile {
    pub theta: Vec<f64>,
    pub u_r: Vec<f64>,
    /// The angle the profile covers (2 pi, or the sector angle).
    pub span: f64,
}

impl Problem {
    /// u_R at the vertices of face `tag` for state `x`.
    pub fn face_profile(&self, x: &[f64], tag: BoundaryTag) -> Result<FaceProfile, FemError> {
        let samples = self.face_samples(x, tag)?;
        FaceProfile::from_samples(
            samples.into_iter().map(|(_, t, u)| (t, u)).collect(),
            self.mesh.sector,
            tag,
        )
    }

    /// `(vertex, Theta in [0, 2 pi), u_R)` at each vertex of face `tag` for state `x`, by vertex;
    /// empty if this mesh (e.g. a piece) has none of the face.
    pub fn face_samples(
        &self,
        x: &[f64],
        tag: BoundaryTag,
    ) -> Result<Vec<(usize, f64, f64)>, FemError> {
        if x.len() != self.num_dofs() {
            return Err(FemError::StateLength {
                got: x.len(),
                expected: self.num_dofs(),
            });
        }
        Ok(self
            .mesh
            .face_vertices(tag)
            .into_iter()
            .map(|v| {
                let [x1, x2] = self.mesh.points[v];
                let d = self.dofs.node_dof[self.frames.node_of_vertex[v]];
                let (sn, cs) = self.frames.angle_of_vertex[v].sin_cos();
                let (a, b) = (x[d], x[d + 1]);
                let u = [cs * a - sn * b, sn * a + cs * b];
                let r = x1.hypot(x2);
                (v, x2.atan2(x1).rem_euclid(TAU), (u[0] * x1 + u[1] * x2) / r)
            })
            .collect())
    }
}

impl FaceProfile {
    /// The profile of the samples `(Theta in [0, 2 pi), u_R)` of face `tag` (each vertex once) on
    /// a mesh of `sector` (None: the ring).
    pub fn from_samples(
        mut pts: Vec<(f64, f64)>,
        sector: Option<crate::mesh::Sector>,
        tag: BoundaryTag,
    ) -> Result<Self, FemError> {
        if pts.is_empty() {
            return Err(crate::mesh::MeshError::MissingFace(tag.name()).into());
        }
        let span = sector.map_or(TAU, |s| s.angle());
        if sector.is_some() {
            // the end cut sits at angle span; keep it there rather than at 0 after rem_euclid
            for p in pts.iter_mut() {
                if p.0 > span + 1e-9 {
                    p.0 -= TAU;
                }
            }
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(FaceProfile {
            theta: pts.iter().map(|p| p.0).collect(),
            u_r: pts.iter().map(|p| p.1).collect(),
            span,
        })
    }
}

/// One face of the deformed body as a polyline: the deformed positions `X + u(X)` of the face's
/// nodes (vertices, and for Taylor–Hood the edge midpoints), in the order of their reference
/// angle in [0, span).
#[derive(Debug, Clone, PartialEq)]
pub struct DeformedFace {
    pub reference: Vec<[f64; 2]>,
    pub deformed: Vec<[f64; 2]>,
    /// The reference angle of each node.
    pub theta: Vec<f64>,
}

impl DeformedFace {
    /// max |x| - min |x| over the deformed face: the wrinkle amplitude of the paper's figure 8.
    pub fn amplitude(&self) -> f64 {
        let (lo, hi) = self
            .deformed
            .iter()
            .map(|p| p[0].hypot(p[1]))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                (lo.min(r), hi.max(r))
            });
        hi - lo
    }
}

impl Problem {
    /// The deformed face `tag` at state `x` (see [`DeformedFace`]).
    pub fn deformed_face(&self, x: &[f64], tag: BoundaryTag) -> Result<DeformedFace, FemError> {
        if x.len() != self.num_dofs() {
            return Err(FemError::StateLength {
                got: x.len(),
                expected: self.num_dofs(),
            });
        }
        let verts = self.mesh.face_vertices(tag);
        if verts.is_empty() {
            return Err(crate::mesh::MeshError::MissingFace(tag.name()).into());
        }
        let mut nodes: Vec<([f64; 2], [f64; 2])> = verts
            .iter()
            .map(|&v| {
                let d = self.dofs.node_dof[self.frames.node_of_vertex[v]];
                let (sn, cs) = self.frames.angle_of_vertex[v].sin_cos();
                let (a, b) = (x[d], x[d + 1]);
                (self.mesh.points[v], [cs * a - sn * b, sn * a + cs * b])
            })
            .collect();
        if !self.dofs.edges.is_empty() {
            // Taylor–Hood: the face edges' midpoints (never on a sector cut, so unrotated).
            for f in self.mesh.facets.iter().filter(|f| f.tag == tag) {
                let [a, b] = f.vertices;
                let Ok(e) = self.dofs.edges.binary_search(&[a.min(b), a.max(b)]) else {
                    continue;
                };
                let d = self.dofs.edge_dof[self.dofs.edge_node_of_edge[e]];
                let (pa, pb) = (self.mesh.points[a], self.mesh.points[b]);
                nodes.push((
                    [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])],
                    [x[d], x[d + 1]],
                ));
            }
        }
        let span = self.mesh.sector.map_or(TAU, |s| s.angle());
        let angle = |p: [f64; 2]| {
            let t = p[1].atan2(p[0]).rem_euclid(TAU);
            if self.mesh.sector.is_some() && t > span + 1e-9 {
                t - TAU
            } else {
                t
            }
        };
        let mut keyed: Vec<(f64, [f64; 2], [f64; 2])> =
            nodes.into_iter().map(|(p, u)| (angle(p), p, u)).collect();
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(DeformedFace {
            theta: keyed.iter().map(|k| k.0).collect(),
            reference: keyed.iter().map(|k| k.1).collect(),
            deformed: keyed
                .iter()
                .map(|k| [k.1[0] + k.2[0], k.1[1] + k.2[1]])
                .collect(),
        })
    }
}

/// A state as nodal fields on an output mesh that other tools read: the mesh vertices, and for
/// Taylor–Hood also the edge midpoints with 6-node triangles (vertices, then the midpoints of
/// edges 01, 12, 20: the XDMF/VTK order), so the P2 field is kept whole.
#[derive(Debug, Clone, PartialEq)]
pub struct NodalFields {
    pub nodes: Vec<[f64; 2]>,
    /// 3 or 6 nodes per cell.
    pub cells: Vec<Vec<usize>>,
    /// The displacement (Cartesian) at each node.
    pub displacement: Vec<[f64; 2]>,
    /// The pressure deviation q = p - 2 Psi1 at each node (linear between vertices).
    pub pressure: Vec<f64>,
}

impl Problem {
    /// The output mesh of this problem and the fields of state `x` on it (see [`NodalFields`]).
    pub fn nodal_fields(&self, x: &[f64]) -> Result<NodalFields, FemError> {
        if x.len() != self.num_dofs() {
            return Err(FemError::StateLength {
                got: x.len(),
                expected: self.num_dofs(),
            });
        }
        let nv = self.mesh.num_vertices();
        let mut nodes = self.mesh.points.clone();
        let mut displacement = Vec::with_capacity(nv);
        let mut pressure = Vec::with_capacity(nv);
        for v in 0..nv {
            let d = self.dofs.node_dof[self.frames.node_of_vertex[v]];
            let (sn, cs) = self.frames.angle_of_vertex[v].sin_cos();
            let (a, b) = (x[d], x[d + 1]);
            displacement.push([cs * a - sn * b, sn * a + cs * b]);
            pressure.push(x[d + 2]);
        }
        let mut cells: Vec<Vec<usize>> = self.mesh.cells.iter().map(|c| c.to_vec()).collect();
        if !self.dofs.edges.is_empty() {
            let ns = self.kind().slots();
            let nl = self.kind().local_dofs();
            for &[a, b] in &self.dofs.edges {
                let (pa, pb) = (self.mesh.points[a], self.mesh.points[b]);
                nodes.push([0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])]);
                pressure.push(0.5 * (pressure[a] + pressure[b]));
                displacement.push([0.0; 2]);
            }
            // The edge values in Cartesian components, from each cell's (possibly rotated) slots.
            let (_, cell_edges) = self.mesh.edges();
            for (c, cell) in cells.iter_mut().enumerate() {
                let dofs = self.dofs.cell(c);
                let mut local: [f64; 15] =
                    std::array::from_fn(|i| if i < nl { x[dofs[i]] } else { 0.0 });
                for s in 3..ns {
                    let phi = self.dofs.slot_angles(c)[s];
                    let (sn, cs) = phi.sin_cos();
                    let (a, b) = (local[2 * s], local[2 * s + 1]);
                    local[2 * s] = cs * a - sn * b;
                    local[2 * s + 1] = sn * a + cs * b;
                }
                let edge_node = |i: usize| nv + cell_edges[c][i];
                for (slot, i) in [(3usize, 0usize), (4, 1), (5, 2)] {
                    displacement[edge_node(i)] = [local[2 * slot], local[2 * slot + 1]];
                }
                // XDMF Triangle_6: v0 v1 v2, then edges 01 (opposite 2), 12 (opposite 0), 20 (opposite 1).
                cell.extend([edge_node(2), edge_node(0), edge_node(1)]);
            }
        }
        Ok(NodalFields {
            nodes,
            cells,
            displacement,
            pressure,
        })
    }
}

/// `|c_m|` for m = 0..=m_max of a face profile (see the module docs).
pub fn fourier_amplitudes(profile: &FaceProfile, m_max: usize) -> Vec<f64> {
    let (th, u) = (&profile.theta, &profile.u_r);
    let n = th.len();
    let full = (profile.span - TAU).abs() < 1e-12;
    // segments (i, i+1), plus the wrap-around segment for the full annulus
    let segs = if full { n } else { n.saturating_sub(1) };
    (0..=m_max)
        .map(|m| {
            let (mut re, mut im) = (0.0, 0.0);
            for i in 0..segs {
                let j = (i + 1) % n;
                let (t0, mut t1) = (th[i], th[j]);
                if j == 0 {
                    t1 += TAU;
                }
                let h = 0.5 * (t1 - t0);
                for (t, v) in [(t0, u[i]), (t1, u[j])] {
                    re += h * v * (m as f64 * t).cos();
                    im -= h * v * (m as f64 * t).sin();
                }
            }
            let scale = if m == 0 { 1.0 } else { 2.0 } / profile.span;
            scale * re.hypot(im)
        })
        .collect()
}
