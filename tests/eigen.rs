//! `restube eigen` on 1 and 2 MPI ranks: FE thresholds (SLEPc, Mini element) against the
//! in-crate Riccati clamped-face values.
//!
//! Each test runs the release-built binary under `timeout mpirun -n K` (a hang fails the test
//! instead of blocking CI) and reads rank 0's JSON. Meshes are moderate (each run takes a few
//! seconds); the 2e5-dof runs are in `scripts/bench-eigen`.
//!
//! Mesh choices: the low-m cases (parabolic tensile m = 8, logarithmic m = 13 with Taylor–Hood,
//! exponential tensile m = 7) use the full annulus, where the FE picks its own m; the high-m cases
//! (parabolic compressive m = 27, exponential compressive m = 51, the Riccati clamped critical
//! modes) use a periodic sector 2 pi / m graded toward the wrinkling face, which fixes m.
use serde_json::Value;
use std::process::Command;

/// Runs `restube eigen <args> --format json` on `ranks` ranks; returns the JSON of rank 0.
fn eigen(ranks: usize, args: &[&str]) -> Value {
    let out = run(ranks, &[args, &["--format", "json"]].concat());
    assert!(
        out.status.success(),
        "restube eigen {args:?} on {ranks} ranks failed:\n{}",
        text(&out)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}):\n{}", text(&out)))
}

fn run(ranks: usize, args: &[&str]) -> std::process::Output {
    let out = Command::new("timeout")
        .args([
            "-k",
            "10",
            "120",
            "mpirun",
            "-n",
            &ranks.to_string(),
            "--oversubscribe",
        ])
        .arg(env!("CARGO_BIN_EXE_restube"))
        .arg("eigen")
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("mpirun (openmpi-bin) and timeout (coreutils) run");
    assert_ne!(
        out.status.code(),
        Some(124),
        "restube eigen {args:?} on {ranks} ranks timed out (hang):\n{}",
        text(&out)
    );
    out
}

fn text(out: &std::process::Output) -> String {
    format!(
        "{}\n--- stderr ---\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number {key:?} in {v}"))
}

/// FE within 2 % of the Riccati clamped value of the same m, a cos/sin pair, inertia agreeing
/// (Mini unless the arguments say otherwise).
fn check_against_riccati(args: &[&str], expect_m: Option<u64>) -> Value {
    let r = eigen(2, args);
    assert_eq!(r["ranks"], 2);
    let d = num(&r, "relative_difference");
    assert!(
        d.abs() < 0.02,
        "{args:?}: FE alpha {} vs Riccati {} (m = {}): {d:+.4}",
        r["alpha"],
        r["riccati_alpha"],
        r["m"]
    );
    // Both elements converge from above.
    assert!(d > -1e-3, "{args:?}: FE below Riccati by {d}");
    if let Some(m) = expect_m {
        assert_eq!(r["m"].as_u64(), Some(m), "{args:?}: {r}");
    }
    assert_eq!(
        r["multiplicity"], 2,
        "{args:?}: the cos/sin pair should be a double eigenvalue: {r}"
    );
    assert_eq!(r["inertia_agrees"], true, "{args:?}: {r}");
    let sign = if args.contains(&"compressive") {
        -1.0
    } else {
        1.0
    };
    assert!(num(&r, "alpha") * sign > 0.0);
    r
}

#[test]
fn parabolic_tensile_matches_riccati_on_two_ranks() {
    check_against_riccati(
        &[
            "--potential",
            "parabolic",
            "--sign",
            "tensile",
            "--mesh-n",
            "32",
        ],
        Some(8),
    );
}

#[test]
fn parabolic_compressive_m27_matches_riccati_on_two_ranks() {
    check_against_riccati(
        &[
            "--potential",
            "parabolic",
            "--sign",
            "compressive",
            "--mesh-n",
            "24",
            "--grading",
            "8",
            "--sector",
            "27",
            "--ntheta",
            "40",
        ],
        Some(27),
    );
}

#[test]
fn logarithmic_tensile_matches_riccati_on_two_ranks() {
    check_against_riccati(
        &[
            "--potential",
            "logarithmic",
            "--sign",
            "tensile",
            "--element",
            "taylor-hood",
            "--mesh-n",
            "16",
        ],
        Some(13),
    );
}

#[test]
fn logarithmic_compressive_matches_riccati_on_two_ranks() {
    check_against_riccati(
        &[
            "--potential",
            "logarithmic",
            "--sign",
            "compressive",
            "--element",
            "taylor-hood",
            "--mesh-n",
            "16",
        ],
        Some(13),
    );
}

#[test]
fn exponential_tensile_matches_riccati_on_two_ranks() {
    check_against_riccati(
        &[
            "--potential",
            "exponential",
            "--sign",
            "tensile",
            "--mesh-n",
            "32",
        ],
        Some(7),
    );
}

#[test]
fn exponential_compressive_m51_matches_riccati_on_two_ranks() {
    check_against_riccati(
        &[
            "--potential",
            "exponential",
            "--sign",
            "compressive",
            "--mesh-n",
            "24",
            "--grading",
            "8",
            "--sector",
            "51",
            "--ntheta",
            "40",
        ],
        Some(51),
    );
}

/// Three meshes (h, h/2, h/4) of the m = 8 sector: the error against the Riccati value falls
/// at about O(h^2), from above.
#[test]
fn mini_threshold_error_shrinks_at_second_order() {
    let errors: Vec<f64> = ["8", "16", "32"]
        .iter()
        .map(|n| {
            let r = eigen(
                2,
                &[
                    "--potential",
                    "parabolic",
                    "--sign",
                    "tensile",
                    "--sector",
                    "8",
                    "--mesh-n",
                    n,
                ],
            );
            assert_eq!(r["m"], 8);
            num(&r, "relative_difference")
        })
        .collect();
    assert!(
        errors.iter().all(|&e| e > 0.0),
        "FE should lie above Riccati: {errors:?}"
    );
    for w in errors.windows(2) {
        let rate = (w[0] / w[1]).log2();
        assert!(
            (1.7..2.5).contains(&rate),
            "convergence rate {rate} (errors {errors:?})"
        );
    }
}

#[test]
fn one_and_two_ranks_agree() {
    let args = [
        "--potential",
        "parabolic",
        "--sign",
        "tensile",
        "--mesh-n",
        "16",
        "--alpha-rtol",
        "1e-10",
    ];
    let (a1, a2) = (eigen(1, &args), eigen(2, &args));
    assert_eq!(
        (a1["ranks"].as_u64(), a2["ranks"].as_u64()),
        (Some(1), Some(2))
    );
    assert_eq!(a1["dofs"], a2["dofs"]);
    assert_eq!(a1["m"], a2["m"]);
    let (x, y) = (num(&a1, "alpha"), num(&a2, "alpha"));
    assert!(((x - y) / x).abs() < 1e-8, "1 rank {x} vs 2 ranks {y}");
}

/// 0.1 % below alpha_c the spectrum is positive and the inertia counts nothing below the target
/// (-0.01 mu / Ri^2); 0.1 % above, the cos/sin pair is negative, below the target, and counted
/// twice.
#[test]
fn just_below_and_above_the_threshold() {
    let r = eigen(
        2,
        &[
            "--potential",
            "parabolic",
            "--sign",
            "tensile",
            "--mesh-n",
            "16",
            "--verify",
            "1e-3",
        ],
    );
    let checks = r["checks"].as_array().expect("checks");
    let (below, above) = (&checks[0], &checks[1]);
    let lam = |c: &Value, i: usize| c["lambdas"][i].as_f64().expect("lambda");
    assert!(lam(below, 0) > 0.0, "below: {below}");
    assert_eq!(below["below_target"], 0, "{below}");
    assert!(
        lam(above, 0) < -0.01 && lam(above, 1) < -0.01,
        "above: {above}"
    );
    assert!(lam(above, 2) > 0.0, "above: only the pair crosses: {above}");
    assert_eq!(above["below_target"], 2, "{above}");
    // The double eigenvalue: equal to rounding at the threshold, one m.
    let l = r["lambdas"].as_array().expect("lambdas");
    let (l0, l1, l2) = (
        l[0].as_f64().unwrap(),
        l[1].as_f64().unwrap(),
        l[2].as_f64().unwrap(),
    );
    assert!(
        (l0 - l1).abs() < 1e-6 * l2.abs(),
        "pair {l0} {l1} (next {l2})"
    );
    assert_eq!(r["multiplicity"], 2);
    assert!(num(&r, "purity") > 10.0, "{r}");
}

/// The exponential potential at a thick wall (Ro/Ri = 4): a clear result, or a clear error.
#[test]
fn exponential_thick_wall_behaves() {
    for sign in ["tensile", "compressive"] {
        let out = run(
            2,
            &[
                "--potential",
                "exponential",
                "--ratio",
                "4",
                "--sign",
                sign,
                "--mesh-n",
                "24",
                "--format",
                "json",
            ],
        );
        if out.status.success() {
            let r: Value = serde_json::from_slice(&out.stdout).expect("JSON");
            let a = num(&r, "alpha");
            assert!(a.is_finite() && a != 0.0);
            assert!(num(&r, "relative_difference").abs() < 0.2, "{r}");
            assert_eq!(r["inertia_agrees"], true);
        } else {
            // A failed computation (exit 1), or a mesh refused for the critical mode (exit 2:
            // compressive, the bracketed m = 69 has 2 elements per wavelength here).
            let err = String::from_utf8_lossy(&out.stderr);
            let refused = err.contains("elements per wavelength on the free face");
            assert_eq!(
                out.status.code(),
                Some(if refused { 2 } else { 1 }),
                "{}",
                text(&out)
            );
            assert!(
                err.starts_with("error: ") && !err.contains("panicked"),
                "{err}"
            );
        }
    }
}

#[test]
fn writes_the_eigenvector_and_a_figure() {
    let dir = std::env::temp_dir().join(format!("restube-eigen-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let r = eigen(
        2,
        &[
            "--potential",
            "parabolic",
            "--mesh-n",
            "8",
            "--out",
            dir.to_str().expect("utf-8 path"),
        ],
    );
    let files: Vec<&str> = r["files"]
        .as_array()
        .expect("files")
        .iter()
        .filter_map(|f| f.as_str())
        .collect();
    assert_eq!(files.len(), 3, "{files:?}");
    for ext in ["h5", "xdmf", "png"] {
        let f = files
            .iter()
            .find(|f| f.ends_with(ext))
            .unwrap_or_else(|| panic!("no .{ext} in {files:?}"));
        assert!(
            std::fs::metadata(f).map(|m| m.len() > 100).unwrap_or(false),
            "{f}"
        );
    }
    let h5 =
        hdf5::File::open(files.iter().find(|f| f.ends_with("h5")).unwrap()).expect("HDF5 opens");
    let u: Vec<f64> = h5
        .dataset("fields/displacement")
        .and_then(|d| d.read_raw())
        .expect("displacement");
    let max = u.chunks(3).map(|w| w[0].hypot(w[1])).fold(0.0, f64::max);
    assert!(
        (max - 1.0).abs() < 1e-12,
        "normalised to max |u| = 1: {max}"
    );
    let xdmf =
        std::fs::read_to_string(files.iter().find(|f| f.ends_with("xdmf")).unwrap()).expect("xdmf");
    assert!(xdmf.contains("/fields/displacement"));
}

/// PETSc options after `--` reach PETSc and override restube's defaults.
#[test]
fn petsc_options_reach_petsc() {
    let out = run(
        2,
        &[
            "--potential",
            "parabolic",
            "--mesh-n",
            "8",
            "--format",
            "json",
            "--",
            "-eps_view",
            "-st_pc_factor_mat_solver_type",
            "superlu_dist",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("EPS Object") && s.contains("superlu_dist"),
        "{s}"
    );
    // SuperLU_DIST's factor (it also reports an inertia) gives MUMPS's threshold.
    let json_start = s.find("{\n").expect("JSON after the EPS view");
    let r: Value = serde_json::from_str(s[json_start..].trim()).expect("JSON");
    assert_ne!(r["inertia_agrees"], false, "{r}");
    let mumps = eigen(2, &["--potential", "parabolic", "--mesh-n", "8"]);
    assert!(((num(&r, "alpha") - num(&mumps, "alpha")) / num(&mumps, "alpha")).abs() < 1e-7);
}

#[test]
fn reads_a_gmsh_mesh() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/meshes/annulus_coarse.msh");
    let r = eigen(2, &["--potential", "parabolic", "--mesh", mesh]);
    assert!(
        num(&r, "relative_difference").abs() < 0.5 && num(&r, "alpha") > 0.0,
        "{r}"
    );
    assert!(r["mesh"]
        .as_str()
        .is_some_and(|m| m.ends_with("annulus_coarse.msh")));
}

#[test]
fn bad_input_is_one_message_and_exit_code_2() {
    for args in [
        vec!["--mesh-n", "0"],
        vec!["--faces", "free"],
        vec!["--mesh", "/nonexistent/tube.msh"],
        vec!["--grading", "0.5"],
        vec!["--sector", "1"],
        vec!["--alpha-rtol", "-1"],
        vec!["--ratio", "0.5"],
        vec!["--potential", "alpha*R"],
        vec!["--penalty", "5"],
    ] {
        let out = run(2, &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out));
        assert_eq!(
            err.matches("error:").count(),
            1,
            "{args:?}: one message from rank 0 only: {err}"
        );
        assert!(
            out.stdout.is_empty() && !err.contains("panicked"),
            "{args:?}: {}",
            text(&out)
        );
    }
}

/// A scene's `[fe]` table drives the model; several signs give a JSON array; flags override it.
#[test]
fn scene_fe_table_and_overrides() {
    let dir = std::env::temp_dir().join(format!("restube-eigen-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let scene = dir.join("fe.toml");
    std::fs::write(
        &scene,
        "potential = \"logarithmic\"\nsign = [\"tensile\", \"compressive\"]\n[tube]\nr_inner = 1.0\nr_outer = 2.0\nmu = 1.0\n\
         [fe]\nelement = \"mini\"\nmesh_n = 8\nsector = 13\nntheta = 12\ngrading = 2.0\n",
    )
    .expect("scene written");
    let r = eigen(2, &["--scene", scene.to_str().expect("utf-8")]);
    let both = r.as_array().expect("an array for two signs");
    assert_eq!(both.len(), 2);
    for (case, sign) in both.iter().zip(["tensile", "compressive"]) {
        assert_eq!(case["sign"], sign);
        assert_eq!(case["m"], 13, "{case}");
        assert!(
            case["mesh"]
                .as_str()
                .is_some_and(|m| m.contains("sector 2pi/13") && m.contains("8 x 12")),
            "{case}"
        );
    }
    // logarithmic: alpha_-(m) = -alpha_+(m) for Riccati; the FE meshes differ (grading toward
    // the face that wrinkles), so only the Riccati values are mirror images.
    assert!((num(&both[0], "riccati_alpha") + num(&both[1], "riccati_alpha")).abs() < 1e-8);
    let finer = eigen(
        1,
        &[
            "--scene",
            scene.to_str().expect("utf-8"),
            "--sign",
            "tensile",
            "--mesh-n",
            "16",
        ],
    );
    assert!(
        num(&finer, "relative_difference") < num(&both[0], "relative_difference"),
        "refining lowers the error"
    );
}

/// Taylor–Hood with its default divergence penalty: within 2 % of Riccati on a coarse mesh, the
/// error falling much faster than O(h^2) (about O(h^4)); without the penalty the inertia finds
/// the spurious mesh-scale instability near alpha = 0.63 (a quarter of the physical threshold).
#[test]
fn taylor_hood_needs_its_divergence_penalty() {
    let th = |n: &str, extra: &[&str]| {
        eigen(
            2,
            &[
                &[
                    "--potential",
                    "parabolic",
                    "--element",
                    "taylor-hood",
                    "--mesh-n",
                    n,
                ],
                extra,
            ]
            .concat(),
        )
    };
    let (coarse, fine) = (th("8", &[]), th("16", &[]));
    for r in [&coarse, &fine] {
        assert_eq!(r["m"], 8, "{r}");
        assert_eq!(r["multiplicity"], 2, "{r}");
        assert_eq!(r["inertia_agrees"], true);
        assert_eq!(r["penalty"], 10.0);
    }
    let (e1, e2) = (
        num(&coarse, "relative_difference"),
        num(&fine, "relative_difference"),
    );
    assert!(e1 > 0.0 && e1 < 0.02 && e2 > 0.0, "{e1} {e2}");
    assert!(e1 / e2 > 8.0, "faster than O(h^3): {e1} -> {e2}");
    let spurious = th("8", &["--penalty", "0"]);
    assert!(
        num(&spurious, "alpha") < 0.3 * num(&spurious, "riccati_alpha"),
        "{spurious}"
    );
}

/// Every PETSc/SLEPc object of a search (with `--verify`, a second solver) is freed: PETSc's
/// `-malloc_dump` reports nothing at finalize.
#[test]
fn no_petsc_memory_is_leaked() {
    let out = run(
        2,
        &[
            "--potential",
            "parabolic",
            "--mesh-n",
            "8",
            "--verify",
            "1e-3",
            "--format",
            "json",
            "--",
            "-malloc_debug",
            "-malloc_dump",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let all = text(&out);
    // The leak report's lines read "[rank] N bytes ...".
    let leak = all.lines().find(|l| {
        l.trim_start().starts_with('[')
            && l.split_once(']')
                .is_some_and(|(_, rest)| rest.trim_start().split(' ').nth(1) == Some("bytes"))
    });
    assert!(leak.is_none(), "PETSc memory leaked:\n{all}");
}

/// Block inverse iteration from the known vectors (the default) and SLEPc's Krylov–Schur
/// (`-eigen_block_sweeps 0`) give the same threshold (1e-9), pair and inertia on 1 and 2 ranks,
/// Mini and Taylor–Hood; near the root an evaluation settles in two sweeps, 3 solves for the
/// block (cos/sin pair and a guard) and 2 for the pair: 5 solves from the previous
/// evaluation's vectors, at most 6 per evaluation over the search (the first, from the
/// interpolated Riccati pair, may take a third sweep); an `-eps_*` option hands the search to
/// SLEPc. The solve counts are claimed where the search starts near the FE root; on 12 Mini
/// layers (FE threshold 6 % above the Riccati start) the block from the Riccati pair does not
/// settle, SLEPc's three lowest eigenvalues there belong to other modes than the pair that is
/// lowest at the next alpha, and the block from them took 7 or 13 solves depending on round-off
/// (2 ranks, before and after the direct sums): there only the threshold, pair and inertia are
/// held.
#[test]
fn block_inverse_iteration_gives_krylov_schurs_threshold() {
    for (ranks, mesh, count_solves) in [
        (1, &["--mesh-n", "20"][..], true),
        (2, &["--mesh-n", "16"][..], true),
        (2, &["--mesh-n", "12"][..], false),
        (1, &["--element", "taylor-hood", "--mesh-n", "8"][..], true),
        (2, &["--element", "taylor-hood", "--mesh-n", "8"][..], true),
    ] {
        let args = [&["--potential", "parabolic"][..], mesh].concat();
        let block = eigen(ranks, &args);
        let slepc = eigen(
            ranks,
            &[
                &args[..],
                &["--format", "json", "--", "-eigen_block_sweeps", "0"],
            ]
            .concat(),
        );
        let (a, b) = (num(&block, "alpha"), num(&slepc, "alpha"));
        assert!(
            ((a - b) / b).abs() < 1e-9,
            "{ranks} ranks: block {a} vs Krylov-Schur {b}"
        );
        assert_eq!(block["multiplicity"], slepc["multiplicity"]);
        assert_eq!(block["inertia_agrees"], true, "{block}");
        let evals = |r: &Value| r["evaluations"].as_array().expect("evaluations").clone();
        assert!(
            evals(&slepc).iter().all(|e| e["method"] == "krylov-schur"),
            "{slepc}"
        );
        let settled: Vec<Value> = evals(&block)
            .into_iter()
            .filter(|e| e["method"] == "block-inverse" && e["converged"] == true)
            .collect();
        assert!(
            !settled.is_empty(),
            "no evaluation by the block iteration: {block}"
        );
        // The last evaluation (at the root) starts from the previous one's vectors.
        let last = evals(&block).last().cloned().expect("an evaluation");
        assert_eq!(last["method"], "block-inverse", "{block}");
        if count_solves {
            // The solves the block iteration reports: 5 from a previous block evaluation's vectors, and
            // no more than 6 per block evaluation over the search.
            let solves = |e: &Value| e["solves"].as_u64().expect("solves");
            for (i, e) in evals(&block).iter().enumerate() {
                let from_previous = i > 0
                    && evals(&block)[i - 1]["method"] == "block-inverse"
                    && evals(&block)[i - 1]["converged"] == true;
                if e["method"] == "block-inverse" && e["converged"] == true && from_previous {
                    assert!(
                        solves(e) <= 5,
                        "{ranks} ranks {mesh:?}: evaluation {i}: {e}"
                    );
                }
            }
            let by_block: Vec<u64> = evals(&block)
                .iter()
                .filter(|e| e["method"] == "block-inverse")
                .map(solves)
                .collect();
            assert!(
                by_block.iter().sum::<u64>() <= 6 * by_block.len() as u64,
                "{ranks} ranks {mesh:?}: solves per evaluation {by_block:?}"
            );
        }
        // Near the root (lambda_min within 10 |sigma|) each settled lambda_min agrees with the
        // Krylov–Schur value at the same alpha where that one is trusted (the inertia counts
        // as many eigenvalues below the target as SLEPc found; far from the root the block's
        // values are indicative).
        let below = |k: &Value| {
            k["lambdas"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|l| l.as_f64().unwrap() < -1e-2)
                .count() as i64
        };
        for e in &settled {
            if let Some(k) = evals(&slepc).iter().find(|k| {
                k["alpha"] == e["alpha"]
                    && k["lambdas"][0].as_f64().unwrap() < 0.1
                    && k["below_target"].as_i64() == Some(below(k))
            }) {
                let (l, m) = (
                    e["lambdas"][0].as_f64().unwrap(),
                    k["lambdas"][0].as_f64().unwrap(),
                );
                assert!(
                    (l - m).abs() < 1e-8 * (1.0 + m.abs()),
                    "lambda_min {l} vs {m} at {}",
                    e["alpha"]
                );
            }
        }
    }
    let eps = eigen(
        1,
        &[
            "--potential",
            "parabolic",
            "--mesh-n",
            "8",
            "--format",
            "json",
            "--",
            "-eps_tol",
            "1e-10",
        ],
    );
    assert!(
        eps["evaluations"]
            .as_array()
            .unwrap()
            .iter()
            .all(|e| e["method"] == "krylov-schur"),
        "{eps}"
    );
}

/// Two Taylor–Hood meshes of one case, the second twice as fine: both FE thresholds above the
/// Riccati clamped value (FE converges from above), the error falling faster than O(h^2) (the
/// element is O(h^4); measured factors 10 and 7), the finer within the report's agreement band.
fn converges_to_riccati(coarse: &[&str], fine: &[&str], m: u64) {
    let a = eigen(1, coarse);
    let b = eigen(1, fine);
    for r in [&a, &b] {
        assert_eq!(r["m"], m, "{r}");
        assert!(num(r, "relative_difference") > 0.0, "FE below Riccati: {r}");
    }
    let (da, db) = (
        num(&a, "relative_difference"),
        num(&b, "relative_difference"),
    );
    assert!(
        da / db > 4.0,
        "error {da:.3e} -> {db:.3e}: not converging faster than O(h^2)"
    );
    assert!(db < 0.02, "finer mesh still {db:+.3e} from Riccati");
}

#[test]
fn thin_wall_m90_sector_converges_or_is_refused() {
    // Ro/Ri = 1.1, the true critical m = 90 (issue 10), on the sector 2 pi / 90.
    let base = [
        "--potential",
        "parabolic",
        "--ratio",
        "1.1",
        "--sign",
        "tensile",
        "--m",
        "90",
        "--element",
        "taylor-hood",
    ];
    converges_to_riccati(
        &[&base[..], &["--mesh-n", "4", "--ntheta", "8"]].concat(),
        &[&base[..], &["--mesh-n", "8", "--ntheta", "16"]].concat(),
        90,
    );
    // The default square cells give 3 Mini elements per wavelength: refused, naming the count.
    let out = run(
        1,
        &base[..8]
            .iter()
            .copied()
            .chain(["--mesh-n", "4"])
            .collect::<Vec<_>>(),
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("3.0 elements per wavelength") && err.contains("cannot resolve m = 90"),
        "{err}"
    );
}

#[test]
fn thick_wall_ratio_6_converges() {
    // Ro/Ri = 6, parabolic tensile: the FE finds its own m (3) on the full annulus.
    let base = [
        "--potential",
        "parabolic",
        "--ratio",
        "6",
        "--sign",
        "tensile",
        "--element",
        "taylor-hood",
    ];
    converges_to_riccati(
        &[&base[..], &["--mesh-n", "8"]].concat(),
        &[&base[..], &["--mesh-n", "16"]].concat(),
        3,
    );
}

const PARABOLIC_TENSILE: [&str; 4] = ["--potential", "parabolic", "--sign", "tensile"];

/// Issue 12 item 2: the eigen driver on pieces (each rank its part of the mesh plus a ghost
/// layer) finds the threshold of the whole problem on every rank (`--whole-problem`, the earlier
/// path) and of one rank, to the search tolerance, for Mini and Taylor–Hood; the report says
/// which path ran. The matrices themselves are compared to 1e-12 in
/// `tests/distributed_assembly.rs` (`eigen_operators_*`).
#[test]
fn pieces_and_whole_problem_give_the_same_threshold() {
    for element in ["mini", "taylor-hood"] {
        let args = [
            &PARABOLIC_TENSILE[..],
            &[
                "--element",
                element,
                "--mesh-n",
                "8",
                "--alpha-rtol",
                "1e-10",
            ],
        ]
        .concat();
        let whole = [&args[..], &["--whole-problem"]].concat();
        let (one, two, two_whole) = (eigen(1, &args), eigen(2, &args), eigen(2, &whole));
        assert_eq!(two["assembly"], "pieces", "{two}");
        assert_eq!(two_whole["assembly"], "whole (asked for)", "{two_whole}");
        for r in [&one, &two_whole] {
            assert_eq!((&r["dofs"], &r["cells"]), (&two["dofs"], &two["cells"]));
            assert_eq!(
                (&r["m"], &r["multiplicity"]),
                (&two["m"], &two["multiplicity"])
            );
            let (x, y) = (num(r, "alpha"), num(&two, "alpha"));
            assert!(
                ((x - y) / x).abs() < 1e-8,
                "{element}: pieces on 2 ranks {y} vs {x} ({} on {} ranks)",
                r["assembly"],
                r["ranks"]
            );
        }
    }
}

/// A periodic sector on two ranks runs on pieces (the first and last parts are neighbours
/// across the cuts) and finds the one-rank threshold, as the whole problem on two ranks does.
#[test]
fn a_periodic_sector_on_two_ranks_runs_on_pieces() {
    let args = [&PARABOLIC_TENSILE[..], &["--sector", "8", "--mesh-n", "8"]].concat();
    let whole = [&args[..], &["--whole-problem"]].concat();
    let (one, two, two_whole) = (eigen(1, &args), eigen(2, &args), eigen(2, &whole));
    assert_eq!(one["assembly"], "pieces", "{one}");
    assert_eq!(two["assembly"], "pieces", "{two}");
    assert_eq!(two_whole["assembly"], "whole (asked for)", "{two_whole}");
    let y = num(&two, "alpha");
    for r in [&one, &two_whole] {
        assert_eq!((&r["dofs"], &r["cells"]), (&two["dofs"], &two["cells"]));
        assert_eq!(
            (&r["m"], &two["m"]),
            (&serde_json::json!(8), &serde_json::json!(8))
        );
        let x = num(r, "alpha");
        assert!(
            ((x - y) / x).abs() < 1e-6,
            "{} on {} ranks {x} vs pieces on 2 ranks {y}",
            r["assembly"],
            r["ranks"]
        );
    }
}
