//! The result of `restube buckle`: a JSON object (stable keys scripts rely on) and its text form.

use super::plan_report::{checks_text, MeshChoice, PlanCheck};
use serde::Serialize;

/// The bifurcation the branch leaves from.
#[derive(Debug, Clone, Serialize)]
pub struct Bifurcation {
    /// Where the path left the trivial branch (switch), or the perfect mesh's threshold
    /// (imperfection).
    pub alpha: f64,
    pub m: u32,
    /// What `restube eigen` gives on the same (perfect) mesh.
    pub eigen_alpha: f64,
    /// The Riccati clamped-face threshold of the same m (the continuum value).
    pub riccati_alpha: Option<f64>,
}

/// A fold of the path.
#[derive(Debug, Clone, Serialize)]
pub struct Fold {
    pub alpha: f64,
    pub amplitude: f64,
}

/// A located event, plain.
#[derive(Debug, Clone, Serialize)]
pub struct EventRow {
    pub kind: String,
    pub alpha: f64,
    pub amplitude: f64,
    pub arclength: f64,
    pub step: usize,
    pub unstable_before: i64,
    pub unstable_after: i64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theta: Option<f64>,
}

/// The last state of the run.
#[derive(Debug, Clone, Serialize)]
pub struct LastState {
    pub alpha: f64,
    pub amplitude: f64,
    pub unstable: i64,
    pub dominant_m: u32,
    pub min_det_f: f64,
    pub max_volume_error: f64,
}

/// One run of `restube buckle`.
#[derive(Debug, Clone, Serialize)]
pub struct BuckleReport {
    pub potential: String,
    pub ratio: f64,
    pub r_inner: f64,
    pub r_outer: f64,
    pub mu: f64,
    pub sign: &'static str,
    pub faces: &'static str,
    pub wrinkling_face: &'static str,
    pub clamped_face: &'static str,
    pub element: &'static str,
    pub mesh: String,
    pub cells: usize,
    pub dofs: usize,
    pub ranks: usize,
    /// Which path built the problem on the ranks: "pieces" (each rank its part of the mesh and
    /// one ghost layer), or "whole (why)".
    pub assembly: String,
    pub start: &'static str,
    pub arclength: bool,
    pub mirror: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub imperfection: Option<f64>,
    pub bifurcation: Bifurcation,
    /// "subcritical" (the branch bends back below alpha_c) or "supercritical"; null if the run
    /// does not tell.
    pub direction: Option<&'static str>,
    /// The fitted p of |alpha - alpha_c| ~ A^p over the first steps (2 for a pitchfork).
    pub exponent: Option<f64>,
    /// The first fold of the path.
    pub fold: Option<Fold>,
    pub events: Vec<EventRow>,
    /// Steps along the path (in the run file after the trivial-branch samples).
    pub steps: usize,
    /// Trivial-branch samples recorded before the path (switch: its stability below and above
    /// alpha_c).
    pub samples: usize,
    pub stop: &'static str,
    pub stop_message: String,
    pub last: Option<LastState>,
    pub resumed: bool,
    pub h5: String,
    pub xdmf: String,
    pub csv: String,
    pub figures: Vec<String>,
    pub seconds: f64,
    /// The busiest rank's CPU seconds (null where unavailable).
    pub cpu_seconds: Option<f64>,
    /// Peak resident memory (VmHWM) summed over the ranks, MiB (null where unavailable).
    pub peak_memory_mib: Option<f64>,
    /// Each rank's peak resident memory (VmHWM), MiB (empty where unavailable).
    pub peak_memory_mib_per_rank: Vec<f64>,
    /// The most rank 0 held at once of gathered output (one step's state, tangent and nodal
    /// fields of the whole mesh, while it writes them), MiB.
    pub output_gather_mib: f64,
    /// alpha where the followed branch first reaches the amplitude A = 0.01 Ri (linear between
    /// the two steps around it; the quantity the post-buckling plan is for); null if it never does.
    pub alpha_at_amplitude: Option<f64>,
    /// The plan the mesh came from (`accuracy` given): estimates, the run's checks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plan: Option<BucklePlanSummary>,
}

/// The plan a post-buckling run was made with, and how it checked out (`crate::plan::buckle`).
#[derive(Debug, Clone, Serialize)]
pub struct BucklePlanSummary {
    /// Chosen by the planner for `target` (false: the scene's mesh, estimated).
    pub planned: bool,
    /// The quantity the target and the estimates are for.
    pub quantity: String,
    #[serde(flatten)]
    pub mesh: MeshChoice,
    pub target: Option<f64>,
    /// The calibration's name of the case, and what it says of it ("converged", "not-converged",
    /// "not-calibrated", "no-data").
    pub case: String,
    pub calibration: &'static str,
    pub estimated_error: Option<f64>,
    pub estimated_threshold_error: Option<f64>,
    pub estimated_seconds: f64,
    pub estimated_memory_mib: f64,
    /// The largest rank's, MiB.
    pub estimated_memory_mib_per_rank: f64,
    pub estimated_dofs: Option<usize>,
    /// The FE threshold the path left from over the Riccati clamped value of its m, minus 1.
    pub measured_threshold_error: Option<f64>,
    /// The branch error estimated from the measured threshold error (the calibration's ratio).
    pub a_posteriori_error: Option<f64>,
    /// The target met by the a posteriori estimate; null when not verifiable (or no target).
    pub met: Option<bool>,
    pub checks: Vec<PlanCheck>,
    pub why: Vec<String>,
    pub warnings: Vec<String>,
}

impl BucklePlanSummary {
    pub fn to_text(&self) -> String {
        let mut t = format!(
            "plan: {} {}",
            if self.planned { "chosen" } else { "given" },
            self.mesh.describe()
        );
        if let Some(e) = self.estimated_error {
            t += &format!("; estimated error of {} {e:.1e}", self.quantity);
        }
        t += &format!(", {:.1} s", self.estimated_seconds);
        if let Some(a) = self.target {
            t += &format!("; accuracy asked {a:.0e}");
        }
        t += &format!(" ({}: {})\n", self.case, self.calibration);
        t += &checks_text(&self.checks, &[], &self.warnings);
        t
    }
}

fn num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) {
        format!("{v:.8}")
    } else {
        format!("{v:.8e}")
    }
}

impl BuckleReport {
    pub fn to_text(&self) -> String {
        let mut t = format!(
            "potential {}, Ro/Ri = {} (Ri = {}, Ro = {}, mu = {}), {}, {} face clamped, wrinkles on the {} face\n",
            self.potential,
            self.ratio,
            self.r_inner,
            self.r_outer,
            self.mu,
            self.sign,
            self.clamped_face,
            self.wrinkling_face
        );
        t += &format!(
            "FE: {} element, mesh {}, {} cells, {} dofs, {} rank(s), {}; start: {}{}{}\n",
            self.element,
            self.mesh,
            self.cells,
            self.dofs,
            self.ranks,
            self.assembly,
            self.start,
            if self.arclength {
                ", pseudo-arclength"
            } else {
                ", Newton in alpha"
            },
            self.imperfection
                .map_or(String::new(), |a| format!(", imperfection {a} Ri"))
        );
        let b = &self.bifurcation;
        t += &format!(
            "bifurcation: alpha = {} (m = {}; restube eigen on this mesh: {}; Riccati clamped: {})\n",
            num(b.alpha),
            b.m,
            num(b.eigen_alpha),
            b.riccati_alpha.map_or("-".into(), num)
        );
        if let Some(d) = self.direction {
            t += &format!(
                "direction: {d}{}\n",
                self.exponent.map_or(String::new(), |p| format!(
                    " (|alpha - alpha_c| ~ A^{p:.2} over the first steps)"
                ))
            );
        }
        match &self.fold {
            Some(f) => {
                t += &format!(
                    "fold: alpha = {}, amplitude A = {}\n",
                    num(f.alpha),
                    num(f.amplitude)
                )
            }
            None => t += "fold: none on this path\n",
        }
        for e in &self.events {
            t += &format!(
                "  event {:<12} alpha = {:>16}  A = {:>14}  step {:>4}  unstable {} -> {}{}\n",
                e.kind,
                num(e.alpha),
                num(e.amplitude),
                e.step,
                e.unstable_before,
                e.unstable_after,
                e.theta
                    .map_or(String::new(), |th| format!("  at theta = {th:.4}"))
            );
        }
        t += &format!(
            "stop: {} after {} steps{}\n",
            self.stop,
            self.steps,
            if self.stop_message.is_empty() {
                String::new()
            } else {
                format!(" ({})", self.stop_message)
            }
        );
        if let Some(l) = &self.last {
            t += &format!(
                "last state: alpha = {}, A = {}, dominant m = {}, unstable directions {}, min det F = {}, max volume error = {}\n",
                num(l.alpha),
                num(l.amplitude),
                l.dominant_m,
                l.unstable,
                num(l.min_det_f),
                num(l.max_volume_error)
            );
        }
        t += &format!(
            "wrote {}\n      {}\n      {}\n",
            self.h5, self.xdmf, self.csv
        );
        for f in &self.figures {
            t += &format!("      {f}\n");
        }
        if let Some(a) = self.alpha_at_amplitude {
            t += &format!("alpha at A = 0.01 Ri: {}\n", num(a));
        }
        if let Some(p) = &self.plan {
            t += &p.to_text();
        }
        t += &format!(
            "{:.1} s{}\n",
            self.seconds,
            self.cpu_seconds.map_or(String::new(), |c| format!(
                " ({c:.1} CPU s on the busiest rank)"
            ))
        );
        t
    }
}
