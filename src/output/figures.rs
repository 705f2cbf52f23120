//! Figures drawn in Rust with `plotters`, each written as PNG and SVG: the instability curves of
//! every m with the critical envelope, the critical m against Ro/Ri, and the wrinkled tube.

use super::OutputError;
use crate::model::Tube;
use crate::stability::mode::ModeShape;
use crate::stability::sweep::SweepPoint;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FONT_PATHS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Registers DejaVu Sans (Debian package fonts-dejavu-core) as plotters' "sans-serif".
fn ensure_font() -> Result<(), String> {
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        let bytes = FONT_PATHS
            .iter()
            .find_map(|p| std::fs::read(p).ok())
            .ok_or_else(|| "no DejaVuSans.ttf found: install the Debian package fonts-dejavu-core (scripts/setup does)".to_string())?;
        let leaked: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, leaked).map_err(|_| "invalid font file".to_string())
    })
    .clone()
}

fn fig_err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Figure { path: path.into(), message: e.to_string() }
}

/// Something drawable on any plotters backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Draws `fig` into `<stem>.png`; returns its path.
fn png<F: Figure>(stem: &Path, size: (u32, u32), fig: &F) -> Result<PathBuf, OutputError> {
    ensure_font().map_err(|e| fig_err(stem, e))?;
    let png = stem.with_extension("png");
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fig_err(&png, e))?;
        fig.draw(&root).map_err(|e| fig_err(&png, e))?;
        root.present().map_err(|e| fig_err(&png, e))?;
    }
    Ok(png)
}

/// Draws `fig` into `<stem>.png` and `<stem>.svg`; returns both paths.
fn both<F: Figure>(stem: &Path, size: (u32, u32), fig: &F) -> Result<Vec<PathBuf>, OutputError> {
    let png = png(stem, size, fig)?;
    let svg = stem.with_extension("svg");
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fig_err(&svg, e))?;
        fig.draw(&root).map_err(|e| fig_err(&svg, e))?;
        root.present().map_err(|e| fig_err(&svg, e))?;
    }
    Ok(vec![png, svg])
}

struct ChartDraw<'a> {
    title: &'a str,
    points: &'a [SweepPoint],
    critical_m: bool,
}

impl Figure for ChartDraw<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        if self.critical_m {
            self.critical_m(root)
        } else {
            self.curves(root)
        }
    }
}

impl ChartDraw<'_> {
    fn curves<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (x0, x1) = (self.points.first().map(|p| p.ratio).unwrap_or(1.0), self.points.last().map(|p| p.ratio).unwrap_or(2.0));
        let crit: Vec<(f64, f64)> = self
            .points
            .iter()
            .filter_map(|p| p.scan.envelope().map(|(_, a)| (p.ratio, a.abs())))
            .collect();
        // Log scale from just under the envelope to a few times its top (the paper's range).
        let ymax = crit.iter().map(|c| c.1).fold(0.0f64, f64::max) * 3.0;
        let ymax = if ymax > 0.0 { ymax } else { 1.0 };
        let ymin = crit.iter().map(|c| c.1).fold(f64::INFINITY, f64::min).min(ymax) * 0.8;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (ymin..ymax).log_scale())
            .map_err(e)?;
        chart.configure_mesh().x_desc("Ro/Ri").y_desc("|alpha| (log scale)").label_style(("sans-serif", 15)).draw().map_err(e)?;
        // The wavenumbers computed at every ratio (the range asked; the scans past it differ).
        let ms: Vec<u32> = match self.points.first() {
            Some(first) => first.scan.modes.iter().map(|t| t.m).filter(|m| self.points.iter().all(|q| q.scan.modes.iter().any(|t| t.m == *m))).collect(),
            None => Vec::new(),
        };
        let n_modes = ms.len();
        for (k, &m) in ms.iter().enumerate() {
            let line: Vec<(f64, f64)> = self
                .points
                .iter()
                .filter_map(|p| p.scan.modes.iter().find(|t| t.m == m).and_then(|t| t.alpha).map(|a| (p.ratio, a.abs())))
                .filter(|q| q.1 <= ymax)
                .collect();
            let shade = 90 + (120 * k / n_modes.max(1)) as u8;
            chart.draw_series(LineSeries::new(line, RGBColor(shade, shade, shade).stroke_width(1))).map_err(e)?;
        }
        chart
            .draw_series(LineSeries::new(crit, BLUE.stroke_width(3)))
            .map_err(e)?
            .label("critical envelope")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(3)));
        chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).label_font(("sans-serif", 15)).draw().map_err(e)?;
        Ok(())
    }

    fn critical_m<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let pts: Vec<(f64, f64)> =
            self.points.iter().filter_map(|p| p.scan.critical.map(|c| (p.ratio, c.m as f64))).collect();
        let (x0, x1) = (self.points.first().map(|p| p.ratio).unwrap_or(1.0), self.points.last().map(|p| p.ratio).unwrap_or(2.0));
        let mmax = pts.iter().map(|p| p.1).fold(2.0, f64::max) * 1.1 + 1.0;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1, 0.0..mmax)
            .map_err(e)?;
        chart.configure_mesh().x_desc("Ro/Ri").y_desc("critical m").label_style(("sans-serif", 15)).draw().map_err(e)?;
        chart.draw_series(LineSeries::new(pts.clone(), BLUE.stroke_width(2))).map_err(e)?;
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, BLUE.filled()))).map_err(e)?;
        Ok(())
    }
}

/// The instability curves |alpha_c|(Ro/Ri) of every m (grey) and the critical envelope (blue).
pub fn instability_curves(stem: &Path, title: &str, points: &[SweepPoint]) -> Result<Vec<PathBuf>, OutputError> {
    both(stem, (900, 640), &ChartDraw { title, points, critical_m: false })
}

/// The critical wavenumber against Ro/Ri.
pub fn critical_wavenumber(stem: &Path, title: &str, points: &[SweepPoint]) -> Result<Vec<PathBuf>, OutputError> {
    both(stem, (900, 640), &ChartDraw { title, points, critical_m: true })
}

struct TubeDraw<'a> {
    title: &'a str,
    tube: &'a Tube,
    mode: &'a ModeShape,
    /// Displacement scale: the largest displacement is this fraction of the wall thickness.
    amplitude: f64,
}

impl TubeDraw<'_> {
    fn at(&self, i: usize, theta: f64, eps: f64) -> (f64, f64) {
        let m = self.mode.m as f64;
        let (r, u, v) = (self.mode.r[i], self.mode.u[i], self.mode.v[i]);
        let ur = eps * u * (m * theta).cos();
        let vt = eps * v * (m * theta).sin();
        let (c, s) = (theta.cos(), theta.sin());
        ((r + ur) * c - vt * s, (r + ur) * s + vt * c)
    }

}

impl Figure for TubeDraw<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let umax = self.mode.u.iter().chain(&self.mode.v).fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
        let eps = self.amplitude * self.tube.thickness() / umax;
        let lim = self.tube.r_outer * 1.08;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", 20))
            .margin(10)
            .build_cartesian_2d(-lim..lim, -lim..lim)
            .map_err(e)?;
        let n_theta = (24 * self.mode.m as usize).clamp(360, 4000);
        let thetas: Vec<f64> = (0..=n_theta).map(|k| std::f64::consts::TAU * k as f64 / n_theta as f64).collect();
        let last = self.mode.r.len() - 1;
        // The wall, filled: outer boundary, then the inner one backwards (a keyhole polygon).
        let mut poly: Vec<(f64, f64)> = thetas.iter().map(|&t| self.at(last, t, eps)).collect();
        poly.extend(thetas.iter().rev().map(|&t| self.at(0, t, eps)));
        chart.draw_series(std::iter::once(Polygon::new(poly, RGBColor(246, 196, 160).filled()))).map_err(e)?;
        // Material circles at a few radii and radial lines.
        let n_circles = 6;
        for k in 0..=n_circles {
            let i = (k * last) / n_circles;
            let pts: Vec<(f64, f64)> = thetas.iter().map(|&t| self.at(i, t, eps)).collect();
            let w = if k == 0 || k == n_circles { 2 } else { 1 };
            chart.draw_series(LineSeries::new(pts, RGBColor(120, 40, 20).stroke_width(w))).map_err(e)?;
        }
        let n_rad = (4 * self.mode.m as usize).clamp(24, 400);
        for j in 0..n_rad {
            let t = std::f64::consts::TAU * j as f64 / n_rad as f64;
            let pts: Vec<(f64, f64)> = (0..=last).map(|i| self.at(i, t, eps)).collect();
            chart.draw_series(LineSeries::new(pts, RGBColor(120, 40, 20).mix(0.5))).map_err(e)?;
        }
        Ok(())
    }
}

/// The reference annulus displaced by the scaled mode u = U cos mΘ, v = V sin mΘ.
pub fn wrinkled_tube(stem: &Path, title: &str, tube: &Tube, mode: &ModeShape) -> Result<Vec<PathBuf>, OutputError> {
    both(stem, (720, 760), &TubeDraw { title, tube, mode, amplitude: 0.12 })
}

/// A triangle mesh displaced by a nodal field: `X + eps u`, eps making the largest displacement
/// `amplitude` times the mesh's extent; cells shaded by |u|.
struct MeshDraw<'a> {
    title: &'a str,
    points: &'a [[f64; 2]],
    cells: &'a [[usize; 3]],
    u: &'a [[f64; 2]],
    amplitude: f64,
}

impl Figure for MeshDraw<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let norm = |w: &[f64; 2]| w[0].hypot(w[1]);
        let umax = self.u.iter().map(norm).fold(0.0f64, f64::max).max(f64::MIN_POSITIVE);
        let extent = self.points.iter().map(norm).fold(0.0f64, f64::max);
        let eps = self.amplitude * extent / umax;
        let at = |v: usize| (self.points[v][0] + eps * self.u[v][0], self.points[v][1] + eps * self.u[v][1]);
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for v in 0..self.points.len() {
            let (x, y) = at(v);
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        let half = 0.54 * (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let mut chart = ChartBuilder::on(root).caption(self.title, ("sans-serif", 18)).margin(10).build_cartesian_2d(cx - half..cx + half, cy - half..cy + half).map_err(e)?;
        let shade = |c: &[usize; 3]| {
            let t = (c.iter().map(|&v| norm(&self.u[v])).sum::<f64>() / (3.0 * umax)).clamp(0.0, 1.0);
            RGBColor(250 - (30.0 * t) as u8, 225 - (150.0 * t) as u8, 200 - (170.0 * t) as u8)
        };
        chart.draw_series(self.cells.iter().map(|c| Polygon::new(c.iter().map(|&v| at(v)).collect::<Vec<_>>(), shade(c).filled()))).map_err(e)?;
        if self.cells.len() <= 20_000 {
            let edge = RGBColor(120, 40, 20).mix(0.35);
            chart.draw_series(self.cells.iter().map(|c| PathElement::new(vec![at(c[0]), at(c[1]), at(c[2]), at(c[0])], edge))).map_err(e)?;
        }
        Ok(())
    }
}

/// The deformed FE mesh `X + eps u` (PNG; `amplitude` = largest displacement / mesh extent).
pub fn deformed_mesh(stem: &Path, title: &str, points: &[[f64; 2]], cells: &[[usize; 3]], u: &[[f64; 2]], amplitude: f64) -> Result<PathBuf, OutputError> {
    if u.len() != points.len() || cells.iter().any(|c| c.iter().any(|&v| v >= points.len())) {
        return Err(fig_err(stem, "the displacement field and cells must match the mesh's vertices"));
    }
    png(stem, (800, 820), &MeshDraw { title, points, cells, u, amplitude })
}
