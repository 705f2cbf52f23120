//! The planner (`restube plan`, `restube eigen --accuracy`): a plan for every shipped scene, bad
//! scenes refused, and planned FE thresholds checked against the Riccati clamped value computed
//! here independently (`restube threshold --faces clamped`). The full grid of targets (1e-2 to
//! 1e-4, time and memory against the estimates) is `scripts/bench-accuracy`: these are its cheap
//! corners.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

fn restube(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_restube"))
        .args(args)
        .output()
        .expect("run restube")
}

fn mpirun(args: &[&str]) -> Output {
    mpirun_on(1, args)
}

fn mpirun_on(ranks: usize, args: &[&str]) -> Output {
    Command::new("mpirun")
        .args([
            "-n",
            &ranks.to_string(),
            "--oversubscribe",
            env!("CARGO_BIN_EXE_restube"),
        ])
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("run mpirun")
}

fn json(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "exit {:?}: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

/// The Riccati clamped-face threshold (m, alpha) over m = 2..m_max, by the Riccati solver.
fn riccati_clamped(potential: &str, sign: &str, m_max: u32) -> (u64, f64) {
    let v = json(&restube(&[
        "threshold",
        "--potential",
        potential,
        "--sign",
        sign,
        "--ratio",
        "2",
        "--faces",
        "clamped",
        "--m-max",
        &m_max.to_string(),
        "--format",
        "json",
    ]));
    (
        v["critical"]["m"].as_u64().unwrap(),
        v["critical"]["alpha"].as_f64().unwrap(),
    )
}

/// The `computation` row of `restube plan SCENE --format json` (with `extra` flags).
fn planned_row(scene: &Path, extra: &[&str], computation: &str) -> Value {
    let mut args = vec!["plan", scene.to_str().unwrap(), "--format", "json"];
    args.extend_from_slice(extra);
    let v = json(&restube(&args));
    v["computations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["computation"] == computation)
        .cloned()
        .unwrap_or_else(|| panic!("no {computation} row: {v}"))
}

/// The check named `name` of a planned run's `plan`.
fn plan_check<'a>(plan: &'a Value, name: &str) -> &'a Value {
    plan["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["check"] == name)
        .unwrap_or_else(|| panic!("no {name} check: {plan}"))
}

fn tmp(name: &str, text: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("restube-plan-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn every_shipped_scene_has_a_plan_with_estimates() {
    let scenes: Vec<_> = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    assert!(scenes.len() >= 3);
    for scene in scenes {
        let s = scene.to_str().unwrap();
        let v = json(&restube(&["plan", s, "--format", "json"]));
        let comps = v["computations"]
            .as_array()
            .unwrap_or_else(|| panic!("{s}: {v}"));
        assert!(!comps.is_empty(), "{s}");
        for c in comps {
            let secs = c["estimated_seconds"].as_f64().unwrap();
            assert!(secs.is_finite() && secs > 0.0, "{s}: {c}");
            assert!(
                c["estimated_memory_mib"].as_f64().unwrap() > 0.0,
                "{s}: {c}"
            );
            if c["computation"] == "fe-eigen" {
                let e = c["estimated_error"].as_f64().unwrap();
                assert!(e > 0.0 && e < 1.0, "{s}: {c}");
                assert!(c["fe"]["dofs"].as_u64().unwrap() > 0);
            }
        }
        let text = restube(&["plan", s]);
        assert!(text.status.success());
        assert!(String::from_utf8_lossy(&text.stdout).contains("estimated"));
    }
}

#[test]
fn the_buckle_plan_is_the_scenes_mesh_on_a_mirror_sector_of_the_critical_mode() {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/buckle_paper.toml");
    let buckle = planned_row(&scene, &[], "buckle");
    let (m, _) = riccati_clamped("parabolic", "tensile", 40);
    assert_eq!(buckle["fe"]["sector"], format!("mirror pi/{m}"), "{buckle}");
    assert!(buckle["fe"]["grading"].as_f64().unwrap() > 1.0, "{buckle}");
}

#[test]
fn bad_scenes_exit_2_with_one_message() {
    let cases = [
        ("missing", None),
        ("syntax.toml", Some("potential = [")),
        ("accuracy.toml", Some("accuracy = 0.5\n")),
        ("unknown.toml", Some("acuracy = 1e-3\n")),
        ("fe.toml", Some("[fe]\nmesh_n = 0\n")),
    ];
    for (name, text) in cases {
        let path = match text {
            Some(t) => tmp(name, t),
            None => std::env::temp_dir().join("restube-no-such-scene.toml"),
        };
        let out = restube(&["plan", path.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.starts_with("error: ") && !err.contains("panicked"),
            "{name}: {err}"
        );
    }
    let out = restube(&[
        "plan",
        concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper.toml"),
        "--ranks",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

/// The plan's JSON keys, and the planned FE threshold within the target of the Riccati value.
fn planned(potential: &str, sign: &str, accuracy: &str, m_max: u32) -> (Value, f64) {
    planned_on(1, potential, sign, accuracy, m_max)
}

/// [`planned`] on `ranks` ranks.
fn planned_on(
    ranks: usize,
    potential: &str,
    sign: &str,
    accuracy: &str,
    m_max: u32,
) -> (Value, f64) {
    let (m, alpha) = riccati_clamped(potential, sign, m_max);
    let v = json(&mpirun_on(
        ranks,
        &[
            "eigen",
            "--potential",
            potential,
            "--sign",
            sign,
            "--ratio",
            "2",
            "--m-max",
            &m_max.to_string(),
            "--accuracy",
            accuracy,
            "--format",
            "json",
        ],
    ));
    let plan = &v["plan"];
    for key in [
        "element",
        "mesh_n",
        "ntheta",
        "grading",
        "sector",
        "estimated_error",
        "estimated_seconds",
    ] {
        assert!(plan.get(key).is_some(), "plan.{key} missing: {plan}");
    }
    assert_eq!(plan["planned"], true);
    assert_eq!(v["m"].as_u64().unwrap(), m, "{v}");
    let error = v["alpha"].as_f64().unwrap() / alpha - 1.0;
    let target: f64 = accuracy.parse().unwrap();
    assert!(
        error.abs() <= target,
        "{potential} {sign} {accuracy}: error {error:+.3e}: {plan}"
    );
    assert!(
        error > -1e-6,
        "FE thresholds converge from above: {error:+.3e}"
    );
    assert_eq!(plan["met"], true, "{plan}");
    (v, error)
}

#[test]
fn the_memory_estimate_is_per_rank_on_pieces() {
    // On 2 ranks each rank holds its piece: the largest rank's measured peak is within the
    // planner's factor 3 of its per-rank estimate (about half the sum, plus the per-process
    // libraries), and on more ranks the per-rank estimate falls while the sum grows by the
    // per-process part alone.
    let (v, _) = planned_on(2, "parabolic", "tensile", "1e-3", 40);
    let plan = &v["plan"];
    let est = plan["estimated_memory_mib_per_rank"].as_f64().unwrap();
    let ranks: Vec<f64> = v["peak_memory_mib_per_rank"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_f64().unwrap())
        .collect();
    assert_eq!(ranks.len(), 2, "{v}");
    let largest = ranks.iter().copied().fold(0.0, f64::max);
    let ratio = largest / est;
    assert!(
        (1.0 / 3.0..=3.0).contains(&ratio),
        "largest rank {largest} MiB, estimated {est}"
    );
    assert!(est < plan["estimated_memory_mib"].as_f64().unwrap());
    let check = plan_check(plan, "memory per rank estimate");
    assert_eq!(check["passed"], true, "{check}");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/fe_accuracy.toml");
    let on = |r: &str| {
        let c = planned_row(&scene, &["--ranks", r], "fe-eigen");
        (
            c["estimated_memory_mib"].as_f64().unwrap(),
            c["estimated_memory_mib_per_rank"].as_f64().unwrap(),
        )
    };
    let ((sum2, per2), (sum8, per8)) = (on("2"), on("8"));
    assert!(
        per8 < per2 && sum8 > sum2,
        "2 ranks {sum2}/{per2}, 8 ranks {sum8}/{per8}"
    );
    // The planned post-buckling path on 2 ranks, on pieces: its largest rank against the
    // per-rank estimate.
    let dir = std::env::temp_dir().join(format!("restube-plan-ranks-{}", std::process::id()));
    let (code, v) = buckle_on(
        2,
        &[
            "--potential",
            "parabolic",
            "--ratio",
            "2",
            "--max-steps",
            "20",
            "--accuracy",
            "1e-2",
        ],
        &dir,
    );
    assert_eq!(code, Some(0), "{v}");
    assert_eq!(v["assembly"], "pieces", "{v}");
    let plan = &v["plan"];
    let check = plan_check(plan, "memory per rank estimate");
    assert_eq!(check["passed"], true, "{check}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn accuracy_1e3_parabolic_tensile_is_within_1e3_of_riccati_clamped() {
    let (v, _) = planned("parabolic", "tensile", "1e-3", 40);
    // Cheaper than the uniform full-ring Mini mesh the plan compares itself with.
    let est = v["plan"]["estimated_dofs"].as_u64().unwrap();
    let why = v["plan"]["why"].as_array().unwrap();
    assert!(
        why.iter()
            .any(|w| w.as_str().unwrap().contains("uniform Mini")),
        "{why:?}"
    );
    assert!(est < 30_000, "{est} unknowns for 1e-3");
}

#[test]
fn high_m_compressive_modes_are_planned_on_a_sector_and_meet_their_targets() {
    // Parabolic compressive Ro/Ri = 2 is m = 27; logarithmic m = 13; exponential tensile m = 7.
    for (potential, sign, accuracy) in [
        ("parabolic", "compressive", "1e-2"),
        ("parabolic", "compressive", "1e-3"),
        ("logarithmic", "compressive", "1e-2"),
        ("exponential", "tensile", "1e-2"),
    ] {
        let (v, error) = planned(potential, sign, accuracy, 40);
        let plan = &v["plan"];
        let m = v["m"].as_u64().unwrap();
        let sector = plan["sector"].as_str().unwrap();
        assert!(
            sector == format!("mirror pi/{m}") || sector == format!("periodic 2pi/{m}"),
            "{plan}"
        );
        // The estimate is claimed within 3x of the measured error (the target itself is met above).
        let est = plan["estimated_error"].as_f64().unwrap();
        let ratio = error.abs() / est;
        assert!((1.0 / 3.0..=3.0).contains(&ratio), "{potential} {sign} {accuracy}: measured {error:.2e} / estimated {est:.2e} = {ratio:.2}");
    }
}

#[test]
fn explicit_mesh_settings_win_and_a_missed_target_is_reported() {
    let out = mpirun(&[
        "eigen",
        "--potential",
        "parabolic",
        "--sign",
        "tensile",
        "--ratio",
        "2",
        "--accuracy",
        "1e-3",
        "--element",
        "mini",
        "--mesh-n",
        "6",
        "--format",
        "json",
    ]);
    // Mini at 6 radial layers is far from 1e-3: exit 1, the output kept, a warning.
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["plan"]["planned"], false);
    assert_eq!(v["plan"]["element"], "mini");
    assert_eq!(v["plan"]["mesh_n"], 6);
    assert_eq!(v["plan"]["met"], false);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("missed"), "{err}");
}

/// `restube buckle --accuracy` runs on one rank (JSON on stdout, exit code 0 or 1 kept).
fn buckle(args: &[&str], out: &Path) -> (Option<i32>, Value) {
    buckle_on(1, args, out)
}

/// [`buckle`] on `ranks` ranks.
fn buckle_on(ranks: usize, args: &[&str], out: &Path) -> (Option<i32>, Value) {
    let mut all = vec!["buckle", "--format", "json", "--out", out.to_str().unwrap()];
    all.extend_from_slice(args);
    let o = mpirun_on(ranks, &all);
    let v = serde_json::from_slice(&o.stdout).unwrap_or_else(|_| {
        panic!(
            "exit {:?}: {}",
            o.status.code(),
            String::from_utf8_lossy(&o.stderr)
        )
    });
    (o.status.code(), v)
}

/// A planned post-buckling run (parabolic tensile Ro/Ri = 2, accuracy 1e-2 of alpha where the
/// branch reaches A = 0.01 Ri) chooses its mesh from the calibration, reports the plan in its
/// JSON and its HDF5 attributes, and meets its target against a finer run (Taylor-Hood at 24
/// layers graded 4, whose own error is ~1e-4) — or says it missed it (exit 1).
#[test]
fn a_planned_buckle_run_meets_or_reports_its_target() {
    let dir = std::env::temp_dir().join(format!("restube-plan-buckle-{}", std::process::id()));
    let base = [
        "--potential",
        "parabolic",
        "--sign",
        "tensile",
        "--ratio",
        "2",
        "--max-steps",
        "20",
    ];
    let mut args = base.to_vec();
    args.extend(["--accuracy", "1e-2"]);
    let (code, v) = buckle(&args, &dir.join("planned"));
    let plan = &v["plan"];
    assert_eq!(plan["planned"], true, "{plan}");
    assert_eq!(plan["element"], "taylor-hood", "{plan}");
    assert_eq!(plan["sector"], "mirror pi/8", "{plan}");
    assert_eq!(plan["calibration"], "converged", "{plan}");
    let estimated = plan["estimated_error"].as_f64().unwrap();
    assert!(estimated > 0.0 && estimated <= 1e-2 / 1.9, "{plan}");
    assert!(plan["estimated_seconds"].as_f64().unwrap() > 0.0);
    for check in [
        "threshold",
        "mode",
        "amplitude reached",
        "branch error",
        "time estimate",
    ] {
        assert!(
            plan["checks"]
                .as_array()
                .unwrap()
                .iter()
                .any(|c| c["check"] == check),
            "check {check} missing: {plan}"
        );
    }
    // The run file carries the plan and its outcome.
    let run = restube::continuation::run::Branch::read(&dir.join("planned"), "planned")
        .expect("the run file");
    use restube::output::branch_file::Value as H5;
    match run.attribute("plan_estimated_error") {
        Some(H5::Real(e)) => assert!((e / estimated - 1.0).abs() < 1e-12),
        other => panic!("plan_estimated_error: {other:?}"),
    }
    assert!(matches!(run.attribute("plan_met"), Some(H5::Text(_))));
    assert!(matches!(run.attribute("plan_element"), Some(H5::Text(t)) if t == "taylor-hood"));
    // Against a finer run.
    let mut fine = base.to_vec();
    fine.extend([
        "--element",
        "taylor-hood",
        "--mesh-n",
        "24",
        "--grading",
        "4",
        "--mirror",
    ]);
    let (fine_code, f) = buckle(&fine, &dir.join("fine"));
    assert_eq!(fine_code, Some(0), "{f}");
    assert!(f.get("plan").is_none(), "no accuracy, no plan: {f}");
    let (a, r) = (
        v["alpha_at_amplitude"]
            .as_f64()
            .expect("the planned path reaches A = 0.01 Ri"),
        f["alpha_at_amplitude"]
            .as_f64()
            .expect("the fine path reaches A = 0.01 Ri"),
    );
    let measured = (a / r - 1.0).abs();
    match plan["met"].as_bool() {
        Some(true) => {
            assert_eq!(code, Some(0));
            assert!(
                measured <= 1e-2,
                "claimed met, measured {measured:.2e}: {plan}"
            );
        }
        Some(false) => assert_eq!(code, Some(1), "a miss is exit 1: {plan}"),
        None => panic!("a calibrated case is verified: {plan}"),
    }
    let spread = restube::plan::data::Convergence::committed()
        .unwrap()
        .buckle
        .as_ref()
        .unwrap()
        .alpha_at_amplitude_spread;
    assert!(
        measured <= estimated * spread && measured >= estimated / spread,
        "measured {measured:.2e}, estimated {estimated:.2e} (spread {spread:.1}x)"
    );
}

/// Explicit mesh settings win over the buckle planner (estimated only), a case the calibration
/// marks not converged is warned about rather than promised, and bad accuracies are exit 2.
#[test]
fn buckle_plans_keep_given_meshes_warn_on_unconverged_cases_and_refuse_bad_accuracies() {
    let given = tmp(
        "buckle_given.toml",
        "potential = \"parabolic\"\naccuracy = 1e-3\n[tube]\nr_inner = 1.0\nr_outer = 2.0\n\
         [fe]\nelement = \"taylor-hood\"\nmesh_n = 10\nmirror = true\n[buckle]\nmax_steps = 20\n",
    );
    let b = planned_row(&given, &[], "buckle");
    assert_eq!(b["fe"]["mesh_n"], 10, "{b}");
    assert!(
        b["model"].as_str().unwrap().contains("the scene's mesh"),
        "{b}"
    );
    let compressive = tmp(
        "buckle_compressive.toml",
        "potential = \"parabolic\"\nsign = \"compressive\"\naccuracy = 1e-2\n\
         [tube]\nr_inner = 1.0\nr_outer = 2.0\n[buckle]\nmax_steps = 20\n",
    );
    let b = planned_row(&compressive, &[], "buckle");
    assert!(
        b["model"]
            .as_str()
            .unwrap()
            .contains("chosen for the accuracy"),
        "{b}"
    );
    assert_eq!(b["fe"]["sector"], "mirror pi/27", "{b}");
    assert!(
        b["warnings"].as_array().unwrap().iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("did not converge")
            && w.as_str().unwrap().contains("not a promise")),
        "{b}"
    );
    for bad in ["0", "nan", "1", "-0.001", "inf"] {
        let out = restube(&[
            "buckle",
            "--potential",
            "parabolic",
            "--ratio",
            "2",
            "--accuracy",
            bad,
            "--out",
            std::env::temp_dir()
                .join("restube-plan-bad")
                .to_str()
                .unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--accuracy {bad}: {err}");
        assert!(
            err.contains("accuracy") && !err.contains("panicked"),
            "--accuracy {bad}: {err}"
        );
    }
}

/// With explicit mesh settings the buckle run is only estimated and checked: Taylor-Hood at 6
/// layers cannot give alpha at A = 0.01 Ri to 1e-4, and the run says so (exit 1, the output kept).
#[test]
fn a_given_buckle_mesh_that_misses_its_accuracy_is_exit_1_with_the_output() {
    let dir = std::env::temp_dir().join(format!("restube-plan-buckle-miss-{}", std::process::id()));
    let o = mpirun(&[
        "buckle",
        "--potential",
        "parabolic",
        "--ratio",
        "2",
        "--accuracy",
        "1e-4",
        "--element",
        "taylor-hood",
        "--mesh-n",
        "6",
        "--mirror",
        "--max-steps",
        "8",
        "--format",
        "json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("missed"), "{err}");
    let v: Value = serde_json::from_slice(&o.stdout).expect("the report is kept");
    assert_eq!(v["plan"]["planned"], false, "{v}");
    assert_eq!(v["plan"]["mesh_n"], 6);
    assert_eq!(v["plan"]["met"], false, "{}", v["plan"]);
    assert!(v["plan"]["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains("above the accuracy asked")));
}
