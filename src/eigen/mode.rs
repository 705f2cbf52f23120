//! The critical mode: its wavenumber, multiplicity, and the eigenvector as a displacement field.
//!
//! The radial displacement on the free face, `u_R(Theta) = u . e_R`, has Fourier amplitudes
//! `|c_m|` ([`crate::fem::fourier_amplitudes`]); the dominant m >= 1 names the mode (on a
//! periodic sector of angle 2 pi / k only multiples of k exist). The modes `cos m Theta` and
//! `sin m Theta` have the same eigenvalue on the (rotationally symmetric) tube: eigenvalues
//! within `1e-6` of the spectral scale of lambda_min with the same dominant m are counted as one
//! mode of that multiplicity.
//!
//! The eigenvectors are distributed (PETSc vectors); each rank reads the values of its piece's
//! dofs (owned and ghosts), and the face profile ([`FeModel::face_profile`]) and the output
//! fields ([`gather_state`], on rank 0) are gathered by the global ids of vertices and cells, so
//! the same code serves a rank's piece and the whole problem.

use super::{EigenError, FeModel};
use crate::fem::{fourier_amplitudes, FaceProfile, Problem};
use crate::petsc::Vector;

/// The identified critical mode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ModeId {
    pub m: u32,
    /// How many of the computed eigenvalues share lambda_min and m (2 for a cos/sin pair).
    pub multiplicity: usize,
    /// |c_m| over the largest other |c_j| (j >= 1): how clean the mode is.
    pub purity: f64,
}

/// The dominant wavenumber of the distributed state `x` on the free face and its purity.
/// Collective.
pub fn dominant_m(model: &mut FeModel, x: &Vector) -> Result<(u32, f64), EigenError> {
    dominant_m_of(&model.face_profile(x)?, model.mode_step())
}

/// The dominant wavenumber (a multiple of `step`) of a face profile and its purity.
pub fn dominant_m_of(profile: &FaceProfile, step: usize) -> Result<(u32, f64), EigenError> {
    let k = step;
    let m_max = (profile.theta.len() * k / 2).max(2);
    let amps = fourier_amplitudes(profile, m_max);
    let mut order: Vec<usize> = (1..amps.len()).filter(|m| m % k == 0).collect();
    order.sort_by(|&a, &b| amps[b].total_cmp(&amps[a]));
    let best = *order.first().ok_or_else(|| {
        EigenError::Search("the free face has too few vertices to resolve any mode".into())
    })?;
    let second = order.get(1).map_or(0.0, |&j| amps[j]);
    Ok((
        best as u32,
        if second > 0.0 {
            amps[best] / second
        } else {
            f64::INFINITY
        },
    ))
}

/// The mode of the lowest eigenpair, given every computed eigenvalue (ascending, same units)
/// and the (distributed) eigenvectors. Collective.
pub fn identify_mode(
    model: &mut FeModel,
    lambdas: &[f64],
    vectors: &[Vector],
) -> Result<ModeId, EigenError> {
    let profiles: Vec<FaceProfile> = vectors
        .iter()
        .map(|x| model.face_profile(x))
        .collect::<Result<_, _>>()?;
    identify_of(&profiles, lambdas, model.mode_step())
}

/// [`identify_mode`] on the free-face profiles of the eigenvectors.
pub fn identify_of(
    profiles: &[FaceProfile],
    lambdas: &[f64],
    step: usize,
) -> Result<ModeId, EigenError> {
    if profiles.is_empty() || profiles.len() != lambdas.len() {
        return Err(EigenError::Search(format!(
            "{} eigenvalues for {} eigenvectors: nothing to identify",
            lambdas.len(),
            profiles.len()
        )));
    }
    let (m, purity) = dominant_m_of(&profiles[0], step)?;
    let scale = lambdas
        .iter()
        .fold(0.0f64, |s, l| s.max(l.abs()))
        .max(f64::MIN_POSITIVE);
    let mut multiplicity = 1;
    for (l, x) in lambdas.iter().zip(profiles).skip(1) {
        if (l - lambdas[0]).abs() <= 1e-6 * scale && dominant_m_of(x, step)?.0 == m {
            multiplicity += 1;
        }
    }
    Ok(ModeId {
        m,
        multiplicity,
        purity,
    })
}

/// Nodes, cells (node lists), Cartesian displacement and pressure at each node.
pub type NodalState = (Vec<[f64; 2]>, Vec<Vec<usize>>, Vec<[f64; 2]>, Vec<f64>);

/// A state on the whole mesh, unscaled: the vertices and cells (in global order), the Cartesian
/// displacement and the pressure at each vertex, and for Taylor–Hood the mesh's edges (sorted
/// vertex pairs, in order) with the displacement at their midpoints (empty for Mini).
#[derive(Debug, Clone, PartialEq)]
pub struct WholeState {
    pub points: Vec<[f64; 2]>,
    pub cells: Vec<[usize; 3]>,
    pub u: Vec<[f64; 2]>,
    pub q: Vec<f64>,
    pub edges: Vec<[usize; 2]>,
    pub edge_u: Vec<[f64; 2]>,
}

/// The distributed state `x` on the whole mesh, on rank 0 (None elsewhere): every rank sends its
/// own cells, their vertices and edges by global id. Collective.
pub fn gather_state(model: &mut FeModel, x: &Vector) -> Result<Option<WholeState>, EigenError> {
    let values = model.asm.local_values(x)?;
    Ok(gather_local(
        model.asm.petsc(),
        model.problem(),
        &values,
        |c| model.owns_cell(c),
        |v| model.vertex_id(v),
        |c| model.cell_id(c),
    ))
}

/// The state on the whole mesh on rank 0 (None elsewhere) from every rank's problem `p` and its
/// values `x` at `p`'s dofs (the values of its own cells' dofs are all that is read): each rank
/// sends its own cells (`own`), their vertices and edges by global id (`vertex_id`, `cell_id`).
/// Collective.
pub fn gather_local(
    petsc: &crate::petsc::Petsc,
    p: &Problem,
    x: &[f64],
    own: impl Fn(usize) -> bool,
    vertex_id: impl Fn(usize) -> usize,
    cell_id: impl Fn(usize) -> usize,
) -> Option<WholeState> {
    let records = Records::of(p, x, own, vertex_id, cell_id);
    let cells = petsc.gather(&records.cells, false);
    let vertices = petsc.gather(&records.vertices, false);
    let edges = petsc.gather(&records.edges, false);
    (petsc.rank() == 0).then(|| {
        Records {
            cells,
            vertices,
            edges,
        }
        .merge()
    })
}

/// One rank's share of a [`WholeState`], flat: per own cell `[id, 3 vertex ids]`, per vertex of
/// those cells `[id, X1, X2, u1, u2, q]`, per edge of those cells `[vertex id, vertex id, u1, u2]`
/// (ids exact in f64 below 2^53).
struct Records {
    cells: Vec<f64>,
    vertices: Vec<f64>,
    edges: Vec<f64>,
}

impl Records {
    fn of(
        p: &Problem,
        x: &[f64],
        own: impl Fn(usize) -> bool,
        vertex_id: impl Fn(usize) -> usize,
        cell_id: impl Fn(usize) -> usize,
    ) -> Records {
        let (u, q) = vertex_values(p, x);
        let mesh = &p.mesh;
        let mut out = Records {
            cells: Vec::new(),
            vertices: Vec::new(),
            edges: Vec::new(),
        };
        let mut seen = vec![false; mesh.num_vertices()];
        let mut seen_edge = vec![false; p.dofs.edges.len()];
        for (c, t) in mesh.cells.iter().enumerate().filter(|&(c, _)| own(c)) {
            out.cells.push(cell_id(c) as f64);
            out.cells.extend(t.iter().map(|&v| vertex_id(v) as f64));
            for &v in t
                .iter()
                .filter(|&&v| !std::mem::replace(&mut seen[v], true))
            {
                let [x1, x2] = mesh.points[v];
                out.vertices
                    .extend([vertex_id(v) as f64, x1, x2, u[v][0], u[v][1], q[v]]);
            }
            for i in 0..3 {
                let (a, b) = (t[i], t[(i + 1) % 3]);
                let Ok(e) = p.dofs.edges.binary_search(&[a.min(b), a.max(b)]) else {
                    continue;
                };
                if std::mem::replace(&mut seen_edge[e], true) {
                    continue;
                }
                let d = p.dofs.edge_dof[p.dofs.edge_node_of_edge[e]];
                let (pa, pb) = (p.frames.angle_of_vertex[a], p.frames.angle_of_vertex[b]);
                let w = rotate(if pa == pb { pa } else { 0.0 }, x[d], x[d + 1]);
                let (ga, gb) = (vertex_id(a), vertex_id(b));
                out.edges
                    .extend([ga.min(gb) as f64, ga.max(gb) as f64, w[0], w[1]]);
            }
        }
        out
    }

    /// Every rank's records as one state: vertices and edges once each, in global order.
    fn merge(self) -> WholeState {
        let mut vertices: Vec<&[f64]> = self.vertices.chunks_exact(6).collect();
        vertices.sort_by(|a, b| a[0].total_cmp(&b[0]));
        vertices.dedup_by(|a, b| a[0] == b[0]);
        let ids: Vec<usize> = vertices.iter().map(|w| w[0] as usize).collect();
        let index = |id: f64| ids.binary_search(&(id as usize)).unwrap_or(0);
        let mut cells: Vec<&[f64]> = self.cells.chunks_exact(4).collect();
        cells.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let mut edges: Vec<([usize; 2], [f64; 2])> = self
            .edges
            .chunks_exact(4)
            .map(|w| ([index(w[0]), index(w[1])], [w[2], w[3]]))
            .collect();
        edges.sort_by_key(|e| e.0);
        edges.dedup_by(|a, b| a.0 == b.0);
        WholeState {
            points: vertices.iter().map(|w| [w[1], w[2]]).collect(),
            cells: cells
                .iter()
                .map(|w| [index(w[1]), index(w[2]), index(w[3])])
                .collect(),
            u: vertices.iter().map(|w| [w[3], w[4]]).collect(),
            q: vertices.iter().map(|w| w[5]).collect(),
            edges: edges.iter().map(|e| e.0).collect(),
            edge_u: edges.iter().map(|e| e.1).collect(),
        }
    }
}

/// The vertex displacements (Cartesian) and pressures of the state, scaled so that the largest
/// displacement is 1.
pub fn vertex_fields(s: &WholeState) -> (Vec<[f64; 2]>, Vec<f64>) {
    let (mut u, mut q) = (s.u.clone(), s.q.clone());
    normalise(&mut u, &mut q);
    (u, q)
}

/// The Taylor–Hood P2 field of the state on the 6-node triangles of the mesh (XDMF
/// `Triangle_6`): the vertices, then one node per mesh edge at its midpoint; each cell lists its
/// vertices, then its mid-edge nodes of edges (0,1), (1,2), (2,0). Displacements are Cartesian
/// and scaled so that the largest is 1 (pressures by the same factor; the P1 pressure is
/// interpolated linearly at the mid-edges). None for other elements (no edges).
pub fn p2_fields(s: &WholeState) -> Option<NodalState> {
    if s.edges.is_empty() {
        return None;
    }
    let (points, cells, mut u, mut q) = s.nodal();
    normalise(&mut u, &mut q);
    Some((points, cells, u, q))
}

impl WholeState {
    /// The output mesh and the unscaled fields on it, as [`Problem::nodal_fields`] makes them
    /// for the whole problem: the vertices (and for Taylor–Hood, one node per edge at its
    /// midpoint, in the order of the edges), the cells' node lists (3, or 6 in the order of
    /// [`p2_fields`]), the Cartesian displacement and the pressure (linear at the midpoints).
    pub fn nodal(&self) -> NodalState {
        let s = self;
        let nv = s.points.len();
        let (mut u, mut q) = (s.u.clone(), s.q.clone());
        let mut points = s.points.clone();
        for (&[a, b], w) in s.edges.iter().zip(&s.edge_u) {
            u.push(*w);
            q.push(0.5 * (q[a] + q[b]));
            points.push([
                0.5 * (s.points[a][0] + s.points[b][0]),
                0.5 * (s.points[a][1] + s.points[b][1]),
            ]);
        }
        if s.edges.is_empty() {
            let cells = s.cells.iter().map(|c| c.to_vec()).collect();
            return (points, cells, u, q);
        }
        let edge =
            |a: usize, b: usize| nv + s.edges.binary_search(&[a.min(b), a.max(b)]).unwrap_or(0);
        let cells = s
            .cells
            .iter()
            .map(|t| {
                vec![
                    t[0],
                    t[1],
                    t[2],
                    edge(t[0], t[1]),
                    edge(t[1], t[2]),
                    edge(t[2], t[0]),
                ]
            })
            .collect();
        (points, cells, u, q)
    }
}

fn rotate(angle: f64, a: f64, b: f64) -> [f64; 2] {
    let (sn, cs) = angle.sin_cos();
    [cs * a - sn * b, sn * a + cs * b]
}

/// Unscaled vertex displacements (Cartesian) and pressures of the state `x` of `p`.
fn vertex_values(p: &Problem, x: &[f64]) -> (Vec<[f64; 2]>, Vec<f64>) {
    let n = p.mesh.num_vertices();
    let (mut u, mut q) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for v in 0..n {
        let d = p.dofs.node_dof[p.frames.node_of_vertex[v]];
        u.push(rotate(p.frames.angle_of_vertex[v], x[d], x[d + 1]));
        q.push(x[d + 2]);
    }
    (u, q)
}

fn normalise(u: &mut [[f64; 2]], q: &mut [f64]) {
    let umax = u.iter().fold(0.0f64, |s, w| s.max(w[0].hypot(w[1])));
    if umax > 0.0 {
        u.iter_mut().for_each(|w| {
            w[0] /= umax;
            w[1] /= umax;
        });
        q.iter_mut().for_each(|w| *w /= umax);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::{ElementKind, ResidualStress};
    use crate::mesh::{AnnulusMesh, BoundaryTag, CutCondition, Partition, Sector};
    use crate::model::{Potential, Tube};

    /// The tube's problem on one part (no PETSc), and the mode step of its mesh.
    fn problem(sector: Option<usize>) -> (Problem, usize) {
        let tube = Tube {
            r_inner: 1.0,
            r_outer: 2.0,
            mu: 1.0,
        };
        let mut spec = AnnulusMesh::new(&tube, 4).ntheta(if sector.is_some() { 12 } else { 96 });
        if let Some(k) = sector {
            spec = spec.sector(Sector::new(k, CutCondition::Periodic).unwrap());
        }
        let mesh = spec.build().unwrap();
        let partition = Partition::angular(&mesh, 1).unwrap();
        let material = ResidualStress {
            tube,
            potential: Potential::Parabolic,
            alpha: 1.0,
        };
        let p = Problem::for_tube(
            mesh,
            ElementKind::MiniCondensed,
            &material,
            partition,
            &[BoundaryTag::Outer],
        )
        .expect("problem");
        (p, sector.unwrap_or(1))
    }

    /// u = f(Theta) e_R with f = cos(m Theta + phase).
    fn radial(p: &Problem, m: f64, phase: f64) -> Vec<f64> {
        p.interpolate(
            |x| {
                let (r, th) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
                let f = (m * th + phase).cos();
                [f * x[0] / r, f * x[1] / r]
            },
            |_| 0.0,
        )
    }

    fn inner(p: &Problem, x: &[f64]) -> FaceProfile {
        p.face_profile(x, BoundaryTag::Inner).unwrap()
    }

    #[test]
    fn a_cos_sin_pair_is_one_m_of_multiplicity_two() {
        let (p, step) = problem(None);
        let (c, s) = (
            inner(&p, &radial(&p, 7.0, 0.0)),
            inner(&p, &radial(&p, 7.0, -std::f64::consts::FRAC_PI_2)),
        );
        let three = inner(&p, &radial(&p, 3.0, 0.0));
        let id = identify_of(&[c.clone(), s, three], &[0.1, 0.1 + 1e-9, 0.8], step).unwrap();
        assert_eq!((id.m, id.multiplicity), (7, 2));
        assert!(id.purity > 100.0, "{id:?}");
        // Two different m with equal eigenvalues are not a pair.
        let five = inner(&p, &radial(&p, 5.0, 0.0));
        let id = identify_of(&[c, five], &[0.1, 0.1], step).unwrap();
        assert_eq!((id.m, id.multiplicity), (7, 1));
    }

    #[test]
    fn a_sector_reports_multiples_of_k() {
        let (p, step) = problem(Some(8));
        let profile = inner(&p, &radial(&p, 16.0, 0.3));
        assert_eq!(dominant_m_of(&profile, step).unwrap().0, 16);
    }

    #[test]
    fn vertex_fields_are_scaled_to_unit_displacement() {
        let (p, _) = problem(None);
        let x: Vec<f64> = radial(&p, 4.0, 0.0).iter().map(|v| 3.0 * v).collect();
        let state = Records::of(&p, &x, |_| true, |v| v, |c| c).merge();
        assert_eq!(state.points, p.mesh.points);
        assert_eq!(state.cells, p.mesh.cells);
        let (u, _) = vertex_fields(&state);
        let max = u.iter().map(|w| w[0].hypot(w[1])).fold(0.0, f64::max);
        assert!((max - 1.0).abs() < 1e-12);
    }
}
