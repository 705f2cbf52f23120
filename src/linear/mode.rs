//! The mode shapes of a scene's critical modes (`restube mode`, and `restube run`'s figures):
//! CSV, JSON and a figure of the wrinkled tube per problem.

use super::thresholds;
use crate::error::{complete_or, AppError};
use crate::output::figures::wrinkled_tube;
use crate::output::report::{fmt_num, fmt_sig};
use crate::output::table::{write_csv, Cell};
use crate::output::write_text;
use crate::scene::Scene;
use crate::stability::mode::mode_shape;
use crate::stability::{Method, StabilityProblem};
use std::path::{Path, PathBuf};

pub fn slug(p: &StabilityProblem) -> String {
    let name: String = p
        .potential
        .name()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    let name = if name.len() > 40 {
        format!("user{:x}", name.len())
    } else {
        name
    };
    format!("{}_{}_{}", name, p.sign.name(), p.faces.name())
}

/// Writes the mode shape (CSV, JSON, figure) of problem `p` at its threshold into `dir`.
pub fn write_mode(p: &StabilityProblem, alpha: f64, dir: &Path) -> Result<Vec<PathBuf>, AppError> {
    let mode = mode_shape(p, alpha, &Default::default())?;
    let stem = dir.join(format!("mode_{}_m{}", slug(p), p.m));
    let rows: Vec<Vec<Cell>> = (0..mode.r.len())
        .map(|i| {
            vec![
                Cell::Real(mode.r[i]),
                Cell::Real(mode.u[i]),
                Cell::Real(mode.v[i]),
            ]
        })
        .collect();
    let csv = stem.with_extension("csv");
    write_csv(&csv, &["R", "U", "V"], &rows)?;
    let json = stem.with_extension("json");
    let doc = serde_json::json!({
        "potential": p.potential.name(), "ratio": p.tube.ratio(), "r_inner": p.tube.r_inner, "r_outer": p.tube.r_outer,
        "mu": p.tube.mu, "sign": p.sign, "faces": p.faces, "wrinkling_face": p.wrinkling_face().name(),
        "m": mode.m, "alpha": mode.alpha, "r": mode.r, "u": mode.u, "v": mode.v,
    });
    write_text(
        &json,
        &serde_json::to_string_pretty(&doc).unwrap_or_default(),
    )?;
    let title = format!(
        "{} {}, Ro/Ri = {}, m = {}, alpha = {}",
        p.potential.name(),
        p.sign.name(),
        fmt_num(p.tube.ratio()),
        p.m,
        fmt_sig(alpha, 6, true)
    );
    let mut files = vec![csv, json];
    files.extend(wrinkled_tube(&stem, &title, &p.tube, &mode)?);
    Ok(files)
}

/// The critical mode of every (potential, sign) of `scene` written into `dir` (checked
/// writable), with the same failures, notes and exit code as `restube threshold` on the scene.
pub fn modes(scene: &Scene, dir: &Path) -> Result<String, AppError> {
    let (m_min, _) = scene.modes.bounds()?;
    let reports = thresholds(scene, Method::Riccati)?;
    let mut text = String::new();
    for (r, p) in reports.iter().zip(scene.problems(m_min)?) {
        text += &format!(
            "{} {} {} faces: {}\n",
            p.potential,
            p.sign.name(),
            p.faces.name(),
            r.critical_line()
        );
        for line in r.failure_lines().iter().chain(&r.notes()) {
            text += &format!("  {line}\n");
        }
        let Some(c) = r.critical else {
            text += "  no mode to draw\n";
            continue;
        };
        let alpha = c.alpha.unwrap_or_default();
        for f in write_mode(&p.with_m(c.m), alpha, dir)? {
            text += &format!("  wrote {}\n", f.display());
        }
    }
    complete_or(text, reports.iter().map(|r| r.errors.len()).sum())
}
