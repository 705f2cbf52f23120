//! One linear-stability problem: a tube, a potential, a sign of alpha, a wavenumber m and the face
//! conditions; everything the solvers need to evaluate the Stroh matrices at s = ln R.

use super::stroh::{cancellation_ratio, Shift, SHIFT_RATIO};
use super::StrohBlocks;
use crate::model::{biot_hoop_stress, LocalStress, ModelError, Potential, Tube};
use serde::{Deserialize, Serialize};

/// A face of the tube.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Face {
    Inner,
    Outer,
}

impl Face {
    pub fn other(self) -> Face {
        match self {
            Face::Inner => Face::Outer,
            Face::Outer => Face::Inner,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Face::Inner => "inner",
            Face::Outer => "outer",
        }
    }
}

/// Boundary conditions on the faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Faces {
    /// Both faces traction-free (the paper's analysis).
    #[default]
    Free,
    /// The face that does not wrinkle is clamped (u = 0), the other free: what an FE model with a
    /// fixed face computes (outer clamped for alpha > 0, inner for alpha < 0, for the built-ins).
    Clamped,
}

impl Faces {
    pub fn name(self) -> &'static str {
        match self {
            Faces::Free => "free",
            Faces::Clamped => "clamped",
        }
    }
}

/// The sign of alpha: tensile (alpha > 0, radial stress rising outward) or compressive (alpha < 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Sign {
    #[default]
    Tensile,
    Compressive,
}

impl Sign {
    pub fn factor(self) -> f64 {
        match self {
            Sign::Tensile => 1.0,
            Sign::Compressive => -1.0,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Sign::Tensile => "tensile",
            Sign::Compressive => "compressive",
        }
    }
    pub fn both() -> [Sign; 2] {
        [Sign::Tensile, Sign::Compressive]
    }
}

/// A fully specified linear-stability problem for one wavenumber.
#[derive(Debug, Clone)]
pub struct StabilityProblem {
    pub potential: Potential,
    pub tube: Tube,
    pub sign: Sign,
    pub faces: Faces,
    pub m: u32,
}

impl StabilityProblem {
    /// Validates the inputs (radii, potential traction-free, m >= 2).
    pub fn new(
        potential: Potential,
        tube: Tube,
        sign: Sign,
        faces: Faces,
        m: u32,
    ) -> Result<Self, ModelError> {
        potential.validate(&tube, sign.factor())?;
        if m < 2 {
            return Err(ModelError::Parameter {
                name: "m",
                value: m as f64,
                extra: " and >= 2 (m = 0, 1 are rigid motions of the tube, not wrinkles)",
            });
        }
        Ok(StabilityProblem {
            potential,
            tube,
            sign,
            faces,
            m,
        })
    }

    pub fn with_m(&self, m: u32) -> Self {
        StabilityProblem { m, ..self.clone() }
    }

    pub fn radius(&self, face: Face) -> f64 {
        match face {
            Face::Inner => self.tube.r_inner,
            Face::Outer => self.tube.r_outer,
        }
    }

    /// The face where the hoop residual stress is most compressive at this sign of alpha: the one
    /// that wrinkles (inner for alpha > 0, outer for alpha < 0 with the built-in potentials).
    pub fn wrinkling_face(&self) -> Face {
        let a = self.sign.factor();
        let hoop = |r: f64| self.potential.eval(&self.tube, a, r).df;
        if hoop(self.tube.r_inner) <= hoop(self.tube.r_outer) {
            Face::Inner
        } else {
            Face::Outer
        }
    }

    /// The integration starts at the face that does not wrinkle and ends, always traction-free, at
    /// the wrinkling face. Returns (s_start, s_end, start face clamped?).
    pub fn integration_span(&self) -> (f64, f64, bool) {
        let end = self.wrinkling_face();
        let start = end.other();
        (
            self.radius(start).ln(),
            self.radius(end).ln(),
            self.faces == Faces::Clamped,
        )
    }

    /// The Stroh blocks at s = ln R for amplitude alpha (signed).
    #[inline]
    pub fn stroh(&self, alpha: f64, s: f64) -> StrohBlocks {
        let r = s.exp();
        let pv = self.potential.eval(&self.tube, alpha, r);
        let st = LocalStress::from_potential(pv, r, self.tube.mu);
        StrohBlocks::new(&st, self.m as f64)
    }

    /// The Stroh blocks at s = ln R and their derivative d/ds.
    #[inline]
    pub fn stroh_and_derivative(&self, alpha: f64, s: f64) -> (StrohBlocks, StrohBlocks) {
        let r = s.exp();
        let pv = self.potential.eval(&self.tube, alpha, r);
        let st = LocalStress::from_potential(pv, r, self.tube.mu);
        let m = self.m as f64;
        (
            StrohBlocks::new(&st, m),
            StrohBlocks::derivative(&st, st.tau_tt - st.tau_rr, r * pv.ddf, m),
        )
    }

    /// The local stress at s = ln R and its rates (d tau_RR/ds, d tau_TT/ds).
    #[inline]
    pub(super) fn local(&self, alpha: f64, s: f64) -> (LocalStress, f64, f64) {
        let r = s.exp();
        let pv = self.potential.eval(&self.tube, alpha, r);
        let st = LocalStress::from_potential(pv, r, self.tube.mu);
        (st, st.tau_tt - st.tau_rr, r * pv.ddf)
    }

    /// Whether the wall at amplitude `alpha` needs the shifted blocks: the plain ones would lose
    /// digits to cancellation somewhere (see [`super::stroh::cancellation_ratio`]; sampled at
    /// 257 radii, the faces first and then in bit-reversed order, coarse to fine, so that a
    /// region of large stress anywhere in the wall is met after a few samples: the answer is
    /// that of any order, and walls that need the shift, the stiff ones, spend little on it).
    pub fn needs_shift(&self, alpha: f64) -> bool {
        let (ri, ro) = (self.tube.r_inner, self.tube.r_outer);
        let coarse_to_fine = [0, 256]
            .into_iter()
            .chain((1..256u32).map(|k| (k as u8).reverse_bits() as u32));
        coarse_to_fine.into_iter().any(|k| {
            let r = ri * (ro / ri).powf(k as f64 / 256.0);
            let st = LocalStress::from_potential(
                self.potential.eval(&self.tube, alpha, r),
                r,
                self.tube.mu,
            );
            !(cancellation_ratio(&st, self.tube.mu) <= SHIFT_RATIO)
        })
    }

    /// The blocks of the impedance shifted by S (`Z~ = Z + S`, see [`StrohBlocks::shifted`]; no
    /// shift unless `shifted`) at s = ln R, and S.
    #[inline]
    pub fn stroh_shifted(&self, alpha: f64, s: f64, shifted: bool) -> (StrohBlocks, [f64; 3]) {
        let (g, shift, _) = self.shifted_blocks_of(self.local(alpha, s), shifted);
        (g, shift)
    }

    /// The shifted blocks, S and dS/ds from the local stress and its rates (S and dS/ds zero
    /// unless `shifted`): one [`Shift`] for all three.
    #[inline]
    pub(super) fn shifted_blocks_of(
        &self,
        (st, da, db): (LocalStress, f64, f64),
        shifted: bool,
    ) -> (StrohBlocks, [f64; 3], [f64; 3]) {
        let m = self.m as f64;
        let shift = if shifted {
            Shift::new(&st, da, db, self.tube.mu)
        } else {
            Shift::none(&st)
        };
        (
            StrohBlocks::shifted(&st, &shift, m),
            shift.matrix(m),
            shift.matrix_rate(m),
        )
    }

    /// The shift S and its rate dS/ds at s = ln R (zero unless `shifted`).
    pub fn shift_and_rate(&self, alpha: f64, s: f64, shifted: bool) -> ([f64; 3], [f64; 3]) {
        let (_, shift, rate) = self.shifted_blocks_of(self.local(alpha, s), shifted);
        (shift, rate)
    }

    /// The natural size of the impedance, mu (1 + m), used to scale tolerances and margins.
    pub fn impedance_scale(&self) -> f64 {
        self.tube.mu * (1.0 + self.m as f64)
    }

    /// A first guess of |alpha_c|: the amplitude at which the most compressive hoop stress anywhere
    /// in the wall reaches Biot's value. In thick walls with the exponential potential that
    /// maximum lies inside the wall, where the stress is e^{Ro/Ri} times larger than on the faces.
    pub fn initial_guess(&self) -> Option<f64> {
        let n = 128;
        let a = self.sign.factor();
        let (ri, ro) = (self.tube.r_inner, self.tube.r_outer);
        let most_compressive = (0..=n)
            .map(|k| {
                let r = ri * (ro / ri).powf(k as f64 / n as f64);
                self.potential.eval(&self.tube, a, r).df / self.tube.mu
            })
            .fold(f64::INFINITY, f64::min);
        if most_compressive < 0.0 && most_compressive.is_finite() {
            Some(biot_hoop_stress() / most_compressive)
        } else {
            None
        }
    }

    /// The automatic search bound on |alpha|: 1000 times Biot's amplitude at the most compressed
    /// radius, at most `AUTO_ALPHA_CAP` (1e8). A threshold well above Biot's amplitude is one of
    /// a low mode in a thin wall, which grows like 1/(Ro/Ri - 1)^2 (m = 2 at Ro/Ri = 1.001 near
    /// 5e5, 170 times Biot's amplitude); the cap covers walls down to Ro/Ri ~ 1.0002.
    pub fn auto_alpha_max(&self) -> f64 {
        (1e3 * self.initial_guess().unwrap_or(0.0)).min(super::threshold::AUTO_ALPHA_CAP)
    }

    /// |alpha| at which the hoop stress on the wrinkling face reaches Biot's surface-instability
    /// value (physics.md §4): the large-m limit of the threshold, and the initial guess.
    pub fn biot_amplitude(&self) -> Option<f64> {
        let r = self.radius(self.wrinkling_face());
        let per_alpha = self.potential.eval(&self.tube, self.sign.factor(), r).df / self.tube.mu;
        if per_alpha < 0.0 {
            Some(biot_hoop_stress() / per_alpha)
        } else {
            None
        }
    }
}
