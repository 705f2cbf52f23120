//! Brent's bracketing root finder (Brent 1973, "zeroin"): inverse quadratic interpolation and
//! secant steps, falling back to bisection, so it never leaves the bracket.

/// The share of |f| a step to the interpolated root may leave inside the noise window (see
/// [`brent`]).
pub const STALLED: f64 = 0.5;

/// A stalled step (see [`STALLED`]) is taken for noise only where |f| there is below this share
/// of the smaller |f| at the first bracket's ends: noise lives near the root, where f is small.
/// Where f has kept its size up to a steep drop (a pole entering just past the root) the stall
/// is curvature, and the search goes on.
pub const NOISE_SCALE: f64 = 1e-2;

/// A root of `f` in [a, b] where f(a) and f(b) have opposite signs (fa, fb given), to an
/// absolute tolerance `xtol(x)` in x, x the current best estimate (a constant for the classic
/// method; a tolerance that grows with the distance from a known point when the accuracy of f
/// itself is known to be that: `threshold.rs`). Returns the end of the final bracket nearest the
/// root.
///
/// `noise_window` (0 to disable): once the bracket is narrower than this (absolute, in x), a new
/// value outside the range of the values at the bracket's ends ends the search: f is then not
/// monotone on a bracket that narrow, i.e. noise at this scale (a smooth f with a simple root
/// is monotone on any bracket much narrower than its scale of variation), and further steps
/// would only wander among the sign changes of the noise. So does a step to the interpolated
/// root that leaves more than [`STALLED`] of |f|: on a bracket that narrow a smooth f is
/// nearly linear, and the interpolation removes nearly all of it (measured: the Riccati margin
/// at exponential tensile free Ro/Ri = 20, m = 3, whose noise of ~1e-4 is smooth enough to stay
/// monotone, kept 72 % of |f| after such a step, and Brent then spent four more evaluations
/// among its sign changes), unless |f| there is still above [`NOISE_SCALE`] of its size at the
/// first bracket's ends (the margin of exponential tensile free Ro/Ri = 5, m = 40, from the
/// wrinkling face, stays at +0.975 up to 1e-8 below its root and then falls to -17: taking that
/// for noise left the root 1.05e-8 off at accuracy 1e-12). The end of the bracket then held
/// with the smaller |f| is returned.
#[allow(clippy::too_many_arguments)] // the bracket, its values and three tolerances, all f64
pub fn brent<F: FnMut(f64) -> f64, T: Fn(f64) -> f64>(
    mut f: F,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
    xtol: T,
    noise_window: f64,
    max_iter: u32,
) -> f64 {
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let noise_scale = NOISE_SCALE * fa.abs().min(fb.abs());
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    let mut interpolated;
    for _ in 0..max_iter {
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol(b);
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * xm * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
                interpolated = true;
            } else {
                d = xm;
                e = d;
                interpolated = false;
            }
        } else {
            d = xm;
            e = d;
            interpolated = false;
        }
        let (b_old, fb_old, c_old, fc_old) = (b, fb, c, fc);
        a = b;
        fa = fb;
        // A step to the interpolated root, not a bisection nor a step of the tolerance.
        let to_root = interpolated && d.abs() > tol;
        b += if d.abs() > tol { d } else { tol.copysign(xm) };
        fb = f(b);
        if (c_old - b_old).abs() <= noise_window
            && (fb > fb_old.max(fc_old)
                || fb < fb_old.min(fc_old)
                || to_root && fb.abs() > STALLED * fb_old.abs() && fb.abs() < noise_scale)
        {
            // The bracket is now b and whichever old end has the other sign.
            let (p, fp) = if (fb > 0.0) == (fb_old > 0.0) {
                (c_old, fc_old)
            } else {
                (b_old, fb_old)
            };
            return if fp.abs() < fb.abs() { p } else { b };
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::brent;

    /// Brent on [0, 1] (at most 200 evaluations): the root and the number of evaluations.
    fn counted(f: impl Fn(f64) -> f64, xtol: &dyn Fn(f64) -> f64, window: f64) -> (f64, u32) {
        let mut n = 0u32;
        let r = brent(
            |x| {
                n += 1;
                f(x)
            },
            0.0,
            1.0,
            f(0.0),
            f(1.0),
            xtol,
            window,
            200,
        );
        (r, n)
    }

    #[test]
    fn finds_roots_of_smooth_and_kinked_functions() {
        let r = brent(|x| x * x - 2.0, 0.0, 2.0, -2.0, 2.0, |_| 1e-14, 0.0, 100);
        assert!((r - 2f64.sqrt()).abs() < 1e-13);
        let r = brent(
            |x| (x - 0.3).abs().sqrt().copysign(x - 0.3),
            0.0,
            1.0,
            -(0.3f64.sqrt()),
            0.7f64.sqrt(),
            |_| 1e-12,
            0.0,
            200,
        );
        assert!((r - 0.3).abs() < 1e-11);
    }

    /// With a noise window, a smooth function is still solved to the tolerance (it is monotone
    /// on the bracket, also where it is steep and curved: a pole just past the root), and a
    /// function that is noise near its root stops within the noise band after fewer evaluations
    /// than without the window.
    #[test]
    fn noise_window_stops_in_noise_only() {
        let mut n = 0;
        let r = brent(
            |x| {
                n += 1;
                (x - 0.3) * (1.0 + x)
            },
            0.0,
            1.0,
            -0.3,
            1.4,
            |_| 1e-13,
            1e-3,
            200,
        );
        assert!((r - 0.3).abs() < 1e-12, "{r}");
        // A pole at 0.3 + 1e-9 just past the root 0.3: steep and curved within the window.
        let r = brent(
            |x| 1.0 - 1e-9 / (0.3 + 2e-9 - x),
            0.0,
            0.3 + 1.5e-9,
            1.0 - 1e-9 / (0.3 + 2e-9),
            -1.0,
            |_| 1e-16,
            1e-3,
            200,
        );
        assert!((r - (0.3 + 1e-9)).abs() < 1e-15, "{r}");
        // Flat, then a steep drop: f ~ 1 up to 1e-12 below the root, -19 at the bracket's end.
        // Its interpolation steps stall (they keep |f| ~ 1) but f is not small there: solved to
        // the tolerance, not stopped 1e-8 off at the flat end.
        let pole = 0.3 + 1e-11;
        let steep = |x: f64| 1.0 - 1e-12 / (pole - x);
        let (lo, hi) = (0.3 - 1e-8, pole - 5e-14);
        let r = brent(steep, lo, hi, steep(lo), steep(hi), |_| 1e-17, 1e-3, 200);
        assert!((r - (pole - 1e-12)).abs() < 1e-15, "{r}");
        // A linear function plus deterministic noise of amplitude 1e-6 (a band of +-1e-6 in x).
        let noisy = |x: f64| (x - 0.3) + 1e-6 * (1e7 * x).sin();
        let (r0, n0) = counted(noisy, &|_| 1e-13, 0.0);
        let (r1, n1) = counted(noisy, &|_| 1e-13, 1e-4);
        assert!(
            (r0 - 0.3).abs() < 3e-6 && (r1 - 0.3).abs() < 3e-6,
            "{r0} {r1}"
        );
        assert!(n1 < n0, "{n1} evaluations with the window, {n0} without");
    }

    /// A tolerance that grows with the distance from a point p (f known only to that accuracy)
    /// stops earlier than the fixed one and still within it of the root.
    #[test]
    fn a_tolerance_growing_away_from_a_point_stops_within_it() {
        let (p, root) = (0.0, 0.3);
        let f = |x: f64| (x - root) * (1.0 + x * x);
        let (r0, n0) = counted(f, &|_| 1e-15, 0.0);
        let share = 1e-6;
        let (r1, n1) = counted(f, &|x: f64| (1e-15f64).max(share * (x - p).abs()), 0.0);
        assert!((r0 - root).abs() < 1e-14, "{r0}");
        assert!((r1 - root).abs() < share * root, "{r1}");
        assert!(
            n1 < n0,
            "{n1} evaluations with the growing tolerance, {n0} without"
        );
    }

    /// A smooth f that wiggles but stays monotone (slope 1 +- 0.1) is solved to the tolerance
    /// with a wide noise window: its interpolation steps never stall.
    #[test]
    fn a_smooth_monotone_wiggle_is_not_taken_for_noise() {
        let f = |x: f64| (x - 0.3) + 1e-6 * (1e5 * x).sin();
        // The root by bisection.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let root = 0.5 * (lo + hi);
        let r = brent(f, 0.0, 1.0, f(0.0), f(1.0), |_| 1e-14, 1e-3, 200);
        assert!((r - root).abs() < 1e-13, "{r} vs {root}");
    }
}
