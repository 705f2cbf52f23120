//! The post-buckling speed–accuracy trade, measured, and the planner's `[buckle]` model
//! calibrated from it: `scripts/calibrate-buckle`.
//!
//! ```text
//! cargo run --release --example calibrate_buckle -- measure   # run the paths, then fit
//! cargo run --release --example calibrate_buckle -- fit       # fit data/buckle_runs.csv again
//! ```
//!
//! Each case is the paper's FE tube (Ri = 0.5, Ro = 1) as `scenes/fig7_9_post_buckling.toml`
//! sets it up: the mirror sector pi / m of the critical m, radial grading 4 toward the wrinkling
//! face, branch switching at the bifurcation, the path followed with the default step control
//! until the free face touches itself (the crease). Taylor–Hood at 8..32 radial layers and Mini
//! at 12..48, one rank, against the finest Taylor–Hood run of the case (48 layers). Measured:
//!
//! - **A(0.9 alpha_c)**: the free face's amplitude where the branch first crosses 0.9 alpha_c
//!   (alpha_c the Riccati clamped value), interpolated linearly between the two path steps
//!   around it (the quadratic through a third step gives the interpolation error, written too);
//! - **the crease alpha**: the alpha of the step at which the free face first touches itself;
//! - seconds per path step, steps, peak memory (`/usr/bin/time`'s maximum resident set).
//!
//! The fit divides each error by the threshold error the planner estimates for the same mesh
//! (data/convergence.toml's eigen model) and keeps the median ratio and the spread (largest
//! over smallest); cost and memory as `a + b N^c` in the unknowns N. Written: data/buckle_runs.csv
//! (the runs), the `[buckle]` table of data/convergence.toml, and docs/bench/buckle_trade.md
//! (error against time for each element, the README's table).

use restube::model::{Potential, Tube};
use restube::plan::data::{fit_power_law, runs_file_text, runs_note, BuckleData, Convergence};
use restube::plan::fe::{estimate, ModeProfile};
use restube::scene::{Element, FeSpec};
use restube::stability::{critical_amplitude, Faces, Sign, StabilityProblem, ThresholdSettings};
use std::process::Command;

const RUNS: &str = "data/buckle_runs.csv";
const OUT: &str = "data/convergence.toml";
const TABLE: &str = "docs/bench/buckle_trade.md";
const HEADER: &str = "potential,sign,m,element,mesh_n,dofs,riccati_alpha,bifurcation_alpha,alpha_at_amplitude,alpha_star,amplitude,interpolation_error,crease_alpha,stop,steps,seconds,memory_mib";
/// The amplitude (max - min radius of the free face) at which the branch's alpha is read: 1 % of
/// Ri, in the weakly nonlinear part of the path.
const AMPLITUDE_STAR: f64 = 0.005;
/// The reference mesh of every case (Taylor–Hood).
const REFERENCE: usize = 48;
const CASES: [(&str, &str); 4] = [
    ("parabolic", "tensile"),
    ("logarithmic", "tensile"),
    ("exponential", "tensile"),
    ("parabolic", "compressive"),
];
const TAYLOR_HOOD: [usize; 6] = [8, 12, 16, 24, 32, REFERENCE];
const MINI: [usize; 3] = [12, 24, 48];
const GRADING: f64 = 4.0;

#[derive(Debug, Clone)]
struct Run {
    potential: String,
    sign: String,
    m: u32,
    element: Element,
    mesh_n: usize,
    dofs: usize,
    riccati_alpha: f64,
    bifurcation_alpha: f64,
    /// alpha where the branch first reaches AMPLITUDE_STAR.
    alpha_at_amplitude: f64,
    alpha_star: f64,
    amplitude: f64,
    interpolation_error: f64,
    crease_alpha: f64,
    /// How the path ended (`self_contact`, `min_step`, ...).
    stop: String,
    steps: usize,
    seconds: f64,
    memory_mib: f64,
}

fn element_name(e: Element) -> &'static str {
    match e {
        Element::Mini => "mini",
        Element::TaylorHood => "taylor-hood",
    }
}

impl Run {
    fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{},{:e},{:e}",
            self.potential,
            self.sign,
            self.m,
            element_name(self.element),
            self.mesh_n,
            self.dofs,
            self.riccati_alpha,
            self.bifurcation_alpha,
            self.alpha_at_amplitude,
            self.alpha_star,
            self.amplitude,
            self.interpolation_error,
            self.crease_alpha,
            self.stop,
            self.steps,
            self.seconds,
            self.memory_mib
        )
    }

    fn parse(line: &str) -> Option<Run> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 17 || f[0] == "potential" || line.starts_with('#') {
            return None;
        }
        let x = |i: usize| f[i].parse::<f64>().ok();
        Some(Run {
            potential: f[0].into(),
            sign: f[1].into(),
            m: f[2].parse().ok()?,
            element: if f[3] == "mini" {
                Element::Mini
            } else {
                Element::TaylorHood
            },
            mesh_n: f[4].parse().ok()?,
            dofs: f[5].parse().ok()?,
            riccati_alpha: x(6)?,
            bifurcation_alpha: x(7)?,
            alpha_at_amplitude: x(8)?,
            alpha_star: x(9)?,
            amplitude: x(10)?,
            interpolation_error: x(11)?,
            crease_alpha: x(12)?,
            stop: f[13].into(),
            steps: f[14].parse().ok()?,
            seconds: x(15)?,
            memory_mib: x(16)?,
        })
    }

    fn is_reference(&self) -> bool {
        self.element == Element::TaylorHood && self.mesh_n == REFERENCE
    }

    fn problem(&self) -> StabilityProblem {
        let sign = if self.sign == "tensile" {
            Sign::Tensile
        } else {
            Sign::Compressive
        };
        StabilityProblem::new(
            Potential::parse(&self.potential).expect("built-in"),
            Tube::new(0.5, 1.0, 1.0).expect("tube"),
            sign,
            Faces::Clamped,
            self.m,
        )
        .expect("the paper's tube")
    }

    /// The FE spec the run used, with its mirror sector pi / m explicit.
    fn fe(&self) -> FeSpec {
        FeSpec {
            element: self.element,
            mesh_n: self.mesh_n,
            grading: Some(GRADING),
            sector: Some(2 * self.m as usize),
            mirror: true,
            ..FeSpec::default()
        }
    }
}

/// On the switched branch (rows of (branch, alpha, amplitude)), the first crossing of `level` by
/// the coordinate `key` (0: alpha, 1: amplitude): the other coordinate there, linear between the
/// two steps around it, and |linear - quadratic through the next step| as its interpolation error.
fn read_across(rows: &[(u32, f64, f64)], key: usize, level: f64) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.0 >= 1)
        .map(|r| if key == 0 { (r.1, r.2) } else { (r.2, r.1) })
        .collect();
    let i = (1..pts.len()).find(|&i| {
        (pts[i - 1].0 - level) * (pts[i].0 - level) <= 0.0 && pts[i - 1].0 != pts[i].0
    })?;
    let ((x0, y0), (x1, y1)) = (pts[i - 1], pts[i]);
    let linear = y0 + (y1 - y0) * (level - x0) / (x1 - x0);
    let quadratic = pts.get(i + 1).map(|&(x2, y2)| {
        let l = |x: f64, xa: f64, xb: f64, xc: f64| (x - xb) * (x - xc) / ((xa - xb) * (xa - xc));
        y0 * l(level, x0, x1, x2) + y1 * l(level, x1, x0, x2) + y2 * l(level, x2, x0, x1)
    });
    Some((linear, quadratic.map_or(f64::NAN, |q| (q - linear).abs())))
}

fn measure(exe: &str) -> Vec<Run> {
    let mut jobs = Vec::new();
    for (potential, sign) in CASES {
        for n in TAYLOR_HOOD {
            jobs.push((potential, sign, Element::TaylorHood, n));
        }
        for n in MINI {
            jobs.push((potential, sign, Element::Mini, n));
        }
    }
    let dir = std::env::temp_dir().join("restube-calibrate-buckle");
    let mut runs = Vec::new();
    for (i, &(potential, sign, element, mesh_n)) in jobs.iter().enumerate() {
        let out = dir.join(format!(
            "{potential}_{sign}_{}_{mesh_n}",
            element_name(element)
        ));
        let _ = std::fs::remove_dir_all(&out);
        let rss = dir.join("rss");
        std::fs::create_dir_all(&dir).expect("temp dir");
        let args: Vec<String> = [
            "buckle",
            "--potential",
            potential,
            "--sign",
            sign,
            "--r-inner",
            "0.5",
            "--r-outer",
            "1",
            "--element",
            element_name(element),
            "--mesh-n",
            &mesh_n.to_string(),
            "--grading",
            &GRADING.to_string(),
            "--mirror",
            "--max-steps",
            "400",
            "--format",
            "json",
            "--out",
            out.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        eprintln!("[{}/{}] restube {}", i + 1, jobs.len(), args.join(" "));
        let o = Command::new("/usr/bin/time")
            .args(["-f", "%M", "-o", rss.to_str().unwrap(), exe])
            .args(&args)
            .output()
            .expect("/usr/bin/time and restube run");
        let Ok(v) = serde_json::from_slice::<serde_json::Value>(&o.stdout) else {
            eprintln!("  failed: {}", String::from_utf8_lossy(&o.stderr));
            continue;
        };
        let num = |p: &[&str]| {
            p.iter()
                .fold(&v, |v, k| &v[*k])
                .as_f64()
                .unwrap_or(f64::NAN)
        };
        let riccati_alpha = num(&["bifurcation", "riccati_alpha"]);
        let crease_alpha = v["events"]
            .as_array()
            .and_then(|e| e.iter().find(|e| e["kind"] == "self_contact"))
            .and_then(|e| e["alpha"].as_f64())
            .unwrap_or(f64::NAN);
        let csv = std::fs::read_to_string(out.join("buckle.csv")).expect("the run's CSV");
        let mut lines = csv.lines();
        let head: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
        let col = |name: &str| head.iter().position(|h| *h == name).expect(name);
        let (cb, ca, cy) = (col("branch"), col("alpha"), col("amplitude"));
        let rows: Vec<(u32, f64, f64)> = lines
            .filter_map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                Some((
                    f[cb].parse().ok()?,
                    f[ca].parse().ok()?,
                    f[cy].parse().ok()?,
                ))
            })
            .collect();
        let alpha_star = 0.9 * riccati_alpha;
        let (amplitude, interpolation_error) =
            read_across(&rows, 0, alpha_star).unwrap_or((f64::NAN, f64::NAN));
        let alpha_at_amplitude = read_across(&rows, 1, AMPLITUDE_STAR).map_or(f64::NAN, |(a, _)| a);
        let memory_mib = std::fs::read_to_string(&rss)
            .ok()
            .and_then(|t| t.lines().last()?.trim().parse::<f64>().ok())
            .map_or(f64::NAN, |kb| kb / 1024.0);
        let run = Run {
            potential: potential.into(),
            sign: sign.into(),
            m: v["bifurcation"]["m"].as_u64().unwrap_or(0) as u32,
            element,
            mesh_n,
            dofs: v["dofs"].as_u64().unwrap_or(0) as usize,
            riccati_alpha,
            bifurcation_alpha: num(&["bifurcation", "alpha"]),
            alpha_at_amplitude,
            alpha_star,
            amplitude,
            interpolation_error,
            crease_alpha,
            stop: v["stop"].as_str().unwrap_or("failed").into(),
            steps: v["steps"].as_u64().unwrap_or(0) as usize,
            seconds: num(&["seconds"]),
            memory_mib,
        };
        eprintln!("  {}", run.csv());
        runs.push(run);
    }
    runs
}

/// A run's errors against its case's reference, and the planner's threshold estimate.
struct Compared<'a> {
    run: &'a Run,
    alpha_error: f64,
    amplitude_error: f64,
    crease_error: f64,
    threshold_estimate: f64,
}

fn compare<'a>(runs: &'a [Run], conv: &Convergence) -> Vec<Compared<'a>> {
    let mut out = Vec::new();
    for r in runs.iter().filter(|r| !r.is_reference()) {
        let Some(reference) = runs
            .iter()
            .find(|x| x.is_reference() && x.potential == r.potential && x.sign == r.sign)
        else {
            continue;
        };
        let p = r.problem();
        let a = critical_amplitude(&p, &ThresholdSettings::default())
            .expect("threshold")
            .expect("a threshold")
            * p.sign.factor();
        let profile = ModeProfile::new(&p, a).expect("mode profile");
        let Ok(e) = estimate(&profile, &r.fe(), conv, 1) else {
            continue;
        };
        out.push(Compared {
            run: r,
            alpha_error: (r.alpha_at_amplitude / reference.alpha_at_amplitude - 1.0).abs(),
            amplitude_error: (r.amplitude / reference.amplitude - 1.0).abs(),
            crease_error: (r.crease_alpha / reference.crease_alpha - 1.0).abs(),
            threshold_estimate: e.error,
        });
    }
    out
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

fn spread(v: &[f64]) -> f64 {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(l, h), &x| (l.min(x), h.max(x)));
    hi / lo
}

fn case_of(r: &Run) -> String {
    format!("{} {} m = {}", r.potential, r.sign, r.m)
}

/// The cases whose Taylor–Hood errors (`error` of each run) fall at every refinement with the
/// finest within 1e-2 of the reference, and the others.
fn converging(
    compared: &[Compared],
    error: impl Fn(&Compared) -> f64,
) -> (Vec<String>, Vec<String>) {
    let mut cases: Vec<String> = compared.iter().map(|c| case_of(c.run)).collect();
    cases.dedup();
    cases.into_iter().partition(|case| {
        let mut th: Vec<(usize, f64)> = compared
            .iter()
            .filter(|c| case_of(c.run) == *case && c.run.element == Element::TaylorHood)
            .map(|c| (c.run.mesh_n, error(c)))
            .collect();
        th.sort_by_key(|t| t.0);
        th.len() >= 3
            && th.iter().all(|t| t.1.is_finite())
            && th.windows(2).all(|w| w[1].1 < w[0].1)
            && th.last().is_some_and(|t| t.1 < 1e-2)
    })
}

fn fit(runs: &[Run], conv: &Convergence, note: &str) -> (BuckleData, String) {
    let compared = compare(runs, conv);
    let (converged, not_converged) = converging(&compared, |c| c.alpha_error);
    let (crease_converged, _) = converging(&compared, |c| c.crease_error);
    let ok = |x: f64| x.is_finite() && x > 0.0;
    let branch: Vec<f64> = compared
        .iter()
        .filter(|c| ok(c.alpha_error) && converged.contains(&case_of(c.run)))
        .map(|c| c.alpha_error / c.threshold_estimate)
        .collect();
    // The a posteriori ratio: the branch error over the run's own measured threshold error.
    let measured: Vec<f64> = compared
        .iter()
        .filter(|c| ok(c.alpha_error) && converged.contains(&case_of(c.run)))
        .map(|c| c.alpha_error / (c.run.bifurcation_alpha / c.run.riccati_alpha - 1.0).abs())
        .filter(|r| ok(*r))
        .collect();
    let crease: Vec<f64> = compared
        .iter()
        .filter(|c| ok(c.crease_error) && crease_converged.contains(&case_of(c.run)))
        .map(|c| c.crease_error / c.threshold_estimate)
        .collect();
    let one_rank: Vec<&Run> = runs.iter().filter(|r| r.steps > 0).collect();
    let cs: Vec<f64> = (0..=20).map(|i| 0.8 + 0.05 * i as f64).collect();
    let steps: Vec<(f64, f64)> = one_rank
        .iter()
        .map(|r| (r.dofs as f64 / 1e4, r.seconds / r.steps as f64))
        .collect();
    let memory: Vec<(f64, f64)> = one_rank
        .iter()
        .filter(|r| r.memory_mib.is_finite())
        .map(|r| (r.dofs as f64 / 1e4, r.memory_mib))
        .collect();
    let (step_seconds, _) = fit_power_law(&steps, &cs);
    let (memory_fit, _) = fit_power_law(&memory, &cs);
    let data = BuckleData {
        alpha_at_amplitude_over_threshold: median(branch.clone()),
        alpha_at_amplitude_spread: spread(&branch),
        alpha_at_amplitude_over_measured_threshold: (!measured.is_empty())
            .then(|| median(measured.clone())),
        alpha_at_amplitude_over_measured_range: (!measured.is_empty()).then(|| {
            [
                measured.iter().copied().fold(f64::INFINITY, f64::min),
                measured.iter().copied().fold(0.0, f64::max),
            ]
        }),
        crease_over_threshold: median(crease.clone()),
        crease_spread: spread(&crease),
        converged,
        not_converged,
        crease_converged,
        steps_to_crease: median(
            runs.iter()
                .filter(|r| r.stop == "self_contact")
                .map(|r| r.steps as f64)
                .collect(),
        ),
        step_seconds,
        memory: memory_fit,
        calibrated_on: vec![format!(
            "{} paths of {} (Ri = 0.5, Ro = 1, mirror sector, grading {GRADING}) against Taylor-Hood at {REFERENCE} layers; {note}",
            compared.len(),
            CASES.map(|(p, s)| format!("{p} {s}")).join(", ")
        )],
    };
    // The trade table: error against time, each element and mesh, with the planner's estimate.
    let mut table = String::from(
        "| case | element | layers | unknowns | alpha(A = 0.01 Ri) error | estimated | A(0.9 alpha_c) error | crease alpha error | stop | steps | seconds | MiB |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let e = |x: f64| {
        if x.is_finite() {
            format!("{x:.1e}")
        } else {
            "-".into()
        }
    };
    for c in &compared {
        let r = c.run;
        table += &format!(
            "| {} {} m = {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.0} |\n",
            r.potential,
            r.sign,
            r.m,
            element_name(r.element),
            r.mesh_n,
            r.dofs,
            e(c.alpha_error),
            e(data.alpha_at_amplitude_over_threshold * c.threshold_estimate),
            e(c.amplitude_error),
            e(c.crease_error),
            r.stop,
            r.steps,
            r.seconds,
            r.memory_mib
        );
    }
    (data, table)
}

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "fit".into());
    let exe = std::env::var("RESTUBE").unwrap_or_else(|_| "target/release/restube".into());
    let uptime = || {
        Command::new("uptime")
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default()
    };
    let runs = if mode == "measure" {
        let start = uptime();
        let runs = measure(&exe);
        let preamble = format!("# runs started ({start})\n# runs ended ({})\n", uptime());
        let text = runs_file_text(&preamble, HEADER, runs.iter().map(Run::csv));
        std::fs::write(RUNS, text).expect("write the runs");
        runs
    } else {
        let text =
            std::fs::read_to_string(RUNS).expect("data/buckle_runs.csv (run `measure` first)");
        text.lines().filter_map(Run::parse).collect()
    };
    let note = runs_note(RUNS);
    let mut conv = Convergence::committed()
        .expect("data/convergence.toml")
        .clone();
    let (data, table) = fit(&runs, &conv, &note);
    eprintln!("{data:#?}");
    print!("{table}");
    std::fs::write(TABLE, &table).expect("write the table");
    conv.buckle = Some(data);
    let text = conv.committed_text().expect("serialise");
    std::fs::write(OUT, text).expect("write data/convergence.toml");
    eprintln!("wrote {OUT}, {TABLE}");
}
