//! A pole-set threshold against the integration tolerance (issue 10; exponential tensile):
//! the Riccati verdict (margin, poles, first pole's position s = ln R; `r`, or `v` from the
//! wrinkling face) and the compound (plain `p`, balanced `b` variables) and collocation (`l`)
//! ends at alpha_c (1 + d), chosen by `WHICH` (default `r`), at each tolerance:
//!
//! ```text
//! cargo run --release --example pole_convergence -- RATIO M free|clamped ALPHA_C D,D,.. RTOL,RTOL,..
//! BISECT=1e-6 cargo run --release --example pole_convergence -- 20 8 clamped 1.4045135 0 1e-10,1e-11
//! ```
//!
//! `BISECT=W`: instead, the threshold at each tolerance by bisection on the verdict from
//! alpha_c (1 -+ W) to 1e-12 relative: the Riccati one, with `METHOD=p|b` the compound one,
//! with `METHOD=reverse` that of the Riccati integration from the wrinkling face to the clamped
//! one (`RiccatiSettings::reverse`; unstable: a pole in the wall).
//! `DIAGONAL=1`: the Riccati integrations control each diagonal entry of a compliance chart
//! relative to itself (`DiagonalControl::Own`); `DIAGONAL=floor`: only those below its floor
//! (`DiagonalControl::Floor`).
//! `RI=r` scales the wall to the inner radius r: the model depends on R/Ri only, so the exact
//! thresholds are the same and only the rounding differs.
#[path = "common/stiff_wall.rs"]
mod stiff_wall;
use restube::stability::*;

/// `DIAGONAL`: unset, `floor`, or anything else (own).
fn diagonal_control() -> DiagonalControl {
    match std::env::var("DIAGONAL").as_deref() {
        Err(_) => DiagonalControl::Plain,
        Ok("floor") => DiagonalControl::Floor,
        Ok(_) => DiagonalControl::Own,
    }
}

fn list(s: Option<&String>) -> Vec<f64> {
    s.map(|v| v.split(',').filter_map(|x| x.parse().ok()).collect())
        .unwrap_or_default()
}

fn main() {
    let (a, ratio, m, faces) = stiff_wall::wall_args((10.0, 2, Faces::Clamped));
    let ac: f64 = a[4].parse().unwrap();
    let (ds, rtols) = (list(a.get(5)), list(a.get(6)));
    let which = std::env::var("WHICH").unwrap_or("r".into());
    let mut p = stiff_wall::exponential(ratio, m, faces, Sign::Tensile);
    // RI=r: the same wall scaled to an inner radius r (the model depends on R/Ri only, so the
    // exact threshold is the same; the rounding of the positions is not).
    if let Some(ri) = std::env::var("RI").ok().and_then(|v| v.parse::<f64>().ok()) {
        p.tube = restube::model::Tube::new(ri, ratio * ri, 1.0).expect("a valid tube");
    }
    if let Some(w) = std::env::var("BISECT")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
    {
        bisect(&p, ac, w, &rtols);
        return;
    }
    for &rtol in &rtols {
        for &d in &ds {
            let alpha = ac * (1.0 + d);
            let t = std::time::Instant::now();
            let mut line = format!("rtol {rtol:.0e} d {d:+.1e}:");
            // r: the Riccati integration, v: the same from the wrinkling face.
            for (c, reverse) in [('r', false), ('v', true)] {
                if which.contains(c) {
                    let st = RiccatiSettings {
                        rtol,
                        stop_at_pole: std::env::var_os("THROUGH").is_none(),
                        max_steps: 5_000_000,
                        reverse,
                        diagonal: diagonal_control(),
                        ..RiccatiSettings::default()
                    };
                    let e = integrate_impedance(&p, alpha, &st, None);
                    line += &format!(
                        " | {c} margin {:+.9e} poles {} at s {:.8} steps {} stiffness {:?}",
                        e.margin, e.poles, e.pole_at, e.steps, e.stiffness
                    );
                }
            }
            for (c, balanced) in [('p', false), ('b', true)] {
                if which.contains(c) {
                    let e = compound_integrate_in(&p, alpha, rtol, false, balanced);
                    line += &format!(" | {c} {e:?}");
                }
            }
            if which.contains('l') {
                let e = collocation_integrate(&p, alpha, rtol, false);
                line += &format!(" | l {e:?}");
            }
            println!("{line} ({:.2} s)", t.elapsed().as_secs_f64());
        }
    }
}

/// The threshold at each tolerance by bisection from alpha_c (1 -+ w) (see the header).
fn bisect(p: &StabilityProblem, ac: f64, w: f64, rtols: &[f64]) {
    for &rtol in rtols {
        let t = std::time::Instant::now();
        let st = RiccatiSettings {
            rtol,
            stop_at_pole: true,
            max_steps: 20_000_000,
            diagonal: diagonal_control(),
            ..RiccatiSettings::default()
        };
        let method = std::env::var("METHOD").unwrap_or_default();
        let (compound, balanced) = (method == "p" || method == "b", method == "b");
        let c = |a: f64| {
            compound_integrate_in(p, a, rtol, false, balanced)
                .unwrap_or_else(|| panic!("the compound integration did not finish at {a}"))
        };
        let reference = compound.then(|| c(1e-9));
        // METHOD=reverse: the Riccati integration from the wrinkling face (unstable: a pole).
        let reverse = RiccatiSettings {
            reverse: true,
            ..st
        };
        let unstable = |a: f64| match &reference {
            Some(r) => c(a).unstable_against(r),
            None if method == "reverse" => integrate_impedance(p, a, &reverse, None).poles > 0,
            None => integrate_impedance(p, a, &st, None).is_unstable(),
        };
        let (mut lo, mut hi) = (ac * (1.0 - w), ac * (1.0 + w));
        let held = !unstable(lo) && unstable(hi);
        while held && hi - lo > 1e-12 * ac {
            let mid = 0.5 * (lo + hi);
            if unstable(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        println!(
            "m = {} rtol {rtol:.0e}: threshold {:.12e} (bracket held {held}, {:.1} s)",
            p.m,
            0.5 * (lo + hi),
            t.elapsed().as_secs_f64()
        );
    }
}
