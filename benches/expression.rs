//! A user expression against the built-in potential it equals (`cargo bench --bench expression`):
//! the scan m = 2..60 at Ro/Ri = 2 for each built-in and its expression. The ratio of the two
//! medians is the cost of an expression (the goal: at most 2x).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use restube::model::{Potential, Tube};
use restube::stability::{scan_modes, Faces, Sign, StabilityProblem, ThresholdSettings};
use std::time::Duration;

fn scans(c: &mut Criterion) {
    let mut g = c.benchmark_group("scan_m2-60");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let cases = [
        ("logarithmic", "alpha*mu*R*log(R/Ri)*log(R/Ro)"),
        ("parabolic", "alpha*mu*R*(R-Ri)*(R-Ro)/Ri^2"),
        ("exponential", "alpha*mu*R*(exp(R/Ri-1)-1)*(exp(R/Ro-1)-1)"),
    ];
    for (builtin, expr) in cases {
        for (label, text) in [("builtin", builtin), ("expression", expr)] {
            let pot = Potential::parse(text).unwrap();
            let p = StabilityProblem::new(
                pot,
                Tube::with_ratio(2.0).unwrap(),
                Sign::Tensile,
                Faces::Free,
                2,
            )
            .unwrap();
            let s = ThresholdSettings::default();
            g.bench_function(format!("{builtin}_{label}"), |b| {
                b.iter(|| scan_modes(black_box(&p), 2, 60, &s).unwrap())
            });
        }
    }
    g.finish();
}

criterion_group!(benches, scans);
criterion_main!(benches);
