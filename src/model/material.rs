//! The plane-strain initially-stressed neo-Hookean material (Gower et al. 2015, paper eq. en2d):
//!
//! ```text
//! W(F) = 1/2 tr(tau C) + Psi1 I1 - mu = 1/2 tr(A C) - mu,   A = tau + 2 Psi1 I,   C = F^T F
//! P(F) = F A - p F^{-T},   det F = 1.
//! ```
//! W is quadratic in F: the first elasticity tensor is `dP_iJ/dF_kL = delta_ik A_JL` (plus the
//! pressure term). At F = I and p = 2 Psi1, P = tau (physics.md §1).

use super::LocalStress;
use nalgebra::{Matrix2, Vector2};

/// The material at one reference point X, in Cartesian components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialPoint {
    /// The residual stress tau (Cartesian, symmetric).
    pub tau: Matrix2<f64>,
    /// A = tau + 2 Psi1 I, symmetric positive definite with det A = mu^2.
    pub a: Matrix2<f64>,
    pub psi1: f64,
    pub mu: f64,
}

impl MaterialPoint {
    /// The material at Cartesian point `x` (not the origin), from the local polar stresses.
    pub fn new(x: Vector2<f64>, s: &LocalStress, mu: f64) -> Self {
        let r = x.norm();
        let (c, sn) = (x[0] / r, x[1] / r);
        // e_R = (c, s), e_T = (-s, c): tau = tau_RR e_R e_R + tau_TT e_T e_T.
        let er = Matrix2::new(c * c, c * sn, c * sn, sn * sn);
        let et = Matrix2::new(sn * sn, -c * sn, -c * sn, c * c);
        let tau = er * s.tau_rr + et * s.tau_tt;
        let a = er * s.d_rr + et * s.d_tt;
        MaterialPoint {
            tau,
            a,
            psi1: s.psi1,
            mu,
        }
    }

    /// W(F) = 1/2 tr(A F^T F) - mu.
    #[inline]
    pub fn energy(&self, f: &Matrix2<f64>) -> f64 {
        neo_hookean_energy(&self.a, f, self.mu)
    }

    /// The elastic part of the first Piola stress, dW/dF = F A.
    #[inline]
    pub fn piola_elastic(&self, f: &Matrix2<f64>) -> Matrix2<f64> {
        f * self.a
    }

    /// The pressure at the ground state u = 0 (p_tau = 2 Psi1).
    #[inline]
    pub fn ground_pressure(&self) -> f64 {
        2.0 * self.psi1
    }
}

/// W = 1/2 tr(A F^T F) - mu for a given A.
#[inline]
pub fn neo_hookean_energy(a: &Matrix2<f64>, f: &Matrix2<f64>, mu: f64) -> f64 {
    0.5 * (f.transpose() * f).component_mul(a).sum() - mu
}
