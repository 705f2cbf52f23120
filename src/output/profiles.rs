//! The residual-stress profiles through the wall (the paper's fig. 1): tau_RR = f/R (solid
//! purple) and tau_TT = f' (dashed blue), normalised by alpha mu, one panel per potential; and
//! their CSV.

use super::figures::{both, legend_at, Figure};
use super::OutputError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One potential's profiles, normalised by alpha mu.
#[derive(Debug, Clone)]
pub struct StressProfile {
    /// The potential's name (the panel title).
    pub potential: String,
    pub r: Vec<f64>,
    pub tau_rr: Vec<f64>,
    pub tau_tt: Vec<f64>,
}

/// `potential,R,tau_RR/(alpha mu),tau_TT/(alpha mu)` rows of every profile.
pub fn csv(profiles: &[StressProfile]) -> String {
    let mut t = "potential,R,tau_RR_over_alpha_mu,tau_TT_over_alpha_mu\n".to_string();
    for p in profiles {
        for i in 0..p.r.len() {
            t += &format!(
                "{},{:.8},{:.10e},{:.10e}\n",
                p.potential, p.r[i], p.tau_rr[i], p.tau_tt[i]
            );
        }
    }
    t
}

struct ProfilesDraw<'a> {
    title: &'a str,
    profiles: &'a [StressProfile],
}

impl Figure for ProfilesDraw<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (top, body) = root.split_vertically(40);
        top.titled(self.title, ("sans-serif", 22)).map_err(e)?;
        let panels = body.split_evenly((1, self.profiles.len().max(1)));
        let purple = RGBColor(128, 0, 160);
        for (area, p) in panels.iter().zip(self.profiles) {
            let (r0, r1) = (
                p.r.first().copied().unwrap_or(0.0),
                p.r.last().copied().unwrap_or(1.0),
            );
            let all = p
                .tau_rr
                .iter()
                .chain(&p.tau_tt)
                .copied()
                .filter(|v| v.is_finite());
            let (lo, hi) = all.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
            let pad = 0.08 * (hi - lo).max(1e-12);
            let mut chart = ChartBuilder::on(area)
                .caption(&p.potential, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(r0..r1, (lo - pad)..(hi + pad))
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc("R")
                .y_desc("stress / (alpha mu)")
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(e)?;
            let line = |v: &[f64]| {
                p.r.iter()
                    .copied()
                    .zip(v.iter().copied())
                    .collect::<Vec<_>>()
            };
            chart
                .draw_series(LineSeries::new(line(&p.tau_rr), purple.stroke_width(2)))
                .map_err(e)?
                .label("tau_RR (radial)")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], purple.stroke_width(2))
                });
            chart
                .draw_series(DashedLineSeries::new(
                    line(&p.tau_tt),
                    6,
                    4,
                    BLUE.stroke_width(2),
                ))
                .map_err(e)?
                .label("tau_TT (hoop)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
            legend_at(&mut chart, SeriesLabelPosition::LowerRight)?;
        }
        Ok(())
    }
}

/// `<stem>.csv`, `<stem>.png` and `<stem>.svg` of `profiles`.
pub fn write(
    stem: &Path,
    title: &str,
    profiles: &[StressProfile],
) -> Result<Vec<PathBuf>, OutputError> {
    let csv_path = stem.with_extension("csv");
    std::fs::write(&csv_path, csv(profiles)).map_err(|e| OutputError::Io {
        path: csv_path.clone(),
        source: e,
    })?;
    let mut files = vec![csv_path];
    files.extend(both(
        stem,
        (300 * profiles.len().max(1) as u32 + 60, 420),
        &ProfilesDraw { title, profiles },
    )?);
    Ok(files)
}
