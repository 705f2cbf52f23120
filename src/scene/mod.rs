//! A *scene*: one described problem (tube, potential(s), sign(s), faces, what to compute and how
//! accurately), read from TOML or built from command-line flags. Later issues extend it (mesh, FE
//! element, continuation); unknown keys are rejected so typos do not pass silently.
//!
//! ```toml
//! name = "paper tube"
//! potential = ["parabolic", "logarithmic", "exponential"]   # or one name / expression
//! sign = ["tensile", "compressive"]
//! faces = "free"                 # or "clamped" (the face that does not wrinkle)
//! accuracy = 1e-10               # relative accuracy of alpha_c (speed for digits); given
//!                                # explicitly, `restube eigen` plans its FE model for it
//! [tube]
//! r_inner = 1.0
//! r_outer = 2.0
//! mu = 1.0
//! [modes]
//! m_min = 2
//! m_max = 40
//! [fe]                           # the finite-element model of `restube eigen`
//! element = "mini"               # or "taylor-hood"
//! mesh_n = 16                    # radial layers of the structured annulus (or mesh = "tube.msh")
//! ntheta = 240                   # angular layers [default: square cells at the mid radius]
//! grading = 4.0                  # thickest / thinnest layer, thinnest at the wrinkling face
//! sector = 8                     # only a periodic sector 2 pi / 8: modes m = 8, 16, ...
//! alpha_rtol = 1e-8              # relative tolerance of the threshold search
//! penalty = 10.0                 # Taylor-Hood: kappa/mu of kappa ∫ div u div v [default: 10]
//! ```

use crate::model::{ModelError, Potential, Tube};
use crate::stability::{Faces, Sign, StabilityProblem};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One value or a list of them (`potential = "parabolic"` or `potential = ["parabolic", "exp"]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OneOrMany<T> {
    One(T),
    Many(Vec<T>),
}

impl<T: Clone> OneOrMany<T> {
    pub fn to_vec(&self) -> Vec<T> {
        match self {
            OneOrMany::One(t) => vec![t.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// Which wavenumbers to look at. The scan runs over m_min..=m_max (2..=40 unless given) and,
/// unless `m` or both bounds are given, goes on past m_max until the critical m is bracketed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ModeRange {
    /// A single wavenumber (overrides the range).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_min: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_max: Option<u32>,
}

fn default_m_min() -> u32 {
    2
}
fn default_m_max() -> u32 {
    40
}

impl ModeRange {
    /// (m_min, m_max) after applying `m` and the defaults, validated.
    pub fn bounds(&self) -> Result<(u32, u32), ModelError> {
        let (lo, hi) = match self.m {
            Some(m) => (m, m),
            None => (
                self.m_min.unwrap_or(default_m_min()),
                self.m_max.unwrap_or(default_m_max()),
            ),
        };
        if lo < 2 {
            return Err(ModelError::Parameter {
                name: "m",
                value: lo as f64,
                extra: " and >= 2 (m = 0, 1 are rigid motions of the tube, not wrinkles)",
            });
        }
        if hi < lo {
            return Err(ModelError::Parameter {
                name: "m_max",
                value: hi as f64,
                extra: " and >= m_min",
            });
        }
        if hi > 100_000 {
            return Err(ModelError::Parameter {
                name: "m_max",
                value: hi as f64,
                extra: " and <= 100000",
            });
        }
        Ok((lo, hi))
    }

    /// Whether the scan may go past m_max to bracket the critical m: unless m, or both bounds,
    /// were given.
    pub fn extends(&self) -> bool {
        self.m.is_none() && !(self.m_min.is_some() && self.m_max.is_some())
    }
}

/// The sweep over Ro/Ri.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// FIRST:LAST:COUNT, e.g. "1.1:4:60".
    pub ratios: String,
}

/// One described problem.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub tube: Tube,
    pub potential: OneOrMany<Potential>,
    #[serde(default = "default_signs")]
    pub sign: OneOrMany<Sign>,
    #[serde(default)]
    pub faces: Faces,
    #[serde(default)]
    pub modes: ModeRange,
    /// Search thresholds up to this |alpha|; without it the bound is automatic (see
    /// `StabilityProblem::auto_alpha_max`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_max: Option<f64>,
    /// Relative accuracy asked of alpha_c (the Riccati tolerances follow from it).
    #[serde(default = "default_accuracy")]
    pub accuracy: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<SweepSpec>,
    /// Where figures and tables go.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub out: Option<PathBuf>,
    /// The finite-element model (`restube eigen`, `restube buckle`).
    #[serde(default)]
    pub fe: FeSpec,
    /// The post-buckling continuation (`restube buckle`).
    #[serde(default)]
    pub buckle: BuckleSpec,
    /// The residual-stress profiles tau_RR, tau_TT through the wall (`restube run` writes them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profiles: Option<ProfilesSpec>,
    /// What the scene file or the flags gave explicitly (not part of the TOML): the planner
    /// (`restube plan`, `accuracy` on `eigen`) chooses only what was not given.
    #[serde(skip)]
    pub given: Given,
}

/// The residual-stress profiles of `restube run` (the paper's fig. 1): tau_RR = f/R and
/// tau_TT = f' at `points` radii through the wall, at amplitude `alpha` (signed by each sign).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfilesSpec {
    #[serde(default = "default_profile_points")]
    pub points: usize,
    /// |alpha| of the profiles (the stresses are linear in alpha).
    #[serde(default = "default_profile_alpha")]
    pub alpha: f64,
}

fn default_profile_points() -> usize {
    201
}
fn default_profile_alpha() -> f64 {
    1.0
}

impl ProfilesSpec {
    pub fn validate(&self) -> Result<(), ModelError> {
        if !(2..=100_000).contains(&self.points) {
            return Err(ModelError::Parameter {
                name: "profiles.points",
                value: self.points as f64,
                extra: " and between 2 and 100000",
            });
        }
        if !(self.alpha.is_finite() && self.alpha > 0.0 && self.alpha <= 1e4) {
            return Err(ModelError::Parameter {
                name: "profiles.alpha",
                value: self.alpha,
                extra: " and in (0, 1e4] (the sign comes from `sign`)",
            });
        }
        Ok(())
    }
}

/// The settings a scene gave explicitly rather than by default.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Given {
    /// `accuracy` (or `--accuracy`).
    pub accuracy: bool,
    /// An `[fe]` table (or an FE flag): the scene asks for the FE eigen check.
    pub fe: bool,
    /// A `[buckle]` table: the scene asks for the post-buckling path.
    pub buckle: bool,
    /// The keys of `[fe]` given (`element`, `mesh_n`, ...), as in the TOML.
    pub fe_keys: Vec<String>,
}

impl Given {
    /// Keys of `[fe]` that fix the mesh (the planner then estimates it but does not choose it).
    pub const MESH_KEYS: [&'static str; 6] =
        ["mesh_n", "ntheta", "mesh", "grading", "sector", "mirror"];

    pub fn fe_key(&self, key: &str) -> bool {
        self.fe_keys.iter().any(|k| k == key)
    }

    /// Whether any key that fixes the mesh was given.
    pub fn mesh_fixed(&self) -> bool {
        Self::MESH_KEYS.iter().any(|k| self.fe_key(k))
    }

    /// Records an `[fe]` key as given.
    pub fn give_fe(&mut self, key: &str) {
        self.fe = true;
        if !self.fe_key(key) {
            self.fe_keys.push(key.to_string());
        }
    }
}

/// How `restube buckle` reaches the buckled branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Start {
    /// Locate the bifurcation on the trivial branch (the eigen threshold of the same mesh) and
    /// leave it along the critical eigenvector (its reflection-symmetric member).
    #[default]
    Switch,
    /// The paper's imperfection: the mesh's free face moved by A cos(m Theta), Newton from small
    /// alpha.
    Imperfection,
}

/// How `restube buckle`'s Newton steps in alpha are solved (`--solver`, `[buckle] solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LinearSolverChoice {
    /// MUMPS LDL^T (`-ksp_type preonly -pc_type cholesky`).
    #[default]
    Direct,
    /// MINRES with the block preconditioner: AMG on the displacements, the pressure mass matrix
    /// for the Schur complement (`crate::petsc::ITERATIVE_OPTIONS`).
    Iterative,
}

impl LinearSolverChoice {
    pub fn name(self) -> &'static str {
        match self {
            LinearSolverChoice::Direct => "direct",
            LinearSolverChoice::Iterative => "iterative",
        }
    }
}

impl Start {
    pub fn name(self) -> &'static str {
        match self {
            Start::Switch => "switch",
            Start::Imperfection => "imperfection",
        }
    }
}

/// The post-buckling continuation (`restube buckle`, the scene's `[buckle]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BuckleSpec {
    #[serde(default)]
    pub start: Start,
    /// The imperfection amplitude on the free face, in units of Ri (the paper: 0.0025).
    #[serde(default = "default_imperfection")]
    pub imperfection: f64,
    /// Follow the path by pseudo-arclength (passes folds). Default: yes for `switch`; for
    /// `imperfection` no (Newton in alpha, the paper's procedure, which stops at a fold).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arclength: Option<bool>,
    /// Stop once |alpha| reaches this [default: 2 |alpha_c|].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_max: Option<f64>,
    /// The most steps along the path.
    #[serde(default = "default_max_steps")]
    pub max_steps: usize,
    /// Newton in alpha (the imperfect path): the first alpha and the step [default: 0.1 |alpha_c|].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_step: Option<f64>,
    /// Relative tolerance (in alpha) of located folds and bifurcations [default: 1e-8].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub locate_rtol: Option<f64>,
    /// The factor a step grows by after an easy Newton solve (>= 1; 1: constant steps)
    /// [default: 1.5].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_growth: Option<f64>,
    /// The first arclength step (RMS displacement / Ri and alpha) [default: 5e-4].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ds: Option<f64>,
    /// The largest arclength step [default: 5e-2].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ds_max: Option<f64>,
    /// The smallest arclength step before the run stops [default: 1e-6].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ds_min: Option<f64>,
    /// Count as unstable only eigenvalues of K x = lambda M x below -shift mu / Ri^2 [default: 0].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub count_shift: Option<f64>,
    /// The linear solver of Newton in alpha [default: direct].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<LinearSolverChoice>,
}

fn default_imperfection() -> f64 {
    0.0025
}
fn default_max_steps() -> usize {
    200
}

impl Default for BuckleSpec {
    fn default() -> Self {
        BuckleSpec {
            start: Start::default(),
            imperfection: default_imperfection(),
            arclength: None,
            alpha_max: None,
            max_steps: default_max_steps(),
            alpha_step: None,
            locate_rtol: None,
            step_growth: None,
            ds: None,
            ds_max: None,
            ds_min: None,
            count_shift: None,
            solver: None,
        }
    }
}

impl BuckleSpec {
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name, value: f64, extra| Err(ModelError::Parameter { name, value, extra });
        if !(self.imperfection.is_finite() && self.imperfection.abs() < 0.5) {
            return bad(
                "imperfection",
                self.imperfection,
                " and |A| < 0.5 (in units of Ri)",
            );
        }
        if self.start == Start::Imperfection && self.imperfection == 0.0 {
            return bad(
                "imperfection",
                0.0,
                " and non-zero for start = imperfection (use start = switch for the perfect tube)",
            );
        }
        if let Some(a) = self.alpha_max {
            if !(a.is_finite() && a > 0.0) {
                return bad("alpha_max", a, " and > 0");
            }
        }
        if !(1..=100_000).contains(&self.max_steps) {
            return bad(
                "max_steps",
                self.max_steps as f64,
                " and between 1 and 100000",
            );
        }
        for (name, v) in [
            ("ds", self.ds),
            ("ds_max", self.ds_max),
            ("ds_min", self.ds_min),
            ("alpha_step", self.alpha_step),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0 && v <= 10.0) {
                    return bad(name, v, " and in (0, 10]");
                }
            }
        }
        if let Some(r) = self.locate_rtol {
            if !(r.is_finite() && (1e-14..=1e-1).contains(&r)) {
                return bad("locate_rtol", r, " and between 1e-14 and 1e-1");
            }
        }
        if let Some(g) = self.step_growth {
            if !(g.is_finite() && (1.0..=4.0).contains(&g)) {
                return bad("step_growth", g, " and between 1 and 4");
            }
        }
        if let Some(c) = self.count_shift {
            if !(c.is_finite() && c >= 0.0) {
                return bad("count_shift", c, " and >= 0");
            }
        }
        Ok(())
    }
}

/// The mixed element of the finite-element model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Element {
    /// P1 + bubble / P1, the bubble condensed exactly (the default: thresholds converge from
    /// above as O(h^2)).
    #[default]
    Mini,
    /// P2 / P1 with an augmented-Lagrangian divergence penalty (without it, the tube shows
    /// mesh-scale instabilities far below the physical threshold; see the README).
    TaylorHood,
}

impl Element {
    pub fn name(self) -> &'static str {
        match self {
            Element::Mini => "mini",
            Element::TaylorHood => "taylor-hood",
        }
    }
}

/// The finite-element discretisation of the tube.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeSpec {
    #[serde(default)]
    pub element: Element,
    /// Radial layers of the structured annulus mesh.
    #[serde(default = "default_mesh_n")]
    pub mesh_n: usize,
    /// Angular layers [default: square cells at the mid radius].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ntheta: Option<usize>,
    /// A Gmsh MSH 4.1 file instead of the structured mesh.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// Radial grading toward the wrinkling face: thickest over thinnest layer (>= 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grading: Option<f64>,
    /// Mesh only the sector 0 <= Theta <= 2 pi / k (periodic cuts: modes m = k, 2k, ...).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sector: Option<usize>,
    /// The sector's cuts are mirror planes (u . e_Theta = 0) instead of periodic: the sector
    /// holds the reflection-symmetric modes `u_R ~ cos m Theta` with m a multiple of k / 2.
    /// Without `sector`: the mirror sector of half a wavelength, pi / m, of the critical m (the
    /// Riccati clamped-face one, or `modes.m`), where the critical eigenvalue is simple and the
    /// problem 2m times smaller than the ring.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub mirror: bool,
    /// Relative tolerance on the FE threshold.
    #[serde(default = "default_fe_rtol")]
    pub alpha_rtol: f64,
    /// Taylor–Hood: the augmented-Lagrangian term kappa ∫ div u div v, kappa in units of mu
    /// [default: 10 for Taylor–Hood; Mini takes none].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub penalty: Option<f64>,
    /// Also evaluate the spectrum at alpha_c (1 -/+ verify), to check the sign change.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verify: Option<f64>,
    /// Build the whole problem on every rank (the path before pieces, for comparisons) instead
    /// of each rank's part plus a ghost layer.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub whole: bool,
}

fn default_mesh_n() -> usize {
    12
}
fn default_fe_rtol() -> f64 {
    1e-8
}

impl Default for FeSpec {
    fn default() -> Self {
        FeSpec {
            element: Element::default(),
            mesh_n: default_mesh_n(),
            ntheta: None,
            mesh: None,
            grading: None,
            sector: None,
            mirror: false,
            alpha_rtol: default_fe_rtol(),
            penalty: None,
            verify: None,
            whole: false,
        }
    }
}

impl FeSpec {
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name, value: f64, extra| Err(ModelError::Parameter { name, value, extra });
        if self.mesh_n == 0 || self.mesh_n > 100_000 {
            return bad("mesh_n", self.mesh_n as f64, " and between 1 and 100000");
        }
        if let Some(n) = self.ntheta {
            if !(3..=1_000_000).contains(&n) {
                return bad("ntheta", n as f64, " and between 3 and 1000000");
            }
        }
        if let Some(g) = self.grading {
            if !(g.is_finite() && (1.0..=1e6).contains(&g)) {
                return bad("grading", g, " and between 1 and 1e6");
            }
        }
        if let Some(k) = self.sector {
            if k < 2 {
                return bad(
                    "sector",
                    k as f64,
                    " and >= 2 (leave it out for the full annulus)",
                );
            }
            if self.mirror && k % 2 == 1 {
                return bad(
                    "sector",
                    k as f64,
                    " and even with mirror cuts (a mirror sector of angle pi / m is sector = 2 m)",
                );
            }
        }
        if let Some(k) = self.penalty {
            if !(k.is_finite() && (0.0..=1e8).contains(&k)) {
                return bad("penalty", k, " and between 0 and 1e8");
            }
            if k > 0.0 && self.element == Element::Mini {
                return bad(
                    "penalty",
                    k,
                    " and 0 for the Mini element (the divergence penalty is for Taylor-Hood)",
                );
            }
        }
        if let Some(v) = self.verify {
            if !(v.is_finite() && v > 0.0 && v < 1.0) {
                return bad("verify", v, " and in (0, 1)");
            }
        }
        if !(self.alpha_rtol.is_finite() && self.alpha_rtol > 0.0 && self.alpha_rtol < 0.1) {
            return bad("alpha_rtol", self.alpha_rtol, " and in (0, 0.1)");
        }
        Ok(())
    }
}

fn default_signs() -> OneOrMany<Sign> {
    OneOrMany::One(Sign::Tensile)
}
/// The loosest accuracy a scene may ask for: 1e-2 (a finite-element target; the Riccati solver
/// never runs looser than 1e-3, where it costs 0.1 ms a solve).
pub const MAX_ACCURACY: f64 = 1e-2;

fn default_accuracy() -> f64 {
    crate::stability::DEFAULT_ACCURACY
}

/// A scene that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("cannot read scene file {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("malformed scene file {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{0}")]
    Model(#[from] ModelError),
}

impl Scene {
    /// The scene's output directory (`out`), or `fallback` if it names none.
    pub fn out_dir(&self, fallback: &str) -> PathBuf {
        self.out.clone().unwrap_or_else(|| PathBuf::from(fallback))
    }

    /// The default scene: the paper's tube Ro/Ri = 2, all three potentials, both signs, free faces.
    pub fn paper_default() -> Scene {
        Scene {
            name: Some("paper tube Ro/Ri = 2 (Ciarletta et al.)".into()),
            tube: Tube {
                r_inner: 1.0,
                r_outer: 2.0,
                mu: 1.0,
            },
            potential: OneOrMany::Many(Potential::builtins().to_vec()),
            sign: OneOrMany::Many(Sign::both().to_vec()),
            faces: Faces::Free,
            modes: ModeRange::default(),
            alpha_max: None,
            accuracy: default_accuracy(),
            sweep: Some(SweepSpec {
                ratios: "1.1:4:40".into(),
            }),
            out: Some(PathBuf::from("out")),
            fe: FeSpec::default(),
            buckle: BuckleSpec::default(),
            profiles: None,
            given: Given::default(),
        }
    }

    /// Reads and validates a TOML scene file.
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.into(),
            source,
        })?;
        Scene::from_toml(&text).map_err(|e| match e {
            SceneError::Parse { message, .. } => SceneError::Parse {
                path: path.into(),
                message,
            },
            other => other,
        })
    }

    pub fn from_toml(text: &str) -> Result<Scene, SceneError> {
        let parse = |message: String| SceneError::Parse {
            path: PathBuf::new(),
            message,
        };
        let raw: toml::Table = toml::from_str(text).map_err(|e| parse(e.to_string()))?;
        if let Some(modes) = raw.get("modes").and_then(|m| m.as_table()) {
            if modes.contains_key("m")
                && (modes.contains_key("m_min") || modes.contains_key("m_max"))
            {
                return Err(parse("[modes] gives m and m_min/m_max: give one wavenumber (m) or a range (m_min, m_max), not both".into()));
            }
        }
        let mut given = Given {
            accuracy: raw.contains_key("accuracy"),
            buckle: raw.contains_key("buckle"),
            ..Given::default()
        };
        if let Some(fe) = raw.get("fe").and_then(|t| t.as_table()) {
            given.fe = true;
            given.fe_keys = fe.keys().cloned().collect();
        }
        let mut scene: Scene = raw
            .try_into()
            .map_err(|e: toml::de::Error| parse(e.to_string()))?;
        scene.given = given;
        scene.validate()?;
        Ok(scene)
    }

    pub fn validate(&self) -> Result<(), ModelError> {
        self.tube.validate()?;
        if self.potential.to_vec().is_empty() {
            return Err(ModelError::Empty("potential"));
        }
        if self.sign.to_vec().is_empty() {
            return Err(ModelError::Empty("sign"));
        }
        self.modes.bounds()?;
        self.fe.validate()?;
        self.buckle.validate()?;
        if let Some(p) = &self.profiles {
            p.validate()?;
        }
        if !(self.accuracy.is_finite() && self.accuracy >= 1e-13 && self.accuracy <= MAX_ACCURACY) {
            return Err(ModelError::Parameter {
                name: "accuracy",
                value: self.accuracy,
                extra: " and between 1e-13 and 1e-2",
            });
        }
        if let Some(a) = self.alpha_max {
            if !(a.is_finite() && a > 0.0) {
                return Err(ModelError::Parameter {
                    name: "alpha_max",
                    value: a,
                    extra: " and > 0",
                });
            }
        }
        for p in self.potential.to_vec() {
            for s in self.sign.to_vec() {
                p.validate(&self.tube, s.factor())?;
            }
        }
        Ok(())
    }

    /// Every (potential, sign) stability problem of the scene, at wavenumber `m`.
    pub fn problems(&self, m: u32) -> Result<Vec<StabilityProblem>, ModelError> {
        let mut out = Vec::new();
        for p in self.potential.to_vec() {
            for s in self.sign.to_vec() {
                out.push(StabilityProblem::new(
                    p.clone(),
                    self.tube,
                    s,
                    self.faces,
                    m,
                )?);
            }
        }
        Ok(out)
    }
}
