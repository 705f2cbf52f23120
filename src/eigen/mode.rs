//! The critical mode: its wavenumber, multiplicity, and the eigenvector as a displacement field.
//!
//! The radial displacement on the free face, `u_R(Theta) = u . e_R`, has Fourier amplitudes
//! `|c_m|` ([`crate::fem::fourier_amplitudes`]); the dominant m >= 1 names the mode (on a
//! periodic sector of angle 2 pi / k only multiples of k exist). The modes `cos m Theta` and
//! `sin m Theta` have the same eigenvalue on the (rotationally symmetric) tube: eigenvalues
//! within `1e-6` of the spectral scale of lambda_min with the same dominant m are counted as one
//! mode of that multiplicity.

use super::{EigenError, FeModel};
use crate::fem::fourier_amplitudes;

/// The identified critical mode.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ModeId {
    pub m: u32,
    /// How many of the computed eigenvalues share lambda_min and m (2 for a cos/sin pair).
    pub multiplicity: usize,
    /// |c_m| over the largest other |c_j| (j >= 1): how clean the mode is.
    pub purity: f64,
}

/// The dominant wavenumber of the global state `x` on the free face and its purity.
pub fn dominant_m(model: &FeModel, x: &[f64]) -> Result<(u32, f64), EigenError> {
    let profile = model.problem.face_profile(x, model.free_face)?;
    let k = model.mode_step();
    let m_max = (profile.theta.len() * k / 2).max(2);
    let amps = fourier_amplitudes(&profile, m_max);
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
/// and the gathered global eigenvectors.
pub fn identify_mode(
    model: &FeModel,
    lambdas: &[f64],
    vectors: &[Vec<f64>],
) -> Result<ModeId, EigenError> {
    if vectors.is_empty() || vectors.len() != lambdas.len() {
        return Err(EigenError::Search(format!(
            "{} eigenvalues for {} eigenvectors: nothing to identify",
            lambdas.len(),
            vectors.len()
        )));
    }
    let (m, purity) = dominant_m(model, &vectors[0])?;
    let scale = lambdas
        .iter()
        .fold(0.0f64, |s, l| s.max(l.abs()))
        .max(f64::MIN_POSITIVE);
    let mut multiplicity = 1;
    for (l, x) in lambdas.iter().zip(vectors).skip(1) {
        if (l - lambdas[0]).abs() <= 1e-6 * scale && dominant_m(model, x)?.0 == m {
            multiplicity += 1;
        }
    }
    Ok(ModeId {
        m,
        multiplicity,
        purity,
    })
}

/// The vertex displacements (Cartesian) and pressures of the global state `x`, scaled so that
/// the largest displacement is 1.
pub fn vertex_fields(model: &FeModel, x: &[f64]) -> (Vec<[f64; 2]>, Vec<f64>) {
    let (mut u, mut q) = vertex_values(model, x);
    normalise(&mut u, &mut q);
    (u, q)
}

/// The Taylor–Hood P2 field of the global state `x` on the 6-node triangles of the mesh
/// (XDMF `Triangle_6`): the vertices, then one node per mesh edge at its midpoint; each cell
/// lists its vertices, then its mid-edge nodes of edges (0,1), (1,2), (2,0). Displacements are
/// Cartesian and scaled so that the largest is 1 (pressures by the same factor; the P1 pressure
/// is interpolated linearly at the mid-edges). None for other elements.
pub fn p2_fields(
    model: &FeModel,
    x: &[f64],
) -> Option<(Vec<[f64; 2]>, Vec<Vec<usize>>, Vec<[f64; 2]>, Vec<f64>)> {
    let p = &model.problem;
    if p.dofs.kind != crate::fem::ElementKind::TaylorHood {
        return None;
    }
    let mesh = &p.mesh;
    let (edges, cell_edges) = mesh.edges();
    let nv = mesh.num_vertices();
    let rotate = |angle: f64, a: f64, b: f64| {
        let (sn, cs) = angle.sin_cos();
        [cs * a - sn * b, sn * a + cs * b]
    };
    let (mut u, mut q) = vertex_values(model, x);
    let mut points = mesh.points.clone();
    for (e, &[a, b]) in edges.iter().enumerate() {
        let d = p.dofs.edge_dof[p.dofs.edge_node_of_edge[e]];
        let (pa, pb) = (p.frames.angle_of_vertex[a], p.frames.angle_of_vertex[b]);
        u.push(rotate(if pa == pb { pa } else { 0.0 }, x[d], x[d + 1]));
        q.push(0.5 * (q[a] + q[b]));
        points.push([
            0.5 * (mesh.points[a][0] + mesh.points[b][0]),
            0.5 * (mesh.points[a][1] + mesh.points[b][1]),
        ]);
    }
    // Local edge i of a cell is opposite its vertex i: (0,1) is local edge 2, (1,2) 0, (2,0) 1.
    let cells = mesh
        .cells
        .iter()
        .zip(&cell_edges)
        .map(|(t, e)| vec![t[0], t[1], t[2], nv + e[2], nv + e[0], nv + e[1]])
        .collect();
    normalise(&mut u, &mut q);
    Some((points, cells, u, q))
}

/// Unscaled vertex displacements (Cartesian) and pressures.
fn vertex_values(model: &FeModel, x: &[f64]) -> (Vec<[f64; 2]>, Vec<f64>) {
    let p = &model.problem;
    let n = p.mesh.num_vertices();
    let (mut u, mut q) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for v in 0..n {
        let d = p.dofs.node_dof[p.frames.node_of_vertex[v]];
        let (sn, cs) = p.frames.angle_of_vertex[v].sin_cos();
        let (a, b) = (x[d], x[d + 1]);
        u.push([cs * a - sn * b, sn * a + cs * b]);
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
    use crate::model::{Potential, Tube};
    use crate::scene::FeSpec;
    use crate::stability::{Face, Sign};

    fn model(sector: Option<usize>) -> FeModel {
        let tube = Tube {
            r_inner: 1.0,
            r_outer: 2.0,
            mu: 1.0,
        };
        let fe = FeSpec {
            mesh_n: 4,
            ntheta: Some(if sector.is_some() { 12 } else { 96 }),
            sector,
            ..FeSpec::default()
        };
        FeModel::new(
            &Potential::Parabolic,
            &tube,
            Sign::Tensile,
            Face::Inner,
            &fe,
            1,
            1.0,
        )
        .expect("model")
    }

    /// u = f(Theta) e_R with f = cos(m Theta + phase).
    fn radial(model: &FeModel, m: f64, phase: f64) -> Vec<f64> {
        model.problem.interpolate(
            |x| {
                let (r, th) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
                let f = (m * th + phase).cos();
                [f * x[0] / r, f * x[1] / r]
            },
            |_| 0.0,
        )
    }

    #[test]
    fn a_cos_sin_pair_is_one_m_of_multiplicity_two() {
        let m = model(None);
        let (c, s) = (
            radial(&m, 7.0, 0.0),
            radial(&m, 7.0, -std::f64::consts::FRAC_PI_2),
        );
        let id = identify_mode(
            &m,
            &[0.1, 0.1 + 1e-9, 0.8],
            &[c.clone(), s, radial(&m, 3.0, 0.0)],
        )
        .unwrap();
        assert_eq!((id.m, id.multiplicity), (7, 2));
        assert!(id.purity > 100.0, "{id:?}");
        // Two different m with equal eigenvalues are not a pair.
        let id = identify_mode(&m, &[0.1, 0.1], &[c, radial(&m, 5.0, 0.0)]).unwrap();
        assert_eq!((id.m, id.multiplicity), (7, 1));
    }

    #[test]
    fn a_sector_reports_multiples_of_k() {
        let m = model(Some(8));
        assert_eq!(dominant_m(&m, &radial(&m, 16.0, 0.3)).unwrap().0, 16);
    }

    #[test]
    fn vertex_fields_are_scaled_to_unit_displacement() {
        let m = model(None);
        let (u, _) = vertex_fields(
            &m,
            &radial(&m, 4.0, 0.0)
                .iter()
                .map(|v| 3.0 * v)
                .collect::<Vec<_>>(),
        );
        let max = u.iter().map(|w| w[0].hypot(w[1])).fold(0.0, f64::max);
        assert!((max - 1.0).abs() < 1e-12);
    }
}
