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
//! follows the minimum past the range's end on geometric samples of m (x1.5; where the falling
//! samples' gap to alpha_B shrinks like 1/m over three of them, the answer is m -> infinity),
//! locates it on the integers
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

/// |alpha_c|(m) at one m, from a first guess when there is one: `Ok(None)` where no threshold
/// lies below the bound. The envelope logic sees the tube only through this and Biot's limit.
type ThresholdOf<'a> = dyn FnMut(u32, Option<f64>) -> Result<Option<f64>, ThresholdError> + 'a;

/// Thresholds keyed by m, computed at most once each.
struct Samples<'a> {
    threshold: &'a mut ThresholdOf<'a>,
    /// Biot's amplitude on the wrinkling face (physics.md §4), if that face is compressed.
    biot: Option<f64>,
    /// +1 tensile, -1 compressive: the sign of the alphas recorded.
    sign: f64,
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
        let (a, failed) = match (self.threshold)(m, guess) {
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
            alpha: a.map(|v| v * self.sign),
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
    let mut threshold = |m: u32, guess: Option<f64>| {
        let p = problem.with_m(m);
        match guess {
            Some(g) => critical_amplitude_from(&p, settings, g, 1.05),
            None => critical_amplitude(&p, settings),
        }
    };
    let mut samples = Samples {
        threshold: &mut threshold,
        biot: problem.biot_amplitude(),
        sign: problem.sign.factor(),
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
    let biot = samples.biot;
    let Some((mut m_c, mut a_c)) = samples.best() else {
        return Bracket::Open {
            reason: "no threshold in the range scanned".into(),
        };
    };
    let mut hi = m_max;
    // Gaps a / alpha_B - 1 of the samples that kept falling: in the 1/m regime each step of
    // x1.5 in m divides the gap by 1.5.
    let mut falling: Vec<f64> = Vec::new();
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
                if let Some(b) = biot {
                    falling.push(a / b - 1.0);
                    if in_one_over_m_regime(&falling, 1.5) && falling[falling.len() - 1] > 0.0 {
                        return Bracket::Infinite {
                            alpha: b * samples.sign,
                            largest_m: next,
                        };
                    }
                }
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
            if in_one_over_m_regime(&gaps, 2.0) {
                if gaps[gaps.len() - 1] > 0.0 && a_c >= b * (1.0 - 1e-12) {
                    return Bracket::Infinite {
                        alpha: b * samples.sign,
                        largest_m: next,
                    };
                }
                return Bracket::Interior {
                    tail: "asymptotic",
                    checked_to: next,
                };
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

/// Whether the last three gaps to Biot's limit, sampled at m growing by `factor` each time,
/// shrink like 1/m: small (< 0.1), of one sign, each ratio within 30 % of 1 / factor.
fn in_one_over_m_regime(gaps: &[f64], factor: f64) -> bool {
    let n = gaps.len();
    let near = |r: f64| (r * factor - 1.0).abs() <= 0.3;
    n >= 3
        && gaps[n - 1].abs() < 0.1
        && near(gaps[n - 2] / gaps[n - 3])
        && near(gaps[n - 1] / gaps[n - 2])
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

#[cfg(test)]
mod tests {
    //! The bracketing logic on synthetic envelopes `alpha_B (1 + c/m + d/m^2)`: the shapes of the
    //! large-m expansion above, with the minimum where the algebra puts it.
    use super::*;

    const BIOT: f64 = 2.5;

    /// `extend_and_bracket` after a dense scan of 2..=m_max of `envelope`, compressive (sign -1).
    fn bracket_of(envelope: impl Fn(f64) -> f64, m_max: u32) -> (Bracket, Vec<ModeThreshold>) {
        let mut threshold = |m: u32, _guess: Option<f64>| Ok(Some(envelope(m as f64)));
        let mut samples = Samples {
            threshold: &mut threshold,
            biot: Some(BIOT),
            sign: -1.0,
            modes: Vec::new(),
            errors: Vec::new(),
        };
        for m in 2..=m_max {
            samples.at(m, None);
        }
        let bracket = extend_and_bracket(&mut samples, m_max);
        (bracket, samples.modes)
    }

    fn lowest_m(modes: &[ModeThreshold]) -> u32 {
        super::super::threshold::lowest(modes)
            .expect("a threshold")
            .m
    }

    #[test]
    fn thresholds_falling_to_biot_are_the_m_to_infinity_case() {
        let (bracket, modes) = bracket_of(|m| BIOT * (1.0 + 2.0 / m + 1.0 / (m * m)), 40);
        let text = bracket.describe();
        assert!(
            text.contains("m -> infinity") && text.contains("-2.5000000000"),
            "{text}"
        );
        match bracket {
            Bracket::Infinite { alpha, largest_m } => {
                assert_eq!(alpha, -BIOT, "Biot's value, with the sign of the scan");
                assert!(largest_m > 40, "followed past the range: {largest_m}");
            }
            other => panic!("expected m -> infinity, got {other:?}"),
        }
        assert!(modes.iter().all(|t| t.alpha.unwrap().abs() > BIOT));
    }

    #[test]
    fn a_finite_minimum_below_biot_is_bracketed_where_the_algebra_puts_it() {
        // 1 - 3/m + 40/m^2 is least at m = 80/3: 27 on the integers (26.67 is nearer 27 and
        // the envelope is steeper on the left).
        let f = |m: f64| BIOT * (1.0 - 3.0 / m + 40.0 / (m * m));
        let (bracket, modes) = bracket_of(f, 40);
        assert!(matches!(bracket, Bracket::Interior { .. }), "{bracket:?}");
        assert_eq!(lowest_m(&modes), 27);
    }

    #[test]
    fn a_minimum_beyond_the_range_is_followed_out_of_it() {
        // Least at m = 2 * 3000 / 30 = 200, five times the range scanned.
        let f = |m: f64| BIOT * (1.0 - 30.0 / m + 3000.0 / (m * m));
        let (bracket, modes) = bracket_of(f, 40);
        assert!(matches!(bracket, Bracket::Interior { .. }), "{bracket:?}");
        assert_eq!(lowest_m(&modes), 200);
    }

    #[test]
    fn a_tail_that_never_settles_is_open_not_a_number() {
        // Falling without end, with no Biot limit to approach (an oscillating gap): never
        // asymptotic, never rising three times.
        let f = |m: f64| BIOT * (1.0 + 1.0 / m.sqrt()) * (1.0 + 0.3 * (m.ln() * 3.0).sin().abs());
        let (bracket, _) = bracket_of(f, 10);
        assert!(
            !matches!(bracket, Bracket::Infinite { .. }),
            "an irregular tail is not claimed as m -> infinity: {bracket:?}"
        );
    }
}
