//! Calibrates the planner's error and cost models (`data/convergence.toml`) from FE runs of
//! `restube eigen` against the Riccati clamped value: `scripts/calibrate-convergence`.
//!
//! ```text
//! cargo run --release --example calibrate_convergence -- measure   # run the solves, then fit
//! cargo run --release --example calibrate_convergence -- remeasure cost,taylor-hood   # only those
//! cargo run --release --example calibrate_convergence -- fit       # fit data/convergence_runs.csv
//! ```
//!
//! The runs (`data/convergence_runs.csv`, committed beside the fit):
//! - **train**: parabolic tensile (m = 8), parabolic compressive (m = 27), logarithmic
//!   compressive, exponential tensile (Ro/Ri = 2) and parabolic tensile Ro/Ri = 3 (m = 5..27):
//!   Mini and Taylor–Hood on mirror sectors pi / m, 7 meshes
//!   (radial layers, cells per wavelength) x grading 1 and 6, plus a few whole rings and periodic
//!   sectors (the error model must not depend on the domain);
//!   and exponential compressive (m = 51). (With m = 51 held out, the m exponent fitted on
//!   m = 5..27 underestimated its errors 2.8x, and without the m exponent the m = 27 errors were
//!   overestimated 5x: all m are fitted; the out-of-sample check is `scripts/bench-accuracy`, whose
//!   planned meshes are not on the calibration grid);
//! - **cost**: whole rings from 1e4 to 2e5 unknowns on 1 and 2 ranks for the time and memory laws.
//!
//! The fit: `log e = log C + log(R_p + c A_p)` by least squares over a grid of (p, c) with C in
//! closed form ([`restube::plan::fe`]); costs by relative least squares for each exponent on a grid.

use restube::model::{Potential, Tube};
use restube::plan::data::{
    fit_power_law, runs_file_text, runs_note, Convergence, CostData, ElementData, RiccatiData,
};
use restube::plan::fe::{MeshShape, ModeProfile};
use restube::scene::{Element, FeSpec};
use restube::stability::{critical_amplitude, Faces, Sign, StabilityProblem, ThresholdSettings};
use std::collections::BTreeMap;
use std::process::Command;

const RUNS: &str = "data/convergence_runs.csv";
const OUT: &str = "data/convergence.toml";
const HEADER: &str = "set,potential,sign,ratio,element,ranks,mesh_n,ntheta,grading,sector,mirror,m,dofs,alpha,riccati_alpha,error,evaluations,seconds,setup_seconds,memory_mib,wall_seconds,cpu_seconds";

#[derive(Debug, Clone)]
struct Run {
    set: String,
    potential: String,
    sign: String,
    ratio: f64,
    element: Element,
    ranks: usize,
    mesh_n: usize,
    ntheta: usize,
    grading: f64,
    sector: usize,
    mirror: bool,
    m: u32,
    dofs: usize,
    alpha: f64,
    riccati_alpha: f64,
    error: f64,
    evaluations: usize,
    seconds: f64,
    setup_seconds: f64,
    memory_mib: f64,
    wall_seconds: f64,
    /// CPU seconds of the FE work on the busiest rank (NaN in runs measured before it was recorded).
    cpu_seconds: f64,
}

fn element_name(e: Element) -> &'static str {
    e.name()
}

fn parse_element(s: &str) -> Element {
    if s == "taylor-hood" {
        Element::TaylorHood
    } else {
        Element::Mini
    }
}

impl Run {
    fn csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{:.12},{:.12},{:.6e},{},{:.4},{:.4},{:.1},{:.3},{:.4}",
            self.set,
            self.potential,
            self.sign,
            self.ratio,
            element_name(self.element),
            self.ranks,
            self.mesh_n,
            self.ntheta,
            self.grading,
            self.sector,
            self.mirror,
            self.m,
            self.dofs,
            self.alpha,
            self.riccati_alpha,
            self.error,
            self.evaluations,
            self.seconds,
            self.setup_seconds,
            self.memory_mib,
            self.wall_seconds,
            self.cpu_seconds
        )
    }

    fn parse(line: &str) -> Option<Run> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 21 && f.len() != 22 {
            return None;
        }
        Some(Run {
            set: f[0].into(),
            potential: f[1].into(),
            sign: f[2].into(),
            ratio: f[3].parse().ok()?,
            element: parse_element(f[4]),
            ranks: f[5].parse().ok()?,
            mesh_n: f[6].parse().ok()?,
            ntheta: f[7].parse().ok()?,
            grading: f[8].parse().ok()?,
            sector: f[9].parse().ok()?,
            mirror: f[10].parse().ok()?,
            m: f[11].parse().ok()?,
            dofs: f[12].parse().ok()?,
            alpha: f[13].parse().ok()?,
            riccati_alpha: f[14].parse().ok()?,
            error: f[15].parse().ok()?,
            evaluations: f[16].parse().ok()?,
            seconds: f[17].parse().ok()?,
            setup_seconds: f[18].parse().ok()?,
            memory_mib: f[19].parse().ok()?,
            wall_seconds: f[20].parse().ok()?,
            cpu_seconds: f.get(21).and_then(|x| x.parse().ok()).unwrap_or(f64::NAN),
        })
    }

    fn fe(&self) -> FeSpec {
        FeSpec {
            element: self.element,
            mesh_n: self.mesh_n,
            ntheta: Some(self.ntheta),
            grading: (self.grading > 1.0).then_some(self.grading),
            sector: (self.sector > 0).then_some(self.sector),
            mirror: self.mirror,
            ..FeSpec::default()
        }
    }

    fn problem(&self) -> StabilityProblem {
        let sign = if self.sign == "tensile" {
            Sign::Tensile
        } else {
            Sign::Compressive
        };
        StabilityProblem::new(
            Potential::parse(&self.potential).expect("built-in"),
            Tube {
                r_inner: 1.0,
                r_outer: self.ratio,
                mu: 1.0,
            },
            sign,
            Faces::Clamped,
            self.m,
        )
        .expect("valid")
    }
}

/// A planned measurement: what to run.
struct Job {
    set: &'static str,
    potential: &'static str,
    sign: &'static str,
    ratio: f64,
    element: Element,
    ranks: usize,
    mesh_n: usize,
    /// Cells per wavelength (mirror/periodic) or None: the ring's default square cells.
    per_wavelength: Option<usize>,
    grading: f64,
    domain: &'static str,
    m_max: u32,
}

fn riccati_critical(potential: &str, sign: &str, ratio: f64, m_max: u32) -> (u32, f64) {
    let sign = if sign == "tensile" {
        Sign::Tensile
    } else {
        Sign::Compressive
    };
    let p = StabilityProblem::new(
        Potential::parse(potential).unwrap(),
        Tube {
            r_inner: 1.0,
            r_outer: ratio,
            mu: 1.0,
        },
        sign,
        Faces::Clamped,
        2,
    )
    .unwrap();
    let scan = restube::stability::scan_modes(&p, 2, m_max, &ThresholdSettings::default()).unwrap();
    let c = scan.critical.unwrap();
    (c.m, c.alpha.unwrap())
}

/// Mesh pairs (radial layers, cells per wavelength): a refinement diagonal (both halved), and
/// off-diagonal points that separate the radial from the angular term of the error model.
const MINI_MESHES: [(usize, usize); 7] = [
    (12, 32),
    (24, 64),
    (48, 128),
    (24, 32),
    (48, 64),
    (12, 64),
    (24, 128),
];
const TH_MESHES: [(usize, usize); 7] = [
    (4, 12),
    (8, 24),
    (16, 48),
    (8, 12),
    (16, 24),
    (32, 48),
    (16, 12),
];

fn jobs() -> Vec<Job> {
    let mut out = Vec::new();
    // Kept affordable (about 200 runs of 1 to 5 s on the shared 2-core VM): coarse meshes and
    // rates, not converged answers.
    let cases: [(&str, &str, &str, f64, u32); 6] = [
        ("train", "parabolic", "tensile", 2.0, 40),
        ("train", "logarithmic", "compressive", 2.0, 40),
        ("train", "exponential", "tensile", 2.0, 40),
        ("train", "parabolic", "tensile", 3.0, 40),
        ("train", "parabolic", "compressive", 2.0, 40),
        ("train", "exponential", "compressive", 2.0, 80),
    ];
    for (set, potential, sign, ratio, m_max) in cases {
        for (element, meshes) in [
            (Element::Mini, MINI_MESHES),
            (Element::TaylorHood, TH_MESHES),
        ] {
            for g in [1.0, 6.0] {
                for &(n, w) in &meshes {
                    out.push(Job {
                        set,
                        potential,
                        sign,
                        ratio,
                        element,
                        ranks: 1,
                        mesh_n: n,
                        per_wavelength: Some(w),
                        grading: g,
                        domain: "mirror",
                        m_max,
                    });
                }
            }
            // The same meshes on the other domains (a few): the model must not depend on them.
            if set == "train" && potential == "parabolic" && ratio == 2.0 {
                for domain in ["periodic", "ring"] {
                    for &(n, w) in &meshes[..2] {
                        out.push(Job {
                            set,
                            potential,
                            sign,
                            ratio,
                            element,
                            ranks: 1,
                            mesh_n: n,
                            per_wavelength: Some(w),
                            grading: 1.0,
                            domain,
                            m_max,
                        });
                    }
                }
            }
        }
    }
    for ranks in [1, 2] {
        let sizes: [(Element, &[usize]); 2] = if ranks == 1 {
            [
                (Element::Mini, &[8, 16, 32, 54, 82]),
                (Element::TaylorHood, &[4, 8, 16, 32, 48]),
            ]
        } else {
            [
                (Element::Mini, &[16, 54, 82]),
                (Element::TaylorHood, &[8, 32, 48]),
            ]
        };
        for (element, sizes) in sizes {
            for &n in sizes {
                out.push(Job {
                    set: "cost",
                    potential: "parabolic",
                    sign: "tensile",
                    ratio: 2.0,
                    element,
                    ranks,
                    mesh_n: n,
                    per_wavelength: None,
                    grading: 1.0,
                    domain: "ring",
                    m_max: 40,
                });
            }
        }
    }
    out
}

/// Whether a run (set, element) is in `only`: comma-separated sets and element names
/// ("cost,taylor-hood"); None selects everything.
fn selected(only: Option<&str>, set: &str, element: Element) -> bool {
    only.is_none_or(|o| o.split(',').any(|w| w == set || w == element_name(element)))
}

fn measure(exe: &str, only: Option<&str>) -> Vec<Run> {
    let mut crit: BTreeMap<String, (u32, f64)> = BTreeMap::new();
    let mut runs = Vec::new();
    let all: Vec<Job> = jobs()
        .into_iter()
        .filter(|j| selected(only, j.set, j.element))
        .collect();
    for (i, j) in all.iter().enumerate() {
        let key = format!("{} {} {}", j.potential, j.sign, j.ratio);
        let (m, _) = *crit
            .entry(key)
            .or_insert_with(|| riccati_critical(j.potential, j.sign, j.ratio, j.m_max));
        let mut args: Vec<String> = vec![
            "eigen".into(),
            "--potential".into(),
            j.potential.into(),
            "--sign".into(),
            j.sign.into(),
            "--ratio".into(),
            j.ratio.to_string(),
            "--element".into(),
            element_name(j.element).into(),
            "--mesh-n".into(),
            j.mesh_n.to_string(),
            "--alpha-rtol".into(),
            "1e-9".into(),
            "--m-max".into(),
            j.m_max.to_string(),
            "--format".into(),
            "json".into(),
        ];
        let (sector, mirror) = match j.domain {
            "mirror" => (2 * m as usize, true),
            "periodic" => (m as usize, false),
            _ => (0, false),
        };
        if sector > 0 {
            args.extend(["--sector".into(), sector.to_string()]);
        }
        if mirror {
            args.push("--mirror".into());
        }
        let ntheta = j.per_wavelength.map(|w| {
            let span_waves = match j.domain {
                "mirror" => 0.5,
                "periodic" => 1.0,
                _ => f64::from(m),
            };
            let n = (w as f64 * span_waves).round().max(1.0) as usize;
            if j.domain == "periodic" {
                n
            } else {
                n + n % 2
            }
        });
        if let Some(n) = ntheta {
            args.extend(["--ntheta".into(), n.to_string()]);
        }
        if j.grading > 1.0 {
            args.extend(["--grading".into(), j.grading.to_string()]);
        }
        let t0 = std::time::Instant::now();
        let out = Command::new("mpirun")
            .args(["-n", &j.ranks.to_string(), "--oversubscribe", exe])
            .args(&args)
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .output()
            .expect("mpirun runs");
        let wall = t0.elapsed().as_secs_f64();
        let Ok(v) = serde_json::from_slice::<serde_json::Value>(&out.stdout) else {
            eprintln!(
                "[{}/{}] {:?} failed: {}",
                i + 1,
                all.len(),
                args,
                String::from_utf8_lossy(&out.stderr)
            );
            continue;
        };
        let num = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
        let fe = FeSpec {
            element: j.element,
            mesh_n: j.mesh_n,
            ntheta,
            grading: (j.grading > 1.0).then_some(j.grading),
            sector: (sector > 0).then_some(sector),
            mirror,
            ..FeSpec::default()
        };
        let face = if j.sign == "tensile" {
            restube::stability::Face::Inner
        } else {
            restube::stability::Face::Outer
        };
        let shape = MeshShape::of(&fe, 1.0, j.ratio, face).expect("mesh");
        let run = Run {
            set: j.set.into(),
            potential: j.potential.into(),
            sign: j.sign.into(),
            ratio: j.ratio,
            element: j.element,
            ranks: j.ranks,
            mesh_n: j.mesh_n,
            ntheta: shape.ntheta,
            grading: j.grading,
            sector,
            mirror,
            m: v["m"].as_u64().unwrap_or(0) as u32,
            dofs: v["dofs"].as_u64().unwrap_or(0) as usize,
            alpha: num("alpha"),
            riccati_alpha: num("riccati_alpha"),
            error: num("relative_difference"),
            evaluations: v["evaluations"].as_array().map_or(0, |a| a.len()),
            seconds: num("seconds"),
            setup_seconds: num("setup_seconds"),
            memory_mib: num("peak_memory_mib"),
            wall_seconds: wall,
            cpu_seconds: num("cpu_seconds"),
        };
        if run.dofs != shape.dofs(j.element) {
            eprintln!(
                "note: dofs {} != predicted {} for {:?}",
                run.dofs,
                shape.dofs(j.element),
                args
            );
        }
        eprintln!(
            "[{}/{}] {} {} {} {} n={} nt={} g={} {} m={} dofs={} err={:+.3e} {:.2}s",
            i + 1,
            all.len(),
            run.set,
            run.potential,
            run.sign,
            element_name(run.element),
            run.mesh_n,
            run.ntheta,
            run.grading,
            j.domain,
            run.m,
            run.dofs,
            run.error,
            run.seconds
        );
        runs.push(run);
    }
    runs
}

/// Per-row layer data for the error fit.
struct Row {
    run: Run,
    profile: ModeProfile,
    shape: MeshShape,
}

fn rows(runs: &[Run], element: Element, sets: &[&str]) -> Vec<Row> {
    let mut cache: BTreeMap<String, ModeProfile> = BTreeMap::new();
    let mut out = Vec::new();
    for r in runs
        .iter()
        .filter(|r| r.element == element && sets.contains(&r.set.as_str()) && r.ranks == 1)
    {
        // The asymptotic range: above the search's floor, below the coarse-mesh regime (Taylor–
        // Hood's meshes of 4 layers, errors of 2e-2 to 7e-2, are not in it yet).
        let coarse = if element == Element::TaylorHood {
            1e-2
        } else {
            3e-2
        };
        if !(r.error.is_finite() && r.error > 2e-8 && r.error < coarse) {
            continue;
        }
        let key = format!("{} {} {} {}", r.potential, r.sign, r.ratio, r.m);
        let profile = cache
            .entry(key)
            .or_insert_with(|| {
                let p = r.problem();
                let a = critical_amplitude(&p, &ThresholdSettings::default())
                    .unwrap()
                    .unwrap()
                    * p.sign.factor();
                ModeProfile::new(&p, a).unwrap()
            })
            .clone();
        let face = profile.wrinkling_face;
        let shape = MeshShape::of(&r.fe(), 1.0, r.ratio, face).unwrap();
        out.push(Row {
            run: r.clone(),
            profile,
            shape,
        });
    }
    out
}

fn terms(row: &Row, p: f64, q: f64) -> (f64, f64) {
    let m = f64::from(row.profile.m);
    let dtheta = row.shape.domain.span() / row.shape.ntheta as f64;
    (
        row.profile.radial_term(&row.shape.radii, p),
        (m * dtheta).powf(q),
    )
}

/// (p, q, C, c, rms, max |log ratio|) minimising the squared log error: radial order p and
/// angular order q on grids, c on a log grid, C in closed form.
fn fit_error(rows: &[Row], beta: f64) -> (f64, f64, f64, f64, f64, f64) {
    let mut best = (0.0, 0.0, 0.0, 0.0, f64::INFINITY, 0.0);
    let grid = |lo: f64, hi: f64, step: f64| {
        (0..=((hi - lo) / step).round() as usize).map(move |k| lo + step * k as f64)
    };
    for p in grid(1.5, 5.5, 0.05) {
        let radial: Vec<f64> = rows.iter().map(|r| terms(r, p, 1.0).0).collect();
        for q in grid(1.5, 6.0, 0.25) {
            let t: Vec<(f64, f64, f64)> = rows
                .iter()
                .zip(&radial)
                .map(|(r, &a)| {
                    (
                        a,
                        terms(r, 1.0, q).1,
                        r.run.error.ln() - beta * f64::from(r.profile.m).ln(),
                    )
                })
                .collect();
            for k in 0..=120 {
                let c = 10f64.powf(-3.0 + 6.0 * k as f64 / 120.0);
                let res: Vec<f64> = t.iter().map(|(a, b, y)| y - (a + c * b).ln()).collect();
                let mean = res.iter().sum::<f64>() / res.len() as f64;
                let ss = res.iter().map(|x| (x - mean).powi(2)).sum::<f64>();
                if ss < best.4 {
                    let worst = res.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max);
                    best = (p, q, mean.exp(), c, ss, worst);
                }
            }
        }
    }
    let n = rows.len().max(1) as f64;
    (best.0, best.1, best.2, best.3, (best.4 / n).sqrt(), best.5)
}

fn fit(runs: &[Run], load: &str) -> Convergence {
    let previous = Convergence::committed().ok().cloned();
    let mut data = Vec::new();
    for element in [Element::Mini, Element::TaylorHood] {
        let train = rows(runs, element, &["train"]);
        // The m exponent on a grid around the fit of the others (m = 5..27 in the train set).
        let (beta, (p, q, c, ang, rms, worst)) = (-12..=4)
            .map(|k| 0.1 * f64::from(k))
            .map(|b| (b, fit_error(&train, b)))
            .min_by(|a, b| a.1 .4.total_cmp(&b.1 .4))
            .expect("a grid");
        let holdout = rows(runs, element, &["holdout"]);
        let est = |r: &Row| {
            let (a, b) = terms(r, p, q);
            c * f64::from(r.profile.m).powf(beta) * (a + ang * b)
        };
        let logs: Vec<f64> = holdout
            .iter()
            .map(|r| (r.run.error / est(r)).ln())
            .collect();
        let bias = (logs.iter().sum::<f64>() / logs.len().max(1) as f64).exp();
        let hscatter = logs.iter().map(|x| x.abs()).fold(0.0, f64::max).exp();
        eprintln!("{}: p = {p:.2}, q = {q:.1}, beta = {beta:.1}, C = {c:.4e}, c_theta = {ang:.3e}, rms log = {rms:.3}, scatter {:.2}x on {} train runs; holdout bias {bias:.2}, scatter {hscatter:.2}x on {} runs", element_name(element), worst.exp(), train.len(), holdout.len());
        for r in &holdout {
            eprintln!("  holdout {} {} n={} nt={} g={} m={}: measured {:.3e} estimated {:.3e} ratio {:.2}", r.run.potential, r.run.sign, r.run.mesh_n, r.run.ntheta, r.run.grading, r.run.m, r.run.error, est(r), r.run.error / est(r));
        }
        let mut calibrated: Vec<String> = train
            .iter()
            .map(|r| {
                format!(
                    "{} {} Ro/Ri = {} (m = {})",
                    r.run.potential, r.run.sign, r.run.ratio, r.run.m
                )
            })
            .collect();
        calibrated.dedup();
        let per: Vec<f64> = train
            .iter()
            .map(|r| r.shape.per_wavelength(r.profile.m))
            .collect();
        let layers: Vec<usize> = train.iter().map(|r| r.shape.layers()).collect();
        // Costs: from every run of the element (train, holdout, cost) per rank count.
        let mut cost = Vec::new();
        for ranks in [1usize, 2] {
            // CPU seconds where recorded (the VM's cores are shared: wall time grows with the
            // neighbours' load, CPU time does not), split into setup and evaluations as the wall
            // time was.
            let rs: Vec<Run> = runs
                .iter()
                .filter(|r| {
                    r.element == element
                        && r.ranks == ranks
                        && r.cpu_seconds.is_finite()
                        && r.seconds > 0.0
                        && r.evaluations > 0
                })
                .map(|r| {
                    let f = r.cpu_seconds / r.seconds;
                    Run {
                        seconds: r.cpu_seconds,
                        setup_seconds: r.setup_seconds * f,
                        ..r.clone()
                    }
                })
                .collect();
            if rs.len() < 3 {
                continue;
            }
            let n = |r: &Run| r.dofs as f64 / 1e4;
            let eval: Vec<(f64, f64)> = rs
                .iter()
                .map(|r| {
                    (
                        n(r),
                        ((r.seconds - r.setup_seconds) / r.evaluations as f64).max(1e-4),
                    )
                })
                .collect();
            let setup: Vec<(f64, f64)> = rs
                .iter()
                .map(|r| (n(r), r.setup_seconds.max(1e-4)))
                .collect();
            let mem: Vec<(f64, f64)> = rs
                .iter()
                .filter(|r| r.memory_mib.is_finite())
                .map(|r| (n(r), r.memory_mib))
                .collect();
            let cs: Vec<f64> = (0..=120).map(|k| 0.6 + 0.01 * k as f64).collect();
            let (e, _) = fit_power_law(&eval, &cs);
            let (s, _) = fit_power_law(&setup, &[1.0]);
            let (mfit, _) = fit_power_law(&mem, &cs);
            // Scatter of the whole FE seconds with the predicted evaluation count.
            let worst = rs
                .iter()
                .map(|r| {
                    let x = n(r);
                    let t = s[0] + s[1] * x + r.evaluations as f64 * (e[0] + e[1] * x.powf(e[2]));
                    let q = t / r.seconds;
                    q.max(1.0 / q)
                })
                .fold(1.0, f64::max);
            eprintln!("  cost {} ranks {ranks}: setup {:?} eval {:?} memory {:?}, time scatter {worst:.2}x over {} runs", element_name(element), s, e, mfit, rs.len());
            cost.push(CostData {
                ranks,
                setup: [s[0], s[1]],
                evaluation: e,
                memory: mfit,
                scatter: worst,
            });
        }
        let mut eval_ok = 0;
        let mut eval_n = 0;
        for r in runs
            .iter()
            .filter(|r| r.element == element && r.error.is_finite() && r.error > 0.0)
        {
            let predicted = restube::plan::fe::evaluations(r.error, 1e-9);
            eval_n += 1;
            if predicted.abs_diff(r.evaluations) <= 1 {
                eval_ok += 1;
            }
        }
        eprintln!("  evaluations predicted within 1 for {eval_ok}/{eval_n} runs");
        data.push(ElementData {
            order: (p * 100.0).round() / 100.0,
            constant: c,
            angular: ang,
            angular_order: (q * 10.0).round() / 10.0,
            m_exponent: (beta * 10.0).round() / 10.0,
            scatter: worst.exp(),
            holdout_bias: (!holdout.is_empty()).then_some(bias),
            holdout_scatter: (!holdout.is_empty()).then_some(hscatter),
            samples: train.len(),
            calibrated_on: calibrated,
            per_wavelength: [
                per.iter().copied().fold(f64::INFINITY, f64::min),
                per.iter().copied().fold(0.0, f64::max),
            ],
            layers: [
                layers.iter().copied().min().unwrap_or(2),
                layers.iter().copied().max().unwrap_or(2),
            ],
            cost,
        });
    }
    let th = data.pop().unwrap();
    let mini = data.pop().unwrap();
    Convergence {
        measured: load.into(),
        mini,
        taylor_hood: th,
        riccati: previous
            .as_ref()
            .map(|p| p.riccati.clone())
            .unwrap_or(RiccatiData {
                seconds_per_unit: 2.5e-5,
                seconds_per_mode: 2e-5,
                error_over_accuracy: 0.05,
                memory_mib: 10.0,
            }),
        buckle: previous.and_then(|p| p.buckle),
    }
}

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "fit".into());
    let exe = std::env::var("RESTUBE").unwrap_or_else(|_| "target/release/restube".into());
    let load = |what: &str| {
        let up = Command::new("uptime")
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default();
        let date = Command::new("date")
            .arg("-u")
            .arg("+%Y-%m-%d")
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
            .unwrap_or_default();
        format!("{what} {date} on this project's 2-core Debian 12 VM (shared; {up})")
    };
    let runs = if mode == "measure" || mode == "remeasure" {
        let start = load("runs started");
        // remeasure SELECTION: only the selected runs again (e.g. "cost,taylor-hood"), the others
        // kept from the file.
        let only = (mode == "remeasure")
            .then(|| std::env::args().nth(2).expect("remeasure SETS_OR_ELEMENTS"));
        let (kept, note) = match &only {
            Some(o) => {
                let text = std::fs::read_to_string(RUNS)
                    .expect("data/convergence_runs.csv (run `measure` first)");
                let note: Vec<String> = text
                    .lines()
                    .filter(|l| l.starts_with("# "))
                    .map(String::from)
                    .collect();
                let kept = text
                    .lines()
                    .filter_map(Run::parse)
                    .filter(|r| !selected(Some(o), &r.set, r.element))
                    .collect::<Vec<_>>();
                (kept, note.join("\n") + "\n")
            }
            None => (Vec::new(), String::new()),
        };
        let mut runs = kept;
        runs.extend(measure(&exe, only.as_deref()));
        let what = only
            .as_ref()
            .map_or("runs".to_string(), |o| format!("runs of {o}"));
        let preamble = format!(
            "{note}# {what} {}\n# {}\n",
            start.trim_start_matches("runs "),
            load(&format!("{what} ended"))
        );
        let text = runs_file_text(&preamble, HEADER, runs.iter().map(Run::csv));
        std::fs::write(RUNS, text).expect("write the runs");
        runs
    } else {
        let text =
            std::fs::read_to_string(RUNS).expect("data/convergence_runs.csv (run `measure` first)");
        text.lines().filter_map(Run::parse).collect()
    };
    let note = runs_note(RUNS);
    let conv = fit(&runs, &format!("fitted by examples/calibrate_convergence.rs to data/convergence_runs.csv ({} runs; {note})", runs.len()));
    let text = conv.committed_text().expect("serialise");
    std::fs::write(OUT, text).expect("write data/convergence.toml");
    eprintln!("wrote {OUT}");
}
