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
//! The traction-free end face needs a solution with R S = 0 there: `det(R S) = phi_34 = 0`.
//! So the threshold is the first alpha where `phi_34 / |phi|` changes sign.

use super::ode::{dop853_step, initial_step, next_step, System, Tolerance};
use super::StabilityProblem;

/// Index pairs (i, j), i < j, in the order of the state vector.
const PAIRS: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

#[inline]
fn slot(i: usize, j: usize) -> (usize, f64) {
    let (a, b, sgn) = if i < j { (i, j, 1.0) } else { (j, i, -1.0) };
    let k = PAIRS.iter().position(|&p| p == (a, b)).unwrap_or(0);
    (k, sgn)
}

struct CompoundRhs<'a> {
    problem: &'a StabilityProblem,
    alpha: f64,
}

impl System<6> for CompoundRhs<'_> {
    #[inline]
    fn rhs(&self, s: f64, phi: &[f64; 6]) -> [f64; 6] {
        let n = self.problem.stroh(self.alpha, s).full();
        let get = |i: usize, j: usize| -> f64 {
            if i == j {
                0.0
            } else {
                let (k, sg) = slot(i, j);
                sg * phi[k]
            }
        };
        let mut out = [0.0; 6];
        for (idx, &(i, j)) in PAIRS.iter().enumerate() {
            let mut acc = 0.0;
            for k in 0..4 {
                acc += n[i][k] * get(k, j) + n[j][k] * get(i, k);
            }
            out[idx] = acc;
        }
        out
    }
}

/// `phi_34 / |phi|` at the end face (unsigned convention).
pub fn compound_end(problem: &StabilityProblem, alpha: f64, rtol: f64) -> Option<f64> {
    let (s0, s1, clamped_start) = problem.integration_span();
    let span = s1 - s0;
    let dir = span.signum();
    let mut phi = [0.0; 6];
    if clamped_start {
        phi[5] = 1.0; // U = 0, R S = I: only phi_34 = det(R S) is non-zero.
    } else {
        phi[0] = 1.0; // U = I, R S = 0: only phi_12 = det U is non-zero.
    }
    let sys = CompoundRhs { problem, alpha };
    let tol = Tolerance { atol: rtol, rtol };
    let mut s = s0;
    let mut dphi = sys.rhs(s, &phi);
    let mut h = dir * initial_step(&phi, &dphi, tol, span).min(0.05 * span.abs());
    let hmax = 0.5 / (1.0 + problem.m as f64).sqrt();
    let mut steps = 0u32;
    while (s1 - s) * dir > 1e-14 * span.abs() {
        steps += 1;
        if steps > 400_000 {
            return None;
        }
        if (s + h - s1) * dir > 0.0 {
            h = s1 - s;
        }
        let st = dop853_step(&sys, s, &phi, &dphi, h, tol);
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
        }
        h = next_step(h, st.err);
        if h.abs() > hmax {
            h = dir * hmax;
        }
    }
    let norm = phi.iter().map(|v| v * v).sum::<f64>().sqrt();
    Some(phi[5] / norm)
}
