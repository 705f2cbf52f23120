//! The critical wavenumber: the minimum over m of the threshold envelope |alpha_c|(m), with the
//! evidence that no m outside the scan has a lower threshold.
//!
//! For large m the mode is a surface wave on the wrinkling face and |alpha_c|(m) tends to the
//! amplitude at which that face's hoop stress reaches Biot's value (physics.md §4), with a
//! correction that falls like 1/m: `|alpha_c| = alpha_B (1 + c/m + O(1/m^2))`. If c < 0 the
//! thresholds approach alpha_B from below and the envelope has a minimum at a finite m (the thin
//! walls: m = 90 at Ro/Ri = 1.1, beyond 600 at 1.01); if c > 0 they fall toward alpha_B and, unless
//! a finite m goes lower, the critical mode is m -> infinity (the tube wrinkles at Biot's
//! surface instability, at ever shorter wavelength).
//!
//! [`critical_mode`] scans m densely over the range asked, then (unless the range is fixed)
//! follows the minimum past the range's end on geometric samples of m, locates it on the integers
//! by golden-section search, and checks the *tail*: samples m_k = 2^k m_0 until either the gap to
//! alpha_B falls like 1/m (two successive halvings, within 0.35..0.65: the asymptotic regime, in
//! which the envelope is monotone) or the samples have risen over three doublings, to at least
//! twice the minimum (the thick exponential walls, whose minimum is set by the compressed
//! interior far below alpha_B and whose tail reaches the 1/m regime only at m ~ 1e4) or still
//! below alpha_B, which they approach (thin walls, whose tail reaches the 1/m regime only at
//! m ~ 100/(Ro/Ri - 1)). Between
//! samples the envelope is taken to be smooth: a second, deeper minimum narrower than a factor 2
//! in m between two higher samples is not looked for.

use super::{
    critical_amplitude, critical_amplitude_from, scan_modes, ModeFailure, ModeThreshold,
    StabilityProblem, ThresholdError, ThresholdScan, ThresholdSettings,
};
use serde::Serialize;

/// The largest wavenumber restube computes.
pub const M_LIMIT: u32 = 100_000;

/// How the critical m of a scan is established.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Bracket {
    /// The minimum is inside the scan and the thresholds beyond it rise: `tail` says how
    /// ("asymptotic": the 1/m approach to Biot's limit; "rising": three doublings of m), checked
    /// up to `checked_to`.
    Interior { tail: &'static str, checked_to: u32 },
    /// The thresholds fall toward Biot's limit and no finite m goes lower: the critical mode is
    /// m -> infinity, at `alpha` (Biot's value, signed). `largest_m` was the largest m computed.
    Infinite { alpha: f64, largest_m: u32 },
    /// The range was fixed by the user and its end `edge` is where the minimum lies: a wider
    /// range may find a lower threshold.
    RangeEdge { edge: u32 },
    /// The range was fixed by the user; the minimum is inside it (nothing is claimed beyond it).
    Fixed,
    /// Not established (why).
    Open { reason: String },
}

impl Bracket {
    /// One line for text output.
    pub fn describe(&self) -> String {
        match self {
            Bracket::Interior { tail: "asymptotic", checked_to } => format!(
                "the minimum over m is bracketed: beyond it the thresholds rise to Biot's limit, in its 1/m regime (checked to m = {checked_to})"
            ),
            Bracket::Interior { checked_to, .. } => {
                format!("the minimum over m is bracketed: beyond it the thresholds rise (checked to m = {checked_to})")
            }
            Bracket::Infinite { alpha, largest_m } => format!(
                "the thresholds fall toward Biot's surface instability as m grows: the critical mode is m -> infinity, alpha -> {alpha:+.10} (computed to m = {largest_m})"
            ),
            Bracket::RangeEdge { edge } => format!(
                "the lowest threshold is at the edge of the range asked (m = {edge}): a wider range (or leaving --m-min/--m-max out) may find a lower one"
            ),
            Bracket::Fixed => "the range of m was fixed; nothing is claimed outside it".into(),
            Bracket::Open { reason } => format!("the critical m could not be bracketed: {reason}"),
        }
    }
}

/// Thresholds keyed by m, computed at most once each.
struct Samples<'a> {
    problem: &'a StabilityProblem,
    settings: &'a ThresholdSettings,
    modes: Vec<ModeThreshold>,
    errors: Vec<ModeFailure>,
}

impl Samples<'_> {
    fn get(&self, m: u32) -> Option<&ModeThreshold> {
        self.modes.iter().find(|t| t.m == m)
    }

    /// |alpha_c|(m), or None (no threshold below alpha_max, or a failure, recorded).
    fn at(&mut self, m: u32, guess: Option<f64>) -> Option<f64> {
        if let Some(t) = self.get(m) {
            return t.alpha.map(f64::abs);
        }
        let p = self.problem.with_m(m);
        let result = match guess {
            Some(g) => critical_amplitude_from(&p, self.settings, g, 1.05),
            None => critical_amplitude(&p, self.settings),
        };
        let (a, failed) = match result {
            Ok(a) => (a, false),
            Err(e) => {
                self.errors.push(ModeFailure {
                    m,
                    error: e.to_string(),
                });
                (None, true)
            }
        };
        self.modes.push(ModeThreshold {
            m,
            alpha: a.map(|v| v * self.problem.sign.factor()),
            failed,
        });
        a
    }

    fn best(&self) -> Option<(u32, f64)> {
        self.modes
            .iter()
            .filter_map(|t| t.alpha.map(|a| (t.m, a.abs())))
            .min_by(|x, y| x.1.total_cmp(&y.1))
    }
}

/// The critical m of `problem` over `m_min..=m_max`, extended past `m_max` when `extend` (the user
/// did not fix the range), with the [`Bracket`] that says how it is established.
pub fn critical_mode(
    problem: &StabilityProblem,
    m_min: u32,
    m_max: u32,
    extend: bool,
    settings: &ThresholdSettings,
) -> Result<ThresholdScan, ThresholdError> {
    let dense = scan_modes(problem, m_min, m_max, settings)?;
    let mut samples = Samples {
        problem,
        settings,
        modes: dense.modes.clone(),
        errors: dense.errors.clone(),
    };
    let bracket = if !extend {
        match dense.critical {
            Some(c) if m_max > m_min && (c.m == m_max || (c.m == m_min && m_min > 2)) => {
                Bracket::RangeEdge { edge: c.m }
            }
            _ => Bracket::Fixed,
        }
    } else {
        extend_and_bracket(&mut samples, m_max)
    };
    let mut modes = samples.modes;
    modes.sort_by_key(|t| t.m);
    let mut errors = samples.errors;
    errors.sort_by_key(|e| e.m);
    let critical = match bracket {
        Bracket::Infinite { .. } => None,
        _ => super::threshold::lowest(&modes),
    };
    Ok(ThresholdScan {
        modes,
        critical,
        errors,
        bracket: Some(bracket),
    })
}

/// Follows the minimum past `m_max`, refines it, and checks the tail.
fn extend_and_bracket(samples: &mut Samples, m_max: u32) -> Bracket {
    let biot = samples.problem.biot_amplitude();
    let Some((mut m_c, mut a_c)) = samples.best() else {
        return Bracket::Open {
            reason: "no threshold in the range scanned".into(),
        };
    };
    let mut hi = m_max;
    // 1. Follow a minimum that sits at the upper end of what has been computed.
    while m_c == hi {
        if hi >= M_LIMIT {
            return Bracket::Open {
                reason: format!(
                    "the thresholds still fall at m = {M_LIMIT}, the largest m restube computes"
                ),
            };
        }
        let next = ((hi as f64 * 1.5).ceil() as u32).min(M_LIMIT);
        let a = samples.at(next, Some(a_c));
        match a {
            Some(a) if a < a_c => {
                (m_c, a_c) = (next, a);
            }
            Some(_) => {
                // The minimum lies in (previous sample, next): golden-section search on the integers.
                let lo = samples
                    .modes
                    .iter()
                    .filter(|t| t.m < m_c)
                    .map(|t| t.m)
                    .max()
                    .unwrap_or(m_c);
                if let Some((m, a)) = golden_integer(samples, lo, m_c, next) {
                    (m_c, a_c) = (m, a);
                }
            }
            None => {
                return Bracket::Open {
                    reason: format!("no threshold could be computed at m = {next}"),
                }
            }
        }
        hi = next;
        if m_c != hi {
            break;
        }
    }
    // 2. The tail beyond the minimum.
    let mut m = hi.max(m_c);
    let mut prev: Option<(u32, f64)> = samples.get(m).and_then(|t| t.alpha).map(|a| (m, a.abs()));
    let mut gaps: Vec<f64> = Vec::new();
    let mut rises = 0;
    loop {
        if m >= M_LIMIT {
            return Bracket::Open { reason: format!("the thresholds beyond the minimum are not yet in Biot's 1/m regime at m = {M_LIMIT}") };
        }
        let next = (2 * m).min(M_LIMIT);
        let Some(a) = samples.at(next, prev.map(|p| p.1).or(biot)) else {
            return Bracket::Open {
                reason: format!("no threshold could be computed at m = {next}"),
            };
        };
        if a < a_c {
            // A lower threshold beyond: follow it as a new minimum.
            let lo = m;
            a_c = follow_down(samples, lo, next, a).1;
            m = samples.modes.iter().map(|t| t.m).max().unwrap_or(next);
            prev = samples.get(m).and_then(|t| t.alpha).map(|x| (m, x.abs()));
            gaps.clear();
            rises = 0;
            continue;
        }
        if let Some((_, pa)) = prev {
            rises = if a > pa { rises + 1 } else { 0 };
        }
        if let Some(b) = biot {
            gaps.push(a / b - 1.0);
            let n = gaps.len();
            if n >= 3 {
                let (g0, g1, g2) = (gaps[n - 3], gaps[n - 2], gaps[n - 1]);
                let r1 = g1 / g0;
                let r2 = g2 / g1;
                let asymptotic =
                    g2.abs() < 0.1 && (0.35..=0.65).contains(&r1) && (0.35..=0.65).contains(&r2);
                if asymptotic {
                    if g2 > 0.0 && a_c >= b * (1.0 - 1e-12) {
                        return Bracket::Infinite {
                            alpha: b * samples.problem.sign.factor(),
                            largest_m: next,
                        };
                    }
                    return Bracket::Interior {
                        tail: "asymptotic",
                        checked_to: next,
                    };
                }
            }
        }
        // Rising over three doublings, and either far above the minimum or still below Biot's
        // limit, which it must approach (thin walls reach the 1/m regime only at m ~ 100/(Ro/Ri - 1)).
        if rises >= 3 && (a >= 2.0 * a_c || biot.is_some_and(|b| a < b)) {
            return Bracket::Interior {
                tail: "rising",
                checked_to: next,
            };
        }
        prev = Some((next, a));
        m = next;
    }
}

/// A minimum found at the tail sample `hi` (below every threshold before it): follow it up in m
/// while it keeps falling, then refine it on the integers. Returns (m_c, |alpha_c|).
fn follow_down(samples: &mut Samples, lo: u32, hi: u32, a_hi: f64) -> (u32, f64) {
    let (mut left, mut mid, mut a_mid) = (lo, hi, a_hi);
    loop {
        if mid >= M_LIMIT {
            return (mid, a_mid);
        }
        let next = ((mid as f64 * 1.5).ceil() as u32).min(M_LIMIT);
        match samples.at(next, Some(a_mid)) {
            Some(a) if a < a_mid => {
                left = mid;
                (mid, a_mid) = (next, a);
            }
            _ => return golden_integer(samples, left, mid, next).unwrap_or((mid, a_mid)),
        }
    }
}

/// The integer minimiser of the envelope in [lo, hi] given an interior point `mid` with a lower
/// threshold than both ends (golden-section search, then the neighbours checked).
fn golden_integer(samples: &mut Samples, lo: u32, mid: u32, hi: u32) -> Option<(u32, f64)> {
    const INV_PHI: f64 = 0.618_033_988_749_894_8;
    let (mut a, mut b) = (lo, hi);
    let mut best = (mid, samples.at(mid, None)?);
    while b - a > 3 {
        let x1 = a + (((b - a) as f64) * (1.0 - INV_PHI)).round() as u32;
        let x2 = (a + (((b - a) as f64) * INV_PHI).round() as u32).max(x1 + 1);
        let f1 = samples.at(x1, Some(best.1))?;
        let f2 = samples.at(x2, Some(best.1))?;
        if f1 < best.1 {
            best = (x1, f1);
        }
        if f2 < best.1 {
            best = (x2, f2);
        }
        if f1 <= f2 {
            b = x2;
        } else {
            a = x1;
        }
    }
    for m in a..=b {
        if let Some(f) = samples.at(m, Some(best.1)) {
            if f < best.1 {
                best = (m, f);
            }
        }
    }
    // The minimiser's neighbours are higher (a local minimum on the integers).
    for m in [best.0.saturating_sub(1).max(2), best.0 + 1] {
        if let Some(f) = samples.at(m, Some(best.1)) {
            if f < best.1 {
                best = (m, f);
            }
        }
    }
    Some(best)
}
