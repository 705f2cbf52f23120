//! Where a thick-wall threshold solve spends its time: the critical amplitude by each method, and
//! the integration steps and time of one stability evaluation near it (issue 10).
//!
//! `cargo run --release --example thick_profile -- RATIO M [free|clamped] [parabolic|logarithmic|exponential]`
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
    let tube = Tube::with_ratio(ratio).expect("Ro/Ri > 1");
    let p = StabilityProblem::new(potential, tube, Sign::Tensile, faces, m).expect("valid problem");
    let base = ThresholdSettings::for_scene_bound(None, DEFAULT_ACCURACY);
    let mut alpha_c = 1.0;
    for method in [Method::Riccati, Method::Compound] {
        let s = ThresholdSettings { method, ..base };
        let t = Instant::now();
        let a = critical_amplitude(&p, &s);
        println!("{method:?}: {a:?} in {:.3} s", t.elapsed().as_secs_f64());
        if let Ok(Some(a)) = a {
            alpha_c = a;
        }
    }
    let riccati = RiccatiSettings {
        stop_at_pole: true,
        ..base.riccati
    };
    for f in [0.1, 0.9, 1.0 - 1e-6, 1.0 + 1e-6, 2.0] {
        let alpha = alpha_c * f;
        let t = Instant::now();
        let e = integrate_impedance(&p, alpha, &riccati, None);
        let tr = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let c = compound_integrate(&p, alpha, base.riccati.rtol, true);
        let tc = t.elapsed().as_secs_f64();
        println!(
            "alpha {alpha:.10e}: Riccati margin {:+.4e}, {} poles, {} steps, {:.4} s | compound {:?} steps, {:.4} s",
            e.margin,
            e.poles,
            e.steps,
            tr,
            c.map(|c| c.steps),
            tc
        );
    }
}
