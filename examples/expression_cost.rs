//! The cost of a user expression against the built-in potential it equals, measured interleaved
//! (built-in, expression, built-in, ...) so that a shared machine's load falls on both alike:
//! `cargo run --release --example expression_cost`. Prints the median time of the scan
//! m = 2..60 at Ro/Ri = 2 for each and their ratio (the goal: at most 2x). The criterion
//! version is `cargo bench --bench expression`.

use restube::model::{Potential, Tube};
use restube::stability::{scan_modes, Faces, Sign, StabilityProblem, ThresholdSettings};
use std::time::Instant;

fn main() {
    let cases = [
        ("logarithmic", "alpha*mu*R*log(R/Ri)*log(R/Ro)"),
        ("parabolic", "alpha*mu*R*(R-Ri)*(R-Ro)/Ri^2"),
        ("exponential", "alpha*mu*R*(exp(R/Ri-1)-1)*(exp(R/Ro-1)-1)"),
    ];
    let s = ThresholdSettings::default();
    println!(
        "{:<12} {:>12} {:>14} {:>8}",
        "potential", "built-in ms", "expression ms", "ratio"
    );
    for (builtin, expr) in cases {
        let problem = |text: &str| {
            StabilityProblem::new(
                Potential::parse(text).unwrap(),
                Tube::with_ratio(2.0).unwrap(),
                Sign::Tensile,
                Faces::Free,
                2,
            )
            .unwrap()
        };
        let (pb, pe) = (problem(builtin), problem(expr));
        let (a, b) = (
            scan_modes(&pb, 2, 60, &s).unwrap(),
            scan_modes(&pe, 2, 60, &s).unwrap(),
        );
        let agree = a.modes.iter().zip(&b.modes).all(|(x, y)| {
            (x.alpha.unwrap() - y.alpha.unwrap()).abs() < 1e-9 * x.alpha.unwrap().abs()
        });
        let (mut tb, mut te, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..15 {
            let t = Instant::now();
            std::hint::black_box(scan_modes(&pb, 2, 60, &s).unwrap());
            let b = t.elapsed().as_secs_f64();
            let t = Instant::now();
            std::hint::black_box(scan_modes(&pe, 2, 60, &s).unwrap());
            let e = t.elapsed().as_secs_f64();
            tb.push(b);
            te.push(e);
            ratios.push(e / b);
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        println!(
            "{builtin:<12} {:>12.1} {:>14.1} {:>7.2}x{}",
            1e3 * median(&mut tb),
            1e3 * median(&mut te),
            median(&mut ratios),
            if agree { "" } else { "  (thresholds differ!)" }
        );
    }
}
