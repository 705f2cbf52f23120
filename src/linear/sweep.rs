//! The thresholds of a scene over its ratios Ro/Ri (`restube sweep`, and `restube run` with a
//! `[sweep]`): for each (potential, sign) the envelope, the critical m and every m's threshold,
//! as CSV, JSON and figures.

use super::mode::slug;
use super::run::settings;
use crate::error::AppError;
use crate::output::figures::{critical_wavenumber, instability_curves};
use crate::output::progress::Progress;
use crate::output::report::{fmt_num, fmt_sig};
use crate::output::table::{write_csv, Cell};
use crate::output::write_text;
use crate::scene::Scene;
use crate::stability::sweep::{parse_ratios, sweep_ratios, SweepPoint};
use crate::stability::{Bracket, Method, Sign, StabilityProblem};
use std::path::{Path, PathBuf};

/// The ratios of a FIRST:LAST:COUNT spec; a malformed one is named in the message.
pub fn ratios_of(spec: &str) -> Result<Vec<f64>, AppError> {
    parse_ratios(spec).map_err(|_| {
        AppError::Input(format!("invalid --ratios '{spec}': give FIRST:LAST:COUNT with 1 < FIRST < LAST and COUNT >= 2, e.g. 1.1:4:60"))
    })
}

/// Thresholds over the scene's ratios for each (potential, sign): CSV, JSON and figures.
pub fn sweep_scene(
    scene: &Scene,
    dir: &Path,
    progress: bool,
) -> Result<(String, Vec<PathBuf>, usize), AppError> {
    let spec = scene.sweep.as_ref().ok_or_else(|| {
        AppError::Input("no ratios to sweep: give --ratios FIRST:LAST:COUNT (e.g. 1.1:4:60)".into())
    })?;
    let ratios = ratios_of(&spec.ratios)?;
    let (m_min, m_max) = scene.modes.bounds()?;
    let s = settings(scene, Method::Riccati);
    let problems = scene.problems(m_min)?;
    let bar = if progress {
        Progress::new((ratios.len() * problems.len()) as u64, "ratios")
    } else {
        Progress::with((ratios.len() * problems.len()) as u64, "ratios", false)
    };
    let mut files = Vec::new();
    let mut text = String::new();
    let mut failures = 0;
    for p in &problems {
        let name = format!("sweep {} {}", p.potential, p.sign.name());
        bar.set_message(&name);
        let points = sweep_ratios(p, &ratios, m_min, m_max, scene.modes.extends(), &s, &|| {
            bar.step()
        })?;
        let failed: Vec<String> = points
            .iter()
            .flat_map(|pt| {
                pt.scan.errors.iter().map(move |e| {
                    format!(
                        "Ro/Ri = {}, m = {}: failed: {}",
                        fmt_num(pt.ratio),
                        e.m,
                        e.error
                    )
                })
            })
            .collect();
        if !failed.is_empty() {
            failures += failed.len();
            text += &format!(
                "{} {}: {} (ratio, m) case(s) failed:\n",
                p.potential,
                p.sign.name(),
                failed.len()
            );
            for line in failed.iter().take(10) {
                text += &format!("  {line}\n");
            }
            if failed.len() > 10 {
                text += &format!(
                    "  ... and {} more (all in the JSON's errors)\n",
                    failed.len() - 10
                );
            }
        }
        let stem = dir.join(format!("sweep_{}", slug(p)));
        files.extend(write_sweep(&stem, p, &points, m_min, m_max, &spec.ratios)?);
        // The envelope: m is None where the critical mode is m -> infinity (Biot's limit).
        let crit: Vec<(f64, Option<u32>, f64)> = points
            .iter()
            .filter_map(|pt| pt.scan.envelope().map(|(m, a)| (pt.ratio, m, a)))
            .collect();
        let m_text = |m: Option<u32>| m.map_or("infinity (Biot)".to_string(), |m| m.to_string());
        text += &match (crit.first(), crit.last()) {
            (Some(a), Some(b)) => format!(
                "{} {}: {} ratios; critical m = {} (alpha {}) at Ro/Ri = {} ... m = {} (alpha {}) at Ro/Ri = {}\n",
                p.potential,
                p.sign.name(),
                points.len(),
                m_text(a.1),
                fmt_sig(a.2, 6, true),
                fmt_num(a.0),
                m_text(b.1),
                fmt_sig(b.2, 6, true),
                fmt_num(b.0)
            ),
            _ if !failed.is_empty() => format!("{} {}: no critical mode at any ratio (the failed cases are above; no figures drawn)\n", p.potential, p.sign.name()),
            _ => format!("{} {}: no threshold below |alpha| = {} at any ratio (no figures drawn)\n", p.potential, p.sign.name(), fmt_num(s.bound(p))),
        };
        let unbracketed: Vec<String> = points
            .iter()
            .filter(|pt| {
                matches!(
                    pt.scan.bracket,
                    Some(Bracket::Open { .. }) | Some(Bracket::RangeEdge { .. })
                )
            })
            .map(|pt| fmt_num(pt.ratio))
            .collect();
        if !unbracketed.is_empty() {
            text += &format!("  note: the critical m is not bracketed at Ro/Ri = {} (at the edge of the range asked, or see the JSON's bracket)\n", unbracketed.join(", "));
        }
    }
    bar.finish();
    Ok((text, files, failures))
}

fn write_sweep(
    stem: &Path,
    p: &StabilityProblem,
    points: &[SweepPoint],
    m_min: u32,
    m_max: u32,
    ratios: &str,
) -> Result<Vec<PathBuf>, AppError> {
    // critical_m is inf where the critical mode is m -> infinity (critical_alpha is then Biot's
    // value); the alpha_m columns are the range asked (the m computed past it are in the JSON).
    let mut header: Vec<String> =
        vec!["ratio".into(), "critical_m".into(), "critical_alpha".into()];
    header.extend((m_min..=m_max).map(|m| format!("alpha_m{m}")));
    let rows: Vec<Vec<Cell>> = points
        .iter()
        .map(|pt| {
            let failed = !pt.scan.errors.is_empty();
            let env = pt.scan.envelope();
            let mut row = vec![
                Cell::Real(pt.ratio),
                match env {
                    Some((Some(m), _)) => Cell::Int(i64::from(m)),
                    Some((None, _)) => Cell::Inf,
                    None if failed => Cell::Failed,
                    None => Cell::None,
                },
                Cell::threshold(env.map(|e| e.1), failed),
            ];
            row.extend(
                pt.scan
                    .modes
                    .iter()
                    .filter(|t| (m_min..=m_max).contains(&t.m))
                    .map(|t| Cell::threshold(t.alpha, t.failed)),
            );
            row
        })
        .collect();
    let csv = stem.with_extension("csv");
    write_csv(
        &csv,
        &header.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
        &rows,
    )?;
    let json = stem.with_extension("json");
    let doc = serde_json::json!({
        "potential": p.potential.name(), "ratios": ratios, "r_inner": 1.0, "mu": p.tube.mu, "sign": p.sign, "faces": p.faces,
        "wrinkling_face": p.wrinkling_face().name(), "m_min": m_min, "m_max": m_max, "points": points,
    });
    write_text(
        &json,
        &serde_json::to_string_pretty(&doc).unwrap_or_default(),
    )?;
    let mut files = vec![csv, json];
    if points.iter().all(|pt| pt.scan.critical.is_none()) {
        return Ok(files); // nothing to draw: no empty chart
    }
    let title = format!(
        "{} potential, {} (alpha {}), {} faces",
        p.potential,
        p.sign.name(),
        if p.sign == Sign::Tensile {
            "> 0"
        } else {
            "< 0"
        },
        p.faces.name()
    );
    let mut curves = stem.as_os_str().to_owned();
    curves.push("_curves");
    files.extend(instability_curves(Path::new(&curves), &title, points)?);
    let mut crit = stem.as_os_str().to_owned();
    crit.push("_critical_m");
    files.extend(critical_wavenumber(
        Path::new(&crit),
        &title,
        points,
        m_max,
    )?);
    Ok(files)
}
