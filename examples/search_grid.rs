//! The threshold search's speed grid (issue 10, item 2): every built-in potential, sign and face
//! condition, Ro/Ri in {2, 4, 10, 20}, m in {2, 3, 5, 10, 20, 40}, one Riccati solve each at the
//! default accuracy (automatic alpha_max), with its CPU time (the thread's CPU time, steadier than wall time on a shared machine):
//!
//! ```text
//! cargo run --release --example search_grid > after.txt
//! cargo run --release --example search_grid -- compare before.txt after.txt
//! cargo run --release --example search_grid -- scan [REPEATS [RATIO]] > scan.txt
//! cargo run --release --example search_grid -- only exponential tensile free Ro/Ri=10 m=2
//! ```
//!
//! `GRID_ACCURACY=1e-12`: the grid at another accuracy (a reference for `compare`).
//!
//! `only TEXT`: the cases whose name contains TEXT (followed by a space or the end) (with `RESTUBE_SEARCH_STATS` or
//! `RESTUBE_SEARCH_TRACE` set, the search's evaluations on stderr).
//!
//! `scan`: the thick_walls bench's scan instead (exponential tensile clamped Ro/Ri = 10, or RATIO,
//! m = 2..40 by `scan_modes`, fixed range), one line per m (`m=.. alpha_c cpu_seconds`, the
//! scan's time per mode being its total over the modes), the CPU time of each repeat on stderr.
//!
//! Prints one line per case (`name alpha_c cpu_seconds`) and a summary on stderr: the slowest
//! solves and the total. `compare` reads two such outputs and prints the largest relative change
//! of alpha_c, the cases whose answer changed in kind (a threshold against none or an error),
//! and the slowest solve and total time of each.
use restube::model::{Potential, Tube};
use restube::stability::{critical_amplitude, Faces, Sign, StabilityProblem, ThresholdSettings};
use std::collections::BTreeMap;

/// The CPU time this thread has run, in seconds (`clock_gettime(CLOCK_THREAD_CPUTIME_ID)`,
/// Linux; 0 if it fails).
fn thread_cpu() -> f64 {
    #[repr(C)]
    struct Timespec {
        sec: i64,
        nsec: i64,
    }
    extern "C" {
        fn clock_gettime(clock: i32, t: *mut Timespec) -> i32;
    }
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut t = Timespec { sec: 0, nsec: 0 };
    // SAFETY: clock_gettime writes one timespec (two 64-bit fields on 64-bit Linux) to `t`.
    if unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut t) } != 0 {
        return 0.0;
    }
    t.sec as f64 + 1e-9 * t.nsec as f64
}

/// `name -> (answer, seconds)` of one output of this program.
fn read(path: &str) -> BTreeMap<String, (String, f64)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
        eprintln!("search_grid: cannot read {path}: {e}");
        std::process::exit(2);
    });
    text.lines()
        .filter_map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            (f.len() == 3).then(|| {
                (
                    f[0].to_string(),
                    (f[1].to_string(), f[2].parse().unwrap_or(0.0)),
                )
            })
        })
        .collect()
}

fn compare(before: &str, after: &str) {
    let (b, a) = (read(before), read(after));
    let mut worst = (0.0f64, String::new());
    for (name, (vb, _)) in &b {
        let Some((va, _)) = a.get(name) else {
            println!("{name}: missing after");
            continue;
        };
        match (vb.parse::<f64>(), va.parse::<f64>()) {
            (Ok(x), Ok(y)) => {
                let d = (x - y).abs() / x.abs();
                if d > worst.0 {
                    worst = (d, format!("{name}: {x:.12e} -> {y:.12e}"));
                }
            }
            _ if vb != va => println!("{name}: {vb} -> {va}"),
            _ => {}
        }
    }
    for (label, t) in [("before", &b), ("after", &a)] {
        let max = t
            .iter()
            .max_by(|x, y| x.1 .1.total_cmp(&y.1 .1))
            .map(|(n, v)| format!("{:.4} s ({n})", v.1))
            .unwrap_or_default();
        let total: f64 = t.values().map(|v| v.1).sum();
        println!(
            "{label}: {} cases, total {total:.3} s CPU, slowest {max}",
            t.len()
        );
    }
    println!(
        "largest relative change of alpha_c: {:.2e} ({})",
        worst.0, worst.1
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("compare") && args.len() == 4 {
        compare(&args[2], &args[3]);
        return;
    }
    // GRID_ACCURACY: another accuracy than the default (references: 1e-12, 1e-13).
    let accuracy = std::env::var("GRID_ACCURACY")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(restube::stability::DEFAULT_ACCURACY);
    let s = ThresholdSettings::for_scene_bound(None, accuracy);
    if args.get(1).map(String::as_str) == Some("scan") {
        let repeats: usize = args.get(2).and_then(|r| r.parse().ok()).unwrap_or(1);
        let ratio: f64 = args.get(3).and_then(|r| r.parse().ok()).unwrap_or(10.0);
        let p = StabilityProblem::new(
            Potential::Exponential,
            Tube::with_ratio(ratio).unwrap(),
            Sign::Tensile,
            Faces::Clamped,
            2,
        )
        .unwrap();
        let mut last = None;
        for _ in 0..repeats {
            let t0 = thread_cpu();
            let scan = restube::stability::scan_modes(&p, 2, 40, &s);
            let dt = thread_cpu() - t0;
            eprintln!("scan m = 2..40: {dt:.3} s CPU");
            last = Some((scan, dt));
        }
        if let Some((Ok(scan), dt)) = last {
            for t in &scan.modes {
                let answer = match (t.alpha, t.failed) {
                    (Some(a), _) => format!("{a:.15e}"),
                    (None, false) => "none".to_string(),
                    (None, true) => "error".to_string(),
                };
                println!("m={}\t{answer}\t{dt:.5}", t.m);
            }
        }
        return;
    }
    let only = (args.get(1).map(String::as_str) == Some("only")).then(|| args[2..].join(" "));
    let mut times = Vec::new();
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            for faces in [Faces::Free, Faces::Clamped] {
                for ratio in [2.0, 4.0, 10.0, 20.0] {
                    for m in [2u32, 3, 5, 10, 20, 40] {
                        let name = format!(
                            "{} {} {} Ro/Ri={ratio} m={m}",
                            pot.name(),
                            sign.name(),
                            faces.name()
                        );
                        if only
                            .as_ref()
                            .is_some_and(|o| !format!("{name} ").contains(&format!("{o} ")))
                        {
                            continue;
                        }
                        let p = StabilityProblem::new(
                            pot.clone(),
                            Tube::with_ratio(ratio).unwrap(),
                            sign,
                            faces,
                            m,
                        )
                        .unwrap();
                        let t0 = thread_cpu();
                        let r = critical_amplitude(&p, &s);
                        let dt = thread_cpu() - t0;
                        let answer = match r {
                            Ok(Some(a)) => format!("{a:.15e}"),
                            Ok(None) => "none".to_string(),
                            Err(_) => "error".to_string(),
                        };
                        println!("{name}\t{answer}\t{dt:.5}");
                        times.push((dt, name));
                    }
                }
            }
        }
    }
    times.sort_by(|x, y| y.0.total_cmp(&x.0));
    let total: f64 = times.iter().map(|t| t.0).sum();
    eprintln!("{} solves, {total:.3} s CPU in all; slowest:", times.len());
    for (t, n) in times.iter().take(10) {
        eprintln!("  {t:.4} s  {n}");
    }
}
