//! `restube eigen` with a plan: the FE model chosen (or estimated) by [`super::plan_fe`], the
//! threshold by [`crate::eigen::run::threshold_report`], and the checks of [`super::check`].
//! Collective (every rank plans identically: the plan is deterministic).
//!
//! When the first solve misses the target, the error model is corrected by the measured /
//! estimated ratio for this problem and the refined plan is solved once more (the report says
//! so: `attempts = 2`); when Riccati has no value for the FE mode, a second solve on a mesh twice
//! as fine measures the error instead.

use super::check::{check, Measured};
use super::data::Convergence;
use super::fe::{self, mesh_choice, Domain, MeshShape, ModeProfile};
use super::{FePlan, PlanError};
use crate::eigen::run::threshold_report;
use crate::output::eigen_report::{EigenReport, PlanSummary};
use crate::petsc::Petsc;
use crate::scene::Scene;
use crate::stability::StabilityProblem;
use std::path::Path;

/// The FE threshold of `p` with the planned (or estimated) model of `scene`, checked.
pub fn planned_report(
    petsc: &Petsc,
    p: &StabilityProblem,
    scene: &Scene,
    m_min: u32,
    m_max: u32,
    out: Option<&Path>,
    max_dofs: f64,
) -> Result<EigenReport, PlanError> {
    let ranks = petsc.size() as usize;
    let plan = super::plan_fe(p, scene, m_min, m_max, ranks, max_dofs)?;
    let mut report = solve(petsc, p, scene, &plan, m_min, m_max, out)?;
    let (mut outcome, order) = measure(petsc, p, scene, &plan, &report, m_min, m_max)?;
    let mut attempts = 1;
    let mut first_error = None;
    let mut plan = plan;
    if outcome.met == Some(false) && plan.planned {
        if let (Some(e), Some(est)) = (outcome.measured_error, plan.estimate) {
            if e.abs() > est.error {
                // Correct the constant of the element used by the measured ratio, and re-plan.
                let mut conv = Convergence::committed()?.clone();
                let ratio = e.abs() / est.error;
                let data = match plan.fe.element {
                    crate::scene::Element::Mini => &mut conv.mini,
                    crate::scene::Element::TaylorHood => &mut conv.taylor_hood,
                };
                data.constant *= ratio;
                let profile = ModeProfile::new(
                    &StabilityProblem {
                        faces: crate::stability::Faces::Clamped,
                        ..p.with_m(plan.m)
                    },
                    plan.riccati_alpha,
                )?;
                let c = fe::Constraints {
                    element: Some(plan.fe.element),
                    domain: Some(Domain::of(&plan.fe)),
                    sectors_only: false,
                    alpha_rtol: Some(plan.fe.alpha_rtol),
                };
                if let Some(best) =
                    fe::candidates(&profile, scene.accuracy, &c, &conv, ranks, max_dofs).first()
                {
                    first_error = Some(e);
                    attempts = 2;
                    plan.fe = best.fe.clone();
                    plan.estimate = Some(best.estimate);
                    plan.why.push(format!("refined after the first solve missed the target (measured error {e:+.2e}, {ratio:.1}x the estimate)"));
                    report = solve(petsc, p, scene, &plan, m_min, m_max, out)?;
                    (outcome, _) = measure(petsc, p, scene, &plan, &report, m_min, m_max)?;
                }
            }
        }
    }
    let _ = order;
    let mut warnings = plan.warnings.clone();
    warnings.extend(outcome.warnings.iter().cloned());
    let reference = if report.riccati_alpha.is_some() {
        "riccati clamped value of the FE mode's m"
    } else {
        "a second solve on a mesh twice as fine (Richardson)"
    };
    report.plan = Some(PlanSummary {
        planned: plan.planned,
        mesh: mesh_choice(
            &plan.fe,
            (p.tube.r_inner, p.tube.r_outer),
            p.wrinkling_face(),
        ),
        target: plan.target,
        estimated_error: plan.estimate.map(|e| e.error),
        estimated_seconds: plan.estimate.map(|e| e.seconds),
        estimated_memory_mib: plan.estimate.map(|e| e.memory_mib),
        estimated_memory_mib_per_rank: plan.estimate.map(|e| e.memory_mib_per_rank),
        estimated_dofs: plan.estimate.map(|e| e.dofs),
        measured_error: outcome.measured_error,
        error_reference: reference.into(),
        met: outcome.met,
        checks: outcome.checks,
        why: plan.why.clone(),
        warnings,
        attempts,
        first_error,
    });
    Ok(report)
}

fn solve(
    petsc: &Petsc,
    p: &StabilityProblem,
    scene: &Scene,
    plan: &FePlan,
    m_min: u32,
    m_max: u32,
    out: Option<&Path>,
) -> Result<EigenReport, PlanError> {
    let mut s = scene.clone();
    s.fe = plan.fe.clone();
    Ok(threshold_report(petsc, p, &s, m_min, m_max, out)?)
}

/// The checks of `report`; without a Riccati value for its m, a second solve on a mesh twice as
/// fine gives the error by Richardson extrapolation.
fn measure(
    petsc: &Petsc,
    p: &StabilityProblem,
    scene: &Scene,
    plan: &FePlan,
    report: &EigenReport,
    m_min: u32,
    m_max: u32,
) -> Result<(super::check::Outcome, f64), PlanError> {
    let conv = Convergence::committed()?;
    let order = conv.element(plan.fe.element).order;
    let mut measured = Measured {
        alpha: report.alpha,
        m: report.m,
        reference: report.riccati_alpha,
        riccati: report.riccati_alpha.is_some(),
        error: None,
        // CPU seconds where known: the estimates are for cores nobody else is using.
        seconds: report.cpu_seconds.unwrap_or(report.seconds),
        memory_mib: report.peak_memory_mib,
        memory_mib_per_rank: report
            .peak_memory_mib_per_rank
            .iter()
            .copied()
            .reduce(f64::max),
    };
    if report.riccati_alpha.is_none() && plan.fe.mesh.is_none() {
        let mut finer = plan.clone();
        finer.fe.mesh_n *= 2;
        finer.fe.ntheta =
            MeshShape::of(&plan.fe, p.tube.r_inner, p.tube.r_outer, p.wrinkling_face())
                .ok()
                .map(|s| 2 * s.ntheta);
        let fine = solve(petsc, p, scene, &finer, m_min, m_max, None)?;
        let e = (report.alpha - fine.alpha) / fine.alpha / (1.0 - 2f64.powf(-order));
        measured.reference = Some(fine.alpha);
        measured.error = Some(e);
    }
    Ok((check(plan, &measured), order))
}
