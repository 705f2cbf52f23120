//! `restube buckle` on 2 MPI ranks: the post-buckling path of the paper's tube (parabolic,
//! tensile, Ro/Ri = 2, outer face clamped) on small meshes, checked against independent facts:
//! `restube eigen` on the same mesh, the pitchfork's A^2 law, a fold that converges under
//! refinement, the mirror sector against the whole ring, the imperfect path tending to the perfect
//! one, and the run file surviving kill -9 and resuming to the uninterrupted run's state.
//!
//! Each run goes through `timeout mpirun -n 2` (a hang fails the test) and reads rank 0's JSON
//! and the run file (`buckle.h5`, through restube's own reader).
use restube::output::branch_file::{BranchFile, Column, Layout, Stored};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn mpirun(ranks: usize, sub: &str, args: &[&str], limit: u32) -> Command {
    let mut c = Command::new("timeout");
    c.args([
        "-k",
        "10",
        &limit.to_string(),
        "mpirun",
        "-n",
        &ranks.to_string(),
        "--oversubscribe",
    ])
    .arg(env!("CARGO_BIN_EXE_restube"))
    .arg(sub)
    .args(args)
    .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
    .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    c
}

fn text(out: &Output) -> String {
    format!(
        "{}\n--- stderr ---\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Runs `restube <sub> <args> --format json` on 2 ranks; rank 0's JSON.
fn json(sub: &str, args: &[&str]) -> Value {
    // `--format json` goes before the PETSc options (the words after `--`).
    let cut = args.iter().position(|&a| a == "--").unwrap_or(args.len());
    let all = [&args[..cut], &["--format", "json"], &args[cut..]].concat();
    let out = mpirun(2, sub, &all, 600).output().expect("mpirun runs");
    assert_ne!(
        out.status.code(),
        Some(124),
        "restube {sub} {args:?} timed out:\n{}",
        text(&out)
    );
    assert!(
        out.status.success(),
        "restube {sub} {args:?} failed:\n{}",
        text(&out)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}):\n{}", text(&out)))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("restube-buckle-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for k in path {
        x = &x[*k];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("no number at {path:?} in {v}"))
}

/// The per-step columns and events of a run (the layout's names are looked up, not assumed).
struct Run {
    stored: Stored,
    columns: Vec<&'static str>,
    events: Vec<&'static str>,
    file: BranchFile,
}

const STEP_COLUMNS: [&str; 20] = [
    "step",
    "branch",
    "alpha",
    "arclength",
    "ds",
    "ds_next",
    "tangent_alpha",
    "energy",
    "strain_energy",
    "e_theo",
    "energy_ratio",
    "energy_ratio_relative",
    "amplitude",
    "dominant_m",
    "newton_iterations",
    "unstable",
    "stable",
    "min_det_f",
    "max_volume_error",
    "seconds",
];
const EVENT_COLUMNS: [&str; 8] = [
    "kind",
    "alpha",
    "amplitude",
    "arclength",
    "step",
    "unstable_before",
    "unstable_after",
    "theta",
];
const INTEGERS: [&str; 9] = [
    "step",
    "branch",
    "dominant_m",
    "newton_iterations",
    "unstable",
    "stable",
    "kind",
    "unstable_before",
    "unstable_after",
];

fn read(out: &Path) -> Run {
    let col = |n: &'static str| {
        if INTEGERS.contains(&n) {
            Column::integer(n)
        } else {
            Column::real(n)
        }
    };
    let layout = Layout {
        steps: STEP_COLUMNS.iter().map(|&n| col(n)).collect(),
        events: EVENT_COLUMNS.iter().map(|&n| col(n)).collect(),
        spectrum: 0,
    };
    let (file, stored) = BranchFile::open(&out.join("buckle"), layout).expect("the run file opens");
    Run {
        stored,
        columns: STEP_COLUMNS.to_vec(),
        events: EVENT_COLUMNS.to_vec(),
        file,
    }
}

impl Run {
    fn column(&self, name: &str) -> Vec<f64> {
        let i = self
            .columns
            .iter()
            .position(|&c| c == name)
            .expect("a column");
        self.stored.steps.iter().map(|r| r[i]).collect()
    }
    /// (alpha, amplitude, unstable) of the followed path (branch 1).
    fn path(&self) -> Vec<(f64, f64, i64)> {
        let (b, a, amp, u) = (
            self.column("branch"),
            self.column("alpha"),
            self.column("amplitude"),
            self.column("unstable"),
        );
        (0..b.len())
            .filter(|&i| b[i] == 1.0)
            .map(|i| (a[i], amp[i], u[i] as i64))
            .collect()
    }
    fn event_steps(&self) -> Vec<usize> {
        let i = self.events.iter().position(|&c| c == "step").expect("step");
        self.stored.events.iter().map(|e| e[i] as usize).collect()
    }
}

/// The paper's tube (Ro/Ri = 2, parabolic potential, tensile).
const PAPER_TUBE: [&str; 6] = [
    "--potential",
    "parabolic",
    "--ratio",
    "2",
    "--sign",
    "tensile",
];

/// The paper's tube, Mini, on a mirror sector of half a wavelength of m = 8 (radial layers `n`).
fn mirror(n: &str) -> Vec<&str> {
    [&PAPER_TUBE[..], &["--mirror", "--mesh-n", n]].concat()
}

/// alpha at amplitude `a` on a path, by linear interpolation between the bracketing steps
/// before the first fold (where alpha is a function of A).
fn alpha_at(path: &[(f64, f64, i64)], a: f64) -> Option<f64> {
    path.windows(2)
        .find(|w| (w[0].1 - a) * (w[1].1 - a) <= 0.0)
        .map(|w| {
            let t = (a - w[0].1) / (w[1].1 - w[0].1);
            w[0].0 + t * (w[1].0 - w[0].0)
        })
}

#[test]
fn bifurcation_is_the_eigen_threshold_and_the_branch_leaves_along_its_mode() {
    let out = dir("switch");
    let mesh = [&PAPER_TUBE[..], &["--mesh-n", "12", "--ntheta", "128"]].concat();
    let eigen = json("eigen", &mesh);
    // On the ring the symmetric branch soon loses stability to other modes: those events are
    // located loosely here (the fold and bifurcation tolerances are tested on the sector).
    let args = [
        &mesh[..],
        &[
            "--max-steps",
            "6",
            "--locate-rtol",
            "1e-3",
            "--out",
            out.to_str().unwrap(),
        ],
    ]
    .concat();
    let b = json("buckle", &args);
    let (alpha_b, alpha_e) = (num(&b, &["bifurcation", "alpha"]), num(&eigen, &["alpha"]));
    assert!(
        ((alpha_b - alpha_e) / alpha_e).abs() < 1e-6,
        "buckle's bifurcation {alpha_b} vs eigen {alpha_e}"
    );
    assert_eq!(b["bifurcation"]["m"], eigen["m"], "{b}");
    let run = read(&out);
    let m = run.column("dominant_m");
    let branch = run.column("branch");
    let first = branch.iter().position(|&b| b == 1.0).expect("path steps");
    assert_eq!(
        m[first] as u64,
        eigen["m"].as_u64().unwrap(),
        "the first step's dominant m"
    );
    // The trivial branch: stable below alpha_c, unstable just above.
    let (alpha, unstable) = (run.column("alpha"), run.column("unstable"));
    for i in 0..first {
        if alpha[i] < alpha_e {
            assert_eq!(
                unstable[i], 0.0,
                "trivial branch at alpha = {}: {} unstable",
                alpha[i], unstable[i]
            );
        } else {
            assert!(
                unstable[i] > 0.0,
                "trivial branch above alpha_c at {} is stable",
                alpha[i]
            );
        }
    }
}

/// Near the bifurcation alpha - alpha_c ~ c A^2 with c < 0: subcritical. The fitted exponent of
/// the report, and one fitted here from the run file's first steps.
#[test]
fn pitchfork_is_subcritical_with_amplitude_squared() {
    let out = dir("pitchfork");
    let b = json(
        "buckle",
        &[
            &mirror("12")[..],
            &["--max-steps", "8", "--out", out.to_str().unwrap()],
        ]
        .concat(),
    );
    assert_eq!(b["direction"], "subcritical", "{b}");
    let p = num(&b, &["exponent"]);
    assert!((p - 2.0).abs() < 0.15, "exponent {p}");
    let ac = num(&b, &["bifurcation", "alpha"]);
    let path = read(&out).path();
    let pts: Vec<(f64, f64)> = path
        .iter()
        .take(4)
        .map(|s| (s.1.ln(), (ac - s.0).ln()))
        .collect();
    assert!(
        path.iter().take(4).all(|s| s.0 < ac),
        "alpha falls below alpha_c: {path:?}"
    );
    let slope = (pts[3].1 - pts[0].1) / (pts[3].0 - pts[0].0);
    assert!((slope - 2.0).abs() < 0.15, "slope {slope} from {path:?}");
}

/// Arclength passes the fold with default settings: alpha falls, then rises; the count of
/// unstable directions changes only at located events; the fold alpha converges under
/// refinement (differences falling over three meshes).
#[test]
fn arclength_passes_the_fold_which_converges_under_refinement() {
    let mut folds = Vec::new();
    for n in ["6", "8", "12"] {
        let out = dir(&format!("fold{n}"));
        let b = json(
            "buckle",
            &[
                &mirror(n)[..],
                &["--max-steps", "60", "--out", out.to_str().unwrap()],
            ]
            .concat(),
        );
        let fold = num(&b, &["fold", "alpha"]);
        let ac = num(&b, &["bifurcation", "alpha"]);
        assert!(
            fold < ac,
            "mesh {n}: the fold {fold} lies below alpha_c {ac}"
        );
        let run = read(&out);
        let path = run.path();
        let lowest = path.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
        let i = path.iter().position(|s| s.0 == lowest).unwrap();
        assert!(
            i > 0 && i + 1 < path.len(),
            "mesh {n}: alpha falls then rises: {path:?}"
        );
        assert!(
            path.last().unwrap().0 > lowest,
            "mesh {n}: alpha rises after the fold"
        );
        assert!(
            (fold - lowest) <= 1e-9 * fold.abs() + 1e-12,
            "mesh {n}: located fold {fold} above the lowest step {lowest}"
        );
        // Between the bifurcation and the fold at least one direction is unstable; the count
        // changes only between steps where an event was located.
        assert!(
            path[..i].iter().all(|s| s.2 > 0),
            "mesh {n}: unstable before the fold: {path:?}"
        );
        let unstable = run.column("unstable");
        let branch = run.column("branch");
        let events = run.event_steps();
        for k in 1..unstable.len() {
            if branch[k] == 1.0 && branch[k - 1] == 1.0 && unstable[k] != unstable[k - 1] {
                assert!(
                    events.contains(&(k - 1)),
                    "mesh {n}: count {} -> {} between steps {} and {k} with no event ({events:?})",
                    unstable[k - 1],
                    unstable[k],
                    k - 1
                );
            }
        }
        folds.push(fold);
    }
    let (d1, d2) = ((folds[1] - folds[0]).abs(), (folds[2] - folds[1]).abs());
    assert!(d2 < d1, "fold alphas {folds:?}: differences should fall");
}

/// The mirror sector pi / m and the whole ring (matching meshes: the ring is the sector's
/// mirror images) follow the same branch.
#[test]
fn mirror_sector_and_ring_follow_the_same_branch() {
    let (a, b) = (dir("sector"), dir("ring"));
    let common = [
        &PAPER_TUBE[..],
        &[
            "--mesh-n",
            "12",
            "--max-steps",
            "12",
            "--locate-rtol",
            "1e-3",
        ],
    ]
    .concat();
    let s = json(
        "buckle",
        &[
            &common[..],
            &["--mirror", "--ntheta", "8", "--out", a.to_str().unwrap()],
        ]
        .concat(),
    );
    let r = json(
        "buckle",
        &[
            &common[..],
            &["--ntheta", "128", "--out", b.to_str().unwrap()],
        ]
        .concat(),
    );
    assert_eq!(s["bifurcation"]["m"], 8);
    assert_eq!(r["bifurcation"]["m"], 8);
    let (ps, pr) = (read(&a).path(), read(&b).path());
    let top = ps.last().unwrap().1.min(pr.last().unwrap().1);
    let mut compared = 0;
    for k in 1..=5 {
        let amp = top * k as f64 / 6.0;
        if let (Some(x), Some(y)) = (alpha_at(&ps, amp), alpha_at(&pr, amp)) {
            assert!(
                ((x - y) / x).abs() < 1e-6,
                "at A = {amp}: sector alpha {x}, ring {y}"
            );
            compared += 1;
        }
    }
    assert!(
        compared >= 4,
        "too few common amplitudes ({compared}): {ps:?} vs {pr:?}"
    );
}

/// The paper's imperfection: the imperfect path's first fold lies below alpha_c and approaches
/// the perfect branch (alpha_c, and the perfect branch at its amplitude) as the imperfection
/// shrinks.
#[test]
fn imperfect_folds_tend_to_the_perfect_branch() {
    let perfect = dir("perfect");
    let b = json(
        "buckle",
        &[
            &mirror("8")[..],
            &["--max-steps", "40", "--out", perfect.to_str().unwrap()],
        ]
        .concat(),
    );
    let ac = num(&b, &["bifurcation", "alpha"]);
    let branch = read(&perfect).path();
    let mut gaps = Vec::new();
    for a in ["0.004", "0.002", "0.001"] {
        let out = dir(&format!("imp{a}"));
        let r = json(
            "buckle",
            &[
                &mirror("8")[..],
                &[
                    "--start",
                    "imperfection",
                    "--imperfection",
                    a,
                    "--arclength",
                    "--max-steps",
                    "80",
                    "--out",
                    out.to_str().unwrap(),
                ],
            ]
            .concat(),
        );
        let (fa, famp) = (num(&r, &["fold", "alpha"]), num(&r, &["fold", "amplitude"]));
        assert!(fa < ac, "imperfection {a}: fold {fa} below alpha_c {ac}");
        let on_branch = alpha_at(&branch, famp).unwrap_or(ac);
        gaps.push(((ac - fa), (on_branch - fa).abs()));
    }
    for w in gaps.windows(2) {
        assert!(
            w[1].0 < w[0].0 && w[1].1 < w[0].1,
            "gaps to alpha_c and to the perfect branch should shrink: {gaps:?}"
        );
    }
}

/// kill -9 in the middle of a run leaves a run file h5dump opens with every completed step;
/// --resume reaches the state of an uninterrupted run.
#[test]
fn killed_run_is_readable_and_resumes_to_the_same_state() {
    let (whole, cut) = (dir("whole"), dir("cut"));
    let args = |out: &Path| -> Vec<String> {
        [
            &mirror("12")[..],
            &["--max-steps", "24", "--out", out.to_str().unwrap()],
        ]
        .concat()
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let a = args(&whole);
    json("buckle", &a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    // The same run, killed once it has written a few steps.
    let b = args(&cut);
    let mut child = mpirun(
        2,
        "buckle",
        &b.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        600,
    )
    .stdout(Stdio::null())
    .stderr(Stdio::null())
    .spawn()
    .expect("mpirun starts");
    let csv = cut.join("buckle.csv");
    let started = std::time::Instant::now();
    loop {
        let lines = std::fs::read_to_string(&csv)
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if lines >= 12 || started.elapsed().as_secs() > 300 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = Command::new("pkill")
        .args(["-9", "-f", cut.to_str().unwrap()])
        .status();
    let _ = child.kill();
    let _ = child.wait();
    let h5 = cut.join("buckle.h5");
    let dump = Command::new("h5dump")
        .args(["-d", "/steps/alpha"])
        .arg(&h5)
        .output()
        .expect("h5dump (hdf5-tools) runs");
    assert!(
        dump.status.success(),
        "h5dump cannot open the killed run's file:\n{}",
        text(&dump)
    );
    let kept = read(&cut);
    let n = kept.stored.steps.len();
    assert!(n >= 6, "the killed run kept {n} steps");
    assert!(n < 30, "the run was not cut ({n} steps)");
    // Every completed step is whole: its fields are there.
    kept.file
        .read_raw(n - 1, "state")
        .expect("the last completed step's state");
    drop(kept);
    let resumed = json(
        "buckle",
        &[
            &b.iter().map(|s| s.as_str()).collect::<Vec<_>>()[..],
            &["--resume"],
        ]
        .concat(),
    );
    assert_eq!(resumed["resumed"], true);
    let (x, y) = (read(&whole), read(&cut));
    assert_eq!(
        x.stored.steps.len(),
        y.stored.steps.len(),
        "same number of steps"
    );
    let last = x.stored.steps.len() - 1;
    let (sx, sy) = (
        x.file.read_raw(last, "state").unwrap(),
        y.file.read_raw(last, "state").unwrap(),
    );
    let scale = sx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        scale > 1e-3,
        "the final state should be a wrinkled one (max |x| = {scale:e})"
    );
    let diff = sx
        .iter()
        .zip(&sy)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        diff <= 1e-10 * scale,
        "resumed final state differs by {diff:e} (scale {scale:e})"
    );
    let (ax, ay) = (x.column("alpha"), y.column("alpha"));
    assert!(
        (ax[last] - ay[last]).abs() <= 1e-10 * ax[last].abs(),
        "final alpha {} vs {}",
        ax[last],
        ay[last]
    );
}

/// A forced SNES failure (one Newton iteration allowed) cuts steps instead of aborting; a deep run
/// on a coarse mesh ends in a named stop.
#[test]
fn failures_cut_steps_and_deep_runs_end_in_a_named_stop() {
    let forced = dir("forced");
    let b = json(
        "buckle",
        &[
            &mirror("6")[..],
            &[
                "--max-steps",
                "6",
                "--out",
                forced.to_str().unwrap(),
                "--",
                "-snes_max_it",
                "1",
            ],
        ]
        .concat(),
    );
    let stop = b["stop"].as_str().unwrap();
    assert!(
        ["min_step", "max_steps"].contains(&stop),
        "stop {stop}: {b}"
    );
    let ds = read(&forced).column("ds");
    let first = ds
        .iter()
        .copied()
        .filter(|&d| d > 0.0)
        .fold(f64::INFINITY, f64::min);
    assert!(
        first < 5e-4,
        "a failed step should have been cut below the first step 5e-4 (smallest {first})"
    );

    let deep = dir("deep");
    let deep_run = |extra: &[&str]| {
        let out = deep.to_str().unwrap();
        let flags = ["--max-steps", "400", "--alpha-max", "100", "--out", out];
        json("buckle", &[&mirror("6")[..], &flags, extra].concat())
    };
    let b = deep_run(&[]);
    let stop = b["stop"].as_str().unwrap();
    assert!(
        ["self_contact", "inverted", "min_step"].contains(&stop),
        "a deep run should end at contact, inversion or the step floor: {b}"
    );
    let h5 = deep.join("buckle.h5");
    assert!(h5.exists() && deep.join("buckle.xdmf").exists() && deep.join("buckle.csv").exists());
    // Resuming a path that ended for good (contact or inversion) ends at once with the same stop
    // on both ranks: the stored stop is read on rank 0 and must reach rank 1 (which otherwise went
    // on alone and waited forever in its next collective call).
    if ["self_contact", "inverted"].contains(&stop) {
        let steps = read(&deep).stored.steps.len();
        let again = deep_run(&["--resume"]);
        assert_eq!(again["resumed"], true, "{again}");
        assert_eq!(again["stop"].as_str(), Some(stop), "{again}");
        assert_eq!(read(&deep).stored.steps.len(), steps, "no step added");
    }
}

/// The legacy-FEniCS peer's imperfect path on the same mesh (`../shared/reference`, copied to
/// `tests/data/`): amplitude and E - E_theo agree where both solved (the peer's energies carry
/// another u-independent part: its E_theo is 1/4 of restube's ∫W(I), so only differences and
/// shapes compare), and restube passes the point where the peer's Newton stopped (alpha = 2.3719).
#[test]
fn imperfect_path_matches_the_fenics_peer_on_its_mesh() {
    let out = dir("peer");
    let args = [
        &PAPER_TUBE[..],
        &[
            "--mesh-n",
            "16",
            "--ntheta",
            "151",
            "--m",
            "8",
            "--start",
            "imperfection",
            "--imperfection",
            "0.0025",
            "--alpha-step",
            "0.25",
            "--step-growth",
            "1",
            "--max-steps",
            "12",
            "--out",
            out.to_str().unwrap(),
        ],
    ]
    .concat();
    let b = json("buckle", &args);
    assert!(
        (num(&b, &["bifurcation", "eigen_alpha"]) - 2.6220).abs() < 5e-4,
        "the peer's threshold on this mesh is 2.6220: {b}"
    );
    let peer = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/fenics_imperfect_path_parabolic_N16.csv"
    ))
    .expect("peer data");
    let mut lines = peer.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let run = read(&out);
    let (alpha, amp, e, et) = (
        run.column("alpha"),
        run.column("amplitude"),
        run.column("energy"),
        run.column("e_theo"),
    );
    let mut compared = 0;
    for r in &rows {
        let Some(i) = alpha.iter().position(|a| (a - r[at("alpha")]).abs() < 1e-9) else {
            continue;
        };
        let tol = if r[at("alpha")] < 2.0 { 2e-3 } else { 1e-2 };
        let da = amp[i] / r[at("A_maxmin")] - 1.0;
        let de = (e[i] - et[i]) / (r[at("E_num")] - r[at("E_theo")]) - 1.0;
        assert!(
            da.abs() < tol && de.abs() < tol,
            "alpha {}: amplitude {da:+e}, E - E_theo {de:+e} relative to the peer",
            alpha[i]
        );
        compared += 1;
    }
    assert!(compared >= 4, "only {compared} common alphas");
    let last = *alpha.last().unwrap();
    assert!(
        last > 2.3719,
        "restube's imperfect path should pass the peer's last point (got to {last})"
    );
}

/// `restube run` on a scene with a `[buckle]` table runs `restube buckle` on 2 ranks for each
/// (potential, sign) and draws the paper's figs. 7–9 and the FE validation table from the runs:
/// the table's numbers are the run files' (m, the FE threshold), the FE threshold agrees with the
/// Riccati clamped value (a second method) within the coarse mesh's error, and the phase diagram's
/// ring is the mirror sector's 2m images with the same radial displacement (an invariant of the
/// images: rotations and reflections about radial lines keep u . e_R).
#[test]
fn run_with_a_buckle_table_draws_figures_7_to_9_from_the_runs() {
    use restube::continuation::run::deformed_ring;
    let out = dir("run-scene");
    std::fs::create_dir_all(&out).unwrap();
    let scene = out.join("scene.toml");
    std::fs::write(
        &scene,
        format!(
            "potential = [\"parabolic\", \"logarithmic\"]\nsign = \"tensile\"\nout = \"{}\"\n\
             [tube]\nr_inner = 0.5\nr_outer = 1.0\n\
             [fe]\nelement = \"taylor-hood\"\nmesh_n = 8\ngrading = 4.0\nmirror = true\n\
             [buckle]\nstart = \"switch\"\nmax_steps = 10\n",
            out.join("figs").display()
        ),
    )
    .unwrap();
    let run = Command::new("timeout")
        .args(["-k", "10", "600"])
        .arg(env!("CARGO_BIN_EXE_restube"))
        .args(["run", "--ranks", "2"])
        .arg(&scene)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .env("OMPI_MCA_rmaps_base_oversubscribe", "1")
        .stdin(Stdio::null())
        .output()
        .expect("restube run starts");
    assert!(run.status.success(), "restube run failed:\n{}", text(&run));
    let figs = out.join("figs");
    for f in [
        "buckle_tensile_bifurcation.png",
        "buckle_tensile_energy_ratio.svg",
        "buckle_morphology.png",
        "buckle_morphology.svg",
        "fe_validation.md",
    ] {
        assert!(figs.join(f).is_file(), "{f} missing:\n{}", text(&run));
    }
    assert!(
        !figs.join("buckle_compressive_bifurcation.png").exists(),
        "no compressive run, no compressive figure"
    );
    let csv = std::fs::read_to_string(figs.join("fe_validation.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    assert_eq!(rows.len(), 2, "{csv}");
    for (row, potential) in rows.iter().zip(["parabolic", "logarithmic"]) {
        assert_eq!(row[col("potential")], potential);
        let run_dir = figs
            .join("buckle")
            .join(format!("buckle_{potential}_tensile_clamped"));
        let r = read(&run_dir);
        let attr = |name: &str| match r.stored.attribute(name) {
            Some(restube::output::branch_file::Value::Real(v)) => *v,
            Some(restube::output::branch_file::Value::Integer(v)) => *v as f64,
            other => panic!("{name}: {other:?}"),
        };
        let m = attr("m");
        assert_eq!(row[col("m")].parse::<f64>().unwrap(), m);
        let fe: f64 = row[col("fe")].parse().unwrap();
        assert_eq!(fe, attr("alpha_c"), "the table's FE value is the run's");
        let clamped: f64 = row[col("riccati_clamped")].parse().unwrap();
        assert!(
            (fe - clamped).abs() < 0.02 * clamped.abs(),
            "{potential}: FE {fe} against Riccati clamped {clamped}"
        );
        // The ring of the phase diagram against the sector's own last step.
        let (ring, last) = deformed_ring(&run_dir, None).unwrap();
        let alphas = r.column("alpha");
        let step = alphas.len() - 1;
        assert_eq!(last.alpha, alphas[step], "the last completed step");
        let (nodes, _) = r.file.read_mesh().unwrap();
        let u = r.file.read_displacement(step).unwrap();
        assert_eq!(ring.points.len(), 2 * m as usize * nodes.len());
        let radial = nodes
            .iter()
            .zip(&u)
            .map(|(x, u)| ((x[0] * u[0] + x[1] * u[1]) / x[0].hypot(x[1])).abs())
            .fold(0.0, f64::max);
        let ring_max = ring.values.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(radial > 0.0 && (ring_max - radial).abs() < 1e-12 * radial);
    }
}

/// The planner's post-buckling estimate (data/convergence.toml's [buckle], calibrated on grading
/// 4 and Ri = 0.5) holds out of its sample: exponential tensile on Ri = 1, Ro = 2, Taylor–Hood at
/// 10 radial layers graded 2. The branch's alpha at the amplitude 0.01 Ri, against the same path
/// at 24 layers (whose own error is ~(10/24)^3.5, 5 % of the coarse one), lies within the
/// calibration's spread of the estimate.
#[test]
fn the_planners_post_buckling_estimate_holds_out_of_sample() {
    let scene = std::env::temp_dir().join("restube-buckle-estimate.toml");
    std::fs::write(
        &scene,
        "potential = \"exponential\"\nsign = \"tensile\"\n[tube]\nr_inner = 1.0\nr_outer = 2.0\n\
         [fe]\nelement = \"taylor-hood\"\nmesh_n = 10\ngrading = 2.0\nmirror = true\n\
         [buckle]\nstart = \"switch\"\nmax_steps = 60\n",
    )
    .unwrap();
    let plan = Command::new(env!("CARGO_BIN_EXE_restube"))
        .args(["plan", scene.to_str().unwrap(), "--format", "json"])
        .output()
        .expect("restube plan runs");
    assert!(plan.status.success(), "{}", text(&plan));
    let plan: Value = serde_json::from_slice(&plan.stdout).expect("JSON");
    let buckle = plan["computations"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["computation"] == "buckle")
        .expect("a buckle plan")
        .clone();
    let estimated = buckle["estimated_error"]
        .as_f64()
        .expect("an error estimate");
    let data = restube::plan::data::Convergence::committed().unwrap();
    let spread = data
        .buckle
        .as_ref()
        .expect("[buckle] calibrated")
        .alpha_at_amplitude_spread;
    let alpha_at_a = |n: &str| {
        let out = dir(&format!("estimate{n}"));
        json(
            "buckle",
            &[
                "--scene",
                scene.to_str().unwrap(),
                "--mesh-n",
                n,
                "--out",
                out.to_str().unwrap(),
            ],
        );
        alpha_at(&read(&out).path(), 0.01).expect("the path reaches A = 0.01 Ri")
    };
    let (coarse, fine) = (alpha_at_a("10"), alpha_at_a("24"));
    let measured = (coarse / fine - 1.0).abs();
    assert!(
        measured <= estimated * spread && measured >= estimated / spread,
        "measured {measured:.2e}, estimated {estimated:.2e} (calibration spread {spread:.1}x)"
    );
}

/// Issue 12: on 2 ranks `restube buckle` builds each rank's piece of the mesh (one ghost layer)
/// unless asked for the whole problem (`--whole-problem`, the path before pieces); both follow
/// the same path (alphas, amplitudes, energies to 1e-8) and write the same run file (mesh, nodal
/// fields and states of every step, gathered on rank 0 in global order). Branch switching on a
/// periodic sector (whose first and last pieces meet across the cuts), the mirror sector and on
/// the ring (whose rotation is held on the ray Theta = 0, in whichever
/// pieces hold it), and the imperfect path (each piece's mesh moved).
#[test]
fn pieces_and_the_whole_problem_follow_and_write_the_same_path() {
    let cases: [(&str, Vec<&str>); 4] = [
        (
            "periodic",
            [
                &PAPER_TUBE[..],
                &[
                    "--sector",
                    "8",
                    "--mesh-n",
                    "8",
                    "--max-steps",
                    "5",
                    "--locate-rtol",
                    "1e-3",
                ],
            ]
            .concat(),
        ),
        (
            "mirror",
            [&mirror("12")[..], &["--max-steps", "8"]].concat(),
        ),
        (
            "ring",
            [
                &PAPER_TUBE[..],
                &[
                    "--mesh-n",
                    "8",
                    "--ntheta",
                    "96",
                    "--max-steps",
                    "3",
                    "--locate-rtol",
                    "1e-3",
                ],
            ]
            .concat(),
        ),
        (
            "imperfect",
            [
                &mirror("12")[..],
                &["--start", "imperfection", "--max-steps", "6"],
            ]
            .concat(),
        ),
    ];
    for (name, args) in cases {
        let (p, w) = (
            dir(&format!("{name}-pieces")),
            dir(&format!("{name}-whole")),
        );
        let with = |out: &Path, extra: &[&str]| -> Vec<String> {
            [&args[..], &["--out", out.to_str().unwrap()], extra]
                .concat()
                .iter()
                .map(|s| s.to_string())
                .collect()
        };
        let run =
            |a: Vec<String>| json("buckle", &a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
        let (rp, rw) = (run(with(&p, &[])), run(with(&w, &["--whole-problem"])));
        assert_eq!(rp["assembly"], "pieces", "{name}: {rp}");
        assert_eq!(rw["assembly"], "whole (asked for)", "{name}: {rw}");
        assert_eq!(
            (rp["cells"].clone(), rp["dofs"].clone()),
            (rw["cells"].clone(), rw["dofs"].clone())
        );
        let (x, y) = (read(&p), read(&w));
        let n = x.stored.steps.len();
        assert!(n >= 4, "{name}: {n} steps");
        assert_eq!(n, y.stored.steps.len(), "{name}: the number of steps");
        for c in [
            "alpha",
            "amplitude",
            "energy",
            "strain_energy",
            "min_det_f",
            "unstable",
        ] {
            let (a, b) = (x.column(c), y.column(c));
            let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..n {
                assert!(
                    (a[i] - b[i]).abs() <= 1e-8 * scale,
                    "{name}: step {i}'s {c}: pieces {} vs whole {}",
                    a[i],
                    b[i]
                );
            }
        }
        let amplitude = x.column("amplitude");
        assert!(
            amplitude[n - 1] > 1e-4,
            "{name}: the path did not buckle: {amplitude:?}"
        );
        assert_eq!(
            x.file.read_mesh().unwrap(),
            y.file.read_mesh().unwrap(),
            "{name}: mesh"
        );
        for step in 0..n {
            let (u, v) = (
                x.file.read_displacement(step).unwrap(),
                y.file.read_displacement(step).unwrap(),
            );
            let flat = |u: &[[f64; 2]]| u.iter().flatten().copied().collect::<Vec<f64>>();
            let (s, t) = (
                x.file.read_raw(step, "state").unwrap(),
                y.file.read_raw(step, "state").unwrap(),
            );
            for (what, a, b) in [("displacement", flat(&u), flat(&v)), ("state", s, t)] {
                assert_eq!(a.len(), b.len(), "{name}: step {step}'s {what}");
                let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
                let diff = a
                    .iter()
                    .zip(&b)
                    .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
                assert!(
                    diff <= 1e-8 * scale,
                    "{name}: step {step}'s {what} differs by {diff:e} (scale {scale:e})"
                );
            }
        }
    }
}
