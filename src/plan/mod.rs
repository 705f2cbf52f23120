//! The planner: for each computation a scene asks for, the model restube uses and why, with its
//! estimated error, wall time and memory from measured convergence rates and costs
//! ([`data`], the committed `data/convergence.toml`).
//!
//! - **Linear questions** (thresholds, sweeps, mode shapes) go to the Riccati solver: the
//!   annulus is 1-D in R once the mode's cos m Theta is factored out, and the impedance
//!   integration gives alpha_c to its tolerance in a millisecond.
//! - **The FE eigen check** ([`fe`]): the element, the mesh (radial layers, grading toward the
//!   wrinkling face, angular cells) and the domain (ring, periodic sector 2 pi / m, mirror sector
//!   pi / m of the Riccati critical m) that reach the scene's `accuracy` at the least estimated
//!   time; explicit `[fe]` settings are kept ([`Given`]) and only estimated.
//! - **Post-buckling**: the scene's mesh, its threshold error estimate, and the fold's, from the
//!   measured ratio of fold to threshold errors.
//!
//! [`run`] runs the planned FE threshold on the MPI ranks and checks it ([`check`]): the
//! measured error against the Riccati clamped value (or a second, finer solve), the FE mode
//! against the Riccati critical m, the target met or the miss reported.

pub mod buckle;
pub mod check;
pub mod data;
pub mod fe;
pub mod run;
pub mod scene;

use crate::mesh::MeshError;
use crate::model::ModelError;
use crate::scene::{Element, FeSpec, Given, Scene};
use crate::stability::mode::ModeError;
use crate::stability::{critical_mode, Faces, StabilityProblem, ThresholdError, ThresholdSettings};
use data::Convergence;
use fe::{Candidate, Constraints, Domain, Estimate, ModeProfile};

/// Why a plan could not be made or run.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// Bad or unplannable input (exit code 2).
    #[error("{0}")]
    Input(String),
    #[error("the Riccati reference for the plan: {0}")]
    Threshold(#[from] ThresholdError),
    #[error("the Riccati mode for the plan: {0}")]
    Mode(#[from] ModeError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("the committed convergence data (data/convergence.toml) is unusable: {0}")]
    Data(String),
    #[error(transparent)]
    Eigen(#[from] crate::eigen::EigenError),
}

impl PlanError {
    pub fn is_input(&self) -> bool {
        match self {
            PlanError::Input(_) | PlanError::Model(_) | PlanError::Mesh(_) => true,
            PlanError::Eigen(e) => e.is_input(),
            _ => false,
        }
    }
}

/// The FE model of one (potential, sign) problem, planned or as given, with its estimate.
#[derive(Debug, Clone)]
pub struct FePlan {
    /// The model to run (a mirror sector resolved to `sector = 2 m`).
    pub fe: FeSpec,
    /// Chosen by the planner (else the scene's own settings, estimated).
    pub planned: bool,
    /// The accuracy asked (None: the scene gave none, the plan only estimates).
    pub target: Option<f64>,
    /// None for a mesh file.
    pub estimate: Option<Estimate>,
    /// The domain's mode (m_c on the ring) and its Riccati clamped threshold (signed).
    pub m: u32,
    pub riccati_alpha: f64,
    /// The Riccati clamped scan's critical mode over the scene's m range (signed alpha).
    pub critical_m: u32,
    pub critical_alpha: f64,
    /// The critical m is the largest scanned (a larger m_max may find a lower threshold).
    pub critical_at_edge: bool,
    /// The m range of the Riccati scan (the scene's).
    pub scanned: (u32, u32),
    /// The next-lowest Riccati mode and |alpha_next / alpha_c - 1|.
    pub runner_up: Option<(u32, f64)>,
    /// The best model of each (element, domain) considered, and the uniform Mini ring.
    pub alternatives: Vec<Alternative>,
    pub why: Vec<String>,
    pub warnings: Vec<String>,
}

/// One alternative the planner weighed.
#[derive(Debug, Clone)]
pub struct Alternative {
    pub label: String,
    pub fe: FeSpec,
    pub estimate: Estimate,
}

/// The planner's freedom in `scene` for the FE model: what the scene fixed.
pub fn constraints(scene: &Scene, given: &Given) -> (Constraints, bool) {
    let mesh_fixed = given.mesh_fixed() || scene.fe.mesh.is_some();
    let c = Constraints {
        element: given.fe_key("element").then_some(scene.fe.element),
        domain: mesh_fixed.then(|| Domain::of(&scene.fe)),
        sectors_only: scene.modes.m.is_some(),
        alpha_rtol: given.fe_key("alpha_rtol").then_some(scene.fe.alpha_rtol),
    };
    (c, mesh_fixed)
}

/// Whether `restube eigen` chooses the FE model of `scene` itself: an accuracy was given and no
/// setting that fixes the mesh.
pub fn plans_fe(scene: &Scene) -> bool {
    scene.given.accuracy && !scene.given.mesh_fixed() && scene.fe.mesh.is_none()
}

fn riccati_settings(scene: &Scene) -> ThresholdSettings {
    ThresholdSettings::for_scene_bound(scene.alpha_max, crate::stability::DEFAULT_ACCURACY)
}

/// What an FE model is planned for: the threshold itself, or a quantity whose error is a
/// measured multiple of the threshold error of the same mesh (the post-buckling path, [`buckle`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Purpose {
    /// The quantity's error over the threshold error of the same mesh (1: the threshold): the
    /// threshold is planned for `accuracy / error_over_threshold`.
    pub error_over_threshold: f64,
    /// The element when the scene does not fix one (None: the cheaper estimate).
    pub element: Option<Element>,
    /// Only the mirror sector pi / m of the critical m, unless the scene fixes the domain.
    pub mirror_only: bool,
}

impl Purpose {
    /// `restube eigen`: the threshold, any element and domain.
    pub const THRESHOLD: Purpose = Purpose {
        error_over_threshold: 1.0,
        element: None,
        mirror_only: false,
    };
}

/// The FE model of `p` (any faces: the FE model clamps the face that does not wrinkle) for
/// `scene`: planned for `scene.accuracy` when [`plans_fe`], else the scene's settings estimated.
/// `m` is the wavenumber `--m` fixed (the FE model is then a sector of it), `ranks` the MPI
/// ranks the estimate is for, `max_dofs` the work limit.
pub fn plan_fe(
    p: &StabilityProblem,
    scene: &Scene,
    m_min: u32,
    m_max: u32,
    ranks: usize,
    max_dofs: f64,
) -> Result<FePlan, PlanError> {
    plan_fe_for(
        p,
        scene,
        (m_min, m_max),
        ranks,
        max_dofs,
        Purpose::THRESHOLD,
    )
}

/// [`plan_fe`] for a `purpose`: the threshold model estimated to give the purpose's quantity
/// to `scene.accuracy` (the estimate and its alternatives are the threshold's).
pub fn plan_fe_for(
    p: &StabilityProblem,
    scene: &Scene,
    (m_min, m_max): (u32, u32),
    ranks: usize,
    max_dofs: f64,
    purpose: Purpose,
) -> Result<FePlan, PlanError> {
    let conv = Convergence::committed()?;
    let p = StabilityProblem {
        faces: Faces::Clamped,
        ..p.clone()
    };
    let settings = riccati_settings(scene);
    // The critical m as `restube eigen` finds it: bracketed past the range unless fixed.
    let extend = scene.fe.sector.is_none() && scene.modes.extends();
    let scan = critical_mode(&p.with_m(m_min), m_min, m_max, extend, &settings)?;
    let critical = scan.critical.and_then(|c| c.alpha.map(|a| (c.m, a))).ok_or_else(|| {
        PlanError::Input(format!(
            "the Riccati clamped-face model has no threshold for m = {m_min}..{m_max} below |alpha| = {}: nothing for an FE model to check",
            crate::output::report::fmt_num(settings.bound(&p))
        ))
    })?;
    let runner_up = scan
        .modes
        .iter()
        .filter(|t| t.m != critical.0)
        .filter_map(|t| t.alpha.map(|a| (t.m, (a / critical.1 - 1.0).abs())))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let at_edge = m_max > m_min && critical.0 == m_max;
    let (mut c, mesh_fixed) = constraints(scene, &scene.given);
    let planned = plans_fe(scene);
    // The mode the FE model finds: m_c on the ring, the sector's own m on a sector.
    let mut fe = scene.fe.clone();
    if fe.mirror && fe.sector.is_none() && mesh_fixed {
        fe.sector = Some(2 * critical.0 as usize);
    }
    if !planned && mesh_fixed {
        c.domain = Some(Domain::of(&fe));
    }
    if planned {
        c.element = c.element.or(purpose.element);
        if purpose.mirror_only && c.domain.is_none() {
            c.domain = Some(Domain::Mirror(2 * critical.0 as usize));
        }
    }
    let domain_m = |d: Domain| match d {
        Domain::Ring => critical.0,
        d => d.mode_step(),
    };
    let m = match c.domain {
        Some(d) if fe.mesh.is_none() => domain_m(d),
        _ => critical.0,
    };
    let alpha_m = if m == critical.0 {
        critical.1
    } else {
        crate::stability::critical_amplitude(&p.with_m(m), &settings)?
            .map(|a| a * p.sign.factor())
            .ok_or_else(|| PlanError::Input(format!("the Riccati clamped-face model has no threshold for the sector's m = {m} below |alpha| = {}", settings.bound(&p))))?
    };
    let profile = ModeProfile::new(&p.with_m(m), alpha_m)?;
    let mut why = Vec::new();
    let mut warnings = Vec::new();
    let near = profile.share_near_face((p.tube.r_outer - p.tube.r_inner) * 0.1);
    let face = p.wrinkling_face().name();
    why.push(format!(
        "the Riccati clamped scan (m = {m_min}..{m_max}) puts the critical mode at m = {}, alpha = {}; {:.0} % of its energy lies in the tenth of the wall at the {face} face",
        critical.0,
        crate::output::report::fmt_alpha(critical.1),
        100.0 * near
    ));
    if at_edge {
        warnings.push(format!("the critical m is the largest scanned (m = {m_max}): a larger m_max may find a lower threshold, and the sector would be another"));
    }
    let ranks = ranks.max(1);
    let mut alternatives = Vec::new();
    let (chosen, estimate) = if planned {
        let target = scene.accuracy / purpose.error_over_threshold;
        let list = fe::candidates(&profile, target, &c, conv, ranks, max_dofs);
        let Some(best) = list.first().cloned() else {
            return Err(PlanError::Input(format!(
                "no finite-element model within {} unknowns is estimated to reach accuracy {} for {} {} (m = {m}): ask less of the FE check (the Riccati value, exact for this question, is alpha = {})",
                crate::output::report::fmt_sig(max_dofs, 2, false),
                crate::output::report::fmt_num(target),
                p.potential,
                p.sign.name(),
                crate::output::report::fmt_alpha(alpha_m)
            )));
        };
        for cand in &list {
            alternatives.push(Alternative {
                label: label(&cand.fe),
                fe: cand.fe.clone(),
                estimate: cand.estimate,
            });
        }
        let uniform = uniform_mini_ring(&profile, target, conv, ranks, max_dofs);
        if let Some(u) = uniform {
            alternatives.push(Alternative {
                label: "uniform Mini, whole ring (the unplanned default)".into(),
                fe: u.fe,
                estimate: u.estimate,
            });
        }
        why.extend(explain(
            &best,
            &alternatives,
            target,
            (m, m_min, m_max),
            &profile,
        ));
        (best.fe, Some(best.estimate))
    } else {
        let estimate = match fe::estimate(&profile, &fe, conv, ranks) {
            Ok(e) => Some(e),
            Err(PlanError::Input(why_not)) => {
                warnings.push(format!("no estimate: {why_not}"));
                None
            }
            Err(e) => return Err(e),
        };
        why.push(if scene.given.fe {
            "the scene's own [fe] settings (explicit mesh/element settings win over the planner), estimated".into()
        } else {
            "restube eigen's default mesh (no accuracy asked: give `accuracy` to let restube choose the model), estimated".into()
        });
        if let (Some(e), true) = (estimate, scene.given.accuracy) {
            if e.error > scene.accuracy {
                warnings.push(format!(
                    "the given mesh is estimated at an error of {:.1e}, above the accuracy asked ({}): leave out the mesh settings to let restube choose",
                    e.error,
                    crate::output::report::fmt_num(scene.accuracy)
                ));
            }
        }
        (fe, estimate)
    };
    if let Some(e) = estimate {
        if e.extrapolated {
            warnings.push("the mesh (or the rank count) lies outside the calibrated range of data/convergence.toml: the estimate extrapolates".into());
        }
    }
    if let (Some((m2, gap)), Some(e)) = (runner_up, estimate) {
        if gap
            < e.error.max(if scene.given.accuracy {
                scene.accuracy
            } else {
                0.0
            })
            && matches!(Domain::of(&chosen), Domain::Ring)
        {
            warnings.push(format!(
                "the next mode, m = {m2}, is within {gap:.1e} of m = {}: at this accuracy the ring's FE model may pick either",
                critical.0
            ));
        }
    }
    Ok(FePlan {
        fe: chosen,
        planned,
        target: scene.given.accuracy.then_some(scene.accuracy),
        estimate,
        m,
        riccati_alpha: alpha_m,
        critical_m: critical.0,
        critical_alpha: critical.1,
        critical_at_edge: at_edge,
        scanned: (m_min, m_max),
        runner_up,
        alternatives,
        why,
        warnings,
    })
}

/// The cheapest uniform Mini mesh of the whole ring for the target (the comparison the plan
/// reports: what the FE model costs without planning).
fn uniform_mini_ring(
    profile: &ModeProfile,
    target: f64,
    conv: &Convergence,
    ranks: usize,
    max_dofs: f64,
) -> Option<Candidate> {
    let mut best: Option<Candidate> = None;
    let goal = target / fe::SAFETY;
    // Bisection on the layers (the error falls monotonically with them).
    let at = |nr: usize| {
        let fe = FeSpec {
            element: Element::Mini,
            mesh_n: nr,
            alpha_rtol: fe::planned_rtol(target),
            ..FeSpec::default()
        };
        fe::estimate(profile, &fe, conv, ranks)
            .ok()
            .map(|e| (fe, e))
    };
    let (mut lo, mut hi) = (2usize, 2048usize);
    if at(hi).is_none_or(|(_, e)| e.error > goal) {
        return None;
    }
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        match at(mid) {
            Some((_, e)) if e.error <= goal => hi = mid,
            _ => lo = mid,
        }
    }
    for nr in [hi] {
        let fe = FeSpec {
            element: Element::Mini,
            mesh_n: nr,
            alpha_rtol: fe::planned_rtol(target),
            ..FeSpec::default()
        };
        let Ok(e) = fe::estimate(profile, &fe, conv, ranks) else {
            continue;
        };
        if e.dofs as f64 > max_dofs {
            break;
        }
        if e.error <= goal {
            best = Some(Candidate { fe, estimate: e });
            break;
        }
    }
    best
}

/// "taylor-hood, mirror pi/8, 6 layers graded 4, 6 cells"
pub fn label(fe: &FeSpec) -> String {
    let mut s = format!(
        "{}, {}, {} layers",
        element_label(fe.element),
        Domain::of(fe).describe(),
        fe.mesh_n
    );
    if let Some(g) = fe.grading {
        s += &format!(" graded {g}");
    }
    if let Some(n) = fe.ntheta {
        s += &format!(", {n} angular cells");
    }
    s
}

pub fn element_label(e: Element) -> &'static str {
    match e {
        Element::Mini => "Mini",
        Element::TaylorHood => "Taylor-Hood",
    }
}

/// The plan's reasons; `scan` is (m, the scanned m range).
fn explain(
    best: &Candidate,
    alts: &[Alternative],
    target: f64,
    scan: (u32, u32, u32),
    profile: &ModeProfile,
) -> Vec<String> {
    let (m, m_min, m_max) = scan;
    let mut why = Vec::new();
    let e = &best.estimate;
    why.push(format!(
        "cheapest estimated model for accuracy {}: {} ({} unknowns, estimated error {:.1e} = target / {:.1}, {:.2} s)",
        crate::output::report::fmt_sig(target, 2, false),
        label(&best.fe),
        e.dofs,
        e.error,
        target / e.error,
        e.seconds
    ));
    match Domain::of(&best.fe) {
        Domain::Mirror(_) => why.push(format!(
            "domain: the mirror sector pi/{m} holds the reflection-symmetric mode cos {m} Theta and its multiples only (a simple eigenvalue, 1/{} of the ring): allowed because the Riccati scan over m = {m_min}..{m_max} makes m = {m} the critical mode",
            2 * m
        )),
        Domain::Periodic(k) => why.push(format!("domain: the periodic sector 2pi/{k} holds m = {k}, {}, ... only: allowed because the Riccati scan over m = {m_min}..{m_max} makes m = {m} the critical mode", 2 * k)),
        Domain::Ring => why.push("domain: the whole ring (the FE model finds its own critical m)".into()),
    }
    if let Some(g) = best.fe.grading {
        why.push(format!(
            "grading {g} toward the {} face: the mode decays over R/m = {:.3} from it, where the layers are thinnest",
            profile.wrinkling_face.name(),
            profile.r_at_face() / f64::from(m)
        ));
    }
    for el in [Element::Mini, Element::TaylorHood] {
        if el == best.fe.element {
            continue;
        }
        if let Some(a) = alts
            .iter()
            .find(|a| a.fe.element == el && Domain::of(&a.fe) == Domain::of(&best.fe))
        {
            why.push(format!(
                "element: {} (O(h^{:.0})) beats {} on the same domain ({} unknowns, {:.2} s estimated)",
                element_label(best.fe.element),
                if best.fe.element == Element::Mini { 2.0 } else { 4.0 },
                element_label(el),
                a.estimate.dofs,
                a.estimate.seconds
            ));
        }
    }
    if let Some(u) = alts.iter().find(|a| a.label.starts_with("uniform Mini")) {
        why.push(format!(
            "for comparison, uniform Mini on the whole ring needs {} radial layers, {} unknowns, {:.1} s estimated ({:.0}x the plan)",
            u.fe.mesh_n,
            u.estimate.dofs,
            u.estimate.seconds,
            u.estimate.seconds / e.seconds.max(1e-9)
        ));
    }
    why.push(format!("solver: SLEPc shift-and-invert (MUMPS LDL^T) with inertia checks, Newton on lambda_min from the Riccati value to alpha_rtol = {:.0e}", best.fe.alpha_rtol));
    why
}

impl ModeProfile {
    /// The radius of the wrinkling face.
    pub fn r_at_face(&self) -> f64 {
        match self.wrinkling_face {
            crate::stability::Face::Inner => self.r_inner,
            crate::stability::Face::Outer => self.r_outer,
        }
    }
}
