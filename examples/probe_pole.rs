//! Where the first pole of Z lies near a threshold decided by a pole's entry (issue 10): the
//! Riccati margin and the position (s = ln R) of the first pole at alpha_c (1 + d), at the
//! coarse and the default integrator tolerance, for the exponential potential, tensile:
//!
//! ```text
//! cargo run --release --example probe_pole -- RATIO M [free|clamped] ALPHA_C [D,D,...]
//! cargo run --release --example probe_pole -- 10 20 clamped 7.224434723135321e-3
//! ```
//!
//! Above such a threshold the pole lies inside the wall and moves toward the end face as d
//! falls, ln d nearly linear in its position: the law `threshold.rs` (`pole_entry_estimate`)
//! steps by.
#[path = "common/stiff_wall.rs"]
mod stiff_wall;
use restube::stability::*;

fn main() {
    let (args, ratio, m, faces) = stiff_wall::wall_args((10.0, 20, Faces::Clamped));
    let ac: f64 = args
        .get(4)
        .and_then(|s| s.parse().ok())
        .unwrap_or(7.224434723135321e-3);
    let ds: Vec<f64> = args
        .get(5)
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or(vec![
            -1e-9, 1e-11, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3,
        ]);
    let p = stiff_wall::exponential(ratio, m, faces, Sign::Tensile);
    println!(
        "span (start, end, clamped start) {:?}",
        p.integration_span()
    );
    // The coarse stage's tolerance (`COARSE_RTOL`) and the default one.
    for rtol in [1e-6, DEFAULT_ACCURACY] {
        for &d in &ds {
            let st = RiccatiSettings {
                rtol,
                stop_at_pole: true,
                ..RiccatiSettings::default()
            };
            let e = integrate_impedance(&p, ac * (1.0 + d), &st, None);
            println!(
                "rtol {rtol:.0e} d {d:+.0e}: margin {:+.6e}, poles {}, first pole at s = {:.8}, {} steps",
                e.margin, e.poles, e.pole_at, e.steps
            );
        }
    }
}
