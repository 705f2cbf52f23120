//! `restube run`: everything a scene asks for, in one command — the thresholds of every
//! (potential, sign) with their mode figures and `thresholds.json`, the sweep over ratios if the
//! scene has a `[sweep]`, the residual-stress profiles if `[profiles]`, and with a `[buckle]`
//! table the post-buckling runs (`mpirun -n K restube buckle` as a child) and the paper's
//! figures 7–9 drawn from them.

use crate::error::{complete_or, AppError};
use crate::linear::{slug, sweep_scene, thresholds, write_mode};
use crate::output::report::{fmt_alpha, fmt_num, ThresholdReport};
use crate::output::write_text;
use crate::scene::Scene;
use crate::stability::{Bracket, Faces, Method, Sign, StabilityProblem};
use std::path::{Path, PathBuf};

/// `restube run` on `scene` (read from `scene_path`, if from a file) into `dir` (checked
/// writable): every (potential, sign) of the scene — summary table, mode figures, and the sweep,
/// profiles and post-buckling runs (on `ranks` MPI ranks, `force` passed on) if the scene has
/// them. `progress` shows the sweep's bar.
pub fn run(
    scene: &Scene,
    scene_path: Option<&Path>,
    dir: &Path,
    progress: bool,
    force: bool,
    ranks: usize,
) -> Result<String, AppError> {
    let reports = thresholds(scene, Method::Riccati)?;
    let mut text = format!(
        "restube run: {}\nRo/Ri = {} (Ri = {}, Ro = {}), {} faces, m = {}..{}\n\n",
        scene.name.clone().unwrap_or_else(|| "scene".into()),
        fmt_num(scene.tube.ratio()),
        fmt_num(scene.tube.r_inner),
        fmt_num(scene.tube.r_outer),
        scene.faces.name(),
        scene.modes.bounds()?.0,
        scene.modes.bounds()?.1
    );
    let w = reports
        .iter()
        .map(|r| r.potential.len())
        .max()
        .unwrap_or(9)
        .max(14);
    text += &format!(
        "{:<w$} {:<12} {:<7} {:>4} {:>16}\n",
        "potential", "sign", "face", "m_c", "alpha_c"
    );
    let mut files = Vec::new();
    let (m_min, _) = scene.modes.bounds()?;
    let mut notes = String::new();
    for (r, p) in reports.iter().zip(scene.problems(m_min)?) {
        let failed = if r.errors.is_empty() {
            String::new()
        } else {
            format!("  ({} m failed)", r.errors.len())
        };
        // One row: potential, sign, face, m_c, alpha_c, then the notes.
        let row = |m: &str, alpha: &str, notes: &str| {
            format!(
                "{:<w$} {:<12} {:<7} {:>4} {:>16}{notes}\n",
                r.potential,
                r.sign.name(),
                r.wrinkling_face,
                m,
                alpha
            )
        };
        match (r.critical, &r.bracket) {
            (_, Some(Bracket::Infinite { alpha, .. })) => {
                text += &row(
                    "inf",
                    &fmt_alpha(*alpha),
                    &format!("  (m -> infinity: Biot's surface instability){failed}"),
                );
            }
            (Some(c), bracket) => {
                let alpha = c.alpha.unwrap_or_default();
                let edge = match bracket {
                    Some(Bracket::RangeEdge { .. }) => {
                        "  (edge of the range asked: a wider range may go lower)"
                    }
                    Some(Bracket::Open { .. }) => "  (not bracketed: see thresholds.json)",
                    _ => "",
                };
                text += &row(
                    &c.m.to_string(),
                    &fmt_alpha(alpha),
                    &format!("{edge}{failed}"),
                );
                files.extend(write_mode(&p.with_m(c.m), alpha, dir)?);
            }
            (None, _) if !r.errors.is_empty() => text += &row("-", "failed", &failed),
            (None, _) => text += &row("-", "none", ""),
        }
        for line in r.failure_lines() {
            notes += &format!("{} {}: {line}\n", r.potential, r.sign.name());
        }
    }
    if !notes.is_empty() {
        text += "\n";
        text += &notes;
    }
    let json = dir.join("thresholds.json");
    write_text(
        &json,
        &serde_json::to_string_pretty(&reports).unwrap_or_default(),
    )?;
    files.push(json);
    let mut failures: usize = reports.iter().map(|r| r.errors.len()).sum();
    if scene.sweep.is_some() {
        let (t, f, n) = sweep_scene(scene, dir, progress)?;
        text += "\n";
        text += &t;
        files.extend(f);
        failures += n;
    }
    if let Some(pr) = &scene.profiles {
        let (t, f) = profiles_scene(scene, pr, dir)?;
        text += &t;
        files.extend(f);
    }
    if scene.given.buckle {
        // Only a scene file has a [buckle] table (the default scene has none).
        let path = scene_path
            .ok_or_else(|| AppError::Input("a [buckle] table needs a scene file".into()))?;
        match buckle_scene(scene, path, dir, ranks, force, &reports) {
            Ok((t, f, missed)) => {
                text += &t;
                files.extend(f);
                if let Some(message) = missed {
                    text += &format!("\nwrote {} files to {}\n", files.len(), dir.display());
                    return Err(AppError::Missed {
                        output: text,
                        message,
                    });
                }
            }
            Err(message) => {
                text += &format!("\nwrote {} files to {}\n", files.len(), dir.display());
                return Err(AppError::Missed {
                    output: text,
                    message,
                });
            }
        }
    }
    text += &format!("\nwrote {} files to {}\n", files.len(), dir.display());
    complete_or(text, failures)
}

/// The post-buckling part of `restube run` (a scene with a `[buckle]` table): `mpirun -n ranks
/// restube buckle --scene SCENE --out DIR/buckle` (its progress on stderr as it runs), then the
/// paper's figs. 7–9 and the FE validation table from its run files into `dir`
/// ([`crate::continuation::paper_figures`]). The error is the message to print; the third
/// value, a planned run's missed accuracy (exit 1 of `restube buckle`, the figures still drawn).
fn buckle_scene(
    scene: &Scene,
    scene_path: &Path,
    dir: &Path,
    ranks: usize,
    force: bool,
    reports: &[ThresholdReport],
) -> Result<(String, Vec<PathBuf>, Option<String>), String> {
    use crate::continuation::paper_figures::{paper_figures, SceneRun};
    let exe = std::env::current_exe()
        .map_err(|e| format!("cannot find restube's own executable: {e}"))?;
    let out = dir.join("buckle");
    let mut cmd = std::process::Command::new("mpirun");
    cmd.arg("-n")
        .arg(ranks.to_string())
        .arg(&exe)
        .arg("buckle")
        .arg("--scene")
        .arg(scene_path)
        .arg("--out")
        .arg(&out)
        .stdin(std::process::Stdio::null())
        // Its progress and messages go straight to the user; its report (stdout) into ours.
        .stderr(std::process::Stdio::inherit());
    if force {
        cmd.arg("--force");
    }
    let what = format!(
        "the post-buckling runs (mpirun -n {ranks} restube buckle --scene {} --out {})",
        scene_path.display(),
        out.display()
    );
    let child = cmd.output().map_err(|e| {
        format!("{what} could not start: {e} (mpirun comes with openmpi-bin: bash scripts/setup)")
    })?;
    // Exit 1 with reports on stdout is a planned run that missed its accuracy (its warning is
    // above): the paths are complete, so the figures are still drawn.
    let missed = child.status.code() == Some(1) && !child.stdout.is_empty();
    if !child.status.success() && !missed {
        return Err(format!(
            "{what} failed ({}); restube buckle's message is above",
            child.status
        ));
    }
    let (m_min, _) = scene.modes.bounds().map_err(|e| e.to_string())?;
    let problems = scene.problems(m_min).map_err(|e| e.to_string())?;
    let runs: Vec<SceneRun> = problems
        .iter()
        .zip(reports)
        .map(|(p, r)| {
            let clamped = StabilityProblem {
                faces: Faces::Clamped,
                ..p.clone()
            };
            SceneRun {
                dir: if problems.len() > 1 {
                    out.join(format!("buckle_{}", slug(&clamped)))
                } else {
                    out.clone()
                },
                potential: p.potential.name(),
                tensile: p.sign == Sign::Tensile,
                riccati_free: r.critical.and_then(|c| c.alpha),
            }
        })
        .collect();
    let (mut text, files) = paper_figures(&runs, dir).map_err(|e| e.to_string())?;
    text = String::from_utf8_lossy(&child.stdout)
        .into_owned()
        .replace('\n', "\n  ")
        .trim_end()
        .to_string()
        + "\n"
        + &text;
    Ok((
        "\n  ".to_string() + &text,
        files,
        missed.then(|| {
            format!("{what}: a planned post-buckling run missed the accuracy asked (its checks are above); the figures are drawn from the completed paths")
        }),
    ))
}

/// The residual-stress profiles of every potential of `scene` (the paper's fig. 1) into `dir`.
fn profiles_scene(
    scene: &Scene,
    pr: &crate::scene::ProfilesSpec,
    dir: &Path,
) -> Result<(String, Vec<PathBuf>), AppError> {
    let profiles: Vec<_> = scene
        .potential
        .to_vec()
        .iter()
        .map(|p| {
            let pts = crate::model::stress_profile(p, &scene.tube, pr.alpha, pr.points);
            crate::output::profiles::StressProfile {
                potential: p.name(),
                r: pts.iter().map(|x| x.0).collect(),
                tau_rr: pts.iter().map(|x| x.1).collect(),
                tau_tt: pts.iter().map(|x| x.2).collect(),
            }
        })
        .collect();
    let title = format!(
        "residual stresses through the wall, Ri = {}, Ro = {}",
        fmt_num(scene.tube.r_inner),
        fmt_num(scene.tube.r_outer)
    );
    let files = crate::output::profiles::write(&dir.join("stress_profiles"), &title, &profiles)?;
    Ok((
        format!(
            "\nstress profiles tau_RR, tau_TT / (alpha mu) of {} potential(s), {} radii\n",
            profiles.len(),
            pr.points
        ),
        files,
    ))
}
