//! The report of `restube eigen`: the FE threshold beside the Riccati clamped-face value of the
//! same m, as JSON (`relative_difference = (alpha_FE - alpha_R) / alpha_R`) or text.

pub use super::plan_report::PlanCheck;
use super::plan_report::{checks_text, MeshChoice};
use super::report::{fmt_alpha, fmt_num};
use serde::Serialize;

/// FE thresholds converge from above as O(h^2): a difference in [-AGREE_BELOW, AGREE_ABOVE]
/// counts as agreement within the discretisation error of a moderate mesh.
pub const AGREE_ABOVE: f64 = 0.02;
pub const AGREE_BELOW: f64 = 1e-3;

/// How an evaluation's eigenvalues were computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EigenMethod {
    /// Block inverse iteration from the known vectors ([`crate::eigen::subspace`]).
    BlockInverse,
    /// SLEPc's Krylov–Schur with shift-and-invert.
    KrylovSchur,
}

/// One evaluation of the spectrum at alpha.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Evaluation {
    /// Signed alpha.
    pub alpha: f64,
    /// The converged eigenvalues, ascending.
    pub lambdas: Vec<f64>,
    /// Eigenvalues below the target by the inertia of the factor (None: not available).
    pub below_target: Option<i64>,
    pub method: EigenMethod,
    /// Linear solves of the block iteration (None: SLEPc's, not counted here).
    pub solves: Option<usize>,
    /// False when the values are rough upper bounds: more eigenvalues lie below the target
    /// than the block holds (the count, not the values, then decides).
    pub converged: bool,
}

impl Evaluation {
    pub fn lambda_min(&self) -> f64 {
        self.lambdas[0]
    }
}

/// The Riccati scan's critical mode (clamped faces).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CriticalMode {
    pub m: u32,
    pub alpha: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct EigenReport {
    pub potential: String,
    pub ratio: f64,
    pub r_inner: f64,
    pub r_outer: f64,
    pub mu: f64,
    pub sign: &'static str,
    /// Always "clamped": the face that does not wrinkle is fixed in the FE model.
    pub faces: &'static str,
    pub wrinkling_face: &'static str,
    pub clamped_face: &'static str,
    pub element: &'static str,
    /// The divergence penalty kappa / mu (Taylor–Hood; 0 for Mini).
    pub penalty: f64,
    /// "structured nr x ntheta [graded g] [sector 2pi/k]" or the MSH file.
    pub mesh: String,
    pub cells: usize,
    pub dofs: usize,
    pub ranks: usize,
    /// How the FE problem was distributed: "pieces" (each rank its part of the mesh plus a ghost
    /// layer) or "whole (why)" (the whole problem on every rank).
    pub assembly: String,
    /// The FE threshold (signed).
    pub alpha: f64,
    pub m: u32,
    /// 2 for a cos/sin pair, counted as one m.
    pub multiplicity: usize,
    /// |c_m| over the next Fourier amplitude on the free face.
    pub purity: f64,
    /// Free-face elements per wavelength of mode m.
    pub elements_per_wavelength: f64,
    /// The Riccati clamped-face threshold of the same m (signed).
    pub riccati_alpha: Option<f64>,
    pub relative_difference: Option<f64>,
    /// The Riccati scan's critical mode, where the search started.
    pub riccati_critical: CriticalMode,
    /// Each evaluation of the search: alpha, lambda_min (units mu / Ri^2), and the number of
    /// eigenvalues below the target from the MUMPS inertia (null: unavailable).
    pub evaluations: Vec<Evaluation>,
    /// The eigenvalues (mu / Ri^2) nearest the target at the last evaluation.
    pub lambdas: Vec<f64>,
    /// With `--verify EPS`: the spectrum at alpha_c (1 - EPS) and alpha_c (1 + EPS).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub checks: Vec<Evaluation>,
    /// Whether the MUMPS inertia counts agreed with the eigenvalue signs (null: unavailable).
    pub inertia_agrees: Option<bool>,
    /// Wall time of the FE work (setup, assembly, eigen solves), seconds.
    pub seconds: f64,
    /// Of which: mesh, dof numbering, material cache, matrix preallocation and first assembly.
    pub setup_seconds: f64,
    /// CPU seconds of the same FE work on the busiest rank (what `seconds` would be on an idle
    /// machine; null where unavailable).
    pub cpu_seconds: Option<f64>,
    /// Peak resident memory of the ranks (VmHWM), summed, MiB (null where unavailable).
    pub peak_memory_mib: Option<f64>,
    /// Each rank's peak resident memory (VmHWM), MiB, in rank order (empty where unavailable).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub peak_memory_mib_per_rank: Vec<f64>,
    /// The plan the FE model came from (`accuracy` given): estimates, measured error, checks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plan: Option<PlanSummary>,
    pub files: Vec<String>,
}

/// The plan an FE threshold was computed with, and how it checked out.
#[derive(Debug, Clone, Serialize)]
pub struct PlanSummary {
    /// Chosen by the planner for `target` (false: the scene's settings, estimated).
    pub planned: bool,
    #[serde(flatten)]
    pub mesh: MeshChoice,
    pub target: Option<f64>,
    pub estimated_error: Option<f64>,
    pub estimated_seconds: Option<f64>,
    pub estimated_memory_mib: Option<f64>,
    /// The largest rank's, MiB.
    pub estimated_memory_mib_per_rank: Option<f64>,
    pub estimated_dofs: Option<usize>,
    /// alpha_FE / alpha_ref - 1 (the reference: `error_reference`).
    pub measured_error: Option<f64>,
    pub error_reference: String,
    /// Whether |measured_error| <= target (null without a target).
    pub met: Option<bool>,
    pub checks: Vec<PlanCheck>,
    pub why: Vec<String>,
    pub warnings: Vec<String>,
    /// Solves run: 1, or 2 when the first missed the target and a refined plan was run (the
    /// report is the last; `first_error` the first one's measured error).
    pub attempts: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_error: Option<f64>,
}

impl PlanSummary {
    pub fn to_text(&self) -> String {
        let mut t = format!(
            "plan: {} {}",
            if self.planned { "chosen" } else { "given" },
            self.mesh.describe()
        );
        if let (Some(e), Some(s)) = (self.estimated_error, self.estimated_seconds) {
            t += &format!("; estimated error {e:.1e}, {s:.2} s");
        }
        if let Some(a) = self.target {
            t += &format!("; accuracy asked {a:.0e}");
        }
        t += "\n";
        let refined = (self.attempts > 1).then(|| format!("the first solve missed the target (error {:+.2e}); the plan was refined with the measured error and solved again", self.first_error.unwrap_or(f64::NAN)));
        t += &checks_text(&self.checks, refined.as_slice(), &self.warnings);
        t
    }
}

impl EigenReport {
    /// Whether FE and Riccati agree within the expected discretisation error.
    pub fn agrees(&self) -> Option<bool> {
        self.relative_difference
            .map(|d| (-AGREE_BELOW..=AGREE_ABOVE).contains(&d))
    }

    pub fn to_text(&self) -> String {
        let mut t = format!(
            "potential {}, Ro/Ri = {} (Ri = {}, Ro = {}, mu = {}), {}, {} face clamped, wrinkles on the {} face\n",
            self.potential,
            fmt_num(self.ratio),
            fmt_num(self.r_inner),
            fmt_num(self.r_outer),
            fmt_num(self.mu),
            self.sign,
            self.clamped_face,
            self.wrinkling_face
        );
        t += &format!(
            "FE: {} element, mesh {}, {} cells, {} dofs, {} rank(s) ({} problem), {:.2} s\n",
            self.element, self.mesh, self.cells, self.dofs, self.ranks, self.assembly, self.seconds
        );
        let pair = if self.multiplicity == 2 {
            " (cos/sin pair: a double eigenvalue, one m)".to_string()
        } else if self.multiplicity > 2 {
            format!(" ({} equal eigenvalues)", self.multiplicity)
        } else {
            String::new()
        };
        t += &format!("FE threshold:       alpha = {}, m = {}{pair}, {:.0} elements per wavelength on the free face\n", fmt_alpha(self.alpha), self.m, self.elements_per_wavelength);
        match (self.riccati_alpha, self.relative_difference) {
            (Some(a), Some(d)) => {
                t += &format!(
                    "Riccati (clamped):  alpha = {}, m = {}\n",
                    fmt_alpha(a),
                    self.m
                );
                t += &format!("relative difference {:+.3e}: ", d);
                let order = if self.element.starts_with("taylor") {
                    "O(h^4)"
                } else {
                    "O(h^2)"
                };
                t += &if self.agrees() == Some(true) {
                    format!("agrees within the expected discretisation error (FE converges from above as {order})\n")
                } else if d < -AGREE_BELOW {
                    "FE below Riccati: unexpected (FE thresholds converge from above); check the mesh\n".to_string()
                } else {
                    "larger than a moderate mesh's error: refine the mesh (>= 15 elements per wavelength on the free face, or grading)\n".to_string()
                };
            }
            _ => {
                t += &format!(
                    "Riccati (clamped): no threshold for m = {} below the search limit\n",
                    self.m
                )
            }
        }
        if self.riccati_critical.m != self.m {
            t += &format!(
                "(the Riccati critical mode is m = {}, alpha = {})\n",
                self.riccati_critical.m,
                fmt_num(self.riccati_critical.alpha)
            );
        }
        if self.element == "taylor-hood" && self.penalty < 5.0 {
            t += &format!("caution: Taylor-Hood with a divergence penalty of {} mu has spurious mesh-scale instabilities on this problem (README, \"Finite elements\"); use the default 10\n", self.penalty);
        }
        match self.inertia_agrees {
            Some(true) => t += "MUMPS inertia counts agree with the eigenvalue signs\n",
            Some(false) => {
                t += "warning: MUMPS inertia counts disagree with the eigenvalue signs\n"
            }
            None => {}
        }
        if let Some(p) = &self.plan {
            t += &p.to_text();
        }
        for f in &self.files {
            t += &format!("  wrote {f}\n");
        }
        t
    }
}
