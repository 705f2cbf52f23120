//! What the subcommands do, given a parsed command line: build the scene, call the solvers, write
//! the outputs. `main.rs` is only the clap layer over this.

use crate::model::{ModelError, Potential, Tube};
use crate::output::figures::{critical_wavenumber, instability_curves, wrinkled_tube};
use crate::output::report::ThresholdReport;
use crate::output::table::write_csv;
use crate::output::{ensure_dir, write_text, OutputError};
use crate::scene::{Element, FeSpec, ModeRange, OneOrMany, Scene, SceneError, SweepSpec};
use crate::stability::mode::{mode_shape, ModeError};
use crate::stability::sweep::{parse_ratios, sweep_ratios, SweepPoint};
use crate::stability::{critical_mode, Bracket, Faces, Method, Sign, StabilityProblem, ThresholdError, ThresholdScan, ThresholdSettings};
use std::path::{Path, PathBuf};

/// Any failure of a command, with the exit code it maps to.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Threshold(#[from] ThresholdError),
    #[error(transparent)]
    Mode(#[from] ModeError),
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The command ran but some wavenumbers failed: `output` is still printed (exit code 1).
    #[error("{failures} wavenumber(s) could not be computed; their reasons are in the output")]
    Incomplete { output: String, failures: usize },
    #[error(transparent)]
    Eigen(crate::eigen::EigenError),
    /// A failure another MPI rank reports: this rank exits with the code and prints nothing.
    #[error("")]
    Quiet(u8),
}

impl From<crate::eigen::EigenError> for AppError {
    fn from(e: crate::eigen::EigenError) -> Self {
        if e.is_input() {
            AppError::Input(e.to_string())
        } else {
            AppError::Eigen(e)
        }
    }
}

impl From<ModelError> for AppError {
    fn from(e: ModelError) -> Self {
        AppError::Input(e.to_string())
    }
}
impl From<SceneError> for AppError {
    fn from(e: SceneError) -> Self {
        AppError::Input(e.to_string())
    }
}

impl AppError {
    /// 2 for bad input (as clap does for bad flags), 1 for a failed computation or write.
    pub fn exit_code(&self) -> u8 {
        match self {
            AppError::Input(_) => 2,
            AppError::Quiet(code) => *code,
            _ => 1,
        }
    }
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
    pub alpha_rtol: Option<f64>,
    pub verify: Option<f64>,
    pub penalty: Option<f64>,
}

impl FeOverrides {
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
        if let Some(r) = self.alpha_rtol {
            fe.alpha_rtol = r;
        }
        if self.verify.is_some() {
            fe.verify = self.verify;
        }
        if self.penalty.is_some() {
            fe.penalty = self.penalty;
        }
    }
}

fn check_finite(name: &'static str, v: Option<f64>) -> Result<(), ModelError> {
    match v {
        Some(x) if !x.is_finite() => Err(ModelError::Parameter { name, value: x, extra: "" }),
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
                tube: Tube { r_inner: 1.0, r_outer: 2.0, mu: 1.0 },
                potential: OneOrMany::One(Potential::Parabolic),
                sign: OneOrMany::One(Sign::Tensile),
                faces: Faces::Free,
                modes: ModeRange::default(),
                alpha_max: None,
                accuracy: crate::stability::DEFAULT_ACCURACY,
                sweep: None,
                out: None,
                fe: Default::default(),
            },
        };
        for (name, v) in [("ratio", self.ratio), ("r-inner", self.r_inner), ("r-outer", self.r_outer), ("mu", self.mu), ("alpha-max", self.alpha_max), ("accuracy", self.accuracy)] {
            check_finite(name, v)?;
        }
        if let Some(p) = &self.potential {
            scene.potential = OneOrMany::One(Potential::parse(p)?);
        }
        match (self.ratio, self.r_inner, self.r_outer) {
            (Some(_), Some(_), Some(_)) => {
                return Err(AppError::Input("give --ratio or --r-inner/--r-outer, not all three".into()))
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
            (None, ri, ro) => {
                if let Some(ri) = ri {
                    scene.tube.r_inner = ri;
                }
                if let Some(ro) = ro {
                    scene.tube.r_outer = ro;
                }
            }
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
        scene.validate()?;
        Ok(scene)
    }
}

fn settings(scene: &Scene, method: Method) -> ThresholdSettings {
    ThresholdSettings { method, ..ThresholdSettings::for_scene_bound(scene.alpha_max, scene.accuracy) }
}

fn method_name(method: Method) -> &'static str {
    match method {
        Method::Riccati => "riccati",
        Method::Compound => "compound",
    }
}

/// The scene's scan of one problem: m_min..=m_max, extended until the critical m is bracketed
/// unless the scene fixes the range.
fn scan(scene: &Scene, p: &StabilityProblem, s: &ThresholdSettings) -> Result<ThresholdScan, AppError> {
    let (m_min, m_max) = scene.modes.bounds()?;
    Ok(critical_mode(p, m_min, m_max, scene.modes.extends(), s)?)
}

/// Thresholds of every (potential, sign) of the scene.
pub fn thresholds(scene: &Scene, method: Method) -> Result<Vec<ThresholdReport>, AppError> {
    let (m_min, _) = scene.modes.bounds()?;
    let s = settings(scene, method);
    let mut out = Vec::new();
    for p in scene.problems(m_min)? {
        let scan = scan(scene, &p, &s)?;
        let mut report = ThresholdReport::new(
            p.potential.name(),
            &p.tube,
            p.sign,
            p.faces,
            p.wrinkling_face().name(),
            method_name(method),
            s.bound(&p),
            scene.accuracy,
            &scan,
        );
        report.alpha_max_automatic = s.auto_alpha_max;
        report.biot_alpha = p.biot_amplitude().map(|b| b * p.sign.factor());
        out.push(report);
    }
    Ok(out)
}

/// `restube threshold`: text table(s) or JSON (one object, or an array for several problems).
pub fn threshold_command(o: &Overrides, method: Method, json: bool) -> Result<String, AppError> {
    let scene = o.scene()?;
    let reports = thresholds(&scene, method)?;
    let output = if json {
        let v = if reports.len() == 1 {
            serde_json::to_string_pretty(&reports[0])
        } else {
            serde_json::to_string_pretty(&reports)
        };
        v.map_err(|e| AppError::Input(e.to_string()))? + "\n"
    } else {
        reports.iter().map(|r| r.to_text()).collect::<Vec<_>>().join("\n")
    };
    complete_or(output, reports.iter().map(|r| r.errors.len()).sum())
}

/// `Ok(output)`, or `Incomplete` when some wavenumbers failed.
fn complete_or(output: String, failures: usize) -> Result<String, AppError> {
    if failures == 0 {
        Ok(output)
    } else {
        Err(AppError::Incomplete { output, failures })
    }
}

fn out_dir(scene: &Scene, fallback: &str) -> PathBuf {
    scene.out.clone().unwrap_or_else(|| PathBuf::from(fallback))
}

fn slug(p: &StabilityProblem) -> String {
    let name: String = p.potential.name().chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    let name = if name.len() > 40 { format!("user{:x}", name.len()) } else { name };
    format!("{}_{}_{}", name, p.sign.name(), p.faces.name())
}

/// Writes the mode shape (CSV, JSON, figure) of problem `p` at its threshold into `dir`.
fn write_mode(p: &StabilityProblem, alpha: f64, dir: &Path) -> Result<Vec<PathBuf>, AppError> {
    let mode = mode_shape(p, alpha, &Default::default())?;
    let stem = dir.join(format!("mode_{}_m{}", slug(p), p.m));
    let rows: Vec<Vec<Option<f64>>> =
        (0..mode.r.len()).map(|i| vec![Some(mode.r[i]), Some(mode.u[i]), Some(mode.v[i])]).collect();
    let csv = stem.with_extension("csv");
    write_csv(&csv, &["R", "U", "V"], &rows)?;
    let json = stem.with_extension("json");
    write_text(&json, &serde_json::to_string_pretty(&mode).unwrap_or_default())?;
    let title = format!("{} {}, Ro/Ri = {}, m = {}, alpha = {:.5}", p.potential.name(), p.sign.name(), p.tube.ratio(), p.m, alpha);
    let mut files = vec![csv, json];
    files.extend(wrinkled_tube(&stem, &title, &p.tube, &mode)?);
    Ok(files)
}

/// `restube mode`: the mode at --m (or the critical m), written to --out.
pub fn mode_command(o: &Overrides) -> Result<String, AppError> {
    let scene = o.scene()?;
    let dir = out_dir(&scene, "out/mode");
    ensure_dir(&dir)?;
    let (m_min, _) = scene.modes.bounds()?;
    let s = settings(&scene, Method::Riccati);
    let mut text = String::new();
    for p in scene.problems(m_min)? {
        let scan = scan(&scene, &p, &s)?;
        if let Some(Bracket::Infinite { alpha, largest_m }) = scan.bracket {
            text += &format!("{} {}: the critical mode is m -> infinity (Biot's surface instability, alpha -> {alpha:+.10}; computed to m = {largest_m}): no mode to draw\n", p.potential, p.sign.name());
            continue;
        }
        let Some(c) = scan.critical else {
            text += &format!("{} {}: no threshold below |alpha| = {}: no mode to draw\n", p.potential, p.sign.name(), s.bound(&p));
            continue;
        };
        let q = p.with_m(c.m);
        let alpha = c.alpha.unwrap_or_default();
        let files = write_mode(&q, alpha, &dir)?;
        text += &format!("{} {} {} faces: m = {}, alpha = {:+.10}\n", p.potential, p.sign.name(), p.faces.name(), c.m, alpha);
        for f in files {
            text += &format!("  wrote {}\n", f.display());
        }
    }
    Ok(text)
}

/// Thresholds over the scene's ratios for each (potential, sign): CSV, JSON and figures.
fn sweep_scene(scene: &Scene, dir: &Path, progress: bool) -> Result<(String, Vec<PathBuf>, usize), AppError> {
    let spec = scene
        .sweep
        .as_ref()
        .ok_or_else(|| AppError::Input("no ratios to sweep: give --ratios FIRST:LAST:COUNT (e.g. 1.1:4:60)".into()))?;
    let ratios = parse_ratios(&spec.ratios)?;
    let (m_min, m_max) = scene.modes.bounds()?;
    let s = settings(scene, Method::Riccati);
    let problems = scene.problems(m_min)?;
    let bar = if progress {
        indicatif::ProgressBar::new((ratios.len() * problems.len()) as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg:28} [{bar:40}] {pos}/{len} ratios, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut files = Vec::new();
    let mut text = String::new();
    let mut failures = 0;
    for p in &problems {
        bar.set_message(format!("{} {}", p.potential, p.sign.name()));
        let points = sweep_ratios(p, &ratios, m_min, m_max, scene.modes.extends(), &s, &|| bar.inc(1))?;
        let failed: usize = points.iter().map(|pt| pt.scan.errors.len()).sum();
        if failed > 0 {
            failures += failed;
            text += &format!("{} {}: {} (ratio, m) cases failed (see the JSON's errors)\n", p.potential, p.sign.name(), failed);
        }
        let stem = dir.join(format!("sweep_{}", slug(p)));
        files.extend(write_sweep(&stem, p, &points, m_min, m_max)?);
        let crit: Vec<(f64, Option<u32>, f64)> = points.iter().filter_map(|pt| pt.scan.envelope().map(|(m, a)| (pt.ratio, m, a))).collect();
        let m_text = |m: Option<u32>| m.map_or("infinity (Biot)".to_string(), |m| m.to_string());
        text += &match (crit.first(), crit.last()) {
            (Some(a), Some(b)) => format!(
                "{} {}: {} ratios; critical m = {} (alpha {:+.5}) at Ro/Ri = {:.3} ... m = {} (alpha {:+.5}) at Ro/Ri = {:.3}\n",
                p.potential,
                p.sign.name(),
                points.len(),
                m_text(a.1),
                a.2,
                a.0,
                m_text(b.1),
                b.2,
                b.0
            ),
            _ => format!("{} {}: no threshold below the search bound at any ratio\n", p.potential, p.sign.name()),
        };
        let unbracketed: Vec<String> = points
            .iter()
            .filter(|pt| matches!(pt.scan.bracket, Some(Bracket::Open { .. }) | Some(Bracket::RangeEdge { .. })))
            .map(|pt| format!("{:.3}", pt.ratio))
            .collect();
        if !unbracketed.is_empty() {
            text += &format!("  note: the critical m is not bracketed at Ro/Ri = {} (see the JSON's bracket)\n", unbracketed.join(", "));
        }
    }
    bar.finish_and_clear();
    Ok((text, files, failures))
}

fn write_sweep(stem: &Path, p: &StabilityProblem, points: &[SweepPoint], m_min: u32, m_max: u32) -> Result<Vec<PathBuf>, AppError> {
    // critical_m is inf where the critical mode is m -> infinity (critical_alpha is then Biot's
    // value); m_checked is the largest m computed; the alpha_m columns are the range asked.
    let mut header: Vec<String> = vec!["ratio".into(), "critical_m".into(), "critical_alpha".into(), "m_checked".into()];
    header.extend((m_min..=m_max).map(|m| format!("alpha_m{m}")));
    let rows: Vec<Vec<Option<f64>>> = points
        .iter()
        .map(|pt| {
            let env = pt.scan.envelope();
            let m_checked = pt.scan.modes.iter().map(|t| t.m).max().map(|m| m as f64);
            let mut row = vec![Some(pt.ratio), env.map(|(m, _)| m.map_or(f64::INFINITY, |m| m as f64)), env.map(|e| e.1), m_checked];
            row.extend(pt.scan.modes.iter().filter(|t| (m_min..=m_max).contains(&t.m)).map(|t| t.alpha));
            row
        })
        .collect();
    let csv = stem.with_extension("csv");
    write_csv(&csv, &header.iter().map(|s| s.as_str()).collect::<Vec<_>>(), &rows)?;
    let json = stem.with_extension("json");
    let doc = serde_json::json!({
        "potential": p.potential.name(), "sign": p.sign, "faces": p.faces, "mu": p.tube.mu, "points": points,
    });
    write_text(&json, &serde_json::to_string_pretty(&doc).unwrap_or_default())?;
    let mut files = vec![csv, json];
    let title = format!("{} potential, {} (alpha {}), {} faces", p.potential, p.sign.name(), if p.sign == Sign::Tensile { "> 0" } else { "< 0" }, p.faces.name());
    let mut curves = stem.as_os_str().to_owned();
    curves.push("_curves");
    files.extend(instability_curves(Path::new(&curves), &title, points)?);
    let mut crit = stem.as_os_str().to_owned();
    crit.push("_critical_m");
    files.extend(critical_wavenumber(Path::new(&crit), &title, points)?);
    Ok(files)
}

/// `restube sweep`.
pub fn sweep_command(o: &Overrides, progress: bool) -> Result<String, AppError> {
    let scene = o.scene()?;
    let dir = out_dir(&scene, "out/sweep");
    ensure_dir(&dir)?;
    let (mut text, files, failures) = sweep_scene(&scene, &dir, progress)?;
    for f in files {
        text += &format!("  wrote {}\n", f.display());
    }
    complete_or(text, failures)
}

/// `restube run`: every (potential, sign) of the scene — summary table, mode figures, and the
/// sweep if the scene has one.
pub fn run_command(scene_path: Option<&Path>, out: Option<PathBuf>, progress: bool) -> Result<String, AppError> {
    let mut scene = match scene_path {
        Some(p) => Scene::from_file(p)?,
        None => Scene::paper_default(),
    };
    if out.is_some() {
        scene.out = out;
    }
    let dir = out_dir(&scene, "out");
    ensure_dir(&dir)?;
    let reports = thresholds(&scene, Method::Riccati)?;
    let mut text = format!(
        "restube run: {}\nRo/Ri = {} (Ri = {}, Ro = {}), {} faces, m = {}..{}\n\n",
        scene.name.clone().unwrap_or_else(|| "scene".into()),
        scene.tube.ratio(),
        scene.tube.r_inner,
        scene.tube.r_outer,
        scene.faces.name(),
        scene.modes.bounds()?.0,
        scene.modes.bounds()?.1
    );
    let w = reports.iter().map(|r| r.potential.len()).max().unwrap_or(9).max(14);
    text += &format!("{:<w$} {:<12} {:<7} {:>4} {:>16}\n", "potential", "sign", "face", "m_c", "alpha_c");
    let mut files = Vec::new();
    let (m_min, _) = scene.modes.bounds()?;
    for (r, p) in reports.iter().zip(scene.problems(m_min)?) {
        match (r.critical, &r.bracket) {
            (_, Some(Bracket::Infinite { alpha, .. })) => {
                text += &format!("{:<w$} {:<12} {:<7} {:>4} {:>+16.10}  (m -> infinity: Biot's surface instability)\n", r.potential, r.sign.name(), r.wrinkling_face, "inf", alpha);
            }
            (Some(c), bracket) => {
                let alpha = c.alpha.unwrap_or_default();
                let note = match bracket {
                    Some(Bracket::RangeEdge { .. }) => "  (edge of the range asked: a wider range may go lower)",
                    Some(Bracket::Open { .. }) => "  (not bracketed: see thresholds.json)",
                    _ => "",
                };
                text += &format!("{:<w$} {:<12} {:<7} {:>4} {:>+16.10}{}\n", r.potential, r.sign.name(), r.wrinkling_face, c.m, alpha, note);
                files.extend(write_mode(&p.with_m(c.m), alpha, &dir)?);
            }
            (None, _) => text += &format!("{:<w$} {:<12} {:<7} {:>4} {:>16}\n", r.potential, r.sign.name(), r.wrinkling_face, "-", "none"),
        }
    }
    let json = dir.join("thresholds.json");
    write_text(&json, &serde_json::to_string_pretty(&reports).unwrap_or_default())?;
    files.push(json);
    let mut failures: usize = reports.iter().map(|r| r.errors.len()).sum();
    if scene.sweep.is_some() {
        let (t, f, n) = sweep_scene(&scene, &dir, progress)?;
        text += "\n";
        text += &t;
        files.extend(f);
        failures += n;
    }
    text += &format!("\nwrote {} files to {}\n", files.len(), dir.display());
    complete_or(text, failures)
}

/// `restube eigen`: the FE threshold of every (potential, sign) of the scene by SLEPc, beside the
/// Riccati clamped-face value of the same m. Runs on every MPI rank (`mpirun -n K restube eigen
/// ...`); rank 0 prints and writes (the eigenvector as HDF5 + XDMF and a PNG of the deformed
/// mesh, with `--out`), the other ranks return an empty text, or [`AppError::Quiet`] on failure.
/// `petsc_options` (the words after `--`) go to PETSc and override restube's solver defaults.
pub fn eigen_command(o: &Overrides, json: bool, petsc_options: &[String]) -> Result<String, AppError> {
    let petsc = crate::petsc::Petsc::initialize(petsc_options).map_err(|e| AppError::Eigen(e.into()))?;
    let root = petsc.rank() == 0;
    let result = eigen_reports(&petsc, o).and_then(|reports| {
        if json {
            let v = if reports.len() == 1 { serde_json::to_string_pretty(&reports[0]) } else { serde_json::to_string_pretty(&reports) };
            Ok(v.map_err(|e| AppError::Input(e.to_string()))? + "\n")
        } else {
            Ok(reports.iter().map(|r| r.to_text()).collect::<Vec<_>>().join("\n"))
        }
    });
    match result {
        Ok(text) if root => Ok(text),
        Ok(_) => Ok(String::new()),
        Err(e) if root => Err(e),
        Err(e) => Err(AppError::Quiet(e.exit_code())),
    }
}

fn eigen_reports(petsc: &crate::petsc::Petsc, o: &Overrides) -> Result<Vec<crate::output::eigen_report::EigenReport>, AppError> {
    if o.faces == Some(Faces::Free) {
        return Err(AppError::Input("restube eigen clamps the face that does not wrinkle: leave out --faces or use --faces clamped".into()));
    }
    let scene = o.scene()?;
    let (m_min, m_max) = scene.modes.bounds()?;
    let dir = scene.out.clone();
    if let (Some(d), 0) = (&dir, petsc.rank()) {
        ensure_dir(d)?;
    }
    let mut reports = Vec::new();
    for p in scene.problems(m_min)? {
        let p = StabilityProblem { faces: Faces::Clamped, ..p };
        reports.push(crate::eigen::run::threshold_report(petsc, &p, &scene, m_min, m_max, dir.as_deref())?);
    }
    Ok(reports)
}
