//! One Newton solve of the post-buckling problem, timed: the paper's imperfect tube (parabolic,
//! tensile, Ro/Ri = 2, outer face clamped, imperfection 0.0025 cos 8 Theta) at a given alpha from
//! u = 0, by PETSc SNES with MUMPS (restube's `buckle` corrector), on K ranks.
//!
//! ```text
//! mpirun -n K target/release/examples/newton_solve [MESH_N] [ALPHA] [mini|taylor-hood] [direct|iterative] [-- PETSc options]
//! ```
//! Prints one line (rank 0): unknowns, the linear solver, Newton iterations, linear (KSP)
//! iterations per Newton step, seconds of the solve (set-up apart), the seconds per iteration,
//! and the peak resident memory (VmHWM) summed over the ranks. The legacy-FEniCS comparison of the README uses MESH_N = 54
//! (about 2e5 unknowns with the Mini bubbles, 8.4e4 with them condensed).
use restube::continuation::{BranchProblem, Corrector, LinearSolverChoice, NewtonSettings, Shared};
use restube::distributed::memory::peak_rss_bytes;
use restube::fem::{ElementKind, Problem, ResidualStress};
use restube::mesh::{radial_imperfection, AnnulusMesh, BoundaryTag, Partition};
use restube::model::{Potential, Tube};
use restube::petsc::{options_after_dashdash, Petsc};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().take_while(|a| a != "--").collect();
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(54);
    let alpha: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2.0);
    let kind = match args.get(3).map(String::as_str) {
        Some("taylor-hood") => ElementKind::TaylorHood,
        _ => ElementKind::MiniCondensed,
    };
    let solver = match args.get(4).map(String::as_str) {
        Some("iterative") => LinearSolverChoice::Iterative,
        _ => LinearSolverChoice::Direct,
    };
    let petsc = Petsc::initialize(&options_after_dashdash(std::env::args())).expect("PETSc starts");
    let tube = Tube {
        r_inner: 1.0,
        r_outer: 2.0,
        mu: 1.0,
    };
    let material = ResidualStress {
        tube,
        potential: Potential::Parabolic,
        alpha,
    };
    let mesh = AnnulusMesh::new(&tube, n).build().expect("mesh");
    let mesh =
        radial_imperfection(&mesh, 8, 0.0025, tube.r_inner, tube.r_outer).expect("imperfection");
    let partition = Partition::angular(&mesh, petsc.size() as usize).expect("partition");
    let setup = Instant::now();
    let mut problem =
        Problem::new(mesh, kind, &material, partition, &[BoundaryTag::Outer]).expect("problem");
    if kind == ElementKind::TaylorHood {
        problem.set_penalty(10.0).expect("penalty");
    }
    let dofs = problem.num_dofs();
    let branch = BranchProblem::whole(&petsc, problem, material, false, alpha, BoundaryTag::Inner)
        .expect("branch problem");
    let shared = Shared::new(branch).expect("shared");
    let mut corrector = Corrector::new(
        &shared,
        NewtonSettings {
            solver,
            ..NewtonSettings::default()
        },
    )
    .expect("corrector");
    let zero = shared.problem.borrow().asm.vector().expect("vector");
    let setup = setup.elapsed().as_secs_f64();
    let start = Instant::now();
    let solved = corrector.natural(alpha, &zero).expect("Newton converges");
    let seconds = petsc.max(start.elapsed().as_secs_f64());
    let peak_mib = petsc.sum(peak_rss_bytes().unwrap_or(0) as f64) / (1024.0 * 1024.0);
    if petsc.rank() == 0 {
        println!(
            "{} {dofs} unknowns on {} rank(s), alpha = {alpha}, {}: {} Newton iterations ({:.1} linear each) in {seconds:.2} s ({:.2} s each; set-up {setup:.2} s), peak {peak_mib:.0} MiB",
            if kind == ElementKind::TaylorHood { "Taylor-Hood" } else { "Mini (condensed)" },
            petsc.size(),
            solver.name(),
            solved.iterations,
            solved.linear_iterations as f64 / solved.iterations.max(1) as f64,
            seconds / solved.iterations.max(1) as f64
        );
    }
}
