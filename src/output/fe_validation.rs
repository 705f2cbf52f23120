//! The finite-element validation table (the paper's table of theoretical against simulated
//! thresholds, in the caption of its fig. 7), with restube's corrected numbers beside the paper's:
//! `<stem>.csv` (full precision) and `<stem>.md` (for the README).
//!
//! Columns: the Riccati threshold of the free tube (the paper's alpha_theo), the Riccati threshold
//! of the clamped tube at the branch's m (what the FE model should converge to), the FE threshold
//! (SLEPc, then located by the inertia), the alpha at which E / E_theo first falls below 0.9999 on
//! the buckled path (the paper's alpha_sim criterion), and the paper's printed values (parabolic in
//! restube's normalisation: the paper's numbers / (Ro/Ri)^2, see physics.md).
use super::table::Cell;
use super::{write_text, OutputError};
use std::path::{Path, PathBuf};

/// One (potential, sign) of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidationRow {
    pub potential: String,
    pub sign: String,
    pub m: i64,
    pub riccati_free: Option<f64>,
    pub riccati_clamped: Option<f64>,
    pub fe: Option<f64>,
    pub energy_criterion: Option<f64>,
    pub paper_theo: Option<f64>,
    pub paper_sim: Option<f64>,
}

/// The paper's printed (alpha_theo, alpha_sim) of Ro/Ri = 2 (caption of its fig. 7), in restube's
/// normalisation, for a potential and sign; `None` for a user potential.
pub fn paper_values(potential: &str, tensile: bool) -> Option<(f64, f64)> {
    // The paper normalises the parabolic potential by Ro^2 = 4 Ri^2 (physics.md, section 2).
    let (theo, sim) = match (potential, tensile) {
        ("parabolic", true) => (10.05 / 4.0, 9.62 / 4.0),
        ("logarithmic", true) => (4.02, 4.00),
        ("exponential", true) => (5.53, 5.55),
        ("parabolic", false) => (-4.07 / 4.0, -4.2 / 4.0),
        ("logarithmic", false) => (-4.05, -3.3),
        ("exponential", false) => (-1.79, -1.3),
        _ => return None,
    };
    Some((theo, sim))
}

impl ValidationRow {
    /// The row's cells, the numbers written by `number`.
    fn cells(&self, number: impl Fn(Option<f64>) -> String) -> Vec<String> {
        let mut c = vec![
            self.potential.clone(),
            self.sign.clone(),
            self.m.to_string(),
        ];
        c.extend(
            [
                self.riccati_free,
                self.riccati_clamped,
                self.fe,
                self.energy_criterion,
                self.paper_theo,
                self.paper_sim,
            ]
            .map(&number),
        );
        c
    }
}

/// Writes `<stem>.csv` and `<stem>.md`; `note` goes under the markdown table.
pub fn write(stem: &Path, rows: &[ValidationRow], note: &str) -> Result<Vec<PathBuf>, OutputError> {
    let csv = stem.with_extension("csv");
    let mut out = String::from(
        "potential,sign,m,riccati_free,riccati_clamped,fe,energy_ratio_0.9999,paper_theo,paper_sim\n",
    );
    for r in rows {
        out += &r
            .cells(|v| v.map_or(Cell::None, Cell::Real).text())
            .join(",");
        out.push('\n');
    }
    write_text(&csv, &out)?;
    let mut m = String::from(
        "| potential | sign | m | Riccati, free (theo) | Riccati, clamped | FE | FE, E/E_theo = 0.9999 | paper theo | paper sim |\n|---|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let cells = r.cells(|v| v.map_or("–".into(), |v| format!("{v:+.5}")));
        m += &format!("| {} |\n", cells.join(" | "));
    }
    if !note.is_empty() {
        m += "\n";
        m += note;
        m += "\n";
    }
    let mdp = stem.with_extension("md");
    write_text(&mdp, &m)?;
    Ok(vec![csv, mdp])
}
