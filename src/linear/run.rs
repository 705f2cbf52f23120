//! The thresholds of a scene by a linear-stability method (Riccati by default): every
//! (potential, sign) of the scene scanned over m, the scan extended until the critical m is
//! bracketed unless the scene fixes the range (`restube threshold`, and the first part of
//! `restube mode`, `restube run`).

use crate::error::AppError;
use crate::output::progress::Progress;
use crate::output::report::ThresholdReport;
use crate::scene::Scene;
use crate::stability::{critical_mode, Method, StabilityProblem, ThresholdScan, ThresholdSettings};

pub(crate) fn settings(scene: &Scene, method: Method) -> ThresholdSettings {
    ThresholdSettings {
        method,
        ..ThresholdSettings::for_scene_bound(scene.alpha_max, scene.accuracy)
    }
}

fn method_name(method: Method) -> &'static str {
    match method {
        Method::Riccati => "riccati",
        Method::Compound => "compound",
        Method::Collocation => "collocation",
    }
}

/// The scene's scan of one problem: m_min..=m_max, extended until the critical m is bracketed
/// unless the scene fixes the range.
fn scan(
    scene: &Scene,
    p: &StabilityProblem,
    s: &ThresholdSettings,
) -> Result<ThresholdScan, AppError> {
    let (m_min, m_max) = scene.modes.bounds()?;
    Ok(critical_mode(p, m_min, m_max, scene.modes.extends(), s)?)
}

/// Thresholds of every (potential, sign) of the scene.
pub fn thresholds(scene: &Scene, method: Method) -> Result<Vec<ThresholdReport>, AppError> {
    let (m_min, m_max) = scene.modes.bounds()?;
    let s = settings(scene, method);
    let mut out = Vec::new();
    let problems = scene.problems(m_min)?;
    let progress = Progress::new(problems.len() as u64, "problems");
    for p in problems {
        progress.set_message(&format!(
            "{} {}: m = {m_min}..{m_max}{}",
            p.potential,
            p.sign.name(),
            if scene.modes.extends() {
                " and beyond, to bracket the critical m"
            } else {
                ""
            }
        ));
        let scan = scan(scene, &p, &s)?;
        progress.step();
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
    progress.finish();
    Ok(out)
}
