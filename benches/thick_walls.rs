//! Thick, stiff walls (issue 10, run with `cargo bench --bench thick_walls`):
//!
//! - the exponential tensile clamped scan at Ro/Ri = 10, m = 2..40 (the 44 s case), the
//!   range fixed (no bracketing past it), at the default accuracy and automatic alpha_max;
//! - the slowest single thick-wall solve of the Ro/Ri <= 10 grid: exponential tensile, free
//!   faces, Ro/Ri = 10, m = 2 (the Riccati margin is cancellation noise there and the search
//!   finishes with the compound method).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use restube::model::{Potential, Tube};
use restube::stability::{
    critical_amplitude, scan_modes, Faces, Sign, StabilityProblem, ThresholdSettings,
    DEFAULT_ACCURACY,
};
use std::time::Duration;

fn exponential(faces: Faces, m: u32) -> StabilityProblem {
    StabilityProblem::new(
        Potential::Exponential,
        Tube::with_ratio(10.0).unwrap(),
        Sign::Tensile,
        faces,
        m,
    )
    .unwrap()
}

fn thick_walls(c: &mut Criterion) {
    let mut g = c.benchmark_group("thick_walls");
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    let s = ThresholdSettings::for_scene_bound(None, DEFAULT_ACCURACY);
    let p = exponential(Faces::Clamped, 2);
    g.bench_function("exponential_tensile_clamped_10_m2-40", |b| {
        b.iter(|| scan_modes(black_box(&p), 2, 40, &s).unwrap())
    });
    let p = exponential(Faces::Free, 2);
    g.bench_function("worst_solve_exponential_tensile_free_10_m2", |b| {
        b.iter(|| critical_amplitude(black_box(&p), &s).unwrap())
    });
    g.finish();
}

criterion_group!(benches, thick_walls);
criterion_main!(benches);
