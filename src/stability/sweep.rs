//! Thresholds over a range of Ro/Ri (the paper's instability curves, Figs. 2–6), in parallel.

use super::{scan_modes, StabilityProblem, ThresholdError, ThresholdScan, ThresholdSettings};
use crate::model::{ModelError, Tube};
use rayon::prelude::*;
use serde::Serialize;

/// The thresholds of every m at one Ro/Ri.
#[derive(Debug, Clone, Serialize)]
pub struct SweepPoint {
    pub ratio: f64,
    #[serde(flatten)]
    pub scan: ThresholdScan,
}

/// `count` ratios evenly spaced from `first` to `last` (inclusive); parses "1.1:4:60".
pub fn parse_ratios(text: &str) -> Result<Vec<f64>, ModelError> {
    let bad = || ModelError::Parameter {
        name: "ratios",
        value: f64::NAN,
        extra: ", given as FIRST:LAST:COUNT with 1 < FIRST < LAST and COUNT >= 2, e.g. 1.1:4:60",
    };
    let parts: Vec<&str> = text.split(':').collect();
    if parts.len() != 3 {
        return Err(bad());
    }
    let first: f64 = parts[0].trim().parse().map_err(|_| bad())?;
    let last: f64 = parts[1].trim().parse().map_err(|_| bad())?;
    let count: usize = parts[2].trim().parse().map_err(|_| bad())?;
    if !(first.is_finite() && last.is_finite() && first > 1.0 && last > first && count >= 2) {
        return Err(bad());
    }
    Ok((0..count)
        .map(|i| first + (last - first) * i as f64 / (count - 1) as f64)
        .collect())
}

/// Thresholds for m in m_min..=m_max at every ratio (Ri = 1), computed in parallel with rayon;
/// `tick` is called once per finished ratio (for progress bars).
pub fn sweep_ratios(
    base: &StabilityProblem,
    ratios: &[f64],
    m_min: u32,
    m_max: u32,
    settings: &ThresholdSettings,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<SweepPoint>, ThresholdError> {
    ratios
        .par_iter()
        .map(|&ratio| {
            let tube = Tube {
                r_inner: 1.0,
                r_outer: ratio,
                mu: base.tube.mu,
            };
            let p = StabilityProblem {
                tube,
                ..base.clone()
            };
            let scan = scan_modes(&p, m_min, m_max, settings)?;
            tick();
            Ok(SweepPoint { ratio, scan })
        })
        .collect()
}
