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
//! Both are symmetric (Shuvalov), so three components are integrated. They are integrated for
//! the *shifted* impedance `Z~ = Z + 2 Psi1 [[0, m], [m, 1]]` (and `Y~ = Z~^{-1}`), whose
//! equation has the same form with the blocks of [`StrohBlocks::shifted`]: the same solutions,
//! but right-hand sides free of the cancellation that ruins the plain form where the stresses
//! reach many mu. A free face starts at Z = 0, a clamped face at Y = 0. Z passes through
//! infinity where the sub-annulus between the start and the current radius, clamped there, has
//! a non-trivial solution (a *pole*); the integration then switches to the Y chart, and a pole
//! is a sign change of det Y. The end face is traction-free: the tube is stable while no pole
//! was crossed and the end stiffness `D = ±Z(end)` (sign: orientation of the end face's outer
//! normal) is positive definite, and loses stability where the smallest eigenvalue of D crosses
//! zero (the paper's det Z(end) = 0, taken on the eigenvalue so that two negative eigenvalues
//! are not mistaken for stability).

use super::ode::{dop853_step, initial_step, next_step, System, Tolerance};
use super::rosenbrock::{
    clamp_step, implicit_tol, next_step as rodas_next, rodas_step, use_implicit, Jacobian,
};
use super::{StabilityProblem, StrohBlocks};

/// Which unknown is integrated: the (shifted) impedance Z~ or the compliance Y~ = Z~^{-1}.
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
    /// (x11, x12, x22) of the shifted Z~ or Y~.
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
    /// Step by step: explicit DOP853 where the wall is smooth, the L-stable Rosenbrock method
    /// RODAS where it is stiff (where an explicit step would be limited by stability, not
    /// accuracy: the local relaxation rate of the impedance times the step exceeds a few units).
    Auto,
    /// Explicit DOP853 only.
    Explicit,
    /// Implicit (Rosenbrock, RODAS) only.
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
    /// Stop at the first pole of Z: the state is then known to be unstable (a clamped
    /// sub-annulus has lost stability), and the rest of the wall need not be integrated. The
    /// threshold search uses this: far above a threshold the impedance passes through
    /// hundreds of poles, each of which an integrator would have to resolve.
    pub stop_at_pole: bool,
}

impl Default for RiccatiSettings {
    fn default() -> Self {
        RiccatiSettings {
            rtol: 1e-12,
            chart_limit: 1e2,
            max_steps: 200_000,
            integrator: Integrator::Auto,
            stop_at_pole: false,
        }
    }
}

struct RiccatiRhs<'a> {
    problem: &'a StabilityProblem,
    alpha: f64,
    chart: Chart,
    /// The shifted impedance Z~ = Z + S is integrated (see `StabilityProblem::needs_shift`).
    shifted: bool,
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
        let (g, _) = self.problem.stroh_shifted(self.alpha, s, self.shifted);
        match self.chart {
            Chart::Impedance => z_rhs(&g, x),
            Chart::Compliance => y_rhs(&g, x),
        }
    }
}

/// The linear map `E -> A^T E + E A` on symmetric 2x2 matrices (x11, x12, x22), as a 3x3 matrix.
#[inline]
fn lyapunov_matrix(a: [[f64; 2]; 2], sign: f64) -> [[f64; 3]; 3] {
    [
        [sign * 2.0 * a[0][0], sign * 2.0 * a[1][0], 0.0],
        [sign * a[0][1], sign * (a[0][0] + a[1][1]), sign * a[1][0]],
        [0.0, sign * 2.0 * a[0][1], sign * 2.0 * a[1][1]],
    ]
}

impl RiccatiRhs<'_> {
    /// The matrix A of the linearisation `dX' = sign (A^T dX + dX A)` at X:
    /// Z chart, A = G1 + G2 Z (sign -1); Y chart, A = (G1 - Y G3)^T (sign +1).
    #[inline]
    fn linearisation(&self, g: &StrohBlocks, x: &[f64; 3]) -> ([[f64; 2]; 2], f64) {
        let g1 = g.g1;
        match self.chart {
            Chart::Impedance => (
                [
                    [g1[0][0], g1[0][1]],
                    [g1[1][0] + g.g2 * x[1], g1[1][1] + g.g2 * x[2]],
                ],
                -1.0,
            ),
            Chart::Compliance => {
                let (a, b, c) = (g.g3[0], g.g3[1], g.g3[2]);
                // B = G1 - Y G3; A = B^T.
                let b11 = g1[0][0] - (x[0] * a + x[1] * b);
                let b12 = g1[0][1] - (x[0] * b + x[1] * c);
                let b21 = g1[1][0] - (x[1] * a + x[2] * b);
                let b22 = g1[1][1] - (x[1] * b + x[2] * c);
                ([[b11, b21], [b12, b22]], 1.0)
            }
        }
    }

    /// The spectral radius of the Jacobian, 2 max |eig A|: the local relaxation rate of the
    /// impedance (the stiffness an explicit step must resolve).
    fn stiffness(&self, s: f64, x: &[f64; 3]) -> f64 {
        let (g, _) = self.problem.stroh_shifted(self.alpha, s, self.shifted);
        let (a, _) = self.linearisation(&g, x);
        let half_trace = 0.5 * (a[0][0] + a[1][1]);
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let disc = half_trace * half_trace - det;
        let largest = if disc >= 0.0 {
            half_trace.abs() + disc.sqrt()
        } else {
            det.abs().sqrt()
        };
        2.0 * largest
    }
}

impl Jacobian<3> for RiccatiRhs<'_> {
    #[inline]
    fn jacobian(&self, s: f64, x: &[f64; 3]) -> ([[f64; 3]; 3], [f64; 3]) {
        let (g, _) = self.problem.stroh_shifted(self.alpha, s, self.shifted);
        let (a, sign) = self.linearisation(&g, x);
        // d/ds at fixed X by a central difference (the shifted blocks involve Psi1'' through
        // Psi1', and they vary on the scale of the wall, not of the step).
        let e = 1e-6 * s.abs().max(1.0);
        let ds = {
            let (fp, fm) = (self.rhs(s + e, x), self.rhs(s - e, x));
            [
                (fp[0] - fm[0]) / (2.0 * e),
                (fp[1] - fm[1]) / (2.0 * e),
                (fp[2] - fm[2]) / (2.0 * e),
            ]
        };
        (lyapunov_matrix(a, sign), ds)
    }
}

/// The right-hand side of the Riccati equation in a chart (for interpolation in `mode`), for the
/// impedance shifted or not as in [`integrate_impedance`] at this alpha.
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
        shifted: problem.needs_shift(alpha),
    }
    .rhs(s, x)
}

/// Y = Y~ (I - S Y~)^{-1} (symmetric), the compliance from the shifted one; None if singular.
fn unshift_compliance(y: &[f64; 3], shift: &[f64; 3]) -> Option<[f64; 3]> {
    // M = I - S Y~ (not symmetric); Y = Y~ M^{-1}.
    let m11 = 1.0 - (shift[0] * y[0] + shift[1] * y[1]);
    let m12 = -(shift[0] * y[1] + shift[1] * y[2]);
    let m21 = -(shift[1] * y[0] + shift[2] * y[1]);
    let m22 = 1.0 - (shift[1] * y[1] + shift[2] * y[2]);
    let det = m11 * m22 - m12 * m21;
    if !(det.is_finite() && det != 0.0) {
        return None;
    }
    let (i11, i12, i21, i22) = (m22 / det, -m12 / det, -m21 / det, m11 / det);
    let y11 = y[0] * i11 + y[1] * i21;
    let y12 = y[0] * i12 + y[1] * i22;
    let y22 = y[1] * i12 + y[2] * i22;
    Some([y11, y12, y22])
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
    let (s0, s1, clamped_start) = problem.integration_span();
    let zs = problem.impedance_scale();
    let span = s1 - s0;
    let dir = span.signum();
    let mut chart = if clamped_start {
        Chart::Compliance
    } else {
        Chart::Impedance
    };
    let shifted = problem.needs_shift(alpha);
    // Free start: Z = 0, so Z~ = S; clamped start: Y = 0, so Y~ = 0.
    let mut x = if clamped_start {
        [0.0; 3]
    } else {
        problem.stroh_shifted(alpha, s0, shifted).1
    };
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
        shifted,
    };
    let mut dx = sys.rhs(s, &x);
    let mut h = dir * initial_step(&x, &dx, tol_of(chart), span).min(0.05 * span.abs());
    // Explicit steps must resolve the mode's decay length, of order 1/m in s; implicit ones
    // follow the coefficients, which vary on the scale of the wall.
    let hmax_explicit = 0.5 / (1.0 + problem.m as f64).sqrt().max(1.0);
    let hmax_implicit = 0.05 * span.abs();
    let mut implicit = settings.integrator == Integrator::Implicit;
    let mut poles = 0u32;
    let mut steps = 0u32;
    if let Some(t) = trajectory.as_deref_mut() {
        t.clear();
        t.push(Node { s, chart, x });
    }
    // det Y at the previous accepted point (Y chart only); starts positive at a clamped face.
    let mut prev_det: Option<f64> = None;
    while (s1 - s) * dir > 1e-14 * span.abs() && steps < settings.max_steps {
        if settings.integrator == Integrator::Auto {
            implicit = use_implicit(implicit, sys.stiffness(s, &x), h);
        }
        let hmax = if implicit {
            hmax_implicit
        } else {
            hmax_explicit
        };
        h = clamp_step(h, hmax, s, s1, dir);
        let st = if implicit {
            rodas_step(&sys, s, &x, &dx, h, implicit_tol(tol_of(chart)))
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
                        if settings.stop_at_pole {
                            return ImpedanceEnd {
                                margin: f64::NEG_INFINITY,
                                poles,
                                stiffness: [f64::NAN; 3],
                                steps,
                            };
                        }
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
            rodas_next(h, st.err)
        } else {
            next_step(h, st.err)
        };
    }
    if steps >= settings.max_steps {
        return ImpedanceEnd {
            margin: f64::NAN,
            poles,
            stiffness: [f64::NAN; 3],
            steps,
        };
    }
    // The end stiffness D = dir * Z (the end face's outer normal is +E_R when integrating outward),
    // Z = Z~ - S; with Y~ given, Y = Y~ (I - S Y~)^{-1}, finite also where Z~ is not.
    let shift = problem.stroh_shifted(alpha, s1, shifted).1;
    let (z_end, y_end) = match chart {
        Chart::Impedance => (
            Some([x[0] - shift[0], x[1] - shift[1], x[2] - shift[2]]),
            None,
        ),
        Chart::Compliance => {
            let y = unshift_compliance(&x, &shift);
            (y.and_then(|y| sym_inverse(&y)), y)
        }
    };
    let x = y_end.unwrap_or(x);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Potential, Tube};
    use crate::stability::{Faces, Sign};

    #[test]
    fn jacobian_and_s_derivative_match_finite_differences() {
        for (pot, ratio, m, alpha) in [
            (Potential::Parabolic, 2.0, 8u32, 2.5),
            (Potential::Exponential, 10.0, 2, 72.0),
            (Potential::Logarithmic, 3.0, 40, -3.0),
        ] {
            let sign = if alpha > 0.0 {
                Sign::Tensile
            } else {
                Sign::Compressive
            };
            let p =
                StabilityProblem::new(pot, Tube::with_ratio(ratio).unwrap(), sign, Faces::Free, m)
                    .unwrap();
            for chart in [Chart::Impedance, Chart::Compliance] {
                let sys = RiccatiRhs {
                    problem: &p,
                    alpha,
                    chart,
                    shifted: true,
                };
                for (s, x) in [
                    (0.3 * ratio.ln(), [-1.3, 0.4, -2.1]),
                    (0.9 * ratio.ln(), [0.2, -0.7, 0.5]),
                ] {
                    let (jac, ds) = sys.jacobian(s, &x);
                    let f0 = sys.rhs(s, &x);
                    let scale = f0.iter().fold(1.0f64, |a, v| a.max(v.abs()));
                    for j in 0..3 {
                        let e = 1e-6 * (1.0 + x[j].abs());
                        let (mut xp, mut xm) = (x, x);
                        xp[j] += e;
                        xm[j] -= e;
                        let (fp, fm) = (sys.rhs(s, &xp), sys.rhs(s, &xm));
                        for i in 0..3 {
                            let fd = (fp[i] - fm[i]) / (2.0 * e);
                            assert!(
                                (fd - jac[i][j]).abs() < 1e-6 * (scale + jac[i][j].abs()),
                                "{chart:?} d f{i}/d x{j}: {} vs {fd}",
                                jac[i][j]
                            );
                        }
                    }
                    let e = 1e-6;
                    let (fp, fm) = (sys.rhs(s + e, &x), sys.rhs(s - e, &x));
                    for i in 0..3 {
                        let fd = (fp[i] - fm[i]) / (2.0 * e);
                        assert!(
                            (fd - ds[i]).abs() < 1e-5 * (scale + ds[i].abs()),
                            "{chart:?} d f{i}/ds: {} vs {fd}",
                            ds[i]
                        );
                    }
                }
            }
        }
    }
}
