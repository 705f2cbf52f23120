//! What is measured at each point of a branch (the paper's section 4 and the checks on the
//! discretisation): the wrinkle amplitude, the free face's Fourier spectrum and its dominant m,
//! the energies, det F and the cell-wise volume error, and whether the face touches itself.

use super::branch::BranchProblem;
use super::contact::{ring_polygon, self_crossing, Crossing};
use super::ContinuationError;
use crate::fem::fourier_amplitudes;
use crate::mesh::CutCondition;
use crate::petsc::Vector;

/// The measures of one state.
#[derive(Debug, Clone, PartialEq)]
pub struct Measures {
    /// Pi(u, q) (the Lagrangian) at the state.
    pub energy: f64,
    /// ∫ W(F) dX.
    pub strain_energy: f64,
    /// Pi at u = 0 on the same mesh and alpha.
    pub e_theo: f64,
    /// max - min radius of the deformed free face.
    pub amplitude: f64,
    /// |c_m| of the free face's radial displacement, m = 0, 1, ...
    pub spectrum: Vec<f64>,
    /// The m >= 1 of the largest |c_m| (on a sector: among the modes it holds).
    pub dominant_m: u32,
    pub min_det_f: f64,
    pub max_volume_error: f64,
    /// Where the face crosses itself, if it does.
    pub contact: Option<Crossing>,
}

impl Measures {
    pub fn energy_ratio(&self) -> f64 {
        self.energy / self.e_theo
    }
}

/// The wavenumbers a mesh holds: every m >= 1 on the ring; multiples of k on a periodic sector
/// 2 pi / k; multiples of k / 2 on a mirror sector (its cuts are symmetry lines).
pub fn mode_step(problem: &BranchProblem) -> usize {
    match problem.problem().mesh.sector {
        None => 1,
        Some(s) if s.cut == CutCondition::Periodic => s.k,
        Some(s) => (s.k / 2).max(1),
    }
}

/// The number of |c_m| kept per step: up to half the nodes of the ring's free face, at most 128.
pub fn spectrum_len(problem: &BranchProblem) -> usize {
    let nodes = problem.face_vertices();
    let k = problem.problem().mesh.sector.map_or(1, |s| s.k);
    (nodes * k / 2).clamp(2, 128) + 1
}

/// The measures at `(x, alpha)`: energies and det F summed or maximised over the ranks' own
/// cells, the free face gathered on every rank (all ranks compute the same, so decisions taken
/// from them agree). Collective.
pub fn measure(
    problem: &mut BranchProblem,
    x: &Vector,
    alpha: f64,
) -> Result<Measures, ContinuationError> {
    let energy = problem.energy(x, alpha)?;
    let e_theo = problem.e_theo(alpha)?;
    let deformation = problem.deformation(x)?;
    let (face, profile) = problem.face(x)?;
    let len = spectrum_len(problem);
    let spectrum = fourier_amplitudes(&profile, len - 1);
    let step = mode_step(problem);
    let dominant_m = (1..spectrum.len())
        .filter(|m| m % step == 0)
        .max_by(|&a, &b| spectrum[a].total_cmp(&spectrum[b]))
        .unwrap_or(0) as u32;
    let polygon = ring_polygon(&face.deformed, problem.problem().mesh.sector);
    Ok(Measures {
        energy: energy.lagrangian,
        strain_energy: energy.strain,
        e_theo,
        amplitude: face.amplitude(),
        spectrum,
        dominant_m,
        min_det_f: deformation.min_det,
        max_volume_error: deformation.max_volume_error,
        contact: self_crossing(&polygon),
    })
}
