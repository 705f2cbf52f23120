//! The paper's post-buckling figures from a scene's `restube buckle` runs, one run per potential
//! and sign (what `restube run` draws for a scene with a `[buckle]` table):
//! - fig. 7, `buckle_<sign>_energy_ratio`: E / E_theo against alpha, one curve per potential;
//! - fig. 8, `buckle_<sign>_bifurcation`: the wrinkle amplitude A against alpha;
//! - fig. 9, `buckle_morphology`: the morphological phase diagram, the deformed tube at the end of
//!   each path (potentials across, signs down), coloured by the radial displacement;
//! - the FE validation table `fe_validation.{csv,md}` (the caption of the paper's fig. 7).
use super::run::{branch_figures, deformed_ring, Branch};
use super::ContinuationError;
use crate::output::branch_figures::{tube_grid, Panel};
use crate::output::branch_file::Value;
use crate::output::fe_validation::{self, paper_values, ValidationRow};
use std::path::{Path, PathBuf};

/// One finished run of the scene.
pub struct SceneRun {
    /// The run's output directory (holding `buckle.h5`).
    pub dir: PathBuf,
    pub potential: String,
    pub tensile: bool,
    /// The Riccati threshold of the free tube (the paper's alpha_theo), if known.
    pub riccati_free: Option<f64>,
}

/// The first alpha on the buckled path at which E / E_theo falls below `level` (linear between
/// the two steps around it): the paper's alpha_sim criterion with level 0.9999.
pub fn energy_criterion(branch: &Branch, level: f64) -> Option<f64> {
    let path: Vec<_> = branch.steps.iter().filter(|s| s.branch == 1).collect();
    let first = path.first()?;
    if first.energy_ratio < level {
        return Some(first.alpha);
    }
    path.windows(2).find_map(|w| {
        let (a, b) = (w[0], w[1]);
        (a.energy_ratio >= level && b.energy_ratio < level).then(|| {
            let t = (a.energy_ratio - level) / (a.energy_ratio - b.energy_ratio);
            a.alpha + t * (b.alpha - a.alpha)
        })
    })
}

fn real(b: &Branch, name: &str) -> Option<f64> {
    match b.attribute(name) {
        Some(Value::Real(v)) if v.is_finite() => Some(*v),
        _ => None,
    }
}

/// Draws figs. 7–9 and writes the validation table into `out`; returns a summary and the files.
pub fn paper_figures(
    runs: &[SceneRun],
    out: &Path,
) -> Result<(String, Vec<PathBuf>), ContinuationError> {
    let branches: Vec<Branch> = runs
        .iter()
        .map(|r| Branch::read(&r.dir, &r.potential))
        .collect::<Result<_, _>>()?;
    let mut files = Vec::new();
    let mut text = String::from("\npost-buckling (the paper's figs. 7-9):\n");
    for (tensile, sign) in [(true, "tensile"), (false, "compressive")] {
        let of_sign: Vec<&Branch> = runs
            .iter()
            .zip(&branches)
            .filter(|(r, _)| r.tensile == tensile)
            .map(|(_, b)| b)
            .collect();
        if of_sign.is_empty() {
            continue;
        }
        let owned: Vec<Branch> = of_sign.iter().map(|b| (*b).clone()).collect();
        files.extend(branch_figures(
            &owned,
            out,
            &format!("buckle_{sign}"),
            &format!("{sign} residual stress"),
        )?);
    }
    // Fig. 9: potentials across, signs down (tensile first).
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by_key(|&i| !runs[i].tensile);
    let rings: Vec<_> = order
        .iter()
        .map(|&i| deformed_ring(&runs[i].dir, None))
        .collect::<Result<_, _>>()?;
    let panels: Vec<Panel> = order
        .iter()
        .zip(&rings)
        .map(|(&i, (mesh, s))| Panel {
            title: format!(
                "{} {}: alpha = {:+.4}, A = {:.3}",
                runs[i].potential,
                if runs[i].tensile {
                    "tensile"
                } else {
                    "compressive"
                },
                s.alpha,
                s.amplitude
            ),
            mesh,
        })
        .collect();
    let tensile_runs = runs.iter().filter(|r| r.tensile).count();
    let columns = tensile_runs.max(runs.len() - tensile_runs).max(1);
    files.extend(tube_grid(
        &out.join("buckle_morphology"),
        "morphological phase diagram: the end of each post-buckling path",
        "u . e_R",
        &panels,
        columns,
    )?);
    let rows: Vec<ValidationRow> = runs
        .iter()
        .zip(&branches)
        .map(|(r, b)| {
            let paper = paper_values(&r.potential, r.tensile);
            ValidationRow {
                potential: r.potential.clone(),
                sign: if r.tensile { "tensile" } else { "compressive" }.into(),
                m: match b.attribute("m") {
                    Some(Value::Integer(m)) => *m,
                    _ => 0,
                },
                riccati_free: r.riccati_free,
                riccati_clamped: real(b, "riccati_alpha"),
                fe: real(b, "alpha_c"),
                energy_criterion: energy_criterion(b, 0.9999),
                paper_theo: paper.map(|p| p.0),
                paper_sim: paper.map(|p| p.1),
            }
        })
        .collect();
    files.extend(fe_validation::write(
        &out.join("fe_validation"),
        &rows,
        "Riccati free: the critical alpha of the free tube over all m (the paper's theo); Riccati \
         clamped: the same m with the face that does not wrinkle clamped, as in the FE model; FE: \
         the FE threshold located by the MUMPS inertia; E/E_theo = 0.9999: the paper's criterion on \
         the buckled path (physics.md: a diagnostic, not a threshold). The paper's parabolic values \
         are divided by (Ro/Ri)^2 = 4 (its normalisation).",
    )?);
    for (r, b) in rows.iter().zip(&branches) {
        let last = b.steps.last();
        text += &format!(
            "  {:<12} {:<12} m = {:>3}  FE alpha_c = {}  (Riccati clamped {})  last alpha = {}  A = {}\n",
            r.potential,
            r.sign,
            r.m,
            r.fe.map_or("-".into(), |v| format!("{v:+.6}")),
            r.riccati_clamped.map_or("-".into(), |v| format!("{v:+.6}")),
            last.map_or("-".into(), |s| format!("{:+.6}", s.alpha)),
            last.map_or("-".into(), |s| format!("{:.4}", s.amplitude)),
        );
    }
    Ok((text, files))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::continuation::run::Summary;

    fn step(branch: u8, alpha: f64, energy_ratio: f64) -> Summary {
        Summary {
            branch,
            alpha,
            amplitude: 0.0,
            energy_ratio,
            unstable: 0,
            dominant_m: 8,
            min_det: 1.0,
            volume_error: 0.0,
        }
    }

    #[test]
    fn the_energy_criterion_interpolates_the_first_crossing_on_the_path() {
        let b = Branch {
            label: "t".into(),
            // The trivial branch (0) crosses too, but only the path (1) counts; the path crosses
            // 0.9999 between alpha 2.4 (1.0001) and 2.2 (0.9997): at 2.4 - 0.2 * 0.5 = 2.3, then
            // again later, which is not the first.
            steps: vec![
                step(0, 1.0, 0.99),
                step(1, 2.5, 1.0003),
                step(1, 2.4, 1.0001),
                step(1, 2.2, 0.9997),
                step(1, 2.3, 1.0),
                step(1, 2.6, 0.9),
            ],
            events: Vec::new(),
            attributes: Vec::new(),
        };
        let a = energy_criterion(&b, 0.9999).unwrap();
        assert!((a - 2.3).abs() < 1e-12, "{a}");
        assert_eq!(energy_criterion(&b, 0.5), None);
        let start_below = Branch {
            steps: vec![step(1, 2.0, 0.5), step(1, 2.1, 0.4)],
            ..b
        };
        assert_eq!(energy_criterion(&start_below, 0.9999), Some(2.0));
    }
}
