//! The iterative Newton path (`--solver iterative`: MINRES + the block preconditioner) against
//! MUMPS, on 1 and 2 MPI ranks.
//!
//! The case: the paper's imperfect tube (parabolic, tensile, Ro/Ri = 2, outer face clamped,
//! imperfection 0.0025 Ri cos 8 Theta on the free face), Taylor–Hood (penalty 10 mu), at
//! alpha = 0.8 alpha_c with alpha_c the Riccati threshold of m = 8 (clamped outer face): a
//! stable, non-trivial equilibrium reached by Newton from u = 0. Each test re-runs this binary
//! under `timeout mpirun -n N` with `RESTUBE_ITER_CHILD` set; the child solves by both paths
//! and writes the relative difference of the solutions and the iteration counts (rank 0). The
//! parent checks:
//! - the iterative solution equals MUMPS's to 1e-8 relative (1 and 2 ranks);
//! - the MINRES iterations per Newton step grow by less than 30 % when the mesh is refined
//!   twice in each direction (4x the dofs; the 1e6-dof point is in `scripts/bench-iterative`).
use restube::continuation::{BranchProblem, Corrector, LinearSolverChoice, NewtonSettings, Shared};
use restube::fem::{ElementKind, Problem, ResidualStress};
use restube::mesh::{radial_imperfection, AnnulusMesh, BoundaryTag, Partition};
use restube::model::{Potential, Tube};
use restube::petsc::Petsc;
use restube::stability::{critical_amplitude, Faces, Sign, StabilityProblem, ThresholdSettings};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::process::Command;

const CHILD: &str = "RESTUBE_ITER_CHILD";
const RESULTS: &str = "RESTUBE_ITER_RESULTS";

fn tube() -> Tube {
    Tube::with_ratio(2.0).unwrap()
}

/// 0.8 alpha_c, alpha_c the Riccati threshold of m = 8 with the outer face clamped.
fn alpha() -> f64 {
    let p = StabilityProblem::new(
        Potential::Parabolic,
        tube(),
        Sign::Tensile,
        Faces::Clamped,
        8,
    )
    .unwrap();
    let a = critical_amplitude(&p, &ThresholdSettings::default())
        .unwrap()
        .expect("a threshold");
    0.8 * a * p.sign.factor()
}

/// The Newton solve by `solver`: (solution, Newton iterations, linear iterations).
fn solve(
    petsc: &Petsc,
    n: usize,
    alpha: f64,
    solver: LinearSolverChoice,
) -> (restube::petsc::Vector, usize, usize, usize) {
    let tube = tube();
    let material = ResidualStress {
        tube,
        potential: Potential::Parabolic,
        alpha,
    };
    let mesh = AnnulusMesh::new(&tube, n).build().unwrap();
    let mesh = radial_imperfection(&mesh, 8, 0.0025, tube.r_inner, tube.r_outer).unwrap();
    let partition = Partition::angular(&mesh, petsc.size() as usize).unwrap();
    let mut problem = Problem::new(
        mesh,
        ElementKind::TaylorHood,
        &material,
        partition,
        &[BoundaryTag::Outer],
    )
    .unwrap();
    problem.set_penalty(10.0 * tube.mu).unwrap();
    let dofs = problem.num_dofs();
    let branch =
        BranchProblem::whole(petsc, problem, material, false, alpha, BoundaryTag::Inner).unwrap();
    let shared = Shared::new(branch).unwrap();
    let settings = NewtonSettings {
        solver,
        ..NewtonSettings::default()
    };
    let mut corrector = Corrector::new(&shared, settings).unwrap();
    let zero = shared.problem.borrow().asm.vector().unwrap();
    let solved = corrector.natural(alpha, &zero).expect("Newton converges");
    let (its, lin) = (solved.iterations, solved.linear_iterations);
    (solved.point.x, its, lin, dofs)
}

fn child_body(petsc: &Petsc, n: usize) -> Value {
    let alpha = alpha();
    let (direct, its_d, _, dofs) = solve(petsc, n, alpha, LinearSolverChoice::Direct);
    let (mut iterative, its_i, lin_i, _) = solve(petsc, n, alpha, LinearSolverChoice::Iterative);
    let norm = direct.norm().unwrap();
    iterative.axpy(-1.0, &direct).unwrap();
    let diff = iterative.norm().unwrap();
    json!({
        "dofs": dofs,
        "alpha": alpha,
        "norm": norm,
        "relative_difference": diff / norm,
        "newton_direct": its_d,
        "newton_iterative": its_i,
        "linear_per_newton": lin_i as f64 / its_i.max(1) as f64,
    })
}

/// In a child: run the case, write rank 0's JSON, return true. In the parent: false.
fn child() -> bool {
    let Some(n) = std::env::var_os(CHILD) else {
        return false;
    };
    let n: usize = n.to_str().unwrap().parse().unwrap();
    let petsc = Petsc::initialize(&[]).expect("PETSc initialises");
    let result = child_body(&petsc, n);
    if petsc.rank() == 0 {
        let path = PathBuf::from(std::env::var(RESULTS).expect("results file"));
        std::fs::write(path, result.to_string()).expect("result written");
    }
    true
}

/// Runs `test` of this binary with mesh `n` on `ranks` ranks and returns rank 0's result.
fn mpirun(test: &str, n: usize, ranks: usize) -> Value {
    let path = std::env::temp_dir().join(format!(
        "restube-iter-{}-{test}-{n}-{ranks}.json",
        std::process::id()
    ));
    let out = Command::new("timeout")
        .args(["-k", "10", "300", "mpirun", "-n", &ranks.to_string()])
        .arg("--oversubscribe")
        .arg(std::env::current_exe().expect("test binary"))
        .args([test, "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD, n.to_string())
        .env(RESULTS, &path)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("mpirun (openmpi-bin) and timeout (coreutils) run");
    let text = format!(
        "{}\n--- stderr ---\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_ne!(out.status.code(), Some(124), "{test} timed out:\n{text}");
    assert!(
        out.status.success(),
        "{test} failed ({}):\n{text}",
        out.status
    );
    let result = std::fs::read_to_string(&path).expect("the child's result");
    let _ = std::fs::remove_file(&path);
    serde_json::from_str(&result).unwrap()
}

fn f(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"))
}

#[test]
fn iterative_newton_equals_mumps_on_1_and_2_ranks() {
    if child() {
        return;
    }
    for ranks in [1, 2] {
        let r = mpirun("iterative_newton_equals_mumps_on_1_and_2_ranks", 5, ranks);
        eprintln!("{ranks} rank(s): {r}");
        // A non-trivial state (the imperfection's response), reached in several Newton steps.
        assert!(f(&r, "norm") > 1e-3, "{r}");
        assert!(f(&r, "newton_direct") >= 2.0, "{r}");
        assert!(f(&r, "relative_difference") < 1e-8, "{ranks} rank(s): {r}");
        assert!(f(&r, "linear_per_newton") > 1.0, "an iterative solve: {r}");
    }
}

#[test]
fn minres_iterations_grow_less_than_30_percent_under_refinement() {
    if child() {
        return;
    }
    let test = "minres_iterations_grow_less_than_30_percent_under_refinement";
    let coarse = mpirun(test, 5, 1);
    let fine = mpirun(test, 10, 1);
    eprintln!("coarse {coarse}\nfine {fine}");
    assert!(f(&fine, "dofs") > 3.5 * f(&coarse, "dofs"));
    let growth = f(&fine, "linear_per_newton") / f(&coarse, "linear_per_newton");
    assert!(
        growth < 1.3,
        "MINRES iterations per Newton step grew by {:.0} %: {coarse} -> {fine}",
        100.0 * (growth - 1.0)
    );
    assert!(f(&fine, "relative_difference") < 1e-8, "{fine}");
}
