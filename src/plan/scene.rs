//! The plan of a whole scene (`restube plan SCENE.toml`): every computation the scene asks for —
//! thresholds and mode shapes always, the sweep with `[sweep]`, the residual-stress profiles with
//! `[profiles]`, the FE eigen check with `[fe]`, the post-buckling path with `[buckle]` — with the
//! model, why, and the estimates. Serial and cheap: the only solves are the Riccati clamped scans
//! that locate each FE model's critical mode (milliseconds).

use super::data::Convergence;
use super::{element_label, plan_fe, FePlan, PlanError};
use crate::model::Potential;
use crate::output::plan_report::{AlternativeRow, ComputationPlan, FeSettings, PlanReport};
use crate::output::report::fmt_num;
use crate::scene::{Element, Scene};
use crate::stability::sweep::parse_ratios;
use crate::stability::{Faces, StabilityProblem};
use std::path::Path;

/// Estimated seconds of one Riccati scan of m_min..=m_max at `ratio` on one core, at `accuracy`.
pub fn scan_seconds(
    conv: &Convergence,
    ratio: f64,
    m_min: u32,
    m_max: u32,
    user: bool,
    accuracy: f64,
) -> f64 {
    let n = f64::from(m_max - m_min + 1);
    let units = n * (1.0 + 0.5 * f64::from(m_min + m_max)) * ratio.ln().max(0.05);
    // Measured (README, "the speed-accuracy trade"): 1e-6 takes 0.5x and 1e-12 1.8x the default 1e-10.
    let digits = (accuracy.clamp(1e-13, 1e-3) / 1e-10).powf(-0.1);
    (conv.riccati.seconds_per_mode * n + conv.riccati.seconds_per_unit * units)
        * digits
        * if user { 2.0 } else { 1.0 }
}

/// The Riccati error at `accuracy` (its tolerance never looser than 1e-3).
fn riccati_error(conv: &Convergence, accuracy: f64) -> f64 {
    conv.riccati.error_over_accuracy * accuracy.clamp(1e-13, 1e-3)
}

fn fe_settings(
    plan: &FePlan,
    profile_r: (f64, f64),
    face: crate::stability::Face,
) -> Option<FeSettings> {
    super::fe::MeshShape::of(&plan.fe, profile_r.0, profile_r.1, face).ok()?;
    let e = plan.estimate?;
    Some(FeSettings {
        mesh: super::fe::mesh_choice(&plan.fe, profile_r, face),
        penalty: match plan.fe.element {
            Element::TaylorHood => plan
                .fe
                .penalty
                .unwrap_or(crate::eigen::setup::DEFAULT_PENALTY),
            Element::Mini => 0.0,
        },
        dofs: e.dofs,
        cells: e.cells,
        per_wavelength: e.per_wavelength,
        evaluations: e.evaluations,
    })
}

/// The plan of `scene` (read from `path`, for the commands shown) on `ranks` MPI ranks for the
/// FE parts, within `max_dofs` unknowns.
pub fn plan_scene(
    scene: &Scene,
    path: Option<&Path>,
    ranks: usize,
    max_dofs: f64,
) -> Result<PlanReport, PlanError> {
    let conv = Convergence::committed()?;
    let (m_min, m_max) = scene.modes.bounds()?;
    let problems = scene.problems(m_min)?;
    let scene_arg = path.map_or_else(String::new, |p| format!(" {}", p.display()));
    let scene_flag = path.map_or_else(String::new, |p| format!(" --scene {}", p.display()));
    let name = scene
        .name
        .clone()
        .unwrap_or_else(|| path.map_or("scene".into(), |p| p.display().to_string()));
    let user = |p: &StabilityProblem| matches!(p.potential, Potential::User(_));
    let ratio = scene.tube.ratio();
    let mut out = Vec::new();
    let all = format!("{} (potential, sign)", problems.len());
    let threshold_seconds: f64 = problems
        .iter()
        .map(|p| scan_seconds(conv, ratio, m_min, m_max, user(p), scene.accuracy))
        .sum();
    let acc = scene.accuracy;
    out.push(ComputationPlan {
        computation: "thresholds",
        problem: all.clone(),
        model: "riccati".into(),
        settings: format!(
            "{} faces, m = {m_min}..{m_max}, accuracy {} (integrator tolerance {}), |alpha| <= {}",
            scene.faces.name(),
            fmt_num(acc),
            fmt_num(acc.clamp(1e-13, 1e-3)),
            scene.alpha_max.map_or("automatic (1000 x Biot's)".to_string(), fmt_num)
        ),
        fe: None,
        estimated_error: Some(riccati_error(conv, acc)),
        estimated_seconds: threshold_seconds,
        estimated_memory_mib: conv.riccati.memory_mib,
        estimated_memory_mib_per_rank: conv.riccati.memory_mib,
        ranks: 1,
        why: vec![
            "the question is linear (when does u = 0 lose stability?) and the tube an annulus: with u ~ cos m Theta the problem is 1-D in R, and the impedance Riccati equation gives alpha_c(m) to the integrator's tolerance".into(),
            format!(
                "measured error {:.0e} of the accuracy asked (examples/accuracy_trade.rs); an FE model needs 1e3 to 1e5 times longer for 1e-3",
                conv.riccati.error_over_accuracy
            ),
        ],
        warnings: Vec::new(),
        alternatives: Vec::new(),
        command: format!("restube threshold{scene_flag}   (restube run{scene_arg} does thresholds, modes and sweep)"),
    });
    out.push(ComputationPlan {
        computation: "modes",
        problem: all.clone(),
        model: "riccati mode shape".into(),
        settings: "U(R), V(R) at each critical (m, alpha): the stored impedance integrated back (RK4), CSV + JSON + wrinkled-tube figure".into(),
        fe: None,
        estimated_error: Some(riccati_error(conv, acc)),
        estimated_seconds: problems.len() as f64 * 2.0 * scan_seconds(conv, ratio, 2, 2, false, acc) + 0.05 * problems.len() as f64,
        estimated_memory_mib: conv.riccati.memory_mib,
        estimated_memory_mib_per_rank: conv.riccati.memory_mib,
        ranks: 1,
        why: vec!["the incremental mode is the null vector of the same 1-D problem at alpha_c".into()],
        warnings: Vec::new(),
        alternatives: Vec::new(),
        command: format!("restube run{scene_arg}   (or restube mode{scene_flag})"),
    });
    if let Some(sweep) = &scene.sweep {
        let ratios = parse_ratios(&sweep.ratios)?;
        let cores = rayon::current_num_threads().max(1) as f64;
        let per: f64 = ratios
            .iter()
            .map(|&k| {
                problems
                    .iter()
                    .map(|p| scan_seconds(conv, k, m_min, m_max, user(p), acc))
                    .sum::<f64>()
            })
            .sum();
        out.push(ComputationPlan {
            computation: "sweep",
            problem: all.clone(),
            model: "riccati".into(),
            settings: format!("Ro/Ri = {} ({} ratios), m = {m_min}..{m_max}, on {} core(s)", sweep.ratios, ratios.len(), cores),
            fe: None,
            estimated_error: Some(riccati_error(conv, acc)),
            estimated_seconds: per / cores,
            estimated_memory_mib: conv.riccati.memory_mib,
        estimated_memory_mib_per_rank: conv.riccati.memory_mib,
            ranks: 1,
            why: vec!["a scan over m at each ratio: linear, 1-D, and independent ratios in parallel (rayon)".into()],
            warnings: Vec::new(),
            alternatives: Vec::new(),
            command: format!("restube run{scene_arg}   (or restube sweep{scene_flag})"),
        });
    }
    if let Some(pr) = &scene.profiles {
        out.push(ComputationPlan {
            computation: "stress profiles",
            problem: all.clone(),
            model: "direct".into(),
            settings: format!("tau_RR = f/R and tau_TT = f' at {} radii, alpha = {}", pr.points, fmt_num(pr.alpha)),
            fe: None,
            estimated_error: Some(1e-15),
            estimated_seconds: 0.05,
            estimated_memory_mib: conv.riccati.memory_mib,
        estimated_memory_mib_per_rank: conv.riccati.memory_mib,
            ranks: 1,
            why: vec!["the residual stress is given in closed form by the potential (f' exactly, by dual numbers for expressions)".into()],
            warnings: Vec::new(),
            alternatives: Vec::new(),
            command: format!("restube run{scene_arg}"),
        });
    }
    if scene.given.fe {
        for p in &problems {
            let plan = plan_fe(p, scene, m_min, m_max, ranks, max_dofs)?;
            out.push(fe_row(p, &plan, scene, ranks, &scene_flag));
        }
    }
    if scene.given.buckle {
        for p in &problems {
            let plan = super::buckle::plan_buckle(p, scene, (m_min, m_max), ranks, max_dofs)?;
            out.push(buckle_row(p, &plan, scene, ranks, &scene_flag));
        }
    }
    let total = out.iter().map(|c| c.estimated_seconds).sum();
    Ok(PlanReport {
        scene: name,
        accuracy: scene.accuracy,
        accuracy_given: scene.given.accuracy,
        computations: out,
        estimated_seconds: total,
        data: format!("data/convergence.toml ({})", conv.measured),
    })
}

fn label_of(p: &StabilityProblem) -> String {
    format!("{} {}", p.potential, p.sign.name())
}

fn fe_row(
    p: &StabilityProblem,
    plan: &FePlan,
    _scene: &Scene,
    ranks: usize,
    scene_flag: &str,
) -> ComputationPlan {
    let e = plan.estimate;
    let mut settings = format!(
        "the face that does not wrinkle ({}) clamped, critical m = {} (Riccati clamped alpha = {})",
        p.wrinkling_face().other().name(),
        plan.critical_m,
        crate::output::report::fmt_alpha(plan.critical_alpha)
    );
    if let Some(t) = plan.target {
        settings += &format!(", accuracy {}", fmt_num(t));
    }
    ComputationPlan {
        computation: "fe-eigen",
        problem: label_of(p),
        model: if plan.planned {
            "finite elements (chosen for the accuracy)".into()
        } else {
            "finite elements (the scene's settings)".into()
        },
        settings,
        fe: fe_settings(plan, (p.tube.r_inner, p.tube.r_outer), p.wrinkling_face()),
        estimated_error: e.map(|e| e.error),
        estimated_seconds: e.map_or(0.0, |e| e.seconds),
        estimated_memory_mib: e.map_or(0.0, |e| e.memory_mib),
        estimated_memory_mib_per_rank: e.map_or(0.0, |e| e.memory_mib_per_rank),
        ranks,
        why: plan.why.clone(),
        warnings: plan.warnings.clone(),
        alternatives: plan
            .alternatives
            .iter()
            .map(|a| AlternativeRow {
                model: a.label.clone(),
                dofs: a.estimate.dofs,
                estimated_error: a.estimate.error,
                estimated_seconds: a.estimate.seconds,
                estimated_memory_mib: a.estimate.memory_mib,
            })
            .collect(),
        command: format!(
            "mpirun -n {ranks} restube eigen{scene_flag} --potential '{}' --sign {}",
            p.potential,
            p.sign.name()
        ),
    }
}

fn buckle_row(
    p: &StabilityProblem,
    plan: &super::buckle::BucklePlan,
    scene: &Scene,
    ranks: usize,
    scene_flag: &str,
) -> ComputationPlan {
    let fe = &plan.fe;
    let mut settings = format!(
        "start {}, stop at |alpha| = {} or {} steps, critical m = {}",
        scene.buckle.start.name(),
        scene.buckle.alpha_max.map_or_else(
            || format!("2 |alpha_c| = {:.6}", 2.0 * fe.critical_alpha.abs()),
            fmt_num
        ),
        scene.buckle.max_steps,
        fe.critical_m
    );
    if let Some(t) = plan.target {
        settings += &format!(
            ", accuracy {} of alpha at A = {} Ri ({}: {})",
            fmt_num(t),
            super::buckle::AMPLITUDE_OVER_RI,
            plan.case,
            plan.calibration.name()
        );
    }
    ComputationPlan {
        computation: "buckle",
        problem: label_of(p),
        model: format!(
            "finite-element continuation ({} element{}; Newton by SNES, pseudo-arclength with the bordered matrix)",
            element_label(fe.fe.element),
            if plan.planned { ", mesh chosen for the accuracy" } else { ", the scene's mesh" }
        ),
        settings,
        fe: fe_settings(fe, (p.tube.r_inner, p.tube.r_outer), p.wrinkling_face()),
        estimated_error: plan.error,
        estimated_seconds: plan.seconds,
        estimated_memory_mib: plan.memory_mib,
        estimated_memory_mib_per_rank: plan.memory_mib_per_rank,
        ranks,
        why: plan.why.clone(),
        warnings: plan.warnings.clone(),
        alternatives: Vec::new(),
        command: format!(
            "mpirun -n {ranks} restube buckle{scene_flag} --potential '{}' --sign {}",
            p.potential,
            p.sign.name()
        ),
    }
}

/// The faces the FE model uses (the clamped problem) — for callers that build one.
pub fn clamped(p: &StabilityProblem) -> StabilityProblem {
    StabilityProblem {
        faces: Faces::Clamped,
        ..p.clone()
    }
}
