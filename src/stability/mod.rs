//! Linear stability of the residually stressed tube (paper §3; physics.md §3), all serial and 1-D:
//!
//! - `stroh`: the Stroh blocks G1, G2, G3;
//! - `riccati`: the surface-impedance Riccati equation integrated through the wall;
//! - `compound`: the compound-matrix form of the same Stroh system (an independent check);
//! - `threshold`: critical alpha for each m, critical (alpha, m) over a range;
//! - `sweep`: thresholds over Ro/Ri in parallel (the paper's instability curves);
//! - `mode`: the incremental mode shape U(R), V(R).
//!
//! This is the reference the finite elements are checked against.

mod brent;
mod compound;
pub mod mode;
pub mod ode;
mod problem;
pub mod riccati;
mod stroh;
pub mod sweep;
mod threshold;

pub use compound::compound_end;
pub use problem::{Face, Faces, Sign, StabilityProblem};
pub use riccati::{integrate_impedance, ImpedanceEnd, Integrator, RiccatiSettings};
pub use stroh::StrohBlocks;
pub use threshold::{
    critical_amplitude, critical_amplitude_from, scan_modes, Method, ModeFailure, ModeThreshold,
    ThresholdError, ThresholdScan, ThresholdSettings, DEFAULT_ACCURACY,
};
