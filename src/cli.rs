//! What the subcommands do, given a parsed command line: the scene from the flags
//! ([`Overrides`]), the checks made before any work (work limits, the output directory, PETSc's
//! options, the MPI failure protocol), and a call to the command's driver ([`crate::linear`],
//! [`crate::job`], [`crate::eigen::run`], [`crate::continuation::run`], [`crate::plan`]).
//! `main.rs` is only the clap layer over this.

use crate::error::complete_or;
pub use crate::error::{AppError, EXIT_CODES};
use crate::linear::{ratios_of, slug, sweep_scene, thresholds};
use crate::model::{ModelError, Potential, Tube};
use crate::output::progress::Progress;
use crate::output::report::fmt_sig;
use crate::scene::{Element, FeSpec, ModeRange, OneOrMany, Scene, SweepSpec};
use crate::stability::{Faces, Method, Sign, StabilityProblem};
use std::path::{Path, PathBuf};

/// # Errors under MPI
///
/// A command that runs on several MPI ranks must never leave one rank waiting in a collective
/// call for a rank that has already failed. Every step that can fail on one rank alone (writing a
/// file on rank 0, a local check) therefore ends with `on_all_ranks(&petsc, result)`: a
/// collective that returns `Ok` on every rank if no rank failed, and otherwise `Err` on every
/// rank: on rank 0 its own error or [`AppError::OtherRank`] (the first failing rank's message
/// and the largest exit code, printed once), on the other ranks [`AppError::Quiet`] (that exit
/// code, nothing printed). Call it at the same point on every rank (it is collective); a rank
/// that returns early without it hangs the others. Steps that are deterministic on every rank
/// (parsing the same flags and scene) need it only to print one message instead of K.
pub fn on_all_ranks<T>(
    petsc: &crate::petsc::Petsc,
    local: Result<T, AppError>,
) -> Result<T, AppError> {
    let code = local
        .as_ref()
        .err()
        .map_or(0.0, |e| f64::from(e.exit_code().max(1)));
    let agreed = petsc.agree(local.as_ref().map(|_| ()).map_err(|e| e.to_string()));
    let Some((rank, message)) = agreed else {
        return local;
    };
    let code = petsc.max(code) as u8;
    match local {
        Err(e) if petsc.rank() == 0 => Err(e),
        _ if petsc.rank() == 0 => Err(AppError::OtherRank {
            rank,
            message,
            code,
        }),
        _ => Err(AppError::Quiet(code)),
    }
}

/// Checks on every rank, before the work starts, that the output directory `dir` (if any) can be
/// written ([`crate::output::check_output_dir`]), and agrees on the outcome
/// ([`on_all_ranks`]): an unwritable `--out` ends every rank with exit code 2 in a second.
/// Collective. For serial commands, see [`prepare_out_dir`].
pub fn prepare_output(petsc: &crate::petsc::Petsc, dir: Option<&Path>) -> Result<(), AppError> {
    let local = dir.map_or(Ok(()), |d| {
        crate::output::check_output_dir(d).map_err(AppError::from)
    });
    on_all_ranks(petsc, local)
}

/// The serial form of [`prepare_output`]: the output directory created and checked writable.
pub fn prepare_out_dir(dir: &Path) -> Result<(), AppError> {
    Ok(crate::output::check_output_dir(dir)?)
}

/// The words after `--` that go to PETSc must be options (`-name`), each followed by at most one
/// value (a word without a leading `-`, or a number): `-- eps_view` or `-- -eps_nev 5 6` is
/// refused (exit 2) instead of being silently ignored by PETSc.
pub fn check_petsc_options(words: &[String]) -> Result<(), AppError> {
    let is_option = |w: &str| w.len() > 1 && w.starts_with('-') && w.parse::<f64>().is_err();
    let mut value_allowed = false;
    for w in words {
        if is_option(w) {
            if w == "--" {
                return Err(AppError::Input("PETSc options: '--' may appear only once (restube's flags go before it, PETSc's after)".into()));
            }
            value_allowed = true;
        } else if value_allowed {
            value_allowed = false;
        } else {
            let hint = if w.starts_with('-') {
                String::new()
            } else {
                format!(" (did you mean -{w}?)")
            };
            return Err(AppError::Input(format!(
                "PETSc options after '--' must start with '-', each followed by at most one value: '{w}' is neither{hint}"
            )));
        }
    }
    Ok(())
}

/// Flags that describe the problem; each overrides the scene file's value.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    pub scene: Option<PathBuf>,
    pub potential: Option<String>,
    pub ratio: Option<f64>,
    pub r_inner: Option<f64>,
    pub r_outer: Option<f64>,
    pub mu: Option<f64>,
    pub sign: Option<Sign>,
    pub faces: Option<Faces>,
    pub m: Option<u32>,
    pub m_min: Option<u32>,
    pub m_max: Option<u32>,
    pub alpha_max: Option<f64>,
    pub accuracy: Option<f64>,
    pub ratios: Option<String>,
    pub out: Option<PathBuf>,
    pub fe: FeOverrides,
    /// Run past the work limits ([`check_work`]).
    pub force: bool,
}

/// Flags of the finite-element model (`restube eigen`); each overrides the scene's `[fe]`.
#[derive(Debug, Clone, Default)]
pub struct FeOverrides {
    pub element: Option<Element>,
    pub mesh_n: Option<usize>,
    pub ntheta: Option<usize>,
    pub mesh: Option<PathBuf>,
    pub grading: Option<f64>,
    pub sector: Option<usize>,
    pub mirror: bool,
    pub alpha_rtol: Option<f64>,
    pub verify: Option<f64>,
    pub penalty: Option<f64>,
    /// `--whole-problem` given (it can only switch the whole problem on).
    pub whole: bool,
}

/// Flags of `restube buckle`; each overrides the scene's `[buckle]`.
#[derive(Debug, Clone, Default)]
pub struct BuckleOverrides {
    pub start: Option<crate::scene::Start>,
    pub imperfection: Option<f64>,
    /// `--arclength` given (it can only switch arclength on).
    pub arclength: bool,
    pub alpha_max: Option<f64>,
    pub max_steps: Option<usize>,
    pub alpha_step: Option<f64>,
    pub step_growth: Option<f64>,
    pub locate_rtol: Option<f64>,
    pub ds: Option<f64>,
    pub ds_max: Option<f64>,
    pub ds_min: Option<f64>,
    pub count_shift: Option<f64>,
    pub solver: Option<crate::scene::LinearSolverChoice>,
}

impl BuckleOverrides {
    fn apply(&self, b: &mut crate::scene::BuckleSpec) {
        if let Some(s) = self.start {
            b.start = s;
        }
        if let Some(a) = self.imperfection {
            b.imperfection = a;
        }
        if self.arclength {
            b.arclength = Some(true);
        }
        if self.alpha_max.is_some() {
            b.alpha_max = self.alpha_max;
        }
        if let Some(n) = self.max_steps {
            b.max_steps = n;
        }
        if self.solver.is_some() {
            b.solver = self.solver;
        }
        for (to, from) in [
            (&mut b.alpha_step, self.alpha_step),
            (&mut b.step_growth, self.step_growth),
            (&mut b.locate_rtol, self.locate_rtol),
            (&mut b.ds, self.ds),
            (&mut b.ds_max, self.ds_max),
            (&mut b.ds_min, self.ds_min),
            (&mut b.count_shift, self.count_shift),
        ] {
            if from.is_some() {
                *to = from;
            }
        }
    }
}

impl FeOverrides {
    /// Records the FE flags given as explicit `[fe]` keys (the planner leaves them alone).
    fn record(&self, given: &mut crate::scene::Given) {
        let keys = [
            ("element", self.element.is_some()),
            ("mesh_n", self.mesh_n.is_some()),
            ("ntheta", self.ntheta.is_some()),
            ("mesh", self.mesh.is_some()),
            ("grading", self.grading.is_some()),
            ("sector", self.sector.is_some()),
            ("mirror", self.mirror),
            ("alpha_rtol", self.alpha_rtol.is_some()),
            ("verify", self.verify.is_some()),
            ("penalty", self.penalty.is_some()),
        ];
        for (key, _) in keys.iter().filter(|k| k.1) {
            given.give_fe(key);
        }
    }

    fn apply(&self, fe: &mut FeSpec) {
        if let Some(e) = self.element {
            fe.element = e;
        }
        if let Some(n) = self.mesh_n {
            fe.mesh_n = n;
        }
        if self.ntheta.is_some() {
            fe.ntheta = self.ntheta;
        }
        if self.mesh.is_some() {
            fe.mesh = self.mesh.clone();
        }
        if self.grading.is_some() {
            fe.grading = self.grading;
        }
        if self.sector.is_some() {
            fe.sector = self.sector;
        }
        if self.mirror {
            fe.mirror = true;
        }
        if let Some(r) = self.alpha_rtol {
            fe.alpha_rtol = r;
        }
        if self.verify.is_some() {
            fe.verify = self.verify;
        }
        if self.penalty.is_some() {
            fe.penalty = self.penalty;
        }
        if self.whole {
            fe.whole = true;
        }
    }
}

fn check_finite(name: &'static str, v: Option<f64>) -> Result<(), ModelError> {
    match v {
        Some(x) if !x.is_finite() => Err(ModelError::Parameter {
            name,
            value: x,
            extra: "",
        }),
        _ => Ok(()),
    }
}

impl Overrides {
    /// The scene: the file's (if any) or the single-problem default (parabolic, Ro/Ri = 2, tensile,
    /// free faces, m = 2..40), with every given flag applied on top.
    pub fn scene(&self) -> Result<Scene, AppError> {
        let mut scene = match &self.scene {
            Some(path) => Scene::from_file(path)?,
            None => Scene {
                name: None,
                tube: Tube {
                    r_inner: 1.0,
                    r_outer: 2.0,
                    mu: 1.0,
                },
                potential: OneOrMany::One(Potential::Parabolic),
                sign: OneOrMany::One(Sign::Tensile),
                faces: Faces::Free,
                modes: ModeRange::default(),
                alpha_max: None,
                accuracy: crate::stability::DEFAULT_ACCURACY,
                sweep: None,
                out: None,
                fe: Default::default(),
                buckle: Default::default(),
                profiles: None,
                given: Default::default(),
            },
        };
        for (name, v) in [
            ("ratio", self.ratio),
            ("r-inner", self.r_inner),
            ("r-outer", self.r_outer),
            ("mu", self.mu),
            ("alpha-max", self.alpha_max),
            ("accuracy", self.accuracy),
        ] {
            check_finite(name, v)?;
        }
        if let Some(p) = &self.potential {
            scene.potential = OneOrMany::One(Potential::parse(p)?);
        }
        match (self.ratio, self.r_inner, self.r_outer) {
            (Some(_), Some(_), Some(_)) => {
                return Err(AppError::Input(
                    "give --ratio or --r-inner/--r-outer, not all three".into(),
                ))
            }
            (Some(k), ri, None) => {
                let ri = ri.unwrap_or(1.0);
                scene.tube.r_inner = ri;
                scene.tube.r_outer = k * ri;
            }
            (Some(k), None, Some(ro)) => {
                scene.tube.r_outer = ro;
                scene.tube.r_inner = ro / k;
            }
            (None, Some(ri), Some(ro)) => {
                scene.tube.r_inner = ri;
                scene.tube.r_outer = ro;
            }
            (None, Some(_), None) | (None, None, Some(_)) => {
                let (given, other) = if self.r_inner.is_some() {
                    ("--r-inner", "--r-outer")
                } else {
                    ("--r-outer", "--r-inner")
                };
                return Err(AppError::Input(format!(
                    "{given} alone is ambiguous (keep the other radius, or Ro/Ri?): give {other} too, or --ratio (with {given} to set the scale)"
                )));
            }
            (None, None, None) => {}
        }
        if let Some(mu) = self.mu {
            scene.tube.mu = mu;
        }
        if let Some(s) = self.sign {
            scene.sign = OneOrMany::One(s);
        }
        if let Some(f) = self.faces {
            scene.faces = f;
        }
        if self.m.is_some() && (self.m_min.is_some() || self.m_max.is_some()) {
            return Err(AppError::Input(
                "give --m (one wavenumber) or --m-min/--m-max (a range), not both".into(),
            ));
        }
        if self.m.is_some() {
            scene.modes.m = self.m;
        }
        if self.m_min.is_some() || self.m_max.is_some() {
            scene.modes.m = self.m;
            if let Some(v) = self.m_min {
                scene.modes.m_min = Some(v);
            }
            if let Some(v) = self.m_max {
                scene.modes.m_max = Some(v);
            }
        }
        if let Some(a) = self.alpha_max {
            scene.alpha_max = Some(a);
        }
        if let Some(a) = self.accuracy {
            scene.accuracy = a;
            scene.given.accuracy = true;
        }
        if let Some(r) = &self.ratios {
            scene.sweep = Some(SweepSpec { ratios: r.clone() });
        }
        if let Some(o) = &self.out {
            scene.out = Some(o.clone());
        }
        check_finite("grading", self.fe.grading)?;
        check_finite("verify", self.fe.verify)?;
        check_finite("penalty", self.fe.penalty)?;
        check_finite("alpha-rtol", self.fe.alpha_rtol)?;
        self.fe.apply(&mut scene.fe);
        self.fe.record(&mut scene.given);
        scene.validate()?;
        Ok(scene)
    }
}

/// # Work limits
///
/// A request whose estimated cost exceeds [`MAX_SECONDS`] (or, for `eigen`, [`MAX_FE_DOFS`]
/// unknowns) is refused with exit code 2 before any work, unless `--force` is given; a sweep of
/// more than [`MAX_RATIOS`] ratios is refused even then. The estimate of one threshold solve is
/// the measured 0.025 ms per unit of (1 + m) ln(Ro/Ri) on this project's 2-core machine (README,
/// "Performance"), twice that for a user expression; stiff walls can take longer.
pub const MAX_SECONDS: f64 = 600.0;

/// The largest finite-element model `eigen` builds without `--force` (10x the README's largest
/// benchmark, which takes a few seconds).
pub const MAX_FE_DOFS: f64 = 2e6;

/// The most ratios a sweep takes, with or without `--force`.
pub const MAX_RATIOS: usize = 100_000;

/// What a command computes, for [`check_work`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Work {
    /// Thresholds over the scene's m range (threshold, mode).
    Scan,
    /// The scan at every ratio of the scene's sweep too (sweep, run with a `[sweep]`).
    Sweep,
    /// The Riccati scan and the finite-element model (eigen).
    Eigen,
}

/// Estimated seconds of one scan of m_min..=m_max at `ratio` (one core).
fn scan_seconds(ratio: f64, m_min: u32, m_max: u32, user: bool) -> f64 {
    let n = f64::from(m_max - m_min + 1);
    let units = n * (1.0 + 0.5 * f64::from(m_min + m_max)) * ratio.ln().max(0.05);
    (2e-5 * n + 2.5e-5 * units) * if user { 2.0 } else { 1.0 }
}

/// The number of ratios of a FIRST:LAST:COUNT spec, refused above [`MAX_RATIOS`] before the list
/// is built (`1.1:2:100000000` would allocate 800 MB).
fn ratio_count(spec: &str) -> Result<usize, AppError> {
    let count = spec
        .rsplit(':')
        .next()
        .and_then(|c| c.trim().parse::<f64>().ok())
        .unwrap_or(0.0);
    if count > MAX_RATIOS as f64 {
        return Err(AppError::Input(format!(
            "--ratios {spec} asks for {count} ratios: at most {MAX_RATIOS} (the curves are smooth; 60 to 200 ratios draw them)"
        )));
    }
    Ok(ratios_of(spec)?.len())
}

/// Refuses, before the work, a request estimated above the work limits, unless `force`.
pub fn check_work(scene: &Scene, work: Work, force: bool) -> Result<(), AppError> {
    let (m_min, m_max) = scene.modes.bounds()?;
    let potentials = scene.potential.to_vec();
    let signs = scene.sign.to_vec().len() as f64;
    let user = |p: &Potential| matches!(p, Potential::User(_));
    let mut seconds: f64 = potentials
        .iter()
        .map(|p| signs * scan_seconds(scene.tube.ratio(), m_min, m_max, user(p)))
        .sum();
    let mut what = format!(
        "{} (potential, sign) scan(s) of m = {m_min}..{m_max}",
        potentials.len() as f64 * signs
    );
    if work == Work::Sweep {
        if let Some(spec) = &scene.sweep {
            ratio_count(&spec.ratios)?;
            let ratios = ratios_of(&spec.ratios)?;
            let cores = rayon::current_num_threads().max(1) as f64;
            let per: f64 = ratios
                .iter()
                .map(|&k| {
                    potentials
                        .iter()
                        .map(|p| scan_seconds(k, m_min, m_max, user(p)))
                        .sum::<f64>()
                })
                .sum();
            seconds += signs * per / cores;
            what += &format!(" at {} ratios", ratios.len());
        }
    }
    if work == Work::Eigen && scene.fe.mesh.is_none() {
        let fe = &scene.fe;
        let mut spec = crate::mesh::AnnulusMesh::new(&scene.tube, fe.mesh_n);
        if let Some(n) = fe.ntheta {
            spec = spec.ntheta(n);
        }
        if let Some(k) = fe.sector {
            spec = spec.sector(
                crate::mesh::Sector::new(k, crate::mesh::CutCondition::Periodic)
                    .map_err(|e| AppError::Input(e.to_string()))?,
            );
        }
        let ntheta = spec
            .resolved_ntheta()
            .map_err(|e| AppError::Input(e.to_string()))? as f64;
        let vertices = (fe.mesh_n as f64 + 1.0) * (ntheta + 1.0);
        let dofs = vertices
            * if fe.element == Element::TaylorHood {
                9.0
            } else {
                3.0
            }
            * potentials.len() as f64
            * signs;
        if dofs > MAX_FE_DOFS && !force {
            return Err(AppError::Input(format!(
                "the finite-element model would have about {} unknowns (mesh-n {} x ntheta {ntheta}, {} element), above the limit of {} without --force: a coarser mesh, a sector, or --force",
                fmt_sig(dofs, 2, false), fe.mesh_n, fe.element.name(), fmt_sig(MAX_FE_DOFS, 2, false)
            )));
        }
    }
    if seconds > MAX_SECONDS && !force {
        return Err(AppError::Input(format!(
            "this request ({what}) is estimated at {} s of computing, above the limit of {} s without --force: fewer ratios or a smaller m range, or --force",
            fmt_sig(seconds, 2, false), MAX_SECONDS
        )));
    }
    Ok(())
}

/// Warns (stderr) where the argument of an `abs(...)` in a user potential changes sign inside
/// the wall: |.| is not differentiable there, so tau_TT = f' (or f'') jumps at that radius.
pub fn warn_non_smooth(scene: &Scene) {
    let mut seen = Vec::new();
    for p in scene.potential.to_vec() {
        let Potential::User(u) = &p else { continue };
        for sign in scene.sign.to_vec() {
            for (arg, r) in u.kinks(&scene.tube, sign.factor()) {
                let line = format!(
                    "warning: in '{}', abs({arg}) changes sign at R = {} inside the wall: |.| is not differentiable there, so f' or f'' jumps (tau_TT = f' is discontinuous if f' does); restube uses the derivative 0 at that point",
                    u.text(),
                    fmt_sig(r, 6, false)
                );
                if !seen.contains(&line) {
                    eprintln!("{line}");
                    seen.push(line);
                }
            }
        }
    }
}

/// `restube threshold`: text table(s) or JSON (one object, or an array for several problems).
pub fn threshold_command(o: &Overrides, method: Method, json: bool) -> Result<String, AppError> {
    let scene = o.scene()?;
    check_work(&scene, Work::Scan, o.force)?;
    warn_non_smooth(&scene);
    let reports = thresholds(&scene, method)?;
    let output = if json {
        let v = if reports.len() == 1 {
            serde_json::to_string_pretty(&reports[0])
        } else {
            serde_json::to_string_pretty(&reports)
        };
        v.map_err(|e| AppError::Input(e.to_string()))? + "\n"
    } else {
        reports
            .iter()
            .map(|r| r.to_text())
            .collect::<Vec<_>>()
            .join("\n")
    };
    complete_or(output, reports.iter().map(|r| r.errors.len()).sum())
}

/// `restube mode`: the mode at --m (or the critical m), written to --out, with the same
/// failures, notes and exit code as `restube threshold` on the same scene.
pub fn mode_command(o: &Overrides) -> Result<String, AppError> {
    let scene = o.scene()?;
    check_work(&scene, Work::Scan, o.force)?;
    warn_non_smooth(&scene);
    let dir = scene.out_dir("out/mode");
    prepare_out_dir(&dir)?;
    crate::linear::modes(&scene, &dir)
}

/// `restube sweep`.
pub fn sweep_command(o: &Overrides, progress: bool) -> Result<String, AppError> {
    if o.ratio.is_some() || o.r_inner.is_some() || o.r_outer.is_some() {
        return Err(AppError::Input("sweep takes its ratios Ro/Ri from --ratios FIRST:LAST:COUNT (with Ri = 1): --ratio, --r-inner and --r-outer do not apply".into()));
    }
    let scene = o.scene()?;
    check_work(&scene, Work::Sweep, o.force)?;
    warn_non_smooth(&scene);
    let dir = scene.out_dir("out/sweep");
    prepare_out_dir(&dir)?;
    let (mut text, files, failures) = sweep_scene(&scene, &dir, progress)?;
    for f in files {
        text += &format!("  wrote {}\n", f.display());
    }
    complete_or(text, failures)
}

/// `restube run`: the scene (a file, or the paper's default) checked against the work limits,
/// then [`crate::job::run`] into its output directory.
pub fn run_command(
    scene_path: Option<&Path>,
    out: Option<PathBuf>,
    progress: bool,
    force: bool,
    ranks: usize,
) -> Result<String, AppError> {
    if ranks == 0 {
        return Err(AppError::Input("--ranks must be at least 1".into()));
    }
    let mut scene = match scene_path {
        Some(p) => Scene::from_file(p)?,
        None => Scene::paper_default(),
    };
    if out.is_some() {
        scene.out = out;
    }
    check_work(&scene, Work::Sweep, force)?;
    warn_non_smooth(&scene);
    let dir = scene.out_dir("out");
    prepare_out_dir(&dir)?;
    crate::job::run(&scene, scene_path, &dir, progress, force, ranks)
}

/// `restube plan SCENE`: the model of each computation of the scene, why, and its estimated
/// error, time and memory (`crate::plan::scene`). Serial; `ranks` is what the FE estimates are for.
pub fn plan_command(
    scene_path: &Path,
    ranks: usize,
    accuracy: Option<f64>,
    json: bool,
) -> Result<String, AppError> {
    let o = Overrides {
        scene: Some(scene_path.to_path_buf()),
        accuracy,
        ..Overrides::default()
    };
    let scene = o.scene()?;
    if ranks == 0 {
        return Err(AppError::Input("--ranks must be at least 1".into()));
    }
    let report = crate::plan::scene::plan_scene(&scene, Some(scene_path), ranks, MAX_FE_DOFS)?;
    Ok(if json {
        serde_json::to_string_pretty(&report).map_err(|e| AppError::Input(e.to_string()))? + "\n"
    } else {
        report.to_text()
    })
}

/// `restube eigen`: the FE threshold of every (potential, sign) of the scene by SLEPc, beside the
/// Riccati clamped-face value of the same m. Runs on every MPI rank (`mpirun -n K restube eigen
/// ...`); rank 0 prints and writes (the eigenvector as HDF5 + XDMF and a PNG of the deformed
/// mesh, with `--out`), the other ranks return an empty text, or [`AppError::Quiet`] on failure.
/// `petsc_options` (the words after `--`) go to PETSc and override restube's solver defaults.
pub fn eigen_command(
    o: &Overrides,
    json: bool,
    petsc_options: &[String],
) -> Result<String, AppError> {
    mpi_command(
        petsc_options,
        json,
        |r: &crate::output::eigen_report::EigenReport| r.to_text(),
        crate::plan::check::missed_or,
        |petsc| eigen_reports(petsc, o),
    )
}

/// An MPI command's frame: PETSc (and MPI) initialised with `petsc_options` (checked first),
/// `body` on every rank, its reports as JSON (one object, or an array) or text, the PETSc options
/// PETSc never read warned about, and the failure protocol ([`on_all_ranks`],
/// [`finish_on_all_ranks`]): rank 0 prints, the other ranks return an empty text. `verdict`
/// turns the printed output and the reports into the command's result (e.g. a missed accuracy).
fn mpi_command<R: serde::Serialize>(
    petsc_options: &[String],
    json: bool,
    text: impl Fn(&R) -> String,
    verdict: impl Fn(String, &[R]) -> Result<String, AppError>,
    body: impl FnOnce(&crate::petsc::Petsc) -> Result<Vec<R>, AppError>,
) -> Result<String, AppError> {
    let petsc =
        crate::petsc::Petsc::initialize(petsc_options).map_err(|e| AppError::Eigen(e.into()))?;
    let root = petsc.rank() == 0;
    let result = check_petsc_options(petsc_options)
        .and_then(|()| body(&petsc))
        .and_then(|reports| {
            let output = if json {
                let v = if reports.len() == 1 {
                    serde_json::to_string_pretty(&reports[0])
                } else {
                    serde_json::to_string_pretty(&reports)
                };
                v.map_err(|e| AppError::Input(e.to_string()))? + "\n"
            } else {
                reports.iter().map(&text).collect::<Vec<_>>().join("\n")
            };
            verdict(output, &reports)
        });
    let result = on_all_ranks(&petsc, result);
    if result.is_ok() && root {
        warn_unused_petsc_options(&petsc, petsc_options);
    }
    finish_on_all_ranks(&petsc, result)
}

/// Prints a command's failure as `main` does: the output kept (stdout) and a warning for
/// [`AppError::Incomplete`], else `error: ...` on stderr ([`AppError::Quiet`] prints nothing).
pub fn report_error(e: &AppError) {
    use std::io::Write;
    match e {
        AppError::Incomplete { output, failures } => {
            print!("{output}");
            let _ = std::io::stdout().flush();
            eprintln!("warning: {failures} wavenumber(s) could not be computed; their reasons are in the output (exit code 1)");
        }
        AppError::Missed { output, message } => {
            print!("{output}");
            let _ = std::io::stdout().flush();
            eprintln!("warning: {message} (exit code 1)");
        }
        AppError::Quiet(_) => {}
        e => eprintln!("error: {e}"),
    }
}

/// The end of an MPI command, after [`on_all_ranks`]: on success rank 0's text (empty on the
/// others); on failure rank 0 prints its message *now*, before the ranks part, and every rank
/// returns [`AppError::Quiet`] with the agreed exit code. (mpirun aborts the job as soon as one
/// rank exits non-zero, which could kill rank 0 before `main` has printed.) Collective.
pub fn finish_on_all_ranks(
    petsc: &crate::petsc::Petsc,
    result: Result<String, AppError>,
) -> Result<String, AppError> {
    use mpi::collective::CommunicatorCollectives;
    let root = petsc.rank() == 0;
    match result {
        Ok(text) => Ok(if root { text } else { String::new() }),
        Err(e) => {
            if root {
                report_error(&e);
            }
            petsc.comm().barrier();
            Err(AppError::Quiet(e.exit_code()))
        }
    }
}

/// After a successful MPI command, on rank 0: a warning for each option the user gave after `--`
/// that PETSc never read (a typo such as `-eps_nevv`, or an option of a solver not in use).
pub fn warn_unused_petsc_options(petsc: &crate::petsc::Petsc, given: &[String]) {
    let Ok(unused) = petsc.unused_options() else {
        return;
    };
    for u in unused {
        let name = u.split_whitespace().next().unwrap_or_default();
        if given.iter().any(|g| g == name) {
            eprintln!("warning: PETSc option {u} was given but never used: a typo, or an option of a solver restube does not run (`-- -help` lists the options PETSc reads)");
        }
    }
}

fn eigen_reports(
    petsc: &crate::petsc::Petsc,
    o: &Overrides,
) -> Result<Vec<crate::output::eigen_report::EigenReport>, AppError> {
    if o.faces == Some(Faces::Free) {
        return Err(AppError::Input("restube eigen clamps the face that does not wrinkle: leave out --faces or use --faces clamped".into()));
    }
    let scene = o.scene()?;
    let mut scene = scene;
    if let Some(m) = scene.modes.m {
        // One wavenumber: the FE model is the periodic sector 2 pi / m, which holds only
        // m, 2m, 3m, ... (the search finds m's threshold, the lowest of them in practice).
        match (scene.fe.sector, &scene.fe.mesh) {
            (_, Some(_)) => return Err(AppError::Input("--m restricts the FE model to the sector 2 pi / m, which a mesh file cannot be: leave out --m or --mesh".into())),
            (Some(k), None) if k as u32 != m => {
                return Err(AppError::Input(format!("--m {m} and --sector {k} disagree: --m meshes the sector 2 pi / m (give one of them)")))
            }
            // With mirror cuts and no sector: the half wavelength pi / m (eigen::run::mesh_spec).
            (None, None) if scene.fe.mirror => {}
            _ => scene.fe.sector = Some(m as usize),
        }
    }
    check_work(&scene, Work::Eigen, o.force)?;
    if petsc.rank() == 0 {
        warn_non_smooth(&scene);
    }
    let (m_min, m_max) = scene.modes.bounds()?;
    let dir = scene.out.clone();
    prepare_output(petsc, dir.as_deref())?;
    let mut reports = Vec::new();
    let problems = scene.problems(m_min)?;
    let progress = if petsc.rank() == 0 {
        Progress::new(problems.len() as u64, "problems")
    } else {
        Progress::hidden()
    };
    for p in problems {
        progress.set_message(&format!("eigen {} {}", p.potential, p.sign.name()));
        let p = StabilityProblem {
            faces: Faces::Clamped,
            ..p
        };
        // Rank 0 writes the files: agree before the next (collective) problem.
        let report = if scene.given.accuracy {
            crate::plan::run::planned_report(
                petsc,
                &p,
                &scene,
                m_min,
                m_max,
                dir.as_deref(),
                MAX_FE_DOFS,
            )
            .map_err(AppError::from)
        } else {
            crate::eigen::run::threshold_report(petsc, &p, &scene, m_min, m_max, dir.as_deref())
                .map_err(AppError::from)
        };
        reports.push(on_all_ranks(petsc, report)?);
        progress.step();
    }
    progress.finish();
    Ok(reports)
}

/// `restube buckle`: the post-buckling path of every (potential, sign) of the scene (one output
/// directory each when there are several). Runs on every MPI rank with the MPI commands'
/// failure protocol ([`prepare_output`] before the work, [`on_all_ranks`] after each problem,
/// [`finish_on_all_ranks`] at the end); rank 0 prints. `petsc_options` go to PETSc.
pub fn buckle_command(
    o: &Overrides,
    b: &BuckleOverrides,
    resume: bool,
    json: bool,
    petsc_options: &[String],
    progress: bool,
) -> Result<String, AppError> {
    mpi_command(
        petsc_options,
        json,
        |r: &crate::output::buckle_report::BuckleReport| r.to_text(),
        buckle_missed_or,
        |petsc| buckle_reports(petsc, o, b, resume, progress),
    )
}

/// `Ok(output)`, or [`AppError::Missed`] (exit code 1, the output still printed) when a planned
/// post-buckling run missed its accuracy by its own check (a case the check cannot verify is a
/// warning in the output, not a miss).
fn buckle_missed_or(
    output: String,
    reports: &[crate::output::buckle_report::BuckleReport],
) -> Result<String, AppError> {
    let missed: Vec<String> = reports
        .iter()
        .filter_map(|r| {
            r.plan.as_ref().filter(|p| p.met == Some(false)).map(|p| {
                format!(
                    "{} {}: alpha at A = 0.01 Ri estimated a posteriori to {:.1e}",
                    r.potential,
                    r.sign,
                    p.a_posteriori_error.unwrap_or(f64::NAN)
                )
            })
        })
        .collect();
    if missed.is_empty() {
        Ok(output)
    } else {
        Err(AppError::Missed {
            output,
            message: format!("the accuracy asked was missed: {}", missed.join("; ")),
        })
    }
}

fn buckle_reports(
    petsc: &crate::petsc::Petsc,
    o: &Overrides,
    b: &BuckleOverrides,
    resume: bool,
    progress: bool,
) -> Result<Vec<crate::output::buckle_report::BuckleReport>, AppError> {
    if o.faces == Some(Faces::Free) {
        return Err(AppError::Input("restube buckle clamps the face that does not wrinkle: leave out --faces or use --faces clamped".into()));
    }
    for (name, v) in [
        ("imperfection", b.imperfection),
        ("alpha-max", b.alpha_max),
        ("alpha-step", b.alpha_step),
        ("step-growth", b.step_growth),
        ("locate-rtol", b.locate_rtol),
        ("ds", b.ds),
        ("ds-max", b.ds_max),
        ("ds-min", b.ds_min),
        ("count-shift", b.count_shift),
    ] {
        check_finite(name, v)?;
    }
    let mut scene = o.scene()?;
    b.apply(&mut scene.buckle);
    scene.validate()?;
    check_work(&scene, Work::Eigen, o.force)?;
    if petsc.rank() == 0 {
        warn_non_smooth(&scene);
    }
    let (m_min, m_max) = scene.modes.bounds()?;
    let dir = scene.out_dir("out/buckle");
    prepare_output(petsc, Some(&dir))?;
    let problems = scene.problems(m_min)?;
    let mut reports = Vec::new();
    for p in &problems {
        let p = StabilityProblem {
            faces: Faces::Clamped,
            ..p.clone()
        };
        let out = if problems.len() > 1 {
            dir.join(format!("buckle_{}", slug(&p)))
        } else {
            dir.clone()
        };
        // With an accuracy, the mesh from the post-buckling calibration (explicit mesh settings
        // win: then estimated and checked only). Every rank plans the same.
        let plan = if scene.given.accuracy {
            let plan = crate::plan::buckle::plan_buckle(
                &p,
                &scene,
                (m_min, m_max),
                petsc.size() as usize,
                MAX_FE_DOFS,
            )
            .map_err(AppError::from);
            Some(on_all_ranks(petsc, plan)?)
        } else {
            None
        };
        let mut planned = scene.clone();
        if let Some(bp) = &plan {
            planned.fe = bp.fe.fe.clone();
            check_work(&planned, Work::Eigen, o.force)?;
        }
        let request = crate::continuation::run::Request {
            problem: &p,
            scene: &planned,
            m_min,
            m_max,
            out: &out,
            resume,
            progress,
            plan: plan.as_ref(),
        };
        let report = crate::continuation::run::run(petsc, &request).map_err(AppError::from);
        reports.push(on_all_ranks(petsc, report)?);
    }
    Ok(reports)
}
