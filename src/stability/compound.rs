//! The compound-matrix (exterior-product) form of the Stroh system: a second, independent method.
//!
//! Let X (4x2) hold two solutions of `X' = N X`, N the 4x4 Stroh matrix, that satisfy the start
//! condition (free: U = I, R S = 0; clamped: U = 0, R S = I). Its 2x2 minors
//! `phi_ij = X_i1 X_j2 - X_j1 X_i2` (i < j, the Plücker coordinates of the solution plane) obey the
//! linear 6x6 system
//!
//! ```text
//! phi_ij' = sum_k N_ik phi_kj + N_jk phi_ik,      phi_ji = -phi_ij,
//! ```
//! which has no poles and, renormalised after each step, no overflow or loss of independence.
//! The traction-free end face needs a solution with R S = 0 there: `det(R S) = 0`, so the
//! threshold is the first alpha where `det(R S) / |phi|` changes sign; a sign change of
//! `phi_12 = det U` inside the wall is a clamped sub-annulus losing stability (a pole of the
//! impedance), after which the tube is unstable whatever the end face does.
//!
//! N is taken in the variables (U, R S + S U) of [`super::StrohBlocks::shifted`] (an exact symplectic
//! change of variables that keeps the right-hand side free of cancellation at large stresses;
//! `det(R S)` is recovered from the minors exactly). Where the wall is stiff, the system is
//! integrated relative to its dominant local exponent (`phi = e^{int c} psi`, c the sum of the
//! two growing Stroh exponents), which makes every other mode decay, with the L-stable RODAS.

use super::crossing::StressCrossing;
use super::ode::{dop853_step, initial_step, next_step, System, Tolerance};
use super::rosenbrock::{clamp_step, next_step as rodas_next, rodas_step, use_implicit, Jacobian};
use super::StabilityProblem;

/// Index pairs (i, j), i < j, in the order of the state vector.
pub(super) const PAIRS: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

#[inline]
fn slot(i: usize, j: usize) -> (usize, f64) {
    let (a, b, sgn) = if i < j { (i, j, 1.0) } else { (j, i, -1.0) };
    let k = PAIRS.iter().position(|&p| p == (a, b)).unwrap_or(0);
    (k, sgn)
}

/// The 6x6 matrix of the compound system for the Stroh matrix `n`.
fn compound_matrix(n: &[[f64; 4]; 4]) -> [[f64; 6]; 6] {
    let mut out = [[0.0; 6]; 6];
    for (idx, &(i, j)) in PAIRS.iter().enumerate() {
        for k in 0..4 {
            // N_ik phi_kj + N_jk phi_ik
            if k != j {
                let (c, sg) = slot(k, j);
                out[idx][c] += sg * n[i][k];
            }
            if k != i {
                let (c, sg) = slot(i, k);
                out[idx][c] += sg * n[j][k];
            }
        }
    }
    out
}

/// The sum of the real parts of the two Stroh exponents with non-negative real part (the
/// dominant growth rate of the compound system), and the largest exponent modulus. With
/// `det(lambda - N) = lambda^4 + p lambda^2 + q` (N is Hamiltonian) both real and complex
/// exponents give the sum `sqrt(2 sqrt(q) - p)`, smooth in the stress (the growth rate itself
/// has kinks where the exponents turn complex, which would cost steps).
pub(super) fn dominant_exponents(n: &[[f64; 4]; 4]) -> (f64, f64) {
    let mut p = 0.0;
    for i in 0..4 {
        for j in i + 1..4 {
            p += n[i][i] * n[j][j] - n[i][j] * n[j][i];
        }
    }
    let q = det4(n);
    let sum = (2.0 * q.abs().sqrt() - p).max(0.0).sqrt();
    // |lambda|^2 <= |p| + sqrt(|q|) for the roots of lambda^4 + p lambda^2 + q.
    (sum, (p.abs() + q.abs().sqrt()).sqrt())
}

fn det4(a: &[[f64; 4]; 4]) -> f64 {
    let m = |r: [usize; 3], c: [usize; 3]| -> f64 {
        a[r[0]][c[0]] * (a[r[1]][c[1]] * a[r[2]][c[2]] - a[r[1]][c[2]] * a[r[2]][c[1]])
            - a[r[0]][c[1]] * (a[r[1]][c[0]] * a[r[2]][c[2]] - a[r[1]][c[2]] * a[r[2]][c[0]])
            + a[r[0]][c[2]] * (a[r[1]][c[0]] * a[r[2]][c[1]] - a[r[1]][c[1]] * a[r[2]][c[0]])
    };
    a[0][0] * m([1, 2, 3], [1, 2, 3]) - a[0][1] * m([1, 2, 3], [0, 2, 3])
        + a[0][2] * m([1, 2, 3], [0, 1, 3])
        - a[0][3] * m([1, 2, 3], [0, 1, 2])
}

struct CompoundRhs<'a> {
    problem: &'a StabilityProblem,
    alpha: f64,
    /// The shifted variables are used (see `StabilityProblem::needs_shift`).
    shifted: bool,
    /// Integration direction (+1 outward, -1 inward).
    dir: f64,
    /// The variables are balanced (see [`balance`]); else plain shifted (U, R S + S U).
    balanced: bool,
    /// The thin crossing of the principal stresses, if any: the independent variable is then
    /// u = s - crossing.s (`crossing.rs`); without one, u = s.
    crossing: Option<StressCrossing>,
}

impl CompoundRhs<'_> {
    /// The compound matrix less `dir c I` (c the dominant growth rate), and its stiffness.
    #[inline]
    fn matrix(&self, s: f64) -> ([[f64; 6]; 6], f64) {
        let n = self.stroh(s);
        let (c, modulus) = dominant_exponents(&n);
        let mut m = compound_matrix(&n);
        for (i, row) in m.iter_mut().enumerate() {
            row[i] -= self.dir * c;
        }
        (m, 4.0 * modulus)
    }
}

/// The balancing scale sigma = sqrt(1 + (|S_12| / (mu (1 + m)))^2) of the variables
/// (sqrt(sigma) U, T / sqrt(sigma)), and d sigma/ds / (2 sigma); (1, 0) unless `balanced`.
///
/// The balance keeps det U and det(R S) resolved where the shift S is far larger than the
/// impedance. Where a layer of huge tensile hoop stress makes the Stroh matrix stiff (the outer
/// face of exponential tensile walls at Ro/Ri = 20: exponents ~ m tau_TT/mu ~ 1e9..1e13), the
/// balanced matrix is far from normal (its entries ~ sigma tau_TT, sigma ~ |tau_RR|/mu up to 1e4
/// and more, against exponents ~ tau_TT) and RODAS cannot step beyond ~1/exponent there; the
/// plain variables step at the coefficients' scale, at a tolerance no finer than ~1e-8
/// ([`compound_verdict`]).
fn balance(
    problem: &StabilityProblem,
    shift: &[f64; 3],
    rate: &[f64; 3],
    balanced: bool,
) -> (f64, f64) {
    if !balanced {
        return (1.0, 0.0);
    }
    let zs = problem.impedance_scale();
    let zeta = shift[1].abs().max(shift[2].abs()) / zs;
    let dzeta = if shift[1].abs() >= shift[2].abs() {
        rate[1] * shift[1].signum()
    } else {
        rate[2] * shift[2].signum()
    } / zs;
    let sigma2 = 1.0 + zeta * zeta;
    (sigma2.sqrt(), 0.5 * zeta * dzeta / sigma2)
}

impl CompoundRhs<'_> {
    /// The Stroh matrix in the balanced shifted variables (sqrt(sigma) U, (R S + S U)/sqrt(sigma)):
    /// [[G1~ + k I, sigma G2~], [G3~ / sigma, -G1~^T - k I]], k = sigma'/(2 sigma). In the shifted
    /// variables alone the traction part is of the size of S, far larger than the impedance
    /// where the stress is large, and the minors that carry det U and det(R S) would sit at the
    /// noise level of the large ones.
    fn stroh(&self, s: f64) -> [[f64; 4]; 4] {
        balanced_stroh_near(
            self.problem,
            self.alpha,
            self.crossing.as_ref(),
            s,
            self.shifted,
            self.balanced,
        )
    }
}

/// The Stroh matrix at s = ln R in the balanced shifted variables of [`CompoundRhs::stroh`]
/// (shared with the collocation method; plain shifted variables unless `balanced`).
pub(super) fn balanced_stroh(
    problem: &StabilityProblem,
    alpha: f64,
    s: f64,
    shifted: bool,
    balanced: bool,
) -> [[f64; 4]; 4] {
    balanced_stroh_near(problem, alpha, None, s, shifted, balanced)
}

/// [`balanced_stroh`] at s = crossing.s + u, resolving a thin crossing of the principal stresses
/// (`crossing.rs`); at s = u without one.
fn balanced_stroh_near(
    problem: &StabilityProblem,
    alpha: f64,
    crossing: Option<&StressCrossing>,
    u: f64,
    shifted: bool,
    balanced: bool,
) -> [[f64; 4]; 4] {
    let (g, shift, rate) = problem.stroh_shifted_and_rate_near(alpha, crossing, u, shifted);
    let (sigma, k) = balance(problem, &shift, &rate, balanced);
    let mut n = g.full();
    for i in 0..2 {
        n[i][i] += k;
        n[i + 2][i + 2] -= k;
        for j in 0..2 {
            n[i][j + 2] *= sigma;
            n[i + 2][j] /= sigma;
        }
    }
    n
}

/// A basis (4x2, columns) of the start plane at s0 in the balanced shifted variables: clamped
/// (U = 0, T = I) or traction-free (U = I, R S = 0, so T = S; balanced: [I; S / sigma]).
pub(super) fn start_basis(
    problem: &StabilityProblem,
    alpha: f64,
    s0: f64,
    shifted: bool,
    clamped: bool,
    balanced: bool,
) -> [[f64; 2]; 4] {
    if clamped {
        [[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    } else {
        let (shift, rate) = problem.shift_and_rate(alpha, s0, shifted);
        let (sigma, _) = balance(problem, &shift, &rate, balanced);
        let [s11, s12, s22] = shift.map(|v| v / sigma);
        [[1.0, 0.0], [0.0, 1.0], [s11, s12], [s12, s22]]
    }
}

/// The Plücker coordinates (2x2 minors, in the order of `PAIRS`) of the plane spanned by the
/// columns of `y`, normalised to max 1.
pub(super) fn plucker(y: &[[f64; 2]; 4]) -> [f64; 6] {
    let mut phi = PAIRS.map(|(i, j)| y[i][0] * y[j][1] - y[j][0] * y[i][1]);
    let norm = phi.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if norm > 0.0 {
        phi.iter_mut().for_each(|v| *v /= norm);
    }
    phi
}

/// `det(R S) / |phi|` at the end face s1 of the plane with Plücker coordinates `phi` in the
/// balanced shifted variables.
pub(super) fn end_value(
    problem: &StabilityProblem,
    alpha: f64,
    s1: f64,
    shifted: bool,
    phi: &[f64; 6],
    balanced: bool,
) -> f64 {
    let (shift, rate) = problem.shift_and_rate(alpha, s1, shifted);
    let (sigma, _) = balance(problem, &shift, &rate, balanced);
    // det(R S) = sigma det(T^ - (S / sigma) U^) in the balanced variables.
    let det = sigma * traction_determinant(phi, &shift.map(|v| v / sigma));
    let norm = phi.iter().map(|v| v * v).sum::<f64>().sqrt();
    det / norm
}

impl System<6> for CompoundRhs<'_> {
    #[inline]
    fn rhs(&self, s: f64, phi: &[f64; 6]) -> [f64; 6] {
        let (m, _) = self.matrix(s);
        let mut out = [0.0; 6];
        for i in 0..6 {
            out[i] = (0..6).map(|k| m[i][k] * phi[k]).sum();
        }
        out
    }
}

impl Jacobian<6> for CompoundRhs<'_> {
    fn jacobian(&self, s: f64, phi: &[f64; 6]) -> ([[f64; 6]; 6], [f64; 6]) {
        let (m, _) = self.matrix(s);
        let e = 1e-6 * s.abs().max(1.0);
        let (fp, fm) = (self.rhs(s + e, phi), self.rhs(s - e, phi));
        let mut ds = [0.0; 6];
        for i in 0..6 {
            ds[i] = (fp[i] - fm[i]) / (2.0 * e);
        }
        (m, ds)
    }
}

/// What one compound integration through the wall gives.
#[derive(Debug, Clone, Copy)]
pub struct CompoundEnd {
    /// `det(R S) / |phi|` at the end face (unsigned convention: its sign on the stable side is
    /// whatever it is at alpha -> 0).
    pub value: f64,
    /// Sign changes of `det U` inside the wall (poles of the impedance); with `stop_at_pole`,
    /// the integration ends at the first.
    pub poles: u32,
    pub steps: u32,
    /// det U stayed above the noise from its first resolved value to the end face, so no sign
    /// change can have been missed (in the plain variables of a stiff layer det U can sink below
    /// the noise, with a pole in it: exponential tensile clamped Ro/Ri = 10, m = 6, alpha = 40
    /// at tolerance 1e-8).
    pub poles_resolved: bool,
    /// The sign of det U where it was first resolved (from a free face: +1). From a clamped face
    /// det U starts at 0; a thin clamped sub-annulus is stable at any alpha, so this sign is the
    /// one at alpha -> 0 unless a pole was crossed before det U was resolved (the same case).
    pub first_sign: f64,
}

/// det(R S) of the plane with Plücker coordinates `phi` in the variables (U, T = R S + S U).
///
/// Where det U = phi_12 is resolved, through `phi_12 (Z~ - S)` (Z~ = T U^{-1}, entries from the
/// minors): each entry loses only the digits of |S| over |Z|, as in the Riccati method. The
/// expansion linear in phi, exact but with terms of size |S|^2 that cancel near a threshold,
/// is used only close to a pole at the end face.
fn traction_determinant(phi: &[f64; 6], sh: &[f64; 3]) -> f64 {
    let (s11, s12, s22) = (sh[0], sh[1], sh[2]);
    let [p01, p02, p03, p12, p13, p23] = *phi;
    let scale = phi.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    if p01.abs() > 1e-3 * scale {
        // phi_12 Z~ = [[-phi_14... ]]: with U = I the minors are Z~_12 = phi_13, Z~_22 = phi_14,
        // Z~_11 = -phi_23, Z~_21 = -phi_24 (0-based: p02, p03, -p12, -p13), all over phi_12.
        let a = -p12 - s11 * p01;
        let b = p03 - s22 * p01;
        let c = p02 - s12 * p01;
        let e = -p13 - s12 * p01;
        (a * b - c * e) / p01
    } else {
        p23 + s12 * p02 + s22 * p12 - s11 * p03 + (s11 * s22 - s12 * s12) * p01 - s12 * p13
    }
}

/// `det(R S) / |phi|` at the end face (unsigned convention), or None if the integration failed.
pub fn compound_end(problem: &StabilityProblem, alpha: f64, rtol: f64) -> Option<f64> {
    compound_integrate(problem, alpha, rtol, false).map(|e| e.value)
}

/// The compound integration through the wall at `alpha` (signed); None if it did not finish.
pub fn compound_integrate(
    problem: &StabilityProblem,
    alpha: f64,
    rtol: f64,
    stop_at_pole: bool,
) -> Option<CompoundEnd> {
    compound_integrate_in(problem, alpha, rtol, stop_at_pole, true)
}

/// The compound integration in the balanced or the plain shifted variables ([`balance`]).
pub fn compound_integrate_in(
    problem: &StabilityProblem,
    alpha: f64,
    rtol: f64,
    stop_at_pole: bool,
    balanced: bool,
) -> Option<CompoundEnd> {
    let (s0, s1, clamped_start) = problem.integration_span();
    let span = s1 - s0;
    let dir = span.signum();
    let shifted = problem.needs_shift(alpha);
    let mut phi = plucker(&start_basis(
        problem,
        alpha,
        s0,
        shifted,
        clamped_start,
        balanced,
    ));
    // A thin crossing of the principal stresses is integrated in u = s - s_c (`crossing.rs`).
    let crossing = shifted.then(|| problem.stress_crossing(alpha)).flatten();
    let origin = crossing.map_or(0.0, |c| c.s);
    let (s0, s1) = (s0 - origin, s1 - origin);
    let sys = CompoundRhs {
        problem,
        alpha,
        shifted,
        dir,
        balanced,
        crossing,
    };
    let tol = Tolerance::uniform(rtol, rtol);
    let mut s = s0;
    let mut dphi = sys.rhs(s, &phi);
    let mut h = dir * initial_step(&phi, &dphi, tol, span).min(0.05 * span.abs());
    let hmax_explicit = 0.5 / (1.0 + problem.m as f64).sqrt();
    let hmax_implicit = 0.05 * span.abs();
    let mut steps = 0u32;
    let mut poles = PoleCount::new(clamped_start, rtol);
    let mut implicit = false;
    while (s1 - s) * dir > 1e-14 * span.abs() {
        steps += 1;
        if steps > 400_000 {
            return None;
        }
        let (_, rho) = sys.matrix(s);
        implicit = use_implicit(implicit, rho, h);
        let hmax = if implicit {
            hmax_implicit
        } else {
            hmax_explicit
        };
        h = clamp_step(h, hmax, s, s1, dir);
        let st = if implicit {
            rodas_step(
                &sys,
                s,
                &phi,
                &dphi,
                h,
                super::rosenbrock::implicit_tol(tol),
            )
        } else {
            dop853_step(&sys, s, &phi, &dphi, h, tol)
        };
        if st.err <= 1.0 {
            s += h;
            // The system is linear and homogeneous: rescaling the state is exact.
            let norm = st.y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !(norm.is_finite() && norm > 0.0) {
                return None;
            }
            for i in 0..6 {
                phi[i] = st.y[i] / norm;
                dphi[i] = st.dy[i] / norm;
            }
            if poles.crossed(phi[0]) && stop_at_pole {
                return Some(CompoundEnd {
                    value: f64::NAN,
                    poles: poles.count,
                    steps,
                    poles_resolved: poles.resolved,
                    first_sign: poles.first,
                });
            }
        }
        h = if implicit {
            rodas_next(h, st.err)
        } else {
            next_step(h, st.err)
        };
    }
    Some(CompoundEnd {
        value: end_value(problem, alpha, s1 + origin, shifted, &phi, balanced),
        poles: poles.count,
        steps,
        poles_resolved: poles.resolved,
        first_sign: poles.first,
    })
}

/// The integration tolerances of a certified verdict ([`certify`]): coarse, and ten times finer.
pub const VERDICT_RTOL: [f64; 2] = [1e-6, 1e-7];

/// The largest relative change of the end value between the two tolerances of a certified
/// verdict.
pub const VERDICT_SPREAD: f64 = 1e-4;

/// The stability of the tube at one amplitude, decided by two integrations at the tolerances
/// [`VERDICT_RTOL`] that agree: the same pole count and end values within [`VERDICT_SPREAD`]
/// (relative) of each other. Where the wall is too stiff for the tolerance a search asks for
/// (the integrators' steps run out), the sign of a margin far from zero is still decided: its
/// change between the two tolerances bounds the integration error, and it must be 1e4 times
/// smaller than the margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// No pole in the wall and the margin on the stable side.
    pub stable: bool,
    /// The end value at the finer tolerance, signed so that it is positive on the stable side.
    pub margin: f64,
    pub poles: u32,
    /// |change of the end value between the two tolerances| / |margin|.
    pub spread: f64,
}

/// The certified verdict of [`Verdict`] from `eval(rtol)` = (margin, poles) (margin positive on
/// the stable side; None: the integration did not finish). None when either integration fails
/// or they disagree.
pub fn certify(eval: impl Fn(f64) -> Option<(f64, u32)>) -> Option<Verdict> {
    let (coarse, p1) = eval(VERDICT_RTOL[0])?;
    let (fine, p2) = eval(VERDICT_RTOL[1])?;
    let spread = (fine - coarse).abs() / fine.abs();
    // (false for a NaN spread, too)
    let agree = p1 == p2 && spread <= VERDICT_SPREAD && coarse.is_finite();
    if !agree {
        return None;
    }
    Some(Verdict {
        stable: p2 == 0 && fine > 0.0,
        margin: fine,
        poles: p2,
        spread,
    })
}

impl CompoundEnd {
    /// Unstable, counted against the integration `reference` at alpha -> 0 in the same
    /// variables: a pole ([`poles_against`]) or the end value past zero.
    pub fn unstable_against(&self, reference: &CompoundEnd) -> bool {
        poles_against(self, reference) > 0 || self.value * reference.value.signum() < 0.0
    }
}

/// The poles of `end` counted against the integration `reference` at alpha -> 0 in the same
/// variables: a first resolved sign of det U other than the reference's is a pole crossed before
/// det U was resolved ([`CompoundEnd::first_sign`]).
fn poles_against(end: &CompoundEnd, reference: &CompoundEnd) -> u32 {
    end.poles + u32::from(end.first_sign * reference.first_sign < 0.0)
}

/// The compound method's certified verdict ([`Verdict`]) at `alpha` (signed), in the plain
/// shifted variables (which step at the coefficients' scale through layers of huge tensile hoop
/// stress, [`balance`]) or, if they do not finish, the balanced ones. The sign of the stable side
/// is that of the end value at |alpha| = 1e-9 in the same variables. None: undecided (also where
/// no pole was counted but det U sank below the noise, [`CompoundEnd::poles_resolved`]).
pub fn compound_verdict(problem: &StabilityProblem, alpha: f64) -> Option<Verdict> {
    let tiny = problem.sign.factor() * 1e-9;
    [false, true].into_iter().find_map(|balanced| {
        certify(|rtol| {
            let reference = compound_integrate_in(problem, tiny, rtol, false, balanced)?;
            let end = compound_integrate_in(problem, alpha, rtol, false, balanced)?;
            let poles = poles_against(&end, &reference);
            // No pole counted where det U sank below the noise: undecided.
            (poles > 0 || end.poles_resolved)
                .then_some((end.value * reference.value.signum(), poles))
        })
    })
}

/// The tolerance of the end functional in [`compound_confirm`]'s bracket.
pub const CONFIRM_RTOL: f64 = 1e-12;

/// The relative half-width of [`compound_confirm`]'s bracket around a threshold.
pub const CONFIRM_BRACKET: f64 = 1e-8;

/// How the compound method confirmed a threshold search's answer ([`compound_confirm`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Confirmation {
    /// The end functional at [`CONFIRM_RTOL`] is on the stable side, with no pole, at
    /// a (1 - [`CONFIRM_BRACKET`]) and unstable at a (1 + [`CONFIRM_BRACKET`]): the compound
    /// root lies within 1e-8 of the threshold a.
    Bracketed,
    /// Certified verdicts ([`Verdict`]) say stable, with no pole, at the bound and at every tenth
    /// of it down to the natural scale (Biot's amplitude at the most compressed radius): `rungs`
    /// of them.
    NoneBelowBound { rungs: u32 },
}

/// The compound method's check of a search's answer (a threshold |alpha| = a, or none below
/// `bound`) without a search of its own: for walls too stiff for the compound search at the
/// search's tolerance (its step budget runs out in the outer layer of huge hoop tension of
/// exponential tensile walls). Each integration is in the plain shifted variables, else the
/// balanced ones ([`balance`]). Err: the answer is contradicted, or the compound method cannot
/// decide (the message says which).
pub fn compound_confirm(
    problem: &StabilityProblem,
    answer: Option<f64>,
    bound: f64,
) -> Result<Confirmation, String> {
    let sign = problem.sign.factor();
    match answer {
        Some(a) => {
            let ends = [false, true].into_iter().find_map(|balanced| {
                let c = |x: f64| {
                    compound_integrate_in(problem, sign * x, CONFIRM_RTOL, false, balanced)
                };
                let below = c(a * (1.0 - CONFIRM_BRACKET))?;
                // Its pole count must be certain (in the plain variables det U often sinks below
                // the noise, e.g. from a free face, whose U = I is tiny beside T = S): else the
                // balanced variables.
                if below.poles == 0 && !below.poles_resolved {
                    return None;
                }
                Some((c(1e-9)?, below, c(a * (1.0 + CONFIRM_BRACKET))?))
            });
            let (reference, below, above) =
                ends.ok_or("the compound integrations did not finish (too stiff)")?;
            check_bracket(a, &reference, &below, &above, true)?;
            Ok(Confirmation::Bracketed)
        }
        None => {
            let floor = problem.initial_guess().unwrap_or(1.0).min(bound);
            let (mut a, mut rungs) = (bound, 0);
            while a >= floor {
                match compound_verdict(problem, sign * a) {
                    Some(v) if v.stable => rungs += 1,
                    Some(v) => return Err(format!("unstable at |alpha| = {a}: {v:?}")),
                    None => return Err(format!("undecided at |alpha| = {a}")),
                }
                a /= 10.0;
            }
            Ok(Confirmation::NoneBelowBound { rungs })
        }
    }
}

/// Whether the ends `below` and `above` of a bracket around the threshold `a` are stable (no
/// pole counted against the integration `reference` at alpha -> 0, end value on its side; its
/// pole count certain if `resolved`) and unstable (a pole, or the end value past zero).
fn check_bracket(
    a: f64,
    reference: &CompoundEnd,
    below: &CompoundEnd,
    above: &CompoundEnd,
    resolved: bool,
) -> Result<(), String> {
    let sign = reference.value.signum();
    let below_poles = poles_against(below, reference);
    if !(below_poles == 0 && (below.poles_resolved || !resolved) && below.value * sign > 0.0) {
        return Err(format!("unstable below the threshold {a}: {below:?}"));
    }
    if !above.unstable_against(reference) {
        return Err(format!("stable above the threshold {a}: {above:?}"));
    }
    Ok(())
}

/// The compound method's bracket of a threshold |alpha| = `a` in the plain shifted variables,
/// at every tolerance of `rtols`: stable at a (1 - `bracket`), unstable at a (1 + `bracket`),
/// poles counted against |alpha| = 1e-9 at the same tolerance. For walls where the balanced
/// variables do not finish (their step budget) and the plain ones do not resolve det U all
/// through the wall, so that no single integration's pole count is certain
/// ([`CompoundEnd::poles_resolved`]; exponential tensile clamped Ro/Ri = 20, m = 9, 10): the
/// same verdicts at every tolerance are asked for instead. Err says which end failed, and where.
pub fn compound_bracket(
    problem: &StabilityProblem,
    a: f64,
    bracket: f64,
    rtols: &[f64],
) -> Result<(), String> {
    let sign = problem.sign.factor();
    for &rtol in rtols {
        let c = |x: f64| {
            compound_integrate_in(problem, sign * x, rtol, false, false).ok_or_else(|| {
                format!(
                    "the plain compound integration did not finish at |alpha| = {x}, rtol {rtol:e}"
                )
            })
        };
        let (reference, below, above) =
            (c(1e-9)?, c(a * (1.0 - bracket))?, c(a * (1.0 + bracket))?);
        check_bracket(a, &reference, &below, &above, false)
            .map_err(|e| format!("rtol {rtol:e}: {e}"))?;
    }
    Ok(())
}

/// The sign changes of det U = phi_0 along the wall (the poles of the impedance Z), counted
/// where det U is resolved above the integration's noise (|phi_0| > 1e3 rtol). From a clamped
/// face det U starts at 0, with no sign yet; from a free face it starts positive.
pub(super) struct PoleCount {
    sign: f64,
    noise: f64,
    pub count: u32,
    /// No point below the noise since the first resolved one.
    pub resolved: bool,
    /// The first resolved sign.
    pub first: f64,
}

impl PoleCount {
    pub(super) fn new(clamped_start: bool, rtol: f64) -> Self {
        PoleCount {
            sign: if clamped_start { 0.0 } else { 1.0 },
            noise: 1e3 * rtol,
            count: 0,
            resolved: true,
            first: if clamped_start { 0.0 } else { 1.0 },
        }
    }

    /// Records det U at the next accepted point; true when it has just changed sign.
    pub(super) fn crossed(&mut self, det_u: f64) -> bool {
        if det_u.abs() <= self.noise {
            self.resolved &= self.sign == 0.0;
            return false;
        }
        let sign = det_u.signum();
        if self.first == 0.0 {
            self.first = sign;
        }
        let crossed = self.sign != 0.0 && sign != self.sign;
        self.count += u32::from(crossed);
        self.sign = sign;
        crossed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compound_matrix_matches_the_definition() {
        let n = [
            [0.3, -1.2, 0.0, 0.5],
            [2.0, 0.1, 0.7, -0.4],
            [1.1, 0.9, -0.3, -2.0],
            [0.2, -0.6, 1.2, -0.1],
        ];
        let m = compound_matrix(&n);
        // Two columns x, y; phi = x ^ y; phi' for x' = N x, y' = N y.
        let x = [0.4, -1.0, 0.3, 2.0];
        let y = [1.5, 0.2, -0.7, 0.1];
        let nx: Vec<f64> = (0..4)
            .map(|i| (0..4).map(|k| n[i][k] * x[k]).sum())
            .collect();
        let ny: Vec<f64> = (0..4)
            .map(|i| (0..4).map(|k| n[i][k] * y[k]).sum())
            .collect();
        let phi: Vec<f64> = PAIRS
            .iter()
            .map(|&(i, j)| x[i] * y[j] - x[j] * y[i])
            .collect();
        for (idx, &(i, j)) in PAIRS.iter().enumerate() {
            let exact = nx[i] * y[j] - nx[j] * y[i] + x[i] * ny[j] - x[j] * ny[i];
            let got: f64 = (0..6).map(|k| m[idx][k] * phi[k]).sum();
            assert!((exact - got).abs() < 1e-12, "{i}{j}: {exact} vs {got}");
        }
    }

    #[test]
    fn dominant_exponents_of_a_known_hamiltonian() {
        // N = diag(G, -G^T) with G = diag(3, 0.5): exponents +-3, +-0.5.
        let n = [
            [3.0, 0.0, 0.0, 0.0],
            [0.0, 0.5, 0.0, 0.0],
            [0.0, 0.0, -3.0, 0.0],
            [0.0, 0.0, 0.0, -0.5],
        ];
        let (c, modulus) = dominant_exponents(&n);
        assert!(
            (c - 3.5).abs() < 1e-12 && (3.0..3.5).contains(&modulus),
            "{c} {modulus}"
        );
        // Exponents +-(1 +- 2i): lambda^2 = -3 +- 4i, p = 6, q = 25; the growing pair sums to 2.
        let n = [
            [1.0, 2.0, 0.0, 0.0],
            [-2.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, -1.0, 2.0],
            [0.0, 0.0, -2.0, -1.0],
        ];
        let (c, modulus) = dominant_exponents(&n);
        assert!(
            (c - 2.0).abs() < 1e-12 && modulus >= 5f64.sqrt() - 1e-12,
            "{c} {modulus}"
        );
    }

    #[test]
    fn plain_and_balanced_variables_give_the_same_verdict() {
        // det(R S) is recovered exactly in either variables and |phi| > 0: the end functionals
        // differ by a positive factor, so their signs and pole counts agree, either side of the
        // threshold (exponential tensile Ro/Ri = 10, m = 6, where the wall needs the shift;
        // clamped: alpha_c = 8.17).
        use crate::model::{Potential, Tube};
        use crate::stability::{Faces, Sign};
        for faces in [Faces::Free, Faces::Clamped] {
            let p = StabilityProblem::new(
                Potential::Exponential,
                Tube::with_ratio(10.0).unwrap(),
                Sign::Tensile,
                faces,
                6,
            )
            .unwrap();
            let mut signs = Vec::new();
            let mut differ = 0;
            let rb = compound_integrate_in(&p, 1e-9, 1e-8, false, true).unwrap();
            let rq = compound_integrate_in(&p, 1e-9, 1e-8, false, false).unwrap();
            for alpha in [1e-9, 2.0, 12.0, 40.0] {
                let b = compound_integrate_in(&p, alpha, 1e-8, false, true).unwrap();
                let q = compound_integrate_in(&p, alpha, 1e-8, false, false).unwrap();
                // Counted against alpha -> 0 (a pole crossed before det U is resolved, as in the
                // plain variables of the clamped m = 6 at alpha = 40 at this tolerance, flips its
                // first sign), or the count says it may have missed one.
                assert!(
                    poles_against(&b, &rb) == poles_against(&q, &rq) || !q.poles_resolved,
                    "{faces:?} {alpha}: {b:?} {q:?}"
                );
                assert_eq!(
                    b.value.signum(),
                    q.value.signum(),
                    "{faces:?} {alpha}: {b:?} {q:?}"
                );
                signs.push((b.value.signum(), b.poles));
                differ += usize::from((b.value - q.value).abs() > 1e-6 * b.value.abs());
            }
            // The two variables do differ (the wall needs the shift, so the balance is not 1).
            assert!(p.needs_shift(10.0) && differ >= 2, "{faces:?}: {differ}");
            // The range crosses the threshold: the check is not of one side only.
            assert!(signs.iter().any(|s| *s != signs[0]), "{faces:?}: {signs:?}");
        }
    }

    #[test]
    fn a_verdict_needs_two_tolerances_that_agree() {
        let ok = certify(|rtol| Some((2.0 + rtol, 0))).unwrap();
        assert!(ok.stable && ok.spread < 1e-6);
        assert!(!certify(|rtol| Some((-1.0 - rtol, 0))).unwrap().stable);
        assert!(!certify(|_| Some((1.0, 1))).unwrap().stable);
        // Values that move by more than VERDICT_SPREAD, pole counts that differ, an integration
        // that does not finish: undecided.
        assert_eq!(certify(|rtol| Some((1.0 + 1e3 * rtol, 0))), None);
        assert_eq!(certify(|rtol| Some((1.0, u32::from(rtol < 5e-7)))), None);
        assert_eq!(certify(|rtol| (rtol > 5e-7).then_some((1.0, 0))), None);
    }

    #[test]
    fn traction_determinant_vanishes_on_a_traction_free_plane() {
        // The plane U = I, R S = 0 has T = S: det(R S) = 0 for any S.
        let sh = [0.7, -1.3, 2.2];
        let phi = plucker(&[[1.0, 0.0], [0.0, 1.0], [sh[0], sh[1]], [sh[1], sh[2]]]);
        assert!(traction_determinant(&phi, &sh).abs() < 1e-14);
        // U = 0, T = I: det(R S) = det(T - S U) = 1.
        assert!((traction_determinant(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0], &sh) - 1.0).abs() < 1e-14);
    }
}
