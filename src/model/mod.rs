//! The physics every solver shares (physics.md §1–2): stress potentials f(R), the residual stress
//! they generate, and the plane-strain initially-stressed neo-Hookean material of Gower et al.
//!
//! No I/O, no MPI, no PETSc: `stability` and `fem` both build on this module.

mod error;
mod expression;
mod material;
mod potential;
mod residual_stress;
mod tube;

pub use error::{fmt_num, ModelError};
pub use expression::UserPotential;
pub use material::{neo_hookean_energy, MaterialPoint};
pub use potential::{Potential, PotentialValues};
pub use residual_stress::{stress_profile, LocalStress};
pub use tube::Tube;

/// Biot's surface instability of the plane-strain incompressible neo-Hookean half-space: wrinkles
/// appear when the stretch along the free surface reaches `BIOT_STRETCH` (physics.md §4), i.e. when
/// the hoop stress at a traction-free face reaches `BIOT_HOOP_STRESS * mu`
/// (lambda^2 - lambda^-2 at lambda = 0.5437, the root of lambda^3 + lambda^2 + 3 lambda - 1 = 0
/// in lambda^2).
pub const BIOT_STRETCH: f64 = 0.543_689_012_692_076_4;

/// `BIOT_STRETCH^2 - BIOT_STRETCH^-2` (≈ -3.0873): the critical hoop stress over mu at a free face.
pub fn biot_hoop_stress() -> f64 {
    BIOT_STRETCH * BIOT_STRETCH - 1.0 / (BIOT_STRETCH * BIOT_STRETCH)
}
