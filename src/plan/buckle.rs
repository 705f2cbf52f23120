//! The post-buckling path's FE model for an accuracy (`restube buckle --accuracy TOL`, or a
//! scene's `accuracy` with a `[buckle]` table and no mesh settings), its estimate, and the run's
//! self-check.
//!
//! **The quantity** is the one `scripts/calibrate-buckle` calibrated: alpha where the followed
//! branch first reaches the amplitude A = 0.01 Ri (A: max - min radius of the free face), whose
//! relative error was measured at `alpha_at_amplitude_over_threshold` times the threshold error
//! the planner estimates for the same mesh (`[buckle]` in data/convergence.toml, median over the
//! converging calibration paths; spread `alpha_at_amplitude_spread`). So the path's mesh is the
//! threshold model ([`super::plan_fe_for`]) planned for `accuracy / ratio`, on the calibrated
//! set-up: Taylor–Hood (Mini's cells invert before the crease on every calibration path) on the
//! mirror sector pi / m of the Riccati critical m (the reflection-symmetric branch). Explicit
//! `[fe]` settings (or `--element`, `--mesh-n`, ...) win: they are only estimated.
//!
//! **The check** ([`check`]), after the run: the FE threshold the path left from against the
//! Riccati clamped value of its m (measured, as `restube eigen --accuracy` does), the branch
//! error estimated a posteriori from it (the calibration's median of branch error over *measured*
//! threshold error, `alpha_at_amplitude_over_measured_threshold`, times this run's measured
//! threshold error; its range is reported), the mode, that the
//! path reached A = 0.01 Ri, and the time and memory against the estimates. A case the
//! calibration marks not converged (its branch alpha left the finer paths), or one it never ran,
//! is not promised: the check says "not verified" and names a finer run to compare with.

use super::check::against_estimate;
use super::data::{memory_on, power_law, BuckleData, Convergence};
use super::fe::{mesh_choice, Domain, MeshShape};
use super::{plan_fe_for, plans_fe, FePlan, PlanError, Purpose};
use crate::output::buckle_report::{BucklePlanSummary, BuckleReport};
use crate::output::eigen_report::PlanCheck;
use crate::output::report::fmt_num;
use crate::scene::{Element, Scene, Start};
use crate::stability::StabilityProblem;
use serde::Serialize;

/// The amplitude A (max - min radius of the free face), in units of Ri, at which the branch's
/// alpha is the planned quantity.
pub const AMPLITUDE_OVER_RI: f64 = 0.01;

/// What the `[buckle]` calibration says of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Calibration {
    /// Among the calibration's converging paths: the estimate applies.
    Converged,
    /// Calibrated, but its branch alpha did not converge under refinement: no promise.
    NotConverged,
    /// Not among the calibration's cases (another potential, sign, m or ratio).
    NotCalibrated,
    /// No `[buckle]` table in data/convergence.toml.
    NoData,
}

impl Calibration {
    pub fn name(self) -> &'static str {
        match self {
            Calibration::Converged => "converged",
            Calibration::NotConverged => "not-converged",
            Calibration::NotCalibrated => "not-calibrated",
            Calibration::NoData => "no-data",
        }
    }
}

/// The post-buckling path's model and estimates.
#[derive(Debug, Clone)]
pub struct BucklePlan {
    /// The FE model (the threshold's plan, or the scene's mesh estimated).
    pub fe: FePlan,
    /// Chosen for the accuracy (else the scene's mesh).
    pub planned: bool,
    /// The accuracy asked of alpha at A = 0.01 Ri.
    pub target: Option<f64>,
    /// "parabolic tensile m = 8", as the calibration names its cases.
    pub case: String,
    pub calibration: Calibration,
    /// The estimated relative error of alpha at A = 0.01 Ri.
    pub error: Option<f64>,
    /// The branch error over the threshold error of the same mesh (the calibration's median).
    pub ratio: Option<f64>,
    pub spread: Option<f64>,
    /// The branch error over the run's *measured* threshold error (median; min, max) over the
    /// calibration's converging paths: the a posteriori estimate.
    pub measured_ratio: Option<(f64, [f64; 2])>,
    /// Seconds of the whole run (the threshold, then the path's steps), memory (MiB).
    pub seconds: f64,
    pub memory_mib: f64,
    /// The largest rank's memory (MiB).
    pub memory_mib_per_rank: f64,
    /// Path steps expected.
    pub steps: f64,
    /// The tube's radii and its wrinkling face (the mesh's grading is toward it).
    pub radii: (f64, f64),
    pub face: crate::stability::Face,
    pub why: Vec<String>,
    pub warnings: Vec<String>,
}

/// "parabolic tensile m = 8".
fn case_name(p: &StabilityProblem, m: u32) -> String {
    format!("{} {} m = {m}", p.potential.name(), p.sign.name())
}

/// The calibration's branch ratio, if usable.
fn usable(b: &BuckleData) -> Option<f64> {
    let r = b.alpha_at_amplitude_over_threshold;
    (r.is_finite() && r > 0.0).then_some(r)
}

/// The post-buckling path's model of `p` for `scene`: planned for `scene.accuracy` when
/// [`plans_fe`] (an accuracy and no mesh settings), else the scene's mesh estimated. `ranks`
/// the MPI ranks, `max_dofs` the work limit. Deterministic (every rank plans the same).
pub fn plan_buckle(
    p: &StabilityProblem,
    scene: &Scene,
    (m_min, m_max): (u32, u32),
    ranks: usize,
    max_dofs: f64,
) -> Result<BucklePlan, PlanError> {
    let conv = Convergence::committed()?;
    let data = conv.buckle.as_ref();
    let ratio = data.and_then(usable);
    let planned = plans_fe(scene);
    let target = scene.given.accuracy.then_some(scene.accuracy);
    let purpose = Purpose {
        error_over_threshold: ratio.unwrap_or(1.0),
        element: Some(Element::TaylorHood),
        mirror_only: true,
    };
    let mut s = scene.clone();
    if !planned {
        // The scene's mesh, estimated (its threshold error is not the path's: compared below).
        s.given.accuracy = false;
    }
    let fe = plan_fe_for(
        p,
        &s,
        (m_min, m_max),
        ranks,
        if planned { max_dofs } else { f64::INFINITY },
        purpose,
    )?;
    let case = case_name(p, fe.critical_m);
    let calibration = match data {
        None => Calibration::NoData,
        Some(b) if b.converged.contains(&case) => Calibration::Converged,
        Some(b) if b.not_converged.contains(&case) => Calibration::NotConverged,
        Some(_) => Calibration::NotCalibrated,
    };
    let mut why = vec![
        "past the threshold the question is nonlinear (the wrinkled branch, its fold, contact): only the FE model answers it".to_string(),
    ];
    let mut warnings = fe.warnings.clone();
    if planned {
        if let (Some(r), Some(b)) = (ratio, data) {
            why.push(format!(
                "planned for alpha where the branch reaches A = {AMPLITUDE_OVER_RI} Ri to accuracy {}: its error is {r:.2}x the threshold error of the same mesh (median of the calibration, spread {:.1}x), so the threshold model is planned for {} / {r:.2} = {:.1e}",
                fmt_num(scene.accuracy),
                b.alpha_at_amplitude_spread,
                fmt_num(scene.accuracy),
                scene.accuracy / r
            ));
        } else {
            warnings.push("no post-buckling calibration in data/convergence.toml: the mesh is planned for the threshold to the accuracy asked, and the path's error is not estimated".into());
        }
        if !scene.given.fe_key("element") {
            why.push("element: Taylor-Hood (Mini's cells invert before the crease on every calibration path, and Mini was slower at every error it reached: docs/bench/buckle_trade.md, docs/figures/accuracy_trade_buckle.md)".into());
        }
        why.push(format!(
            "domain: the mirror sector pi/{} (the reflection-symmetric branch, 1/{} of the ring; the calibrated set-up)",
            fe.m,
            2 * fe.m
        ));
    } else {
        why.push(if scene.given.fe {
            "the mesh is the scene's [fe] (explicit mesh settings win over the planner), estimated".into()
        } else {
            "restube buckle's default mesh (no accuracy asked: give `accuracy` to let restube choose it), estimated".into()
        });
    }
    why.extend(fe.why.iter().cloned());
    let (error, seconds, (memory_mib, memory_mib_per_rank), steps) = match (data, fe.estimate) {
        (Some(b), Some(e)) => {
            let n = e.dofs as f64 / 1e4;
            let steps = (scene.buckle.max_steps as f64).min(b.steps_to_crease);
            let step = power_law(&b.step_seconds, n);
            why.push(format!(
                "the branch's alpha at A = {AMPLITUDE_OVER_RI} Ri estimated to {:.1e} ({:.2}x the threshold error {:.1e} of the same mesh; calibration spread {:.1}x), the crease alpha to {:.1e} (spread {:.1}x); about {steps:.0} steps at {step:.3} s a step (measured: {})",
                b.alpha_at_amplitude_over_threshold * e.error,
                b.alpha_at_amplitude_over_threshold,
                e.error,
                b.alpha_at_amplitude_spread,
                b.crease_over_threshold * e.error,
                b.crease_spread,
                b.calibrated_on.join("; ")
            ));
            (
                ratio.map(|r| r * e.error),
                e.seconds + steps * step,
                memory_on(&b.memory, 1, ranks, n),
                steps,
            )
        }
        (None, Some(e)) => {
            if !planned {
                warnings.push("no post-buckling calibration in data/convergence.toml: only the threshold part is estimated".into());
            }
            (None, e.seconds, (e.memory_mib, e.memory_mib_per_rank), 0.0)
        }
        _ => (None, 0.0, (0.0, 0.0), 0.0),
    };
    match calibration {
        Calibration::Converged | Calibration::NoData => {}
        c => warnings.push(format!(
            "{case}: {}; the estimate comes from the calibration's converging paths ({}) and is not a promise: compare alpha at A = {AMPLITUDE_OVER_RI} Ri with a finer run (e.g. --mesh-n {})",
            if c == Calibration::NotConverged {
                "this path's branch alpha did not converge under refinement in the calibration (data/convergence.toml, [buckle]; docs/bench/buckle_trade.md)"
            } else {
                "this path was not among the post-buckling calibration's cases"
            },
            data.map_or(String::new(), |b| b.converged.join(", ")),
            2 * fe.fe.mesh_n
        )),
    }
    if scene.buckle.start == Start::Imperfection {
        warnings.push("the calibration followed switched branches (start = switch); the imperfect path's alpha at the amplitude is estimated as the same".into());
    }
    if ranks > 1 {
        why.push(format!("the path's step cost and memory were calibrated on 1 rank; on {ranks} ranks each rank holds its piece of the mesh and of the bordered system, so the memory's growing part is shared (an extrapolation) and the time is the 1-rank estimate"));
    }
    if let (false, Some(t), Some(e)) = (planned, target, error) {
        if e > t {
            warnings.push(format!(
                "the given mesh is estimated at an error of {e:.1e} for alpha at A = {AMPLITUDE_OVER_RI} Ri, above the accuracy asked ({}): leave out the mesh settings to let restube choose",
                fmt_num(t)
            ));
        }
    }
    if !matches!(Domain::of(&fe.fe), Domain::Mirror(_)) {
        why.push("tip: `mirror = true` in [fe] follows the reflection-symmetric branch on the mirror sector pi/m, 1/(2m) of the ring".into());
    }
    Ok(BucklePlan {
        planned,
        target,
        case,
        calibration,
        error,
        ratio,
        spread: data.map(|b| b.alpha_at_amplitude_spread),
        measured_ratio: data.and_then(|b| {
            b.alpha_at_amplitude_over_measured_threshold
                .filter(|r| r.is_finite() && *r > 0.0)
                .map(|r| {
                    (
                        r,
                        b.alpha_at_amplitude_over_measured_range.unwrap_or([r, r]),
                    )
                })
        }),
        seconds,
        memory_mib,
        memory_mib_per_rank,
        steps,
        radii: (p.tube.r_inner, p.tube.r_outer),
        face: p.wrinkling_face(),
        why,
        warnings,
        fe,
    })
}

/// The HDF5 attributes of a planned run (written with the run file, before the path).
pub fn attributes(plan: &BucklePlan) -> Vec<(&'static str, crate::output::branch_file::Value)> {
    use crate::output::branch_file::Value;
    let nan = f64::NAN;
    let shape = MeshShape::of(&plan.fe.fe, plan.radii.0, plan.radii.1, plan.face).ok();
    vec![
        ("plan_planned", Value::Integer(i64::from(plan.planned))),
        ("plan_target", Value::Real(plan.target.unwrap_or(nan))),
        (
            "plan_quantity",
            Value::Text(format!("alpha at A = {AMPLITUDE_OVER_RI} Ri")),
        ),
        (
            "plan_element",
            Value::Text(plan.fe.fe.element.name().into()),
        ),
        ("plan_mesh_n", Value::Integer(plan.fe.fe.mesh_n as i64)),
        (
            "plan_ntheta",
            Value::Integer(shape.map_or(0, |s| s.ntheta as i64)),
        ),
        (
            "plan_grading",
            Value::Real(plan.fe.fe.grading.unwrap_or(1.0)),
        ),
        ("plan_sector", Value::Text(Domain::of(&plan.fe.fe).name())),
        (
            "plan_estimated_error",
            Value::Real(plan.error.unwrap_or(nan)),
        ),
        (
            "plan_estimated_threshold_error",
            Value::Real(plan.fe.estimate.map_or(nan, |e| e.error)),
        ),
        ("plan_estimated_seconds", Value::Real(plan.seconds)),
        ("plan_estimated_memory_mib", Value::Real(plan.memory_mib)),
        (
            "plan_calibration",
            Value::Text(plan.calibration.name().into()),
        ),
    ]
}

/// The run's checks of `plan` (see the module docs), as the report carries them.
pub fn check(plan: &BucklePlan, report: &BuckleReport) -> BucklePlanSummary {
    let mut checks = Vec::new();
    let mut warnings = plan.warnings.clone();
    let bif = &report.bifurcation;
    let threshold_error = bif.riccati_alpha.map(|r| bif.eigen_alpha / r - 1.0);
    let est_threshold = plan.fe.estimate.map(|e| e.error);
    if let Some(e) = threshold_error {
        let ratio = est_threshold.map(|t| e.abs().max(1e-14) / t);
        checks.push(PlanCheck {
            check: "threshold".into(),
            passed: ratio.is_none_or(|r| {
                (1.0 / super::check::ESTIMATE_FACTOR..=super::check::ESTIMATE_FACTOR).contains(&r)
            }),
            detail: format!(
                "the FE threshold the path leaves from is {e:+.2e} from the Riccati clamped value of m = {}{}",
                bif.m,
                ratio.map_or(String::new(), |r| format!(
                    "; estimated {:.1e} (measured / estimated = {r:.2})",
                    est_threshold.unwrap_or(f64::NAN)
                ))
            ),
        });
        checks.push(PlanCheck {
            check: "from above".into(),
            passed: e > -1e-3,
            detail: if e > -1e-3 {
                "FE above the continuum value, as FE thresholds converge".into()
            } else {
                format!("FE below the continuum value by {:.1e}: unexpected", -e)
            },
        });
    }
    // The calibration's ratio to the measured threshold error where it has one (else to the
    // estimated one, applied to the measured error).
    let (post_ratio, post_range) = match (plan.measured_ratio, plan.ratio) {
        (Some((r, range)), _) => (Some(r), Some(range)),
        (None, r) => (r, None),
    };
    let a_posteriori = match (post_ratio, threshold_error) {
        (Some(r), Some(e)) => Some(r * e.abs()),
        _ => None,
    };
    let sector = !matches!(Domain::of(&plan.fe.fe), Domain::Ring);
    let mode_ok = bif.m == plan.fe.m
        && (!sector || (plan.fe.m == plan.fe.critical_m && !plan.fe.critical_at_edge));
    checks.push(PlanCheck {
        check: "mode".into(),
        passed: mode_ok,
        detail: format!(
            "the path's mode m = {} {} the ring's critical mode by the Riccati scan over m = {}..{} (m = {}{})",
            bif.m,
            if bif.m == plan.fe.critical_m { "is" } else { "is NOT" },
            plan.fe.scanned.0,
            plan.fe.scanned.1,
            plan.fe.critical_m,
            if plan.fe.critical_at_edge { ", the largest scanned" } else { "" }
        ),
    });
    let reached = report.alpha_at_amplitude;
    checks.push(PlanCheck {
        check: "amplitude reached".into(),
        passed: reached.is_some(),
        detail: match reached {
            Some(a) => format!(
                "the branch reaches A = {AMPLITUDE_OVER_RI} Ri at alpha = {a:.8}"
            ),
            None => format!(
                "the path stopped ({}) before the branch reached A = {AMPLITUDE_OVER_RI} Ri: the planned quantity was not measured",
                report.stop
            ),
        },
    });
    let met = match (plan.target, plan.calibration, a_posteriori, reached) {
        (None, ..) => None,
        (Some(t), Calibration::Converged, Some(e), Some(_)) => Some(e <= t),
        _ => None,
    };
    if let Some(t) = plan.target {
        let detail = match (met, a_posteriori) {
            (Some(ok), Some(e)) => format!(
                "{:.2} x the measured threshold error = {e:.1e} ({}), accuracy asked {t:.0e}: {}",
                post_ratio.unwrap_or(f64::NAN),
                match (post_range, threshold_error) {
                    (Some([lo, hi]), Some(te)) => format!(
                        "the calibration's paths ranged {lo:.2}-{hi:.2}x: {:.1e} to {:.1e}",
                        lo * te.abs(),
                        hi * te.abs()
                    ),
                    _ => format!("calibration spread {:.1}x", plan.spread.unwrap_or(f64::NAN)),
                },
                if ok { "met" } else { "MISSED" }
            ),
            (_, e) => format!(
                "{}accuracy asked {t:.0e}: NOT VERIFIED ({})",
                e.map_or(String::new(), |e| format!(
                    "{:.2} x the measured threshold error = {e:.1e}, ",
                    post_ratio.unwrap_or(f64::NAN)
                )),
                match (plan.calibration, reached) {
                    (_, None) => "the path did not reach the amplitude".to_string(),
                    (Calibration::NotConverged, _) => format!(
                        "{}: the calibration marks this case not converged",
                        plan.case
                    ),
                    (Calibration::NotCalibrated, _) =>
                        format!("{}: not a calibration case", plan.case),
                    (Calibration::NoData, _) => "no [buckle] calibration".into(),
                    (Calibration::Converged, _) =>
                        "no Riccati value of the FE mode to measure the threshold against".into(),
                }
            ),
        };
        checks.push(PlanCheck {
            check: "branch error".into(),
            passed: met == Some(true),
            detail,
        });
        match met {
            Some(false) => warnings.push(format!(
                "the accuracy asked ({t:.0e}) of alpha at A = {AMPLITUDE_OVER_RI} Ri was missed: estimated a posteriori {:.1e}",
                a_posteriori.unwrap_or(f64::NAN)
            )),
            None => warnings.push(format!(
                "the accuracy asked ({t:.0e}) of alpha at A = {AMPLITUDE_OVER_RI} Ri is not verified: compare with a finer run (--mesh-n {}, same settings)",
                2 * plan.fe.fe.mesh_n
            )),
            Some(true) => {}
        }
    }
    let measured_seconds = report.cpu_seconds.unwrap_or(report.seconds);
    // A resumed run measured only the steps after the resume: not compared.
    if plan.seconds > 0.0 && !report.resumed {
        let mut c = against_estimate(
            "time estimate",
            measured_seconds,
            plan.seconds,
            format!(
                "measured {measured_seconds:.2} {} s / estimated {:.2} s",
                if report.cpu_seconds.is_some() {
                    "CPU"
                } else {
                    "wall"
                },
                plan.seconds
            ),
        );
        c.detail += &format!(" ({} steps run, {:.0} estimated)", report.steps, plan.steps);
        checks.push(c);
    }
    if let (Some(mem), true) = (
        report.peak_memory_mib,
        plan.memory_mib > 0.0 && !report.resumed,
    ) {
        checks.push(against_estimate(
            "memory estimate",
            mem,
            plan.memory_mib,
            format!(
                "measured {mem:.0} MiB / estimated {:.0} MiB",
                plan.memory_mib
            ),
        ));
    }
    let largest = report
        .peak_memory_mib_per_rank
        .iter()
        .copied()
        .reduce(f64::max);
    if let (Some(mem), true) = (
        largest,
        plan.memory_mib_per_rank < plan.memory_mib && !report.resumed,
    ) {
        checks.push(against_estimate(
            "memory per rank estimate",
            mem,
            plan.memory_mib_per_rank,
            format!(
                "largest rank measured {mem:.0} MiB / estimated {:.0} MiB",
                plan.memory_mib_per_rank
            ),
        ));
    }
    BucklePlanSummary {
        planned: plan.planned,
        quantity: format!("alpha at A = {AMPLITUDE_OVER_RI} Ri"),
        mesh: mesh_choice(&plan.fe.fe, plan.radii, plan.face),
        target: plan.target,
        case: plan.case.clone(),
        calibration: plan.calibration.name(),
        estimated_error: plan.error,
        estimated_threshold_error: est_threshold,
        estimated_seconds: plan.seconds,
        estimated_memory_mib: plan.memory_mib,
        estimated_memory_mib_per_rank: plan.memory_mib_per_rank,
        estimated_dofs: plan.fe.estimate.map(|e| e.dofs),
        measured_threshold_error: threshold_error,
        a_posteriori_error: a_posteriori,
        met,
        checks,
        why: plan.why.clone(),
        warnings,
    }
}

/// The HDF5 attributes of the check (written at the end of the run).
pub fn check_attributes(
    s: &BucklePlanSummary,
) -> Vec<(&'static str, crate::output::branch_file::Value)> {
    use crate::output::branch_file::Value;
    let nan = f64::NAN;
    vec![
        (
            "plan_measured_threshold_error",
            Value::Real(s.measured_threshold_error.unwrap_or(nan)),
        ),
        (
            "plan_a_posteriori_error",
            Value::Real(s.a_posteriori_error.unwrap_or(nan)),
        ),
        (
            "plan_met",
            Value::Text(
                match s.met {
                    Some(true) => "met",
                    Some(false) => "missed",
                    None if s.target.is_some() => "not verified",
                    None => "no target",
                }
                .into(),
            ),
        ),
    ]
}
