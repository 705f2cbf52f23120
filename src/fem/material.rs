//! The material as the elements see it: at a reference point X, the symmetric matrix
//! `A = tau + 2 Psi1 I` of `W(F) = 1/2 tr(A F^T F) - mu` and the ground-state pressure
//! `p_tau = 2 Psi1` (physics.md §1). The unknown pressure is the deviation `q = p - 2 Psi1`.

use crate::model::{LocalStress, MaterialPoint, Potential, Tube};
use nalgebra::Vector2;

/// `A` (as `[A11, A12, A22]`) and `2 Psi1` at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMaterial {
    pub a: [f64; 3],
    pub two_psi1: f64,
}

/// A material field over the reference configuration.
pub trait MaterialField {
    /// The shear modulus mu (W(I) = 1/2 tr A - mu).
    fn mu(&self) -> f64;
    /// A and 2 Psi1 at X (X is never the origin for an annulus).
    fn at(&self, x: [f64; 2]) -> PointMaterial;
}

/// The residually stressed tube: tau from the stress potential of amplitude `alpha`.
#[derive(Debug, Clone)]
pub struct ResidualStress {
    pub tube: Tube,
    pub potential: Potential,
    pub alpha: f64,
}

impl MaterialField for ResidualStress {
    fn mu(&self) -> f64 {
        self.tube.mu
    }

    #[inline]
    fn at(&self, x: [f64; 2]) -> PointMaterial {
        let xv = Vector2::new(x[0], x[1]);
        let r = xv.norm();
        let s = LocalStress::from_potential(
            self.potential.eval(&self.tube, self.alpha, r),
            r,
            self.tube.mu,
        );
        let m = MaterialPoint::new(xv, &s, self.tube.mu);
        PointMaterial {
            a: [m.a[(0, 0)], m.a[(0, 1)], m.a[(1, 1)]],
            two_psi1: m.ground_pressure(),
        }
    }
}

/// The same material everywhere (tests; tau = 0 gives A = mu I, 2 Psi1 = mu).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uniform {
    pub a: [f64; 3],
    pub two_psi1: f64,
    pub mu: f64,
}

impl Uniform {
    /// The stress-free neo-Hookean solid: A = mu I, p_tau = mu.
    pub fn stress_free(mu: f64) -> Self {
        Uniform {
            a: [mu, 0.0, mu],
            two_psi1: mu,
            mu,
        }
    }
}

impl MaterialField for Uniform {
    fn mu(&self) -> f64 {
        self.mu
    }

    fn at(&self, _x: [f64; 2]) -> PointMaterial {
        PointMaterial {
            a: self.a,
            two_psi1: self.two_psi1,
        }
    }
}
