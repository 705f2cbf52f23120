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

use super::crossing::StressCrossing;
use super::ode::{dop853_step, hermite, initial_step, next_step, System, Tolerance};
use super::rosenbrock::{
    clamp_step, implicit_tol, next_step as rodas_next, rodas_step, Handover, Jacobian,
};
use super::{StabilityProblem, StrohBlocks};
use std::cell::RefCell;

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
    /// The compliance chart's offset c (x = (Z~ - c I)^{-1}); 0 in every stored trajectory.
    pub offset: f64,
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
    /// Where (s = ln R) the integration stopped at the first pole of Z, when it did
    /// (`stop_at_pole`): the zero of det Y interpolated linearly within the step that crossed
    /// it. NaN otherwise. Near a threshold decided by a pole's entry, its position moves
    /// smoothly (logarithmically) with alpha (see `threshold.rs`, `pole_entry_estimate`).
    pub pole_at: f64,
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
    /// Allow the offset compliance charts `(Z~ ± mu (1 + m) I)^{-1}` where both plain charts
    /// are large (see `switch_chart`).
    pub offset_charts: bool,
    /// Integrate from the wrinkling face to the other one, against the search's direction (a
    /// check of clamped walls whose threshold is the entry of a pole of Z, `examples/
    /// pole_convergence.rs`: from the free face that pole enters at the clamped end face, and
    /// the wall is unstable once it has). The margin is then that of the wall with both faces
    /// free, not a criterion of its stability.
    pub reverse: bool,
    /// How the diagonal entries of a compliance chart are controlled (see `compliance_tolerance`).
    pub diagonal: DiagonalControl,
}

/// The step control of a compliance chart's diagonal entries, which near a highly stressed face
/// can be many orders of magnitude below its largest entry (see `compliance_tolerance`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DiagonalControl {
    /// Every entry to the absolute tolerance set by the largest.
    #[default]
    Plain,
    /// An entry below [`DIAGONAL_FLOOR`] of the largest to that fraction of it (4 more digits
    /// than `Plain` there; the rest as `Plain`): the re-location of margin-set thresholds whose
    /// two search stages disagree (`threshold.rs`).
    Floor,
    /// Each entry relative to its own size, down to [`DIAGONAL_FLOOR`] of the largest: the
    /// re-location of pole-set thresholds.
    Own,
}

impl Default for RiccatiSettings {
    fn default() -> Self {
        RiccatiSettings {
            rtol: 1e-12,
            chart_limit: 1e2,
            max_steps: 200_000,
            integrator: Integrator::Auto,
            stop_at_pole: false,
            offset_charts: true,
            reverse: false,
            diagonal: DiagonalControl::Plain,
        }
    }
}

struct RiccatiRhs<'a> {
    problem: &'a StabilityProblem,
    alpha: f64,
    chart: Chart,
    /// The shifted impedance Z~ = Z + S is integrated (see `StabilityProblem::needs_shift`).
    shifted: bool,
    /// In the compliance chart, the unknown is `(Z~ - offset I)^{-1}` (offset 0: Y~ itself).
    offset: f64,
    /// The last shifted blocks and shifts computed ([`RiccatiRhs::shifted_at`]).
    memo: RefCell<BlocksMemo>,
    /// The thin crossing of the principal stresses, if any: the independent variable is then
    /// u = s - crossing.s ([`StressCrossing`]); without one, u = s.
    crossing: Option<StressCrossing>,
}

/// How many points' blocks [`RiccatiRhs::shifted_at`] remembers: more than the 7 distinct points
/// of a Rosenbrock step (s, s ± e, its stages at s + c h), so a step retried after a rejection
/// finds those at s and s ± e again.
const MEMO_POINTS: usize = 8;

/// The shifted blocks and shift at the last [`MEMO_POINTS`] points asked for (s by its bits;
/// written round-robin).
struct BlocksMemo {
    s: [u64; MEMO_POINTS],
    values: [(StrohBlocks, [f64; 3]); MEMO_POINTS],
    next: usize,
}

/// The blocks of the Riccati equation for `V = Z~ - c I` (c constant): the same equation with
/// `G1 + c G2` and `G3 - c (G1 + G1^T) - c^2 G2` (G2 unchanged).
#[inline]
fn offset_blocks(g: &StrohBlocks, c: f64) -> StrohBlocks {
    if c == 0.0 {
        return *g;
    }
    let mut g1 = g.g1;
    g1[1][1] += c * g.g2;
    let g3 = [
        g.g3[0] - 2.0 * c * g.g1[0][0],
        g.g3[1] - c * (g.g1[0][1] + g.g1[1][0]),
        g.g3[2] - 2.0 * c * g.g1[1][1] - c * c * g.g2,
    ];
    StrohBlocks { g1, g2: g.g2, g3 }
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

impl<'a> RiccatiRhs<'a> {
    fn new(
        problem: &'a StabilityProblem,
        alpha: f64,
        chart: Chart,
        shifted: bool,
        offset: f64,
    ) -> Self {
        RiccatiRhs {
            problem,
            alpha,
            chart,
            shifted,
            offset,
            memo: RefCell::new(BlocksMemo {
                // The bits of a NaN, never asked for.
                s: [f64::NAN.to_bits(); MEMO_POINTS],
                values: [(StrohBlocks::default(), [0.0; 3]); MEMO_POINTS],
                next: 0,
            }),
            crossing: None,
        }
    }

    /// s at the independent variable u.
    #[inline]
    fn s_of(&self, u: f64) -> f64 {
        self.crossing.map_or(u, |c| c.s + u)
    }

    /// [`StabilityProblem::stroh_shifted`] at s, remembered for later calls at the same s (the
    /// same values, not recomputed): a Rosenbrock step asks for the blocks at s + h four times
    /// (its last two stages, the derivative at the new point, the chart switch) and at s twice
    /// (the stiffness, the Jacobian), out of 11 calls; a step retried after a rejection asks
    /// again for those at s and s ± e (the Jacobian's d/ds). (Here s is the integration's
    /// variable: u = s - s_c where a thin stress crossing is resolved, `crossing.rs`.)
    #[inline]
    fn shifted_at(&self, s: f64) -> (StrohBlocks, [f64; 3]) {
        let bits = s.to_bits();
        let mut memo = self.memo.borrow_mut();
        if let Some(k) = memo.s.iter().position(|&b| b == bits) {
            return memo.values[k];
        }
        let value =
            self.problem
                .stroh_shifted_near(self.alpha, self.crossing.as_ref(), s, self.shifted);
        let k = memo.next;
        memo.s[k] = bits;
        memo.values[k] = value;
        memo.next = (k + 1) % MEMO_POINTS;
        value
    }

    /// The blocks of the current chart's equation at s.
    #[inline]
    fn blocks(&self, s: f64) -> StrohBlocks {
        let (g, _) = self.shifted_at(s);
        match self.chart {
            Chart::Compliance => offset_blocks(&g, self.offset),
            Chart::Impedance => g,
        }
    }
}

impl System<3> for RiccatiRhs<'_> {
    #[inline]
    fn rhs(&self, s: f64, x: &[f64; 3]) -> [f64; 3] {
        let g = self.blocks(s);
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
        let g = self.blocks(s);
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

/// Relative step of the central difference in s (the Rosenbrock steps' d/ds term).
const DS_STEP: f64 = 1e-6;

impl Jacobian<3> for RiccatiRhs<'_> {
    #[inline]
    fn jacobian(&self, s: f64, x: &[f64; 3]) -> ([[f64; 3]; 3], [f64; 3]) {
        let g = self.blocks(s);
        let (a, sign) = self.linearisation(&g, x);
        // d/ds at fixed X by a central difference (the shifted blocks involve Psi1'' through
        // Psi1', and they vary on the scale of the wall, not of the step).
        let e = DS_STEP * s.abs().max(1.0);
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
    RiccatiRhs::new(problem, alpha, chart, problem.needs_shift(alpha), 0.0).rhs(s, x)
}

/// One accepted step of a compliance chart: its start `s`, length `h`, and the chart's
/// (x11, x12, x22) and their rates at both ends.
struct StepEnds {
    s: f64,
    h: f64,
    x: [[f64; 3]; 2],
    dx: [[f64; 3]; 2],
}

impl StepEnds {
    /// Where det x vanishes inside the step (its ends have opposite signs): the root in the
    /// step of det of the cubic Hermite interpolant of x (error O(h^4), against O(h^2) for the
    /// linear interpolation of det, which put the pole 1e-3 off in s at exponential tensile
    /// clamped Ro/Ri = 20, m = 10, 3-5 % of the gap to the threshold in the pole-entry law of
    /// `threshold.rs`), by bisection in the step's fraction.
    fn zero_of_det(&self) -> f64 {
        let det_at = |t: f64| {
            let x = hermite(
                t,
                self.h,
                (&self.x[0], &self.dx[0]),
                (&self.x[1], &self.dx[1]),
            );
            x[0] * x[2] - x[1] * x[1]
        };
        let (mut lo, mut hi) = (0.0, 1.0);
        let start_sign = det_at(0.0) > 0.0;
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if (det_at(mid) > 0.0) == start_sign {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        self.s + 0.5 * (lo + hi) * self.h
    }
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

/// `(Z~ - c' I)^{-1}` from `Y = (Z~ - c I)^{-1}`: `(I + (c - c') Y)^{-1} Y` (the two factors
/// commute, so the product is symmetric); None if singular.
fn reoffset_compliance(y: &[f64; 3], c: f64, c_new: f64) -> Option<[f64; 3]> {
    let d = c - c_new;
    let m = [1.0 + d * y[0], d * y[1], 1.0 + d * y[2]];
    let mi = sym_inverse(&m)?;
    let p11 = mi[0] * y[0] + mi[1] * y[1];
    let p12 = mi[0] * y[1] + mi[1] * y[2];
    let p21 = mi[1] * y[0] + mi[2] * y[1];
    let p22 = mi[1] * y[1] + mi[2] * y[2];
    Some([p11, 0.5 * (p12 + p21), p22])
}

/// Above this local relaxation rate of the impedance (times 1 + m) a shifted wall counts as
/// stiff there (the layer of huge Stroh exponents at a highly stressed face): the chart is then
/// chosen on the scale mu (1 + m) ([`switch_chart`], offsets allowed), elsewhere on the scale of
/// the shift ([`switch_chart_soft`]). Measured, exponential tensile Ro/Ri = 10, m = 2 at its
/// threshold: 4e6 at the outer face, 1e4 at R = 9.05 Ri, below 600 through the rest.
const STIFF_RATE: f64 = 1e3;

/// The chart choice in the soft part of a shifted wall: Z~ = Z + S there is of the size of S
/// (~1e4 mu in exponential tensile Ro/Ri = 10), so its compliance is small (~1e-4) and keeps
/// fewer digits; the Z~ chart is kept while it is at most `limit` times `zn` (mu (1 + m) or S,
/// the larger) and taken back from a compliance whenever that holds. Where it does not, the
/// smallest of the compliance charts (offsets 0, ±zn).
fn switch_chart_soft(
    chart: Chart,
    offset: f64,
    x: &[f64; 3],
    zn: f64,
    limit: f64,
) -> Option<(Chart, f64, [f64; 3])> {
    match chart {
        Chart::Impedance => switch_chart(chart, offset, x, zn, limit, true),
        Chart::Compliance => {
            let zt = sym_inverse(x).map(|v| [v[0] + offset, v[1], v[2] + offset]);
            match zt {
                Some(zt) if max_abs(&zt) / zn <= limit => Some((Chart::Impedance, 0.0, zt)),
                _ => switch_chart(chart, offset, x, zn, limit, true)
                    .filter(|(c, _, _)| *c == Chart::Compliance),
            }
        }
    }
}

/// The chart to continue in, when the current one (`chart`, with `offset` if a compliance) has
/// grown beyond `limit` times its natural scale (mu (1 + m) for Z, its inverse for Y): the
/// other plain chart if it is smaller; failing that, where both Z~ and Y~ = Z~^{-1} are large
/// (Z~ has one huge eigenvalue, from the stiff pair of Stroh exponents near a highly stressed
/// face, and one passing through zero), the offset compliance `(Z~ - c I)^{-1}`, c = ±zs, that
/// is smallest: it stays bounded there. Integrating Y~ through its pole instead was what made
/// the margin noise (O(1) in margin, whatever the tolerance: exponential tensile Ro/Ri = 10).
/// A pole of Z~ is a zero eigenvalue of every compliance chart, so poles are still the sign
/// changes of the chart's determinant. Returns (chart, offset, value) or None (stay).
fn switch_chart(
    chart: Chart,
    offset: f64,
    x: &[f64; 3],
    zs: f64,
    limit: f64,
    offsets_allowed: bool,
) -> Option<(Chart, f64, [f64; 3])> {
    let size = |c: Chart, v: &[f64; 3]| match c {
        Chart::Impedance => max_abs(v) / zs,
        Chart::Compliance => max_abs(v) * zs,
    };
    let scaled = size(chart, x);
    if !(scaled > limit) {
        return None;
    }
    // The plain other chart (as before offsets existed).
    let plain = match chart {
        Chart::Impedance => sym_inverse(x).map(|y| (Chart::Compliance, 0.0, y)),
        Chart::Compliance if offset == 0.0 => sym_inverse(x).map(|z| (Chart::Impedance, 0.0, z)),
        Chart::Compliance => {
            sym_inverse(x).map(|v| (Chart::Impedance, 0.0, [v[0] + offset, v[1], v[2] + offset]))
        }
    };
    let mut cands: Vec<(Chart, f64, [f64; 3])> = plain.into_iter().collect();
    let plain_size = plain.map_or(f64::INFINITY, |(c, _, v)| size(c, &v));
    if offsets_allowed && !(plain_size <= limit) {
        if chart == Chart::Compliance && offset != 0.0 {
            cands.extend(reoffset_compliance(x, offset, 0.0).map(|y| (Chart::Compliance, 0.0, y)));
        }
        for c_new in [zs, -zs] {
            if chart == Chart::Compliance && c_new == offset {
                continue;
            }
            let cand = match chart {
                Chart::Impedance => sym_inverse(&[x[0] - c_new, x[1], x[2] - c_new]),
                Chart::Compliance => reoffset_compliance(x, offset, c_new),
            };
            cands.extend(cand.map(|y| (Chart::Compliance, c_new, y)));
        }
    }
    let best = cands
        .into_iter()
        .map(|(c, o, v)| (c, o, v, size(c, &v)))
        .filter(|b| b.3.is_finite())
        .min_by(|a, b| a.3.total_cmp(&b.3));
    match best {
        Some((c, o, v, sz)) if sz < scaled => Some((c, o, v)),
        _ => None,
    }
}

/// The least size, relative to the chart's largest entry, at which a diagonal entry of a
/// compliance chart is controlled relative to itself ([`DiagonalControl`]).
pub const DIAGONAL_FLOOR: f64 = 1e-4;

/// The step tolerance of a compliance chart `x`: absolute `rtol max|x| / zs` (its largest entry,
/// clamped to [floor, 1], over the impedance scale). With [`DiagonalControl::Own`] each diagonal
/// entry's is `rtol max(|x_ii|, DIAGONAL_FLOOR max|x|) / zs` where that is smaller; with
/// [`DiagonalControl::Floor`] only an entry below `DIAGONAL_FLOOR max|x|` is so controlled (at
/// `rtol DIAGONAL_FLOOR max|x| / zs`). In the stiff
/// layer at a highly stressed face the compliance's entry along the stiff direction is about
/// the inverse of its huge impedance (1e-11 of the other entries in exponential tensile clamped
/// Ro/Ri = 20 walls, m = 7): the plain absolute tolerance leaves it no digit, and the error so
/// made there is what the threshold's error is (m = 7: tightening the tolerance in the outer
/// layer alone, R > 19.03 Ri, takes the root at tolerance 1e-10 from 2.5e-6 to 4e-10 off).
fn compliance_tolerance(
    x: &[f64; 3],
    settings: &RiccatiSettings,
    floor: f64,
    zs: f64,
) -> Tolerance<3> {
    let rtol = settings.rtol;
    let largest = max_abs(x);
    let plain = rtol * largest.clamp(floor, 1.0) / zs;
    let mut tol = Tolerance::uniform(plain, rtol);
    if settings.diagonal == DiagonalControl::Plain {
        return tol;
    }
    let floor_of_largest = DIAGONAL_FLOOR * largest;
    for k in [0, 2] {
        let controlled = match settings.diagonal {
            DiagonalControl::Plain => false,
            DiagonalControl::Floor => x[k].abs() < floor_of_largest,
            DiagonalControl::Own => true,
        };
        if controlled {
            tol.atol[k] = (rtol * x[k].abs().max(floor_of_largest) / zs).min(plain);
        }
    }
    tol
}

/// Integrates the impedance from the start face to the (free) end face at amplitude `alpha`
/// (signed). When `trajectory` is given, every accepted point is stored in it.
pub fn integrate_impedance(
    problem: &StabilityProblem,
    alpha: f64,
    settings: &RiccatiSettings,
    mut trajectory: Option<&mut Vec<Node>>,
) -> ImpedanceEnd {
    let (s0, s1, clamped_start) = match problem.integration_span() {
        (s0, s1, _) if settings.reverse => (s1, s0, false),
        span => span,
    };
    let shifted = problem.needs_shift(alpha);
    // Where the principal stresses cross in a layer too thin for the doubles near it, the
    // integration runs in u = s - s_c (`crossing.rs`; not for stored trajectories, which the
    // mode shapes read in s). Below, `s`, `s0`, `s1` are that variable.
    let crossing = (shifted && trajectory.is_none())
        .then(|| problem.stress_crossing(alpha))
        .flatten();
    let origin = crossing.map_or(0.0, |c| c.s);
    let (s0, s1) = (s0 - origin, s1 - origin);
    let zs = problem.impedance_scale();
    let span = s1 - s0;
    let dir = span.signum();
    let mut chart = if clamped_start {
        Chart::Compliance
    } else {
        Chart::Impedance
    };
    // Free start: Z = 0, so Z~ = S; clamped start: Y = 0, so Y~ = 0.
    let mut x = if clamped_start {
        [0.0; 3]
    } else {
        problem
            .stroh_shifted_near(alpha, crossing.as_ref(), s0, shifted)
            .1
    };
    let mut s = s0;
    // The compliance chart's absolute tolerance is relative to its own size (its largest
    // component) when that is below its natural scale 1/zs: in walls whose stresses are many mu
    // the impedance is many times mu (1 + m) throughout, its compliance correspondingly small,
    // and an absolute tolerance rtol / zs would leave it (and the end stiffness) only a few
    // digits (exponential tensile Ro/Ri = 10: margin noise ~1e-2 at rtol 1e-10).
    let compliance_floor = if settings.offset_charts { 1e-8 } else { 1.0 };
    let tol_of = |c: Chart, x: &[f64; 3]| match c {
        Chart::Impedance => Tolerance::uniform(settings.rtol * zs, settings.rtol),
        Chart::Compliance => compliance_tolerance(x, settings, compliance_floor, zs),
    };
    let mut sys = RiccatiRhs::new(problem, alpha, chart, shifted, 0.0);
    sys.crossing = crossing;
    // Offset compliance charts (Z~ - c I)^{-1}, c = ±zs, are used where neither Z~ nor Y~ is
    // of moderate size (see `switch_chart`); not when a trajectory is stored (the mode shapes
    // read the two plain charts).
    let offsets_allowed = trajectory.is_none() && settings.offset_charts;
    let mut dx = sys.rhs(s, &x);
    let mut h = dir * initial_step(&x, &dx, tol_of(chart, &x), span).min(0.05 * span.abs());
    // Explicit steps must resolve the mode's decay length, of order 1/m in s; implicit ones
    // follow the coefficients, which vary on the scale of the wall.
    let hmax_explicit = 0.5 / (1.0 + problem.m as f64).sqrt().max(1.0);
    let hmax_implicit = 0.05 * span.abs();
    let mut implicit = settings.integrator == Integrator::Implicit;
    let mut handover = Handover::new(implicit);
    let mut poles = 0u32;
    let mut steps = 0u32;
    if let Some(t) = trajectory.as_deref_mut() {
        t.clear();
        t.push(Node {
            s,
            chart,
            x,
            offset: sys.offset,
        });
    }
    // det Y at the previous accepted point (Y chart only); starts positive at a clamped face.
    let mut prev_det: Option<f64> = None;
    while (s1 - s) * dir > 1e-14 * span.abs() && steps < settings.max_steps {
        let rho = if settings.integrator == Integrator::Auto || shifted {
            sys.stiffness(s, &x)
        } else {
            0.0
        };
        if settings.integrator == Integrator::Auto {
            (implicit, h) = handover.choose(rho, h);
        }
        let hmax = if implicit {
            hmax_implicit
        } else {
            hmax_explicit
        };
        h = clamp_step(h, hmax, s, s1, dir);
        let st = if implicit {
            rodas_step(&sys, s, &x, &dx, h, implicit_tol(tol_of(chart, &x)))
        } else {
            dop853_step(&sys, s, &x, &dx, h, tol_of(chart, &x))
        };
        steps += 1;
        handover.taken(st.err);
        if st.err <= 1.0 {
            let (x_old, dx_old) = (x, dx);
            s += h;
            x = st.y;
            dx = st.dy;
            if chart == Chart::Compliance {
                let det = x[0] * x[2] - x[1] * x[1];
                if let Some(p) = prev_det {
                    if p * det < 0.0 {
                        poles += 1;
                        if settings.stop_at_pole {
                            let step = StepEnds {
                                s: s - h,
                                h,
                                x: [x_old, x],
                                dx: [dx_old, dx],
                            };
                            return ImpedanceEnd {
                                margin: f64::NEG_INFINITY,
                                poles,
                                stiffness: [f64::NAN; 3],
                                steps,
                                pole_at: sys.s_of(step.zero_of_det()),
                            };
                        }
                    }
                }
                prev_det = Some(det);
            }
            // Change chart when this one grows large and another is smaller.
            // Change chart when this one grows large and another is smaller.
            let switch = if shifted && offsets_allowed {
                if rho > STIFF_RATE * (1.0 + problem.m as f64) {
                    switch_chart(chart, sys.offset, &x, zs, settings.chart_limit, true)
                } else {
                    let sh = sys.shifted_at(s).1;
                    let zn = zs.max(max_abs(&sh));
                    switch_chart_soft(chart, sys.offset, &x, zn, settings.chart_limit)
                }
            } else {
                switch_chart(chart, sys.offset, &x, zs, settings.chart_limit, false)
            };
            if let Some((c, offset, y)) = switch {
                chart = c;
                x = y;
                sys.chart = chart;
                sys.offset = offset;
                dx = sys.rhs(s, &x);
                prev_det = if chart == Chart::Compliance {
                    Some(x[0] * x[2] - x[1] * x[1])
                } else {
                    None
                };
            }
            if let Some(t) = trajectory.as_deref_mut() {
                t.push(Node {
                    s,
                    chart,
                    x,
                    offset: sys.offset,
                });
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
            pole_at: f64::NAN,
        };
    }
    // The end stiffness D = dir * Z (the end face's outer normal is +E_R when integrating outward),
    // Z = Z~ - S; with Y_c = (Z~ - c I)^{-1} given, Y = Y_c (I - (S - c I) Y_c)^{-1}, finite also
    // where Z~ is not.
    let shift = {
        let sh = sys.shifted_at(s1).1;
        match chart {
            Chart::Compliance => [sh[0] - sys.offset, sh[1], sh[2] - sys.offset],
            Chart::Impedance => sh,
        }
    };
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
                pole_at: f64::NAN,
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
                pole_at: f64::NAN,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Potential, Tube};
    use crate::stability::brent::brent;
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
            for (chart, offset) in [
                (Chart::Impedance, 0.0),
                (Chart::Compliance, 0.0),
                (Chart::Compliance, 1.0 + m as f64),
                (Chart::Compliance, -(1.0 + m as f64)),
            ] {
                let sys = RiccatiRhs::new(&p, alpha, chart, true, offset);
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

    /// The offset compliance `(Z~ - c I)^{-1}` obeys the Riccati equation of its offset blocks:
    /// its right-hand side is `-W (dZ~/ds) W` with dZ~/ds from the impedance equation.
    #[test]
    fn offset_compliance_follows_the_impedance_equation() {
        let p = StabilityProblem::new(
            Potential::Exponential,
            Tube::with_ratio(10.0).unwrap(),
            Sign::Tensile,
            Faces::Free,
            3,
        )
        .unwrap();
        let alpha = 50.0;
        let z = [-40.0, 7.0, -3.0];
        for c in [0.0, 4.0, -4.0, 37.5] {
            let w = sym_inverse(&[z[0] - c, z[1], z[2] - c]).unwrap();
            for s in [0.3, 1.7, 2.29] {
                let zsys = RiccatiRhs::new(&p, alpha, Chart::Impedance, true, 0.0);
                let wsys = RiccatiRhs::new(&p, alpha, Chart::Compliance, true, c);
                let dz = zsys.rhs(s, &z);
                let dw = wsys.rhs(s, &w);
                // -W dZ W.
                let m = [[dz[0], dz[1]], [dz[1], dz[2]]];
                let wm = [[w[0], w[1]], [w[1], w[2]]];
                let mut e = [[0.0; 2]; 2];
                for i in 0..2 {
                    for j in 0..2 {
                        for k in 0..2 {
                            for l in 0..2 {
                                e[i][j] -= wm[i][k] * m[k][l] * wm[l][j];
                            }
                        }
                    }
                }
                let want = [e[0][0], e[0][1], e[1][1]];
                let scale = max_abs(&want).max(1e-300);
                for k in 0..3 {
                    assert!(
                        (dw[k] - want[k]).abs() < 1e-9 * scale,
                        "c = {c}, s = {s}: {dw:?} vs {want:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn reoffsetting_a_compliance_is_inverting_the_shifted_impedance() {
        let z = [5.0, -2.0, 0.7];
        for (c, c_new) in [(0.0, 3.0), (3.0, -3.0), (-3.0, 0.0), (2.5, 40.0)] {
            let y = sym_inverse(&[z[0] - c, z[1], z[2] - c]).unwrap();
            let got = reoffset_compliance(&y, c, c_new).unwrap();
            let want = sym_inverse(&[z[0] - c_new, z[1], z[2] - c_new]).unwrap();
            for k in 0..3 {
                assert!(
                    (got[k] - want[k]).abs() < 1e-12 * max_abs(&want),
                    "{got:?} {want:?}"
                );
            }
        }
    }

    /// Where both plain charts are large (Z~ with one huge eigenvalue and one near zero), the
    /// chart switch goes to an offset compliance, which is of moderate size.
    #[test]
    fn a_stiff_and_a_vanishing_eigenvalue_take_an_offset_chart() {
        let zs = 3.0;
        // Z~ = Q diag(-1.4e5, 1e-3) Q^T.
        let (c, s) = (0.8f64, 0.6f64);
        let (l1, l2) = (-1.4e5, 1e-3);
        let z = [
            c * c * l1 + s * s * l2,
            c * s * (l1 - l2),
            s * s * l1 + c * c * l2,
        ];
        let y = sym_inverse(&z).unwrap();
        let (chart, offset, w) =
            switch_chart(Chart::Compliance, 0.0, &y, zs, 1e2, true).expect("a switch");
        assert_eq!(chart, Chart::Compliance);
        assert!(offset.abs() == zs, "{offset}");
        assert!(max_abs(&w) * zs < 2.0, "{w:?}");
        // Without offsets it stays (the other plain chart is larger still).
        assert!(switch_chart(Chart::Compliance, 0.0, &y, zs, 1e2, false).is_none());
    }

    /// With `DiagonalControl::Own`, a diagonal entry of a compliance chart far below its largest
    /// entry is controlled relative to itself, down to DIAGONAL_FLOOR of the largest; with
    /// `Floor`, only an entry below that floor, at the floor; never more loosely than the plain
    /// tolerance, and the off-diagonal entry as before.
    #[test]
    fn the_diagonal_tolerance_follows_each_diagonal_entry() {
        let (rtol, zs) = (1e-10, 8.0);
        let plain_settings = RiccatiSettings {
            rtol,
            ..RiccatiSettings::default()
        };
        let with = |diagonal| RiccatiSettings {
            diagonal,
            ..plain_settings
        };
        let (own_settings, floor_settings) =
            (with(DiagonalControl::Own), with(DiagonalControl::Floor));
        let x = [-3e-11, 5e-9, -0.142857];
        let plain = compliance_tolerance(&x, &plain_settings, 1e-8, zs);
        let want_plain = rtol * 0.142857 / zs;
        for k in 0..3 {
            assert!((plain.atol[k] - want_plain).abs() < 1e-12 * want_plain);
        }
        // x11 is below the floor: controlled at DIAGONAL_FLOOR of the largest entry, by both.
        for settings in [&own_settings, &floor_settings] {
            let t = compliance_tolerance(&x, settings, 1e-8, zs);
            assert!((t.atol[0] - DIAGONAL_FLOOR * want_plain).abs() < 1e-12 * want_plain);
            assert_eq!(t.atol[1], plain.atol[1]);
            assert_eq!(t.atol[2], plain.atol[2]);
        }
        // Above the floor, its own size with `Own`; the plain tolerance with `Floor`.
        let y = [2e-3, 0.0, 0.5];
        let own = compliance_tolerance(&y, &own_settings, 1e-8, zs);
        assert!((own.atol[0] - rtol * 2e-3 / zs).abs() < 1e-12 * rtol);
        let floor = compliance_tolerance(&y, &floor_settings, 1e-8, zs);
        assert_eq!(
            floor.atol,
            compliance_tolerance(&y, &plain_settings, 1e-8, zs).atol
        );
        // A chart below the plain floor keeps the plain tolerance (never looser).
        let tiny = [1e-12, 0.0, 1e-11];
        let p = compliance_tolerance(&tiny, &plain_settings, 1e-8, zs);
        for settings in [&own_settings, &floor_settings] {
            let o = compliance_tolerance(&tiny, settings, 1e-8, zs);
            for k in 0..3 {
                assert!(o.atol[k] <= p.atol[k]);
            }
        }
    }

    /// The pole inside a step is the zero of det of the cubic Hermite interpolant: exact for a
    /// chart that is cubic in s, and through a smooth chart fourth-order in the step (2.7e-5 off
    /// at h = 0.2, where the linear interpolation of det is 7e-3 off).
    #[test]
    fn the_pole_in_a_step_is_placed_to_fourth_order() {
        // x(s) = (1 - s, 0.1 s^3, 1 + s): det = (1 - s)(1 + s) - 0.01 s^6, zero near s = 0.99504.
        let cubic = |s: f64| [1.0 - s, 0.1 * s * s * s, 1.0 + s];
        let rate = |s: f64| [-1.0, 0.3 * s * s, 1.0];
        let det = |x: [f64; 3]| x[0] * x[2] - x[1] * x[1];
        let (a, b) = (0.9, 1.1);
        let step = StepEnds {
            s: a,
            h: b - a,
            x: [cubic(a), cubic(b)],
            dx: [rate(a), rate(b)],
        };
        let root = brent(
            |s| det(cubic(s)),
            a,
            b,
            det(cubic(a)),
            det(cubic(b)),
            |_| 1e-15,
            0.0,
            200,
        );
        assert!(
            (step.zero_of_det() - root).abs() < 1e-12,
            "{} vs {root}",
            step.zero_of_det()
        );
        // A smooth chart: x = (cos 3s, sin 3s / 2, cos s), det = cos 3s cos s - sin^2 3s / 4,
        // through steps of 0.2, 0.1, 0.05 around its zero: the error falls 16-fold per halving
        // (linear interpolation of det: about 4-fold, and 1e2 times larger at h = 0.2).
        let smooth = |s: f64| [(3.0 * s).cos(), 0.5 * (3.0 * s).sin(), s.cos()];
        let smooth_rate = |s: f64| [-3.0 * (3.0 * s).sin(), 1.5 * (3.0 * s).cos(), -s.sin()];
        let errors = |h: f64| {
            let (a, b) = (0.45 - 0.5 * h, 0.45 + 0.5 * h);
            let (da, db) = (det(smooth(a)), det(smooth(b)));
            assert!(da * db < 0.0);
            let root = brent(|s| det(smooth(s)), a, b, da, db, |_| 1e-15, 0.0, 200);
            let step = StepEnds {
                s: a,
                h,
                x: [smooth(a), smooth(b)],
                dx: [smooth_rate(a), smooth_rate(b)],
            };
            let linear = a - h * da / (db - da);
            ((step.zero_of_det() - root).abs(), (linear - root).abs())
        };
        let [e1, e2, e3] = [errors(0.2), errors(0.1), errors(0.05)];
        assert!(e1.0 < 1e-2 * e1.1, "{e1:?}");
        for (coarse, fine) in [(e1, e2), (e2, e3)] {
            let (hermite_rate, linear_rate) = (coarse.0 / fine.0, coarse.1 / fine.1);
            assert!(hermite_rate > 12.0, "{hermite_rate}");
            assert!(linear_rate < 8.0, "{linear_rate}");
        }
    }
}
