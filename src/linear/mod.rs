//! The linear-stability drivers: a scene's thresholds over m ([`thresholds`]), its critical
//! modes' shapes ([`modes`]) and its sweep over ratios Ro/Ri ([`sweep_scene`]), by the in-crate
//! methods of [`crate::stability`] (Riccati by default), written with [`crate::output`]. No FE,
//! no MPI: `restube threshold`, `mode` and `sweep`, and the first part of `restube run`.

mod mode;
mod run;
mod sweep;

pub use mode::{modes, slug, write_mode};
pub use run::thresholds;
pub use sweep::{ratios_of, sweep_scene};
