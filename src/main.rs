//! The `restube` command line: a thin clap layer over `restube::cli`.

use clap::{Args, Parser, Subcommand, ValueEnum};
use restube::cli::{self, AppError, Overrides};
use restube::scene::Element;
use restube::stability::{Faces, Method, Sign};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

/// Wrinkling of residually stressed soft tubes.
///
/// restube computes when a tube carrying a residual stress tau (from a stress potential f(R),
/// tau_RR = f/R, tau_TT = f') loses stability, which wrinkle wavenumber m appears and on which
/// face, following Ciarletta, Destrade, Gower & Taffetani, "Morphology of residually-stressed
/// tubular tissues". alpha is the residual-stress amplitude (alpha > 0: tensile, the inner face
/// wrinkles; alpha < 0: compressive, the outer face wrinkles).
///
/// Examples:
///   restube threshold --potential parabolic --ratio 2 --sign tensile
///   restube threshold --potential logarithmic --ratio 2 --sign compressive --m 13 --format json
///   restube threshold --potential 'alpha*mu*R*(R-Ri)*(R-Ro)' --ratio 3 --faces clamped
///   restube sweep --potential exponential --ratios 1.1:4:60 --out out/exp
///   restube mode --potential parabolic --ratio 2 --out out/mode
///   restube run                      # the paper's tube, all potentials, both signs
///   mpirun -n 2 restube eigen --potential parabolic --ratio 2 --mesh-n 16 -- -eps_view
///   mpirun -n 2 restube buckle --potential parabolic --ratio 2 --mirror --mesh-n 16 --out out/buckle
#[derive(Parser, Debug)]
#[command(name = "restube", version, verbatim_doc_comment, after_help = cli::EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Critical alpha for each wavenumber m, and the critical (alpha, m) of the tube.
    Threshold {
        #[command(flatten)]
        problem: ProblemArgs,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// In-crate method: the impedance Riccati equation, or the compound-matrix or Chebyshev-collocation check.
        #[arg(long, value_enum, default_value_t = MethodArg::Riccati)]
        method: MethodArg,
    },
    /// Thresholds over a range of Ro/Ri: CSV, JSON and the paper's figures (PNG and SVG).
    Sweep {
        #[command(flatten)]
        problem: ProblemArgs,
        /// Ratios Ro/Ri as FIRST:LAST:COUNT (evenly spaced, inclusive).
        #[arg(long, value_name = "FIRST:LAST:COUNT")]
        ratios: Option<String>,
        /// Output directory [default: out/sweep].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The incremental mode shape U(R), V(R) at the threshold (CSV, JSON, PNG/SVG of the tube).
    Mode {
        #[command(flatten)]
        problem: ProblemArgs,
        /// Output directory [default: out/mode].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// The finite-element threshold by SLEPc (lambda_min of the tangent crossing zero), beside
    /// the Riccati clamped-face value of the same m. Run under `mpirun -n K`; the face that does
    /// not wrinkle is clamped. PETSc/SLEPc options go after `--` and override restube's defaults
    /// (e.g. `-- -eps_view -st_pc_factor_mat_solver_type superlu_dist`).
    Eigen {
        #[command(flatten)]
        problem: ProblemArgs,
        #[command(flatten)]
        fe: FeArgs,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Write the critical eigenvector (HDF5 + XDMF) and a PNG of the deformed mesh here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// PETSc/SLEPc options (after `--`).
        #[arg(last = true, allow_hyphen_values = true)]
        petsc: Vec<String>,
    },
    /// Post-buckling: follow the wrinkled branch from the threshold through its fold to creases
    /// (finite elements, Newton by PETSc SNES, pseudo-arclength with the full bordered matrix),
    /// writing every completed step to <out>/buckle.h5 (+ .xdmf for ParaView, + .csv) and figures.
    /// Run under `mpirun -n K`; the face that does not wrinkle is clamped. `--start switch` leaves
    /// the bifurcation located as `restube eigen` does, along the reflection-symmetric critical
    /// mode; `--start imperfection` follows the paper's imperfect tube from small alpha.
    /// `--resume` goes on from the last completed step. `--accuracy TOL` without mesh flags
    /// chooses the mesh (Taylor-Hood, layers, grading, angular cells, mirror sector) for alpha
    /// where the branch reaches A = 0.01 Ri from data/convergence.toml's [buckle] calibration,
    /// reports the plan (text, JSON, HDF5 attributes) and checks the run against it (exit 1 on a
    /// miss). PETSc options go after `--` (e.g. `-- -snes_monitor -snes_linesearch_type bt`).
    ///
    /// Example: mpirun -n 2 restube buckle --potential parabolic --ratio 2 --sign tensile --mirror --mesh-n 16 --out out/buckle
    Buckle {
        #[command(flatten)]
        problem: ProblemArgs,
        #[command(flatten)]
        fe: FeArgs,
        #[command(flatten)]
        buckle: BuckleArgs,
        /// Output format of the final report.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Output directory [default: out/buckle].
        #[arg(long)]
        out: Option<PathBuf>,
        /// PETSc/SLEPc options (after `--`).
        #[arg(last = true, allow_hyphen_values = true)]
        petsc: Vec<String>,
    },
    /// The model restube would use for each computation of a scene, and why: the Riccati solver
    /// where the question is linear, and for the FE parts ([fe], [buckle]) the element, mesh,
    /// domain and solver settings, with the estimated error, wall time and memory (from the
    /// measured convergence rates and costs in data/convergence.toml). With `accuracy` in the
    /// scene (or --accuracy), the FE model is the cheapest one estimated to reach it; explicit
    /// mesh/element settings win. Nothing is solved except the Riccati scans that locate the
    /// critical modes.
    Plan {
        /// The scene file.
        scene: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// MPI ranks the FE estimates are for.
        #[arg(long, default_value_t = 1)]
        ranks: usize,
        /// Plan for this accuracy (overrides the scene's).
        #[arg(long, value_name = "TOL", allow_hyphen_values = true)]
        accuracy: Option<f64>,
    },
    /// Run a scene file (TOML; examples in scenes/, format in the README); with none, the default
    /// scene: the paper's tube Ro/Ri = 2, all three potentials, both signs — a summary table, mode
    /// figures and instability charts. A scene with a `[buckle]` table also runs `restube buckle`
    /// on `--ranks` MPI ranks and draws the paper's figs. 7-9 (energy ratio, amplitude, the
    /// morphological phase diagram) and the FE validation table from its runs.
    Run {
        /// The scene file.
        scene: Option<PathBuf>,
        /// Output directory [default: the scene's `out`, else out/].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run past the work limits (see `restube threshold --help`).
        #[arg(long)]
        force: bool,
        /// MPI ranks of the post-buckling runs of a scene with a `[buckle]` table (`restube run`
        /// starts `mpirun -n RANKS restube buckle` for them, then draws the paper's figs. 7-9)
        #[arg(long, default_value_t = 2)]
        ranks: usize,
    },
}

/// The problem, from flags and/or a scene file (flags override the file).
#[derive(Args, Debug, Clone)]
struct ProblemArgs {
    /// Read the inputs from a scene file (TOML); flags given too override it.
    #[arg(long, value_name = "FILE.toml")]
    scene: Option<PathBuf>,
    /// parabolic | logarithmic | exponential | an expression f(R), which must vanish at R = Ri
    /// and R = Ro, e.g. 'alpha*mu*R*(R-Ri)*(R-Ro)/Ri^2'. Grammar: numbers 2, 0.5, 1e-3;
    /// variables R, Ri, Ro, alpha, mu; constants pi, e; operators + - * / ^ and parentheses
    /// (^ before * and / before + and -; write -(R^2), not -R^2, and (a^b)^c, not a^b^c);
    /// functions sqrt exp ln log(=ln) log10 log2 sin cos tan asin acos atan sinh cosh tanh cbrt
    /// abs. f' and f'' are exact (forward-mode derivatives); abs(x) is not differentiable where
    /// x = 0, and restube warns if that happens inside the wall.
    #[arg(long, allow_hyphen_values = true, verbatim_doc_comment)]
    potential: Option<String>,
    /// Ro/Ri, with Ri = 1 (or the --r-inner/--r-outer given with it) [default: 2].
    #[arg(long, allow_hyphen_values = true)]
    ratio: Option<f64>,
    /// Inner radius Ri: with --r-outer, or with --ratio (alone it is refused as ambiguous).
    #[arg(long, allow_hyphen_values = true)]
    r_inner: Option<f64>,
    /// Outer radius Ro: with --r-inner, or with --ratio (alone it is refused as ambiguous).
    #[arg(long, allow_hyphen_values = true)]
    r_outer: Option<f64>,
    /// Shear modulus mu [default: 1].
    #[arg(long, allow_hyphen_values = true)]
    mu: Option<f64>,
    /// tensile: alpha > 0 (inner face wrinkles); compressive: alpha < 0 (outer face) [default: tensile].
    #[arg(long, value_enum)]
    sign: Option<SignArg>,
    /// free: both faces traction-free (the paper); clamped: the face that does not wrinkle is
    /// fixed (what an FE model with a clamped face computes) [default: free].
    #[arg(long, value_enum)]
    faces: Option<FacesArg>,
    /// One wavenumber (>= 2), instead of --m-min/--m-max. For `eigen`: the FE model is then the
    /// periodic sector 2 pi / m (which holds only m, 2m, ...).
    #[arg(long)]
    m: Option<u32>,
    /// Smallest wavenumber of the scan [default: 2].
    #[arg(long)]
    m_min: Option<u32>,
    /// Largest wavenumber of the scan [default: 40].
    #[arg(long)]
    m_max: Option<u32>,
    /// Search thresholds up to |alpha| = A; above it "no threshold" is reported [default: 1e4].
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    alpha_max: Option<f64>,
    /// Relative accuracy of alpha_c: trade speed for digits (1e-6 is ~3x faster than 1e-12)
    /// [default: 1e-10]. On `eigen`, without mesh flags, restube chooses the FE model (element,
    /// mesh, grading, sector) estimated to reach it, reports the plan and checks it; on `buckle`,
    /// the mesh for alpha where the branch reaches A = 0.01 Ri (the post-buckling calibration).
    #[arg(long, value_name = "TOL", allow_hyphen_values = true)]
    accuracy: Option<f64>,
    /// Run a request estimated above the work limits (10 minutes of computing, or 2e6 FE
    /// unknowns), which is otherwise refused before it starts.
    #[arg(long)]
    force: bool,
}

/// The finite-element model (flags override the scene's `[fe]`).
#[derive(Args, Debug, Clone)]
struct FeArgs {
    /// Radial layers of the structured annulus mesh [default: 12].
    #[arg(long, value_name = "N")]
    mesh_n: Option<usize>,
    /// Angular layers [default: square cells at the mid radius].
    #[arg(long, value_name = "N")]
    ntheta: Option<usize>,
    /// A Gmsh MSH 4.1 mesh (physical groups inner, outer) instead of the structured one.
    #[arg(long, value_name = "FILE.msh", conflicts_with = "mesh_n")]
    mesh: Option<PathBuf>,
    /// mini (P1+bubble/P1, bubble condensed) or taylor-hood (P2/P1) [default: mini].
    #[arg(long, value_enum)]
    element: Option<ElementArg>,
    /// Radial grading toward the wrinkling face: thickest over thinnest layer (>= 1).
    #[arg(long, value_name = "RATIO", allow_hyphen_values = true)]
    grading: Option<f64>,
    /// Mesh only the periodic sector 2 pi / K (modes m = K, 2K, ...; the search starts at m = K).
    #[arg(long, value_name = "K")]
    sector: Option<usize>,
    /// Mirror cuts (u . e_Theta = 0) instead of periodic ones; without --sector, the mirror
    /// sector of half a wavelength, pi / m, of the critical m (or --m): the cos mode alone.
    #[arg(long)]
    mirror: bool,
    /// Relative tolerance on the FE threshold [default: 1e-8].
    #[arg(long, value_name = "TOL", allow_hyphen_values = true)]
    alpha_rtol: Option<f64>,
    /// Taylor-Hood: the divergence penalty kappa/mu of kappa ∫ div u div v (0 disables) [default: 10].
    #[arg(long, value_name = "KAPPA", allow_hyphen_values = true)]
    penalty: Option<f64>,
    /// Also compute the spectrum at alpha_c (1 - EPS) and alpha_c (1 + EPS) (a sign check).
    #[arg(long, value_name = "EPS", allow_hyphen_values = true)]
    verify: Option<f64>,
    /// Build the whole FE problem on every rank (the earlier path, for comparisons) instead of
    /// each rank's part of the mesh plus a ghost layer.
    #[arg(long)]
    whole_problem: bool,
}

impl FeArgs {
    fn overrides(&self) -> cli::FeOverrides {
        cli::FeOverrides {
            element: self.element.map(|e| match e {
                ElementArg::Mini => Element::Mini,
                ElementArg::TaylorHood => Element::TaylorHood,
            }),
            mesh_n: self.mesh_n,
            ntheta: self.ntheta,
            mesh: self.mesh.clone(),
            grading: self.grading,
            sector: self.sector,
            mirror: self.mirror,
            alpha_rtol: self.alpha_rtol,
            verify: self.verify,
            penalty: self.penalty,
            whole: self.whole_problem,
        }
    }
}

/// The continuation (flags override the scene's `[buckle]`). `--alpha-max` stops the path once
/// |alpha| reaches it [default: 2 |alpha_c|].
#[derive(Args, Debug, Clone)]
struct BuckleArgs {
    /// How to reach the buckled branch: switch (from the bifurcation, along the critical mode) or
    /// imperfection (the paper's imperfect tube, from small alpha) [default: switch].
    #[arg(long, value_enum)]
    start: Option<StartArg>,
    /// The imperfection amplitude on the free face, in units of Ri [default: 0.0025].
    #[arg(long, value_name = "A", allow_hyphen_values = true)]
    imperfection: Option<f64>,
    /// Follow the path by pseudo-arclength, which passes folds (always so for --start switch;
    /// without it --start imperfection takes Newton steps in alpha and stops at a fold).
    #[arg(long)]
    arclength: bool,
    /// The most steps along the path [default: 200].
    #[arg(long, value_name = "N")]
    max_steps: Option<usize>,
    /// Go on from the last completed step of the run in --out.
    #[arg(long)]
    resume: bool,
    /// Newton in alpha (--start imperfection): the first alpha and the step [default: 0.1 |alpha_c|].
    #[arg(long, value_name = "D", allow_hyphen_values = true)]
    alpha_step: Option<f64>,
    /// The factor a step grows by after an easy Newton solve (1: constant steps) [default: 1.5].
    #[arg(long, value_name = "G")]
    step_growth: Option<f64>,
    /// Relative tolerance (in alpha) of located folds and bifurcations [default: 1e-8].
    #[arg(long, value_name = "TOL")]
    locate_rtol: Option<f64>,
    /// The first arclength step (RMS displacement / Ri and alpha) [default: 5e-4].
    #[arg(long, value_name = "DS", allow_hyphen_values = true)]
    ds: Option<f64>,
    /// The largest arclength step [default: 5e-2].
    #[arg(long, value_name = "DS", allow_hyphen_values = true)]
    ds_max: Option<f64>,
    /// The smallest arclength step before the run stops [default: 1e-6].
    #[arg(long, value_name = "DS", allow_hyphen_values = true)]
    ds_min: Option<f64>,
    /// Count eigenvalues below -SHIFT mu/Ri^2 as unstable [default: 0].
    #[arg(long, value_name = "SHIFT", allow_hyphen_values = true)]
    count_shift: Option<f64>,
    /// The linear solver of Newton in alpha: direct (MUMPS LDL^T) or iterative (MINRES with a
    /// block preconditioner, Taylor–Hood recommended; the options it sets: -ksp_type minres
    /// -ksp_rtol 1e-8 -pc_type fieldsplit -pc_fieldsplit_type additive
    /// -fieldsplit_u_ksp_type preonly -fieldsplit_u_pc_type gamg (with the rigid-body modes as its
    /// near-null space) -fieldsplit_p_ksp_type preonly -fieldsplit_p_pc_type jacobi, each
    /// overridable after --). The arclength corrector and
    /// the stability counts stay MUMPS [default: direct].
    #[arg(long, value_enum)]
    solver: Option<SolverArg>,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum SolverArg {
    Direct,
    Iterative,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum StartArg {
    Switch,
    Imperfection,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum ElementArg {
    Mini,
    TaylorHood,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
enum Format {
    Text,
    Json,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum SignArg {
    Tensile,
    Compressive,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum FacesArg {
    Free,
    Clamped,
}
#[derive(ValueEnum, Clone, Copy, Debug)]
enum MethodArg {
    Riccati,
    Compound,
    Collocation,
}

impl ProblemArgs {
    fn overrides(&self, ratios: Option<String>, out: Option<PathBuf>) -> Overrides {
        Overrides {
            scene: self.scene.clone(),
            potential: self.potential.clone(),
            ratio: self.ratio,
            r_inner: self.r_inner,
            r_outer: self.r_outer,
            mu: self.mu,
            sign: self.sign.map(|s| match s {
                SignArg::Tensile => Sign::Tensile,
                SignArg::Compressive => Sign::Compressive,
            }),
            faces: self.faces.map(|f| match f {
                FacesArg::Free => Faces::Free,
                FacesArg::Clamped => Faces::Clamped,
            }),
            m: self.m,
            m_min: self.m_min,
            m_max: self.m_max,
            alpha_max: self.alpha_max,
            accuracy: self.accuracy,
            ratios,
            out,
            fe: Default::default(),
            force: self.force,
        }
    }
}

fn run(cli: Cli) -> Result<String, AppError> {
    let progress = std::io::stderr().is_terminal();
    match cli.command {
        Command::Threshold {
            problem,
            format,
            method,
        } => {
            let method = match method {
                MethodArg::Riccati => Method::Riccati,
                MethodArg::Compound => Method::Compound,
                MethodArg::Collocation => Method::Collocation,
            };
            cli::threshold_command(
                &problem.overrides(None, None),
                method,
                matches!(format, Format::Json),
            )
        }
        Command::Sweep {
            problem,
            ratios,
            out,
        } => cli::sweep_command(&problem.overrides(ratios, out), progress),
        Command::Mode { problem, out } => cli::mode_command(&problem.overrides(None, out)),
        Command::Eigen {
            problem,
            fe,
            format,
            out,
            petsc,
        } => {
            let o = Overrides {
                fe: fe.overrides(),
                ..problem.overrides(None, out)
            };
            cli::eigen_command(&o, matches!(format, Format::Json), &petsc)
        }
        Command::Buckle {
            problem,
            fe,
            buckle,
            format,
            out,
            petsc,
        } => {
            let mut o = Overrides {
                fe: fe.overrides(),
                ..problem.overrides(None, out)
            };
            let b = cli::BuckleOverrides {
                start: buckle.start.map(|s| match s {
                    StartArg::Switch => restube::scene::Start::Switch,
                    StartArg::Imperfection => restube::scene::Start::Imperfection,
                }),
                imperfection: buckle.imperfection,
                arclength: buckle.arclength,
                alpha_max: o.alpha_max.take(),
                max_steps: buckle.max_steps,
                alpha_step: buckle.alpha_step,
                step_growth: buckle.step_growth,
                locate_rtol: buckle.locate_rtol,
                ds: buckle.ds,
                ds_max: buckle.ds_max,
                ds_min: buckle.ds_min,
                count_shift: buckle.count_shift,
                solver: buckle.solver.map(|s| match s {
                    SolverArg::Direct => restube::scene::LinearSolverChoice::Direct,
                    SolverArg::Iterative => restube::scene::LinearSolverChoice::Iterative,
                }),
            };
            cli::buckle_command(
                &o,
                &b,
                buckle.resume,
                matches!(format, Format::Json),
                &petsc,
                true,
            )
        }
        Command::Run {
            scene,
            out,
            force,
            ranks,
        } => cli::run_command(scene.as_deref(), out, progress, force, ranks),
        Command::Plan {
            scene,
            format,
            ranks,
            accuracy,
        } => cli::plan_command(&scene, ranks, accuracy, matches!(format, Format::Json)),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(text) => {
            print!("{text}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            cli::report_error(&e);
            ExitCode::from(e.exit_code())
        }
    }
}
