//! One `restube buckle` run, end to end:
//!
//! 1. the threshold on the perfect mesh, as `restube eigen` finds it (Riccati start, SLEPc,
//!    MUMPS inertia), and the critical mode; with `[fe] mirror`, on a mirror sector pi / m;
//! 2. the branch problem: **switch** — the same mesh with the ground-state correction, the
//!    trivial branch sampled below and above alpha_c, and the path leaving the bifurcation along
//!    the reflection-symmetric member of the critical eigenvectors; **imperfection** — the mesh's
//!    free face moved by `A cos(m Theta)`, Newton from small alpha (then arclength if asked);
//! 3. the path ([`super::path`]) until a stop condition, every accepted step written to
//!    `<out>/buckle.h5` (+ `.xdmf`, `.csv`) as it completes, so that `--resume` can go on from
//!    the last one;
//! 4. figures (bifurcation diagram, energy ratio, deformed tubes) and the report.
//!
//! Every rank runs all of it on its piece of the mesh (one ghost layer, as `restube eigen`), or on
//! the whole problem where asked for (`--whole-problem`); the report says which. Nothing of the whole mesh's size is kept on a rank:
//! the measures are local sums and maxima, the free face (O(sqrt cells)) is gathered. Rank 0
//! writes: at each accepted step it gathers that step's state, tangent and nodal fields of the
//! whole mesh (global ids, so the file is a whole run's), writes them and lets them go (the
//! report's `output_gather_mib`); `--resume` reads a state on rank 0 and sends each rank its
//! part. A failure on one rank is a failure on all.
use super::branch::{BranchProblem, StabilityCount};
use super::corrector::{Corrector, NewtonSettings, Point, Shared, Tangent};
use super::measures::spectrum_len;
use super::path::{
    Accepted, Event, EventKind, Natural, Observer, Path, PathSettings, Resume, Stop,
};
use super::ContinuationError;
use crate::distributed::Assembler;
use crate::eigen::run::{locate, mesh_spec, Located};
use crate::eigen::setup::piece_assembler;
use crate::eigen::{identify_mode, FeModel};
use crate::fem::Problem;
use crate::mesh::LocalMesh;
use crate::mesh::{radial_imperfection, BoundaryTag, CutCondition, Sector};
use crate::output::branch_figures::{branch_diagram, deformed_tube, ColouredMesh, Curve, Mark};
use crate::output::branch_file::{BranchFile, Column, Layout, RunMesh, StepFields, Stored, Value};
use crate::output::buckle_report::{Bifurcation, BuckleReport, EventRow, Fold, LastState};
use crate::petsc::Petsc;
use crate::petsc::Vector;
use crate::scene::{Scene, Start};
use crate::stability::{critical_amplitude, StabilityProblem, ThresholdSettings};
use std::io::IsTerminal;
use std::path::{Path as FsPath, PathBuf};
use std::time::Instant;

/// What one run is asked to do.
pub struct Request<'a> {
    /// The problem (its faces are taken as clamped: the FE model fixes the other face).
    pub problem: &'a StabilityProblem,
    pub scene: &'a Scene,
    pub m_min: u32,
    pub m_max: u32,
    pub out: &'a FsPath,
    pub resume: bool,
    /// Show progress (rank 0, stderr): a bar on a terminal, else one line per step.
    pub progress: bool,
    /// The plan the scene's `[fe]` came from (`accuracy` given): written into the run file and
    /// checked at the end (`crate::plan::buckle`).
    pub plan: Option<&'a crate::plan::buckle::BucklePlan>,
}

/// The trivial branch is sampled at these fractions of alpha_c (switch).
const TRIVIAL: [f64; 6] = [0.25, 0.5, 0.75, 0.9, 0.99, 1.01];

/// The per-step columns of the run file.
fn layout(spectrum: usize) -> Layout {
    Layout {
        steps: vec![
            Column::integer("step"),
            Column::integer("branch"),
            Column::real("alpha"),
            Column::real("arclength"),
            Column::real("ds"),
            Column::real("ds_next"),
            Column::real("tangent_alpha"),
            Column::real("energy"),
            Column::real("strain_energy"),
            Column::real("e_theo"),
            Column::real("energy_ratio"),
            Column::real("energy_ratio_relative"),
            Column::real("amplitude"),
            Column::integer("dominant_m"),
            Column::integer("newton_iterations"),
            Column::integer("unstable"),
            Column::integer("stable"),
            Column::real("min_det_f"),
            Column::real("max_volume_error"),
            Column::real("seconds"),
        ],
        events: vec![
            Column::integer("kind"),
            Column::real("alpha"),
            Column::real("amplitude"),
            Column::real("arclength"),
            Column::integer("step"),
            Column::integer("unstable_before"),
            Column::integer("unstable_after"),
            Column::real("theta"),
        ],
        spectrum,
    }
}

/// Column indices (the layout's order).
mod col {
    pub const BRANCH: usize = 1;
    pub const ALPHA: usize = 2;
    pub const ARCLENGTH: usize = 3;
    pub const DS: usize = 4;
    pub const DS_NEXT: usize = 5;
    pub const TANGENT_ALPHA: usize = 6;
    pub const ENERGY_RATIO: usize = 10;
    pub const ENERGY_RATIO_RELATIVE: usize = 11;
    pub const AMPLITUDE: usize = 12;
    pub const DOMINANT_M: usize = 13;
    pub const UNSTABLE: usize = 15;
    pub const MIN_DET: usize = 17;
    pub const VOLUME: usize = 18;
}

/// Checks (rank 0) that `dir` is a directory restube can write into; the answer on every rank.
fn prepare_out(petsc: &Petsc, dir: &FsPath) -> Result<(), ContinuationError> {
    let local = if petsc.rank() == 0 {
        crate::output::check_output_dir(dir).map_err(|e| e.to_string())
    } else {
        Ok(())
    };
    match petsc.agree(local) {
        None => Ok(()),
        Some((_, why)) => Err(ContinuationError::Input(why)),
    }
}

/// The run's defining parameters: a resumed run must have the same.
fn fingerprint(req: &Request, scene: &Scene, ranks: i32) -> String {
    let b = &scene.buckle;
    serde_json::json!({
        "potential": req.problem.potential.name(),
        "tube": req.problem.tube,
        "sign": req.problem.sign.name(),
        "fe": scene.fe,
        "start": b.start.name(),
        "imperfection": b.imperfection,
        "arclength": arclength_of(scene),
        "m": scene.modes.m,
        "m_range": [req.m_min, req.m_max],
        "ranks": ranks,
    })
    .to_string()
}

fn arclength_of(scene: &Scene) -> bool {
    scene
        .buckle
        .arclength
        .unwrap_or(scene.buckle.start == Start::Switch)
}

fn settings_of(scene: &Scene, alpha_c: f64) -> PathSettings {
    let b = &scene.buckle;
    let d = PathSettings::default();
    PathSettings {
        ds: b.ds.unwrap_or(d.ds),
        ds_max: b.ds_max.unwrap_or(d.ds_max),
        ds_min: b.ds_min.unwrap_or(d.ds_min),
        max_steps: b.max_steps,
        alpha_max: b.alpha_max.unwrap_or(2.0 * alpha_c.abs()),
        grow: b.step_growth.unwrap_or(d.grow),
        locate_rtol: b.locate_rtol.unwrap_or(d.locate_rtol),
        natural_step: b.alpha_step.unwrap_or(d.natural_step * alpha_c.abs()),
        natural_step_min: d.natural_step_min * alpha_c.abs(),
        ..d
    }
}

/// The reflection-symmetric member of the critical eigenvectors: on the ring, the combination
/// of the cos/sin pair without sin(m Theta) content on the free face; one vector otherwise.
/// Signed so that its cos(m Theta) content is positive. Collective.
fn symmetric_mode(
    model: &mut FeModel,
    vectors: &[Vector],
    m: u32,
    pair: bool,
) -> Result<Vector, ContinuationError> {
    let ring = model.sector.is_none();
    let mut content = |x: &Vector| -> Result<(f64, f64), ContinuationError> {
        let profile = model.face_profile(x)?;
        let (mut c, mut s) = (0.0, 0.0);
        let n = profile.theta.len();
        let segs = if ring { n } else { n - 1 };
        for i in 0..segs {
            let j = (i + 1) % n;
            let (t0, mut t1) = (profile.theta[i], profile.theta[j]);
            if j == 0 {
                t1 += std::f64::consts::TAU;
            }
            let h = 0.5 * (t1 - t0);
            for (t, u) in [(t0, profile.u_r[i]), (t1, profile.u_r[j])] {
                c += h * u * (m as f64 * t).cos();
                s += h * u * (m as f64 * t).sin();
            }
        }
        Ok((c, s))
    };
    let first = vectors
        .first()
        .ok_or_else(|| ContinuationError::Diverged("SLEPc returned no eigenvector".into()))?;
    let mut phi = super::corrector::copy(first)?;
    if pair && vectors.len() >= 2 {
        let ((_, s1), (_, s2)) = (content(&vectors[0])?, content(&vectors[1])?);
        // phi = s2 v0 - s1 v1
        phi.scale(s2)?;
        phi.axpy(-s1, &vectors[1])?;
    }
    let (c, _) = content(&phi)?;
    if c < 0.0 {
        phi.scale(-1.0)?;
    }
    Ok(phi)
}

/// A step as the report and figures keep it.
#[derive(Debug, Clone)]
pub struct Summary {
    /// 0: the trivial branch (sampled), 1: the followed path.
    pub branch: u8,
    pub alpha: f64,
    pub amplitude: f64,
    pub energy_ratio: f64,
    pub unstable: i64,
    pub dominant_m: u32,
    pub min_det: f64,
    pub volume_error: f64,
}

/// A run's steps and events, as its run file keeps them (for figures of one or several runs).
#[derive(Clone)]
pub struct Branch {
    pub label: String,
    pub steps: Vec<Summary>,
    pub events: Vec<Event>,
    /// The run file's attributes (empty for a run not read from a file).
    pub attributes: Vec<(String, Value)>,
}

impl Branch {
    /// The branch of the run file in `out` (`<out>/buckle.h5`).
    pub fn read(out: &FsPath, label: &str) -> Result<Branch, ContinuationError> {
        let (_, stored) = BranchFile::open(&out.join("buckle"), layout(0))?;
        let w = Writer::read_back(&stored);
        Ok(Branch {
            label: label.into(),
            steps: w.summaries,
            events: w.events,
            attributes: stored.attributes,
        })
    }

    /// The run file's attribute `name`.
    pub fn attribute(&self, name: &str) -> Option<&Value> {
        crate::output::branch_file::attribute_in(&self.attributes, name)
    }

    fn curve(&self, branch: u8, label: &str, value: &dyn Fn(&Summary) -> f64) -> Curve {
        let on = || self.steps.iter().filter(|s| s.branch == branch);
        Curve {
            label: label.into(),
            alpha: on().map(|s| s.alpha).collect(),
            value: on().map(value).collect(),
            stable: on().map(|s| s.unstable == 0).collect(),
        }
    }
}

/// The bifurcation diagram (amplitude against alpha: trivial branches, paths, their events) and
/// the energy ratio of `branches`, into `<dir>/<name>_bifurcation` and `<dir>/<name>_energy_ratio`
/// (PNG and SVG).
pub fn branch_figures(
    branches: &[Branch],
    dir: &FsPath,
    name: &str,
    title: &str,
) -> Result<Vec<PathBuf>, ContinuationError> {
    let mut curves = Vec::new();
    let mut ratios = Vec::new();
    let mut marks = Vec::new();
    for b in branches {
        if b.steps.iter().any(|s| s.branch == 0) {
            curves.push(b.curve(0, &format!("{}: trivial branch", b.label), &|s| s.amplitude));
        }
        curves.push(b.curve(1, &b.label, &|s| s.amplitude));
        ratios.push(b.curve(1, &b.label, &|s| s.energy_ratio));
        marks.extend(b.events.iter().map(|e| Mark {
            label: e.kind.name().to_string(),
            alpha: e.alpha,
            value: if e.amplitude.is_finite() {
                e.amplitude
            } else {
                0.0
            },
        }));
    }
    let mut files = branch_diagram(
        &dir.join(format!("{name}_bifurcation")),
        &format!("{title}: amplitude"),
        "A = max - min radius of the free face",
        &curves,
        &marks,
    )?;
    files.extend(branch_diagram(
        &dir.join(format!("{name}_energy_ratio")),
        &format!("{title}: energy ratio"),
        "E / E_theo",
        &ratios,
        &[],
    )?);
    Ok(files)
}

/// Writes accepted steps and events (rank 0) and keeps their summaries.
struct Writer {
    /// None when only reading a run file back.
    petsc: Option<Petsc>,
    file: Option<BranchFile>,
    summaries: Vec<Summary>,
    events: Vec<Event>,
    first_ratio: Option<f64>,
    started: Instant,
    bar: Option<indicatif::ProgressBar>,
    lines: bool,
    /// The most bytes of gathered output rank 0 held at once.
    gathered_bytes: usize,
}

impl Writer {
    /// A writer holding the steps and events of a run file read back (it writes nothing).
    fn read_back(stored: &Stored) -> Writer {
        let mut w = Writer {
            petsc: None,
            file: None,
            summaries: Vec::new(),
            events: Vec::new(),
            first_ratio: None,
            started: Instant::now(),
            bar: None,
            lines: false,
            gathered_bytes: 0,
        };
        w.restore(stored);
        w
    }

    fn new(petsc: &Petsc, file: Option<BranchFile>, progress: bool, max_steps: usize) -> Writer {
        let root = petsc.rank() == 0;
        let terminal = std::io::stderr().is_terminal();
        let bar = (progress && root && terminal).then(|| {
            let b = indicatif::ProgressBar::new(max_steps as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{spinner} step {pos}/{len} {msg} [{elapsed}]",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
            );
            b
        });
        Writer {
            petsc: Some(petsc.clone()),
            file,
            summaries: Vec::new(),
            events: Vec::new(),
            first_ratio: None,
            started: Instant::now(),
            bar,
            lines: progress && root && !terminal,
            gathered_bytes: 0,
        }
    }

    /// `local` (rank 0's write) agreed over the ranks.
    fn agreed(&self, local: Result<(), ContinuationError>) -> Result<(), ContinuationError> {
        let Some(petsc) = &self.petsc else {
            return local;
        };
        match petsc.agree(local.map_err(|e| e.to_string())) {
            None => Ok(()),
            Some((rank, why)) => Err(ContinuationError::Output(crate::output::OutputError::Io {
                path: self
                    .file
                    .as_ref()
                    .map_or_else(PathBuf::new, |f| f.h5_path().to_path_buf()),
                source: std::io::Error::other(format!("rank {rank}: {why}")),
            })),
        }
    }

    fn restore(&mut self, stored: &Stored) {
        for row in &stored.steps {
            self.summaries.push(Summary {
                branch: row[col::BRANCH] as u8,
                alpha: row[col::ALPHA],
                amplitude: row[col::AMPLITUDE],
                energy_ratio: row[col::ENERGY_RATIO],
                unstable: row[col::UNSTABLE] as i64,
                dominant_m: row[col::DOMINANT_M] as u32,
                min_det: row[col::MIN_DET],
                volume_error: row[col::VOLUME],
            });
            if row[col::BRANCH] == 1.0 && self.first_ratio.is_none() {
                let (r, rel) = (row[col::ENERGY_RATIO], row[col::ENERGY_RATIO_RELATIVE]);
                self.first_ratio = Some(r / rel);
            }
        }
        for e in &stored.events {
            if let Some(kind) = EventKind::from_code(e[0] as i64) {
                self.events.push(Event {
                    kind,
                    alpha: e[1],
                    amplitude: e[2],
                    arclength: e[3],
                    step: e[4] as usize,
                    unstable_before: e[5] as i64,
                    unstable_after: e[6] as i64,
                    theta: e[7].is_finite().then_some(e[7]),
                });
            }
        }
    }

    fn finish(&mut self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Observer for Writer {
    fn accepted(
        &mut self,
        a: &Accepted,
        problem: &mut BranchProblem,
    ) -> Result<(), ContinuationError> {
        // The step's state, tangent and fields of the whole mesh, on rank 0 (collective).
        let fields = problem.gather_fields(&a.point.x)?;
        let state = problem.asm.gather_to_root(&a.point.x)?;
        let tangent = match a.tangent {
            Some(t) => problem.asm.gather_to_root(&t.x)?,
            None => state.as_ref().map(|x| vec![0.0; x.len()]),
        };
        let m = &a.evaluated.measures;
        let ratio = m.energy_ratio();
        if a.branch == 1 && self.first_ratio.is_none() {
            self.first_ratio = Some(ratio);
        }
        let step = self.summaries.len();
        let row = [
            step as f64,
            a.branch as f64,
            a.point.alpha,
            a.arclength,
            a.ds,
            a.ds_next,
            a.tangent.map_or(f64::NAN, |t| t.alpha),
            m.energy,
            m.strain_energy,
            m.e_theo,
            ratio,
            ratio / self.first_ratio.unwrap_or(ratio),
            m.amplitude,
            m.dominant_m as f64,
            a.iterations as f64,
            a.evaluated.unstable as f64,
            f64::from(u8::from(a.evaluated.unstable == 0)),
            m.min_det_f,
            m.max_volume_error,
            self.started.elapsed().as_secs_f64(),
        ];
        let local = match (&mut self.file, &fields, &state, &tangent) {
            (Some(f), Some(fields), Some(state), Some(tangent)) => {
                let bytes = 8 * (state.len() + tangent.len())
                    + 8 * (4 * fields.nodes.len() + fields.pressure.len())
                    + fields.cells.iter().map(|c| 8 * c.len() + 24).sum::<usize>();
                self.gathered_bytes = self.gathered_bytes.max(bytes);
                f.append(
                    &row,
                    &m.spectrum,
                    &StepFields {
                        displacement: &fields.displacement,
                        pressure: &fields.pressure,
                        raw: vec![("state", state), ("tangent", tangent)],
                    },
                )
                .map_err(ContinuationError::from)
            }
            (Some(_), ..) => Err(ContinuationError::Input(
                "rank 0 gathered no state to write".into(),
            )),
            _ => Ok(()),
        };
        drop((fields, state, tangent));
        self.agreed(local)?;
        self.summaries.push(Summary {
            branch: a.branch,
            alpha: a.point.alpha,
            amplitude: m.amplitude,
            energy_ratio: ratio,
            unstable: a.evaluated.unstable,
            dominant_m: m.dominant_m,
            min_det: m.min_det_f,
            volume_error: m.max_volume_error,
        });
        let msg = format!(
            "alpha = {:+.6e}  A = {:.4e}  m = {}  unstable = {}  Newton {}  ds = {:.2e}",
            a.point.alpha, m.amplitude, m.dominant_m, a.evaluated.unstable, a.iterations, a.ds
        );
        if let Some(b) = &self.bar {
            b.set_position(step as u64 + 1);
            b.set_message(msg);
        } else if self.lines {
            eprintln!("restube buckle: step {step}: {msg}");
        }
        Ok(())
    }

    fn event(&mut self, e: &Event) -> Result<(), ContinuationError> {
        let row = [
            e.kind.code() as f64,
            e.alpha,
            e.amplitude,
            e.arclength,
            e.step as f64,
            e.unstable_before as f64,
            e.unstable_after as f64,
            e.theta.unwrap_or(f64::NAN),
        ];
        let local = match &mut self.file {
            Some(f) => f.add_event(&row).map_err(ContinuationError::from),
            None => Ok(()),
        };
        self.agreed(local)?;
        if self.lines {
            eprintln!(
                "restube buckle: {} at alpha = {:+.10e}, A = {:.4e}",
                e.kind.name(),
                e.alpha,
                e.amplitude
            );
        }
        self.events.push(*e);
        Ok(())
    }
}

/// The attributes of the run file.
fn attributes(
    req: &Request,
    scene: &Scene,
    model: &FeModel,
    fp: &str,
    bif: &Bifurcation,
    mesh: &str,
) -> Vec<(&'static str, Value)> {
    let p = req.problem;
    vec![
        ("potential", Value::Text(p.potential.name())),
        ("ratio", Value::Real(p.tube.ratio())),
        ("r_inner", Value::Real(p.tube.r_inner)),
        ("r_outer", Value::Real(p.tube.r_outer)),
        ("mu", Value::Real(p.tube.mu)),
        ("sign", Value::Text(p.sign.name().into())),
        ("element", Value::Text(scene.fe.element.name().into())),
        ("mesh", Value::Text(mesh.into())),
        ("dofs", Value::Integer(model.num_dofs() as i64)),
        ("cells", Value::Integer(model.num_cells() as i64)),
        ("start", Value::Text(scene.buckle.start.name().into())),
        ("imperfection", Value::Real(scene.buckle.imperfection)),
        ("mirror", Value::Integer(i64::from(scene.fe.mirror))),
        // The sector the mesh covers (0: the whole ring), to draw the ring back from the file.
        (
            "sector_k",
            Value::Integer(model.problem().mesh.sector.map_or(0, |s| s.k as i64)),
        ),
        (
            "sector_cut",
            Value::Text(
                match model.problem().mesh.sector.map(|s| s.cut) {
                    Some(CutCondition::Mirror) => "mirror",
                    Some(CutCondition::Periodic) => "periodic",
                    None => "none",
                }
                .into(),
            ),
        ),
        ("m", Value::Integer(bif.m as i64)),
        ("alpha_c", Value::Real(bif.alpha)),
        ("eigen_alpha", Value::Real(bif.eigen_alpha)),
        (
            "riccati_alpha",
            Value::Real(bif.riccati_alpha.unwrap_or(f64::NAN)),
        ),
        ("fingerprint", Value::Text(fp.into())),
    ]
    .into_iter()
    .chain(
        req.plan
            .map(crate::plan::buckle::attributes)
            .unwrap_or_default(),
    )
    .collect()
}

/// The branch problem on this rank (its piece, or the whole problem): the perfect mesh (switch)
/// or the imperfect one. Collective.
fn branch_problem(
    petsc: &Petsc,
    model: FeModel,
    scene: &Scene,
    m: u32,
    alpha: f64,
    alpha_c: f64,
) -> Result<BranchProblem, ContinuationError> {
    let FeModel {
        asm,
        ids,
        assembly,
        mut material,
        free_face,
        clamped_face,
        penalty,
        ..
    } = model;
    material.alpha = alpha;
    let (asm, ground) = match scene.buckle.start {
        Start::Switch => {
            // On the ring, fix the rotation of the pattern (the reflection-symmetric branch has
            // u_Theta = 0 on Theta = 0): without it the bordered matrix is nearly singular along
            // the rotated copy of the state. Each piece holds the part of the ray it has.
            let asm = match asm.problem().mesh.sector {
                Some(_) => asm,
                None => {
                    let mut held = 0;
                    let asm = asm.rebuilt(|p| p.fix_rotation_of_piece().map(|h| held = h))?;
                    if petsc.sum(held as f64) == 0.0 {
                        return Err(ContinuationError::Input(
                            "no mesh vertex lies on the ray Theta = 0 to fix the rotation".into(),
                        ));
                    }
                    asm
                }
            };
            (asm, true)
        }
        Start::Imperfection => {
            let radius = |t: BoundaryTag| {
                if t == BoundaryTag::Inner {
                    material.tube.r_inner
                } else {
                    material.tube.r_outer
                }
            };
            let a = scene.buckle.imperfection * material.tube.r_inner;
            let moved = radial_imperfection(
                &asm.problem().mesh,
                m,
                a,
                radius(free_face),
                radius(clamped_face),
            );
            let status = moved.as_ref().map(|_| ()).map_err(|e| e.to_string());
            if let Some((rank, why)) = petsc.agree(status) {
                return Err(ContinuationError::Input(format!("rank {rank}: {why}")));
            }
            let mesh = moved?;
            let (kind, partition) = (asm.problem().kind(), asm.problem().partition.clone());
            drop(asm);
            let asm = match &ids {
                None => {
                    let mut moved =
                        Problem::new(mesh, kind, &material, partition, &[clamped_face])?;
                    moved.set_penalty(penalty)?;
                    Assembler::new(petsc, moved)?
                }
                Some(ids) => {
                    let piece = LocalMesh {
                        mesh,
                        partition,
                        ids: ids.clone(),
                    };
                    piece_assembler(petsc, piece, kind, &material, clamped_face, None, penalty)?.0
                }
            };
            (asm, false)
        }
    };
    BranchProblem::new(
        petsc, asm, ids, assembly, material, ground, alpha_c, free_face,
    )
}

/// Runs `restube buckle` for one problem (see the module docs). Collective.
pub fn run(petsc: &Petsc, req: &Request) -> Result<BuckleReport, ContinuationError> {
    let started = Instant::now();
    prepare_out(petsc, req.out)?;
    // The mesh as `restube eigen` makes it (a mirror half-wavelength sector made explicit).
    let mut scene = req.scene.clone();
    scene.fe = mesh_spec(req.problem, &scene, req.m_min, req.m_max)?;
    let stem = req.out.join("buckle");
    let fp = fingerprint(req, &scene, petsc.size());
    if req.resume {
        return resume(petsc, req, &scene, &stem, &fp, started);
    }

    // 1. The threshold on the perfect mesh.
    let Located { mut ops, found, .. } = locate(
        petsc,
        req.problem,
        &scene,
        (req.m_min, req.m_max),
        true,
        false,
    )?;
    let id = identify_mode(&mut ops.model, &found.last.lambdas, &found.vectors)?;
    let m = scene.modes.m.unwrap_or(id.m);
    let riccati = critical_amplitude(
        &req.problem.with_m(id.m.max(2)),
        &ThresholdSettings::for_scene_bound(scene.alpha_max, crate::stability::DEFAULT_ACCURACY),
    )
    .ok()
    .flatten()
    .map(|a| a * req.problem.sign.factor());
    let bif = Bifurcation {
        alpha: found.alpha,
        m: id.m,
        eigen_alpha: found.alpha,
        riccati_alpha: riccati,
    };
    let mut model = ops.into_model();
    let mesh = model.describe_mesh(&scene.fe);
    // The start direction, in the dof layout (the branch problem's: the same numbering).
    let phi = match scene.buckle.start {
        Start::Switch => Some(symmetric_mode(
            &mut model,
            &found.vectors,
            id.m,
            id.multiplicity >= 2,
        )?),
        Start::Imperfection => None,
    };
    let attrs = attributes(req, &scene, &model, &fp, &bif, &mesh);
    let sign = req.problem.sign.factor();
    let settings = settings_of(&scene, found.alpha);
    let alpha0 = match scene.buckle.start {
        Start::Switch => found.alpha,
        Start::Imperfection => sign * settings.natural_step,
    };
    let sector = model.problem().mesh.sector;
    let mut branch = branch_problem(petsc, model, &scene, m, alpha0, found.alpha)?;

    // 2. The run file (its mesh gathered on rank 0).
    let spectrum = spectrum_len(&branch);
    let zero = branch.asm.vector()?;
    let fields = branch.gather_fields(&zero)?;
    drop(zero);
    let file = fields.map(|f| -> Result<BranchFile, ContinuationError> {
        Ok(BranchFile::create(
            &stem,
            &RunMesh {
                nodes: &f.nodes,
                cells: &f.cells,
            },
            &attrs,
            layout(spectrum),
        )?)
    });
    let file = match petsc.agree(file.as_ref().map_or(Ok(()), |f| {
        f.as_ref().map(|_| ()).map_err(|e| e.to_string())
    })) {
        None => file.map(|f| f.expect("agreed")),
        Some((_, why)) => {
            return Err(ContinuationError::Input(format!(
                "cannot create the run file: {why}"
            )))
        }
    };
    let mut writer = Writer::new(petsc, file, req.progress, settings.max_steps);

    // 3. The path.
    let samples = if scene.buckle.start == Start::Switch {
        TRIVIAL.len()
    } else {
        0
    };
    let walk = |path: &mut Path, writer: &mut Writer| -> Result<Stop, ContinuationError> {
        let zero = path.corrector.problem().asm.vector()?;
        match scene.buckle.start {
            Start::Switch => {
                let mut counts = Vec::new();
                for f in TRIVIAL {
                    let point = Point {
                        x: super::corrector::copy(&zero)?,
                        alpha: f * found.alpha,
                    };
                    let ev = path.evaluate(&point)?;
                    counts.push(ev.unstable);
                    let a = Accepted {
                        point: &point,
                        tangent: None,
                        evaluated: &ev,
                        iterations: 0,
                        ds: 0.0,
                        ds_next: 0.0,
                        arclength: 0.0,
                        branch: 0,
                    };
                    writer.accepted(&a, &mut path.corrector.problem())?;
                    path.steps += 1;
                }
                let n = TRIVIAL.len();
                writer.event(&Event {
                    kind: EventKind::Bifurcation,
                    alpha: found.alpha,
                    amplitude: 0.0,
                    arclength: 0.0,
                    step: n - 2,
                    unstable_before: counts[n - 2],
                    unstable_after: counts[n - 1],
                    theta: None,
                })?;
                let mut t = super::corrector::copy(phi.as_ref().expect("switch has a mode"))?;
                let norm = path.corrector.problem().inner(&t, &t)?.sqrt();
                t.scale(1.0 / norm)?;
                let start = Resume {
                    point: Point {
                        x: super::corrector::copy(&zero)?,
                        alpha: found.alpha,
                    },
                    tangent: Tangent { x: t, alpha: 0.0 },
                    ds: settings.ds,
                    arclength: 0.0,
                    steps: path.steps,
                    unstable: None,
                };
                path.arclength(start, writer)
            }
            Start::Imperfection => {
                match path.natural_start(alpha0, &zero, sign * settings.natural_step, writer)? {
                    Err(stop) => Ok(stop),
                    Ok(natural) => {
                        natural_then_arclength(path, natural, arclength_of(&scene), sign, writer)
                    }
                }
            }
        }
    };
    let course = Course {
        branch,
        settings,
        sector,
        steps: 0,
        samples,
        bif,
        mesh,
        resumed: false,
    };
    follow(petsc, req, &scene, course, &mut writer, started, walk)
}

/// What a path is followed on: the problem, the settings, where it starts counting.
struct Course {
    branch: BranchProblem,
    settings: PathSettings,
    sector: Option<Sector>,
    /// Steps already recorded, and how many of them are trivial-branch samples.
    steps: usize,
    samples: usize,
    bif: Bifurcation,
    mesh: String,
    resumed: bool,
}

/// The correctors and the stability count on the course's problem, `walk` along the path, then
/// the stop recorded, the figures drawn and the report made. Collective.
fn follow(
    petsc: &Petsc,
    req: &Request,
    scene: &Scene,
    course: Course,
    writer: &mut Writer,
    started: Instant,
    walk: impl FnOnce(&mut Path, &mut Writer) -> Result<Stop, ContinuationError>,
) -> Result<BuckleReport, ContinuationError> {
    let Course {
        branch,
        settings,
        sector,
        steps,
        samples,
        bif,
        mesh,
        resumed,
    } = course;
    let shared = Shared::new(branch)?;
    let newton = NewtonSettings {
        solver: scene.buckle.solver.unwrap_or_default(),
        ..NewtonSettings::default()
    };
    let mut corrector = Corrector::new(&shared, newton)?;
    let stability = StabilityCount::new(
        &shared.problem.borrow(),
        scene.buckle.count_shift.unwrap_or(0.0),
    )?;
    let mut path = Path {
        corrector: &mut corrector,
        stability,
        settings,
        steps,
        samples,
    };
    let stop = walk(&mut path, writer)?;
    drop(path);
    let problem = shared.problem.borrow();
    finish(
        petsc, req, scene, writer, &problem, sector, stop, bif, mesh, resumed, started,
    )
}

/// Goes on with the run in `<stem>.h5` from its last completed step. Collective.
fn resume(
    petsc: &Petsc,
    req: &Request,
    scene: &Scene,
    stem: &FsPath,
    fp: &str,
    started: Instant,
) -> Result<BuckleReport, ContinuationError> {
    // Rank 0 reads; everything the ranks need is broadcast.
    let probe_spectrum = 0;
    let opened = if petsc.rank() == 0 {
        Some(BranchFile::open(stem, layout(probe_spectrum)))
    } else {
        None
    };
    let mut why = String::new();
    if let Some(Err(e)) = &opened {
        why = e.to_string();
    }
    if let Some(Ok((_, stored))) = &opened {
        match stored.attribute("fingerprint") {
            Some(Value::Text(t)) if t == fp => {}
            Some(Value::Text(t)) => {
                why = format!(
                    "{} was made by another run ({t}); this one is {fp}",
                    stem.with_extension("h5").display()
                )
            }
            _ => why = "the run file has no fingerprint".into(),
        }
        if stored.steps.is_empty() {
            why = "the run file holds no completed step".into();
        }
    }
    petsc.broadcast_text(&mut why);
    if !why.is_empty() {
        return Err(ContinuationError::Resume(why));
    }
    let (file, stored) = match opened {
        Some(Ok((f, s))) => (Some(f), Some(s)),
        _ => (None, None),
    };
    // The scalars every rank needs: the last two rows, the bifurcation, the step count.
    let mut head: Vec<f64> = match &stored {
        Some(s) => {
            let a = |n: &str| match s.attribute(n) {
                Some(Value::Real(v)) => *v,
                Some(Value::Integer(v)) => *v as f64,
                _ => f64::NAN,
            };
            let last = s.steps.last().expect("checked").clone();
            let before = s
                .steps
                .len()
                .checked_sub(2)
                .map(|i| s.steps[i].clone())
                .unwrap_or_else(|| last.clone());
            let mut v = vec![
                s.steps.len() as f64,
                a("m"),
                a("alpha_c"),
                a("eigen_alpha"),
                a("riccati_alpha"),
            ];
            v.extend(last);
            v.extend(before);
            v
        }
        None => Vec::new(),
    };
    petsc.broadcast(&mut head);
    let ncol = layout(0).steps.len();
    let (steps, m, alpha_c, eigen_alpha, riccati) =
        (head[0] as usize, head[1] as u32, head[2], head[3], head[4]);
    let last = head[5..5 + ncol].to_vec();
    let before = head[5 + ncol..5 + 2 * ncol].to_vec();
    // Read on rank 0 (which holds the file) and sent to every rank: whether the stored path ended
    // for good decides, on every rank alike, whether the walk goes on (a rank that went on alone
    // would wait forever in the next collective call).
    let mut stop_text = stored
        .as_ref()
        .and_then(|s| match s.attribute("stop") {
            Some(Value::Text(t)) => Some(t.clone()),
            _ => None,
        })
        .unwrap_or_default();
    petsc.broadcast_text(&mut stop_text);
    let stored_stop = (!stop_text.is_empty()).then_some(stop_text);
    // The states are read on rank 0 and sent to the ranks' pieces once the problem is built.
    let raw = |step: usize, name: &str| -> Result<Option<Vec<f64>>, ContinuationError> {
        let read = file.as_ref().map(|f| f.read_raw(step, name));
        let status = match &read {
            Some(Err(e)) => Err(e.to_string()),
            _ => Ok(()),
        };
        if let Some((_, why)) = petsc.agree(status) {
            return Err(ContinuationError::Resume(why));
        }
        Ok(read.map(|r| r.expect("agreed")))
    };
    let bif = Bifurcation {
        alpha: alpha_c,
        m,
        eigen_alpha,
        riccati_alpha: riccati.is_finite().then_some(riccati),
    };
    let model = FeModel::new(
        petsc,
        &req.problem.potential,
        &req.problem.tube,
        req.problem.sign,
        req.problem.wrinkling_face(),
        &scene.fe,
        last[col::ALPHA],
        false,
    )?;
    let mesh = model.describe_mesh(&scene.fe);
    let sector = model.problem().mesh.sector;
    let settings = settings_of(scene, alpha_c);
    let branch = branch_problem(petsc, model, scene, m, last[col::ALPHA], alpha_c)?;
    // Each state on rank 0 (one at a time), sent out to the pieces.
    let vector = |step: usize, name: &str| -> Result<Vector, ContinuationError> {
        let x = raw(step, name)?;
        branch.asm.vector_from_root(x.as_deref()).map_err(|e| {
            ContinuationError::Resume(format!(
                "the run file's {name} of step {step} does not fit the {} dofs: {e}",
                branch.num_dofs()
            ))
        })
    };
    let x_last = vector(steps - 1, "state")?;
    let t_last = vector(steps - 1, "tangent")?;
    let x_before = vector(steps.saturating_sub(2), "state")?;
    let mut writer = Writer::new(petsc, file, req.progress, settings.max_steps);
    // Every rank restores the same table (decisions and the report use it).
    let table = |rows: Option<&Vec<Vec<f64>>>, width: usize| -> Vec<Vec<f64>> {
        let mut flat: Vec<f64> = rows
            .map(|r| r.iter().flatten().copied().collect())
            .unwrap_or_default();
        petsc.broadcast(&mut flat);
        flat.chunks(width).map(|c| c.to_vec()).collect()
    };
    let steps_table = table(stored.as_ref().map(|s| &s.steps), layout(0).steps.len());
    let events_table = table(stored.as_ref().map(|s| &s.events), layout(0).events.len());
    writer.restore(&Stored {
        attributes: Vec::new(),
        steps: steps_table,
        spectra: Vec::new(),
        events: events_table,
    });
    let samples = writer.summaries.iter().filter(|s| s.branch == 0).count();
    let terminal = matches!(
        stored_stop.as_deref(),
        Some("self_contact") | Some("inverted")
    );
    let walk = |path: &mut Path, writer: &mut Writer| -> Result<Stop, ContinuationError> {
        if terminal {
            return Ok(match stored_stop.as_deref() {
                Some("self_contact") => Stop::SelfContact { theta: f64::NAN },
                _ => Stop::Inverted,
            });
        }
        if last[col::TANGENT_ALPHA].is_finite() {
            let start = Resume {
                point: Point {
                    x: super::corrector::copy(&x_last)?,
                    alpha: last[col::ALPHA],
                },
                tangent: Tangent {
                    x: super::corrector::copy(&t_last)?,
                    alpha: last[col::TANGENT_ALPHA],
                },
                ds: last[col::DS_NEXT],
                arclength: last[col::ARCLENGTH],
                steps,
                unstable: Some(last[col::UNSTABLE] as i64),
            };
            return path.arclength(start, writer);
        }
        let previous =
            if steps >= 2 && before[col::BRANCH] == 1.0 && before[col::ALPHA] != last[col::ALPHA] {
                Some(Point {
                    x: super::corrector::copy(&x_before)?,
                    alpha: before[col::ALPHA],
                })
            } else {
                None
            };
        let natural = Natural {
            previous,
            current: Point {
                x: super::corrector::copy(&x_last)?,
                alpha: last[col::ALPHA],
            },
            d: last[col::DS_NEXT],
            d_previous: if last[col::DS] != 0.0 {
                last[col::DS]
            } else {
                last[col::DS_NEXT]
            },
            unstable: last[col::UNSTABLE] as i64,
            arclength: last[col::ARCLENGTH],
        };
        natural_then_arclength(
            path,
            natural,
            arclength_of(scene),
            req.problem.sign.factor(),
            writer,
        )
    };
    let course = Course {
        branch,
        settings,
        sector,
        steps,
        samples,
        bif,
        mesh,
        resumed: true,
    };
    follow(petsc, req, scene, course, &mut writer, started, walk)
}

/// Newton in alpha from `natural`; with `arclength`, pseudo-arclength takes over at the first
/// failed Newton solve (the tangent there from the alpha direction `sign`). Collective.
fn natural_then_arclength(
    path: &mut Path,
    natural: Natural,
    arclength: bool,
    sign: f64,
    writer: &mut Writer,
) -> Result<Stop, ContinuationError> {
    match path.natural(natural, arclength, writer)? {
        Ok(stop) => Ok(stop),
        Err(natural) => {
            let zero = path.corrector.problem().asm.vector()?;
            let tangent = path.corrector.tangent(
                &natural.current,
                &Tangent {
                    x: zero,
                    alpha: sign,
                },
            )?;
            let start = Resume {
                point: natural.current,
                tangent,
                ds: path.settings.ds,
                arclength: natural.arclength,
                steps: path.steps,
                unstable: Some(natural.unstable),
            };
            path.arclength(start, writer)
        }
    }
}

/// The stop recorded, the figures drawn, the report made. Collective.
#[allow(clippy::too_many_arguments)]
fn finish(
    petsc: &Petsc,
    req: &Request,
    scene: &Scene,
    writer: &mut Writer,
    problem: &BranchProblem,
    sector: Option<Sector>,
    stop: Stop,
    bif: Bifurcation,
    mesh: String,
    resumed: bool,
    started: Instant,
) -> Result<BuckleReport, ContinuationError> {
    writer.finish();
    let stop_message = match &stop {
        Stop::MinStep(why) => format!("the corrector failed at the smallest step: {why}"),
        Stop::SelfContact { theta } if theta.is_finite() => {
            format!("the free face touches itself at theta = {theta:.4} rad: a crease")
        }
        Stop::SelfContact { .. } => "the free face touches itself: a crease".into(),
        Stop::Inverted => "an element inverts (det F <= 0) beyond the last step".into(),
        Stop::AlphaMax => format!(
            "|alpha| reached alpha_max = {}",
            settings_of(scene, bif.alpha).alpha_max
        ),
        Stop::MaxSteps => format!("{} steps (max_steps)", scene.buckle.max_steps),
    };
    let alpha_at_amplitude = alpha_at_amplitude(
        &writer.summaries,
        crate::plan::buckle::AMPLITUDE_OVER_RI * req.problem.tube.r_inner,
    );
    // The busiest rank's CPU seconds and the ranks' summed peak memory (collective).
    let cpu = crate::distributed::memory::cpu_seconds();
    let cpu_seconds = (petsc.sum(if cpu.is_some() { 0.0 } else { 1.0 }) == 0.0)
        .then(|| petsc.max(cpu.unwrap_or(0.0)));
    let rss = crate::distributed::memory::peak_rss_bytes();
    let known = petsc.sum(if rss.is_some() { 0.0 } else { 1.0 }) == 0.0;
    let mib = |b: f64| b / (1024.0 * 1024.0);
    let peak_memory_mib = known.then(|| mib(petsc.sum(rss.unwrap_or(0) as f64)));
    let per_rank = petsc.gather(&[rss.unwrap_or(0) as f64], true);
    let peak_memory_mib_per_rank = match known {
        true => per_rank.into_iter().map(mib).collect(),
        false => Vec::new(),
    };
    let output_gather_mib = mib(petsc.max(writer.gathered_bytes as f64));
    let figures = if petsc.rank() == 0 {
        let local = (|| -> Result<Vec<String>, ContinuationError> {
            let f = writer.file.as_ref().expect("rank 0 writes");
            f.set_attribute("stop", &Value::Text(stop.name().into()))?;
            f.set_attribute("stop_message", &Value::Text(stop_message.clone()))?;
            f.set_attribute(
                "alpha_at_amplitude",
                &Value::Real(alpha_at_amplitude.unwrap_or(f64::NAN)),
            )?;
            Ok(draw(req, writer, sector, &bif)?
                .iter()
                .map(|p| p.display().to_string())
                .collect())
        })();
        Some(local)
    } else {
        None
    };
    let agreed = petsc.agree(match &figures {
        Some(Err(e)) => Err(e.to_string()),
        _ => Ok(()),
    });
    if let Some((rank, why)) = agreed {
        return Err(ContinuationError::Input(format!("rank {rank}: {why}")));
    }
    let path: Vec<&Summary> = writer.summaries.iter().filter(|s| s.branch == 1).collect();
    let fold = writer
        .events
        .iter()
        .find(|e| e.kind == EventKind::Fold)
        .map(|e| Fold {
            alpha: e.alpha,
            amplitude: e.amplitude,
        });
    let (direction, exponent) = direction(scene.buckle.start, &path, &writer.events, &bif);
    let p = req.problem;
    let files = writer.file.as_ref().map(|f| {
        (
            f.h5_path().display().to_string(),
            f.xdmf_path().display().to_string(),
            f.csv_path().display().to_string(),
        )
    });
    let (h5, xdmf, csv) = files.unwrap_or_default();
    let mut report = BuckleReport {
        potential: p.potential.name(),
        ratio: p.tube.ratio(),
        r_inner: p.tube.r_inner,
        r_outer: p.tube.r_outer,
        mu: p.tube.mu,
        sign: p.sign.name(),
        faces: "clamped",
        wrinkling_face: p.wrinkling_face().name(),
        clamped_face: p.wrinkling_face().other().name(),
        element: scene.fe.element.name(),
        mesh,
        cells: problem.num_cells(),
        dofs: problem.num_dofs(),
        ranks: petsc.size() as usize,
        assembly: problem.assembly.clone(),
        start: scene.buckle.start.name(),
        arclength: arclength_of(scene),
        mirror: scene.fe.mirror,
        imperfection: (scene.buckle.start == Start::Imperfection)
            .then_some(scene.buckle.imperfection),
        bifurcation: bif,
        direction,
        exponent,
        fold,
        events: writer
            .events
            .iter()
            .map(|e| EventRow {
                kind: e.kind.name().to_string(),
                alpha: e.alpha,
                amplitude: e.amplitude,
                arclength: e.arclength,
                step: e.step,
                unstable_before: e.unstable_before,
                unstable_after: e.unstable_after,
                theta: e.theta,
            })
            .collect(),
        steps: writer.summaries.iter().filter(|s| s.branch == 1).count(),
        samples: writer.summaries.iter().filter(|s| s.branch == 0).count(),
        stop: stop.name(),
        stop_message,
        last: writer.summaries.last().map(|s| LastState {
            alpha: s.alpha,
            amplitude: s.amplitude,
            unstable: s.unstable,
            dominant_m: s.dominant_m,
            min_det_f: s.min_det,
            max_volume_error: s.volume_error,
        }),
        resumed,
        h5,
        xdmf,
        csv,
        figures: figures.and_then(|f| f.ok()).unwrap_or_default(),
        seconds: started.elapsed().as_secs_f64(),
        cpu_seconds,
        peak_memory_mib,
        peak_memory_mib_per_rank,
        output_gather_mib,
        alpha_at_amplitude,
        plan: None,
    };
    if let Some(plan) = req.plan {
        let summary = crate::plan::buckle::check(plan, &report);
        let written = match writer.file.as_ref() {
            Some(f) => crate::plan::buckle::check_attributes(&summary)
                .iter()
                .try_for_each(|(name, v)| f.set_attribute(name, v))
                .map_err(|e| e.to_string()),
            None => Ok(()),
        };
        if let Some((rank, why)) = petsc.agree(written) {
            return Err(ContinuationError::Input(format!("rank {rank}: {why}")));
        }
        report.plan = Some(summary);
    }
    Ok(report)
}

/// alpha where the followed branch (branch 1) first reaches the amplitude `level`, linear
/// between the two steps around the crossing.
fn alpha_at_amplitude(steps: &[Summary], level: f64) -> Option<f64> {
    let path: Vec<(f64, f64)> = steps
        .iter()
        .filter(|s| s.branch == 1 && s.amplitude.is_finite())
        .map(|s| (s.amplitude, s.alpha))
        .collect();
    let i = (1..path.len()).find(|&i| {
        (path[i - 1].0 - level) * (path[i].0 - level) <= 0.0 && path[i - 1].0 != path[i].0
    })?;
    let ((a0, x0), (a1, x1)) = (path[i - 1], path[i]);
    Some(x0 + (x1 - x0) * (level - a0) / (a1 - a0))
}

/// Sub- or supercritical, and the exponent p of |alpha - alpha_c| ~ A^p over the first path steps
/// (before any fold), by least squares in logs.
fn direction(
    start: Start,
    path: &[&Summary],
    events: &[Event],
    bif: &Bifurcation,
) -> (Option<&'static str>, Option<f64>) {
    let ac = bif.alpha;
    match start {
        Start::Switch => {
            let fold_alpha = events
                .iter()
                .find(|e| e.kind == EventKind::Fold)
                .map(|e| e.alpha);
            let early: Vec<(f64, f64)> = path
                .iter()
                .take_while(|s| {
                    fold_alpha.is_none_or(|f| (s.alpha - ac).abs() < 0.5 * (f - ac).abs())
                })
                .take(4)
                .filter(|s| s.amplitude > 0.0 && s.alpha != ac)
                .map(|s| (s.amplitude.ln(), (s.alpha - ac).abs().ln()))
                .collect();
            let dir = path.first().map(|s| {
                if (s.alpha.abs() - ac.abs()) < 0.0 {
                    "subcritical"
                } else {
                    "supercritical"
                }
            });
            let p = (early.len() >= 3).then(|| {
                let n = early.len() as f64;
                let (mx, my) = (
                    early.iter().map(|e| e.0).sum::<f64>() / n,
                    early.iter().map(|e| e.1).sum::<f64>() / n,
                );
                let sxy: f64 = early.iter().map(|e| (e.0 - mx) * (e.1 - my)).sum();
                let sxx: f64 = early.iter().map(|e| (e.0 - mx).powi(2)).sum();
                sxy / sxx
            });
            (dir, p.filter(|p| p.is_finite()))
        }
        Start::Imperfection => {
            let fold = events.iter().find(|e| e.kind == EventKind::Fold);
            (
                fold.map(|f| {
                    if f.alpha.abs() < ac.abs() {
                        "subcritical"
                    } else {
                        "supercritical"
                    }
                }),
                None,
            )
        }
    }
}

/// The bifurcation diagram, the energy ratio and a few deformed tubes (rank 0).
fn draw(
    req: &Request,
    writer: &Writer,
    sector: Option<Sector>,
    bif: &Bifurcation,
) -> Result<Vec<PathBuf>, ContinuationError> {
    let p = req.problem;
    let title = format!(
        "{} {}, Ro/Ri = {}, m = {}",
        p.potential.name(),
        p.sign.name(),
        p.tube.ratio(),
        bif.m
    );
    let label = if req.scene.buckle.start == Start::Imperfection {
        "imperfect path"
    } else {
        "buckled branch"
    };
    let branch = Branch {
        label: label.into(),
        steps: writer.summaries.clone(),
        events: writer.events.clone(),
        attributes: Vec::new(),
    };
    let out = req.out;
    let mut files = branch_figures(std::slice::from_ref(&branch), out, "buckle", &title)?;
    // Deformed tubes: a third of the way, two thirds, and the last step of the path.
    let file = writer.file.as_ref().expect("rank 0 writes");
    let path_steps: Vec<usize> = writer
        .summaries
        .iter()
        .enumerate()
        .filter(|(_, s)| s.branch == 1)
        .map(|(i, _)| i)
        .collect();
    let n = path_steps.len();
    let mut chosen: Vec<usize> = [n / 3, (2 * n) / 3, n.saturating_sub(1)]
        .iter()
        .filter(|&&i| i < n)
        .map(|&i| path_steps[i])
        .collect();
    chosen.dedup();
    let (nodes, cells) = file.read_mesh()?;
    for step in chosen {
        let u = file.read_displacement(step)?;
        let s = &writer.summaries[step];
        let mesh = ring_mesh(&nodes, &u, &cells, sector);
        files.extend(deformed_tube(
            &out.join(format!("buckle_tube_step{step:04}")),
            &format!("{title}: alpha = {:+.6}, A = {:.4}", s.alpha, s.amplitude),
            "u . e_R",
            &mesh,
        )?);
    }
    Ok(files)
}

/// The deformed whole ring of the run file in `out` (`<out>/buckle.h5`) at `step` (the last
/// completed step when `None`), coloured by the radial displacement, with that step's summary:
/// what the paper's morphological phase diagram (fig. 9) shows of each run.
pub fn deformed_ring(
    out: &FsPath,
    step: Option<usize>,
) -> Result<(ColouredMesh, Summary), ContinuationError> {
    let (file, stored) = BranchFile::open(&out.join("buckle"), layout(0))?;
    let steps = file.steps();
    let bad = |what: String| {
        ContinuationError::from(crate::output::OutputError::Io {
            path: file.h5_path().into(),
            source: std::io::Error::other(what),
        })
    };
    let step = match step {
        Some(s) => s,
        None => steps
            .checked_sub(1)
            .ok_or_else(|| bad("the run file has no completed step".into()))?,
    };
    let sector = match (stored.attribute("sector_k"), stored.attribute("sector_cut")) {
        (Some(Value::Integer(0)), _) => None,
        (Some(&Value::Integer(k)), Some(Value::Text(cut))) => Some(Sector {
            k: k as usize,
            cut: match cut.as_str() {
                "mirror" => CutCondition::Mirror,
                "periodic" => CutCondition::Periodic,
                other => return Err(bad(format!("unknown sector_cut {other:?}"))),
            },
        }),
        _ => {
            return Err(bad(
                "no sector_k / sector_cut attributes (a run file of an older restube)".into(),
            ))
        }
    };
    let (nodes, cells) = file.read_mesh()?;
    let u = file.read_displacement(step)?;
    let w = Writer::read_back(&stored);
    let summary = w
        .summaries
        .get(step)
        .cloned()
        .ok_or_else(|| bad(format!("no summary of step {step}")))?;
    Ok((ring_mesh(&nodes, &u, &cells, sector), summary))
}

/// The deformed whole ring (triangles of the output mesh and their images for a sector), with the
/// radial displacement as value.
fn ring_mesh(
    nodes: &[[f64; 2]],
    displacement: &[[f64; 2]],
    cells: &[Vec<usize>],
    sector: Option<Sector>,
) -> ColouredMesh {
    // Linear maps x -> Q x of the images (rotations, and reflections for mirror sectors).
    let maps: Vec<[f64; 4]> = match sector {
        None => vec![[1.0, 0.0, 0.0, 1.0]],
        Some(s) => {
            let beta = s.angle();
            let rot = |phi: f64| [phi.cos(), -phi.sin(), phi.sin(), phi.cos()];
            match s.cut {
                CutCondition::Periodic => (0..s.k).map(|j| rot(j as f64 * beta)).collect(),
                CutCondition::Mirror => (0..s.k.div_ceil(2))
                    .flat_map(|j| {
                        let r = rot(2.0 * j as f64 * beta);
                        let (c, sn) = ((2.0 * beta).cos(), (2.0 * beta).sin());
                        let refl = [c, sn, sn, -c];
                        let mul = |a: [f64; 4], b: [f64; 4]| {
                            [
                                a[0] * b[0] + a[1] * b[2],
                                a[0] * b[1] + a[1] * b[3],
                                a[2] * b[0] + a[3] * b[2],
                                a[2] * b[1] + a[3] * b[3],
                            ]
                        };
                        [r, mul(r, refl)]
                    })
                    .collect(),
            }
        }
    };
    let apply = |q: &[f64; 4], v: [f64; 2]| [q[0] * v[0] + q[1] * v[1], q[2] * v[0] + q[3] * v[1]];
    let mut out = ColouredMesh {
        points: Vec::new(),
        triangles: Vec::new(),
        values: Vec::new(),
    };
    for q in &maps {
        let base = out.points.len();
        for (x, u) in nodes.iter().zip(displacement) {
            let (xq, uq) = (apply(q, *x), apply(q, *u));
            let r = xq[0].hypot(xq[1]);
            out.points.push([xq[0] + uq[0], xq[1] + uq[1]]);
            out.values.push((uq[0] * xq[0] + uq[1] * xq[1]) / r);
        }
        for c in cells {
            let t = |i: usize| base + c[i];
            if c.len() == 6 {
                // A quadratic triangle as four: (v0, m01, m20), (m01, v1, m12), (m20, m12, v2), (m01, m12, m20).
                out.triangles.extend([
                    [t(0), t(3), t(5)],
                    [t(3), t(1), t(4)],
                    [t(5), t(4), t(2)],
                    [t(3), t(4), t(5)],
                ]);
            } else {
                out.triangles.push([t(0), t(1), t(2)]);
            }
        }
    }
    out
}
