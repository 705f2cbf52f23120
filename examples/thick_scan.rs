//! The exponential tensile scan at one ratio, m by m, with times (issue 10).
//! `cargo run --release --example thick_scan -- RATIO [free|clamped] [M_MIN M_MAX]`
use restube::model::{Potential, Tube};
use restube::stability::*;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let ratio: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let faces = match args.get(2).map(|s| s.as_str()) {
        Some("free") => Faces::Free,
        _ => Faces::Clamped,
    };
    let m0: u32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(2);
    let m1: u32 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(40);
    let p = StabilityProblem::new(
        Potential::Exponential,
        Tube::with_ratio(ratio).unwrap(),
        Sign::Tensile,
        faces,
        m0,
    )
    .unwrap();
    let s = ThresholdSettings::for_scene_bound(None, DEFAULT_ACCURACY);
    let t0 = Instant::now();
    for m in m0..=m1 {
        let t = Instant::now();
        let a = critical_amplitude(&p.with_m(m), &s);
        println!("m = {m}: {a:?} {:.3} s", t.elapsed().as_secs_f64());
    }
    println!("total {:.2} s", t0.elapsed().as_secs_f64());
}
