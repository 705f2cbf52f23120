//! The speed–accuracy trade (`scripts/bench-accuracy`): one row per run of a question at one
//! setting (error against the continuum value, wall time, peak memory), written as a CSV, a
//! Markdown table, and a Pareto plot (error against time, log–log, one curve per strategy, the
//! planner's choices marked).

use super::figures::{both, fig_err, legend_at, Figure};
use super::OutputError;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One measured run.
#[derive(Debug, Clone, Serialize)]
pub struct TradeRow {
    /// The question, e.g. "parabolic compressive Ro/Ri = 2".
    pub problem: String,
    /// "planner", "uniform Mini ring", "Taylor-Hood mirror graded", "Riccati", ...
    pub strategy: String,
    /// The setting in words ("accuracy 1e-3", "mesh-n 32", ...).
    pub setting: String,
    pub dofs: usize,
    /// |alpha / alpha_continuum - 1|.
    pub error: f64,
    pub wall_seconds: f64,
    pub peak_memory_mib: Option<f64>,
    /// The planner's estimates (planner rows only).
    pub estimated_error: Option<f64>,
    pub estimated_seconds: Option<f64>,
    /// The solver's own seconds (the FE work's CPU seconds where measured), to compare with
    /// `estimated_seconds`.
    pub solver_seconds: Option<f64>,
}

impl TradeRow {
    pub fn is_planner(&self) -> bool {
        self.strategy == "planner"
    }

    /// The time the trade is drawn against: the solver's own seconds (the FE work), else the
    /// process's wall time (Riccati: milliseconds, the process start included).
    pub fn seconds(&self) -> f64 {
        self.solver_seconds.unwrap_or(self.wall_seconds)
    }

    /// A row of [`csv`] (None for a header, a comment or a malformed line).
    pub fn parse(line: &str) -> Option<TradeRow> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 10 || line.starts_with('#') || f[0] == "problem" {
            return None;
        }
        let opt = |x: &str| x.parse::<f64>().ok();
        Some(TradeRow {
            problem: f[0].into(),
            strategy: f[1].into(),
            setting: f[2].into(),
            dofs: f[3].parse().ok()?,
            error: f[4].parse().ok()?,
            wall_seconds: f[5].parse().ok()?,
            peak_memory_mib: opt(f[6]),
            estimated_error: opt(f[7]),
            estimated_seconds: opt(f[8]),
            solver_seconds: opt(f[9]),
        })
    }
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or("-".into(), f)
}

/// The CSV of `rows` (one header line).
pub fn csv(rows: &[TradeRow]) -> String {
    let mut t = "problem,strategy,setting,dofs,error,wall_seconds,peak_memory_mib,estimated_error,estimated_seconds,solver_seconds\n".to_string();
    for r in rows {
        t += &format!(
            "{},{},{},{},{:.3e},{:.3},{},{},{},{}\n",
            r.problem,
            r.strategy,
            r.setting,
            r.dofs,
            r.error,
            r.wall_seconds,
            opt(r.peak_memory_mib, |v| format!("{v:.0}")),
            opt(r.estimated_error, |v| format!("{v:.3e}")),
            opt(r.estimated_seconds, |v| format!("{v:.3}")),
            opt(r.solver_seconds, |v| format!("{v:.3}")),
        );
    }
    t
}

/// A Markdown table of `rows` (planner rows in bold).
pub fn markdown(rows: &[TradeRow]) -> String {
    let mut t = "| problem | strategy | setting | unknowns | error | FE CPU s | wall s | peak MiB | est. error | est. s |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|\n".to_string();
    for r in rows {
        let b = if r.is_planner() { "**" } else { "" };
        t += &format!(
            "| {} | {b}{}{b} | {} | {} | {:.1e} | {} | {:.2} | {} | {} | {} |\n",
            r.problem,
            r.strategy,
            r.setting,
            r.dofs,
            r.error,
            opt(r.solver_seconds, |v| format!("{v:.3}")),
            r.wall_seconds,
            opt(r.peak_memory_mib, |v| format!("{v:.0}")),
            opt(r.estimated_error, |v| format!("{v:.1e}")),
            opt(r.estimated_seconds, |v| format!("{v:.2}")),
        );
    }
    t
}

struct ParetoDraw<'a> {
    title: &'a str,
    /// The y axis: the error of what.
    quantity: &'a str,
    rows: &'a [&'a TradeRow],
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

impl Figure for ParetoDraw<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let pts: Vec<(f64, f64)> = self
            .rows
            .iter()
            .map(|r| (r.seconds().max(1e-3), r.error.max(1e-12)))
            .collect();
        let (t0, t1) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
        let (e0, e1) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
            (a.min(p.1), b.max(p.1))
        });
        let (t0, t1, e0, e1) = (t0 / 1.5, t1 * 1.5, e0 / 3.0, e1 * 3.0);
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d((t0..t1).log_scale(), (e0..e1).log_scale())
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(
                if self.rows.iter().any(|r| r.strategy.starts_with("Riccati")) {
                    "CPU seconds of the FE work (Riccati: wall time of the process), log"
                } else {
                    "CPU seconds of the whole run, log"
                },
            )
            .y_desc(self.quantity)
            .x_label_formatter(&|v| super::report::fmt_sig(*v, 2, false))
            .y_label_formatter(&|v| format!("{v:.0e}"))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(e)?;
        let mut strategies: Vec<&str> = Vec::new();
        for r in self.rows.iter().filter(|r| !r.is_planner()) {
            if !strategies.contains(&r.strategy.as_str()) {
                strategies.push(&r.strategy);
            }
        }
        for (k, s) in strategies.iter().enumerate() {
            let c = COLOURS[k % COLOURS.len()];
            let mut line: Vec<(f64, f64)> = self
                .rows
                .iter()
                .filter(|r| r.strategy == *s)
                .map(|r| (r.seconds().max(1e-3), r.error.max(1e-12)))
                .collect();
            line.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))
                .map_err(e)?
                .label(*s)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart
                .draw_series(line.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(e)?;
        }
        let planner: Vec<(f64, f64)> = self
            .rows
            .iter()
            .filter(|r| r.is_planner())
            .map(|r| (r.seconds().max(1e-3), r.error.max(1e-12)))
            .collect();
        if !planner.is_empty() {
            let red = RGBColor(200, 30, 30);
            chart
                .draw_series(
                    planner
                        .iter()
                        .map(|&p| Cross::new(p, 8, red.stroke_width(3))),
                )
                .map_err(e)?
                .label("planner (--accuracy)")
                .legend(move |(x, y)| Cross::new((x + 10, y), 6, red.stroke_width(3)));
        }
        legend_at(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    }
}

/// The Pareto plot of the rows of one problem into `<stem>.png` and `.svg`.
pub fn pareto(stem: &Path, title: &str, rows: &[&TradeRow]) -> Result<Vec<PathBuf>, OutputError> {
    pareto_of(stem, title, "relative error of alpha_c (log)", rows)
}

/// [`pareto`] with the y axis `quantity` (e.g. the post-buckling path's alpha at an amplitude).
pub fn pareto_of(
    stem: &Path,
    title: &str,
    quantity: &str,
    rows: &[&TradeRow],
) -> Result<Vec<PathBuf>, OutputError> {
    if rows.is_empty() {
        return Err(fig_err(stem, "no runs to plot"));
    }
    both(
        stem,
        (900, 640),
        &ParetoDraw {
            title,
            quantity,
            rows,
        },
    )
}

/// The rows on the Pareto front of their problem: no other row is both faster
/// ([`TradeRow::seconds`]) and more accurate.
pub fn on_front(rows: &[TradeRow], r: &TradeRow) -> bool {
    !rows
        .iter()
        .any(|o| o.problem == r.problem && o.seconds() < r.seconds() && o.error < r.error)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(strategy: &str, error: f64, wall: f64) -> TradeRow {
        TradeRow {
            problem: "p".into(),
            strategy: strategy.into(),
            setting: "s".into(),
            dofs: 1,
            error,
            wall_seconds: wall,
            peak_memory_mib: None,
            estimated_error: None,
            estimated_seconds: None,
            solver_seconds: None,
        }
    }

    #[test]
    fn the_front_is_the_rows_nothing_beats_in_both() {
        let rows = vec![
            row("a", 1e-2, 1.0),
            row("a", 1e-3, 2.0),
            row("b", 1e-2, 3.0),
            row("planner", 1e-4, 1.5),
        ];
        let front: Vec<bool> = rows.iter().map(|r| on_front(&rows, r)).collect();
        assert_eq!(front, [true, false, false, true]);
        assert_eq!(csv(&rows).lines().count(), 5);
        assert!(markdown(&rows).contains("**planner**"));
        let back: Vec<TradeRow> = csv(&rows).lines().filter_map(TradeRow::parse).collect();
        assert_eq!(back.len(), rows.len());
        assert_eq!(back[3].strategy, "planner");
    }
}
