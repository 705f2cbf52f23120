//! Figures of a continuation run (PNG and SVG): the bifurcation diagram (wrinkle amplitude
//! against alpha, stable solid, unstable dashed, located events marked), the energy ratio
//! against alpha, and the deformed tube coloured by the radial displacement (the paper's
//! figures 7–9). They take plain data: curves, marks, triangles.

use super::figures::{both, Figure};
use super::OutputError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One branch of a diagram: its points in order, each stable or not.
pub struct Curve {
    pub label: String,
    pub alpha: Vec<f64>,
    pub value: Vec<f64>,
    pub stable: Vec<bool>,
}

/// A located point (fold, bifurcation, contact) to mark.
pub struct Mark {
    pub label: String,
    pub alpha: f64,
    pub value: f64,
}

/// Eight distinct colours (a figure of several runs has a trivial branch and a path for each).
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 90, 180),
    RGBColor(200, 80, 20),
    RGBColor(40, 140, 60),
    RGBColor(120, 60, 160),
    RGBColor(140, 140, 140),
    RGBColor(190, 30, 110),
    RGBColor(20, 160, 170),
    RGBColor(150, 110, 30),
];

struct Diagram<'a> {
    title: &'a str,
    y_label: &'a str,
    curves: &'a [Curve],
    marks: &'a [Mark],
}

fn extent(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = 0.06 * (hi - lo).max(1e-12 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

impl Figure for Diagram<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let xs = self
            .curves
            .iter()
            .flat_map(|c| c.alpha.iter().copied())
            .chain(self.marks.iter().map(|m| m.alpha));
        let ys = self
            .curves
            .iter()
            .flat_map(|c| c.value.iter().copied())
            .chain(self.marks.iter().map(|m| m.value));
        let (x0, x1) = extent(xs);
        let (y0, y1) = extent(ys);
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("{} (solid: stable, dashed: unstable)", self.title),
                ("sans-serif", 18),
            )
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("alpha")
            .y_desc(self.y_label)
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(e)?;
        for (i, c) in self.curves.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let pts: Vec<(f64, f64)> = c
                .alpha
                .iter()
                .copied()
                .zip(c.value.iter().copied())
                .collect();
            // Consecutive points of equal stability as one run; unstable runs dashed.
            let mut start = 0;
            while start + 1 < pts.len() {
                let mut end = start + 1;
                while end + 1 < pts.len()
                    && c.stable[end] == c.stable[start]
                    && c.stable[end + 1] == c.stable[start]
                {
                    end += 1;
                }
                let seg = pts[start..=end].to_vec();
                if c.stable[start] && c.stable[end] {
                    chart
                        .draw_series(LineSeries::new(seg, color.stroke_width(2)))
                        .map_err(e)?;
                } else {
                    chart
                        .draw_series(DashedLineSeries::new(seg, 6, 4, color.stroke_width(2)))
                        .map_err(e)?;
                }
                start = end;
            }
            // The legend entry (a point off the chart is not drawn).
            chart
                .draw_series(std::iter::once(PathElement::new(
                    Vec::<(f64, f64)>::new(),
                    color.stroke_width(2),
                )))
                .map_err(e)?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            if pts.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(pts[0], 3, color.filled())))
                    .map_err(e)?;
            }
        }
        for m in self.marks {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (m.alpha, m.value),
                    7,
                    BLACK.stroke_width(2),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!(" {}", m.label),
                    (m.alpha, m.value),
                    ("sans-serif", 14),
                )))
                .map_err(e)?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        Ok(())
    }
}

/// A diagram of `curves` against alpha with `marks`: `<stem>.png` and `<stem>.svg`.
pub fn branch_diagram(
    stem: &Path,
    title: &str,
    y_label: &str,
    curves: &[Curve],
    marks: &[Mark],
) -> Result<Vec<PathBuf>, OutputError> {
    both(
        stem,
        (900, 620),
        &Diagram {
            title,
            y_label,
            curves,
            marks,
        },
    )
}

/// A deformed body as triangles with a value per vertex (e.g. the radial displacement).
pub struct ColouredMesh {
    pub points: Vec<[f64; 2]>,
    pub triangles: Vec<[usize; 3]>,
    pub values: Vec<f64>,
}

struct Tube<'a> {
    title: &'a str,
    legend: &'a str,
    mesh: &'a ColouredMesh,
}

/// A blue–white–red map of t in [0, 1].
fn colour(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64, s: f64| (a + (b - a) * s).round() as u8;
    if t < 0.5 {
        let s = t / 0.5;
        RGBColor(
            lerp(40.0, 245.0, s),
            lerp(80.0, 245.0, s),
            lerp(200.0, 245.0, s),
        )
    } else {
        let s = (t - 0.5) / 0.5;
        RGBColor(
            lerp(245.0, 200.0, s),
            lerp(245.0, 40.0, s),
            lerp(245.0, 30.0, s),
        )
    }
}

impl Figure for Tube<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (plot, bar) = root.split_horizontally((86).percent_width());
        let r = self
            .mesh
            .points
            .iter()
            .map(|p| p[0].abs().max(p[1].abs()))
            .fold(0.0, f64::max)
            * 1.05;
        let r = if r > 0.0 { r } else { 1.0 };
        let mut chart = ChartBuilder::on(&plot)
            .caption(self.title, ("sans-serif", 18))
            .margin(10)
            .build_cartesian_2d(-r..r, -r..r)
            .map_err(e)?;
        let v = &self.mesh.values;
        let vmax = v
            .iter()
            .fold(0.0f64, |a, b| a.max(b.abs()))
            .max(f64::MIN_POSITIVE);
        let at = |i: usize| (self.mesh.points[i][0], self.mesh.points[i][1]);
        chart
            .draw_series(self.mesh.triangles.iter().map(|t| {
                let mean = (v[t[0]] + v[t[1]] + v[t[2]]) / 3.0;
                Polygon::new(
                    vec![at(t[0]), at(t[1]), at(t[2])],
                    colour(0.5 + 0.5 * mean / vmax).filled(),
                )
            }))
            .map_err(e)?;
        // The colour bar, from -vmax (bottom) to +vmax (top).
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(40)
            .margin_right(6)
            .y_label_area_size(62)
            .caption(self.legend, ("sans-serif", 13))
            .build_cartesian_2d(0.0..1.0, -vmax..vmax)
            .map_err(e)?;
        cb.configure_mesh()
            .disable_x_mesh()
            .disable_x_axis()
            .disable_y_mesh()
            .y_label_formatter(&|y| format!("{y:.2e}"))
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(e)?;
        let n = 64;
        cb.draw_series((0..n).map(|i| {
            let (a, b) = (
                -vmax + 2.0 * vmax * i as f64 / n as f64,
                -vmax + 2.0 * vmax * (i + 1) as f64 / n as f64,
            );
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                colour((i as f64 + 0.5) / n as f64).filled(),
            )
        }))
        .map_err(e)?;
        Ok(())
    }
}

/// One panel of a [`tube_grid`]: its title and its coloured tube.
pub struct Panel<'a> {
    pub title: String,
    pub mesh: &'a ColouredMesh,
}

struct TubeGrid<'a> {
    title: &'a str,
    legend: &'a str,
    panels: &'a [Panel<'a>],
    columns: usize,
}

impl Figure for TubeGrid<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let root = root.titled(self.title, ("sans-serif", 22)).map_err(e)?;
        let rows = self.panels.len().div_ceil(self.columns);
        let areas = root.split_evenly((rows, self.columns));
        for (panel, area) in self.panels.iter().zip(&areas) {
            Tube {
                title: &panel.title,
                legend: self.legend,
                mesh: panel.mesh,
            }
            .draw(area)?;
        }
        Ok(())
    }
}

fn check_mesh(stem: &Path, mesh: &ColouredMesh) -> Result<(), OutputError> {
    if mesh
        .triangles
        .iter()
        .any(|t| t.iter().any(|&i| i >= mesh.points.len()))
        || mesh.values.len() != mesh.points.len()
    {
        return Err(OutputError::Figure {
            path: stem.into(),
            message: "triangles or values do not match the points".into(),
        });
    }
    Ok(())
}

/// Several deformed tubes side by side, `columns` to a row, each with its own colour bar (the
/// paper's morphological phase diagram, fig. 9): `<stem>.png` and `.svg`.
pub fn tube_grid(
    stem: &Path,
    title: &str,
    legend: &str,
    panels: &[Panel],
    columns: usize,
) -> Result<Vec<PathBuf>, OutputError> {
    if panels.is_empty() || columns == 0 {
        return Err(OutputError::Figure {
            path: stem.into(),
            message: "no panels to draw".into(),
        });
    }
    for p in panels {
        check_mesh(stem, p.mesh)?;
    }
    let columns = columns.min(panels.len());
    let rows = panels.len().div_ceil(columns) as u32;
    both(
        stem,
        (580 * columns as u32, 470 * rows + 40),
        &TubeGrid {
            title,
            legend,
            panels,
            columns,
        },
    )
}

/// The deformed tube coloured by `mesh.values` with a colour bar: `<stem>.png` and `.svg`.
pub fn deformed_tube(
    stem: &Path,
    title: &str,
    legend: &str,
    mesh: &ColouredMesh,
) -> Result<Vec<PathBuf>, OutputError> {
    check_mesh(stem, mesh)?;
    both(
        stem,
        (760, 660),
        &Tube {
            title,
            legend,
            mesh,
        },
    )
}
