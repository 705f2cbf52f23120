//! A new user's first hour (issue 9), one test per class of defect: unwritable outputs under MPI,
//! failures shown the same by every command, the expression grammar, strict scenes, work limits,
//! PETSc option typos, readable numbers, CSV/JSON/HDF5 completeness, and the README's bad-input
//! table (generated here, so it stays true: `RESTUBE_UPDATE_README=1` rewrites it).

use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn restube(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_restube"))
        .args(args)
        .output()
        .expect("run restube")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}
fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("restube-first-hour-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn mpirun(ranks: usize, args: &[&str]) -> (Output, Duration) {
    let start = Instant::now();
    let out = Command::new("timeout")
        .args([
            "-k",
            "5",
            "60",
            "mpirun",
            "-n",
            &ranks.to_string(),
            "--oversubscribe",
        ])
        .arg(env!("CARGO_BIN_EXE_restube"))
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("mpirun (openmpi-bin) and timeout (coreutils) run");
    (out, start.elapsed())
}

/// Every command that runs under MPI, with small arguments (`buckle` joins this list).
const MPI_COMMANDS: &[&[&str]] = &[
    &["eigen", "--mesh-n", "8"],
    &["buckle", "--mirror", "--mesh-n", "6", "--max-steps", "2"],
];

#[test]
fn an_unwritable_output_ends_every_rank_within_seconds() {
    let file = tmpdir("unwritable").join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let file = file.to_str().unwrap().to_string();
    for cmd in MPI_COMMANDS {
        for out in ["/proc/restube", file.as_str()] {
            let args = [*cmd, &["--out", out]].concat();
            let (o, took) = mpirun(2, &args);
            let err = stderr(&o);
            assert_ne!(o.status.code(), Some(124), "{args:?} hung:\n{err}");
            assert!(
                matches!(o.status.code(), Some(1 | 2)),
                "{args:?}: exit {:?}\n{err}",
                o.status.code()
            );
            assert!(took < Duration::from_secs(20), "{args:?} took {took:?}");
            assert_eq!(
                err.matches("cannot write to the output directory").count(),
                1,
                "{args:?}: one message from rank 0:\n{err}"
            );
        }
    }
    // The serial commands check before the work too.
    for cmd in [&["mode"][..], &["sweep", "--ratios", "1.5:3:4"], &["run"]] {
        let args = [cmd, &["--out", "/proc/restube"]].concat();
        let o = restube(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("cannot write to the output directory /proc/restube"),
            "{args:?}: {}",
            stderr(&o)
        );
        assert!(o.stdout.is_empty());
    }
}

#[test]
fn failures_surface_identically_in_threshold_mode_sweep_and_run() {
    // Exponential, Ro/Ri = 100, m = 2: too stiff to integrate (issue 9, item 2; since issue 10
    // Ro/Ri = 10 and 20 are answered, 100 is far past the documented reach).
    let dir = tmpdir("failures");
    let d = dir.to_str().unwrap().to_string();
    let scene = dir.join("stiff.toml");
    std::fs::write(
        &scene,
        "name = \"stiff\"\npotential = \"exponential\"\n[tube]\nr_inner = 1.0\nr_outer = 100.0\n[modes]\nm = 2\n",
    )
    .unwrap();
    let json = restube(&[
        "threshold",
        "--potential",
        "exponential",
        "--ratio",
        "100",
        "--m",
        "2",
        "--format",
        "json",
    ]);
    assert_eq!(json.status.code(), Some(1), "{}", stderr(&json));
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let reason = v["errors"][0]["error"]
        .as_str()
        .expect("the failure and its reason")
        .to_string();
    let line = format!("m = 2: failed: {reason}");
    let runs: Vec<(Vec<String>, Output)> = std::thread::scope(|s| {
        let cases: Vec<Vec<String>> = vec![
            vec![
                "threshold".into(),
                "--potential".into(),
                "exponential".into(),
                "--ratio".into(),
                "100".into(),
                "--m".into(),
                "2".into(),
            ],
            vec![
                "mode".into(),
                "--potential".into(),
                "exponential".into(),
                "--ratio".into(),
                "100".into(),
                "--m".into(),
                "2".into(),
                "--out".into(),
                d.clone(),
            ],
            vec![
                "sweep".into(),
                "--potential".into(),
                "exponential".into(),
                "--ratios".into(),
                "99:100:2".into(),
                "--m".into(),
                "2".into(),
                "--out".into(),
                d.clone(),
            ],
            vec![
                "run".into(),
                scene.to_str().unwrap().into(),
                "--out".into(),
                d.clone(),
            ],
        ];
        let handles: Vec<_> = cases
            .into_iter()
            .map(|c| {
                s.spawn(move || {
                    let args: Vec<&str> = c.iter().map(String::as_str).collect();
                    let o = restube(&args);
                    (c, o)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (args, o) in runs {
        let (out, err) = (stdout(&o), stderr(&o));
        assert_eq!(
            o.status.code(),
            Some(1),
            "{args:?}: the same exit code as threshold:\n{out}\n{err}"
        );
        assert!(
            out.contains(&line.to_string()) || out.contains(&format!("Ro/Ri = 100, {line}")),
            "{args:?}: the same failure line:\n{out}"
        );
        assert!(err.contains("could not be computed"), "{args:?}: {err}");
        assert!(
            !out.contains("no threshold below"),
            "{args:?}: a failure is not stability:\n{out}"
        );
    }
}

#[test]
fn expressions_as_people_write_them() {
    let json = |p: &str| {
        let o = restube(&[
            "threshold",
            "--potential",
            p,
            "--ratio",
            "2",
            "--m",
            "8",
            "--format",
            "json",
        ]);
        assert!(o.status.success(), "{p}: {}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["critical"]["alpha"].as_f64().unwrap()
    };
    let base = json("parabolic");
    // Scientific notation (the issue's failing examples), pi, and abs.
    assert!((json("alpha*mu*R*(R-Ri)*(R-Ro)*2e0/Ri^2") - base / 2.0).abs() < 1e-8 * base);
    assert!((json("1e-3*alpha*mu*R*(R-Ri)*(R-Ro)/Ri^2") - 1e3 * base).abs() < 1e-7 * 1e3 * base);
    assert!((json("2E-1*alpha*mu*R*(R-Ri)*(R-Ro)/Ri^2") - 5.0 * base).abs() < 1e-8 * 5.0 * base);
    assert!((json("pi*alpha*mu*R*(R-Ri)*(R-Ro)/(pi*Ri^2)") - base).abs() < 1e-8 * base);
    assert!((json("-alpha*mu*R*(R-Ri)*abs(R-Ro)/Ri^2") - base).abs() < 1e-8 * base);
    // abs with its kink inside the wall: computed, with a warning naming the radius.
    let o = restube(&[
        "threshold",
        "--potential",
        "alpha*mu*R*(R-Ri)*(R-Ro)*abs(R-1.5)",
        "--ratio",
        "2",
        "--m",
        "8",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("abs(R-1.5) changes sign at R = 1.5"),
        "{}",
        stderr(&o)
    );
    // Messages name the bad token and its position, never the parser's internals.
    for (expr, needle) in [
        (
            "alpha*mu*R*(R-Ri)*(R-Ro)*sinh2(R)",
            "unknown function 'sinh2' at position 26",
        ),
        (
            "alpha*mu*R*(R-Ri)*(R-Ro)*q",
            "unknown variable 'q' at position 26",
        ),
        (
            "alpha*mu*R*(R-Ri)*(R-Ro)**2",
            "'**' at position 25 is not an operator",
        ),
        ("alpha*mu*R*(R-Ri)*(R-Ro)*2..0", "malformed number '2..0'"),
        ("alpha*mu*R*(R-Ri)*(R-Ro))", "unmatched ')' at position 25"),
        ("alpha*mu*R*(R-Ri*(R-Ro)", "unclosed '(' at position 12"),
        ("alpha*mu*R*(R-Ri)*(R-Ro)*exp(-R^2)", "ambiguous"),
        ("alpha*mu*R*(R-Ri)*(R-Ro)^2^1", "ambiguous"),
        ("alpha*mu*R*(R-Ri)*(R-Ro) R", "missing operator"),
        (
            "alpha*mu*R*(R-Ri)*(R-Ro)*sin R",
            "needs its argument in parentheses",
        ),
        ("alpha*mu*R*(R-Ri)*(R-Ro)*|R|", "write abs(x)"),
    ] {
        let o = restube(&["threshold", "--potential", expr]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{expr}: {err}");
        assert!(err.contains(needle), "{expr}: expected {needle:?} in {err}");
        for internal in ["node", "wlog", "ops and"] {
            assert!(!err.contains(internal), "{expr}: parser internals in {err}");
        }
    }
    // The grammar is in --help, the exit codes in the top-level help.
    assert!(stdout(&restube(&["--help"])).contains("Exit codes:"));
    let help = stdout(&restube(&["threshold", "--help"]));
    for word in ["1e-3", "pi", "abs", "sqrt", "-(R^2)"] {
        assert!(help.contains(word), "--help lacks {word}");
    }
}

#[test]
fn every_scene_table_rejects_unknown_keys() {
    let dir = tmpdir("scenes");
    let base = [
        ("", "potential = \"parabolic\"\n"),
        ("tube", "r_inner = 1.0\nr_outer = 2.0\n"),
        ("modes", "m_min = 2\nm_max = 6\n"),
        ("sweep", "ratios = \"1.5:3:4\"\n"),
        ("fe", "mesh_n = 8\n"),
    ];
    let scene = |extra_in: &str, extra: &str| {
        let mut s = String::new();
        for (table, body) in base {
            if !table.is_empty() {
                s += &format!("[{table}]\n");
            }
            s += body;
            if table == extra_in {
                s += extra;
            }
        }
        s
    };
    // The base scene is valid.
    let ok = dir.join("ok.toml");
    std::fs::write(&ok, scene("", "")).unwrap();
    let o = restube(&["threshold", "--scene", ok.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (table, _) in base {
        for key in ["ratio = 4", "muu = 5", "r_outr = 3"] {
            let f = dir.join(format!("bad-{table}.toml"));
            std::fs::write(&f, scene(table, &format!("{key}\n"))).unwrap();
            let o = restube(&["threshold", "--scene", f.to_str().unwrap()]);
            let err = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "[{table}] {key}: {err}");
            assert!(err.contains("unknown field"), "[{table}] {key}: {err}");
        }
    }
    for (text, needle) in [
        (
            "potential = []\n[tube]\nr_inner = 1.0\nr_outer = 2.0\n",
            "potential = [] lists nothing",
        ),
        (
            "potential = \"parabolic\"\nsign = []\n[tube]\nr_inner = 1.0\nr_outer = 2.0\n",
            "sign = [] lists nothing",
        ),
        (
            "potential = \"parabolic\"\n[tube]\nr_inner = 1.0\nr_outer = 2.0\n[modes]\nm = 8\nm_min = 10\n",
            "not both",
        ),
    ] {
        let f = dir.join("case.toml");
        std::fs::write(&f, text).unwrap();
        let o = restube(&["threshold", "--scene", f.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{text}: {}", stderr(&o));
    }
    // The shipped user-potential scene says what restube computes: the outer face wrinkles (its
    // hoop stress is the more compressive), so "clamped" holds the inner one.
    let user = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/user_potential.toml");
    let v: serde_json::Value = serde_json::from_slice(
        &restube(&["threshold", "--scene", user, "--m", "5", "--format", "json"]).stdout,
    )
    .unwrap();
    assert_eq!(v["wrinkling_face"], "outer");
    assert!(std::fs::read_to_string(user)
        .unwrap()
        .contains("clamped inner face"));
    // Flags: a lone radius is refused the same way for either face; --m with a range is refused.
    for args in [
        &["threshold", "--r-inner", "2"][..],
        &["threshold", "--r-outer", "5"],
    ] {
        let o = restube(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(
            stderr(&o).contains("alone is ambiguous"),
            "{args:?}: {}",
            stderr(&o)
        );
    }
    let o = restube(&["threshold", "--m", "8", "--m-min", "10", "--m-max", "20"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not both"), "{}", stderr(&o));
    // Radii with --ratio: either face sets the scale.
    for args in [
        &["--ratio", "3", "--r-inner", "2"][..],
        &["--ratio", "3", "--r-outer", "6"],
    ] {
        let o = restube(&[&["threshold", "--m", "8", "--format", "json"], args].concat());
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(
            (v["r_inner"].as_f64(), v["r_outer"].as_f64()),
            (Some(2.0), Some(6.0)),
            "{args:?}"
        );
    }
}

#[test]
fn unbounded_work_is_refused_before_it_starts() {
    for (args, needle) in [
        (
            &["sweep", "--ratios", "1.1:2:100000000"][..],
            "at most 100000",
        ),
        (
            &["sweep", "--ratios", "1.1:2:90000", "--m-max", "60"],
            "--force",
        ),
        (
            &["threshold", "--m-min", "2", "--m-max", "100000"],
            "--force",
        ),
        (
            &["eigen", "--mesh-n", "4", "--ntheta", "1000000"],
            "unknowns",
        ),
        (&["eigen", "--mesh-n", "3000"], "unknowns"),
    ] {
        let start = Instant::now();
        let o = restube(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "{args:?} took {:?}",
            start.elapsed()
        );
    }
}

#[test]
fn petsc_option_typos_are_warned_and_non_options_refused() {
    let (o, _) = mpirun(1, &["eigen", "--mesh-n", "6", "--", "-eps_nevv", "5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("PETSc option -eps_nevv 5 was given but never used"),
        "{}",
        stderr(&o)
    );
    // A used option is not reported.
    let (o, _) = mpirun(1, &["eigen", "--mesh-n", "6", "--", "-eps_ncv", "12"]);
    assert!(
        o.status.success() && !stderr(&o).contains("never used"),
        "{}",
        stderr(&o)
    );
    for (args, needle) in [
        (&["--", "eps_view"][..], "did you mean -eps_view"),
        (&["--", "-eps_nev", "5", "6"], "'6' is neither"),
    ] {
        let (o, _) = mpirun(2, &[&["eigen", "--mesh-n", "6"], args].concat());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert_eq!(
            stderr(&o).matches(needle).count(),
            1,
            "{args:?}: one message:\n{}",
            stderr(&o)
        );
    }
}

#[test]
fn numbers_keep_their_significant_digits() {
    // A thick wall: alpha_c is small; the text keeps 11 significant digits of the JSON value.
    let args = [
        "threshold",
        "--potential",
        "parabolic",
        "--ratio",
        "1000",
        "--m",
        "8",
    ];
    let v: serde_json::Value =
        serde_json::from_slice(&restube(&[&args[..], &["--format", "json"]].concat()).stdout)
            .unwrap();
    let alpha = v["critical"]["alpha"].as_f64().unwrap();
    assert!(alpha.abs() < 1e-3, "{alpha}");
    let text = stdout(&restube(&args));
    let printed: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("critical: m = 8, alpha = "))
        .expect(&text)
        .parse()
        .unwrap();
    assert!(
        ((printed - alpha) / alpha).abs() < 1e-10,
        "{printed} vs {alpha}\n{text}"
    );
    // Huge moduli print in scientific notation (not a 101-digit integer) and give mu = 1's alpha;
    // past 1e100 mu is refused (its square overflows), with the reason.
    let text = stdout(&restube(&["threshold", "--mu", "1e100", "--m", "8"]));
    assert!(text.contains("mu = 1e100"), "{text}");
    assert!(
        text.contains("critical: m = 8, alpha = +2.5133628987"),
        "{text}"
    );
    assert!(text.lines().all(|l| l.len() < 200), "{text}");
    let o = restube(&["threshold", "--mu", "1e300", "--m", "8"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("thresholds do not depend on mu"),
        "{}",
        stderr(&o)
    );
    // The sweep summary keeps digits of small alphas.
    let dir = tmpdir("digits");
    let o = restube(&[
        "sweep",
        "--potential",
        "parabolic",
        "--ratios",
        "100:1000:2",
        "--m-max",
        "10",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stdout(&o).contains("+0.00000"), "{}", stdout(&o));
    assert!(stdout(&o).contains("e-"), "{}", stdout(&o));
}

#[test]
fn csv_and_json_outputs_are_complete() {
    let dir = tmpdir("tables");
    let d = dir.to_str().unwrap();
    // alpha_max 3: m = 8 has a threshold (2.51), m = 2 (3.84) has none below 3.
    let o = restube(&[
        "sweep",
        "--potential",
        "parabolic",
        "--ratios",
        "1.9:2:2",
        "--m-max",
        "9",
        "--alpha-max",
        "3",
        "--out",
        d,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(dir.join("sweep_parabolic_tensile_free.csv")).unwrap();
    let row: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(row[0], "2.0");
    assert_eq!(row[1], "8", "critical m as an integer: {csv}");
    assert_eq!(row[3], "none", "no threshold below alpha_max: {csv}");
    assert!(!csv.contains("e1,") && !csv.contains(",,"), "{csv}");
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("sweep_parabolic_tensile_free.json")).unwrap(),
    )
    .unwrap();
    for key in ["potential", "ratios", "sign", "faces", "mu"] {
        assert!(!v[key].is_null(), "sweep JSON lacks {key}");
    }
    // A failed wavenumber is "failed", not blank.
    let o = restube(&[
        "sweep",
        "--potential",
        "exponential",
        "--ratios",
        "99:100:2",
        "--m",
        "2",
        "--out",
        d,
    ]);
    assert_eq!(o.status.code(), Some(1));
    let csv = std::fs::read_to_string(dir.join("sweep_exponential_tensile_free.csv")).unwrap();
    assert!(
        csv.lines()
            .last()
            .unwrap()
            .ends_with(",failed,failed,failed"),
        "{csv}"
    );
    // The mode JSON says what it is the mode of.
    let o = restube(&["mode", "--potential", "parabolic", "--m", "8", "--out", d]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("mode_parabolic_tensile_free_m8.json")).unwrap(),
    )
    .unwrap();
    for key in [
        "potential",
        "ratio",
        "sign",
        "faces",
        "m",
        "alpha",
        "r",
        "u",
        "v",
    ] {
        assert!(!v[key].is_null(), "mode JSON lacks {key}");
    }
}

#[test]
fn hdf5_holds_the_taylor_hood_p2_field_and_the_parameters() {
    let dir = tmpdir("hdf5");
    let (o, _) = mpirun(
        2,
        &[
            "eigen",
            "--element",
            "taylor-hood",
            "--mesh-n",
            "4",
            "--format",
            "json",
            "--out",
            dir.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["faces"], "clamped");
    let h5 = r["files"]
        .as_array()
        .unwrap()
        .iter()
        .find_map(|f| f.as_str().filter(|f| f.ends_with(".h5")))
        .unwrap()
        .to_string();
    let f = hdf5::File::open(&h5).unwrap();
    let topo = f.dataset("mesh/topology").unwrap();
    assert_eq!(topo.shape()[1], 6, "6-node triangles");
    let cells = topo.shape()[0];
    let geometry = f.dataset("mesh/geometry").unwrap().shape()[0];
    let t: Vec<i64> = topo.read_raw().unwrap();
    assert!(t.iter().all(|&i| (i as usize) < geometry));
    // Vertices plus one node per edge: more nodes than a P1 field would have.
    assert!(
        geometry > cells / 2 + cells,
        "{geometry} nodes for {cells} cells"
    );
    assert_eq!(
        f.dataset("fields/displacement").unwrap().shape(),
        vec![geometry, 3]
    );
    let m = f.attr("m").unwrap();
    assert!(
        matches!(
            m.dtype().unwrap().to_descriptor().unwrap(),
            hdf5::types::TypeDescriptor::Integer(_)
        ),
        "m is an integer"
    );
    assert_eq!(m.read_scalar::<i64>().unwrap(), r["m"].as_i64().unwrap());
    assert_eq!(
        f.attr("dofs").unwrap().read_scalar::<i64>().unwrap(),
        r["dofs"].as_i64().unwrap()
    );
    for key in ["potential", "sign", "element", "faces"] {
        let v: hdf5::types::VarLenUnicode = f.attr(key).unwrap().read_scalar().unwrap();
        assert!(!v.as_str().is_empty(), "{key}");
    }
    assert_eq!(
        f.attr("alpha").unwrap().read_scalar::<f64>().unwrap(),
        r["alpha"].as_f64().unwrap()
    );
    assert!(f.attr("ratio").is_ok());
    if r["multiplicity"] == 2 {
        assert!(
            f.dataset("fields/displacement_pair").is_ok(),
            "both members of the cos/sin pair"
        );
    }
    let xdmf = std::fs::read_to_string(h5.replace(".h5", ".xdmf")).unwrap();
    assert!(xdmf.contains("Triangle_6"), "{xdmf}");
}

#[test]
fn eigen_honours_a_single_m_with_its_sector() {
    let (o, _) = mpirun(
        2,
        &["eigen", "--m", "8", "--mesh-n", "6", "--format", "json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        r["mesh"]
            .as_str()
            .unwrap()
            .contains("periodic sector 2pi/8"),
        "{r}"
    );
    assert_eq!(r["m"].as_u64().map(|m| m % 8), Some(0), "{r}");
    assert_eq!(r["riccati_critical"]["m"], 8);
}

/// The bad inputs of the README's table: (arguments, what the message must say).
fn bad_inputs() -> Vec<Vec<&'static str>> {
    vec![
        vec!["threshold", "--ratio", "0.5"],
        vec!["threshold", "--r-inner", "2"],
        vec!["threshold", "--m", "1"],
        vec!["threshold", "--m", "8", "--m-min", "10", "--m-max", "20"],
        vec!["threshold", "--potential", "hyperbolic"],
        vec!["threshold", "--potential", "alpha*mu*R*(R-Ri)"],
        vec![
            "threshold",
            "--potential",
            "alpha*mu*R*(R-Ri)*(R-Ro)*sinh2(R)",
        ],
        vec!["threshold", "--potential", "alpha*mu*R*(R-Ri)*(R-Ro)**2"],
        vec![
            "threshold",
            "--potential",
            "alpha*mu*R*(R-Ri)*(R-Ro)*exp(-R^2)",
        ],
        vec!["threshold", "--alpha-max", "-3"],
        vec!["threshold", "--mu", "0"],
        vec!["threshold", "--mu", "1e300"],
        vec!["threshold", "--accuracy", "1e-20"],
        vec!["threshold", "--m-max", "100000"],
        vec!["sweep", "--ratios", "4:1:10"],
        vec!["sweep", "--ratio", "3", "--ratios", "1.1:4:10"],
        vec!["sweep", "--ratios", "1.1:2:100000000"],
        vec!["mode", "--out", "/proc/restube"],
        vec!["eigen", "--faces", "free"],
        vec!["eigen", "--mesh-n", "4", "--ntheta", "1000000"],
        vec!["eigen", "--m", "8", "--sector", "6"],
        vec!["eigen", "--", "eps_view"],
        vec![
            "threshold",
            "--potential",
            "exponential",
            "--ratio",
            "100",
            "--m",
            "2",
        ],
    ]
}

#[test]
fn the_readme_bad_input_table_is_true() {
    let mut table = String::from("| input | exit code | message (stderr) |\n|---|---|---|\n");
    for args in bad_inputs() {
        let o = restube(&args);
        let code = o.status.code().unwrap_or(-1);
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(matches!(code, 1 | 2), "{args:?}: exit {code}: {err}");
        let first = err
            .lines()
            .find(|l| l.starts_with("error:") || l.starts_with("warning:"))
            .unwrap_or("")
            .trim();
        let quoted: Vec<String> = args
            .iter()
            .map(|a| {
                if a.contains(['*', '(', ' ']) {
                    format!("'{a}'")
                } else {
                    a.to_string()
                }
            })
            .collect();
        let message = first.replace('|', "\\|");
        table += &format!(
            "| `restube {}` | {code} | {message} |\n",
            quoted.join(" ").replace('|', "\\|")
        );
    }
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");
    let readme = std::fs::read_to_string(path).unwrap();
    let (start, end) = (
        "<!-- bad-input-table: generated by tests/first_hour.rs -->\n",
        "<!-- end of bad-input-table -->",
    );
    let (a, b) = (
        readme
            .find(start)
            .expect("README has the table's start marker")
            + start.len(),
        readme.find(end).expect("and its end marker"),
    );
    if std::env::var("RESTUBE_UPDATE_README").is_ok() {
        std::fs::write(path, format!("{}{table}{}", &readme[..a], &readme[b..])).unwrap();
    } else {
        assert_eq!(
            readme[a..b],
            table,
            "the README's bad-input table is stale: rerun with RESTUBE_UPDATE_README=1"
        );
    }
}
