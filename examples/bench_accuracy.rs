//! The speed–accuracy trade of the FE threshold, measured (`scripts/bench-accuracy`): the same
//! questions (alpha_c of Ro/Ri = 2, outer or inner face clamped) answered by the planner at
//! several targets (`restube eigen --accuracy`), by uniform whole-ring meshes of both elements,
//! by Taylor–Hood on a graded mirror sector, and by the Riccati solver (`--accuracy`). Each run:
//! error against the Riccati clamped value at 1e-12, wall time of the process, peak memory.
//!
//! ```text
//! cargo run --release --example bench_accuracy -- [quick|full] [OUT_DIR]   # default: full docs/figures
//! cargo run --release --example bench_accuracy -- replot [OUT_DIR]          # from its CSV again
//! ```
//!
//! Writes `OUT_DIR/accuracy_trade.csv`, `accuracy_trade.md` (the README's table) and
//! `accuracy_trade_<potential>_<sign>.png|svg` (Pareto plots), and prints whether each planner
//! choice is on the Pareto front and its estimates within 3x of the measurement.

use restube::output::trade::{csv, markdown, on_front, pareto, pareto_of, TradeRow};
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

struct Question {
    potential: &'static str,
    sign: &'static str,
}

impl Question {
    fn name(&self) -> String {
        format!("{} {} Ro/Ri = 2", self.potential, self.sign)
    }

    fn base(&self) -> Vec<String> {
        [
            "--potential",
            self.potential,
            "--sign",
            self.sign,
            "--ratio",
            "2",
            "--m-max",
            "40",
            "--format",
            "json",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    }
}

fn exe() -> String {
    std::env::var("RESTUBE").unwrap_or_else(|_| "target/release/restube".into())
}

/// Runs restube (through mpirun for `eigen`); the JSON and the wall seconds, or None on failure.
fn run(args: &[String], mpi: bool) -> Option<(Value, f64)> {
    let t = Instant::now();
    let out = if mpi {
        Command::new("mpirun")
            .args(["-n", "1", "--oversubscribe", &exe()])
            .args(args)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .output()
    } else {
        Command::new(exe()).args(args).output()
    }
    .ok()?;
    let wall = t.elapsed().as_secs_f64();
    // Exit 1 with a JSON report is a missed target: still a measurement.
    match serde_json::from_slice::<Value>(&out.stdout) {
        Ok(v) => Some((v, wall)),
        Err(_) => {
            eprintln!(
                "failed: {args:?}: {}",
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .last()
                    .unwrap_or_default()
            );
            None
        }
    }
}

/// The Riccati clamped value at 1e-12: the reference of every error here.
fn reference(q: &Question) -> f64 {
    let mut a = vec![
        "threshold".to_string(),
        "--faces".into(),
        "clamped".into(),
        "--accuracy".into(),
        "1e-12".into(),
    ];
    a.extend(q.base());
    let (v, _) = run(&a, false).expect("the Riccati reference");
    v["critical"]["alpha"].as_f64().expect("a threshold")
}

fn fe_row(
    q: &Question,
    strategy: &str,
    setting: &str,
    flags: &[&str],
    alpha_ref: f64,
) -> Option<TradeRow> {
    let mut a = vec!["eigen".to_string()];
    a.extend(q.base());
    a.extend(flags.iter().map(|s| s.to_string()));
    let (v, wall) = run(&a, true)?;
    let alpha = v["alpha"].as_f64()?;
    let row = trade_row(
        q.name(),
        strategy,
        setting,
        &v,
        alpha / alpha_ref - 1.0,
        wall,
    );
    let plan = if strategy == "planner" {
        format!(" [{}]", plan_label(&v))
    } else {
        String::new()
    };
    eprintln!(
        "{:<36} {:<28} {:<16} {:>7} unknowns  error {:.2e}  {:.2} s{plan}",
        row.problem, row.strategy, row.setting, row.dofs, row.error, row.wall_seconds
    );
    Some(row)
}

fn riccati_row(q: &Question, accuracy: &str, alpha_ref: f64) -> Option<TradeRow> {
    let mut a = vec![
        "threshold".to_string(),
        "--faces".into(),
        "clamped".into(),
        "--accuracy".into(),
        accuracy.into(),
    ];
    a.extend(q.base());
    let (v, wall) = run(&a, false)?;
    let alpha = v["critical"]["alpha"].as_f64()?;
    Some(TradeRow {
        problem: q.name(),
        strategy: "Riccati (m = 2..40)".into(),
        setting: format!("accuracy {accuracy}"),
        dofs: 0,
        error: (alpha / alpha_ref - 1.0).abs(),
        wall_seconds: wall,
        peak_memory_mib: None,
        estimated_error: None,
        estimated_seconds: None,
        solver_seconds: None,
    })
}

/// A post-buckling question: alpha where the switched branch of Ri = 1, Ro = 2 first reaches the
/// amplitude A = 0.01 Ri (the planner's calibrated quantity), against a Taylor–Hood path at
/// BUCKLE_REFERENCE layers (graded 4, mirror sector): the calibration's set-up, on another tube
/// size.
struct BuckleQuestion {
    potential: &'static str,
    sign: &'static str,
}

/// The reference path's radial layers (Taylor–Hood, graded 4, mirror sector pi/m).
const BUCKLE_REFERENCE: &str = "48";
/// The most path steps of every post-buckling run: the paths end at the crease (25-35 steps) or
/// where Mini's cells invert, as a real run does; A = 0.01 Ri is reached within the first few.
const BUCKLE_STEPS: &str = "60";

impl BuckleQuestion {
    fn name(&self) -> String {
        format!("post-buckling {} {} Ro/Ri = 2", self.potential, self.sign)
    }

    fn base(&self) -> Vec<String> {
        [
            "buckle",
            "--potential",
            self.potential,
            "--sign",
            self.sign,
            "--r-inner",
            "1",
            "--r-outer",
            "2",
            "--max-steps",
            BUCKLE_STEPS,
            "--format",
            "json",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    }
}

/// One `restube buckle` run on one rank: its JSON (alpha_at_amplitude, cpu_seconds, plan).
fn buckle_run(q: &BuckleQuestion, flags: &[&str], dir: &std::path::Path) -> Option<(Value, f64)> {
    let mut a = q.base();
    a.extend(flags.iter().map(|s| s.to_string()));
    a.extend(["--out".to_string(), dir.display().to_string()]);
    let _ = std::fs::remove_dir_all(dir);
    run(&a, true)
}

/// The fold's and the crease's alpha of a buckle report (NaN where the path has none).
fn fold_and_crease(v: &Value) -> [f64; 2] {
    let crease = v["events"]
        .as_array()
        .and_then(|e| e.iter().find(|e| e["kind"] == "self_contact"))
        .and_then(|e| e["alpha"].as_f64());
    [
        v["fold"]["alpha"].as_f64().unwrap_or(f64::NAN),
        crease.unwrap_or(f64::NAN),
    ]
}

/// The run's rows for the fold and crease alpha against the reference's (no estimates: the
/// planner is not asked for them), into `extra`.
fn event_rows(
    q: &BuckleQuestion,
    strategy: &str,
    setting: &str,
    v: &Value,
    reference: &Value,
    wall: f64,
    extra: &mut Vec<TradeRow>,
) {
    let (mine, theirs) = (fold_and_crease(v), fold_and_crease(reference));
    for (k, what) in ["fold alpha", "crease alpha"].iter().enumerate() {
        if !(mine[k].is_finite() && theirs[k].is_finite()) {
            continue;
        }
        extra.push(TradeRow {
            problem: format!("{}, {what}", q.name()),
            strategy: strategy.into(),
            setting: setting.into(),
            dofs: v["dofs"].as_u64().unwrap_or(0) as usize,
            error: (mine[k] / theirs[k] - 1.0).abs(),
            wall_seconds: wall,
            peak_memory_mib: v["peak_memory_mib"].as_f64(),
            estimated_error: None,
            estimated_seconds: None,
            solver_seconds: v["cpu_seconds"].as_f64(),
        });
    }
}

#[allow(clippy::too_many_arguments)]
fn buckle_row(
    q: &BuckleQuestion,
    strategy: &str,
    setting: &str,
    flags: &[&str],
    reference: f64,
    reference_run: &Value,
    dir: &std::path::Path,
    extra: &mut Vec<TradeRow>,
) -> Option<TradeRow> {
    let (v, wall) = buckle_run(q, flags, dir)?;
    event_rows(q, strategy, setting, &v, reference_run, wall, extra);
    let Some(alpha) = v["alpha_at_amplitude"].as_f64() else {
        eprintln!(
            "{} {strategy} {setting}: the path did not reach A = 0.01 Ri",
            q.name()
        );
        return None;
    };
    let row = trade_row(
        q.name(),
        strategy,
        setting,
        &v,
        alpha / reference - 1.0,
        wall,
    );
    let plan = if strategy == "planner" {
        format!(" [{}; met: {}]", plan_label(&v), v["plan"]["met"])
    } else {
        String::new()
    };
    eprintln!(
        "{:<40} {:<28} {:<16} {:>7} unknowns  error {:.2e}  {:.2} CPU s  {:.2} s wall{plan}",
        row.problem,
        row.strategy,
        row.setting,
        row.dofs,
        row.error,
        row.seconds(),
        row.wall_seconds
    );
    Some(row)
}

/// The post-buckling part: per question, the planner at 1e-2..1e-4 against Taylor–Hood and
/// Mini on the graded mirror sector and Taylor–Hood on the uniform whole ring, each against the
/// reference path.
fn buckle_part(dir: &std::path::Path) -> Vec<TradeRow> {
    let questions = [
        BuckleQuestion {
            potential: "parabolic",
            sign: "tensile",
        },
        BuckleQuestion {
            potential: "exponential",
            sign: "tensile",
        },
    ];
    let tmp = std::env::temp_dir().join("restube-bench-buckle");
    let mut rows = Vec::new();
    let mut extra = Vec::new();
    for q in &questions {
        let graded = |e: &'static str, n: &'static str| -> Vec<&'static str> {
            vec!["--element", e, "--mesh-n", n, "--grading", "4", "--mirror"]
        };
        let Some((r, wall)) = buckle_run(
            q,
            &graded("taylor-hood", BUCKLE_REFERENCE),
            &tmp.join("reference"),
        ) else {
            eprintln!("{}: the reference path failed", q.name());
            continue;
        };
        let Some(reference) = r["alpha_at_amplitude"].as_f64() else {
            eprintln!("{}: the reference path did not reach A = 0.01 Ri", q.name());
            continue;
        };
        eprintln!(
            "{}: reference Taylor-Hood {BUCKLE_REFERENCE} layers, {} unknowns: alpha(A = 0.01 Ri) = {reference:.10} ({:.1} CPU s, {wall:.1} s wall)",
            q.name(),
            r["dofs"],
            r["cpu_seconds"].as_f64().unwrap_or(f64::NAN)
        );
        for t in ["1e-2", "1e-3", "1e-4"] {
            rows.extend(buckle_row(
                q,
                "planner",
                &format!("accuracy {t}"),
                &["--accuracy", t],
                reference,
                &r,
                &tmp.join(format!("planner{t}")),
                &mut extra,
            ));
        }
        for n in ["6", "8", "12", "16", "24"] {
            rows.extend(buckle_row(
                q,
                "Taylor-Hood mirror graded 4",
                &format!("mesh-n {n}"),
                &graded("taylor-hood", n),
                reference,
                &r,
                &tmp.join(format!("th{n}")),
                &mut extra,
            ));
        }
        for n in ["12", "24", "48"] {
            rows.extend(buckle_row(
                q,
                "Mini mirror graded 4",
                &format!("mesh-n {n}"),
                &graded("mini", n),
                reference,
                &r,
                &tmp.join(format!("mini{n}")),
                &mut extra,
            ));
        }
        for n in ["6", "10"] {
            rows.extend(buckle_row(
                q,
                "uniform Taylor-Hood ring",
                &format!("mesh-n {n}"),
                &["--element", "taylor-hood", "--mesh-n", n],
                reference,
                &r,
                &tmp.join(format!("ring{n}")),
                &mut extra,
            ));
        }
    }
    let _ = std::fs::write(dir.join("accuracy_trade_buckle.md"), markdown(&rows));
    // The fold and the crease of the same runs, against the reference's (no planner estimates).
    let _ = std::fs::write(
        dir.join("accuracy_trade_buckle_events.md"),
        markdown(&extra),
    );
    let _ = std::fs::write(dir.join("accuracy_trade_buckle_events.csv"), csv(&extra));
    rows
}

fn uptime() -> String {
    Command::new("uptime")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

/// This process's children's CPU seconds so far (user + system of the restube runs), from
/// `/proc/self/stat` (cutime, cstime; USER_HZ = 100).
fn children_cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            let rest = &s[s.rfind(')')? + 1..];
            let f: Vec<&str> = rest.split_whitespace().collect();
            Some((f.get(13)?.parse::<f64>().ok()? + f.get(14)?.parse::<f64>().ok()?) / 100.0)
        })
        .unwrap_or(f64::NAN)
}

/// The planner rows: on the Pareto front of their question's runs, estimates against the
/// measurement.
fn print_choices(rows: &[TradeRow], what: &str) {
    println!("planner choices, {what} (on the Pareto front of the FE runs? estimates within 3x?):");
    let fe: Vec<TradeRow> = rows
        .iter()
        .filter(|o| !o.strategy.starts_with("Riccati"))
        .cloned()
        .collect();
    for r in rows.iter().filter(|r| r.is_planner()) {
        let (ee, es) = (
            r.estimated_error.unwrap_or(f64::NAN),
            r.estimated_seconds.unwrap_or(f64::NAN),
        );
        let se = r.seconds();
        println!(
            "  {:<40} {:<14} error {:.2e} (est. {:.2e}, ratio {:.2}), {:.2} CPU s (est. {:.2} s, ratio {:.2}), front: {}",
            r.problem,
            r.setting,
            r.error,
            ee,
            r.error / ee,
            se,
            es,
            se / es,
            on_front(&fe, r)
        );
    }
}

/// The planner's model of a run's JSON report `v`, e.g. "taylor-hood 14 layers graded 3 10 cells,
/// mirror pi/8".
fn plan_label(v: &Value) -> String {
    let p = &v["plan"];
    format!(
        "{} {} layers{} {} cells, {}",
        p["element"].as_str().unwrap_or("?"),
        p["mesh_n"],
        p["grading"]
            .as_f64()
            .map_or(String::new(), |g| format!(" graded {g}")),
        p["ntheta"],
        p["sector"].as_str().unwrap_or("?")
    )
}

/// One row of the trade table from a run's JSON report `v` (`error`: its relative error).
fn trade_row(
    problem: String,
    strategy: &str,
    setting: &str,
    v: &Value,
    error: f64,
    wall: f64,
) -> TradeRow {
    TradeRow {
        problem,
        strategy: strategy.into(),
        setting: setting.into(),
        dofs: v["dofs"].as_u64().unwrap_or(0) as usize,
        error: error.abs(),
        wall_seconds: wall,
        peak_memory_mib: v["peak_memory_mib"].as_f64(),
        estimated_error: v["plan"]["estimated_error"].as_f64(),
        estimated_seconds: v["plan"]["estimated_seconds"].as_f64(),
        // CPU seconds of the FE work (the estimates are CPU seconds; the machine is shared).
        solver_seconds: v["cpu_seconds"].as_f64().or(v["seconds"].as_f64()),
    }
}

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "full".into());
    let dir = PathBuf::from(
        std::env::args()
            .nth(2)
            .unwrap_or_else(|| "docs/figures".into()),
    );
    std::fs::create_dir_all(&dir).expect("the output directory");
    let started = uptime();
    let t0 = Instant::now();
    if mode != "buckle" {
        eigen_part(&mode, &dir);
    }
    if mode == "full" || mode == "buckle" || mode == "replot" {
        let csv_path = dir.join("accuracy_trade_buckle.csv");
        let rows: Vec<TradeRow> = if mode == "replot" {
            std::fs::read_to_string(&csv_path)
                .map(|t| t.lines().filter_map(TradeRow::parse).collect())
                .unwrap_or_default()
        } else {
            let rows = buckle_part(&dir);
            let header = format!(
                "# scripts/bench-accuracy buckle, 1 rank; errors of alpha at A = 0.01 Ri against Taylor-Hood at {BUCKLE_REFERENCE} layers (graded 4, mirror); seconds are CPU seconds of the whole run; started ({started}), ended ({})\n",
                uptime()
            );
            std::fs::write(&csv_path, format!("{header}{}", csv(&rows))).expect("write the CSV");
            rows
        };
        if mode == "replot" {
            std::fs::write(dir.join("accuracy_trade_buckle.md"), markdown(&rows))
                .expect("write the table");
        }
        let mut problems: Vec<String> = rows.iter().map(|r| r.problem.clone()).collect();
        problems.dedup();
        for p in &problems {
            let rs: Vec<&TradeRow> = rows.iter().filter(|r| &r.problem == p).collect();
            let slug = p
                .trim_start_matches("post-buckling ")
                .split(' ')
                .take(2)
                .collect::<Vec<_>>()
                .join("_");
            let stem = dir.join(format!("accuracy_trade_buckle_{slug}"));
            match pareto_of(
                &stem,
                &format!("{p}: alpha at A = 0.01 Ri, error against time"),
                "relative error of alpha at A = 0.01 Ri (log)",
                &rs,
            ) {
                Ok(files) => eprintln!("wrote {}", files[0].display()),
                Err(e) => eprintln!("{e}"),
            }
        }
        print_choices(&rows, "post-buckling");
    }
    if mode != "replot" {
        println!(
            "bench-accuracy {mode}: {:.0} s wall, {:.0} CPU s of the restube runs; load at the start ({started}), at the end ({})",
            t0.elapsed().as_secs_f64(),
            children_cpu_seconds(),
            uptime()
        );
    }
}

/// The FE threshold part (`full`, `eigen`, `quick`, `replot`).
fn eigen_part(mode: &str, dir: &std::path::Path) {
    let full = mode == "full" || mode == "eigen";
    let questions = [
        Question {
            potential: "parabolic",
            sign: "tensile",
        },
        Question {
            potential: "parabolic",
            sign: "compressive",
        },
        Question {
            potential: "logarithmic",
            sign: "compressive",
        },
        Question {
            potential: "exponential",
            sign: "tensile",
        },
    ];
    let targets: &[&str] = if full {
        &["1e-2", "1e-3", "1e-4"]
    } else {
        &["1e-2", "1e-3"]
    };
    let mut rows = Vec::new();
    let csv_path = dir.join("accuracy_trade.csv");
    let mut header = String::new();
    if mode == "replot" {
        let text =
            std::fs::read_to_string(&csv_path).expect("accuracy_trade.csv (run the bench first)");
        header = text.lines().next().unwrap_or_default().to_string() + "\n";
        rows = text.lines().filter_map(TradeRow::parse).collect();
    }
    for (k, q) in questions.iter().enumerate() {
        if mode == "replot" || (!full && k > 1) {
            break;
        }
        let alpha_ref = reference(q);
        for t in targets {
            rows.extend(fe_row(
                q,
                "planner",
                &format!("accuracy {t}"),
                &["--accuracy", t],
                alpha_ref,
            ));
        }
        // Uniform whole rings: what the FE command does without a plan. The finest Mini ring
        // (mesh-n 104, 3e5 unknowns: the first below 1e-3) only for the first question: the
        // side by side at 1e-3.
        let mini: &[&str] = if k == 0 && full {
            &["8", "16", "32", "54", "82", "104"]
        } else {
            &["8", "16", "32"]
        };
        for n in mini {
            rows.extend(fe_row(
                q,
                "uniform Mini ring",
                &format!("mesh-n {n}"),
                &["--element", "mini", "--mesh-n", n, "--alpha-rtol", "1e-8"],
                alpha_ref,
            ));
        }
        for n in ["4", "8", "16"] {
            rows.extend(fe_row(
                q,
                "uniform Taylor-Hood ring",
                &format!("mesh-n {n}"),
                &[
                    "--element",
                    "taylor-hood",
                    "--mesh-n",
                    n,
                    "--alpha-rtol",
                    "1e-8",
                ],
                alpha_ref,
            ));
        }
        // Taylor–Hood on the mirror sector pi/m, graded 4, at 12 cells per wavelength: layers only.
        for n in ["4", "8", "16"] {
            rows.extend(fe_row(
                q,
                "Taylor-Hood mirror graded 4",
                &format!("mesh-n {n}"),
                &[
                    "--element",
                    "taylor-hood",
                    "--mesh-n",
                    n,
                    "--grading",
                    "4",
                    "--mirror",
                    "--alpha-rtol",
                    "1e-8",
                ],
                alpha_ref,
            ));
        }
        for a in ["1e-4", "1e-6", "1e-8"] {
            rows.extend(riccati_row(q, a, alpha_ref));
        }
    }
    let up = uptime();
    if mode != "replot" {
        header = format!(
            "# scripts/bench-accuracy {mode}, 1 rank; FE seconds are CPU seconds of the FE work; {up}\n"
        );
    }
    std::fs::write(&csv_path, format!("{header}{}", csv(&rows))).expect("write the CSV");
    std::fs::write(dir.join("accuracy_trade.md"), markdown(&rows)).expect("write the table");
    for q in &questions {
        let rs: Vec<&TradeRow> = rows.iter().filter(|r| r.problem == q.name()).collect();
        if rs.is_empty() {
            continue;
        }
        let stem = dir.join(format!("accuracy_trade_{}_{}", q.potential, q.sign));
        match pareto(
            &stem,
            &format!("alpha_c of {}: error against time", q.name()),
            &rs,
        ) {
            Ok(files) => eprintln!("wrote {}", files[0].display()),
            Err(e) => eprintln!("{e}"),
        }
    }
    print_choices(&rows, "FE thresholds");
    // The side-by-side: the most accurate uniform Mini ring against the cheapest planner choice
    // at least as accurate, in one run.
    for q in &questions {
        let u = rows
            .iter()
            .filter(|r| r.problem == q.name() && r.strategy == "uniform Mini ring")
            .min_by(|a, b| a.error.total_cmp(&b.error));
        let p = u.and_then(|u| {
            rows.iter()
                .filter(|r| r.problem == q.name() && r.is_planner() && r.error <= u.error)
                .min_by(|a, b| a.seconds().total_cmp(&b.seconds()))
        });
        if let (Some(p), Some(u)) = (p, u) {
            println!(
                "side by side, {}: uniform Mini ring {} {:.2e} in {:.2} FE CPU s / {:.2} s wall ({} unknowns) vs planner ({}) {:.2e} in {:.2} FE CPU s / {:.2} s wall ({} unknowns): {:.0}x less FE CPU time, {:.1}x less wall time",
                q.name(),
                u.setting,
                u.error,
                u.seconds(),
                u.wall_seconds,
                u.dofs,
                p.setting,
                p.error,
                p.seconds(),
                p.wall_seconds,
                p.dofs,
                u.seconds() / p.seconds(),
                u.wall_seconds / p.wall_seconds
            );
        }
    }
}
