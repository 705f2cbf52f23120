//! Probe of a stiff exponential wall: bound, exponent integral, evaluations by each method.
//! `cargo run --release --example stiff_probe -- RATIO M free|clamped tensile|compressive [ALPHA...]`
#[path = "common/stiff_wall.rs"]
mod stiff_wall;
use restube::stability::*;
use std::time::Instant;
fn main() {
    let (a, ratio, m, faces) = stiff_wall::wall_args((10.0, 2, Faces::Clamped));
    let sign = if a[4] == "tensile" {
        Sign::Tensile
    } else {
        Sign::Compressive
    };
    let p = stiff_wall::exponential(ratio, m, faces, sign);
    let s = ThresholdSettings::for_scene_bound(None, DEFAULT_ACCURACY);
    println!(
        "guess {:?} bound {:e} biot {:?} span {:?}",
        p.initial_guess(),
        s.bound(&p),
        p.biot_amplitude(),
        p.integration_span()
    );
    if let Some(a) = std::env::var("PROFILE")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
    {
        profile(&p, a);
    }
    if std::env::var_os("CONFIRM").is_some() {
        // The Riccati answer (at 1e-12, else the default accuracy) checked by compound_confirm.
        let t = Instant::now();
        let answer = critical_amplitude(&p, &ThresholdSettings::for_scene_bound(None, 1e-12))
            .or_else(|_| critical_amplitude(&p, &s));
        let tr = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let c = answer.clone().map(|a| compound_confirm(&p, a, s.bound(&p)));
        println!(
            "m = {m}: Riccati {answer:?} ({tr:.2} s), compound {c:?} ({:.2} s)",
            t.elapsed().as_secs_f64()
        );
        return;
    }
    if std::env::var_os("SEARCH").is_some() {
        let acc: f64 = std::env::var("ACC")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(DEFAULT_ACCURACY);
        let base = ThresholdSettings::for_scene_bound(None, acc);
        for which in std::env::var("WHICH").unwrap_or("rcl".into()).chars() {
            let method = match which {
                'c' => Method::Compound,
                'l' => Method::Collocation,
                _ => Method::Riccati,
            };
            let t = Instant::now();
            let r = critical_amplitude(&p, &ThresholdSettings { method, ..base });
            println!("{method:?}: {r:?} ({:.2} s)", t.elapsed().as_secs_f64());
        }
        return;
    }
    let rtol: f64 = std::env::var("RTOL")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1e-10);
    for x in &a[5..] {
        let alpha: f64 = sign.factor() * x.parse::<f64>().unwrap();
        for which in std::env::var("WHICH").unwrap_or("rcl".into()).chars() {
            let t = Instant::now();
            let r = match which {
                'c' => format!("{:?}", compound_integrate(&p, alpha, rtol, false)),
                'l' => format!("{:?}", collocation_integrate(&p, alpha, rtol, false)),
                'v' => format!("{:?}", compound_verdict(&p, alpha)),
                'f' => format!("{:?}", compound_confirm(&p, Some(alpha.abs()), s.bound(&p))),
                'p' => format!("{:?}", compound_integrate_in(&p, alpha, rtol, false, false)),
                _ => {
                    let e = integrate_impedance(
                        &p,
                        alpha,
                        &RiccatiSettings {
                            rtol,
                            ..RiccatiSettings::default()
                        },
                        None,
                    );
                    format!(
                        "margin {:+.6e} poles {} steps {}",
                        e.margin, e.poles, e.steps
                    )
                }
            };
            println!(
                "alpha {alpha:e} {which}: {r} ({:.2} s)",
                t.elapsed().as_secs_f64()
            );
        }
    }
}

/// PROFILE=alpha: the stresses and Stroh exponents (plain blocks) along the wall.
#[allow(dead_code)]
pub fn profile(p: &StabilityProblem, alpha: f64) {
    let (ri, ro) = (p.tube.r_inner, p.tube.r_outer);
    for k in 0..=40 {
        let r = ri * (ro / ri).powf(k as f64 / 40.0);
        let n = p.stroh(alpha, r.ln()).full();
        let mut pp = 0.0;
        for i in 0..4 {
            for j in i + 1..4 {
                pp += n[i][i] * n[j][j] - n[i][j] * n[j][i];
            }
        }
        let nm = nalgebra::Matrix4::from_fn(|i, j| n[i][j]);
        let q = nm.determinant();
        let disc = pp * pp - 4.0 * q;
        let ev = nm.complex_eigenvalues();
        let mut re: Vec<f64> = ev.iter().map(|z| z.re).collect();
        re.sort_by(|a, b| b.total_cmp(a));
        let re = format!("{:.3e} {:.3e} {:.3e} {:.3e}", re[0], re[1], re[2], re[3]);

        let pv = p.potential.eval(&p.tube, alpha, r);
        println!("R {r:8.4} tau_rr {:+.3e} tau_tt {:+.3e} p {pp:+.3e} q {q:+.3e} disc {disc:+.2e} Re(lambda) {re}", pv.f / r, pv.df);
    }
}
