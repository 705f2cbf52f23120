//! The planned FE threshold checks itself: every reduction the planner made (a sector, a mirror
//! sector, grading, a coarse mesh, an element) is verified on the run, and a missed target is
//! reported, never passed silently.
//!
//! - **error**: the measured relative error against the Riccati clamped value of the FE mode's m
//!   (the continuum answer to the same question, to 1e-10), or, where Riccati has none, from a
//!   second solve on a mesh twice as fine (Richardson: `e_h = (a_h - a_h/2) / (a_h/2 (1 - 2^-p))`);
//!   met when |e| <= the accuracy asked;
//! - **mode**: the FE mode's m is the one planned for; on a sector, that m is the ring's critical
//!   mode by the Riccati scan over all m of the scene (and not at the scan's edge);
//! - **from above**: FE thresholds converge from above (below by more than 1e-3 relative means
//!   something else is wrong);
//! - **estimate**: measured / estimated error and seconds, reported (within 3x is the planner's
//!   claim; outside it is a warning).

use super::FePlan;
use crate::output::eigen_report::PlanCheck;

/// What the run measured, for [`check`].
#[derive(Debug, Clone, Copy)]
pub struct Measured {
    pub alpha: f64,
    pub m: u32,
    /// The reference alpha (Riccati clamped of m, or the finer solve's), signed.
    pub reference: Option<f64>,
    /// Whether `reference` is the Riccati value (else a finer FE solve, already extrapolated).
    pub riccati: bool,
    /// A measured error given directly (Richardson), overriding `alpha / reference - 1`.
    pub error: Option<f64>,
    /// The FE work's CPU seconds on the busiest rank (its wall seconds where unknown).
    pub seconds: f64,
    pub memory_mib: Option<f64>,
    /// The largest rank's peak memory.
    pub memory_mib_per_rank: Option<f64>,
}

/// The outcome of the checks.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub measured_error: Option<f64>,
    pub met: Option<bool>,
    pub checks: Vec<PlanCheck>,
    pub warnings: Vec<String>,
}

/// The factor within which the plan's estimates are claimed to hold.
pub const ESTIMATE_FACTOR: f64 = 3.0;

/// `check`: `measured` against `estimated`, passed within [`ESTIMATE_FACTOR`] either way; the
/// detail is `what` ("measured 51 MiB / estimated 52 MiB") and the ratio.
pub fn against_estimate(check: &str, measured: f64, estimated: f64, what: String) -> PlanCheck {
    let ratio = measured / estimated.max(1e-9);
    PlanCheck {
        check: check.into(),
        passed: (1.0 / ESTIMATE_FACTOR..=ESTIMATE_FACTOR).contains(&ratio),
        detail: format!("{what} = {ratio:.2}"),
    }
}

pub fn check(plan: &FePlan, r: &Measured) -> Outcome {
    let mut checks = Vec::new();
    let mut warnings = Vec::new();
    let measured_error = r.error.or(r.reference.map(|a| r.alpha / a - 1.0));
    let met = match (measured_error, plan.target) {
        (Some(e), Some(t)) => {
            let ok = e.abs() <= t;
            let against = if r.riccati {
                "the Riccati clamped value"
            } else {
                "a second solve on a mesh twice as fine"
            };
            checks.push(PlanCheck {
                check: "error".into(),
                passed: ok,
                detail: format!(
                    "measured {:+.2e} against {against}, accuracy asked {t:.0e}: {}",
                    e,
                    if ok { "met" } else { "MISSED" }
                ),
            });
            Some(ok)
        }
        (None, Some(t)) => {
            checks.push(PlanCheck {
                check: "error".into(),
                passed: false,
                detail: format!(
                    "no reference to measure the error against: accuracy {t:.0e} not verified"
                ),
            });
            Some(false)
        }
        _ => None,
    };
    if let Some(e) = measured_error {
        let ok = e > -1e-3;
        checks.push(PlanCheck {
            check: "from above".into(),
            passed: ok,
            detail: if ok {
                "FE above the continuum value, as FE thresholds converge".into()
            } else {
                format!("FE below the continuum value by {:.1e}: unexpected", -e)
            },
        });
    }
    let sector = !matches!(super::fe::Domain::of(&plan.fe), super::fe::Domain::Ring);
    let mode_ok =
        r.m == plan.m && (!sector || (plan.m == plan.critical_m && !plan.critical_at_edge));
    checks.push(PlanCheck {
        check: "mode".into(),
        passed: mode_ok,
        detail: if sector {
            format!(
                "the sector's FE mode m = {} {} the ring's critical mode by the Riccati scan over m = {}..{} (m = {}{})",
                r.m,
                if r.m == plan.critical_m { "is" } else { "is NOT" },
                plan.scanned.0,
                plan.scanned.1,
                plan.critical_m,
                if plan.critical_at_edge { ", the largest scanned" } else { "" }
            )
        } else {
            format!("the ring's FE mode m = {} {} the Riccati critical m = {}", r.m, if r.m == plan.critical_m { "is" } else { "is not" }, plan.critical_m)
        },
    });
    if let (Some(e), Some(est)) = (measured_error, plan.estimate) {
        let ratio = e.abs().max(1e-14) / est.error;
        let ok = (1.0 / ESTIMATE_FACTOR..=ESTIMATE_FACTOR).contains(&ratio);
        checks.push(PlanCheck {
            check: "error estimate".into(),
            passed: ok,
            detail: format!("measured / estimated error = {ratio:.2}"),
        });
        if !ok && e.abs() > 1e-9 {
            warnings.push(format!("the measured error {:.1e} is {ratio:.1}x the estimate {:.1e} (data/convergence.toml)", e.abs(), est.error));
        }
    }
    if let Some(est) = plan.estimate {
        checks.push(against_estimate(
            "time estimate",
            r.seconds,
            est.seconds,
            format!(
                "measured {:.3} CPU s / estimated {:.3} s",
                r.seconds, est.seconds
            ),
        ));
        if let Some(mem) = r.memory_mib {
            checks.push(against_estimate(
                "memory estimate",
                mem,
                est.memory_mib,
                format!(
                    "measured {mem:.0} MiB / estimated {:.0} MiB",
                    est.memory_mib
                ),
            ));
        }
        if let (Some(mem), true) = (
            r.memory_mib_per_rank,
            est.memory_mib_per_rank < est.memory_mib,
        ) {
            checks.push(against_estimate(
                "memory per rank estimate",
                mem,
                est.memory_mib_per_rank,
                format!(
                    "largest rank measured {mem:.0} MiB / estimated {:.0} MiB",
                    est.memory_mib_per_rank
                ),
            ));
        }
    }
    if met == Some(false) {
        warnings.push(match (measured_error, plan.target) {
            (Some(e), Some(t)) => {
                format!("the accuracy asked ({t:.0e}) was missed: measured error {e:+.2e}")
            }
            _ => "the accuracy asked could not be verified".into(),
        });
    }
    Outcome {
        measured_error,
        met,
        checks,
        warnings,
    }
}

/// `Ok(output)`, or [`crate::error::AppError::Missed`] (exit code 1, the output still printed)
/// when a planned report missed its accuracy.
pub fn missed_or(
    output: String,
    reports: &[crate::output::eigen_report::EigenReport],
) -> Result<String, crate::error::AppError> {
    let missed: Vec<String> = reports
        .iter()
        .filter_map(|r| {
            r.plan.as_ref().filter(|p| p.met == Some(false)).map(|p| {
                format!(
                    "{} {}: {}",
                    r.potential,
                    r.sign,
                    p.measured_error
                        .map_or("not verified".into(), |e| format!("error {e:+.2e}"))
                )
            })
        })
        .collect();
    if missed.is_empty() {
        Ok(output)
    } else {
        Err(crate::error::AppError::Missed {
            output,
            message: format!("the accuracy asked was missed: {}", missed.join("; ")),
        })
    }
}
