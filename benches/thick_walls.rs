//! Thick, stiff walls (issue 10, run with `cargo bench --bench thick_walls`):
//!
//! - the exponential tensile clamped scan at Ro/Ri = 10, m = 2..40 (the 44 s case), the
//!   range fixed (no bracketing past it), at the default accuracy and automatic alpha_max;
//! - the slowest single thick-wall solve of the Ro/Ri <= 10 grid when the bench was written:
//!   exponential tensile, free faces, Ro/Ri = 10, m = 2;
//! - at Ro/Ri = 20 (`examples/search_grid.rs`): the slowest solve of the grid before the
//!   direction switch (free, m = 5; `stability/threshold.rs`, REVERSE_WIDTH), two of the
//!   slowest after it (free m = 3, clamped m = 10), a "none below alpha_max" (clamped, m = 2: its
//!   confirming evaluation at alpha_max crosses the thin layer where the principal stresses
//!   cross, `stability/crossing.rs`), the pole-set thresholds of clamped m = 7 and 8 (off
//!   the grid; placed again with the diagonal tolerance, `threshold.rs` pole_threshold_refined),
//!   and free m = 2, the grid's slowest since its root is placed again with the small diagonal
//!   entries controlled (`margin_threshold_refined`).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use restube::model::{Potential, Tube};
use restube::stability::{
    critical_amplitude, scan_modes, Faces, Sign, StabilityProblem, ThresholdSettings,
    DEFAULT_ACCURACY,
};
use std::time::Duration;

fn exponential(faces: Faces, m: u32) -> StabilityProblem {
    exponential_at(10.0, faces, m)
}

fn exponential_at(ratio: f64, faces: Faces, m: u32) -> StabilityProblem {
    StabilityProblem::new(
        Potential::Exponential,
        Tube::with_ratio(ratio).unwrap(),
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
    for (name, faces, m) in [
        ("worst_solve_exponential_tensile_free_20_m5", Faces::Free, 5),
        // The grid's slowest solve since session 12 (its root placed again with the small
        // diagonal entries controlled: 3.9e-8 -> 3.7e-10 off the 1e-13 reference).
        ("exponential_tensile_free_20_m2", Faces::Free, 2),
        ("exponential_tensile_free_20_m3", Faces::Free, 3),
        ("exponential_tensile_clamped_20_m10", Faces::Clamped, 10),
        ("none_exponential_tensile_clamped_20_m2", Faces::Clamped, 2),
        (
            "pole_set_exponential_tensile_clamped_20_m7",
            Faces::Clamped,
            7,
        ),
        (
            "pole_set_exponential_tensile_clamped_20_m8",
            Faces::Clamped,
            8,
        ),
    ] {
        let p = exponential_at(20.0, faces, m);
        g.bench_function(name, |b| {
            b.iter(|| critical_amplitude(black_box(&p), &s).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, thick_walls);
criterion_main!(benches);
