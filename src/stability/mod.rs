//! Linear stability of the residually stressed tube (paper §3; physics.md §3), all serial and 1-D:
//!
//! - `stroh`: the Stroh blocks G1, G2, G3;
//! - `riccati`: the surface-impedance Riccati equation integrated through the wall;
//! - `compound`: the compound-matrix form of the same Stroh system (an independent check);
//! - `collocation`: multidomain Chebyshev collocation of the Stroh system (a third method);
//! - `crossing`: the thin layer where the principal stresses cross, resolved below the doubles' spacing;
//! - `rosenbrock`: the L-stable RODAS steps that take over from DOP853 in stiff walls;
//! - `threshold`: critical alpha for each m, critical (alpha, m) over a range;
//! - `envelope`: the critical m, bracketed beyond the range scanned (Biot's large-m limit);
//! - `sweep`: thresholds over Ro/Ri in parallel (the paper's instability curves);
//! - `mode`: the incremental mode shape U(R), V(R).
//!
//! This is the reference the finite elements are checked against.

mod brent;
mod collocation;
mod compound;
pub mod crossing;
mod envelope;
pub mod mode;
pub mod ode;
mod problem;
pub mod riccati;
pub mod rosenbrock;
pub(crate) mod stroh;
pub mod sweep;
mod threshold;

pub use collocation::collocation_integrate;
pub use compound::{
    certify, compound_bracket, compound_confirm, compound_end, compound_integrate,
    compound_integrate_in, compound_verdict, CompoundEnd, Confirmation, Verdict, CONFIRM_BRACKET,
    CONFIRM_RTOL, VERDICT_RTOL, VERDICT_SPREAD,
};
pub use envelope::{critical_mode, Bracket, M_LIMIT};
pub use problem::{Face, Faces, Sign, StabilityProblem};
pub use riccati::{
    integrate_impedance, DiagonalControl, ImpedanceEnd, Integrator, RiccatiSettings,
};
pub use stroh::StrohBlocks;
pub use threshold::{
    critical_amplitude, critical_amplitude_from, scan_modes, Method, ModeFailure, ModeThreshold,
    ThresholdError, ThresholdScan, ThresholdSettings, AUTO_ALPHA_CAP, DEFAULT_ACCURACY,
    DEFAULT_ALPHA_MAX,
};
