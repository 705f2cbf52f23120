//! One collocation and one compound evaluation at given alpha (issue 10 diagnostics).
//! `cargo run --release --example collocation_eval -- RATIO M free|clamped ALPHA`
#[path = "common/stiff_wall.rs"]
mod stiff_wall;
use restube::stability::*;
use std::time::Instant;
fn main() {
    let (a, ratio, m, faces) = stiff_wall::wall_args((10.0, 2, Faces::Clamped));
    let alpha: f64 = a[4].parse().unwrap();
    let sign = if alpha > 0.0 {
        Sign::Tensile
    } else {
        Sign::Compressive
    };
    let p = stiff_wall::exponential(ratio, m, faces, sign);
    for f in [1.0 - 1e-6, 1.0, 1.0 + 1e-6] {
        let t = Instant::now();
        let c = collocation_integrate(&p, alpha * f, 1e-10, false);
        let tc = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let d = compound_integrate(&p, alpha * f, 1e-10, false);
        println!(
            "{:.12e}: collocation {:?} {tc:.3} s | compound {:?} {:.3} s",
            alpha * f,
            c,
            d,
            t.elapsed().as_secs_f64()
        );
    }
    let base = ThresholdSettings::for_scene_bound(None, DEFAULT_ACCURACY);
    for method in [Method::Collocation, Method::Compound] {
        let t = Instant::now();
        let r = critical_amplitude_from(
            &p,
            &ThresholdSettings { method, ..base },
            alpha.abs(),
            1.0 + 1e-6,
        );
        println!(
            "{method:?} search from alpha, bracket 1e-6: {r:?} {:.3} s",
            t.elapsed().as_secs_f64()
        );
    }
}
