//! RODAS, the L-stable, stiffly accurate Rosenbrock method of order 4(3) of Hairer & Wanner
//! (*Solving ODEs II*, §IV.7; coefficients of their code `rodas.f`), for small systems with an
//! analytic Jacobian.
//!
//! It takes over from DOP853 where the wall is stiff: where the residual stress is large
//! (|tau| >> mu, e.g. the exponential potential in thick walls) or m is large, the impedance
//! relaxes onto its local half-space value at a rate far above the scale on which that value
//! changes. An explicit method must then step at the relaxation scale; RODAS (one LU of
//! `1/(h gamma) - J` per step, six linear solves, no Newton iteration) steps at the scale of the
//! coefficients, independent of the stiffness.

#![allow(clippy::excessive_precision, clippy::unreadable_literal)]

use super::ode::{Step, System, Tolerance};

/// A system with its Jacobian `df/dy` and `df/ds` (analytic: the stepper relies on them).
pub trait Jacobian<const N: usize>: System<N> {
    fn jacobian(&self, s: f64, y: &[f64; N]) -> ([[f64; N]; N], [f64; N]);
}

const GAMMA: f64 = 0.25;
const C2: f64 = 0.386;
const C3: f64 = 0.21;
const C4: f64 = 0.63;
const D1: f64 = 0.25;
const D2: f64 = -0.1043;
const D3: f64 = 0.1035;
const D4: f64 = -0.3620000000000023e-01;
const A21: f64 = 0.1544e+01;
const A31: f64 = 0.9466785280815826;
const A32: f64 = 0.2557011698983284;
const A41: f64 = 0.3314825187068521e+01;
const A42: f64 = 0.2896124015972201e+01;
const A43: f64 = 0.9986419139977817;
const A51: f64 = 0.1221224509226641e+01;
const A52: f64 = 0.6019134481288629e+01;
const A53: f64 = 0.1253708332932087e+02;
const A54: f64 = -0.6878860361058950;
const C21: f64 = -0.56688e+01;
const C31: f64 = -0.2430093356833875e+01;
const C32: f64 = -0.2063599157091915;
const C41: f64 = -0.1073529058151375;
const C42: f64 = -0.9594562251023355e+01;
const C43: f64 = -0.2047028614809616e+02;
const C51: f64 = 0.7496443313967647e+01;
const C52: f64 = -0.1024680431464352e+02;
const C53: f64 = -0.3399990352819905e+02;
const C54: f64 = 0.1170890893206160e+02;
const C61: f64 = 0.8083246795921522e+01;
const C62: f64 = -0.7981132988064893e+01;
const C63: f64 = -0.3152159432874371e+02;
const C64: f64 = 0.1631930543123136e+02;
const C65: f64 = -0.6058818238834054e+01;

#[inline(always)]
fn lin<const N: usize>(y: &[f64; N], terms: &[(f64, &[f64; N])]) -> [f64; N] {
    let mut out = *y;
    for i in 0..N {
        for (c, k) in terms {
            out[i] += c * k[i];
        }
    }
    out
}

/// LU factors with partial pivoting of a small dense matrix.
struct Lu<const N: usize> {
    a: [[f64; N]; N],
    perm: [usize; N],
}

impl<const N: usize> Lu<N> {
    /// None when a pivot is zero or not finite (the matrix is singular to working precision).
    fn new(mut a: [[f64; N]; N]) -> Option<Self> {
        let mut perm = [0usize; N];
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i;
        }
        for k in 0..N {
            let p = (k..N).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
            if !(a[p][k].is_finite() && a[p][k] != 0.0) {
                return None;
            }
            a.swap(k, p);
            perm.swap(k, p);
            for i in k + 1..N {
                let l = a[i][k] / a[k][k];
                a[i][k] = l;
                for j in k + 1..N {
                    a[i][j] -= l * a[k][j];
                }
            }
        }
        Some(Lu { a, perm })
    }

    fn solve(&self, b: [f64; N]) -> [f64; N] {
        let mut x = [0.0; N];
        for i in 0..N {
            x[i] = b[self.perm[i]];
            for j in 0..i {
                x[i] -= self.a[i][j] * x[j];
            }
        }
        for i in (0..N).rev() {
            for j in i + 1..N {
                x[i] -= self.a[i][j] * x[j];
            }
            x[i] /= self.a[i][i];
        }
        x
    }
}

/// One RODAS step of size `h` from (s, y) with `dy = f(s, y)`; `err` is the scaled RMS norm of
/// the embedded order-3 estimate (the last stage). A singular iteration matrix rejects the step.
pub fn rodas_step<const N: usize, F: Jacobian<N>>(
    f: &F,
    s: f64,
    y: &[f64; N],
    dy: &[f64; N],
    h: f64,
    tol: Tolerance<N>,
) -> Step<N> {
    let fail = Step {
        y: *y,
        dy: *dy,
        err: f64::INFINITY,
    };
    let (jac, fx) = f.jacobian(s, y);
    let fac = 1.0 / (h * GAMMA);
    let mut e = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..N {
            e[i][j] = if i == j { fac - jac[i][j] } else { -jac[i][j] };
        }
    }
    let Some(lu) = Lu::new(e) else { return fail };
    let solve = |rhs: [f64; N]| -> Option<[f64; N]> {
        let out = lu.solve(rhs);
        out.iter().all(|v: &f64| v.is_finite()).then_some(out)
    };
    let hc = 1.0 / h;
    let stage = |fv: [f64; N], d: f64, terms: &[(f64, &[f64; N])]| -> Option<[f64; N]> {
        let mut rhs = fv;
        for i in 0..N {
            rhs[i] += h * d * fx[i];
            for (c, k) in terms {
                rhs[i] += c * hc * k[i];
            }
        }
        solve(rhs)
    };
    let Some(k1) = stage(*dy, D1, &[]) else {
        return fail;
    };
    let f2 = f.rhs(s + C2 * h, &lin(y, &[(A21, &k1)]));
    let Some(k2) = stage(f2, D2, &[(C21, &k1)]) else {
        return fail;
    };
    let f3 = f.rhs(s + C3 * h, &lin(y, &[(A31, &k1), (A32, &k2)]));
    let Some(k3) = stage(f3, D3, &[(C31, &k1), (C32, &k2)]) else {
        return fail;
    };
    let f4 = f.rhs(s + C4 * h, &lin(y, &[(A41, &k1), (A42, &k2), (A43, &k3)]));
    let Some(k4) = stage(f4, D4, &[(C41, &k1), (C42, &k2), (C43, &k3)]) else {
        return fail;
    };
    let y5 = lin(y, &[(A51, &k1), (A52, &k2), (A53, &k3), (A54, &k4)]);
    let f5 = f.rhs(s + h, &y5);
    let Some(k5) = stage(f5, 0.0, &[(C51, &k1), (C52, &k2), (C53, &k3), (C54, &k4)]) else {
        return fail;
    };
    let y6 = lin(&y5, &[(1.0, &k5)]);
    let f6 = f.rhs(s + h, &y6);
    let Some(k6) = stage(
        f6,
        0.0,
        &[(C61, &k1), (C62, &k2), (C63, &k3), (C64, &k4), (C65, &k5)],
    ) else {
        return fail;
    };
    let ynew = lin(&y6, &[(1.0, &k6)]);
    let mut err = 0.0;
    for i in 0..N {
        let sk = tol.atol[i] + tol.rtol * y[i].abs().max(ynew[i].abs());
        err += (k6[i] / sk).powi(2);
    }
    let err = (err / N as f64).sqrt();
    let dynew = f.rhs(s + h, &ynew);
    let ok = err.is_finite() && dynew.iter().all(|v| v.is_finite());
    Step {
        y: ynew,
        dy: dynew,
        err: if ok { err } else { f64::INFINITY },
    }
}

/// The tolerance RODAS gets for a given accuracy: its embedded order-3 estimate undershoots the
/// error of stiff stretches, so it is asked for a hundredth of it. Measured on the exponential
/// potential at Ro/Ri = 20, tensile, m = 5, accuracy 1e-10, against a 1e-12 reference: a tenth
/// left alpha_c 3.6e-7 off, a hundredth 2.5e-9 (at about 6x the time).
pub fn implicit_tol<const N: usize>(t: Tolerance<N>) -> Tolerance<N> {
    Tolerance {
        atol: t.atol.map(|a| 0.01 * a),
        rtol: 0.01 * t.rtol,
    }
}

/// Whether the next step is implicit: explicit steps are stability-limited where rho |h| reaches
/// DOP853's stability boundary (about 6 on the negative real axis), so hand over at 4 and back,
/// with some hysteresis, at 2 (rho: the local relaxation rate).
pub fn use_implicit(implicit: bool, rho: f64, h: f64) -> bool {
    if implicit {
        rho * h.abs() > 2.0
    } else {
        rho * h.abs() > 4.0
    }
}

/// The choice between explicit and implicit steps ([`use_implicit`]), with a memory of failed
/// handovers. Where the explicit steps are held at their stability limit and RODAS, at its
/// tolerance, needs steps no longer than those, each handover's first RODAS step is rejected and
/// the next explicit one succeeds: half the steps are wasted (measured: exponential tensile free
/// Ro/Ri = 20, m = 5, 1 055 of 2 825 steps rejected at rtol 1e-10). After such a failure the
/// explicit steps are held below the stability limit for a while instead (8 steps, doubled
/// after each failure in a row, at most 256) before RODAS is tried again.
#[derive(Debug, Clone, Copy)]
pub struct Handover {
    implicit: bool,
    /// The current step is the first implicit one after explicit steps.
    fresh: bool,
    /// Explicit steps left before RODAS may be tried again.
    wait: u32,
    backoff: u32,
}

/// rho |h| of an explicit step held below the stability limit (see [`use_implicit`]).
const HELD_STABILITY: f64 = 3.5;

impl Handover {
    pub fn new(implicit: bool) -> Self {
        Handover {
            implicit,
            fresh: false,
            wait: 0,
            backoff: 8,
        }
    }

    /// Whether the next step is implicit, and its length (`h` shortened to the stability limit
    /// while an explicit stretch is held).
    pub fn choose(&mut self, rho: f64, h: f64) -> (bool, f64) {
        let want = use_implicit(self.implicit, rho, h);
        if !self.implicit && want && self.wait > 0 {
            self.wait -= 1;
            return (false, h.signum() * (HELD_STABILITY / rho).min(h.abs()));
        }
        self.fresh = want && !self.implicit;
        self.implicit = want;
        if !want {
            self.wait = self.wait.saturating_sub(1);
        }
        // A handover's first RODAS step is at most twice the held explicit one: longer, it is
        // asked to be accurate over a stretch no step has tried yet.
        let h = if self.fresh {
            h.signum() * (2.0 * HELD_STABILITY / rho).min(h.abs())
        } else {
            h
        };
        (want, h)
    }

    /// The outcome of the step just taken (its error estimate).
    pub fn taken(&mut self, err: f64) {
        if self.implicit && self.fresh {
            if err > 1.0 {
                self.wait = self.backoff;
                self.backoff = (2 * self.backoff).min(256);
                self.implicit = false;
            } else {
                self.backoff = 8;
            }
        }
        self.fresh = false;
    }
}

/// The step `h` (direction `dir`) at most `hmax` long and not past the end `s1`.
pub fn clamp_step(h: f64, hmax: f64, s: f64, s1: f64, dir: f64) -> f64 {
    let h = if h.abs() > hmax { dir * hmax } else { h };
    if (s + h - s1) * dir > 0.0 {
        s1 - s
    } else {
        h
    }
}

/// The next step size after an error estimate `err` (order-4 controller, safety factor 0.9).
#[inline]
pub fn next_step(h: f64, err: f64) -> f64 {
    let fac = if err == 0.0 {
        6.0
    } else {
        (0.9 * err.powf(-0.25)).clamp(0.2, 6.0)
    };
    h * fac
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prothero–Robinson: y' = lambda (y - g(s)) + g'(s), exact solution y = g = sin s, for any
    /// stiffness lambda. An L-stable, stiffly accurate method follows it with steps set by g.
    struct Prothero(f64);
    impl System<1> for Prothero {
        fn rhs(&self, s: f64, y: &[f64; 1]) -> [f64; 1] {
            [self.0 * (y[0] - s.sin()) + s.cos()]
        }
    }
    impl Jacobian<1> for Prothero {
        fn jacobian(&self, s: f64, _y: &[f64; 1]) -> ([[f64; 1]; 1], [f64; 1]) {
            ([[self.0]], [-self.0 * s.cos() - s.sin()])
        }
    }

    fn integrate(lambda: f64, tol: f64) -> (f64, u32) {
        let f = Prothero(lambda);
        let tol = Tolerance::uniform(tol, tol);
        let (mut s, mut y) = (0.0, [0.0]);
        let mut dy = f.rhs(s, &y);
        let mut h: f64 = 1e-3;
        let mut steps = 0;
        while s < 10.0 {
            h = h.min(10.0 - s);
            let st = rodas_step(&f, s, &y, &dy, h, tol);
            steps += 1;
            if st.err <= 1.0 {
                s += h;
                y = st.y;
                dy = st.dy;
            }
            h = next_step(h, st.err);
        }
        ((y[0] - 10f64.sin()).abs(), steps)
    }

    /// A handover whose first RODAS step fails holds the explicit steps at the stability limit
    /// for 8 steps, then tries again; failures in a row double the wait, a success resets it.
    #[test]
    fn failed_handovers_hold_explicit_steps_with_a_growing_wait() {
        let rho = 1e4;
        let mut k = Handover::new(false);
        // Explicit while rho |h| <= 4.
        assert_eq!(k.choose(rho, 3e-4), (false, 3e-4));
        k.taken(0.1);
        // Handover at rho h = 60: the first RODAS step is at most twice the held explicit one.
        let (implicit, h) = k.choose(rho, 6e-3);
        assert!(implicit && (h - 7e-4).abs() < 1e-15, "{h}");
        let mut wait = 8;
        for _ in 0..3 {
            k.taken(5.0); // rejected: back to explicit, held
            for _ in 0..wait {
                let (implicit, h) = k.choose(rho, 6e-3);
                assert!(!implicit && (h - 3.5e-4).abs() < 1e-15, "{h}");
                k.taken(0.01);
            }
            assert!(
                k.choose(rho, 6e-3).0,
                "RODAS tried again after {wait} steps"
            );
            wait *= 2;
        }
        // A successful handover resets the wait: the next failure waits 8 steps again.
        k.taken(0.5);
        assert!(k.choose(rho, 6e-3).0);
        k.taken(0.5);
        assert!(!k.choose(rho, 1e-4).0); // rho h = 1 < 2: back to explicit
        k.taken(0.1);
        assert!(k.choose(rho, 6e-3).0);
        k.taken(5.0);
        for _ in 0..8 {
            assert!(!k.choose(rho, 6e-3).0);
            k.taken(0.01);
        }
        assert!(k.choose(rho, 6e-3).0);
        // Negative steps keep their sign.
        let mut k = Handover::new(false);
        assert!(k.choose(rho, -6e-3).1 < 0.0);
    }

    #[test]
    fn stiff_prothero_robinson_at_any_stiffness_with_the_same_steps() {
        let (e1, n1) = integrate(-1.0, 1e-8);
        let (e2, n2) = integrate(-1e9, 1e-8);
        assert!(e1 < 1e-6 && e2 < 1e-6, "errors {e1} {e2}");
        // The step count does not grow with the stiffness (an explicit method would need ~1e9).
        assert!(
            n2 < 3 * n1 + 50,
            "steps {n1} (lambda = -1) vs {n2} (lambda = -1e9)"
        );
        // Order 4: 1e4 times the accuracy costs about 1e4^(1/4) = 10 times the steps.
        let (_, a) = integrate(-1.0, 1e-6);
        let (_, b) = integrate(-1.0, 1e-10);
        let ratio = b as f64 / a as f64;
        assert!(ratio > 5.0 && ratio < 16.0, "step ratio {ratio}");
    }
}
