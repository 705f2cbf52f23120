//! The compound-matrix end functional at given amplitudes (exponential tensile), for checking a
//! Riccati verdict: `cargo run --release --example compound_at -- RATIO M free|clamped RTOL ALPHA...`
#[path = "common/stiff_wall.rs"]
mod stiff_wall;
use restube::stability::*;

fn main() {
    let (a, ratio, m, faces) = stiff_wall::wall_args((10.0, 2, Faces::Free));
    let rtol: f64 = a[4].parse().unwrap();
    let p = stiff_wall::exponential(ratio, m, faces, Sign::Tensile);
    let reference = compound_integrate(&p, 1e-9, rtol, false).map(|e| e.value.signum());
    println!("reference sign {reference:?}");
    for s in &a[5..] {
        let alpha: f64 = s.parse().unwrap();
        let t = std::time::Instant::now();
        let c = compound_integrate(&p, alpha, rtol, false);
        let r = integrate_impedance(
            &p,
            alpha,
            &RiccatiSettings {
                rtol,
                ..RiccatiSettings::default()
            },
            None,
        );
        println!(
            "alpha {alpha}: compound {c:?} | Riccati margin {:+.6e} poles {} steps {} ({:.2} s)",
            r.margin,
            r.poles,
            r.steps,
            t.elapsed().as_secs_f64()
        );
    }
}
