//! The residual stress and the Gower et al. coefficient Psi1 at one radius (physics.md §1).

use super::PotentialValues;

/// Everything the incremental problem and the FE need at one point of the wall.
///
/// `d_rr = tau_RR + 2 Psi1` and `d_tt = tau_TT + 2 Psi1` are the eigenvalues of
/// `A = tau + 2 Psi1 I` (the matrix in `W = 1/2 tr(A C) - mu`); `det A = d_rr d_tt = mu^2`, both
/// positive, and `d_rr = (f + 2 R Psi1)/R` is the denominator of the Stroh matrix (never zero).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalStress {
    pub tau_rr: f64,
    pub tau_tt: f64,
    /// x = tau_RR - tau_TT, which the sharp parts of the incremental moduli depend on. It is
    /// `tau_rr - tau_tt` rounded, except where it is given finer than the stresses' own
    /// rounding ([`LocalStress::from_sum_difference`]: the thin layer where the principal
    /// stresses cross, `stability::crossing`).
    pub x: f64,
    pub psi1: f64,
    pub d_rr: f64,
    pub d_tt: f64,
}

/// The residual stresses through the wall at `points` equally spaced radii, normalised by
/// alpha mu: `(R, tau_RR / (alpha mu), tau_TT / (alpha mu))` with tau_RR = f/R, tau_TT = f'
/// (linear in alpha, so the normalised profile is alpha's for any alpha != 0).
pub fn stress_profile(
    potential: &super::Potential,
    tube: &super::Tube,
    alpha: f64,
    points: usize,
) -> Vec<(f64, f64, f64)> {
    let n = points.max(2);
    let scale = alpha * tube.mu;
    (0..n)
        .map(|i| {
            let r = tube.r_inner + (tube.r_outer - tube.r_inner) * i as f64 / (n - 1) as f64;
            let v = potential.eval(tube, alpha, r);
            (r, v.f / r / scale, v.df / scale)
        })
        .collect()
}

impl LocalStress {
    /// From the potential at radius `r` (tau_RR = f/R, tau_TT = f').
    #[inline]
    pub fn from_potential(p: PotentialValues, r: f64, mu: f64) -> Self {
        Self::from_stress(p.f / r, p.df, mu)
    }

    /// From the principal residual stresses, without cancellation at any size of tau:
    /// `Psi1 = 1/4 (sqrt(x^2 + 4 mu^2) - (a + b))`, `x = a - b` (the root of
    /// `det(tau + 2 Psi1 I) = mu^2`; the paper's printed form is a misprint, physics.md §1).
    #[inline]
    pub fn from_stress(tau_rr: f64, tau_tt: f64, mu: f64) -> Self {
        Self::with_difference(tau_rr, tau_tt, tau_rr - tau_tt, mu)
    }

    /// From the sum `tau_RR + tau_TT` and the difference `x = tau_RR - tau_TT`, the difference
    /// kept as given: where the stresses are huge and nearly equal, x known to a precision finer
    /// than the rounding of either stress.
    #[inline]
    pub fn from_sum_difference(sum: f64, x: f64, mu: f64) -> Self {
        Self::with_difference(0.5 * (sum + x), 0.5 * (sum - x), x, mu)
    }

    #[inline]
    fn with_difference(tau_rr: f64, tau_tt: f64, x: f64, mu: f64) -> Self {
        let (a, b) = (tau_rr, tau_tt);
        // sqrt(x^2 + 4 mu^2); `hypot` (11 % of a thick-wall search's time) only where x^2 could
        // overflow.
        let root = if x.abs() < 1e150 {
            (x * x + 4.0 * mu * mu).sqrt()
        } else {
            x.hypot(2.0 * mu)
        };
        let sum = a + b;
        let psi1 = if sum > 0.0 {
            (mu * mu - a * b) / (root + sum)
        } else {
            0.25 * (root - sum)
        };
        // d_rr = (x + root)/2 and d_tt = (root - x)/2, each in its cancellation-free form.
        let (d_rr, d_tt) = if x >= 0.0 {
            let d = 0.5 * (x + root);
            (d, mu * mu / d)
        } else {
            let d = 0.5 * (root - x);
            (mu * mu / d, d)
        };
        LocalStress {
            tau_rr,
            tau_tt,
            x,
            psi1,
            d_rr,
            d_tt,
        }
    }
}
