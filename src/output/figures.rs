//! Figures drawn in Rust with `plotters`, each written as PNG and SVG: the instability curves of
//! every m with the critical envelope, the critical m against Ro/Ri, and the wrinkled tube.

use super::OutputError;
use crate::model::Tube;
use crate::stability::mode::ModeShape;
use crate::stability::sweep::SweepPoint;
use crate::stability::Bracket;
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
pub(super) fn ensure_font() -> Result<(), String> {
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

pub(super) fn fig_err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Figure {
        path: path.into(),
        message: e.to_string(),
    }
}

/// Something drawable on any plotters backend.
pub(super) trait Figure {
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
pub(super) fn both<F: Figure>(
    stem: &Path,
    size: (u32, u32),
    fig: &F,
) -> Result<Vec<PathBuf>, OutputError> {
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
    /// The largest m scanned (a critical m equal to it may lie beyond the scan).
    m_max: u32,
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

/// Viridis-like colour map, t in [0, 1].
fn colour_map(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 5] = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (p, q) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(p.0, q.0), mix(p.1, q.1), mix(p.2, q.2))
}

/// A vertical colour bar in `area` for values lo..hi, labelled with `label`.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lo: f64,
    hi: f64,
    label: &str,
    integer: bool,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let mut chart = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(50)
        .margin_right(8)
        .y_label_area_size(44)
        .caption(label, ("sans-serif", 15))
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e)?;
    let fmt = move |v: &f64| {
        if integer {
            format!("{}", v.round() as i64)
        } else {
            super::report::fmt_sig(*v, 2, false)
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .disable_x_axis()
        .y_labels(8)
        .y_label_formatter(&fmt)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let n = 100;
    chart
        .draw_series((0..n).map(|k| {
            let (a, b) = (
                lo + (hi - lo) * k as f64 / n as f64,
                lo + (hi - lo) * (k + 1) as f64 / n as f64,
            );
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                colour_map((k as f64 + 0.5) / n as f64).filled(),
            )
        }))
        .map_err(e)?;
    Ok(())
}

/// The series labels of `chart`, upper left, in the house style.
fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), String> {
    legend_at(chart, SeriesLabelPosition::UpperLeft)
}

/// The series labels of `chart` at `position`, in the house style.
pub(super) fn legend_at<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(position)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|x| x.to_string())
}

/// Tick values of a log axis: 1, 2, 5 x 10^k inside [lo, hi] (only 1 x 10^k beyond 3 decades),
/// and at least the two ends' round neighbours.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let mantissas: &[f64] = if k1 - k0 > 3 {
        &[1.0]
    } else {
        &[1.0, 2.0, 5.0]
    };
    let mut t: Vec<f64> = (k0..=k1)
        .flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k)))
        .filter(|v| (lo..=hi).contains(v))
        .collect();
    if t.len() < 3 {
        let m = [1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0];
        t = (k0..=k1)
            .flat_map(|k| m.iter().map(move |x| x * 10f64.powi(k)))
            .filter(|v| (lo..=hi).contains(v))
            .collect();
    }
    t
}

/// The polyline through `pts` cut where it leaves y <= ymax (the crossing interpolated in log y),
/// so that curves run to the top edge instead of stopping at their last point inside.
fn clip_above(pts: &[(f64, f64)], ymax: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for w in pts
        .windows(2)
        .map(|w| (w[0], w[1]))
        .chain(pts.first().filter(|_| pts.len() == 1).map(|&p| (p, p)))
    {
        let ((x0, y0), (x1, y1)) = w;
        let cross = |ya: f64, yb: f64, xa: f64, xb: f64| {
            let t = (ymax.ln() - ya.ln()) / (yb.ln() - ya.ln());
            (xa + t * (xb - xa), ymax)
        };
        let cur = out.last_mut().expect("never empty");
        match (y0 <= ymax, y1 <= ymax) {
            (true, true) => {
                if cur.is_empty() {
                    cur.push((x0, y0));
                }
                cur.push((x1, y1));
            }
            (true, false) => {
                if cur.is_empty() {
                    cur.push((x0, y0));
                }
                cur.push(cross(y0, y1, x0, x1));
                out.push(Vec::new());
            }
            (false, true) => {
                cur.push(cross(y1, y0, x1, x0));
                cur.push((x1, y1));
            }
            (false, false) => {}
        }
    }
    out.into_iter().filter(|l| l.len() >= 2).collect()
}

impl ChartDraw<'_> {
    fn curves<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (main, bar) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 90);
        let (x0, x1) = (
            self.points.first().map(|p| p.ratio).unwrap_or(1.0),
            self.points.last().map(|p| p.ratio).unwrap_or(2.0),
        );
        let crit: Vec<(f64, f64)> = self
            .points
            .iter()
            .filter_map(|p| p.scan.envelope().map(|(_, a)| (p.ratio, a.abs())))
            .collect();
        // Log scale from just under the envelope to a few times its top (the paper's range).
        let ymax = crit.iter().map(|c| c.1).fold(0.0f64, f64::max) * 3.0;
        let ymax = if ymax > 0.0 { ymax } else { 1.0 };
        let ymin = crit
            .iter()
            .map(|c| c.1)
            .fold(f64::INFINITY, f64::min)
            .min(ymax)
            * 0.8;
        let mut chart = ChartBuilder::on(&main)
            .caption(self.title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(
                x0..x1,
                (ymin..ymax)
                    .log_scale()
                    .with_key_points(log_ticks(ymin, ymax)),
            )
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("Ro/Ri")
            .y_desc("|alpha| (log scale)")
            .y_labels(40)
            .y_label_formatter(&|v| super::report::fmt_sig(*v, 2, false))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(e)?;
        // The wavenumbers computed at every ratio (the range asked; the scans past it differ).
        let ms: Vec<u32> = match self.points.first() {
            Some(first) => first
                .scan
                .modes
                .iter()
                .map(|t| t.m)
                .filter(|m| {
                    self.points
                        .iter()
                        .all(|q| q.scan.modes.iter().any(|t| t.m == *m))
                })
                .collect(),
            None => Vec::new(),
        };
        let (m_lo, m_hi) = (
            ms.first().copied().unwrap_or(2),
            ms.last().copied().unwrap_or(2),
        );
        let t_of = |m: u32| {
            if m_hi > m_lo {
                f64::from(m - m_lo) / f64::from(m_hi - m_lo)
            } else {
                0.5
            }
        };
        for &m in &ms {
            let line: Vec<(f64, f64)> = self
                .points
                .iter()
                .filter_map(|p| {
                    p.scan
                        .modes
                        .iter()
                        .find(|t| t.m == m)
                        .and_then(|t| t.alpha)
                        .map(|a| (p.ratio, a.abs()))
                })
                .collect();
            for piece in clip_above(&line, ymax) {
                chart
                    .draw_series(LineSeries::new(piece, colour_map(t_of(m)).stroke_width(1)))
                    .map_err(e)?;
            }
        }
        chart
            .draw_series(LineSeries::new(crit, BLACK.stroke_width(3)))
            .map_err(e)?
            .label("critical envelope (smallest |alpha| over m)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(3)));
        legend(&mut chart)?;
        colour_bar(
            &bar,
            f64::from(m_lo),
            f64::from(m_hi.max(m_lo + 1)),
            "m",
            true,
        )
    }

    fn critical_m<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let pts: Vec<(f64, u32)> = self
            .points
            .iter()
            .filter_map(|p| p.scan.critical.map(|c| (p.ratio, c.m)))
            .collect();
        // Not bracketed: at the edge of a range the user fixed, or (an older scan, no bracket)
        // at the largest m scanned.
        let unbracketed = |x: f64| {
            self.points.iter().any(|p| {
                p.ratio == x
                    && match &p.scan.bracket {
                        Some(b) => matches!(b, Bracket::RangeEdge { .. } | Bracket::Open { .. }),
                        None => p
                            .scan
                            .critical
                            .is_some_and(|c| c.m >= self.m_max && self.m_max > 0),
                    }
            })
        };
        let (x0, x1) = (
            self.points.first().map(|p| p.ratio).unwrap_or(1.0),
            self.points.last().map(|p| p.ratio).unwrap_or(2.0),
        );
        let mmax = pts.iter().map(|p| p.1).max().unwrap_or(2);
        let top = (f64::from(mmax) * 1.1).ceil() as i32 + 1;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1, 0..top)
            .map_err(e)?;
        // Integer ticks: every m up to 12 of them, else a round step.
        let step = [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000]
            .into_iter()
            .find(|s| top / s <= 12)
            .unwrap_or(1000);
        chart
            .configure_mesh()
            .x_desc("Ro/Ri")
            .y_desc("critical m")
            .y_labels((top / step + 1) as usize)
            .y_label_formatter(&|v| {
                if v % step == 0 {
                    v.to_string()
                } else {
                    String::new()
                }
            })
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(e)?;
        let line: Vec<(f64, i32)> = pts.iter().map(|&(x, m)| (x, m as i32)).collect();
        chart
            .draw_series(LineSeries::new(line, BLUE.stroke_width(2)))
            .map_err(e)?;
        let (inside, edge): (Vec<_>, Vec<_>) = pts.iter().partition(|p| !unbracketed(p.0));
        chart
            .draw_series(
                inside
                    .iter()
                    .map(|&&(x, m)| Circle::new((x, m as i32), 3, BLUE.filled())),
            )
            .map_err(e)?
            .label("critical m")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
        if !edge.is_empty() {
            let red = RGBColor(200, 30, 30);
            chart
                .draw_series(
                    edge.iter()
                        .map(|&&(x, m)| Circle::new((x, m as i32), 5, red.stroke_width(2))),
                )
                .map_err(e)?
                .label("at the edge of the range asked (or not bracketed): the critical m may lie beyond")
                .legend(move |(x, y)| Circle::new((x + 10, y), 5, red.stroke_width(2)));
        }
        legend(&mut chart)?;
        Ok(())
    }
}

/// The instability curves |alpha_c|(Ro/Ri) of every m (grey) and the critical envelope (blue).
pub fn instability_curves(
    stem: &Path,
    title: &str,
    points: &[SweepPoint],
) -> Result<Vec<PathBuf>, OutputError> {
    let m_max = points
        .first()
        .and_then(|p| p.scan.modes.last())
        .map_or(0, |t| t.m);
    both(
        stem,
        (900, 640),
        &ChartDraw {
            title,
            points,
            critical_m: false,
            m_max,
        },
    )
}

/// The critical wavenumber against Ro/Ri.
pub fn critical_wavenumber(
    stem: &Path,
    title: &str,
    points: &[SweepPoint],
    m_max: u32,
) -> Result<Vec<PathBuf>, OutputError> {
    both(
        stem,
        (900, 640),
        &ChartDraw {
            title,
            points,
            critical_m: true,
            m_max,
        },
    )
}

struct TubeDraw<'a> {
    title: &'a str,
    tube: &'a Tube,
    mode: &'a ModeShape,
    /// Displacement scale: the largest displacement is at most this fraction of the wall thickness.
    amplitude: f64,
}

/// The scale eps of the drawn displacement eps (U cos mΘ, V sin mΘ): the largest displacement is
/// `amplitude` times the wall thickness, unless that would fold the drawn map, in which case eps
/// keeps the displacement gradient below 1/2 (so the drawn map X + eps u stays one-to-one):
/// `|Grad u| <= sqrt(U'^2 + V'^2 + ((m|U| + |V|)^2 + (m|V| + |U|)^2) / R^2)` (polar components).
pub fn mode_scale(tube: &Tube, mode: &ModeShape, amplitude: f64) -> f64 {
    let umax = mode
        .u
        .iter()
        .chain(&mode.v)
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(1e-300);
    let m = mode.m as f64;
    let mut gmax = 0.0f64;
    for i in 0..mode.r.len() {
        let (j0, j1) = (i.saturating_sub(1), (i + 1).min(mode.r.len() - 1));
        let dr = mode.r[j1] - mode.r[j0];
        let (du, dv) = if dr > 0.0 {
            (
                (mode.u[j1] - mode.u[j0]) / dr,
                (mode.v[j1] - mode.v[j0]) / dr,
            )
        } else {
            (0.0, 0.0)
        };
        let (u, v, r) = (mode.u[i].abs(), mode.v[i].abs(), mode.r[i]);
        let g = (du * du + dv * dv + ((m * u + v).powi(2) + (m * v + u).powi(2)) / (r * r)).sqrt();
        gmax = gmax.max(g);
    }
    let by_size = amplitude * tube.thickness() / umax;
    if gmax > 0.0 {
        by_size.min(0.5 / gmax)
    } else {
        by_size
    }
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
        let umax = self
            .mode
            .u
            .iter()
            .chain(&self.mode.v)
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(1e-300);
        let eps = mode_scale(self.tube, self.mode, self.amplitude);
        let lim = self.tube.r_outer * 1.08;
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, ("sans-serif", 20))
            .margin(10)
            .margin_bottom(30)
            .build_cartesian_2d(-lim..lim, -lim..lim)
            .map_err(e)?;
        let n_theta = (24 * self.mode.m as usize).clamp(360, 4000);
        let thetas: Vec<f64> = (0..=n_theta)
            .map(|k| std::f64::consts::TAU * k as f64 / n_theta as f64)
            .collect();
        let last = self.mode.r.len() - 1;
        // The wall, filled: outer boundary, then the inner one backwards (a keyhole polygon).
        let mut poly: Vec<(f64, f64)> = thetas.iter().map(|&t| self.at(last, t, eps)).collect();
        poly.extend(thetas.iter().rev().map(|&t| self.at(0, t, eps)));
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly,
                RGBColor(246, 196, 160).filled(),
            )))
            .map_err(e)?;
        // Material circles at a few radii and radial lines.
        let n_circles = 6;
        for k in 0..=n_circles {
            let i = (k * last) / n_circles;
            let pts: Vec<(f64, f64)> = thetas.iter().map(|&t| self.at(i, t, eps)).collect();
            let w = if k == 0 || k == n_circles { 2 } else { 1 };
            chart
                .draw_series(LineSeries::new(pts, RGBColor(120, 40, 20).stroke_width(w)))
                .map_err(e)?;
        }
        let n_rad = (4 * self.mode.m as usize).clamp(24, 400);
        for j in 0..n_rad {
            let t = std::f64::consts::TAU * j as f64 / n_rad as f64;
            let pts: Vec<(f64, f64)> = (0..=last).map(|i| self.at(i, t, eps)).collect();
            chart
                .draw_series(LineSeries::new(pts, RGBColor(120, 40, 20).mix(0.5)))
                .map_err(e)?;
        }
        let note = format!(
            "largest displacement drawn = {} x wall thickness (a linear mode: amplitude arbitrary, scaled so the map stays one-to-one)",
            super::report::fmt_sig(eps * umax / self.tube.thickness(), 2, false)
        );
        root.draw(&Text::new(
            note,
            (10, root.dim_in_pixel().1 as i32 - 22),
            ("sans-serif", 12),
        ))
        .map_err(e)?;
        Ok(())
    }
}

/// The reference annulus displaced by the scaled mode u = U cos mΘ, v = V sin mΘ (the scale is
/// [`mode_scale`] and is stated on the figure).
pub fn wrinkled_tube(
    stem: &Path,
    title: &str,
    tube: &Tube,
    mode: &ModeShape,
) -> Result<Vec<PathBuf>, OutputError> {
    both(
        stem,
        (720, 760),
        &TubeDraw {
            title,
            tube,
            mode,
            amplitude: 0.12,
        },
    )
}

/// A triangle mesh displaced by a nodal field: `X + eps u`, eps making the largest displacement
/// `amplitude` times the mesh's extent; cells coloured by |u| with a colour bar. A periodic
/// sector 2 pi / k is drawn as the whole ring: its k images rotated by 2 pi j / k (the mode is
/// periodic over the sector, so the images are the mode on the ring).
struct MeshDraw<'a> {
    title: &'a str,
    points: &'a [[f64; 2]],
    cells: &'a [[usize; 3]],
    u: &'a [[f64; 2]],
    amplitude: f64,
    sector: Option<usize>,
}

impl Figure for MeshDraw<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        let (main, bar) = root.split_horizontally(root.dim_in_pixel().0 as i32 - 90);
        let norm = |w: &[f64; 2]| w[0].hypot(w[1]);
        let umax = self
            .u
            .iter()
            .map(norm)
            .fold(0.0f64, f64::max)
            .max(f64::MIN_POSITIVE);
        let extent = self.points.iter().map(norm).fold(0.0f64, f64::max);
        let eps = self.amplitude * extent / umax;
        let copies = self.sector.unwrap_or(1).max(1);
        let at = |v: usize, j: usize| {
            let (sn, cs) = (std::f64::consts::TAU * j as f64 / copies as f64).sin_cos();
            let (x, y) = (
                self.points[v][0] + eps * self.u[v][0],
                self.points[v][1] + eps * self.u[v][1],
            );
            (cs * x - sn * y, sn * x + cs * y)
        };
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for j in 0..copies {
            for v in 0..self.points.len() {
                let (x, y) = at(v, j);
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
        }
        let half = 0.54 * (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let mut chart = ChartBuilder::on(&main)
            .caption(self.title, ("sans-serif", 18))
            .margin(10)
            .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
            .map_err(e)?;
        let shade = |c: &[usize; 3]| {
            colour_map(c.iter().map(|&v| norm(&self.u[v])).sum::<f64>() / (3.0 * umax))
        };
        for j in 0..copies {
            chart
                .draw_series(self.cells.iter().map(|c| {
                    Polygon::new(
                        c.iter().map(|&v| at(v, j)).collect::<Vec<_>>(),
                        shade(c).filled(),
                    )
                }))
                .map_err(e)?;
        }
        if self.cells.len() * copies <= 6_000 {
            let edge = BLACK.mix(0.25);
            for j in 0..copies {
                chart
                    .draw_series(self.cells.iter().map(|c| {
                        PathElement::new(
                            vec![at(c[0], j), at(c[1], j), at(c[2], j), at(c[0], j)],
                            edge,
                        )
                    }))
                    .map_err(e)?;
            }
        }
        if copies > 1 {
            // The computed sector's edges.
            let red = RGBColor(200, 30, 30);
            for t in [0.0, std::f64::consts::TAU / copies as f64] {
                let (sn, cs) = f64::sin_cos(t);
                let r = extent * 1.02;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(0.0, 0.0), (r * cs, r * sn)],
                        red.stroke_width(1),
                    )))
                    .map_err(e)?;
            }
        }
        colour_bar(&bar, 0.0, 1.0, "|u| / max |u|", false)
    }
}

/// The deformed FE mesh `X + eps u` (PNG; `amplitude` = largest displacement / mesh extent;
/// `sector`: the mesh is the periodic sector 2 pi / k, drawn as the whole ring).
pub fn deformed_mesh(
    stem: &Path,
    title: &str,
    points: &[[f64; 2]],
    cells: &[[usize; 3]],
    u: &[[f64; 2]],
    amplitude: f64,
    sector: Option<usize>,
) -> Result<PathBuf, OutputError> {
    if u.len() != points.len() || cells.iter().any(|c| c.iter().any(|&v| v >= points.len())) {
        return Err(fig_err(
            stem,
            "the displacement field and cells must match the mesh's vertices",
        ));
    }
    png(
        stem,
        (880, 820),
        &MeshDraw {
            title,
            points,
            cells,
            u,
            amplitude,
            sector,
        },
    )
}
