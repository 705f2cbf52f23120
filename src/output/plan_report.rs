//! The result of `restube plan`: for each computation of a scene, the model, why, and its
//! estimated error, time and memory (JSON with stable keys, and a text form).

use serde::Serialize;

/// The mesh a plan chose (or was given), as the plan, the eigen report and the buckle report
/// show it (flattened into their JSON).
#[derive(Debug, Clone, Serialize)]
pub struct MeshChoice {
    pub element: &'static str,
    /// Radial layers.
    pub mesh_n: usize,
    /// Angular cells of the meshed domain.
    pub ntheta: usize,
    pub grading: Option<f64>,
    /// "ring", "periodic 2pi/k" or "mirror pi/m".
    pub sector: String,
    pub alpha_rtol: f64,
}

impl MeshChoice {
    /// "taylor-hood, 16 layers graded 6, 8 angular cells, mirror pi/27, alpha_rtol 1e-4".
    pub fn describe(&self) -> String {
        format!(
            "{}, {} layers{}, {} angular cells, {}, alpha_rtol {:.0e}",
            self.element,
            self.mesh_n,
            self.grading
                .map_or(String::new(), |g| format!(" graded {g}")),
            self.ntheta,
            self.sector,
            self.alpha_rtol
        )
    }
}

/// One self-check of a planned run.
#[derive(Debug, Clone, Serialize)]
pub struct PlanCheck {
    pub check: String,
    pub passed: bool,
    pub detail: String,
}

/// The lines of a planned run's checks ("  check error: ok (...)") and warnings.
pub fn checks_text(checks: &[PlanCheck], extra: &[String], warnings: &[String]) -> String {
    let mut t = String::new();
    for c in checks {
        let verdict = if c.passed { "ok" } else { "FAILED" };
        t += &format!("  check {}: {verdict} ({})\n", c.check, c.detail);
    }
    for line in extra {
        t += &format!("  {line}\n");
    }
    for w in warnings {
        t += &format!("  warning: {w}\n");
    }
    t
}

/// The FE model of a computation, plain.
#[derive(Debug, Clone, Serialize)]
pub struct FeSettings {
    #[serde(flatten)]
    pub mesh: MeshChoice,
    /// Taylor–Hood's divergence penalty kappa / mu (0 for Mini).
    pub penalty: f64,
    pub dofs: usize,
    pub cells: usize,
    /// Elements per wavelength of the mode on the wrinkling face.
    pub per_wavelength: f64,
    /// Newton evaluations (factorisations) expected.
    pub evaluations: usize,
}

/// An alternative the planner weighed.
#[derive(Debug, Clone, Serialize)]
pub struct AlternativeRow {
    pub model: String,
    pub dofs: usize,
    pub estimated_error: f64,
    pub estimated_seconds: f64,
    pub estimated_memory_mib: f64,
}

/// One computation of the scene.
#[derive(Debug, Clone, Serialize)]
pub struct ComputationPlan {
    /// "thresholds", "modes", "sweep", "stress profiles", "fe-eigen" or "buckle".
    pub computation: &'static str,
    /// "parabolic tensile", or "all" for a computation over the scene's problems.
    pub problem: String,
    /// "riccati", "riccati mode shape", "finite elements", "finite-element continuation", "direct".
    pub model: String,
    /// The model's settings in words (faces, m range, accuracy, ...).
    pub settings: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fe: Option<FeSettings>,
    /// Relative error of the answer (alpha_c; for buckle the fold alpha), estimated.
    pub estimated_error: Option<f64>,
    pub estimated_seconds: f64,
    /// Peak resident memory summed over the ranks, MiB.
    pub estimated_memory_mib: f64,
    /// The largest rank's peak resident memory, MiB (what one node must hold).
    pub estimated_memory_mib_per_rank: f64,
    /// Ranks the estimate is for.
    pub ranks: usize,
    pub why: Vec<String>,
    pub warnings: Vec<String>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub alternatives: Vec<AlternativeRow>,
    /// How to run it.
    pub command: String,
}

/// `restube plan SCENE`.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    pub scene: String,
    pub accuracy: f64,
    /// Whether the scene gave `accuracy` (then the FE models are chosen for it).
    pub accuracy_given: bool,
    pub computations: Vec<ComputationPlan>,
    pub estimated_seconds: f64,
    /// Where the estimates come from.
    pub data: String,
}

fn secs(s: f64) -> String {
    if s < 1e-2 {
        format!("{:.2} ms", s * 1e3)
    } else if s < 100.0 {
        format!("{s:.2} s")
    } else {
        format!("{:.1} min", s / 60.0)
    }
}

impl PlanReport {
    pub fn to_text(&self) -> String {
        let mut t = format!(
            "plan for {}{}\n",
            self.scene,
            if self.accuracy_given {
                format!(" (accuracy {:.0e})", self.accuracy)
            } else {
                String::new()
            }
        );
        for c in &self.computations {
            t += &format!("\n{} — {}: {}\n", c.computation, c.problem, c.model);
            t += &format!("  settings: {}\n", c.settings);
            if let Some(fe) = &c.fe {
                t += &format!(
                    "  mesh: {}; {} unknowns, {} cells, {:.0} elements per wavelength{}\n",
                    fe.mesh.describe(),
                    fe.dofs,
                    fe.cells,
                    fe.per_wavelength,
                    if fe.penalty > 0.0 {
                        format!(", penalty {} mu", fe.penalty)
                    } else {
                        String::new()
                    }
                );
            }
            t += &format!(
                "  estimated: error {}, {} on {} rank(s), {:.0} MiB{}\n",
                c.estimated_error
                    .map_or("-".to_string(), |e| format!("{e:.1e}")),
                secs(c.estimated_seconds),
                c.ranks,
                c.estimated_memory_mib,
                if c.ranks > 1 {
                    format!(
                        " ({:.0} MiB on the largest rank)",
                        c.estimated_memory_mib_per_rank
                    )
                } else {
                    String::new()
                }
            );
            for w in &c.why {
                t += &format!("  why: {w}\n");
            }
            if !c.alternatives.is_empty() {
                t += "  alternatives (estimated):\n";
                for a in &c.alternatives {
                    t += &format!(
                        "    {:<62} {:>8} unknowns  error {:.1e}  {:>9}\n",
                        a.model,
                        a.dofs,
                        a.estimated_error,
                        secs(a.estimated_seconds)
                    );
                }
            }
            for w in &c.warnings {
                t += &format!("  warning: {w}\n");
            }
            t += &format!("  run: {}\n", c.command);
        }
        t += &format!(
            "\nestimated total: {}\nestimates from {}\n",
            secs(self.estimated_seconds),
            self.data
        );
        t
    }
}
