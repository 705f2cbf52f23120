//! One `restube eigen` problem, end to end:
//!
//! 1. the Riccati clamped-face scan over the scene's m gives the critical (m_R, alpha_R)
//!    (on a periodic sector of angle 2 pi / k, only m = k: the sector holds m = k, 2k, ...);
//! 2. the FE model on this rank's part, K and M in PETSc, and the Newton search on
//!    lambda_min(alpha) from alpha_R ([`super::find_threshold`]);
//! 3. the eigenvectors gathered, the mode identified (m, multiplicity), and the Riccati
//!    clamped-face threshold of that m for comparison;
//! 4. on rank 0, with an output directory: the eigenvector as HDF5 + XDMF and a PNG of the
//!    deformed mesh.

use super::mode::{gather_state, p2_fields, vertex_fields, WholeState};
use super::{
    evaluate_at, find_threshold, identify_mode, EigenError, EigenSettings, FeModel, Operators,
};
use crate::output::eigen_report::{CriticalMode, EigenReport};
use crate::output::fields::{FieldFile, NodalField};
use crate::output::figures::deformed_mesh;
use crate::petsc::Petsc;
use crate::scene::{Element, FeSpec, Scene};
use crate::stability::mode::mode_shape;
use crate::stability::{critical_amplitude, critical_mode, StabilityProblem, ThresholdSettings};
use std::path::Path;
use std::time::Instant;

/// Fewer free-face elements per wavelength of the critical mode than this and `restube eigen`
/// refuses: with under about four nodes per wavelength on the free face (Nyquist is two) the mesh
/// cannot represent the mode, and its lowest mode may be another m. Above the floor the report
/// says how far FE is from Riccati: the README's convergence table (parabolic, Ro/Ri = 2, m = 8)
/// has the P1 Mini element 11.8 % high at 9.5 per wavelength and 3.8 % at 19.
pub const MIN_ELEMENTS_PER_WAVELENGTH_MINI: f64 = 3.5;
/// The same for the P2 Taylor–Hood element (two nodes per element edge): +0.66 % at 4.75 per
/// wavelength in that table.
pub const MIN_ELEMENTS_PER_WAVELENGTH_TAYLOR_HOOD: f64 = 2.0;

/// The FE threshold located on the scene's FE model of `p`, with what it was found with.
pub struct Located {
    /// The model and its K, M (at the last alpha evaluated).
    pub ops: Operators,
    pub found: super::FeThreshold,
    /// The Riccati clamped-face critical mode the search started from.
    pub critical: CriticalMode,
    pub setup_seconds: f64,
    /// Seconds from the model's set-up to the threshold.
    pub seconds: f64,
    /// CPU seconds of the same work on this rank (None where unavailable).
    pub cpu_seconds: Option<f64>,
    /// The FE mesh the model was built with (see [`mesh_spec`]).
    pub fe: FeSpec,
}

/// The scene's FE mesh with a mirror sector of half a wavelength made explicit: `mirror` without
/// `sector` is the sector pi / m of the critical m (`modes.m`, else the Riccati clamped-face scan
/// over m_min..=m_max).
pub fn mesh_spec(
    p: &StabilityProblem,
    scene: &Scene,
    m_min: u32,
    m_max: u32,
) -> Result<FeSpec, EigenError> {
    let mut fe = scene.fe.clone();
    if fe.mirror && fe.sector.is_none() {
        if fe.mesh.is_some() {
            return Err(EigenError::Search("a mirror sector of half a wavelength is a generated mesh: leave out --mesh (or give --sector)".into()));
        }
        let m = match scene.modes.m {
            Some(m) => m,
            None => {
                let settings = ThresholdSettings::for_scene_bound(
                    scene.alpha_max,
                    crate::stability::DEFAULT_ACCURACY,
                );
                let scan = critical_mode(
                    &p.with_m(m_min),
                    m_min,
                    m_max,
                    scene.modes.extends(),
                    &settings,
                )?;
                scan.critical.filter(|c| c.alpha.is_some()).map(|c| c.m).ok_or_else(|| {
                    EigenError::Search(format!("no Riccati clamped-face threshold for m = {m_min}..{m_max} below |alpha| = {}: no wavelength to mesh half of", settings.bound(p)))
                })?
            }
        };
        fe.sector = Some(2 * m as usize);
    }
    fe.validate()?;
    Ok(fe)
}

/// Steps 1 and 2 of the module docs: the Riccati clamped-face scan over m_min..=m_max (or the
/// sector's m), the FE model on this rank's part and the Newton search on lambda_min(alpha).
/// With `krylov_schur`, every evaluation by SLEPc: its eigenvectors meet a residual tolerance
/// (the block iteration's settle by their values), which branch switching needs where two
/// modes are nearly degenerate at the threshold. With `whole`, the model is the whole problem on
/// every rank (for comparisons), else each rank's piece where the mesh
/// allows ([`FeModel::new`]). Collective.
pub fn locate(
    petsc: &Petsc,
    p: &StabilityProblem,
    scene: &Scene,
    (m_min, m_max): (u32, u32),
    krylov_schur: bool,
    whole: bool,
) -> Result<Located, EigenError> {
    let fe = &mesh_spec(p, scene, m_min, m_max)?;
    let settings =
        ThresholdSettings::for_scene_bound(scene.alpha_max, crate::stability::DEFAULT_ACCURACY);
    let (lo, hi) = match fe.sector {
        Some(k) if fe.mirror => ((k as u32 / 2).max(2), (k as u32 / 2).max(2)),
        Some(k) => (k as u32, k as u32),
        None => (m_min, m_max),
    };
    // The critical m of the Riccati model, bracketed past the range unless it is fixed (or a
    // sector fixes m).
    let extend = fe.sector.is_none() && scene.modes.extends();
    let scan = critical_mode(
        &p.with_m(lo.max(2)),
        lo.max(2),
        hi.max(2),
        extend,
        &settings,
    )?;
    let critical = scan.critical.and_then(|c| c.alpha.map(|a| CriticalMode { m: c.m, alpha: a })).ok_or_else(|| {
        EigenError::Search(format!("the Riccati clamped-face model has no threshold for m = {lo}..{hi} below |alpha| = {}: nothing to start the FE search from", settings.bound(p)))
    })?;
    let start = Instant::now();
    let cpu_start = crate::distributed::memory::cpu_seconds();
    let model = FeModel::new(
        petsc,
        &p.potential,
        &p.tube,
        p.sign,
        p.wrinkling_face(),
        fe,
        critical.alpha,
        whole,
    )?;
    // A mode the mesh cannot resolve would come out as a (much higher) threshold of another m.
    let per_wavelength = model.elements_per_wavelength(critical.m);
    // (floor, elements per wavelength for about 1 %: the convergence table's mesh-n 32 / 8).
    let (needed, one_percent) = match fe.element {
        Element::Mini => (MIN_ELEMENTS_PER_WAVELENGTH_MINI, 40),
        Element::TaylorHood => (MIN_ELEMENTS_PER_WAVELENGTH_TAYLOR_HOOD, 5),
    };
    if per_wavelength < needed {
        let sector = if fe.sector.is_some() {
            String::new()
        } else {
            format!(
                "--sector {} (a periodic sector that holds m = {}, {}, ...) or ",
                critical.m,
                critical.m,
                2 * critical.m
            )
        };
        return Err(EigenError::Resolution(format!(
            "{per_wavelength:.1} elements per wavelength on the free face: the mesh cannot resolve m = {} (the Riccati critical mode; the {} element needs at least {needed}, and about {one_percent} for a 1 % threshold); use {sector}a finer mesh (--mesh-n, --ntheta, --grading)",
            critical.m,
            fe.element.name()
        )));
    }
    let mut ops = Operators::new(petsc, model)?;
    let setup_seconds = start.elapsed().as_secs_f64();
    let mut eigen = EigenSettings {
        rtol: fe.alpha_rtol,
        ..EigenSettings::default()
    };
    if krylov_schur {
        eigen.block_sweeps = 0;
    }
    let guess = riccati_guess(&ops, p, critical)?;
    let found = find_threshold(petsc, &mut ops, critical.alpha.abs(), guess, &eigen)?;
    let seconds = start.elapsed().as_secs_f64();
    let cpu_seconds = match (cpu_start, crate::distributed::memory::cpu_seconds()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    Ok(Located {
        ops,
        found,
        critical,
        setup_seconds,
        seconds,
        cpu_seconds,
        fe: fe.clone(),
    })
}

/// The FE threshold of `p` (faces clamped) with the scene's FE model. Collective.
pub fn threshold_report(
    petsc: &Petsc,
    p: &StabilityProblem,
    scene: &Scene,
    m_min: u32,
    m_max: u32,
    out: Option<&Path>,
) -> Result<EigenReport, EigenError> {
    let Located {
        mut ops,
        found,
        critical,
        setup_seconds,
        seconds,
        cpu_seconds,
        fe,
    } = locate(petsc, p, scene, (m_min, m_max), false, false)?;
    let fe = &fe;
    let settings =
        ThresholdSettings::for_scene_bound(scene.alpha_max, crate::stability::DEFAULT_ACCURACY);
    let eigen = EigenSettings {
        rtol: fe.alpha_rtol,
        ..EigenSettings::default()
    };
    let vectors = &found.vectors;
    let id = identify_mode(&mut ops.model, &found.last.lambdas, vectors)?;
    let model = &ops.model;
    let riccati =
        critical_amplitude(&p.with_m(id.m.max(2)), &settings)?.map(|a| a * p.sign.factor());
    let mesh = model.describe_mesh(fe);
    let mut report = EigenReport {
        potential: p.potential.name(),
        ratio: p.tube.ratio(),
        r_inner: p.tube.r_inner,
        r_outer: p.tube.r_outer,
        mu: p.tube.mu,
        sign: p.sign.name(),
        faces: "clamped",
        wrinkling_face: model.free_face.name(),
        clamped_face: model.clamped_face.name(),
        element: fe.element.name(),
        penalty: model.penalty / p.tube.mu,
        mesh,
        cells: model.num_cells(),
        dofs: model.num_dofs(),
        assembly: model.assembly.clone(),
        ranks: petsc.size() as usize,
        alpha: found.alpha,
        m: id.m,
        multiplicity: id.multiplicity,
        purity: id.purity,
        elements_per_wavelength: model.elements_per_wavelength(id.m),
        riccati_alpha: riccati,
        relative_difference: riccati.map(|r| (found.alpha - r) / r),
        riccati_critical: critical,
        evaluations: found.history.clone(),
        lambdas: found.last.lambdas.clone(),
        checks: Vec::new(),
        inertia_agrees: found.inertia_agrees,
        seconds,
        setup_seconds,
        cpu_seconds: {
            // The slowest rank's CPU seconds (collective).
            let missing = petsc.sum(if cpu_seconds.is_some() { 0.0 } else { 1.0 });
            let worst = petsc.max(cpu_seconds.unwrap_or(0.0));
            (missing == 0.0).then_some(worst)
        },
        peak_memory_mib: None,
        peak_memory_mib_per_rank: Vec::new(),
        plan: None,
        files: Vec::new(),
    };
    if let Some(eps) = fe.verify {
        report.checks = evaluate_at(
            petsc,
            &mut ops,
            &[found.alpha * (1.0 - eps), found.alpha * (1.0 + eps)],
            &eigen,
        )?;
    }
    // Every rank's peak resident memory, summed (collective).
    let rss = crate::distributed::memory::peak_rss_bytes();
    let unknown = petsc.sum(if rss.is_some() { 0.0 } else { 1.0 });
    let total = petsc.sum(rss.unwrap_or(0) as f64);
    let mib = |b: f64| b / (1024.0 * 1024.0);
    report.peak_memory_mib = (unknown == 0.0).then_some(mib(total));
    if unknown == 0.0 {
        let ranks = petsc.gather(&[rss.unwrap_or(0) as f64], false);
        report.peak_memory_mib_per_rank = ranks.into_iter().map(mib).collect();
    }
    let model = &mut ops.model;
    if let Some(dir) = out {
        // The critical vector and its partner on the whole mesh, on rank 0 (collective).
        let pair = report.multiplicity >= 2 && vectors.len() >= 2;
        let first = gather_state(model, &vectors[0])?;
        let second = match pair {
            true => gather_state(model, &vectors[1])?,
            false => None,
        };
        if let Some(x) = first {
            report.files = write_mode(&report, &x, second.as_ref(), model.sector, dir)?
                .iter()
                .map(|f| f.display().to_string())
                .collect();
        }
    }
    Ok(report)
}

/// The Riccati clamped-face mode of the critical m, `u = U(R) cos m Theta e_R + V(R) sin m Theta
/// e_Theta` (U, V interpolated linearly in R; q = 0), and its copy turned by pi / (2m): the
/// cos/sin pair as the first initial space of SLEPc. None if the mode cannot be computed.
fn riccati_guess(
    ops: &Operators,
    p: &StabilityProblem,
    c: CriticalMode,
) -> Result<Vec<crate::petsc::Vector>, EigenError> {
    let Ok(mode) = mode_shape(&p.with_m(c.m), c.alpha, &Default::default()) else {
        return Ok(Vec::new());
    };
    let at = |r: f64| {
        let i = mode
            .r
            .partition_point(|&x| x < r)
            .clamp(1, mode.r.len() - 1);
        let t = ((r - mode.r[i - 1]) / (mode.r[i] - mode.r[i - 1])).clamp(0.0, 1.0);
        (
            mode.u[i - 1] + t * (mode.u[i] - mode.u[i - 1]),
            mode.v[i - 1] + t * (mode.v[i] - mode.v[i - 1]),
        )
    };
    let m = c.m as f64;
    let field = |shift: f64| {
        ops.model.problem().interpolate(
            |x| {
                let (r, th) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
                let (u, v) = at(r);
                let (ur, ut) = (u * (m * (th + shift)).cos(), v * (m * (th + shift)).sin());
                let (s, co) = th.sin_cos();
                [ur * co - ut * s, ur * s + ut * co]
            },
            |_| 0.0,
        )
    };
    if mode.r.len() < 2 {
        return Ok(Vec::new());
    }
    let mut out = Vec::new();
    for shift in [0.0, std::f64::consts::FRAC_PI_2 / m] {
        let mut x = field(shift);
        for d in ops.model.problem().constrained_dofs() {
            x[d] = 0.0;
        }
        out.push(ops.vector_from_local(&x)?);
    }
    Ok(out)
}

/// The critical eigenvector (and, for a cos/sin pair, its partner) as HDF5 + XDMF: the P1
/// vertex field for Mini, the P2 field on 6-node triangles for Taylor–Hood (displacements scaled
/// to max |u| = 1, pressures by the same factor), with the problem's parameters as attributes;
/// and the deformed mesh as PNG.
fn write_mode(
    r: &EigenReport,
    x: &WholeState,
    pair: Option<&WholeState>,
    sector: Option<usize>,
    dir: &Path,
) -> Result<Vec<std::path::PathBuf>, EigenError> {
    use crate::output::fields::Attr;
    let name: String = r
        .potential
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .take(40)
        .collect();
    let stem = dir.join(format!("eigen_{name}_{}_{}_m{}", r.sign, r.element, r.m));
    let fields_of = |x: &WholeState| match p2_fields(x) {
        Some((points, cells, u, q)) => (points, cells, u, q),
        None => {
            let (u, q) = vertex_fields(x);
            (
                x.points.clone(),
                x.cells.iter().map(|c| c.to_vec()).collect(),
                u,
                q,
            )
        }
    };
    let (points, cells, u, q) = fields_of(x);
    let partner = pair.map(fields_of);
    let mut fields = vec![
        ("displacement", NodalField::Vector(&u)),
        ("pressure", NodalField::Scalar(&q)),
    ];
    if let Some((_, _, u2, q2)) = &partner {
        fields.push(("displacement_pair", NodalField::Vector(u2)));
        fields.push(("pressure_pair", NodalField::Scalar(q2)));
    }
    let file = FieldFile {
        nodes: &points,
        cells: &cells,
        fields,
        attributes: vec![
            ("potential", Attr::Text(r.potential.clone())),
            ("ratio", Attr::Real(r.ratio)),
            ("r_inner", Attr::Real(r.r_inner)),
            ("r_outer", Attr::Real(r.r_outer)),
            ("mu", Attr::Real(r.mu)),
            ("sign", Attr::Text(r.sign.into())),
            (
                "faces",
                Attr::Text(format!("{} face clamped", r.clamped_face)),
            ),
            ("wrinkling_face", Attr::Text(r.wrinkling_face.into())),
            ("element", Attr::Text(r.element.into())),
            ("penalty", Attr::Real(r.penalty)),
            ("mesh", Attr::Text(r.mesh.clone())),
            ("alpha", Attr::Real(r.alpha)),
            ("m", Attr::Int(i64::from(r.m))),
            ("multiplicity", Attr::Int(r.multiplicity as i64)),
            ("lambda_min", Attr::Real(r.lambdas[0])),
            ("dofs", Attr::Int(r.dofs as i64)),
            ("cells", Attr::Int(r.cells as i64)),
            ("ranks", Attr::Int(r.ranks as i64)),
        ],
    };
    let mut files = file.write(&stem)?;
    let title = format!(
        "{} {}, Ro/Ri = {}, FE m = {}, alpha = {}",
        r.potential,
        r.sign,
        crate::output::report::fmt_num(r.ratio),
        r.m,
        crate::output::report::fmt_sig(r.alpha, 7, true)
    );
    let (uv, _) = vertex_fields(x);
    files.push(deformed_mesh(
        &stem, &title, &x.points, &x.cells, &uv, 0.04, sector,
    )?);
    Ok(files)
}
