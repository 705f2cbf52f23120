//! The Stroh form of the incremental problem (paper §3.4, eq. stroh; physics.md §3):
//!
//! ```text
//! d/ds [U; R S] = [[G1, G2], [G3, -G1^T]] [U; R S],     s = ln R,
//! U = (U, V), S = (S_RR, S_RT),  u = U cos mΘ,  v = V sin mΘ,
//! ```
//! with (a = tau_RR, b = tau_TT, d = a + 2 Psi1 = (f + 2 R Psi1)/R > 0)
//!
//! ```text
//! G1 = [[-1, -m], [2 m Psi1/d, 2 Psi1/d]],      G2 = [[0, 0], [0, 1/d]],
//! G3_11 = 8 Psi1 + (1+m^2) b + a (a + 2 (1+m^2) Psi1)/d,
//! G3_12 = m [8 Psi1 + 2 b + a (a + 4 Psi1)/d],
//! G3_22 = 8 m^2 Psi1 + (1+m^2)(a + b) - a^2/d.
//! ```
//! The paper's matrices (with -m in G1) are correct as printed (physics.md §3).

use crate::model::LocalStress;

/// G1 (full), G2 (only its (2,2) entry is non-zero) and G3 (symmetric) at one radius.
#[derive(Debug, Clone, Copy, Default)]
pub struct StrohBlocks {
    pub g1: [[f64; 2]; 2],
    /// G2[1][1] = 1/d.
    pub g2: f64,
    /// G3 as (g3_11, g3_12, g3_22).
    pub g3: [f64; 3],
}

impl StrohBlocks {
    /// The Stroh blocks for wavenumber `m` at a point with residual stress `st`.
    #[inline]
    pub fn new(st: &LocalStress, m: f64) -> Self {
        let (a, b, psi, d) = (st.tau_rr, st.tau_tt, st.psi1, st.d_rr);
        let inv_d = 1.0 / d;
        let m2 = m * m;
        let g1 = [[-1.0, -m], [2.0 * m * psi * inv_d, 2.0 * psi * inv_d]];
        let g3 = [
            8.0 * psi + (1.0 + m2) * b + a * (a + 2.0 * (1.0 + m2) * psi) * inv_d,
            m * (8.0 * psi + 2.0 * b + a * (a + 4.0 * psi) * inv_d),
            8.0 * m2 * psi + (1.0 + m2) * (a + b) - a * a * inv_d,
        ];
        StrohBlocks { g1, g2: inv_d, g3 }
    }

    /// The derivative d/ds of the blocks at a point with residual stress `st`, given
    /// `d tau_RR/ds = tau_TT - tau_RR` and `d tau_TT/ds = R f''` (equilibrium, s = ln R): the
    /// blocks enter the Riccati and compound equations linearly, so their s-derivative is the
    /// same expression with these blocks (the Rosenbrock steps need it).
    pub fn derivative(st: &LocalStress, dtau_rr: f64, dtau_tt: f64, m: f64) -> Self {
        let (a, psi, d) = (st.tau_rr, st.psi1, st.d_rr);
        let (da, db) = (dtau_rr, dtau_tt);
        // d_rr + d_tt = sqrt(x^2 + 4 mu^2) and d(d_rr) = d_rr dx / sqrt(...): no cancellation.
        let root = st.d_rr + st.d_tt;
        let dd = d * (da - db) / root;
        let dpsi = 0.5 * (dd - da);
        let inv_d = 1.0 / d;
        let dinv = -dd * inv_d * inv_d;
        let m2 = m * m;
        let dq = dpsi * inv_d + psi * dinv;
        let g1 = [[0.0, 0.0], [2.0 * m * dq, 2.0 * dq]];
        let k = 1.0 + m2;
        let g3 = [
            8.0 * dpsi
                + k * db
                + (da * (a + 2.0 * k * psi) + a * (da + 2.0 * k * dpsi)) * inv_d
                + a * (a + 2.0 * k * psi) * dinv,
            m * (8.0 * dpsi
                + 2.0 * db
                + (da * (a + 4.0 * psi) + a * (da + 4.0 * dpsi)) * inv_d
                + a * (a + 4.0 * psi) * dinv),
            8.0 * m2 * dpsi + k * (da + db) - 2.0 * a * da * inv_d - a * a * dinv,
        ];
        StrohBlocks { g1, g2: dinv, g3 }
    }

    /// d Psi1/ds, given `d tau_RR/ds` and `d tau_TT/ds` (as in [`StrohBlocks::derivative`]).
    pub fn psi_derivative(st: &LocalStress, dtau_rr: f64, dtau_tt: f64) -> f64 {
        let root = st.d_rr + st.d_tt;
        0.5 * (st.d_rr * (dtau_rr - dtau_tt) / root - dtau_rr)
    }

    /// The blocks of the same system for the *shifted impedance* `Z~ = Z + S`,
    /// `S = 2 sigma [[0, m], [m, 1]]` (the symplectic change of variables R S -> R S + S U).
    /// With `delta = Psi1 - sigma` and `sigma' = d sigma/ds`:
    ///
    /// ```text
    /// G1~ = [[-1, -m], [2 m delta/d_rr, 2 delta/d_rr]],    G2~ = G2 = [[0, 0], [0, 1/d_rr]],
    /// G3~_11 = (1+m^2) d_tt + d_rr + 4 Psi1 - 4 m^2 delta^2/d_rr,
    /// G3~_12 = m (2 d_tt + 2 Psi1 + 2 delta + d_rr) - 4 m delta^2/d_rr + 2 m sigma',
    /// G3~_22 = m^2 d_rr + (1+m^2) d_tt + 4 m^2 delta - 4 delta^2/d_rr + 2 sigma'
    /// ```
    /// (d_rr = tau_RR + 2 Psi1, d_tt = tau_TT + 2 Psi1; sigma = 0 gives the blocks of `new`).
    /// Where |Psi1| is many mu, the plain blocks carry `Psi1/d_rr` and `Psi1^2/d_rr` terms that are
    /// huge (d_rr = mu^2/d_tt is tiny where the hoop stress exceeds the radial one) and cancel in
    /// the right-hand sides, which then lose their digits; sigma ~ Psi1 removes them. sigma is
    /// [`Shift`]: Psi1 less its sharp turn where the stresses are nearly equal.
    pub fn shifted(st: &LocalStress, shift: &Shift, m: f64) -> Self {
        let (psi, drr, dtt) = (st.psi1, st.d_rr, st.d_tt);
        let delta = shift.delta;
        let inv_drr = 1.0 / drr;
        let dq = delta * inv_drr;
        let m2 = m * m;
        let g1 = [[-1.0, -m], [2.0 * m * dq, 2.0 * dq]];
        let g3 = [
            (1.0 + m2) * dtt + drr + 4.0 * psi - 4.0 * m2 * delta * dq,
            m * (2.0 * dtt + 2.0 * psi + 2.0 * delta + drr) - 4.0 * m * delta * dq
                + 2.0 * m * shift.rate,
            m2 * drr + (1.0 + m2) * dtt + 4.0 * m2 * delta - 4.0 * delta * dq + 2.0 * shift.rate,
        ];
        StrohBlocks {
            g1,
            g2: inv_drr,
            g3,
        }
    }

    /// The full 4x4 Stroh matrix N = [[G1, G2], [G3, -G1^T]].
    pub fn full(&self) -> [[f64; 4]; 4] {
        let g1 = self.g1;
        let g3 = self.g3;
        [
            [g1[0][0], g1[0][1], 0.0, 0.0],
            [g1[1][0], g1[1][1], 0.0, self.g2],
            [g3[0], g3[1], -g1[0][0], -g1[1][0]],
            [g3[1], g3[2], -g1[0][1], -g1[1][1]],
        ]
    }
}

/// The scalar sigma of the impedance shift `S = 2 sigma [[0, m], [m, 1]]` at one point, with
/// `delta = Psi1 - sigma` and `rate = d sigma/ds`, each computed without cancellation.
///
/// `sigma = -(tau_RR + tau_TT)/4 + w sqrt(x^2 + 4 mu^2)/4` (x = tau_RR - tau_TT), which is Psi1
/// when w = 1: `w = 1/(1 + e^{-2 (sqrt(x^2 + 4 mu^2) - 6 mu)/mu})` leaves out the part of Psi1
/// that turns on the scale of mu where the principal stresses are nearly equal (with that turn
/// in it the shift puts a sharp feature into Z~ that the integrators must resolve); it is not
/// needed there, where d_rr ~ mu and nothing cancels. w is analytic (a weight with a kink, or only
/// C^3, defeats the integrators' error estimates). The shift is used only in walls where the
/// plain blocks would cancel ([`cancellation_ratio`]): elsewhere, measured, even a tiny smooth
/// shift costs thin walls (whose thresholds are a small difference of large membrane terms)
/// digits, and a weight that switches it on and off inside the wall costs steps.
#[derive(Debug, Clone, Copy)]
pub struct Shift {
    pub sigma: f64,
    pub delta: f64,
    pub rate: f64,
}

/// Beyond this [`cancellation_ratio`] anywhere in the wall, the shifted blocks are used.
pub const SHIFT_RATIO: f64 = 1e3;

/// `Psi1^2 d_tt / (mu^2 (d_rr + d_tt))`: the size of the `Psi1^2/d_rr` terms of the plain blocks
/// against the others (their cancellation costs about its log10 in digits).
pub fn cancellation_ratio(st: &LocalStress, mu: f64) -> f64 {
    st.psi1 * st.psi1 * st.d_tt / (mu * mu * (st.d_rr + st.d_tt))
}

/// e^x for x <= 0, with 0 below -746, where e^x rounds to 0 anyway: libm's exp takes its
/// slow underflow path there (errno), and in walls whose stresses are thousands of mu almost
/// every evaluation of [`Shift::new`] lands there (t = 2 (root - 6 mu)/mu in the thousands).
#[inline]
fn exp_of_negative(x: f64) -> f64 {
    if x < -746.0 {
        0.0
    } else {
        x.exp()
    }
}

impl Shift {
    /// No shift (the plain blocks).
    pub fn none(st: &LocalStress) -> Self {
        Shift {
            sigma: 0.0,
            delta: st.psi1,
            rate: 0.0,
        }
    }

    /// At a point with stress `st` and stress rates `da = d tau_RR/ds`, `db = d tau_TT/ds`.
    pub fn new(st: &LocalStress, da: f64, db: f64, mu: f64) -> Self {
        let (a, b, drr, dtt) = (st.tau_rr, st.tau_tt, st.d_rr, st.d_tt);
        let root = drr + dtt;
        let (x, dx) = (st.x, da - db);
        let droot = x * dx / root;
        let t = 2.0 * (root - 6.0 * mu) / mu;
        let (w, v) = if t >= 0.0 {
            let e = exp_of_negative(-t);
            let k = 1.0 / (1.0 + e);
            (k, e * k)
        } else {
            let e = exp_of_negative(t);
            let k = 1.0 / (1.0 + e);
            (e * k, k)
        };
        let dw = 2.0 * w * v * droot / mu;
        let sigma = -(a + b) / 4.0 + w * root / 4.0;
        let rate = -(da + db) / 4.0 + (dw * root + w * droot) / 4.0;
        // delta = Psi1 - sigma = (1 - w) root/4.
        Shift {
            sigma,
            delta: v * root / 4.0,
            rate,
        }
    }

    /// S = 2 sigma [[0, m], [m, 1]] as (s11, s12, s22).
    pub fn matrix(&self, m: f64) -> [f64; 3] {
        [0.0, 2.0 * self.sigma * m, 2.0 * self.sigma]
    }

    /// dS/ds.
    pub fn matrix_rate(&self, m: f64) -> [f64; 3] {
        [0.0, 2.0 * self.rate * m, 2.0 * self.rate]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The underflow shortcut gives exp's own values on both sides of its cut.
    #[test]
    fn exp_of_negative_is_exp() {
        for x in [
            0.0, -1.0, -700.0, -745.0, -745.13, -745.14, -745.9, -746.0, -746.1, -1e4,
        ] {
            assert_eq!(exp_of_negative(x).to_bits(), x.exp().to_bits(), "{x}");
        }
    }

    /// The shifted blocks are those of the Riccati equation for Z + S: G1~ = G1 - G2 S and
    /// G3~ = G3 + S G1 + G1^T S - S G2 S + S' (checked here at fixed rates, with S' from them).
    #[test]
    fn shifted_blocks_are_the_plain_ones_transformed() {
        for &(a, b, da, db) in &[
            (0.3, -2.0, 0.7, 1.1),
            (-3.0e2, 5.0e2, -40.0, 90.0),
            (-2.0e4, 1.0e3, 3e3, -7e3),
            (1.0, 4.2, 0.1, -0.3),
            (5.0, 1.0, 2.0, 3.0),
            (-60.0, 5e3, 30.0, 900.0),
            (-1e4, -1.0001e4, 50.0, -20.0),
        ] {
            for m in [2.0, 13.0] {
                let st = LocalStress::from_stress(a, b, 1.0);
                let g = StrohBlocks::new(&st, m);
                let sh = Shift::new(&st, da, db, 1.0);
                let gs = StrohBlocks::shifted(&st, &sh, m);
                let s = sh.matrix(m);
                assert!((sh.delta - (st.psi1 - sh.sigma)).abs() < 1e-9 * (1.0 + st.psi1.abs()));
                // S' by a central difference along the stress path, against the rate.
                let e = 1e-6;
                let at = |t: f64| {
                    Shift::new(
                        &LocalStress::from_stress(a + t * da, b + t * db, 1.0),
                        0.0,
                        0.0,
                        1.0,
                    )
                    .matrix(m)
                };
                let (sp, sm) = (at(e), at(-e));
                let ds: Vec<f64> = (0..3).map(|k| (sp[k] - sm[k]) / (2.0 * e)).collect();
                let rate = sh.matrix_rate(m);
                for k in 0..3 {
                    assert!(
                        (rate[k] - ds[k]).abs() < 1e-6 * (1.0 + ds[k].abs()),
                        "S' {k}: {} vs {}",
                        rate[k],
                        ds[k]
                    );
                }
                let sm2 = [[s[0], s[1]], [s[1], s[2]]];
                let g1 = g.g1;
                let g2 = [[0.0, 0.0], [0.0, g.g2]];
                let mut g1s = [[0.0; 2]; 2];
                for i in 0..2 {
                    for j in 0..2 {
                        g1s[i][j] = g1[i][j] - (0..2).map(|k| g2[i][k] * sm2[k][j]).sum::<f64>();
                    }
                }
                let scale =
                    g.g3.iter()
                        .chain(g1.iter().flatten())
                        .fold(1.0f64, |x, v| x.max(v.abs()));
                for i in 0..2 {
                    for j in 0..2 {
                        assert!(
                            (g1s[i][j] - gs.g1[i][j]).abs() < 1e-9 * scale,
                            "G1 {i}{j}: {} vs {}",
                            g1s[i][j],
                            gs.g1[i][j]
                        );
                    }
                }
                let g3 = [[g.g3[0], g.g3[1]], [g.g3[1], g.g3[2]]];
                for (k, (i, j)) in [(0, 0), (0, 1), (1, 1)].into_iter().enumerate() {
                    let mut v = g3[i][j] + ds[k];
                    for l in 0..2 {
                        v += sm2[i][l] * g1[l][j] + g1[l][i] * sm2[l][j];
                        for n in 0..2 {
                            v -= sm2[i][l] * g2[l][n] * sm2[n][j];
                        }
                    }
                    assert!(
                        (v - gs.g3[k]).abs() < 1e-7 * scale,
                        "a={a} b={b} m={m} G3 {i}{j}: {v} vs {}",
                        gs.g3[k]
                    );
                }
            }
        }
    }

    #[test]
    fn the_derivative_blocks_match_finite_differences() {
        let (a, b, da, db) = (-3.0, 7.0, 1.5, -2.0);
        let m = 5.0;
        let st = LocalStress::from_stress(a, b, 1.0);
        let d = StrohBlocks::derivative(&st, da, db, m);
        let e = 1e-6;
        let p = StrohBlocks::new(&LocalStress::from_stress(a + e * da, b + e * db, 1.0), m);
        let q = StrohBlocks::new(&LocalStress::from_stress(a - e * da, b - e * db, 1.0), m);
        let fd = |x: f64, y: f64| (x - y) / (2.0 * e);
        for k in 0..3 {
            assert!((d.g3[k] - fd(p.g3[k], q.g3[k])).abs() < 1e-6 * (1.0 + d.g3[k].abs()));
        }
        assert!((d.g2 - fd(p.g2, q.g2)).abs() < 1e-6 * (1.0 + d.g2.abs()));
        assert!((d.g1[1][0] - fd(p.g1[1][0], q.g1[1][0])).abs() < 1e-6 * (1.0 + d.g1[1][0].abs()));
    }
}
