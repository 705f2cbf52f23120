//! The PETSc/SLEPc bridge on 1 and 2 MPI ranks.
//!
//! Each test re-runs this test binary under `timeout mpirun -n N` with `RESTUBE_MPI_CHILD` set:
//! in the child only the test's MPI body runs, and every rank writes JSON result lines. The
//! parent (no MPI) checks them against dense nalgebra references, compares 1 and 2 ranks, and
//! checks that PETSc's `-malloc_debug -malloc_dump` reports no leaked memory at finalize.
use mpi::traits::Communicator;
use nalgebra::{DMatrix, DVector};
use restube::petsc::{
    self, local_range, CallbackResult, Eigensolver, Error, Factor, Int, LinearSolver, Matrix,
    Petsc, ProblemType, Scatter, Snes, Vector,
};
use serde_json::{json, Map, Value};
use std::cell::Cell;
use std::process::Command;

const CHILD: &str = "RESTUBE_MPI_CHILD";
const CHILD_OPTIONS: &str = "RESTUBE_MPI_CHILD_OPTIONS";
const RESULTS: &str = "RESTUBE_MPI_RESULTS";

// ---------------------------------------------------------------------------------------------
// Running children

/// In a child process: initialise PETSc with the options the parent chose, run `body`, return
/// true. In the parent: return false.
fn child(body: impl FnOnce(&Petsc) -> petsc::Result<()>) -> bool {
    if std::env::var_os(CHILD).is_none() {
        return false;
    }
    let options: Vec<String> = std::env::var(CHILD_OPTIONS)
        .unwrap_or_default()
        .split_whitespace()
        .map(String::from)
        .collect();
    let petsc = Petsc::initialize(&options).expect("PETSc initialises");
    if let Err(e) = body(&petsc) {
        eprintln!("rank {} failed: {e}", petsc.rank());
        std::process::exit(3); // mpirun then ends the other rank
    }
    true
}

/// Records one result of this rank for the parent: a JSON line in `$RESTUBE_MPI_RESULTS/<rank>`
/// (a file per rank: mpirun may interleave long lines of two ranks on stdout).
fn report(petsc: &Petsc, key: &str, value: Value) {
    use std::io::Write;
    let dir = std::env::var(RESULTS).expect("the parent names a results directory");
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(std::path::Path::new(&dir).join(petsc.rank().to_string()))
        .expect("results file opens");
    writeln!(file, "{}", json!({"key": key, "value": value})).expect("result written");
}

/// What the ranks of one `mpirun` reported: `ranks[r][key]`, and the whole output.
struct Run {
    ranks: Vec<Map<String, Value>>,
    output: String,
}

impl Run {
    fn get(&self, rank: usize, key: &str) -> &Value {
        self.ranks[rank]
            .get(key)
            .unwrap_or_else(|| panic!("rank {rank} reported no {key:?}:\n{}", self.output))
    }
    fn vec(&self, rank: usize, key: &str) -> Vec<f64> {
        serde_json::from_value(self.get(rank, key).clone()).expect("a list of numbers")
    }
}

/// The children's results directory, removed when the run is over (also when it failed).
struct ResultsDir(std::path::PathBuf);

impl Drop for ResultsDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the test `test` of this binary as an MPI child on `ranks` ranks with extra PETSc
/// `options`; asserts a normal exit, no hang (timeout) and no leak report.
fn mpirun(test: &str, ranks: usize, options: &str) -> Run {
    let exe = std::env::current_exe().expect("test binary path");
    let dir = ResultsDir(
        std::env::temp_dir().join(format!("restube-mpi-{}-{test}-{ranks}", std::process::id())),
    );
    let _ = std::fs::remove_dir_all(&dir.0);
    std::fs::create_dir_all(&dir.0).expect("results directory");
    let dir = &dir.0;
    let launch = || {
        Command::new("timeout")
            .args([
                "-k",
                "10",
                "120",
                "mpirun",
                "-n",
                &ranks.to_string(),
                "--oversubscribe",
            ])
            .arg(&exe)
            .args([test, "--exact", "--nocapture", "--test-threads=1"])
            .env(CHILD, test)
            .env(RESULTS, dir)
            .env(
                CHILD_OPTIONS,
                format!("-malloc_debug -malloc_dump {options}"),
            )
            .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
            .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
            .output()
            .expect("mpirun (openmpi-bin) and timeout (coreutils) run")
    };
    let text = |o: &std::process::Output| {
        format!(
            "{}\n--- stderr ---\n{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    };
    let mut out = launch();
    // A launcher failure before any rank ran the test (seen once, under load, output lost) is
    // retried once, and said so; a failure of the test itself never is.
    if !out.status.success() && !String::from_utf8_lossy(&out.stdout).contains("running 1 test") {
        eprintln!(
            "mpirun failed before the test started; retrying once:\n{}",
            text(&out)
        );
        out = launch();
    }
    let output = text(&out);
    assert_ne!(
        out.status.code(),
        Some(124),
        "{test} on {ranks} ranks timed out (hang):\n{output}"
    );
    assert!(
        out.status.success(),
        "{test} on {ranks} ranks failed ({}):\n{output}",
        out.status
    );
    assert!(
        leak_report(&output).is_none(),
        "{test} on {ranks} ranks leaked PETSc memory:\n{output}"
    );
    let rank_maps = (0..ranks)
        .map(|r| {
            let text = std::fs::read_to_string(dir.join(r.to_string())).unwrap_or_default();
            text.lines()
                .map(|line| {
                    let v: Value = serde_json::from_str(line).expect("result lines are JSON");
                    (
                        v["key"].as_str().expect("key").to_string(),
                        v["value"].clone(),
                    )
                })
                .collect::<Map<String, Value>>()
        })
        .collect();
    Run {
        ranks: rank_maps,
        output,
    }
}

/// The first line of a `-malloc_dump` report of unfreed memory (`[ 0]48 bytes VecCreate() ...`).
fn leak_report(output: &str) -> Option<&str> {
    output.lines().find(|l| {
        let l = l.trim_start();
        l.starts_with('[')
            && l.split_once(']')
                .is_some_and(|(_, rest)| rest.trim_start().split(' ').nth(1) == Some("bytes"))
    })
}

fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol * scale, "{what}[{i}]: {x} vs {y}");
    }
}

// ---------------------------------------------------------------------------------------------
// Problems, built from the same triplets in the children (PETSc) and the parent (nalgebra)

/// Sparse matrix entries `(row, column, value)`; repeated positions add.
type Triplets = Vec<(usize, usize, f64)>;

/// A nonsymmetric sparse matrix with entries far from the diagonal (so across ranks).
fn nonsymmetric_entries(n: usize) -> Triplets {
    let mut t = Vec::new();
    for i in 0..n {
        t.push((i, i, 4.0 + 0.1 * i as f64));
        if i + 1 < n {
            t.push((i, i + 1, -1.0));
        }
        if i > 0 {
            t.push((i, i - 1, -1.5));
        }
        t.push((i, (7 * i + 3) % n, 0.5)); // may repeat an entry: it adds
    }
    t
}

/// The 1-D Laplacian `tridiag(-1, 2, -1)` shifted by `-shift` on the diagonal.
fn laplacian_entries(n: usize, shift: f64) -> Triplets {
    let mut t = Vec::new();
    for i in 0..n {
        t.push((i, i, 2.0 - shift));
        if i + 1 < n {
            t.push((i, i + 1, -1.0));
            t.push((i + 1, i, -1.0));
        }
    }
    t
}

/// The 1-D Laplacian with Neumann ends: singular, constants in its null space.
fn neumann_entries(n: usize) -> Triplets {
    let mut t = laplacian_entries(n, 0.0);
    t.push((0, 0, -1.0));
    t.push((n - 1, n - 1, -1.0));
    t
}

/// `rhs` projected orthogonal to the constants.
fn neumann_rhs(i: usize) -> f64 {
    let mean = (0..LINEAR_N).map(rhs).sum::<f64>() / LINEAR_N as f64;
    rhs(i) - mean
}

const SADDLE_U: usize = 20;
const SADDLE_P: usize = 4;

/// The saddle-point pencil `K = [[A, C^T], [C, 0]]`, `M = [[I, 0], [0, 0]]` (singular `M`):
/// `A` the 1-D Laplacian on the first `SADDLE_U` unknowns, `C` sums of blocks of 5 with weights.
fn saddle_entries() -> (Triplets, Triplets) {
    let mut k = laplacian_entries(SADDLE_U, 0.0);
    for p in 0..SADDLE_P {
        for j in 5 * p..5 * p + 5 {
            let w = 1.0 + j as f64 / 10.0;
            k.push((SADDLE_U + p, j, w));
            k.push((j, SADDLE_U + p, w));
        }
    }
    let m = (0..SADDLE_U).map(|i| (i, i, 1.0)).collect();
    (k, m)
}

fn dense(n: usize, t: &[(usize, usize, f64)]) -> DMatrix<f64> {
    let mut a = DMatrix::zeros(n, n);
    for &(i, j, v) in t {
        a[(i, j)] += v;
    }
    a
}

/// A PETSc matrix from triplets: rows split by PETSc's rule, exact preallocation from the
/// pattern; each rank adds every `size`-th triplet (many to other ranks' rows, through the stash)
/// by `add_block`, the element-loop entry point.
fn petsc_matrix(petsc: &Petsc, n: usize, t: &[(usize, usize, f64)]) -> petsc::Result<Matrix> {
    let local = petsc.split_ownership(n);
    let rows = local_range(petsc, local);
    let pattern: Vec<Vec<Int>> = rows
        .clone()
        .map(|i| t.iter().filter(|e| e.0 == i).map(|e| e.1 as Int).collect())
        .collect();
    let mut a = Matrix::from_pattern(petsc, local, local, &pattern)?;
    let (rank, size) = (petsc.rank() as usize, petsc.size() as usize);
    for &(i, j, v) in t.iter().skip(rank).step_by(size) {
        a.add_block(&[i], &[j], &[v]);
    }
    a.assemble()?;
    Ok(a)
}

/// `values[i]` at global `i`, for this rank's rows of `v`.
fn fill(v: &mut Vector, values: impl Fn(usize) -> f64) -> petsc::Result<()> {
    let start = v.ownership_range()?.start;
    v.write(|s| {
        s.iter_mut()
            .enumerate()
            .for_each(|(i, x)| *x = values(start + i))
    })
}

// ---------------------------------------------------------------------------------------------
// Linear solves

const LINEAR_N: usize = 37;
const DIRICHLET: [(usize, f64); 3] = [(0, 1.0), (10, -2.0), (36, 0.5)];

fn rhs(i: usize) -> f64 {
    (i as f64 + 1.0).sin()
}

fn linear_child(petsc: &Petsc) -> petsc::Result<()> {
    let a = petsc_matrix(petsc, LINEAR_N, &nonsymmetric_entries(LINEAR_N))?;
    let r = a.ownership_range()?;
    report(petsc, "rows", json!([r.start, r.end]));
    let (mut x, mut b) = a.create_vectors()?;
    fill(&mut b, rhs)?;

    let mut lu = LinearSolver::direct(&a, Factor::Lu)?;
    lu.solve(&b, &mut x)?;
    report(petsc, "x_lu", json!(x.to_vec_all()?));
    // Several right-hand sides in one blocked solve (b, 2 b and e_0): the same solutions.
    let mut b2 = b.duplicate()?;
    b2.copy_from(&b)?;
    b2.scale(2.0)?;
    let mut e0 = b.duplicate()?;
    fill(&mut e0, |i| if i == 0 { 1.0 } else { 0.0 })?;
    let mut xs = vec![x.duplicate()?, x.duplicate()?, x.duplicate()?];
    lu.solve_many(&[&b, &b2, &e0], &mut xs)?;
    report(
        petsc,
        "x_lu_many",
        json!(xs
            .iter()
            .map(|x| x.to_vec_all())
            .collect::<petsc::Result<Vec<_>>>()?),
    );

    let mut gmres = LinearSolver::new(&a)?;
    gmres.set_ksp_type("gmres")?;
    gmres.set_pc_type("jacobi")?;
    gmres.set_tolerances(1e-12, 1e-14, 500)?;
    x.set(0.0)?;
    let it = gmres.solve(&b, &mut x)?;
    report(petsc, "x_gmres", json!(x.to_vec_all()?));
    report(petsc, "gmres_iterations", json!(it.iterations));
    gmres.set_tolerances(1e-12, 1e-14, 2)?;
    x.set(0.0)?;
    report(
        petsc,
        "gmres_capped",
        json!(format!("{:?}", gmres.solve(&b, &mut x))),
    );

    // Symmetric Dirichlet conditions on an SPD matrix, solved by CG.
    let mut k = petsc_matrix(petsc, LINEAR_N, &laplacian_entries(LINEAR_N, 0.0))?;
    let (mut u, mut f) = k.create_vectors()?;
    f.set(1.0)?;
    let rows: Vec<Int> = if petsc.rank() == 0 {
        DIRICHLET.iter().map(|d| d.0 as Int).collect()
    } else {
        vec![]
    };
    if petsc.rank() == 0 {
        u.set_values(&rows, &DIRICHLET.map(|d| d.1))?;
    }
    u.assemble()?;
    k.zero_rows_columns(&rows, 1.0, Some((&u, &mut f)))?;
    let mut cg = LinearSolver::new(&k)?;
    cg.set_ksp_type("cg")?;
    cg.set_pc_type("jacobi")?;
    cg.set_tolerances(1e-12, 1e-14, 500)?;
    cg.solve(&f, &mut u)?;
    report(petsc, "x_dirichlet", json!(u.to_vec_all()?));

    // A singular (Neumann) Laplacian with its constant null space, solved by CG; the right-hand
    // side is inconsistent, and only the null space (symmetric matrix: also the transpose's)
    // makes PETSc project it onto the range.
    let mut neumann = petsc_matrix(petsc, LINEAR_N, &neumann_entries(LINEAR_N))?;
    neumann.set_symmetric(true)?;
    neumann.set_nullspace(true, &[])?;
    let (mut y, mut c) = neumann.create_vectors()?;
    fill(&mut c, rhs)?;
    let mut cg = LinearSolver::new(&neumann)?;
    cg.set_ksp_type("cg")?;
    cg.set_pc_type("jacobi")?;
    cg.set_tolerances(1e-12, 1e-14, 500)?;
    cg.solve(&c, &mut y)?;
    report(petsc, "x_neumann", json!(y.to_vec_all()?));
    // The singular matrix without its null space: MUMPS LU does not fail (a hazard at a
    // bifurcation, where the tangent is singular), but the inertia sees the zero pivot.
    let singular = petsc_matrix(petsc, LINEAR_N, &neumann_entries(LINEAR_N))?;
    let mut lu = LinearSolver::direct(&singular, Factor::Lu)?;
    report(petsc, "singular_lu", json!(lu.solve(&c, &mut y).is_ok()));
    report(
        petsc,
        "singular_x_max",
        json!(y.to_vec_all()?.iter().fold(0.0f64, |m, v| m.max(v.abs()))),
    );
    let mut chol = LinearSolver::direct(&singular, Factor::Cholesky)?;
    chol.enable_inertia();
    let i = chol.inertia()?;
    report(
        petsc,
        "singular_inertia",
        json!([i.negative, i.zero, i.positive]),
    );

    // More entries in a row than preallocated is an error from PETSc, with its own message.
    let mut small = Matrix::new(petsc, 2, 2, &[1, 1], &[0, 0])?;
    let start = small.ownership_range()?.start as Int;
    let err = small
        .add_values(&[start], &[start, start + 1], &[1.0, 1.0])
        .expect_err("outside the pattern");
    report(petsc, "pattern_error", json!(err.to_string()));
    // The same through add_block: kept, then reported by assemble on every rank.
    let mut small = Matrix::new(petsc, 2, 2, &[1, 1], &[0, 0])?;
    if petsc.rank() == 0 {
        small.add_block(&[0], &[0, 1], &[1.0, 1.0]);
    }
    report(
        petsc,
        "deferred_error",
        json!(small.assemble().map_err(|e| e.to_string()).err()),
    );
    small.assemble()?; // the error was reported once; the matrix is usable

    // Objects on a communicator from rsmpi (here a duplicate of the world), used last.
    let dup = petsc.on(petsc.comm().duplicate());
    let mut v = Vector::new(&dup, 3)?;
    v.set(2.0)?;
    report(petsc, "dup_norm2", json!(v.dot(&v)?));
    report(petsc, "rank_sum", json!(dup.sum(dup.rank() as f64 + 1.0)));
    report(petsc, "rank_max", json!(dup.max(dup.rank() as f64)));
    drop(v);
    Ok(())
}

#[test]
fn linear_solves_match_dense_on_1_and_2_ranks() {
    if child(linear_child) {
        return;
    }
    let n = LINEAR_N;
    let a = dense(n, &nonsymmetric_entries(n));
    let b = DVector::from_fn(n, |i, _| rhs(i));
    let x_ref = a.clone().lu().solve(&b).expect("nonsingular");

    // Dirichlet reference: known values moved to the right-hand side, the rest solved densely.
    let k = dense(n, &laplacian_entries(n, 0.0));
    let fixed: Vec<usize> = DIRICHLET.iter().map(|d| d.0).collect();
    let free: Vec<usize> = (0..n).filter(|i| !fixed.contains(i)).collect();
    let mut g = DVector::zeros(n);
    DIRICHLET.iter().for_each(|&(i, v)| g[i] = v);
    let rhs_free = DVector::from_fn(free.len(), |a, _| {
        1.0 - (0..n).map(|j| k[(free[a], j)] * g[j]).sum::<f64>()
    });
    let k_free = DMatrix::from_fn(free.len(), free.len(), |a, c| k[(free[a], free[c])]);
    let u_free = k_free.cholesky().expect("SPD").solve(&rhs_free);
    let mut u_ref = g.clone();
    free.iter()
        .enumerate()
        .for_each(|(a, &i)| u_ref[i] = u_free[a]);

    // Neumann reference: the zero-mean solution, from L + 1 1^T / n (b is orthogonal to 1).
    let l = dense(n, &neumann_entries(n)).add_scalar(1.0 / n as f64);
    let y_ref = l
        .lu()
        .solve(&DVector::from_fn(n, |i, _| neumann_rhs(i)))
        .expect("nonsingular");

    for ranks in [1, 2] {
        let run = mpirun("linear_solves_match_dense_on_1_and_2_ranks", ranks, "");
        for r in 0..ranks {
            let many = run
                .get(r, "x_lu_many")
                .as_array()
                .expect("three solutions")
                .clone();
            let col = |j: usize| -> Vec<f64> {
                many[j]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect()
            };
            let a_inv_e0 = a
                .clone()
                .lu()
                .solve(&DVector::from_fn(n, |i, _| if i == 0 { 1.0 } else { 0.0 }))
                .expect("nonsingular");
            assert_close(&col(0), x_ref.as_slice(), 1e-12, "solve_many: b");
            assert_close(&col(1), (2.0 * &x_ref).as_slice(), 1e-12, "solve_many: 2 b");
            assert_close(&col(2), a_inv_e0.as_slice(), 1e-12, "solve_many: e_0");
            assert_close(
                &run.vec(r, "x_lu"),
                x_ref.as_slice(),
                1e-12,
                "MUMPS LU vs nalgebra LU",
            );
            assert_close(
                &run.vec(r, "x_gmres"),
                x_ref.as_slice(),
                1e-9,
                "GMRES vs nalgebra LU",
            );
            assert_close(
                &run.vec(r, "x_dirichlet"),
                u_ref.as_slice(),
                1e-9,
                "CG with MatZeroRowsColumns vs dense",
            );
            assert!(run.get(r, "gmres_iterations").as_u64().unwrap() > 1);
            assert_eq!(
                run.get(r, "singular_lu"),
                &json!(true),
                "preonly LU reports success"
            );
            assert!(
                run.get(r, "singular_x_max").as_f64().unwrap() > 1e8,
                "and returns a meaningless x"
            );
            assert_eq!(
                run.get(r, "singular_inertia"),
                &json!([0, 1, n - 1]),
                "null pivot (ICNTL(24))"
            );
            let capped = run.get(r, "gmres_capped").as_str().unwrap();
            assert_eq!(
                capped,
                r#"Err(NotConverged { solver: "KSP", reason: "DIVERGED_ITS", iterations: 2 })"#
            );
            let y = run.vec(r, "x_neumann");
            let mean = y.iter().sum::<f64>() / n as f64;
            let y0: Vec<f64> = y.iter().map(|v| v - mean).collect();
            assert_close(
                &y0,
                y_ref.as_slice(),
                1e-8,
                "CG with a constant null space vs dense",
            );
            assert_eq!(
                run.get(r, "dup_norm2"),
                &json!(12.0 * ranks as f64),
                "a vector of 3 twos per rank"
            );
            assert_eq!(
                run.get(r, "rank_sum"),
                &json!((ranks * (ranks + 1) / 2) as f64)
            );
            assert_eq!(run.get(r, "rank_max"), &json!((ranks - 1) as f64));
            let err = run.get(r, "pattern_error").as_str().unwrap();
            assert!(
                err.starts_with("PETSc error 63: Argument out of range"),
                "{err}"
            );
            assert!(
                err.contains("caused a malloc") && err.contains("MatSetValues"),
                "PETSc's own text and traceback: {err}"
            );
            let deferred = run
                .get(r, "deferred_error")
                .as_str()
                .unwrap_or_else(|| panic!("no error on rank {r}"));
            let expected = if r == 0 {
                "PETSc error 63: Argument out of range"
            } else {
                "PETSc bridge: rank 0 failed: PETSc error 63"
            };
            assert!(deferred.starts_with(expected), "rank {r}: {deferred}");
        }
        if ranks == 2 {
            let (r0, r1) = (run.vec(0, "rows"), run.vec(1, "rows"));
            assert_eq!(
                (r0[0], r0[1], r1[0], r1[1]),
                (0.0, 19.0, 19.0, 37.0),
                "rows split by PETSc's rule"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Bratu through SNES

const BRATU_M: usize = 12;
const BRATU_LAMBDA: f64 = 6.0;

/// Grid neighbours of unknown `k` on the `m x m` interior grid (5-point stencil).
fn neighbours(m: usize, k: usize) -> Vec<usize> {
    let (i, j) = (k / m, k % m);
    let mut v = Vec::new();
    if i > 0 {
        v.push(k - m);
    }
    if i + 1 < m {
        v.push(k + m);
    }
    if j > 0 {
        v.push(k - 1);
    }
    if j + 1 < m {
        v.push(k + 1);
    }
    v
}

/// The Bratu residual `-Δu - λ e^u` at unknown `k`, reading neighbours through `u(k)`.
fn bratu_residual(m: usize, k: usize, u: impl Fn(usize) -> f64) -> f64 {
    let h2 = 1.0 / ((m + 1) as f64).powi(2);
    (4.0 * u(k) - neighbours(m, k).into_iter().map(&u).sum::<f64>()) / h2
        - BRATU_LAMBDA * u(k).exp()
}

/// A planned failure: on `rank`, the `countdown`-th next evaluation of the residual (or of the
/// Jacobian) fails, by `panic`king or returning `Err`.
#[derive(Clone, Copy)]
struct Failure {
    rank: i32,
    countdown: usize,
    panic: bool,
    jacobian: bool,
}

/// Whether this evaluation (`jacobian` or residual, on `rank`) is the planned failure; counts down.
fn fails_now(fail: &Cell<Option<Failure>>, rank: i32, jacobian: bool) -> Option<Failure> {
    let f = fail
        .get()
        .filter(|f| f.rank == rank && f.jacobian == jacobian)?;
    if f.countdown > 1 {
        fail.set(Some(Failure {
            countdown: f.countdown - 1,
            ..f
        }));
        return None;
    }
    fail.set(None);
    Some(f)
}

/// A Newton solver for Bratu on this rank's rows, with ghost values gathered by a `Scatter`.
fn bratu<'a>(petsc: &Petsc, fail: &'a Cell<Option<Failure>>) -> petsc::Result<(Snes<'a>, Vector)> {
    let m = BRATU_M;
    let n = m * m;
    let local = petsc.split_ownership(n);
    let rows = local_range(petsc, local);
    let pattern: Vec<Vec<Int>> = rows
        .clone()
        .map(|k| {
            std::iter::once(k)
                .chain(neighbours(m, k))
                .map(|c| c as Int)
                .collect()
        })
        .collect();
    let jac = Matrix::from_pattern(petsc, local, local, &pattern)?;
    let (x, _) = jac.create_vectors()?;
    let mut ghosts: Vec<Int> = pattern.concat();
    ghosts.sort_unstable();
    ghosts.dedup();
    let mut scatter_f = Scatter::new(&x, &ghosts)?;
    let mut scatter_j = Scatter::new(&x, &ghosts)?;
    let at =
        |g: &[Int], u: &[f64], k: usize| u[g.binary_search(&(k as Int)).expect("ghost gathered")];
    let (ghosts_f, ghosts_j, rows_f, rows_j) = (ghosts.clone(), ghosts, rows.clone(), rows);
    let rank = petsc.rank();
    let residual = move |x: &Vector, f: &mut Vector| -> CallbackResult {
        let u = scatter_f.gather(x)?; // collective: before any failure
        if let Some(planned) = fails_now(fail, rank, false) {
            if planned.panic {
                panic!("Bratu residual panics");
            }
            return Err("Bratu residual refuses".into());
        }
        f.write(|fl| {
            for (l, k) in rows_f.clone().enumerate() {
                fl[l] = bratu_residual(m, k, |c| at(&ghosts_f, &u, c));
            }
        })?;
        Ok(())
    };
    let jacobian = move |x: &Vector, j: &mut Matrix| -> CallbackResult {
        let u = scatter_j.gather(x)?;
        if fails_now(fail, rank, true).is_some() {
            return Err("Bratu Jacobian refuses".into());
        }
        let h2 = 1.0 / ((m + 1) as f64).powi(2);
        for k in rows_j.clone() {
            let nb = neighbours(m, k);
            let cols: Vec<Int> = std::iter::once(k)
                .chain(nb.iter().copied())
                .map(|c| c as Int)
                .collect();
            let mut vals = vec![-1.0 / h2; cols.len()];
            vals[0] = 4.0 / h2 - BRATU_LAMBDA * at(&ghosts_j, &u, k).exp();
            j.set_values(&[k as Int], &cols, &vals)?;
        }
        Ok(())
    };
    let mut snes = Snes::new(&x, jac, residual, jacobian)?;
    snes.use_direct_solver(Factor::Lu)?;
    snes.set_tolerances(1e-12, 1e-50, 0.0, 20)?;
    Ok((snes, x))
}

fn bratu_child(petsc: &Petsc) -> petsc::Result<()> {
    let no_failure = Cell::new(None);
    let (mut snes, mut x) = bratu(petsc, &no_failure)?;
    let rep = snes.solve(&mut x)?;
    report(petsc, "norms", json!(rep.residual_norms));
    report(petsc, "iterations", json!(rep.iterations));
    report(petsc, "u", json!(x.to_vec_all()?));
    // The last Jacobian (near the lower-branch solution, below the fold) is positive definite.
    let mut chol = LinearSolver::direct(snes.jacobian(), Factor::Cholesky)?;
    chol.enable_inertia();
    let i = chol.inertia()?;
    report(
        petsc,
        "jacobian_inertia",
        json!([i.negative, i.zero, i.positive]),
    );
    drop(chol);
    snes.set_tolerances(1e-12, 1e-50, 0.0, 2)?;
    x.set(0.0)?;
    report(petsc, "capped", json!(format!("{:?}", snes.solve(&mut x))));
    Ok(())
}

#[test]
fn bratu_snes_converges_quadratically_on_1_and_2_ranks() {
    if child(bratu_child) {
        return;
    }
    let m = BRATU_M;
    let mut solutions = Vec::new();
    for ranks in [1, 2] {
        let run = mpirun(
            "bratu_snes_converges_quadratically_on_1_and_2_ranks",
            ranks,
            "-snes_monitor",
        );
        assert!(
            run.output.contains("5 SNES Function norm"),
            "-snes_monitor reaches the SNES:\n{}",
            run.output
        );
        for r in 0..ranks {
            assert_eq!(run.get(r, "jacobian_inertia"), &json!([0, 0, m * m]));
            let capped = run.get(r, "capped").as_str().unwrap();
            assert_eq!(
                capped,
                r#"Err(NotConverged { solver: "SNES", reason: "DIVERGED_MAX_IT", iterations: 2 })"#
            );
            let norms = run.vec(r, "norms");
            let u = run.vec(r, "u");
            assert_eq!(
                norms.len(),
                run.get(r, "iterations").as_u64().unwrap() as usize + 1
            );
            assert!(
                norms.len() <= 8,
                "Newton took {} steps: {norms:?}",
                norms.len() - 1
            );
            let last = norms[norms.len() - 1];
            assert!(last < 1e-12 * norms[0], "not converged: {norms:?}");
            // Quadratic: once in the asymptotic range, ||F_{k+1}|| <= C ||F_k||^2.
            let asymptotic: Vec<f64> = norms
                .windows(2)
                .filter(|w| w[0] < 1e-1 * norms[0] && w[1] > 1e-14 * norms[0])
                .map(|w| w[1] / (w[0] * w[0]))
                .collect();
            assert!(!asymptotic.is_empty(), "no asymptotic steps in {norms:?}");
            assert!(
                asymptotic.iter().all(|&q| q < 1.0),
                "ratios ||F_k+1||/||F_k||^2 = {asymptotic:?} ({norms:?})"
            );
            // Linear convergence would leave ||F_k+1||/||F_k|| near a constant; quadratic drives it to 0.
            let ratios: Vec<f64> = norms.windows(2).map(|w| w[1] / w[0]).collect();
            assert!(
                ratios[ratios.len() - 1] < 1e-3 * ratios[0].min(1.0),
                "ratios {ratios:?}"
            );
            // The solution solves the discrete Bratu problem, checked here independently.
            let f_max = (0..m * m)
                .map(|k| bratu_residual(m, k, |c| u[c]).abs())
                .fold(0.0, f64::max);
            assert!(f_max < 1e-8, "dense residual {f_max}");
            assert!(
                u.iter().all(|&v| v > 0.0) && u.iter().cloned().fold(0.0, f64::max) < 2.0,
                "lower branch"
            );
            solutions.push(u);
        }
    }
    for u in &solutions[1..] {
        assert_close(u, &solutions[0], 1e-10, "Bratu on 2 ranks vs 1 rank");
    }
}

// ---------------------------------------------------------------------------------------------
// Callback errors

fn error_child(petsc: &Petsc) -> petsc::Result<()> {
    let last = petsc.size() - 1;
    let fail = Cell::new(Some(Failure {
        rank: last,
        countdown: 3,
        panic: false,
        jacobian: false,
    }));
    let (mut snes, mut x) = bratu(petsc, &fail)?;
    let outcome = |r: petsc::Result<petsc::SnesReport>| match r {
        Err(Error::Callback { rank, message }) => json!({"rank": rank, "message": message}),
        other => json!({"unexpected": format!("{other:?}")}),
    };
    report(petsc, "err", outcome(snes.solve(&mut x)));
    fail.set(Some(Failure {
        rank: 0,
        countdown: 2,
        panic: true,
        jacobian: false,
    }));
    x.set(0.0)?;
    report(petsc, "panic", outcome(snes.solve(&mut x)));
    fail.set(Some(Failure {
        rank: last,
        countdown: 2,
        panic: false,
        jacobian: true,
    }));
    x.set(0.0)?;
    report(petsc, "jacobian", outcome(snes.solve(&mut x)));
    // The same solver still works afterwards.
    fail.set(None);
    x.set(0.0)?;
    let rep = snes.solve(&mut x)?;
    report(petsc, "after", json!(rep.iterations));
    Ok(())
}

#[test]
fn snes_callback_error_returns_on_every_rank() {
    if child(error_child) {
        return;
    }
    for ranks in [1, 2, 3] {
        let run = mpirun("snes_callback_error_returns_on_every_rank", ranks, "");
        for r in 0..ranks {
            let err = run.get(r, "err");
            assert_eq!(
                err["rank"],
                json!(ranks - 1),
                "the failing rank, seen on rank {r}: {err}"
            );
            assert_eq!(
                err["message"],
                json!("Bratu residual refuses"),
                "on rank {r}"
            );
            let panic = run.get(r, "panic");
            assert_eq!(
                panic,
                &json!({"rank": 0, "message": "panic: Bratu residual panics"}),
                "on rank {r}"
            );
            let jac = run.get(r, "jacobian");
            assert_eq!(
                jac,
                &json!({"rank": ranks - 1, "message": "Bratu Jacobian refuses"}),
                "on rank {r}"
            );
            assert!(run.get(r, "after").as_u64().unwrap() > 0);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Eigenvalues and inertia

const SADDLE_TARGET: f64 = 1.0;
const SADDLE_NEV: usize = 4;

fn eigen_child(petsc: &Petsc) -> petsc::Result<()> {
    let n = SADDLE_U + SADDLE_P;
    let (kt, mt) = saddle_entries();
    let mut k = petsc_matrix(petsc, n, &kt)?;
    let mut m = petsc_matrix(petsc, n, &mt)?;
    k.set_symmetric(true)?;
    m.set_symmetric(true)?;
    let mut eps = Eigensolver::new(&k, Some(&m))?;
    eps.set_problem_type(ProblemType::GeneralizedHermitian)?;
    eps.set_dimensions(SADDLE_NEV)?;
    eps.set_tolerances(1e-12, 1000)?;
    eps.shift_and_invert(SADDLE_TARGET, Factor::Lu)?;
    let (mut start, _) = k.create_vectors()?;
    fill(&mut start, |i| {
        if i < SADDLE_U {
            1.0 + (i % 3) as f64
        } else {
            0.0
        }
    })?;
    eps.set_initial_space(&[&start])?;
    let nconv = eps.solve()?;
    report(petsc, "nconv", json!(nconv));
    let (mut v, _) = k.create_vectors()?;
    let mut values = Vec::new();
    for i in 0..nconv.min(SADDLE_NEV) {
        let e = eps.eigenpair(i, &mut v)?;
        values.push(e.re);
        report(petsc, &format!("vector{i}"), json!(v.to_vec_all()?));
        report(petsc, &format!("error{i}"), json!(e.relative_error));
    }
    report(petsc, "values", json!(values));

    // New values in the same matrices: the next solve sees them.
    k.scale(2.0)?;
    eps.solve()?;
    let doubled = (0..SADDLE_NEV)
        .map(|i| eps.eigenvalue(i).map(|e| e.re))
        .collect::<petsc::Result<Vec<f64>>>()?;
    report(petsc, "doubled", json!(doubled));
    Ok(())
}

/// The finite eigenvalues of the saddle pencil: those of `A` on `ker C`, from `P A P` with the
/// orthogonal projector `P` onto `ker C` (its `SADDLE_P` zero eigenvalues dropped).
fn saddle_reference() -> (DMatrix<f64>, DMatrix<f64>, Vec<f64>) {
    let n = SADDLE_U + SADDLE_P;
    let (kt, mt) = saddle_entries();
    let (k, m) = (dense(n, &kt), dense(n, &mt));
    let a = k.view((0, 0), (SADDLE_U, SADDLE_U)).into_owned();
    let c = k.view((SADDLE_U, 0), (SADDLE_P, SADDLE_U)).into_owned();
    let p = DMatrix::identity(SADDLE_U, SADDLE_U)
        - c.transpose() * (&c * c.transpose()).try_inverse().expect("C full rank") * &c;
    let pap = &p * a * &p;
    let mut finite: Vec<f64> = pap
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .filter(|l| l.abs() > 1e-8)
        .collect();
    assert_eq!(finite.len(), SADDLE_U - SADDLE_P);
    finite.sort_by(|x, y| {
        (x - SADDLE_TARGET)
            .abs()
            .total_cmp(&(y - SADDLE_TARGET).abs())
    });
    (k, m, finite)
}

#[test]
fn saddle_point_eigenproblem_with_singular_b_matches_dense_on_1_and_2_ranks() {
    if child(eigen_child) {
        return;
    }
    let (k, m, finite) = saddle_reference();
    let mut first: Option<Vec<f64>> = None;
    for ranks in [1, 2] {
        let run = mpirun(
            "saddle_point_eigenproblem_with_singular_b_matches_dense_on_1_and_2_ranks",
            ranks,
            "-eps_view",
        );
        assert!(
            run.output.contains("type: sinvert")
                && run
                    .output
                    .contains("generalized symmetric eigenvalue problem")
        );
        for r in 0..ranks {
            assert!(run.get(r, "nconv").as_u64().unwrap() as usize >= SADDLE_NEV);
            let values = run.vec(r, "values");
            assert_close(
                &values,
                &finite[..SADDLE_NEV],
                1e-9,
                "eigenvalues nearest the target vs dense",
            );
            for (i, &lambda) in values.iter().enumerate() {
                let x = DVector::from_vec(run.vec(r, &format!("vector{i}")));
                let res = (&k * &x - lambda * (&m * &x)).norm() / x.norm();
                assert!(res < 1e-8, "eigenpair {i}: ||K x - λ M x|| / ||x|| = {res}");
                assert!(
                    x.rows(0, SADDLE_U).norm() > 0.5 * x.norm(),
                    "eigenvector {i} lives mostly in u"
                );
                assert!(run.get(r, &format!("error{i}")).as_f64().unwrap() < 1e-8);
            }
            let mut doubled: Vec<f64> = finite.iter().map(|l| 2.0 * l).collect();
            doubled.sort_by(|x, y| {
                (x - SADDLE_TARGET)
                    .abs()
                    .total_cmp(&(y - SADDLE_TARGET).abs())
            });
            assert_close(
                &run.vec(r, "doubled"),
                &doubled[..SADDLE_NEV],
                1e-9,
                "after scaling K by 2",
            );
            match &first {
                None => first = Some(values),
                Some(v) => assert_close(&values, v, 1e-10, "2 ranks vs 1 rank"),
            }
        }
    }
}

const INERTIA_N: usize = 30;

const INERTIA_SHIFTS: [f64; 4] = [1.3, 0.05, 2.9, 3.99];

fn inertia_child(petsc: &Petsc) -> petsc::Result<()> {
    // One factorisation object, refactored as the shift moves (a threshold search's loop).
    let mut a = petsc_matrix(
        petsc,
        INERTIA_N,
        &laplacian_entries(INERTIA_N, INERTIA_SHIFTS[0]),
    )?;
    a.set_symmetric(true)?;
    let mut chol = LinearSolver::direct(&a, Factor::Cholesky)?;
    chol.enable_inertia();
    let rows = a.ownership_range()?;
    let mut counts = Vec::new();
    for (s, &shift) in INERTIA_SHIFTS.iter().enumerate() {
        if s > 0 {
            for i in rows.clone() {
                a.add_values(&[i as Int], &[i as Int], &[INERTIA_SHIFTS[s - 1] - shift])?;
            }
            a.assemble()?;
        }
        let i = chol.inertia()?;
        counts.push(json!([i.negative, i.zero, i.positive]));
    }
    report(petsc, "laplacian", json!(counts));

    let (kt, mt) = saddle_entries();
    let shifted: Vec<_> = kt
        .into_iter()
        .chain(mt.into_iter().map(|(i, j, v)| (i, j, -SADDLE_TARGET * v)))
        .collect();
    let mut k = petsc_matrix(petsc, SADDLE_U + SADDLE_P, &shifted)?;
    k.set_symmetric(true)?;
    let mut chol = LinearSolver::direct(&k, Factor::Cholesky)?;
    chol.enable_inertia();
    let i = chol.inertia()?;
    report(petsc, "saddle", json!([i.negative, i.zero, i.positive]));
    Ok(())
}

/// (negative, zero, positive) eigenvalue counts of a dense symmetric matrix.
fn dense_inertia(a: DMatrix<f64>) -> Vec<f64> {
    let e = a.symmetric_eigen().eigenvalues;
    assert!(
        e.iter().all(|l| l.abs() > 1e-8),
        "test matrix must be nonsingular"
    );
    let neg = e.iter().filter(|&&l| l < 0.0).count();
    vec![neg as f64, 0.0, (e.len() - neg) as f64]
}

#[test]
fn mumps_inertia_counts_match_dense_eigenvalues_on_1_and_2_ranks() {
    if child(inertia_child) {
        return;
    }
    let lap: Vec<Vec<f64>> = INERTIA_SHIFTS
        .iter()
        .map(|&s| dense_inertia(dense(INERTIA_N, &laplacian_entries(INERTIA_N, s))))
        .collect();
    let (k, m, finite) = saddle_reference();
    let saddle = dense_inertia(k - SADDLE_TARGET * m);
    // Sylvester for the saddle pencil: the pressure block adds SADDLE_P negative eigenvalues to
    // those finite eigenvalues below the shift.
    assert_eq!(
        saddle[0] as usize,
        SADDLE_P + finite.iter().filter(|&&l| l < SADDLE_TARGET).count()
    );
    assert!(lap[0][0] > 5.0 && lap[0][2] > 5.0, "indefinite test matrix");
    assert_eq!(
        lap.iter().map(|c| c[0]).collect::<Vec<_>>(),
        [11.0, 2.0, 20.0, 30.0],
        "negative counts across shifts"
    );
    for ranks in [1, 2] {
        let run = mpirun(
            "mumps_inertia_counts_match_dense_eigenvalues_on_1_and_2_ranks",
            ranks,
            "",
        );
        for r in 0..ranks {
            let got: Vec<Vec<f64>> =
                serde_json::from_value(run.get(r, "laplacian").clone()).unwrap();
            assert_eq!(got, lap, "shifted Laplacians on {ranks} ranks");
            assert_eq!(
                run.vec(r, "saddle"),
                saddle,
                "shifted saddle point on {ranks} ranks"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The options database

fn options_child(petsc: &Petsc) -> petsc::Result<()> {
    let a = petsc_matrix(petsc, LINEAR_N, &nonsymmetric_entries(LINEAR_N))?;
    let (mut x, mut b) = a.create_vectors()?;
    fill(&mut b, rhs)?;
    // restube's default says direct LU; the command line says GMRES + Jacobi.
    let mut ksp = LinearSolver::direct(&a, Factor::Lu)?;
    let rep = ksp.solve(&b, &mut x)?;
    report(petsc, "iterations", json!(rep.iterations));
    report(petsc, "x", json!(x.to_vec_all()?));
    report(petsc, "has_log_view", json!(petsc.has_option("-log_view")?));
    Ok(())
}

#[test]
fn petsc_options_override_restube_defaults() {
    if child(options_child) {
        return;
    }
    let x_ref = dense(LINEAR_N, &nonsymmetric_entries(LINEAR_N))
        .lu()
        .solve(&DVector::from_fn(LINEAR_N, |i, _| rhs(i)))
        .unwrap();
    let plain = mpirun("petsc_options_override_restube_defaults", 2, "");
    assert_eq!(
        plain.get(0, "iterations"),
        &json!(1),
        "preonly LU by default"
    );
    assert_eq!(plain.get(0, "has_log_view"), &json!(false));
    let run = mpirun(
        "petsc_options_override_restube_defaults",
        2,
        "-ksp_type gmres -pc_type jacobi -ksp_rtol 1e-12 -ksp_view -log_view",
    );
    assert!(
        run.get(0, "iterations").as_u64().unwrap() > 1,
        "options did not reach the KSP"
    );
    assert_eq!(run.get(1, "has_log_view"), &json!(true));
    assert!(
        run.output.contains("type: gmres") && run.output.contains("type: jacobi"),
        "-ksp_view output:\n{}",
        run.output
    );
    assert!(
        run.output.contains("Performance Summary"),
        "-log_view output missing"
    );
    assert_close(
        &run.vec(0, "x"),
        x_ref.as_slice(),
        1e-9,
        "GMRES from options vs dense",
    );
}
