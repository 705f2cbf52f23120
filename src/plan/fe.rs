//! The finite-element model for a target accuracy: the error, time and memory of a mesh
//! (element, radial layers, grading, angular cells, ring / periodic sector / mirror sector)
//! estimated from the committed convergence data, and the cheapest one that meets the target.
//!
//! **Error.** The FE threshold of mode m converges from above; its relative error is estimated as
//!
//! ```text
//! e = C ( sum_l W_l (m h_l / R_l)^p  +  c_theta (m dTheta)^q )
//! ```
//!
//! with W_l the share of the Riccati mode's energy density `(U'^2 + V'^2 + m^2 (U^2 + V^2)/R^2) R`
//! in radial layer l (thickness h_l, mean radius R_l), and dTheta the angular cell. The mode
//! varies on the length R/m in both directions, so `m h / R` and `m dTheta` are the cell sizes in
//! units of the mode's own scale, and the energy weights say where in the wall resolution matters
//! (a high-m mode lives in a boundary layer on the wrinkling face: grading pays there). p, C and
//! q, c_theta are per element (Mini p ~ 2, Taylor–Hood p ~ 4), fitted to FE runs against the Riccati
//! clamped value (`scripts/calibrate-convergence`).
//!
//! **Cost.** The unknowns N follow from the mesh exactly; seconds = setup(N) + n_eval x
//! evaluation(N), n_eval the Newton evaluations from the Riccati start to `alpha_rtol`; memory
//! (peak resident, summed over ranks) = a + b N^c.

use super::data::{power_law, Convergence, ElementData};
use super::PlanError;
use crate::mesh::{AnnulusMesh, BoundaryTag, CutCondition, Sector};
use crate::output::plan_report::MeshChoice;
use crate::scene::{Element, FeSpec};
use crate::stability::mode::mode_shape;
use crate::stability::{Face, StabilityProblem};
use serde::Serialize;
use std::f64::consts::PI;

/// Where the critical mode's energy lies through the wall.
#[derive(Debug, Clone)]
pub struct ModeProfile {
    pub m: u32,
    /// The Riccati clamped-face threshold of m (signed).
    pub alpha: f64,
    pub wrinkling_face: Face,
    pub r_inner: f64,
    pub r_outer: f64,
    /// Ascending radii and the cumulative share of the energy from r_inner (0 to 1).
    r: Vec<f64>,
    cumulative: Vec<f64>,
}

impl ModeProfile {
    /// The profile of `p` (faces as given; the planner passes the clamped problem) at its
    /// threshold `alpha` (signed).
    pub fn new(p: &StabilityProblem, alpha: f64) -> Result<ModeProfile, PlanError> {
        let mode = mode_shape(p, alpha, &Default::default())?;
        let m = f64::from(p.m);
        let n = mode.r.len();
        if n < 3 {
            return Err(PlanError::Input(format!(
                "the Riccati mode of m = {} has too few points to weigh the mesh",
                p.m
            )));
        }
        let d = |f: &[f64], i: usize| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (f[b] - f[a]) / (mode.r[b] - mode.r[a])
        };
        let w: Vec<f64> = (0..n)
            .map(|i| {
                let r = mode.r[i];
                let (du, dv) = (d(&mode.u, i), d(&mode.v, i));
                (du * du + dv * dv + m * m * (mode.u[i].powi(2) + mode.v[i].powi(2)) / (r * r)) * r
            })
            .collect();
        let mut cumulative = vec![0.0; n];
        for i in 1..n {
            cumulative[i] =
                cumulative[i - 1] + 0.5 * (w[i] + w[i - 1]) * (mode.r[i] - mode.r[i - 1]);
        }
        let total = cumulative[n - 1];
        if !(total.is_finite() && total > 0.0) {
            return Err(PlanError::Input(format!(
                "the Riccati mode of m = {} has no finite energy to weigh the mesh with",
                p.m
            )));
        }
        cumulative.iter_mut().for_each(|c| *c /= total);
        Ok(ModeProfile {
            m: p.m,
            alpha,
            wrinkling_face: p.wrinkling_face(),
            r_inner: p.tube.r_inner,
            r_outer: p.tube.r_outer,
            r: mode.r,
            cumulative,
        })
    }

    /// The share of the energy in r_inner..=r.
    fn share_below(&self, r: f64) -> f64 {
        let i = self.r.partition_point(|&x| x < r);
        if i == 0 {
            return 0.0;
        }
        if i >= self.r.len() {
            return 1.0;
        }
        let t = (r - self.r[i - 1]) / (self.r[i] - self.r[i - 1]);
        self.cumulative[i - 1] + t * (self.cumulative[i] - self.cumulative[i - 1])
    }

    /// `sum_l W_l (m h_l / R_l)^p` over the layers between consecutive `radii`.
    pub fn radial_term(&self, radii: &[f64], p: f64) -> f64 {
        let m = f64::from(self.m);
        radii
            .windows(2)
            .map(|w| {
                let share = self.share_below(w[1]) - self.share_below(w[0]);
                share * (m * (w[1] - w[0]) / (0.5 * (w[0] + w[1]))).powf(p)
            })
            .sum()
    }

    /// The share of the energy within `depth` of the wrinkling face (for the plan's "why").
    pub fn share_near_face(&self, depth: f64) -> f64 {
        match self.wrinkling_face {
            Face::Inner => self.share_below(self.r_inner + depth),
            Face::Outer => 1.0 - self.share_below(self.r_outer - depth),
        }
    }
}

/// The domain of the FE model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Domain {
    Ring,
    /// The periodic sector 2 pi / k (holds m = k, 2k, ...).
    Periodic(usize),
    /// The mirror sector 2 pi / k = pi / (k/2) (holds the reflection-symmetric m = k/2, k, ...).
    Mirror(usize),
}

impl Domain {
    pub fn of(fe: &FeSpec) -> Domain {
        match fe.sector {
            None => Domain::Ring,
            Some(k) if fe.mirror => Domain::Mirror(k),
            Some(k) => Domain::Periodic(k),
        }
    }

    /// The angle meshed.
    pub fn span(self) -> f64 {
        match self {
            Domain::Ring => 2.0 * PI,
            Domain::Periodic(k) | Domain::Mirror(k) => 2.0 * PI / k as f64,
        }
    }

    /// The lowest wavenumber the domain holds besides multiples (1 for the ring).
    pub fn mode_step(self) -> u32 {
        match self {
            Domain::Ring => 1,
            Domain::Periodic(k) => k as u32,
            Domain::Mirror(k) => (k / 2).max(1) as u32,
        }
    }

    pub fn describe(self) -> String {
        match self {
            Domain::Ring => "whole ring".into(),
            Domain::Periodic(k) => format!("periodic sector 2pi/{k}"),
            Domain::Mirror(k) => format!("mirror sector pi/{}", k / 2),
        }
    }

    /// The domain's name in the plan's JSON (`sector`).
    pub fn name(self) -> String {
        match self {
            Domain::Ring => "ring".into(),
            Domain::Periodic(k) => format!("periodic 2pi/{k}"),
            Domain::Mirror(k) => format!("mirror pi/{}", k / 2),
        }
    }
}

/// The mesh of `fe` as the reports show it ([`MeshChoice`]; 0 angular cells where the mesh is a
/// file).
pub fn mesh_choice(fe: &FeSpec, radii: (f64, f64), face: crate::stability::Face) -> MeshChoice {
    let shape = MeshShape::of(fe, radii.0, radii.1, face).ok();
    MeshChoice {
        element: fe.element.name(),
        mesh_n: fe.mesh_n,
        ntheta: shape.map_or(0, |s| s.ntheta),
        grading: fe.grading,
        sector: Domain::of(fe).name(),
        alpha_rtol: fe.alpha_rtol,
    }
}

/// What a mesh costs and how accurate it is, estimated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Relative error of alpha_c against the continuum (Riccati clamped) value.
    pub error: f64,
    /// Seconds of the FE work (setup, assembly, eigensolves) on `ranks` ranks, on cores nobody
    /// else uses (calibrated on CPU seconds: on shared cores the wall time is longer).
    pub seconds: f64,
    /// Peak resident memory summed over the ranks, MiB.
    pub memory_mib: f64,
    /// The largest rank's peak resident memory, MiB ([`super::data::CostData::memory_on`]).
    pub memory_mib_per_rank: f64,
    pub dofs: usize,
    pub cells: usize,
    /// Newton evaluations (factorisations) expected.
    pub evaluations: usize,
    /// Elements per wavelength of the mode on the wrinkling face.
    pub per_wavelength: f64,
    /// Outside the calibrated range of meshes (elements per wavelength, layers) or ranks.
    pub extrapolated: bool,
}

/// The resolved mesh of an FE spec: layers' radii, angular cells on the domain, the domain.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshShape {
    pub radii: Vec<f64>,
    pub ntheta: usize,
    pub domain: Domain,
}

impl MeshShape {
    /// The generated mesh of `fe` (after any mirror sector has been resolved, e.g. by
    /// `eigen::run::mesh_spec`), graded toward `face`.
    pub fn of(fe: &FeSpec, r_inner: f64, r_outer: f64, face: Face) -> Result<MeshShape, PlanError> {
        if fe.mesh.is_some() {
            return Err(PlanError::Input(
                "a mesh file cannot be estimated (the planner knows the generated meshes only)"
                    .into(),
            ));
        }
        let tube = crate::model::Tube {
            r_inner,
            r_outer,
            mu: 1.0,
        };
        let mut spec = AnnulusMesh::new(&tube, fe.mesh_n);
        if let Some(n) = fe.ntheta {
            spec = spec.ntheta(n);
        }
        if let Some(g) = fe.grading {
            spec = spec.graded(
                if face == Face::Inner {
                    BoundaryTag::Inner
                } else {
                    BoundaryTag::Outer
                },
                g,
            );
        }
        if let Some(k) = fe.sector {
            spec = spec.sector(Sector::new(
                k,
                if fe.mirror {
                    CutCondition::Mirror
                } else {
                    CutCondition::Periodic
                },
            )?);
        }
        Ok(MeshShape {
            radii: spec.radii()?,
            ntheta: spec.resolved_ntheta()?,
            domain: Domain::of(fe),
        })
    }

    pub fn layers(&self) -> usize {
        self.radii.len() - 1
    }

    /// Vertices, with the periodic cuts and the ring's seam identified.
    fn nodes(&self, nr: usize, nt: usize) -> usize {
        match self.domain {
            Domain::Ring | Domain::Periodic(_) => nr * nt,
            Domain::Mirror(_) => nr * (nt + 1),
        }
    }

    /// Unknowns of the FE problem (as `Problem::num_dofs` counts them: the condensed Mini has
    /// two displacements and a pressure per vertex; Taylor–Hood P2 displacements and P1 pressures).
    pub fn dofs(&self, element: Element) -> usize {
        let (nr, nt) = (self.layers(), self.ntheta);
        let p1 = self.nodes(nr + 1, nt);
        match element {
            Element::Mini => 3 * p1,
            Element::TaylorHood => 2 * self.nodes(2 * nr + 1, 2 * nt) + p1,
        }
    }

    pub fn cells(&self) -> usize {
        2 * self.layers() * self.ntheta
    }

    /// Elements per wavelength of mode m along the wrinkling face.
    pub fn per_wavelength(&self, m: u32) -> f64 {
        self.ntheta as f64 * 2.0 * PI / self.domain.span() / f64::from(m.max(1))
    }
}

/// Newton evaluations from the Riccati start (relative distance `error`) to `rtol`: two, plus
/// one per halving of the digits still missing (measured: 2 to 6).
pub fn evaluations(error: f64, rtol: f64) -> usize {
    let e = error.clamp(1e-14, 0.5);
    let digits = rtol.ln() / e.ln();
    if digits <= 1.0 {
        return 1;
    }
    (1.0 + digits.log2().ceil()).clamp(1.0, 12.0) as usize
}

/// The error estimate of `shape` with `data` for the mode `profile` (the domain's mode: the
/// profile's m must be the one the domain finds).
pub fn error_of(profile: &ModeProfile, shape: &MeshShape, data: &ElementData) -> f64 {
    let m = f64::from(profile.m);
    let dtheta = shape.domain.span() / shape.ntheta as f64;
    data.scale(profile.m)
        * (profile.radial_term(&shape.radii, data.order)
            + data.angular * (m * dtheta).powf(data.angular_order))
}

/// The estimate of `fe` (generated mesh) for `profile`, on `ranks` ranks.
pub fn estimate(
    profile: &ModeProfile,
    fe: &FeSpec,
    conv: &Convergence,
    ranks: usize,
) -> Result<Estimate, PlanError> {
    let shape = MeshShape::of(fe, profile.r_inner, profile.r_outer, profile.wrinkling_face)?;
    Ok(estimate_shape(
        profile,
        &shape,
        fe.element,
        fe.alpha_rtol,
        conv,
        ranks,
    ))
}

pub fn estimate_shape(
    profile: &ModeProfile,
    shape: &MeshShape,
    element: Element,
    rtol: f64,
    conv: &Convergence,
    ranks: usize,
) -> Estimate {
    let data = conv.element(element);
    let error = error_of(profile, shape, data);
    let dofs = shape.dofs(element);
    let n = dofs as f64 / 1e4;
    let (cost, other_ranks) = data.cost(ranks);
    let evaluations = evaluations(error, rtol);
    let seconds =
        cost.setup[0] + cost.setup[1] * n + evaluations as f64 * power_law(&cost.evaluation, n);
    let (memory_mib, memory_mib_per_rank) = cost.memory_on(ranks, n);
    let per_wavelength = shape.per_wavelength(profile.m);
    let extrapolated = other_ranks
        || per_wavelength < data.per_wavelength[0] * 0.999
        || shape.layers() < data.layers[0]
        || shape.layers() > 2 * data.layers[1]
        || per_wavelength > 2.0 * data.per_wavelength[1];
    Estimate {
        error,
        seconds,
        memory_mib,
        memory_mib_per_rank,
        dofs,
        cells: shape.cells(),
        evaluations,
        per_wavelength,
        extrapolated,
    }
}

/// What the planner may choose: each `None` is free.
#[derive(Debug, Clone, Default)]
pub struct Constraints {
    pub element: Option<Element>,
    /// The domain is fixed (a sector or mirror was given).
    pub domain: Option<Domain>,
    /// Only sectors of the mode (one wavenumber was asked for: the ring would find its own).
    pub sectors_only: bool,
    pub alpha_rtol: Option<f64>,
}

/// A candidate FE model with its estimate.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub fe: FeSpec,
    pub estimate: Estimate,
}

/// The estimated error is kept this factor below the target (the estimates' spread on the
/// calibration set is within it).
pub const SAFETY: f64 = 2.0;

/// Gradings tried (thickest / thinnest layer; 1 = uniform).
pub const GRADINGS: [f64; 9] = [1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0];

/// The search tolerance the planner asks of the FE threshold for a target `accuracy`.
pub fn planned_rtol(accuracy: f64) -> f64 {
    (accuracy / 10.0).clamp(1e-12, 1e-4)
}

/// The domains the planner considers for the critical mode m: the ring, the periodic sector
/// 2 pi / m and the mirror sector pi / m (the last two hold m and its multiples only: the
/// Riccati scan over all m says m is the critical one).
pub fn domains(m: u32, fixed: Option<Domain>, sectors_only: bool) -> Vec<Domain> {
    match fixed {
        Some(d) => vec![d],
        None if sectors_only => vec![Domain::Periodic(m as usize), Domain::Mirror(2 * m as usize)],
        None => vec![
            Domain::Ring,
            Domain::Periodic(m as usize),
            Domain::Mirror(2 * m as usize),
        ],
    }
}

/// The cheapest (estimated seconds) generated mesh of each (element, domain) allowed that meets
/// `accuracy / SAFETY` for `profile` on `ranks` ranks, within `max_dofs`; sorted by time.
pub fn candidates(
    profile: &ModeProfile,
    accuracy: f64,
    c: &Constraints,
    conv: &Convergence,
    ranks: usize,
    max_dofs: f64,
) -> Vec<Candidate> {
    let goal = accuracy / SAFETY;
    let rtol = c.alpha_rtol.unwrap_or_else(|| planned_rtol(accuracy));
    let elements: Vec<Element> = match c.element {
        Some(e) => vec![e],
        None => vec![Element::Mini, Element::TaylorHood],
    };
    let m = profile.m;
    let doms = domains(m, c.domain, c.sectors_only);
    let mut out = Vec::new();
    for &element in &elements {
        let data = conv.element(element);
        let mut best: Vec<Option<Candidate>> = vec![None; doms.len()];
        for &g in &GRADINGS {
            for nr in 2..=400usize {
                let base = FeSpec {
                    element,
                    mesh_n: nr,
                    grading: (g > 1.0).then_some(g),
                    alpha_rtol: rtol,
                    ..FeSpec::default()
                };
                let Ok(ring) = MeshShape::of(
                    &base,
                    profile.r_inner,
                    profile.r_outer,
                    profile.wrinkling_face,
                ) else {
                    continue;
                };
                let radial = data.scale(m) * profile.radial_term(&ring.radii, data.order);
                if radial >= goal {
                    continue;
                }
                for (slot, &domain) in best.iter_mut().zip(&doms) {
                    // The fewest angular cells for the rest of the budget: c C (m dTheta)^p <= goal - radial.
                    let left = (goal - radial) / (data.scale(m) * data.angular.max(1e-300));
                    let dtheta = left.powf(1.0 / data.angular_order) / f64::from(m);
                    let span = domain.span();
                    // At least 4 cells per wavelength (the calibrated range starts above), even on
                    // the ring and the mirror sector (a symmetric mesh, as the modes are).
                    let min_nt = ((4.0 * f64::from(m) * span / (2.0 * PI)).ceil() as usize)
                        .max(if domain == Domain::Ring { 3 } else { 1 });
                    let mut nt = ((span / dtheta).ceil().max(1.0) as usize).max(min_nt);
                    if matches!(domain, Domain::Ring | Domain::Mirror(_)) {
                        nt += nt % 2;
                    }
                    let shape = MeshShape {
                        radii: ring.radii.clone(),
                        ntheta: nt,
                        domain,
                    };
                    if shape.dofs(element) as f64 > max_dofs {
                        continue;
                    }
                    let estimate = estimate_shape(profile, &shape, element, rtol, conv, ranks);
                    if estimate.error > goal * 1.0001 {
                        continue;
                    }
                    if slot
                        .as_ref()
                        .is_none_or(|b| estimate.seconds < b.estimate.seconds)
                    {
                        let fe = FeSpec {
                            ntheta: Some(nt),
                            sector: match domain {
                                Domain::Ring => None,
                                Domain::Periodic(k) | Domain::Mirror(k) => Some(k),
                            },
                            mirror: matches!(domain, Domain::Mirror(_)),
                            ..base.clone()
                        };
                        *slot = Some(Candidate { fe, estimate });
                    }
                }
                // Finer radial layers than this cannot save angular cells any more.
                if radial < 0.02 * goal {
                    break;
                }
            }
        }
        out.extend(best.into_iter().flatten());
    }
    out.sort_by(|a, b| a.estimate.seconds.total_cmp(&b.estimate.seconds));
    out
}
