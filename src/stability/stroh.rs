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
#[derive(Debug, Clone, Copy)]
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
