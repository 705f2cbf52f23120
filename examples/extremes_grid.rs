//! The extremes grid: every potential, sign and face condition, m from 2 to 40, each threshold by
//! one method and checked by the compound-matrix method, with the time of each solve:
//!
//! ```text
//! cargo run --release --example extremes_grid [riccati|collocation] [ACCURACY]
//! GRID_POTENTIAL=exponential GRID_RATIOS=10 cargo run --release --example extremes_grid
//! ```
//!
//! - `riccati` (default): walls from Ro/Ri = 1.05 to 20 (50 for parabolic and logarithmic), the
//!   default method against the compound one;
//! - `collocation`: the thick-wall grid of issue 10, Ro/Ri = 10, 20 (and 50), the multidomain
//!   Chebyshev collocation against the compound method (the cases it declines, too stiff for its
//!   subdomain budget, are listed).
//!
//! Prints one line per (case, m) and a summary: the worst relative disagreement, the slowest
//! solves, the declined cases, and every case where the methods disagree on whether a threshold
//! exists. Where the compound search runs out of steps (`riccati` mode), the Riccati answer at
//! accuracy 1e-12 (else the default one) is checked by `compound_confirm` instead (listed as
//! confirmed; the time of the confirmation includes the fine Riccati search).
use restube::model::{Potential, Tube};
use restube::stability::{
    compound_confirm, critical_amplitude, Faces, Method, Sign, StabilityProblem, ThresholdError,
    ThresholdSettings,
};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let method = match args.get(1).map(String::as_str) {
        None | Some("riccati") => Method::Riccati,
        Some("collocation") => Method::Collocation,
        Some(other) => {
            eprintln!("extremes_grid: the method is riccati or collocation, not {other:?}");
            std::process::exit(2);
        }
    };
    let accuracy: f64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(1e-10);
    let ms = [2u32, 3, 4, 5, 6, 8, 12, 20, 40];
    let mut worst = (0.0f64, String::new());
    let mut slowest = (0.0f64, String::new());
    let mut declined = Vec::new();
    let mut confirmed = Vec::new();
    let mut problems = Vec::new();
    // Optional filters: GRID_POTENTIAL=exponential, GRID_RATIOS=10,20.
    let only_pot = std::env::var("GRID_POTENTIAL").ok();
    let only_ratios: Option<Vec<f64>> = std::env::var("GRID_RATIOS")
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect());
    for pot in Potential::builtins() {
        if only_pot.as_deref().is_some_and(|n| n != pot.name()) {
            continue;
        }
        let ratios: &[f64] = match (method, &pot) {
            (Method::Collocation, Potential::Exponential) => &[10.0, 20.0],
            (Method::Collocation, _) => &[10.0, 20.0, 50.0],
            (_, Potential::Exponential) => &[1.05, 2.0, 5.0, 10.0, 20.0],
            _ => &[1.05, 2.0, 5.0, 10.0, 20.0, 50.0],
        };
        for sign in Sign::both() {
            for faces in [Faces::Free, Faces::Clamped] {
                for &ratio in ratios {
                    if only_ratios.as_ref().is_some_and(|r| !r.contains(&ratio)) {
                        continue;
                    }
                    for &m in &ms {
                        let p = StabilityProblem::new(
                            pot.clone(),
                            Tube::with_ratio(ratio).unwrap(),
                            sign,
                            faces,
                            m,
                        )
                        .unwrap();
                        let name = format!(
                            "{} {} {} Ro/Ri={ratio} m={m}",
                            pot.name(),
                            sign.name(),
                            faces.name()
                        );
                        let s = ThresholdSettings {
                            method,
                            ..ThresholdSettings::for_scene_bound(None, accuracy)
                        };
                        let t0 = Instant::now();
                        let r = critical_amplitude(&p, &s);
                        let tr = t0.elapsed().as_secs_f64();
                        if method == Method::Collocation && r.is_err() {
                            declined.push(name.clone());
                            println!("{name}: collocation declined ({:.1} ms)", tr * 1e3);
                            continue;
                        }
                        let t0 = Instant::now();
                        let c = critical_amplitude(
                            &p,
                            &ThresholdSettings {
                                method: Method::Compound,
                                ..s
                            },
                        );
                        let tc = t0.elapsed().as_secs_f64();
                        // Where the compound search runs out of steps (the stiff outer layer of
                        // exponential tensile walls), its check without a search: the Riccati
                        // answer at accuracy 1e-12 bracketed, or certified none below the bound.
                        if method == Method::Riccati
                            && matches!(c, Err(ThresholdError::Integration { .. }))
                        {
                            let t0 = Instant::now();
                            let fine = ThresholdSettings::for_scene_bound(None, 1e-12);
                            // (the default-accuracy answer where the fine search runs out of
                            // steps)
                            let answer = critical_amplitude(&p, &fine).or_else(|_| r.clone());
                            let line = match answer {
                                Ok(answer) => match compound_confirm(&p, answer, fine.bound(&p)) {
                                    Ok(how) => format!("{answer:?} {how:?}"),
                                    Err(e) => {
                                        problems.push(format!("{name}: {answer:?}: {e}"));
                                        format!("{answer:?}: compound: {e}")
                                    }
                                },
                                Err(e) => {
                                    problems.push(format!("{name}: Riccati: {e}"));
                                    format!("Riccati: {e}")
                                }
                            };
                            confirmed.push(name.clone());
                            println!(
                                "{name}: {line}  {method:?} {:.1} ms, compound search {:.1} ms, confirmation {:.1} ms",
                                tr * 1e3,
                                tc * 1e3,
                                t0.elapsed().as_secs_f64() * 1e3
                            );
                            continue;
                        }
                        let line = match (&r, &c) {
                            (Ok(Some(a)), Ok(Some(b))) => {
                                let d = ((a - b) / a).abs();
                                if d > worst.0 {
                                    worst = (d, name.clone());
                                }
                                format!("{a:.10e} {b:.10e} rel {d:.1e}")
                            }
                            (Ok(None), Ok(None)) => "none none".to_string(),
                            _ => {
                                problems.push(format!("{name}: {r:?} vs {c:?}"));
                                format!("{r:?} vs {c:?}")
                            }
                        };
                        if tr > slowest.0 {
                            slowest = (tr, name.clone());
                        }
                        println!(
                            "{name}: {line}  {method:?} {:.1} ms, compound {:.1} ms",
                            tr * 1e3,
                            tc * 1e3
                        );
                    }
                }
            }
        }
    }
    println!("worst disagreement {:.2e} at {}", worst.0, worst.1);
    println!(
        "slowest {method:?} solve {:.1} ms at {}",
        slowest.0 * 1e3,
        slowest.1
    );
    for c in &confirmed {
        println!("CONFIRMED WITHOUT A COMPOUND SEARCH: {c}");
    }
    for d in &declined {
        println!("DECLINED: {d}");
    }
    for p in &problems {
        println!("DISAGREE: {p}");
    }
}
