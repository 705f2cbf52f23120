//! Collocation against compound and Riccati on one case, with times (issue 10).
//! `cargo run --release --example collocation_check -- RATIO M [free|clamped] [potential] [tensile|compressive]`
use restube::model::{Potential, Tube};
use restube::stability::*;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let ratio: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let m: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(6);
    let faces = match args.get(3).map(|s| s.as_str()) {
        Some("free") => Faces::Free,
        _ => Faces::Clamped,
    };
    let potential = match args.get(4).map(|s| s.as_str()) {
        Some("parabolic") => Potential::Parabolic,
        Some("logarithmic") => Potential::Logarithmic,
        _ => Potential::Exponential,
    };
    let sign = match args.get(5).map(|s| s.as_str()) {
        Some("compressive") => Sign::Compressive,
        _ => Sign::Tensile,
    };
    let skip_compound = args.get(6).is_some();
    let tube = Tube::with_ratio(ratio).expect("Ro/Ri > 1");
    let p = StabilityProblem::new(potential, tube, sign, faces, m).expect("valid problem");
    let base = ThresholdSettings::for_scene_bound(None, DEFAULT_ACCURACY);
    let mut roots = vec![];
    for method in [Method::Collocation, Method::Riccati, Method::Compound] {
        if skip_compound && method == Method::Compound {
            continue;
        }
        let s = ThresholdSettings { method, ..base };
        let t = Instant::now();
        let a = critical_amplitude(&p, &s);
        println!("{method:?}: {a:?} in {:.4} s", t.elapsed().as_secs_f64());
        roots.push(a.ok().flatten());
    }
    if let Some(a) = roots[0] {
        let t = Instant::now();
        let e = collocation_integrate(&p, p.sign.factor() * a * 0.9, base.riccati.rtol, true);
        println!(
            "one collocation evaluation at 0.9 alpha_c: {:?} subdomains, {:.5} s",
            e.map(|e| e.steps),
            t.elapsed().as_secs_f64()
        );
    }
}
