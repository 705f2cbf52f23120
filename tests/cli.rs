//! The command line as scripts use it: JSON shapes, scene files, and bad input (one clear message,
//! exit code 2, never a panic or a NaN).

use std::process::{Command, Output};

fn restube(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_restube"))
        .args(args)
        .output()
        .expect("run restube")
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("restube-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn threshold_json_has_the_documented_shape() {
    let out = restube(&[
        "threshold",
        "--potential",
        "parabolic",
        "--ratio",
        "2",
        "--sign",
        "tensile",
        "--m-min",
        "2",
        "--m-max",
        "12",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["potential"], "parabolic");
    assert_eq!(v["ratio"], 2.0);
    assert_eq!(v["sign"], "tensile");
    assert_eq!(v["faces"], "free");
    assert_eq!(v["critical"]["m"], 8);
    assert!((v["critical"]["alpha"].as_f64().unwrap() - 2.51336).abs() < 1e-4);
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 11);
    assert_eq!(modes[0]["m"], 2);
    assert!((modes[0]["alpha"].as_f64().unwrap() - 3.838).abs() < 1e-3);
}

#[test]
fn no_threshold_below_alpha_max_is_null_not_a_number() {
    let out = restube(&[
        "threshold",
        "--potential",
        "parabolic",
        "--ratio",
        "2",
        "--m",
        "8",
        "--alpha-max",
        "1",
        "--format",
        "json",
    ]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["critical"].is_null());
    assert!(v["modes"][0]["alpha"].is_null());
    let text = restube(&[
        "threshold",
        "--potential",
        "parabolic",
        "--ratio",
        "2",
        "--m",
        "8",
        "--alpha-max",
        "1",
    ]);
    let t = String::from_utf8_lossy(&text.stdout);
    assert!(
        t.contains("none below") && !t.to_lowercase().contains("nan"),
        "{t}"
    );
}

#[test]
fn clamped_faces_and_user_expressions_work_from_the_command_line() {
    let out = restube(&[
        "threshold",
        "--potential",
        "alpha*mu*R*log(R/Ri)*log(R/Ro)",
        "--ratio",
        "2",
        "--sign",
        "compressive",
        "--faces",
        "clamped",
        "--m",
        "13",
        "--format",
        "json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["faces"], "clamped");
    assert_eq!(v["wrinkling_face"], "outer");
    let a = v["critical"]["alpha"].as_f64().unwrap();
    assert!((a + 4.0215).abs() < 1e-3, "{a}");
}

#[test]
fn scene_files_give_the_same_inputs_and_flags_override_them() {
    let dir = tmpdir("scene");
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        "potential = \"logarithmic\"\nsign = \"compressive\"\n[tube]\nr_inner = 0.5\nr_outer = 1.0\n[modes]\nm = 13\n",
    )
    .unwrap();
    let s = scene.to_str().unwrap();
    let from_file = restube(&["threshold", "--scene", s, "--format", "json"]);
    assert!(
        from_file.status.success(),
        "{}",
        String::from_utf8_lossy(&from_file.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&from_file.stdout).unwrap();
    assert_eq!(v["potential"], "logarithmic");
    assert!((v["critical"]["alpha"].as_f64().unwrap() + 4.02145).abs() < 1e-4);
    let overridden = restube(&[
        "threshold",
        "--scene",
        s,
        "--sign",
        "tensile",
        "--format",
        "json",
    ]);
    let w: serde_json::Value = serde_json::from_slice(&overridden.stdout).unwrap();
    assert_eq!(w["sign"], "tensile");
    assert!((w["critical"]["alpha"].as_f64().unwrap() - 4.02145).abs() < 1e-4);
}

#[test]
fn mode_and_sweep_write_tables_and_figures() {
    let dir = tmpdir("outputs");
    let d = dir.to_str().unwrap();
    let out = restube(&[
        "mode",
        "--potential",
        "parabolic",
        "--ratio",
        "2",
        "--m",
        "8",
        "--out",
        d,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for ext in ["csv", "json", "png", "svg"] {
        let f = dir.join(format!("mode_parabolic_tensile_free_m8.{ext}"));
        assert!(
            f.metadata().map(|m| m.len() > 100).unwrap_or(false),
            "{f:?}"
        );
    }
    let csv = std::fs::read_to_string(dir.join("mode_parabolic_tensile_free_m8.csv")).unwrap();
    assert!(csv.starts_with("R,U,V\n") && csv.lines().count() > 20);
    let out = restube(&[
        "sweep",
        "--potential",
        "exponential",
        "--ratios",
        "1.5:3:4",
        "--m-max",
        "12",
        "--out",
        d,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("sweep_exponential_tensile_free.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    assert!(csv
        .lines()
        .next()
        .unwrap()
        .starts_with("ratio,critical_m,critical_alpha,alpha_m2"));
    for stem in [
        "sweep_exponential_tensile_free_curves",
        "sweep_exponential_tensile_free_critical_m",
    ] {
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg"));
    }
}

#[test]
fn bad_input_gets_one_clear_message_and_exit_code_2() {
    let dir = tmpdir("bad");
    let malformed = dir.join("bad.toml");
    std::fs::write(
        &malformed,
        "potential = \"parabolic\"\n[tube]\nr_inner = 1.0\n",
    )
    .unwrap();
    let typo = dir.join("typo.toml");
    std::fs::write(
        &typo,
        "potential = \"parabolic\"\nsigns = \"tensile\"\n[tube]\nr_inner = 1.0\nr_outer = 2.0\n",
    )
    .unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["threshold", "--r-inner", "2", "--r-outer", "1"],
            "radii",
        ),
        (
            vec!["threshold", "--r-inner", "-1", "--r-outer", "1"],
            "radii",
        ),
        (
            vec!["threshold", "--r-inner", "0", "--r-outer", "1"],
            "radii",
        ),
        (vec!["threshold", "--ratio", "nan"], "ratio"),
        (vec!["threshold", "--ratio", "inf"], "ratio"),
        (vec!["threshold", "--ratio", "0.5"], "radii"),
        (vec!["threshold", "--m", "1"], "m"),
        (vec!["threshold", "--m-min", "5", "--m-max", "3"], "m_max"),
        (
            vec!["threshold", "--potential", "hyperbolic"],
            "unknown potential",
        ),
        (
            vec!["threshold", "--potential", "alpha*(R-Ri"],
            "does not parse",
        ),
        (
            vec!["threshold", "--potential", "alpha*mu*R*(R-Ri)"],
            "not traction-free",
        ),
        (
            vec!["threshold", "--potential", "alpha*R*(R-Ri)*(R-Ro)*q"],
            "unknown variable",
        ),
        (
            vec!["threshold", "--scene", malformed.to_str().unwrap()],
            "malformed scene",
        ),
        (
            vec!["threshold", "--scene", typo.to_str().unwrap()],
            "unknown field",
        ),
        (
            vec!["threshold", "--scene", "/nonexistent/scene.toml"],
            "cannot read",
        ),
        (vec!["threshold", "--alpha-max", "-3"], "alpha_max"),
        // Negative numbers in scientific notation reach restube's own check (clap's
        // negative-number detection took "-1e-3" for a flag).
        (vec!["threshold", "--accuracy", "-1e-3"], "invalid accuracy"),
        (vec!["threshold", "--alpha-max", "-2.5e3"], "alpha_max"),
        (vec!["threshold", "--accuracy", "--m"], "--accuracy"),
        (vec!["sweep", "--ratios", "4:1:10"], "ratios"),
        (vec!["threshold", "--sign", "sideways"], "sideways"),
    ];
    for (args, needle) in cases {
        let out = restube(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected '{needle}' in: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            out.stdout.is_empty(),
            "{args:?}: printed {}",
            String::from_utf8_lossy(&out.stdout)
        );
    }
}

#[test]
fn help_teaches_the_commands() {
    let out = restube(&["--help"]);
    let t = String::from_utf8_lossy(&out.stdout);
    for word in ["threshold", "sweep", "mode", "run", "Examples"] {
        assert!(t.contains(word), "{t}");
    }
    let out = restube(&["threshold", "--help"]);
    let t = String::from_utf8_lossy(&out.stdout);
    for word in [
        "--potential",
        "--ratio",
        "--sign",
        "--faces",
        "--m-min",
        "--alpha-max",
        "--format",
        "--scene",
    ] {
        assert!(t.contains(word), "{t}");
    }
}

#[test]
fn the_shipped_scene_files_are_valid_and_run() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let scene =
            restube::scene::Scene::from_file(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
        assert!(scene.name.is_some(), "{path:?} has no name");
        // A few wavenumbers from the scene's first (fig. 2b starts at m = 20).
        let m_max = (scene.modes.bounds().unwrap().0 + 4).to_string();
        let out = restube(&[
            "threshold",
            "--scene",
            path.to_str().unwrap(),
            "--m-max",
            &m_max,
            "--format",
            "json",
        ]);
        assert!(
            out.status.success(),
            "{path:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        n += 1;
    }
    assert!(n >= 2);
}

#[test]
fn a_failing_wavenumber_is_reported_and_the_rest_kept() {
    // Exponential, Ro/Ri = 100 (far past the stiff-wall method's documented reach of 20): the
    // m = 2..4 tensile modes are too stiff to integrate; the scan keeps going, prints everything
    // it found, names the failures, and exits 1.
    let out = restube(&[
        "threshold",
        "--potential",
        "exponential",
        "--ratio",
        "100",
        "--m-min",
        "2",
        "--m-max",
        "6",
        "--format",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let errors = v["errors"].as_array().unwrap();
    assert!(
        !errors.is_empty()
            && errors
                .iter()
                .all(|e| e["error"].as_str().unwrap().contains("too stiff"))
    );
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 5);
    assert!(modes.iter().any(|t| t["alpha"].is_f64()), "{modes:?}");
    for t in modes {
        assert!(t["alpha"].is_f64() || t["failed"] == true, "{t}");
    }
    assert!(String::from_utf8_lossy(&out.stderr).contains("could not be computed"));
}

#[test]
fn buckle_help_lists_every_option_the_iterative_solver_sets() {
    let out = restube(&["buckle", "--help"]);
    assert!(out.status.success());
    let help = String::from_utf8_lossy(&out.stdout)
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    assert!(help.contains("--solver"), "{help}");
    let options = restube::petsc::ITERATIVE_OPTIONS
        .split_whitespace()
        .collect::<Vec<_>>();
    for pair in options.chunks(2) {
        let (name, value) = (pair[0], pair[1]);
        assert!(
            help.contains(&format!("{name} {value}")),
            "--help lacks {name} {value}"
        );
    }
}
