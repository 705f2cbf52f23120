//! The rounding floor of thin-wall thresholds (issue 10): alpha_c of the parabolic tensile free
//! tube at one Ro/Ri and m by both methods, for integrator tolerances 1e-9..1e-14 (Brent to
//! 1e-14). Where the answers stop converging as the tolerance falls, rounding sets the floor.
//!
//! `cargo run --release --example thin_wall_floor -- RATIO M`
use restube::model::{Potential, Tube};
use restube::stability::*;
fn main() {
    let ratio: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1.001);
    let m: u32 = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let p = StabilityProblem::new(
        Potential::Parabolic,
        Tube::with_ratio(ratio).unwrap(),
        Sign::Tensile,
        Faces::Free,
        m,
    )
    .unwrap();
    for rtol in [1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14] {
        for method in [Method::Riccati, Method::Compound] {
            let mut s = ThresholdSettings::for_scene_bound(None, 1e-10);
            s.alpha_rtol = 1e-14;
            s.riccati.rtol = rtol;
            s.method = method;
            let t = std::time::Instant::now();
            let a = critical_amplitude(&p, &s);
            println!(
                "rtol {rtol:e} {method:?} {a:?} {:.3}s",
                t.elapsed().as_secs_f64()
            );
        }
    }
}
