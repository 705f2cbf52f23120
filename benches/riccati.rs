//! Speed of the in-crate stability solvers (run with `cargo bench --bench riccati`).
//!
//! - one critical-alpha solve (bracketing + Brent to 1e-11 relative) for one m and Ro/Ri = 2;
//! - the whole instability chart: 3 potentials x 2 signs x 100 ratios in [1.1, 4] x m = 2..40
//!   (23 400 threshold solves, warm-started along m, parallel over ratios with rayon).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use restube::model::{Potential, Tube};
use restube::stability::sweep::{parse_ratios, sweep_ratios};
use restube::stability::{
    critical_amplitude, Faces, Method, Sign, StabilityProblem, ThresholdSettings,
};
use std::time::Duration;

fn single_solves(c: &mut Criterion) {
    let mut g = c.benchmark_group("critical_alpha");
    for (pot, m) in [
        (Potential::Parabolic, 8),
        (Potential::Parabolic, 40),
        (Potential::Logarithmic, 13),
        (Potential::Exponential, 6),
    ] {
        for method in [Method::Riccati, Method::Compound] {
            let p = StabilityProblem::new(
                pot.clone(),
                Tube::with_ratio(2.0).unwrap(),
                Sign::Tensile,
                Faces::Free,
                m,
            )
            .unwrap();
            let s = ThresholdSettings {
                method,
                ..Default::default()
            };
            g.bench_function(format!("{}_m{}_{:?}", pot.name(), m, method), |b| {
                b.iter(|| critical_amplitude(black_box(&p), &s).unwrap())
            });
        }
    }
    g.finish();
}

fn chart(c: &mut Criterion) {
    let mut g = c.benchmark_group("instability_chart");
    g.sample_size(10).measurement_time(Duration::from_secs(60));
    let ratios = parse_ratios("1.1:4:100").unwrap();
    g.bench_function("3pot_x_2sign_x_100ratio_x_m2-40", |b| {
        b.iter(|| {
            for pot in Potential::builtins() {
                for sign in Sign::both() {
                    let p = StabilityProblem::new(
                        pot.clone(),
                        Tube::with_ratio(2.0).unwrap(),
                        sign,
                        Faces::Free,
                        2,
                    )
                    .unwrap();
                    black_box(
                        sweep_ratios(&p, &ratios, 2, 40, &ThresholdSettings::default(), &|| {})
                            .unwrap(),
                    );
                }
            }
        })
    });
    g.finish();
}

criterion_group!(benches, single_solves, chart);
criterion_main!(benches);
