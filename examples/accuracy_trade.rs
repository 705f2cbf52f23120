//! The Riccati solver's speed–accuracy trade: alpha_c error against the integrator tolerance,
//! with the time per solve (`cargo run --release --example accuracy_trade`).
use restube::model::{Potential, Tube};
use restube::stability::{
    critical_amplitude, Faces, RiccatiSettings, Sign, StabilityProblem, ThresholdSettings,
};
use std::time::Instant;

fn main() {
    println!("| case | rtol | |alpha - alpha_ref|/alpha_ref | time per solve |");
    println!("|---|---|---|---|");
    for (pot, m) in [
        (Potential::Parabolic, 8u32),
        (Potential::Parabolic, 40),
        (Potential::Exponential, 6),
    ] {
        let p = StabilityProblem::new(
            pot.clone(),
            Tube::with_ratio(2.0).unwrap(),
            Sign::Tensile,
            Faces::Free,
            m,
        )
        .unwrap();
        let settings = |rtol: f64| ThresholdSettings {
            alpha_rtol: (rtol * 1e-1).max(1e-14),
            riccati: RiccatiSettings {
                rtol,
                ..Default::default()
            },
            ..Default::default()
        };
        let reference = critical_amplitude(&p, &settings(1e-14)).unwrap().unwrap();
        for rtol in [1e-6, 1e-8, 1e-10, 1e-12] {
            let s = settings(rtol);
            let n = 200;
            let t0 = Instant::now();
            let mut a = 0.0;
            for _ in 0..n {
                a = critical_amplitude(&p, &s).unwrap().unwrap();
            }
            let dt = t0.elapsed().as_secs_f64() / n as f64;
            println!(
                "| {} m={} | {:.0e} | {:.1e} | {:.3} ms |",
                pot.name(),
                m,
                rtol,
                ((a - reference) / reference).abs(),
                dt * 1e3
            );
        }
    }
}
