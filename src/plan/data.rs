//! The measured convergence rates and costs the planner's estimates come from: the committed
//! `data/convergence.toml`, written by `scripts/calibrate-convergence` (never by hand) and
//! compiled into the binary, so that a build always plans with the data it was shipped with.

use super::PlanError;
use crate::scene::Element;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// The committed file, as compiled in.
pub const CONVERGENCE_TOML: &str = include_str!("../../data/convergence.toml");

/// Everything the planner knows from measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Convergence {
    /// Where, when and under what load the data were measured.
    pub measured: String,
    pub mini: ElementData,
    pub taylor_hood: ElementData,
    pub riccati: RiccatiData,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub buckle: Option<BuckleData>,
}

/// The error model and costs of one element.
///
/// Error of alpha_c (relative, against the Riccati clamped value):
/// `e = constant m^m_exponent (sum_layers W_l (m h_l / R_l)^order + angular (m dTheta)^angular_order)`, with
/// `W_l` the share of the critical mode's energy in radial layer l (of thickness h_l at mean
/// radius R_l) and dTheta the angular cell ([`super::fe::ModeProfile`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementData {
    /// The radial order (Mini ~ 2, Taylor–Hood ~ 4).
    pub order: f64,
    pub constant: f64,
    pub angular: f64,
    /// The angular order (the cells along Theta are fitted apart from the layers).
    pub angular_order: f64,
    /// The error's own dependence on m beyond the cell sizes in units of R/m (fitted over
    /// m = 5..51; 0 = none).
    #[serde(default)]
    pub m_exponent: f64,
    /// The largest factor between a calibration run's measured error and its estimate (either
    /// way): the estimate's spread on the calibration set.
    pub scatter: f64,
    /// The geometric mean of measured / estimated over the held-out runs (not fitted).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holdout_bias: Option<f64>,
    /// The largest factor between a held-out run's measured error and its estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub holdout_scatter: Option<f64>,
    /// How many runs the fit used.
    pub samples: usize,
    /// The problems the fit used (potential sign Ro/Ri).
    pub calibrated_on: Vec<String>,
    /// The range of the calibration meshes: elements per wavelength on the wrinkling face and
    /// radial layers. Outside it the estimate extrapolates, and the plan says so.
    pub per_wavelength: [f64; 2],
    pub layers: [usize; 2],
    /// The cost on 1, 2, ... ranks.
    pub cost: Vec<CostData>,
}

/// The measured cost of the FE threshold on a number of ranks, against the number of unknowns
/// N (in units of 1e4): setup `a + b N` seconds, each evaluation (assembly, factorisation,
/// Krylov–Schur) `a + b N^c` seconds, peak memory (resident, summed over ranks) `a + b N^c` MiB.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostData {
    pub ranks: usize,
    pub setup: [f64; 2],
    pub evaluation: [f64; 3],
    pub memory: [f64; 3],
    /// The largest factor between a calibration run's measured FE seconds and the estimate.
    pub scatter: f64,
}

/// The Riccati solver: seconds per unit of (1 + m) ln(Ro/Ri) and per wavenumber (one core), and
/// the measured error relative to the accuracy asked (examples/accuracy_trade.rs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RiccatiData {
    pub seconds_per_unit: f64,
    pub seconds_per_mode: f64,
    pub error_over_accuracy: f64,
    pub memory_mib: f64,
}

/// The post-buckling path (`restube buckle --mirror`, from the bifurcation to the crease):
/// its errors as multiples of the threshold error the planner estimates for the same mesh, and
/// its cost per path step. Written by `scripts/calibrate-buckle` (examples/calibrate_buckle.rs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuckleData {
    /// |alpha - alpha_ref| / alpha_ref where the branch reaches the amplitude 0.01 Ri (A: max -
    /// min radius of the free face; ref: the finest Taylor–Hood run of the case) over the
    /// estimated threshold error of the same mesh: the median over the calibration runs. (The
    /// amplitude at a fixed alpha is measured too, but does not converge on these meshes: see
    /// docs/bench/buckle_trade.md.)
    pub alpha_at_amplitude_over_threshold: f64,
    /// The largest over the smallest of those ratios (the estimate's spread).
    pub alpha_at_amplitude_spread: f64,
    /// The same error over the *measured* threshold error of the run (its FE threshold against
    /// the Riccati clamped value): the median over the converging paths, the a posteriori
    /// estimate a planned run checks itself with (`crate::plan::buckle::check`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_at_amplitude_over_measured_threshold: Option<f64>,
    /// The smallest and largest of those ratios.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_at_amplitude_over_measured_range: Option<[f64; 2]>,
    /// The same for the crease alpha (where the free face first touches itself).
    pub crease_over_threshold: f64,
    pub crease_spread: f64,
    /// The calibration cases ("parabolic tensile m = 8", ...) whose Taylor–Hood branch alpha
    /// converged under refinement (errors falling at every refinement, the finest within 1e-2 of
    /// the reference): the ratios above are fitted on these only.
    pub converged: Vec<String>,
    /// The cases whose branch alpha did not: the estimate says nothing about paths like them.
    pub not_converged: Vec<String>,
    /// The cases whose crease alpha converged (the crease ratio is fitted on these).
    pub crease_converged: Vec<String>,
    /// Path steps from alpha = 0 to the crease (default step control), the median.
    pub steps_to_crease: f64,
    /// Seconds per path step on 1 rank: `a + b N^c` (N unknowns in units of 1e4).
    pub step_seconds: [f64; 3],
    /// Peak memory, MiB: `a + b N^c`.
    pub memory: [f64; 3],
    pub calibrated_on: Vec<String>,
}

/// The `# ` header lines of a calibration's runs file (when and at what load they were made),
/// joined by "; " for the `calibrated_on` notes; empty if the file cannot be read.
pub fn runs_note(path: &str) -> String {
    std::fs::read_to_string(path)
        .map(|t| {
            t.lines()
                .filter_map(|l| l.strip_prefix("# "))
                .collect::<Vec<_>>()
                .join("; ")
        })
        .unwrap_or_default()
}

/// A calibration's runs file: its `# ` header lines (`preamble`, each ending in a newline), the
/// CSV header and one line per run.
pub fn runs_file_text(
    preamble: &str,
    header: &str,
    rows: impl IntoIterator<Item = String>,
) -> String {
    let mut text = format!("{preamble}{header}\n");
    for row in rows {
        text += &row;
        text.push('\n');
    }
    text
}

/// `a + b x^c` minimising the relative squared error over `xy`, c on the grid `cs` (a, b >= 0);
/// with the worst ratio of fit to data (>= 1). The calibrations' cost laws.
pub fn fit_power_law(xy: &[(f64, f64)], cs: &[f64]) -> ([f64; 3], f64) {
    let mut best = ([0.0, 0.0, 1.0], f64::INFINITY);
    for &c in cs {
        // Weighted LS of y = a + b x^c with weights 1/y^2.
        let (mut saa, mut sab, mut sbb, mut sa, mut sb) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(x, y) in xy {
            let (u, w) = (x.powf(c), 1.0 / (y * y));
            saa += w;
            sab += w * u;
            sbb += w * u * u;
            sa += w * y;
            sb += w * y * u;
        }
        let det = saa * sbb - sab * sab;
        let (mut a, mut b) = ((sa * sbb - sb * sab) / det, (saa * sb - sab * sa) / det);
        if a < 0.0 {
            a = 0.0;
            b = sb / sbb;
        }
        if b < 0.0 {
            b = 0.0;
            a = sa / saa;
        }
        let err: f64 = xy
            .iter()
            .map(|&(x, y)| ((a + b * x.powf(c)) / y - 1.0).powi(2))
            .sum();
        if err < best.1 {
            best = ([a, b, c], err);
        }
    }
    let worst = xy
        .iter()
        .map(|&(x, y)| {
            let r = power_law(&best.0, x) / y;
            r.max(1.0 / r)
        })
        .fold(1.0, f64::max);
    (best.0, worst)
}

impl Convergence {
    /// The committed data, parsed once.
    pub fn committed() -> Result<&'static Convergence, PlanError> {
        static DATA: OnceLock<Result<Convergence, String>> = OnceLock::new();
        DATA.get_or_init(|| Convergence::parse(CONVERGENCE_TOML).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(|e| PlanError::Data(e.clone()))
    }

    /// The text of `data/convergence.toml` for these models: who writes it, then the TOML (the
    /// two calibration examples write it; nothing else may).
    pub fn committed_text(&self) -> Result<String, PlanError> {
        let body = toml::to_string(self).map_err(|e| PlanError::Data(e.to_string()))?;
        Ok(format!(
            "# The planner's measured error and cost models (src/plan/data.rs). Written by\n\
             # scripts/calibrate-convergence from data/convergence_runs.csv ([buckle]: scripts/calibrate-buckle\n\
             # from data/buckle_runs.csv): do not edit by hand.\n{body}"
        ))
    }

    pub fn parse(text: &str) -> Result<Convergence, PlanError> {
        let c: Convergence = toml::from_str(text).map_err(|e| PlanError::Data(e.to_string()))?;
        for (name, e) in [("mini", &c.mini), ("taylor_hood", &c.taylor_hood)] {
            let ok = e.order > 0.0
                && e.angular_order > 0.0
                && e.constant > 0.0
                && e.angular >= 0.0
                && e.scatter >= 1.0
                && !e.cost.is_empty();
            if !ok || e.cost.iter().any(|c| c.ranks == 0) {
                return Err(PlanError::Data(format!("[{name}]: order, constant > 0, angular >= 0, scatter >= 1 and a [[{name}.cost]] per rank count")));
            }
        }
        Ok(c)
    }

    pub fn element(&self, e: Element) -> &ElementData {
        match e {
            Element::Mini => &self.mini,
            Element::TaylorHood => &self.taylor_hood,
        }
    }
}

impl ElementData {
    /// `constant m^m_exponent`: the error model's factor for mode m.
    pub fn scale(&self, m: u32) -> f64 {
        self.constant * f64::from(m.max(1)).powf(self.m_exponent)
    }

    /// The cost data for `ranks` ranks: the measured count, else the largest one measured below
    /// it (and whether it is an extrapolation).
    pub fn cost(&self, ranks: usize) -> (&CostData, bool) {
        let exact = self.cost.iter().find(|c| c.ranks == ranks);
        match exact {
            Some(c) => (c, false),
            None => {
                let below = self
                    .cost
                    .iter()
                    .filter(|c| c.ranks < ranks)
                    .max_by_key(|c| c.ranks);
                (below.unwrap_or(&self.cost[0]), true)
            }
        }
    }
}

impl CostData {
    /// Peak resident memory (MiB) on `ranks` ranks at N unknowns (units of 1e4): the sum over
    /// the ranks and the largest rank's ([`memory_on`] of this fit).
    pub fn memory_on(&self, ranks: usize, n: f64) -> (f64, f64) {
        memory_on(&self.memory, self.ranks, ranks, n)
    }
}

/// Peak resident memory (MiB) on `ranks` ranks at N unknowns (units of 1e4), from a fit
/// `a + b N^c` of the sum over `fit_ranks` ranks: the sum over the ranks and the largest rank's.
/// The constant is per process (libraries, MPI, PETSc: `a / fit_ranks` on each rank) and the
/// growing part `b N^c` is shared, each rank holding its piece of the mesh and matrix (the
/// drivers on pieces, issue 12). On the fitted count this is the fit itself, split evenly; on
/// other counts, an extrapolation.
pub fn memory_on(fit: &[f64; 3], fit_ranks: usize, ranks: usize, n: f64) -> (f64, f64) {
    let base = fit[0] / fit_ranks.max(1) as f64;
    let grows = power_law(&[0.0, fit[1], fit[2]], n);
    let r = ranks.max(1) as f64;
    (base * r + grows, base + grows / r)
}

/// `a + b x^c`.
pub fn power_law(p: &[f64; 3], x: f64) -> f64 {
    p[0] + p[1] * x.max(0.0).powf(p[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_data_parses_and_is_complete() {
        let c = Convergence::committed().expect("data/convergence.toml parses");
        assert!(
            c.mini.order > 1.5 && c.mini.order < 2.6,
            "Mini converges as O(h^2): {}",
            c.mini.order
        );
        assert!(
            c.taylor_hood.order > 3.0 && c.taylor_hood.order < 5.0,
            "Taylor-Hood about O(h^4): {}",
            c.taylor_hood.order
        );
        for e in [&c.mini, &c.taylor_hood] {
            assert!(e.cost.iter().any(|c| c.ranks == 1));
            assert!(e.samples >= 10 && !e.calibrated_on.is_empty());
        }
    }

    #[test]
    fn memory_is_the_fit_on_its_ranks_and_its_growing_part_is_shared_beyond() {
        let fit = [100.0, 20.0, 1.05];
        for n in [0.5, 10.0, 400.0] {
            let (sum, largest) = memory_on(&fit, 2, 2, n);
            assert!((sum - power_law(&fit, n)).abs() < 1e-9 * sum);
            assert!((largest - sum / 2.0).abs() < 1e-9 * sum);
            let (sum8, largest8) = memory_on(&fit, 2, 8, n);
            // Each process pays its libraries; the mesh and matrix are split.
            assert!((sum8 - (4.0 * 100.0 + 20.0 * n.powf(1.05))).abs() < 1e-9 * sum8);
            assert!(largest8 < largest && largest8 > 50.0);
            assert!((largest8 * 8.0 - sum8).abs() < 1e-9 * sum8);
        }
    }

    #[test]
    fn the_power_law_fit_recovers_its_law() {
        let law = [0.2, 1.5, 1.25];
        let xy: Vec<(f64, f64)> = [0.5, 1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&x| (x, power_law(&law, x)))
            .collect();
        let (fit, worst) = fit_power_law(&xy, &[1.0, 1.25, 1.5]);
        for (f, l) in fit.iter().zip(law) {
            assert!((f - l).abs() < 1e-9, "{fit:?}");
        }
        assert!(worst < 1.0 + 1e-9);
    }

    #[test]
    fn malformed_data_is_an_error_not_a_panic() {
        assert!(matches!(
            Convergence::parse("measured = 1"),
            Err(PlanError::Data(_))
        ));
        let bad = CONVERGENCE_TOML.replacen("order = ", "order = -", 1);
        assert!(Convergence::parse(&bad).is_err());
    }
}
