//! The thin layer where the principal residual stresses cross (issue 10, thick walls).
//!
//! Where `x = tau_RR - tau_TT` changes sign, the incremental moduli turn on the scale of mu in
//! x (`d_rr = (x + sqrt(x^2 + 4 mu^2))/2` goes from `mu^2/|x|` to `x`; physics.md §1), so in s
//! = ln R the layer is `mu / |dx/ds|` thin. In exponential tensile walls at Ro/Ri = 20 the
//! stresses there are ~3e6 alpha mu, and at alpha ~ 100 the layer is ~1e-10 thin in s, a few
//! 1e5 spacings of the doubles near s = 2.9457: the blocks, evaluated at the double nearest to
//! s, then step by ~1e-5 of their sharp part from one double to the next, and an integrator
//! asked for 1e-12 shrinks its steps below that spacing and stalls there (77 602 consecutive
//! steps that do not advance s, exponential tensile clamped Ro/Ri = 20, m = 7).
//!
//! The remedy: the integrators run in `u = s - s_c`, s_c the crossing, which is exact near it,
//! and there x is taken from its Taylor polynomial in u (`x' = -x - R f''` at s_c, the higher
//! derivatives by differences of x'), which is smooth at any resolution; the smooth rest of the
//! stress (tau_RR + tau_TT, the rates) comes from the potential at s_c + u as before. The
//! polynomial is used within a window where its truncation error is below the rounding step of
//! the direct x, and blended into the direct value over the next window's width.

use super::{StabilityProblem, StrohBlocks};
use crate::model::LocalStress;

/// A crossing of the principal residual stresses, thin at this alpha (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressCrossing {
    /// s = ln R of the crossing: the origin of u.
    pub s: f64,
    /// x, dx/ds, d2x/ds2, d3x/ds3 at s.
    x: [f64; 4],
    /// Half-width (in u) of the window where x is the Taylor polynomial.
    pub window: f64,
}

/// The crossing layer is treated where the Taylor window reaches this many mu in x each side:
/// the turns of d_rr (|x| ~ mu) and of the shift's weight (|x| ~ 6 mu) then lie inside it.
const THIN_LAYER_REACH: f64 = 100.0;

/// RESTUBE_NO_CROSSING (diagnostic): integrate in s throughout, as before the layer was
/// resolved (read once).
static NO_CROSSING: std::sync::LazyLock<bool> =
    std::sync::LazyLock::new(|| std::env::var_os("RESTUBE_NO_CROSSING").is_some());

/// Radii sampled for sign changes of x.
const SAMPLES: usize = 256;

impl StressCrossing {
    /// x at `u` (from s), given its direct value there: the Taylor polynomial inside the window,
    /// blended (C^2) into `direct` over the next window's width, `direct` beyond.
    #[inline]
    pub fn difference(&self, u: f64, direct: f64) -> f64 {
        let q = u.abs() / self.window;
        if q >= 2.0 {
            return direct;
        }
        let [x0, x1, x2, x3] = self.x;
        let taylor = x0 + u * (x1 + u * (0.5 * x2 + u * x3 / 6.0));
        if q <= 1.0 {
            return taylor;
        }
        let t = q - 1.0;
        let beta = t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
        taylor + beta * (direct - taylor)
    }
}

impl StabilityProblem {
    /// x = tau_RR - tau_TT and dx/ds at s (d tau_RR/ds = -x, d tau_TT/ds = R f'').
    fn difference_and_rate(&self, alpha: f64, s: f64) -> (f64, f64) {
        let r = s.exp();
        let pv = self.potential.eval(&self.tube, alpha, r);
        let x = pv.f / r - pv.df;
        (x, -x - r * pv.ddf)
    }

    /// The zero of x in [lo, hi] (x(lo) = `x_lo`, of the other sign at hi) to the spacing of the
    /// doubles, and dx/ds there: Newton's steps (dx/ds is at hand), bisection where a step
    /// would leave the bracket.
    fn root_of_difference(
        &self,
        alpha: f64,
        (mut lo, x_lo): (f64, f64),
        mut hi: f64,
    ) -> (f64, f64) {
        let mut s = 0.5 * (lo + hi);
        for _ in 0..100 {
            let (x, rate) = self.difference_and_rate(alpha, s);
            if x == 0.0 {
                return (s, rate);
            }
            if (x > 0.0) == (x_lo > 0.0) {
                lo = s;
            } else {
                hi = s;
            }
            let newton = s - x / rate;
            let next = if newton.is_finite() && newton > lo.min(hi) && newton < lo.max(hi) {
                newton
            } else {
                0.5 * (lo + hi)
            };
            if (next - s).abs() <= 2.0 * f64::EPSILON * s.abs().max(1.0) {
                return (next, self.difference_and_rate(alpha, next).1);
            }
            s = next;
        }
        (s, self.difference_and_rate(alpha, s).1)
    }

    /// The steepest crossing of the principal stresses inside the wall at amplitude `alpha`, if
    /// it is thin enough to need [`StressCrossing`] (its Taylor window reaches
    /// `THIN_LAYER_REACH` mu in x); None otherwise (then u = s and nothing changes).
    pub fn stress_crossing(&self, alpha: f64) -> Option<StressCrossing> {
        if *NO_CROSSING {
            return None;
        }
        let (s_in, s_out) = (self.tube.r_inner.ln(), self.tube.r_outer.ln());
        let at = |k: usize| s_in + (s_out - s_in) * k as f64 / SAMPLES as f64;
        let x_at = |s: f64| self.difference_and_rate(alpha, s).0;
        let mut best: Option<(f64, f64)> = None;
        let mut prev = (at(0), x_at(at(0)));
        for k in 1..=SAMPLES {
            let s = at(k);
            let x = x_at(s);
            if prev.1 * x < 0.0 && prev.1.is_finite() && x.is_finite() {
                let (s_c, rate) = self.root_of_difference(alpha, (prev.0, prev.1), s);
                if best.is_none_or(|(_, r)| rate.abs() > r.abs()) {
                    best = Some((s_c, rate));
                }
            }
            prev = (s, x);
        }
        let (s_c, _) = best?;
        // s_c is the crossing to within a spacing or two of the doubles; x there is noise.
        let (x0, x1) = self.difference_and_rate(alpha, s_c);
        let e = 1e-4 * s_c.abs().max(1.0);
        let (_, xp) = self.difference_and_rate(alpha, s_c + e);
        let (_, xm) = self.difference_and_rate(alpha, s_c - e);
        let (x2, x3) = ((xp - xm) / (2.0 * e), (xp - 2.0 * x1 + xm) / (e * e));
        // Truncation |x'''| u^3 / 6 equal to the rounding step of the direct x, |x'| ulp(s)/2.
        let ulp = s_c.abs().max(f64::MIN_POSITIVE) * f64::EPSILON;
        let window = (3.0 * x1.abs() * ulp / x3.abs().max(f64::MIN_POSITIVE))
            .cbrt()
            .min(1e-3 * (s_out - s_in));
        let reach = x1.abs() * window;
        (reach.is_finite() && reach >= THIN_LAYER_REACH * self.tube.mu).then_some(StressCrossing {
            s: s_c,
            x: [x0, x1, x2, x3],
            window,
        })
    }

    /// The local stress and its rates (as `StabilityProblem::local`) at s = `origin + u`, origin
    /// the crossing's s (or 0 without one), x taken from the crossing's Taylor polynomial near it.
    #[inline]
    fn local_near(
        &self,
        alpha: f64,
        crossing: Option<&StressCrossing>,
        u: f64,
    ) -> (LocalStress, f64, f64) {
        let Some(c) = crossing else {
            return self.local(alpha, u);
        };
        let local = self.local(alpha, c.s + u);
        if u.abs() >= 2.0 * c.window {
            return local;
        }
        let (st, _, db) = local;
        let x = c.difference(u, st.x);
        let st = LocalStress::from_sum_difference(st.tau_rr + st.tau_tt, x, self.tube.mu);
        (st, -x, db)
    }

    /// [`StabilityProblem::stroh_shifted`] at s = `origin + u` (see [`Self::local_near`]).
    #[inline]
    pub fn stroh_shifted_near(
        &self,
        alpha: f64,
        crossing: Option<&StressCrossing>,
        u: f64,
        shifted: bool,
    ) -> (StrohBlocks, [f64; 3]) {
        let (g, shift, _) = self.stroh_shifted_and_rate_near(alpha, crossing, u, shifted);
        (g, shift)
    }

    /// The shifted blocks, S and dS/ds at s = `origin + u` from one evaluation of the stress
    /// (see [`Self::local_near`]).
    #[inline]
    pub fn stroh_shifted_and_rate_near(
        &self,
        alpha: f64,
        crossing: Option<&StressCrossing>,
        u: f64,
        shifted: bool,
    ) -> (StrohBlocks, [f64; 3], [f64; 3]) {
        self.shifted_blocks_of(self.local_near(alpha, crossing, u), shifted)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Potential, Tube};
    use crate::stability::{Faces, Sign};

    fn wall(ratio: f64, m: u32) -> StabilityProblem {
        StabilityProblem::new(
            Potential::Exponential,
            Tube::with_ratio(ratio).unwrap(),
            Sign::Tensile,
            Faces::Clamped,
            m,
        )
        .unwrap()
    }

    /// The crossing is where tau_RR is extremal (d tau_RR/ds = -x), and it is thin only where the
    /// stresses are large: exponential tensile Ro/Ri = 20 at alpha = 100, not at alpha = 1e-4 nor
    /// in a Ro/Ri = 2 wall.
    #[test]
    fn the_crossing_is_found_where_it_is_thin() {
        let p = wall(20.0, 7);
        let c = p.stress_crossing(100.0).expect("a thin crossing");
        let (x, rate) = p.difference_and_rate(100.0, c.s);
        assert!(
            x.abs() <= 2.0 * rate.abs() * c.s * f64::EPSILON,
            "{x} {rate}"
        );
        // tau_RR = f/R is extremal there: f/R at s_c is beyond its values 1e-3 either side.
        let tau_rr = |s: f64| {
            let r = s.exp();
            p.potential.eval(&p.tube, 100.0, r).f / r
        };
        assert!(tau_rr(c.s) < tau_rr(c.s - 1e-3) && tau_rr(c.s) < tau_rr(c.s + 1e-3));
        assert!((c.s - 19.02f64.ln()).abs() < 1e-2, "{}", c.s.exp());
        assert!(p.stress_crossing(1e-4).is_none());
        assert!(wall(2.0, 7).stress_crossing(1.0).is_none());
    }

    /// The Taylor polynomial agrees with the potential's own x where both are accurate (at the
    /// window's edge, where u is many spacings of the doubles), and is smooth where the direct
    /// value steps from one double to the next.
    #[test]
    fn the_taylor_difference_matches_the_potential_and_is_smooth() {
        let p = wall(20.0, 7);
        let alpha = 116.0;
        let c = p.stress_crossing(alpha).unwrap();
        for k in [-1.0, -0.5, 0.5, 1.0] {
            let u = k * c.window;
            let direct = p.difference_and_rate(alpha, c.s + u).0;
            let taylor = c.difference(u, f64::NAN);
            // Within the rounding step of the direct value, |x'| ulp(s), and a little truncation.
            let tol = 4.0 * c.x[1].abs() * c.s * f64::EPSILON;
            assert!(
                (taylor - direct).abs() < tol,
                "u = {u:e}: {taylor} vs {direct} ({tol:e})"
            );
        }
        // Second differences at a spacing 1e3 times below the doubles' near s_c: smooth.
        let h = 1e-3 * c.s * f64::EPSILON;
        for k in [-3.0, 0.0, 7.0] {
            let u = k * 1e3 * h;
            let f = |u: f64| c.difference(u, f64::NAN);
            let second = f(u + h) - 2.0 * f(u) + f(u - h);
            assert!(
                second.abs() < 1e-9 * (f(u + h) - f(u)).abs().max(1e-300),
                "{second:e}"
            );
        }
    }
}
