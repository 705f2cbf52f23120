//! The surface-impedance method (paper eqs. impZ, eqZ; physics.md §3).
//!
//! With `R S = Z U` the Stroh system gives the matrix Riccati equation (s = ln R)
//!
//! ```text
//! Z' = G3 - G1^T Z - Z G1 - Z G2 Z,                    (paper eq. eqZ)
//! ```
//! and its inverse `Y = Z^{-1}` (the compliance, `U = Y R S`) obeys
//!
//! ```text
//! Y' = G2 + G1 Y + Y G1^T - Y G3 Y.
//! ```
//! Both are symmetric (Shuvalov), so three components are integrated. A free face starts at
//! Z = 0, a clamped face at Y = 0. Z passes through infinity where the sub-annulus between the
//! start and the current radius, clamped there, has a non-trivial solution (a *pole*); the
//! integration then switches to the Y chart, and a pole is a sign change of det Y. The end face
//! is traction-free: the tube is stable while no pole was crossed and the end stiffness
//! `D = ±Z(end)` (sign: orientation of the end face's outer normal) is positive definite, and loses
//! stability where the smallest eigenvalue of D crosses zero (the paper's det Z(end) = 0, taken
//! on the eigenvalue so that two negative eigenvalues are not mistaken for stability).

use super::ode::{dop853_step, initial_step, next_step, radau, System, Tolerance};
use super::{StabilityProblem, StrohBlocks};

/// Which unknown is integrated: the impedance Z or the compliance Y = Z^{-1}.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Chart {
    Impedance,
    Compliance,
}

/// A stored point of an impedance trajectory (for mode shapes).
#[derive(Debug, Clone, Copy)]
pub struct Node {
    pub s: f64,
    pub chart: Chart,
    /// (x11, x12, x22) of Z or Y.
    pub x: [f64; 3],
}

/// The result of one integration through the wall at a given alpha.
#[derive(Debug, Clone, Copy)]
pub struct ImpedanceEnd {
    /// Smallest eigenvalue of the end stiffness D over mu (1 + m): positive while stable.
    pub margin: f64,
    /// Number of poles of Z crossed inside the wall (each one is an unstable clamped sub-annulus).
    pub poles: u32,
    /// The end stiffness D (d11, d12, d22), when finite.
    pub stiffness: [f64; 3],
    /// Accepted and rejected steps.
    pub steps: u32,
}

impl ImpedanceEnd {
    pub fn is_unstable(&self) -> bool {
        self.poles > 0 || self.margin < 0.0
    }
}

/// Which integrator advances the Riccati equation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Integrator {
    /// Explicit DOP853; if it needs more than `explicit_budget` steps (a stiff wall), start again
    /// with Radau IIA.
    Auto,
    /// Explicit DOP853 only.
    Explicit,
    /// Implicit Radau IIA only.
    Implicit,
}

/// Settings of the impedance integration.
#[derive(Debug, Clone, Copy)]
pub struct RiccatiSettings {
    /// Relative tolerance of the adaptive integrator.
    pub rtol: f64,
    /// Switch charts when the current one exceeds this multiple of its natural scale.
    pub chart_limit: f64,
    /// Safety cap on the number of steps.
    pub max_steps: u32,
    pub integrator: Integrator,
    /// With `Auto`: the number of explicit steps after which the wall is taken to be stiff.
    pub explicit_budget: u32,
}

impl Default for RiccatiSettings {
    fn default() -> Self {
        RiccatiSettings {
            rtol: 1e-12,
            chart_limit: 1e2,
            max_steps: 200_000,
            integrator: Integrator::Auto,
            explicit_budget: 5_000,
        }
    }
}

struct RiccatiRhs<'a> {
    problem: &'a StabilityProblem,
    alpha: f64,
    chart: Chart,
}

#[inline]
fn z_rhs(g: &StrohBlocks, z: &[f64; 3]) -> [f64; 3] {
    let (z11, z12, z22) = (z[0], z[1], z[2]);
    let g1 = g.g1;
    // M = Z G1; G1^T Z = M^T.
    let m11 = z11 * g1[0][0] + z12 * g1[1][0];
    let m12 = z11 * g1[0][1] + z12 * g1[1][1];
    let m21 = z12 * g1[0][0] + z22 * g1[1][0];
    let m22 = z12 * g1[0][1] + z22 * g1[1][1];
    [
        g.g3[0] - 2.0 * m11 - g.g2 * z12 * z12,
        g.g3[1] - (m12 + m21) - g.g2 * z12 * z22,
        g.g3[2] - 2.0 * m22 - g.g2 * z22 * z22,
    ]
}

#[inline]
fn y_rhs(g: &StrohBlocks, y: &[f64; 3]) -> [f64; 3] {
    let (y11, y12, y22) = (y[0], y[1], y[2]);
    let g1 = g.g1;
    // N = G1 Y; Y G1^T = N^T. Q = Y G3 Y.
    let n11 = g1[0][0] * y11 + g1[0][1] * y12;
    let n12 = g1[0][0] * y12 + g1[0][1] * y22;
    let n21 = g1[1][0] * y11 + g1[1][1] * y12;
    let n22 = g1[1][0] * y12 + g1[1][1] * y22;
    let (a, b, c) = (g.g3[0], g.g3[1], g.g3[2]);
    let p11 = y11 * a + y12 * b;
    let p12 = y11 * b + y12 * c;
    let p21 = y12 * a + y22 * b;
    let p22 = y12 * b + y22 * c;
    [
        2.0 * n11 - (p11 * y11 + p12 * y12),
        n12 + n21 - (p11 * y12 + p12 * y22),
        g.g2 + 2.0 * n22 - (p21 * y12 + p22 * y22),
    ]
}

impl System<3> for RiccatiRhs<'_> {
    #[inline]
    fn rhs(&self, s: f64, x: &[f64; 3]) -> [f64; 3] {
        let g = self.problem.stroh(self.alpha, s);
        match self.chart {
            Chart::Impedance => z_rhs(&g, x),
            Chart::Compliance => y_rhs(&g, x),
        }
    }
}

/// The right-hand side of the Riccati equation in a chart (for interpolation in `mode`).
pub fn riccati_rhs(
    problem: &StabilityProblem,
    alpha: f64,
    chart: Chart,
    s: f64,
    x: &[f64; 3],
) -> [f64; 3] {
    RiccatiRhs {
        problem,
        alpha,
        chart,
    }
    .rhs(s, x)
}

/// Inverse of a symmetric 2x2 (x11, x12, x22); None when singular to rounding.
#[inline]
pub fn sym_inverse(x: &[f64; 3]) -> Option<[f64; 3]> {
    let det = x[0] * x[2] - x[1] * x[1];
    let scale = x[0].abs().max(x[1].abs()).max(x[2].abs());
    if det.abs() <= 1e-300 || det.abs() <= 1e-15 * scale * scale {
        return None;
    }
    Some([x[2] / det, -x[1] / det, x[0] / det])
}

/// Eigenvalues (min, max) of a symmetric 2x2, computed without cancellation.
#[inline]
pub fn sym_eigenvalues(x: &[f64; 3]) -> (f64, f64) {
    let mean = 0.5 * (x[0] + x[2]);
    let rad = (0.5 * (x[0] - x[2])).hypot(x[1]);
    let (lo, hi) = (mean - rad, mean + rad);
    // The smaller-magnitude eigenvalue from det / other, to keep it accurate near zero.
    let det = x[0] * x[2] - x[1] * x[1];
    if mean >= 0.0 {
        (if hi != 0.0 { det / hi } else { lo }, hi)
    } else {
        (lo, if lo != 0.0 { det / lo } else { hi })
    }
}

#[inline]
fn max_abs(x: &[f64; 3]) -> f64 {
    x[0].abs().max(x[1].abs()).max(x[2].abs())
}

/// Integrates the impedance from the start face to the (free) end face at amplitude `alpha`
/// (signed). When `trajectory` is given, every accepted point is stored in it.
pub fn integrate_impedance(
    problem: &StabilityProblem,
    alpha: f64,
    settings: &RiccatiSettings,
    mut trajectory: Option<&mut Vec<Node>>,
) -> ImpedanceEnd {
    match settings.integrator {
        Integrator::Explicit => integrate_with(
            problem,
            alpha,
            settings,
            trajectory,
            false,
            settings.max_steps,
        ),
        Integrator::Implicit => integrate_with(
            problem,
            alpha,
            settings,
            trajectory,
            true,
            settings.max_steps,
        ),
        Integrator::Auto => {
            // A smooth wall needs at most ~25 DOP853 steps per unit of (1 + m) ln(Ro/Ri) (measured
            // over potentials, signs, Ro/Ri in 1.01..20 and m in 2..200 at rtol 1e-10); far more
            // means the explicit steps are limited by stability, not accuracy — a stiff wall, where
            // the explicit result also loses accuracy. Hand those to Radau IIA.
            let (s0, s1, _) = problem.integration_span();
            let smooth = 60.0 * (1.0 + problem.m as f64) * (s1 - s0).abs() + 200.0;
            let smooth = smooth * (1e-10 / settings.rtol).powf(0.125).max(1.0);
            let budget = settings
                .explicit_budget
                .min(settings.max_steps)
                .min(smooth as u32);
            let end = integrate_with(
                problem,
                alpha,
                settings,
                trajectory.as_deref_mut(),
                false,
                budget,
            );
            if end.steps < budget {
                end
            } else {
                let mut stiff = integrate_with(
                    problem,
                    alpha,
                    settings,
                    trajectory,
                    true,
                    settings.max_steps,
                );
                stiff.steps += end.steps;
                stiff
            }
        }
    }
}

fn integrate_with(
    problem: &StabilityProblem,
    alpha: f64,
    settings: &RiccatiSettings,
    mut trajectory: Option<&mut Vec<Node>>,
    implicit: bool,
    max_steps: u32,
) -> ImpedanceEnd {
    let (s0, s1, clamped_start) = problem.integration_span();
    let zs = problem.impedance_scale();
    let span = s1 - s0;
    let dir = span.signum();
    let mut chart = if clamped_start {
        Chart::Compliance
    } else {
        Chart::Impedance
    };
    let mut x = [0.0; 3];
    let mut s = s0;
    let tol_of = |c: Chart| match c {
        Chart::Impedance => Tolerance {
            atol: settings.rtol * zs,
            rtol: settings.rtol,
        },
        Chart::Compliance => Tolerance {
            atol: settings.rtol / zs,
            rtol: settings.rtol,
        },
    };
    let mut sys = RiccatiRhs {
        problem,
        alpha,
        chart,
    };
    let mut dx = sys.rhs(s, &x);
    let mut h = dir * initial_step(&x, &dx, tol_of(chart), span).min(0.05 * span.abs());
    // Steps must resolve the mode's decay length, of order 1/m in s.
    let hmax = 0.5 / (1.0 + problem.m as f64).sqrt().max(1.0);
    let mut poles = 0u32;
    let mut steps = 0u32;
    if let Some(t) = trajectory.as_deref_mut() {
        t.clear();
        t.push(Node { s, chart, x });
    }
    // det Y at the previous accepted point (Y chart only); starts positive at a clamped face.
    let mut prev_det: Option<f64> = None;
    while (s1 - s) * dir > 1e-14 * span.abs() && steps < max_steps {
        if (s + h - s1) * dir > 0.0 {
            h = s1 - s;
        }
        // Radau IIA's step-doubling estimate undershoots in stiff stretches (order reduction):
        // it gets a hundredth of the tolerance (measured: then alpha_c meets the accuracy asked).
        let st = if implicit {
            let t = tol_of(chart);
            radau::step(
                &sys,
                s,
                &x,
                h,
                Tolerance {
                    atol: 0.01 * t.atol,
                    rtol: 0.01 * t.rtol,
                },
            )
        } else {
            dop853_step(&sys, s, &x, &dx, h, tol_of(chart))
        };
        steps += 1;
        if st.err <= 1.0 {
            s += h;
            x = st.y;
            dx = st.dy;
            if chart == Chart::Compliance {
                let det = x[0] * x[2] - x[1] * x[1];
                if let Some(p) = prev_det {
                    if p * det < 0.0 {
                        poles += 1;
                    }
                }
                prev_det = Some(det);
            }
            // Change chart when this one grows large and the other is smaller.
            let limit = settings.chart_limit;
            let scaled = match chart {
                Chart::Impedance => max_abs(&x) / zs,
                Chart::Compliance => max_abs(&x) * zs,
            };
            if scaled > limit {
                if let Some(inv) = sym_inverse(&x) {
                    let other = match chart {
                        Chart::Impedance => max_abs(&inv) * zs,
                        Chart::Compliance => max_abs(&inv) / zs,
                    };
                    if other < scaled {
                        chart = match chart {
                            Chart::Impedance => Chart::Compliance,
                            Chart::Compliance => Chart::Impedance,
                        };
                        x = inv;
                        sys.chart = chart;
                        dx = sys.rhs(s, &x);
                        prev_det = if chart == Chart::Compliance {
                            Some(x[0] * x[2] - x[1] * x[1])
                        } else {
                            None
                        };
                    }
                }
            }
            if let Some(t) = trajectory.as_deref_mut() {
                t.push(Node { s, chart, x });
            }
        }
        h = if implicit {
            radau::next_step(h, st.err)
        } else {
            next_step(h, st.err)
        };
        if h.abs() > hmax {
            h = dir * hmax;
        }
    }
    if steps >= max_steps {
        return ImpedanceEnd {
            margin: f64::NAN,
            poles,
            stiffness: [f64::NAN; 3],
            steps,
        };
    }
    // The end stiffness D = dir * Z (the end face's outer normal is +E_R when integrating outward).
    let z_end = match chart {
        Chart::Impedance => Some(x),
        Chart::Compliance => sym_inverse(&x),
    };
    match z_end {
        Some(z) => {
            let d = [dir * z[0], dir * z[1], dir * z[2]];
            let (lmin, _) = sym_eigenvalues(&d);
            ImpedanceEnd {
                margin: lmin / zs,
                poles,
                stiffness: d,
                steps,
            }
        }
        // A pole exactly at the end face: the stiffness is infinite in one direction; report the
        // margin of the other eigenvalue through Y (1/eigenvalue), which is finite.
        None => {
            let y = [dir * x[0], dir * x[1], dir * x[2]];
            let (ymin, ymax) = sym_eigenvalues(&y);
            let big = if ymax.abs() >= ymin.abs() { ymax } else { ymin };
            ImpedanceEnd {
                margin: 1.0 / (big * zs),
                poles,
                stiffness: [f64::INFINITY; 3],
                steps,
            }
        }
    }
}
