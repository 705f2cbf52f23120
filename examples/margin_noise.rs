//! The Riccati margin near a thick-wall threshold, at several integrator tolerances (issue 10):
//! how noisy it is, and where along the wall the trajectory goes.
//!
//! `cargo run --release --example margin_noise -- RATIO M [free|clamped] ALPHA_C`
#[path = "common/stiff_wall.rs"]
mod stiff_wall;
use restube::stability::riccati::Node;
use restube::stability::*;

fn main() {
    let (args, ratio, m, faces) = stiff_wall::wall_args((10.0, 2, Faces::Free));
    let ac: f64 = args
        .get(4)
        .and_then(|s| s.parse().ok())
        .unwrap_or(135.07415632);
    let p = stiff_wall::exponential(ratio, m, faces, Sign::Tensile);
    println!("span {:?}", p.integration_span());
    let limits: Vec<f64> = std::env::var("LIMITS")
        .ok()
        .map(|v| v.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or(vec![1e2]);
    for &chart_limit in &limits {
        for rtol in [1e-8, 1e-10, 1e-12] {
            let st = RiccatiSettings {
                rtol,
                chart_limit,
                offset_charts: std::env::var("OFFSETS").map_or(true, |v| v != "0"),
                ..RiccatiSettings::default()
            };
            println!("chart_limit {chart_limit:e}");
            let ds: Vec<f64> = std::env::var("DS")
                .ok()
                .map(|v| v.split(',').map(|x| x.parse().unwrap()).collect())
                .unwrap_or(vec![
                    -1e-4, -1e-5, -1e-6, -1e-7, 0.0, 1e-7, 1e-6, 1e-5, 1e-4,
                ]);
            for &k in &ds {
                let a = ac * (1.0 + k);
                let e = integrate_impedance(&p, a, &st, None);
                println!(
                    "rtol {rtol:.0e} d {k:+.0e}: margin {:+.6e} poles {} steps {} D {:?}",
                    e.margin, e.poles, e.steps, e.stiffness
                );
            }
        }
    }
    if std::env::var("TRAJ").is_err() {
        return;
    }
    let mut traj: Vec<Node> = Vec::new();
    let st = RiccatiSettings {
        rtol: 1e-10,
        ..RiccatiSettings::default()
    };
    let e = integrate_impedance(&p, ac, &st, Some(&mut traj));
    println!("trajectory: {} nodes, margin {:+.4e}", traj.len(), e.margin);
    let step = (traj.len() / 100).max(1);
    for (i, n) in traj.iter().enumerate() {
        if i % step == 0 || i + 1 == traj.len() {
            let sh = p.stroh_shifted(ac, n.s, true).1;
            let zn = sh.iter().fold(1.0 + m as f64, |a: f64, v| a.max(v.abs()));
            let z = match n.chart {
                restube::stability::riccati::Chart::Impedance => n.x,
                _ => {
                    let y = n.x;
                    let det = y[0] * y[2] - y[1] * y[1];
                    [y[2] / det + n.offset, -y[1] / det, y[0] / det + n.offset]
                }
            };
            let (lo, hi) = restube::stability::riccati::sym_eigenvalues(&z);
            println!(
                "R {:.6} {:?} {} zn {:.3e} eig(Z~)/zn {:+.3e} {:+.3e}",
                n.s.exp(),
                n.chart,
                n.offset,
                zn,
                lo / zn,
                hi / zn
            );
        }
    }
}
