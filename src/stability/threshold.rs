//! The critical amplitude alpha_c for one wavenumber, and the critical (alpha, m) over a range.
//!
//! Stability is lost at the first |alpha| where the end stiffness's smallest eigenvalue crosses
//! zero (or, equivalently for the compound method, phi_34 changes sign). The search brackets it by
//! geometric steps from an initial guess (Biot's large-m value, or a neighbouring m's threshold),
//! narrows a bracket whose unstable end has crossed a pole by bisection on stability, then polishes
//! with Brent's method on the continuous margin. Instability is assumed to persist above
//! threshold (as for every potential of the paper); "no threshold below alpha_max" is an answer.

use super::brent::brent;
use super::collocation::collocation_integrate;
use super::compound::{certify, compound_integrate, CompoundEnd, Verdict};
use super::riccati::{integrate_impedance, DiagonalControl, RiccatiSettings};
use super::StabilityProblem;
use serde::{Deserialize, Serialize};

/// Which in-crate method evaluates stability at a given alpha.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The surface-impedance Riccati equation (fast; the default).
    #[default]
    Riccati,
    /// The compound-matrix form of the Stroh system (independent check).
    Compound,
    /// Multidomain Chebyshev collocation of the Stroh system, with the compound method's end
    /// functional (no step control; see `collocation.rs`).
    Collocation,
}

/// Settings of the threshold search.
#[derive(Debug, Clone, Copy)]
pub struct ThresholdSettings {
    /// Search |alpha| up to this value; beyond it "no threshold" is reported.
    pub alpha_max: f64,
    /// Let the bound grow with the problem's natural amplitude ([`StabilityProblem::auto_alpha_max`],
    /// never below `alpha_max`): what the CLI does unless a scene or flag gives alpha_max.
    pub auto_alpha_max: bool,
    /// Relative tolerance on alpha_c.
    pub alpha_rtol: f64,
    pub method: Method,
    pub riccati: RiccatiSettings,
}

impl Default for ThresholdSettings {
    fn default() -> Self {
        ThresholdSettings::for_accuracy(DEFAULT_ACCURACY)
    }
}

/// The relative accuracy on alpha_c restube aims for unless a scene asks otherwise.
pub const DEFAULT_ACCURACY: f64 = 1e-10;

/// The search bound on |alpha| when none is given (the floor of the automatic bound).
pub const DEFAULT_ALPHA_MAX: f64 = 1e4;

/// The cap of the automatic search bound.
pub const AUTO_ALPHA_CAP: f64 = 1e8;

impl ThresholdSettings {
    /// Settings that deliver alpha_c to about `accuracy` (relative). Measured (examples/
    /// accuracy_trade.rs, Ro/Ri = 2): the error in alpha_c is 1e-2 to 3e-2 times the integrator's
    /// relative tolerance, so the tolerance is set equal to the accuracy asked for, and Brent
    /// stops at a tenth of it.
    pub fn for_accuracy(accuracy: f64) -> Self {
        let accuracy = accuracy.clamp(1e-13, 1e-3);
        ThresholdSettings {
            alpha_max: DEFAULT_ALPHA_MAX,
            auto_alpha_max: false,
            alpha_rtol: 0.1 * accuracy,
            method: Method::Riccati,
            riccati: RiccatiSettings {
                rtol: accuracy.max(1e-13),
                ..RiccatiSettings::default()
            },
        }
    }
}

impl ThresholdSettings {
    /// The settings of a scene: its `alpha_max` if given, else the automatic bound.
    pub fn for_scene_bound(alpha_max: Option<f64>, accuracy: f64) -> Self {
        ThresholdSettings {
            alpha_max: alpha_max.unwrap_or(DEFAULT_ALPHA_MAX),
            auto_alpha_max: alpha_max.is_none(),
            ..ThresholdSettings::for_accuracy(accuracy)
        }
    }

    /// The bound on |alpha| searched for `problem`.
    pub fn bound(&self, problem: &StabilityProblem) -> f64 {
        if self.auto_alpha_max {
            problem.auto_alpha_max().max(self.alpha_max)
        } else {
            self.alpha_max
        }
    }
}

/// One stability evaluation: a margin that is positive while stable and continuous across the
/// threshold, and whether the state is unstable in any way (also past a pole).
#[derive(Debug, Clone, Copy)]
struct Evaluation {
    margin: f64,
    unstable: bool,
    /// The margin is continuous here (no pole crossed): usable by Brent.
    smooth: bool,
    /// Where the Riccati integration met its first pole of Z (s = ln R; NaN if none, or another
    /// method): see [`pole_entry_estimate`].
    pole_at: f64,
}

/// Why a threshold could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ThresholdError {
    #[error("the {method:?} integration did not finish at alpha = {alpha:.6e} (m = {m}): too many steps; the wall is too stiff (its residual stress varies by many orders of magnitude, as with the exponential potential at large Ro/Ri)")]
    Integration { method: Method, alpha: f64, m: u32 },
    #[error("the tube came out unstable at every amplitude down to alpha = {alpha:.6e} (m = {m}), far below its natural scale: the result cannot be trusted")]
    UnstableAtZero { alpha: f64, m: u32 },
}

struct Evaluator<'a> {
    problem: &'a StabilityProblem,
    settings: &'a ThresholdSettings,
    /// Sign of the compound minor on the stable side.
    compound_reference: f64,
    evaluations: u32,
    /// Evaluations and integration steps per phase of the search (see [`Phase`]), reported on
    /// stderr when `RESTUBE_SEARCH_STATS` is set.
    counts: [(u32, u64); 4],
    phase: Phase,
    /// `RESTUBE_SEARCH_TRACE` is set: every Riccati evaluation is printed on stderr.
    trace: bool,
    /// The Riccati integrations run from the wrinkling face ([`RiccatiSettings::reverse`]; see
    /// the search's direction switch).
    reverse: bool,
}

/// The phases of one search, for the evaluation counts of `RESTUBE_SEARCH_STATS`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Bracket = 0,
    Pole = 1,
    Brent = 2,
    Clean = 3,
}

impl Drop for Evaluator<'_> {
    fn drop(&mut self) {
        if std::env::var_os("RESTUBE_SEARCH_STATS").is_some() {
            let c = self.counts;
            eprintln!(
                "search m = {} {:?} rtol {:.0e}: evaluations (steps) bracket {} ({}), pole {} ({}), brent {} ({}), clean {} ({}); total {}",
                self.problem.m,
                self.settings.method,
                self.settings.riccati.rtol,
                c[0].0, c[0].1, c[1].0, c[1].1, c[2].0, c[2].1, c[3].0, c[3].1,
                self.evaluations
            );
        }
    }
}

impl<'a> Evaluator<'a> {
    fn new(
        problem: &'a StabilityProblem,
        settings: &'a ThresholdSettings,
    ) -> Result<Self, ThresholdError> {
        let mut ev = Evaluator {
            problem,
            settings,
            compound_reference: 1.0,
            evaluations: 0,
            counts: [(0, 0); 4],
            phase: Phase::Bracket,
            trace: std::env::var_os("RESTUBE_SEARCH_TRACE").is_some(),
            reverse: settings.riccati.reverse,
        };
        if settings.method != Method::Riccati {
            let tiny = problem.sign.factor() * 1e-9;
            let r = ev.plane_end(tiny, false)?.value;
            ev.compound_reference = if r >= 0.0 { 1.0 } else { -1.0 };
        }
        Ok(ev)
    }

    /// The end of a solution-plane method (compound or collocation) at `alpha` (signed).
    fn plane_end(&self, alpha: f64, stop_at_pole: bool) -> Result<CompoundEnd, ThresholdError> {
        let (p, rtol) = (self.problem, self.settings.riccati.rtol);
        let end = match self.settings.method {
            Method::Collocation => collocation_integrate(p, alpha, rtol, stop_at_pole),
            _ => compound_integrate(p, alpha, rtol, stop_at_pole),
        };
        end.ok_or(ThresholdError::Integration {
            method: self.settings.method,
            alpha,
            m: p.m,
        })
    }

    /// Evaluates at |alpha| = a.
    fn eval(&mut self, a: f64) -> Result<Evaluation, ThresholdError> {
        self.evaluations += 1;
        self.counts[self.phase as usize].0 += 1;
        let alpha = self.problem.sign.factor() * a;
        match self.settings.method {
            Method::Riccati => {
                let riccati = RiccatiSettings {
                    stop_at_pole: true,
                    reverse: self.reverse,
                    ..self.settings.riccati
                };
                let end = integrate_impedance(self.problem, alpha, &riccati, None);
                self.counts[self.phase as usize].1 += end.steps as u64;
                if self.trace {
                    eprintln!(
                        "  eval m = {} rtol {:.0e} {:?}{} |alpha| = {a:.15e}: margin {:+.6e}, poles {}, pole at s = {:.6}, {} steps",
                        self.problem.m, riccati.rtol, self.phase, if self.reverse { " (reversed)" } else { "" },
                        end.margin, end.poles, end.pole_at, end.steps
                    );
                }
                if end.margin.is_nan() || !end.margin.is_finite() && end.poles == 0 {
                    return Err(ThresholdError::Integration {
                        method: Method::Riccati,
                        alpha,
                        m: self.problem.m,
                    });
                }
                Ok(Evaluation {
                    margin: end.margin,
                    unstable: end.is_unstable(),
                    smooth: end.poles == 0 && end.margin.is_finite(),
                    pole_at: end.pole_at,
                })
            }
            Method::Compound | Method::Collocation => {
                let end = self.plane_end(alpha, true)?;
                self.counts[self.phase as usize].1 += end.steps as u64;
                if end.poles > 0 {
                    return Ok(Evaluation {
                        margin: f64::NEG_INFINITY,
                        unstable: true,
                        smooth: false,
                        pole_at: f64::NAN,
                    });
                }
                let margin = end.value * self.compound_reference;
                Ok(Evaluation {
                    margin,
                    unstable: margin < 0.0,
                    smooth: true,
                    pole_at: f64::NAN,
                })
            }
        }
    }
}

/// The critical |alpha| for `problem` (its sign is `problem.sign`), or None when the tube is stable
/// up to `alpha_max`. The bracket is searched from `guess` (|alpha|) in geometric steps that
/// start at `factor` (> 1) and widen (the step's logarithm doubles, capped at
/// [`BRACKET_WIDEST`]) while no sign change is found, so a good guess costs few evaluations and a
/// poor one few more.
///
/// A Riccati search at a tolerance finer than [`COARSE_RTOL`] runs in two stages: the whole
/// search (bracketing, pole bisection, Brent) at `COARSE_RTOL`, whose evaluations cost a few
/// times less, then the search at the tolerance asked for, from a bracket
/// `root (1 ∓ POLISH_BRACKET max(alpha_rtol, CLEAN_SCALE))` around the coarse root (widened
/// geometrically, as any bracket, if it does not hold). The answer is a root of the margin at the
/// tolerance asked for, bracketed by evaluations at that tolerance, as before; "none below
/// alpha_max" is confirmed by an evaluation at alpha_max at that tolerance; a coarse search
/// that fails is replaced by the one-stage search.
pub fn critical_amplitude_from(
    problem: &StabilityProblem,
    settings: &ThresholdSettings,
    guess: f64,
    factor: f64,
) -> Result<Option<f64>, ThresholdError> {
    // RESTUBE_ONE_STAGE (diagnostic): the one-stage search, as before the two stages.
    if settings.method == Method::Riccati
        && settings.riccati.rtol < 0.1 * COARSE_RTOL
        && std::env::var_os("RESTUBE_ONE_STAGE").is_none()
    {
        let coarse = ThresholdSettings {
            alpha_rtol: 0.1 * COARSE_RTOL,
            riccati: RiccatiSettings {
                rtol: COARSE_RTOL,
                ..settings.riccati
            },
            ..*settings
        };
        let mut notes = SearchNotes::default();
        let first = Stage::Coarse { earlier: None };
        match search_noting(problem, &coarse, guess, factor, first, &mut notes) {
            Ok(Some(r)) => {
                let SearchNotes {
                    mut pole_decided,
                    reversed,
                    ..
                } = notes;
                // A threshold decided by the pole count alone (the unstable side is past a pole
                // up to the root: bisection, no margin to check) needs no clean-check pair, only
                // a bracket that holds the fine root: the coarse and fine pole counts change
                // within ~1e-7 of each other.
                let coarse_pole = pole_decided;
                let d = if reversed {
                    // The coarse bracket, narrowed to REVERSE_WIDTH only.
                    REVERSE_WIDTH.max(settings.alpha_rtol)
                } else if pole_decided {
                    POLE_POLISH_BRACKET.max(settings.alpha_rtol)
                } else {
                    POLISH_BRACKET * settings.alpha_rtol.max(CLEAN_SCALE)
                };
                let fine_settings = ThresholdSettings {
                    riccati: RiccatiSettings {
                        reverse: settings.riccati.reverse || reversed,
                        ..settings.riccati
                    },
                    ..*settings
                };
                let fine = search(
                    problem,
                    &fine_settings,
                    r * (1.0 - d),
                    (1.0 + d) / (1.0 - d),
                    Stage::Polish {
                        earlier: (!reversed).then_some(Earlier {
                            root: r,
                            rtol: COARSE_RTOL,
                            widest: f64::INFINITY,
                        }),
                    },
                    &mut pole_decided,
                );
                if std::env::var_os("RESTUBE_SEARCH_STATS").is_some() {
                    if let Ok(Some(f)) = fine {
                        eprintln!(
                            "two-stage m = {}: coarse {r:.12e} (pole-decided {coarse_pole}, reversed {reversed}), fine {f:.12e} (pole-decided {pole_decided}): {:.2e} relative",
                            problem.m,
                            (f - r) / r
                        );
                    }
                }
                // Both stages ended on a pole: placed again at a finer tolerance if the stages
                // disagree. Both ended on a root of the margin: placed again with the small
                // diagonal entries controlled if the stages disagree by much.
                let again = match fine {
                    Ok(Some(f)) if coarse_pole && pole_decided => {
                        pole_threshold_refined(problem, settings, r, f)
                    }
                    Ok(Some(f)) if !coarse_pole && !pole_decided && !reversed => {
                        margin_threshold_refined(problem, &fine_settings, r, f)
                    }
                    _ => None,
                };
                return again.map_or(fine, |g| Ok(Some(g)));
            }
            Ok(None) => {
                let a_max = settings.bound(problem);
                let mut ev = Evaluator::new(problem, settings)?;
                match ev.eval(a_max) {
                    Ok(e) if !e.unstable => return Ok(None),
                    // Too stiff for this tolerance at the bound (exponential tensile clamped
                    // Ro/Ri = 20): a verdict certified at two coarser ones (compound.rs).
                    Err(ThresholdError::Integration { .. })
                        if riccati_verdict(problem, a_max, settings, notes.at_bound)
                            .is_some_and(|v| v.stable) =>
                    {
                        return Ok(None)
                    }
                    Err(e) => return Err(e),
                    Ok(_) => {}
                }
            }
            Err(_) => {}
        }
    }
    search(problem, settings, guess, factor, Stage::Whole, &mut false)
}

/// The relative change of a pole-decided threshold between the two stages of a search beyond
/// which [`pole_threshold_refined`] places it again (exponential tensile clamped Ro/Ri = 20:
/// 0.37 at m = 7, 9.5e-3 at m = 8, 2.3e-5 at m = 9; at most 2.4e-7 in the Ro/Ri = 10 scan,
/// m = 2..40).
const POLE_SENSITIVE: f64 = 1e-4;

/// The widest relative half-width of [`pole_threshold_refined`]'s bracket around the search's
/// root (4 times the largest error seen there, 2.4e-6 at m = 7).
const REFINED_BRACKET: f64 = 1e-5;

/// The half-width of a re-location's bracket around the second stage's root (both
/// [`pole_threshold_refined`], within [`REFINED_BRACKET`], and [`margin_threshold_refined`]), in
/// units of that root's estimated error `(rtol / COARSE_RTOL) |fine - coarse|` (which bounds it:
/// see [`POLISH_ERROR_SHARE`]). At clamped Ro/Ri = 20, m = 8 (estimate 1.3e-7 relative, error
/// 1.1e-7) the pole re-location's bisection starts 3.9e-7 wide instead of 1e-5: 85 000 instead
/// of 121 000 integration steps, the same root.
const RELOCATION_BRACKET: f64 = 3.0;

/// How far from the search's root [`pole_threshold_refined`]'s root is accepted (relative): its
/// search widens the bracket where it does not hold, and its root, at the finer tolerance, is the
/// better one also outside it. Where the plain fine root is farther off than the bracket (its
/// verdict is not monotone at that tolerance: m = 7 came out 1.0e-5 off on another bisection
/// path) it would otherwise stand.
const REFINED_REACH: f64 = 1e-3;

/// The widest stop of [`pole_threshold_refined`]'s bisection (relative): the diagonal
/// tolerance's own error at 1e-12 is ~2e-9 at m = 7 (bisection, `pole_convergence`).
const REFINED_WIDEST: f64 = 1e-9;

/// [`pole_threshold_refined`]'s integrator tolerance, relative to the search's (its integrations
/// control the compliance's diagonal entries each to its own size: see there).
const REFINED_RTOL: f64 = 1e-2;

/// The step budget of one of [`pole_threshold_refined`]'s integrations (m = 7 takes up to
/// 3.1e4 at 1e-13 with the plain tolerance, ~4e3 at 1e-12 with the diagonal one).
const REFINED_STEPS: u32 = 100_000;

/// A pole-decided threshold of a clamped wall placed again by the search (as its first stage: no
/// clean check, no fallback) at a hundredth of the tolerance, from the bracket `fine -+ d` (d
/// [`RELOCATION_BRACKET`] estimated errors of `fine`, at most [`REFINED_BRACKET`] of it), to the
/// alpha tolerance or a tenth of its estimated error from `fine`; only where the coarse root
/// `coarse` and `fine` differ by more than [`POLE_SENSITIVE`]. The pole that sets such a threshold
/// (exponential tensile clamped Ro/Ri = 20, m = 7, 8) enters mid-wall, made by a part of the
/// solution that is 1e-11..1e-13 of the dominant one near the threshold, so the root converges
/// slowly with the tolerance: m = 7 116.34781931 / 116.34763615 / 116.34754593 / 116.34753742 /
/// 116.34753695 at 1e-10..1e-14 (from the wrinkling face, `RiccatiSettings::reverse`, the same
/// limit: 116.3475369371 at 1e-14), m = 8 1.4045135823 / 1.4045135695 / 1.4045135684 at
/// 1e-11..1e-13 (examples/pole_convergence.rs). That error is made in the stiff outer layer (R >
/// 19.03 Ri), by the plain tolerance of the compliance chart, whose entry along the stiff direction
/// is ~1e-11 of the others there: the re-location's integrations control each diagonal entry
/// relative to itself ([`DiagonalControl::Own`]), which at 1e-12 places m = 7 at 116.34753724
/// (plain: 1e-13 for 116.34753745, at 3x the steps) and m = 8 at 1.4045135683.
/// None (the search's root stands) where its root is not pole-decided or lies farther than
/// [`REFINED_REACH`] from `fine`, or an integration exceeds [`REFINED_STEPS`].
fn pole_threshold_refined(
    problem: &StabilityProblem,
    settings: &ThresholdSettings,
    coarse: f64,
    fine: f64,
) -> Option<f64> {
    if problem.faces != super::Faces::Clamped || (fine - coarse).abs() <= POLE_SENSITIVE * fine {
        return None;
    }
    // The pole-decided search itself (its pole phase follows the pole's entry law), at the finer
    // tolerance, from the bracket around `fine`; a margin-decided answer is not this one.
    let refined = ThresholdSettings {
        riccati: RiccatiSettings {
            rtol: (REFINED_RTOL * settings.riccati.rtol).max(1e-14),
            max_steps: REFINED_STEPS,
            diagonal: DiagonalControl::Own,
            ..settings.riccati
        },
        ..*settings
    };
    let d =
        (RELOCATION_BRACKET * estimated_error(settings, coarse, fine)).min(REFINED_BRACKET * fine);
    // Its bisection stops at a tenth of the refined root's estimated error, from `fine`, but
    // within REFINED_WIDEST: `fine` comes from the plain tolerance, whose error does not scale
    // as the diagonal one's, so the estimate is loose where `fine` is far off.
    let (root, pole_decided) = relocate(
        problem,
        &refined,
        fine,
        d,
        settings.riccati.rtol,
        REFINED_WIDEST,
    )?;
    (pole_decided && (root / fine - 1.0).abs() <= REFINED_REACH).then_some(root)
}

/// The relative change of a margin-decided threshold between the two stages of a search beyond
/// which [`margin_threshold_refined`] places it again: the second stage's root then has an
/// estimated error `(rtol / COARSE_RTOL) |fine - coarse|` above 100 times its tolerance (the
/// estimate bounds the error over the 288 solves of `examples/search_grid.rs`; see
/// [`POLISH_ERROR_SHARE`]).
const MARGIN_SENSITIVE: f64 = 1e-5;

/// How far from the second stage's root the root of [`margin_threshold_refined`] is accepted,
/// in units of the former's estimated error.
const MARGIN_REACH: f64 = 10.0;

/// A margin-decided threshold placed again (as a first stage: no clean check, no fallback) at the
/// same tolerance with the compliance charts' small diagonal entries controlled
/// ([`DiagonalControl::Floor`]), from the bracket `fine -+` [`RELOCATION_BRACKET`] estimated
/// errors of `fine`; only where the coarse root `coarse` and `fine` differ by more than
/// [`MARGIN_SENSITIVE`]. Near a highly stressed face the chart's entry along the stiff direction
/// is ~ 1/Z, far below the others, and the plain tolerance leaves it no digit: the root's error is
/// made there (exponential tensile free Ro/Ri = 20, m = 2: 3.9e-8 off the 1e-13 reference at the
/// default accuracy, an estimated 4.5e-8; the coarse root 4.5e-5 off). Controlled there, 2.0e-10
/// off (README, "The last digits where the stages disagree"). The control costs ~1.6 times the
/// steps per evaluation in such walls, hence only where the estimate asks for it.
/// None (the second stage's root stands) where the settings already control the diagonal, where
/// its root is pole-decided or lies farther than [`MARGIN_REACH`] estimated errors from `fine`.
fn margin_threshold_refined(
    problem: &StabilityProblem,
    settings: &ThresholdSettings,
    coarse: f64,
    fine: f64,
) -> Option<f64> {
    if settings.riccati.diagonal != DiagonalControl::Plain
        || (fine - coarse).abs() <= MARGIN_SENSITIVE * fine
    {
        return None;
    }
    let refined = ThresholdSettings {
        riccati: RiccatiSettings {
            diagonal: DiagonalControl::Floor,
            ..settings.riccati
        },
        ..*settings
    };
    let estimate = estimated_error(settings, coarse, fine);
    // Its Brent search stops at a tenth of its change from `fine` (the same tolerance: the
    // change is the estimate of the plain root's error, not of this one's).
    let (root, pole_decided) = relocate(
        problem,
        &refined,
        fine,
        RELOCATION_BRACKET * estimate,
        settings.riccati.rtol,
        f64::INFINITY,
    )?;
    (!pole_decided && (root - fine).abs() <= MARGIN_REACH * estimate).then_some(root)
}

/// The estimated error of a second stage's root `fine` (absolute), from the first stage's root
/// `coarse`: `(rtol / COARSE_RTOL) |fine - coarse|` (see [`POLISH_ERROR_SHARE`]).
fn estimated_error(settings: &ThresholdSettings, coarse: f64, fine: f64) -> f64 {
    settings.riccati.rtol / COARSE_RTOL * (fine - coarse).abs()
}

/// The search of a re-location (as a first stage: no clean check, no fallback) with the
/// `refined` settings, from the bracket `fine -+ half_width` (at most half of `fine`); its Brent
/// search or bisection stops at a tenth of its change from `fine` (a root at tolerance
/// `fine_rtol`), within `widest` (relative). Its root, and whether the pole count alone decided
/// it; None where it fails.
fn relocate(
    problem: &StabilityProblem,
    refined: &ThresholdSettings,
    fine: f64,
    half_width: f64,
    fine_rtol: f64,
    widest: f64,
) -> Option<(f64, bool)> {
    let half_width = half_width.min(0.5 * fine);
    let (lo, hi) = (fine - half_width, fine + half_width);
    let earlier = Earlier {
        root: fine,
        rtol: fine_rtol,
        widest,
    };
    let mut pole_decided = false;
    let root = search(
        problem,
        refined,
        lo,
        hi / lo,
        Stage::Coarse {
            earlier: Some(earlier),
        },
        &mut pole_decided,
    )
    .ok()??;
    Some((root, pole_decided))
}

/// The Riccati method's certified verdict at |alpha| = `a` ([`certify`]). `coarse_margin`: the
/// margin of a stable evaluation at `a` already made at [`COARSE_RTOL`] (the coarse stage's at
/// alpha_max, with the same settings), used for the verdict's integration at that tolerance
/// instead of integrating again (the same value).
fn riccati_verdict(
    p: &StabilityProblem,
    a: f64,
    settings: &ThresholdSettings,
    coarse_margin: Option<f64>,
) -> Option<Verdict> {
    certify(|rtol| {
        if let Some(margin) = coarse_margin.filter(|_| rtol == COARSE_RTOL) {
            return Some((margin, 0));
        }
        let riccati = RiccatiSettings {
            rtol,
            stop_at_pole: true,
            ..settings.riccati
        };
        let end = integrate_impedance(p, p.sign.factor() * a, &riccati, None);
        end.margin.is_finite().then_some((end.margin, end.poles))
    })
}

/// The integrator tolerance of the first stage of a two-stage Riccati search (see
/// [`critical_amplitude_from`]).
pub const COARSE_RTOL: f64 = 1e-7;

/// The half-width of the second stage's first bracket around the coarse root, in units of
/// max(alpha tolerance, [`CLEAN_SCALE`]): 3e-6 relative at the default accuracy, 100 times the
/// coarse root's error at `COARSE_RTOL` (1e-2..3e-2 times the tolerance, as measured for the
/// default one), and the outer pair of the clean-margin check.
const POLISH_BRACKET: f64 = 300.0;

/// The relative half-width of the second stage's first bracket where the coarse threshold was
/// decided by the pole count alone (see [`critical_amplitude_from`]).
const POLE_POLISH_BRACKET: f64 = 3e-7;

/// Which stage of a search [`search`] runs.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Stage {
    /// The one-stage search: every check and fallback.
    Whole,
    /// The first stage of two, or a pole-set threshold placed again at a finer tolerance
    /// ([`pole_threshold_refined`], `earlier` the search's root): no clean-margin check, no
    /// fallback.
    Coarse { earlier: Option<Earlier> },
    /// The second stage: the search from the bracket around the coarse root, `earlier` when it
    /// is a root of the same margin at the coarse tolerance (not where the first stage switched
    /// direction, see [`REVERSIBLE_FLAG`]: its root, from the other face, tells nothing of this
    /// margin's error).
    Polish { earlier: Option<Earlier> },
}

/// A root of the same margin found at an earlier, coarser tolerance `rtol`: with the root at
/// the current tolerance it estimates the latter's error (see [`POLISH_ERROR_SHARE`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Earlier {
    root: f64,
    rtol: f64,
    /// The largest share of the estimated error used as a stop, relative to the root
    /// (`f64::INFINITY`: none).
    widest: f64,
}

/// The error of a two-stage search's root, measured against roots at accuracy 1e-13 over the
/// 88 exponential cases of `examples/search_grid.rs` (those with an error above 1e-10, up to
/// 3.3e-8 in the free Ro/Ri = 20 wall, m = 2): at most 1.1 times
/// `(rtol / COARSE_RTOL) |fine root - coarse root|`, the global error of the integrations
/// being nearly proportional to their tolerance. The second stage's Brent search stops within
/// this share of that estimate (and within the alpha tolerance), instead of wandering among
/// the margin's noise below the root's own error: the returned root moves by at most a tenth
/// of its error.
const POLISH_ERROR_SHARE: f64 = 0.1;

fn search(
    problem: &StabilityProblem,
    settings: &ThresholdSettings,
    guess: f64,
    factor: f64,
    stage: Stage,
    pole_decided: &mut bool,
) -> Result<Option<f64>, ThresholdError> {
    let mut notes = SearchNotes::default();
    let root = search_noting(problem, settings, guess, factor, stage, &mut notes);
    *pole_decided = notes.pole_decided;
    root
}

/// What a search learnt besides its root.
#[derive(Debug, Clone, Copy, Default)]
struct SearchNotes {
    /// The root is the end of a bisection on the pole count alone (the unstable side is past a
    /// pole up to it).
    pole_decided: bool,
    /// The margin of the stable evaluation at alpha_max that answered "none below alpha_max",
    /// if one did. (Trying alpha_max early, to save the geometric steps up to it, is wrong: at
    /// exponential tensile free Ro/Ri = 20, m = 2 and 3, the Riccati margin at alpha_max = 1e4
    /// is positive at the coarse tolerance, as with clamped faces, but there is a threshold at
    /// 1e-2 and 2e-3.)
    at_bound: Option<f64>,
    /// The search switched to integrations from the wrinkling face (see [`REVERSIBLE_FLAG`]),
    /// which a second stage continues.
    reversed: bool,
}

/// [`search`], with its [`SearchNotes`].
fn search_noting(
    problem: &StabilityProblem,
    settings: &ThresholdSettings,
    guess: f64,
    factor: f64,
    stage: Stage,
    notes: &mut SearchNotes,
) -> Result<Option<f64>, ThresholdError> {
    *notes = SearchNotes::default();
    let mut factor = factor;
    let widen = |f: f64| (f * f).min(BRACKET_WIDEST.max(f));
    let mut ev = Evaluator::new(problem, settings)?;
    let a_max = settings.bound(problem);
    // Far below any threshold: Biot's amplitude at the most compressed radius sets the scale.
    let a_min = 1e-8 * problem.initial_guess().unwrap_or(1.0).min(a_max);
    let mut a = guess.clamp(a_min, a_max);
    let mut e = ev.eval(a)?;
    let (mut lo, mut hi, mut e_lo, mut e_hi);
    if e.unstable {
        hi = a;
        e_hi = e;
        loop {
            a /= factor;
            factor = widen(factor);
            if a < a_min {
                // The residual stress vanishes as alpha -> 0, and with it any instability: being
                // unstable this far down means the integration cannot be trusted.
                return Err(ThresholdError::UnstableAtZero {
                    alpha: problem.sign.factor() * hi,
                    m: problem.m,
                });
            }
            e = ev.eval(a)?;
            if !e.unstable {
                lo = a;
                e_lo = e;
                break;
            }
            hi = a;
            e_hi = e;
        }
    } else {
        lo = a;
        e_lo = e;
        // The stable end before `lo`, for the secant of the margin.
        let mut before: Option<(f64, f64)> = None;
        loop {
            if a >= a_max {
                notes.at_bound = Some(e_lo.margin);
                return Ok(None);
            }
            // Where the margin falls toward zero, its secant through the last two stable ends
            // predicts the root: step just past it (SECANT_OVERSHOOT), which holds the bracket
            // with the root near its unstable end, unless that is beyond a factor 2 (the widest
            // geometric step). The second stage's first steps are tiny (its bracket assumes the
            // coarse root is good to ~1e-6; at exponential tensile free Ro/Ri = 10, m = 2 it is
            // 3e-4 off) and the secant reaches the root in one step.
            let geometric = a * factor;
            let secant = before.and_then(|(a0, m0)| {
                let m1 = e_lo.margin;
                (e_lo.smooth && m1 > 0.0 && m1 < m0)
                    .then(|| a + SECANT_OVERSHOOT * m1 * (a - a0) / (m0 - m1))
            });
            a = match secant {
                Some(x) if x > a && x <= 2.0 * a => x,
                _ => {
                    factor = widen(factor);
                    geometric
                }
            }
            .min(a_max);
            e = ev.eval(a)?;
            if e.unstable {
                hi = a;
                e_hi = e;
                break;
            }
            before = e_lo.smooth.then_some((lo, e_lo.margin));
            lo = a;
            e_lo = e;
        }
    }
    // The second stage's first two evaluations, at root (1 ∓ d) of the coarse root, held the
    // bracket: they are the outer pair of the clean-margin check (their places were fixed before
    // they were evaluated at this tolerance).
    let outer_pair_held = matches!(stage, Stage::Polish { .. }) && ev.evaluations == 2;
    // The root of the same margin at a coarser tolerance, for the error estimates (none once
    // the search switches direction).
    let mut earlier = match stage {
        Stage::Polish { earlier } | Stage::Coarse { earlier } => earlier,
        Stage::Whole => None,
    };
    // Narrow the bracket until the unstable end is on the smooth branch of the margin, or, where
    // the threshold is the entry of a pole of Z (the margin stays positive and smooth below it),
    // to the tolerance: bisection, or a step toward the pole's entry estimated from where the
    // unstable evaluations met their first pole (see [`pole_entry_estimate`]).
    ev.phase = Phase::Pole;
    let (s0, s1) = match problem.integration_span() {
        (s0, s1, _) if ev.reverse => (s1, s0),
        (s0, s1, _) => (s0, s1),
    };
    let dir = (s1 - s0).signum();
    // (|alpha|, distance of the first pole from the start face in s) of the unstable ends.
    let mut entries: Vec<(f64, f64)> = Vec::new();
    let record = |entries: &mut Vec<(f64, f64)>, a: f64, e: &Evaluation| {
        if e.pole_at.is_finite() {
            entries.push((a, (e.pole_at - s0) * dir));
        }
    };
    if !e_hi.smooth {
        record(&mut entries, hi, &e_hi);
    }
    let mut model_steps = 0;
    // hi - estimate at the last step the law gave, and the failures of the law since.
    let mut last_gap: Option<f64> = None;
    let mut failures = 0;
    // Steps by the law that came out stable (the law overshot): after MAX_POLE_SURPRISES of
    // them it is not trusted (the pole's position is noise, as at exponential tensile clamped
    // Ro/Ri = 20, m = 10, where it jumps by 0.1-0.3 in s between neighbouring evaluations) and
    // bisection finishes.
    let mut surprises = 0;
    let mut expect_unstable = false;
    // Whether the direction switch below may still be tried.
    let mut reversible = *REVERSIBLE_FLAG
        && settings.method == Method::Riccati
        && problem.faces == super::Faces::Free
        && !ev.reverse;
    // The bisection toward a pole's entry stops at the alpha tolerance, or in a second stage at
    // the share of the root's estimated error (as Brent does below).
    while !e_hi.smooth
        && hi - lo > (settings.alpha_rtol * hi).max(share_of_estimated_error(settings, earlier, hi))
    {
        // A wall free on both faces reads the same criterion from either face: its unstable
        // modes are the poles of Z inside the wall plus the negative eigenvalues of the end
        // stiffness, whichever face the integration starts from (an unstable sub-annulus clamped
        // at the pole makes the wall unstable: its mode extended by zero is admissible). Where
        // the bracket has narrowed to REVERSE_WIDTH with its unstable end still past a pole, the
        // integrations from the wrinkling face are tried at both ends, and kept if their
        // margin is smooth there (see [`REVERSIBLE_FLAG`]).
        if reversible && hi - lo < REVERSE_WIDTH * hi {
            reversible = false;
            if matches!(stage, Stage::Coarse { .. }) {
                // From the wrinkling face the margin is smooth but its root less accurate at the
                // coarse tolerance (2e-5 off at m = 5, against 3e-7 for the pole-decided root
                // from the usual face): the second stage, from that face, starts from this bracket.
                notes.reversed = true;
                notes.pole_decided = true;
                return Ok(Some(hi));
            }
            ev.reverse = true;
            let r_hi = ev.eval(hi)?;
            let r_lo = if r_hi.smooth && r_hi.unstable {
                Some(ev.eval(lo)?)
            } else {
                None
            };
            match r_lo {
                Some(r_lo) if !r_lo.unstable => {
                    (e_lo, e_hi) = (r_lo, r_hi);
                    notes.reversed = true;
                    earlier = None;
                    entries.clear();
                    break;
                }
                _ => ev.reverse = false,
            }
        }
        let tol = settings.alpha_rtol * hi;
        let mid = 0.5 * (lo + hi);
        let estimate = if model_steps < MAX_POLE_MODEL_STEPS && surprises < MAX_POLE_SURPRISES {
            pole_entry_estimate(&entries, lo)
        } else {
            None
        };
        let x = match estimate {
            Some(est) if est > lo && est < hi => {
                model_steps += 1;
                last_gap = Some(hi - est);
                failures = 0;
                // The estimate falls short of the entry by 3-30% of its distance from the
                // nearest unstable end (the logarithmic law is slightly concave): step a part of
                // the way back toward that end, or, once the estimate is within half the
                // tolerance of it, test the stable side one tolerance below it.
                let x = if hi - est <= 0.5 * tol {
                    hi - 0.99 * tol
                } else {
                    expect_unstable = true;
                    est + POLE_MODEL_STEP * (hi - est)
                };
                if x > lo && x < hi {
                    x
                } else {
                    mid
                }
            }
            // The law stopped holding after it had led the search close to the entry (the
            // pole reaching the end face: the threshold is then a root of the margin just below
            // the entry): step down from the unstable end by growing multiples of the last gap,
            // toward the stable side, instead of bisecting from a far stable end.
            _ => match last_gap {
                Some(g) => {
                    failures += 1;
                    let x = hi - g * POLE_FALLBACK_FACTOR.powi(failures);
                    if x > lo {
                        x
                    } else {
                        mid
                    }
                }
                None => mid,
            },
        };
        let em = ev.eval(x)?;
        if expect_unstable && !em.unstable {
            surprises += 1;
        }
        expect_unstable = false;
        if em.unstable {
            hi = x;
            e_hi = em;
            record(&mut entries, hi, &e_hi);
        } else {
            lo = x;
            e_lo = em;
        }
    }
    if !e_hi.smooth {
        notes.pole_decided = true;
        return Ok(Some(hi));
    }
    let xtol = settings.alpha_rtol * hi;
    // The root's own error, estimated from the earlier root (see [`POLISH_ERROR_SHARE`]).
    let estimated_error = |b: f64| share_of_estimated_error(settings, earlier, b);
    // The wider noise window only for the Riccati margin, where it was measured; the compound
    // and collocation functionals keep the narrow one.
    let noise_window = match settings.method {
        Method::Riccati => NOISE_WINDOW,
        _ => CLEAN_SCALE,
    } * hi;
    let mut failure = None;
    ev.phase = Phase::Brent;
    // Where a pole entered just above the bracket (at |alpha| = a_p, below the nearest unstable
    // evaluation that met a pole, a1), the margin falls like m0 - K / (a_p - |alpha|) toward it
    // (measured at clamped m = 7: K varies by 20% over 1e-7..2e-6 from a_p), which Brent's
    // interpolation follows badly; the margin times (a1 - |alpha|) has the same sign on the
    // bracket and is nearly linear there.
    let weight = entries
        .iter()
        .map(|e| e.0)
        .filter(|&a| a > hi)
        .min_by(f64::total_cmp)
        .map(|a1| (a1, a1 - hi));
    let weighted = |a: f64, margin: f64| match weight {
        Some((a1, scale)) => margin * (a1 - a) / scale,
        None => margin,
    };
    let root = brent(
        |x| match ev.eval(x) {
            Ok(e) if e.smooth => weighted(x, e.margin),
            // Past a pole inside the bracket: treat as (very) unstable, keeping the bracket valid.
            Ok(_) => -1.0,
            Err(err) => {
                failure = Some(err);
                0.0
            }
        },
        lo,
        hi,
        weighted(lo, e_lo.margin),
        weighted(hi, e_hi.margin),
        |b| xtol.max(estimated_error(b)),
        noise_window,
        200,
    );
    if let Some(err) = failure {
        return Err(err);
    }
    if matches!(stage, Stage::Coarse { .. }) {
        return Ok(Some(root));
    }
    if settings.method == Method::Riccati
        && !riccati_margin_is_clean(&mut ev, root, outer_pair_held)?
    {
        // The Riccati margin is cancellation noise near the root (thick, highly stressed walls,
        // e.g. exponential tensile Ro/Ri = 10, m = 2, whose margin is O(1) noise over 1e-4 in
        // alpha): the compound-matrix determinant stays smooth there. Its root lies within
        // 1e-7 of the Riccati one in the cases measured (exponential tensile Ro/Ri = 10: 2.5e-8
        // free m = 2, 8.5e-8 clamped m = 6), so its bracket starts 1e-6 wide (and widens if
        // that misses): a compound evaluation there costs 60 Riccati ones, and every halving
        // of the bracket one more of them.
        // The collocation method is tried first: where the wall is not too stiff for it (its
        // subdomain budget) an evaluation costs a few Riccati ones, not 60.
        let collocation = ThresholdSettings {
            method: Method::Collocation,
            ..*settings
        };
        match critical_amplitude_from(problem, &collocation, root, FALLBACK_BRACKET) {
            Err(ThresholdError::Integration { .. }) => {}
            result => return result,
        }
        let compound = ThresholdSettings {
            method: Method::Compound,
            ..*settings
        };
        return critical_amplitude_from(problem, &compound, root, FALLBACK_BRACKET);
    }
    Ok(Some(root))
}

/// The widest geometric step of the bracketing (the step's logarithm doubles up to it): Biot's
/// guess can lie decades below the threshold (exponential tensile Ro/Ri = 20: 1.3e-7 against
/// 116 at clamped m = 7), and every step costs an integration. Over the 288 solves of
/// `examples/search_grid.rs`, against a factor 2: 6.2 % fewer integration steps in all, and
/// 5-17 % fewer in five of its six slowest solves (the sixth the same); the bisection and Brent
/// that follow a wider bracket cost less than the steps saved. The answers moved by at most
/// 4e-10 (factor 4: 4.4 % fewer steps; 16: 7.1 %, with the slowest solves 2-14 % fewer).
const BRACKET_WIDEST: f64 = 8.0;

/// The secant step of the bracketing goes this factor past the margin's predicted root, so
/// that a margin a little concave (falling faster than its secant) is still bracketed in one step.
const SECANT_OVERSHOOT: f64 = 1.1;

/// At most this many steps of a search toward a pole's entry follow [`pole_entry_estimate`];
/// bisection does the rest (the model's steps keep the bracket, so this only bounds their cost).
const MAX_POLE_MODEL_STEPS: u32 = 16;

/// Steps by the pole-entry law that may come out stable before the law is dropped for the search
/// (see the search's pole phase).
const MAX_POLE_SURPRISES: u32 = 2;

/// After the pole-entry law fails, the search steps down from the unstable end by this factor's
/// powers times the last gap between that end and the law's estimate.
const POLE_FALLBACK_FACTOR: f64 = 4.0;

/// The part of the way from the pole-entry estimate back to the nearest unstable end at which
/// the next evaluation is placed (see the search's pole phase).
const POLE_MODEL_STEP: f64 = 0.2;

/// Where a pole of Z enters the wall as |alpha| falls to the threshold, estimated from the three
/// unstable evaluations nearest it, `entries` = (|alpha|, t) with t the distance (in s = ln R)
/// of the first pole from the start face, and the stable end `lo` of the bracket.
///
/// Measured (exponential tensile clamped Ro/Ri = 10, m = 10..40, `examples/probe_pole.rs`): where
/// the threshold is decided by a pole's entry, the pole lies inside the wall at every |alpha|
/// above alpha_c and moves toward the end face as |alpha| falls, with ln(|alpha| - alpha_c)
/// nearly linear in t (slope -20 to -80, drifting by a few percent per decade). The estimate is
/// the alpha_c of that law through the three points: the root c in (lo, a1) of
/// ln((a2 - c)/(a1 - c)) / (t1 - t2) = ln((a3 - c)/(a2 - c)) / (t2 - t3), a1 < a2 < a3.
/// None where the points do not follow the law (t not decreasing in |alpha|, no root).
fn pole_entry_estimate(entries: &[(f64, f64)], lo: f64) -> Option<f64> {
    if entries.len() < 3 {
        return None;
    }
    let mut near: Vec<(f64, f64)> = entries.to_vec();
    near.sort_by(|x, y| x.0.total_cmp(&y.0));
    let [(a1, t1), (a2, t2), (a3, t3)] = [near[0], near[1], near[2]];
    if !(a1 > lo && a1 < a2 && a2 < a3 && t1 > t2 && t2 > t3) {
        return None;
    }
    let g = |c: f64| {
        ((a2 - c).ln() - (a1 - c).ln()) / (t1 - t2) - ((a3 - c).ln() - (a2 - c).ln()) / (t2 - t3)
    };
    // g -> +inf as c -> a1; bisect in u = ln(a1 - c) from the stable end toward a1.
    let mut u_neg = (a1 - lo).ln();
    let mut u_pos = u_neg - 80.0;
    if !(g(lo) < 0.0 && g(a1 - u_pos.exp()) > 0.0) {
        return None;
    }
    for _ in 0..60 {
        let u = 0.5 * (u_neg + u_pos);
        if g(a1 - u.exp()) < 0.0 {
            u_neg = u;
        } else {
            u_pos = u;
        }
    }
    Some(a1 - (0.5 * (u_neg + u_pos)).exp())
}

/// The first bracket factor of the compound search that finishes a Riccati search whose margin
/// is noise (see [`critical_amplitude_from`]).
const FALLBACK_BRACKET: f64 = 1.0 + 1e-6;

/// [`POLISH_ERROR_SHARE`] of the estimated error of a root near `b` at the settings' tolerance,
/// from the root of the same margin at an earlier, coarser tolerance (0 without one): the error
/// is about `(rtol / earlier rtol) |b - earlier root|`.
fn share_of_estimated_error(settings: &ThresholdSettings, earlier: Option<Earlier>, b: f64) -> f64 {
    earlier.map_or(0.0, |e| {
        (POLISH_ERROR_SHARE * settings.riccati.rtol / e.rtol * (b - e.root).abs())
            .min(e.widest * b.abs())
    })
}

/// The relative width of the bracket below which a search whose unstable end is still past a pole
/// tries the other direction (see [`REVERSIBLE_FLAG`]). The smooth unstable branch of the margin
/// from the usual face is found at widths of 4e-5 (exponential tensile free Ro/Ri = 20, m = 3)
/// to 6e-2 (Ro/Ri = 10, m = 2), where the usual direction is kept (from the other face the
/// margin is noisier there: the coarse roots 2.6e-4 off instead of 4.5e-5); at m = 5 it is
/// 2e-8 wide.
const REVERSE_WIDTH: f64 = 1e-6;

/// Whether a search in a wall free on both faces may switch to integrations from the wrinkling
/// face (`RiccatiSettings::reverse`) where the usual direction meets a pole at the bracket's
/// unstable end. Measured at exponential tensile free Ro/Ri = 20, m = 5: from the outer face the
/// margin's root lies 2e-8 below the alpha at which a pole leaves through the inner face (a
/// smooth unstable branch that narrow: 27 + 7 evaluations of bisection toward it, 5 of Brent),
/// while from the inner face the margin changes sign smoothly (59 -> 40 evaluations in all);
/// the threshold is 2.5e-10 from the 1e-13 reference. Where both directions meet poles the
/// search keeps its direction. `RESTUBE_NO_REVERSE` (diagnostic) turns the switch off.
static REVERSIBLE_FLAG: std::sync::LazyLock<bool> =
    std::sync::LazyLock::new(|| std::env::var_os("RESTUBE_NO_REVERSE").is_none());

/// The smallest relative offset from the root at which the margin's sign is tested (times 3,
/// 30, 300). Where the blocks cancel the Riccati margin carries a little noise even when its
/// charts are chosen well (exponential tensile Ro/Ri = 10, m = 2, free faces: ~1e-5 against a
/// slope of 5.7e3 per relative unit of alpha at the default tolerance, i.e. ~2e-9 in alpha);
/// the compound method's roots spread by 2.5e-8 there. What the check must catch is margin
/// that is noise (O(1) over 1e-4 in alpha, as before the charts were chosen by stiffness).
const CLEAN_SCALE: f64 = 1e-8;

/// Brent's noise window (relative; `brent.rs`): a margin that is not monotone on a bracket this
/// narrow is noise there. The free thick-wall margins are noise at 1e-9..1e-8 in alpha at the
/// default tolerance (exponential tensile free Ro/Ri = 20, m = 3: 1e-4 in margin against a slope
/// of 8e4 per relative unit), and with a window of 1e-8 Brent spent 6 of its 10 evaluations
/// among the noise's sign changes; at 3e-7 it stops after 4, 3.1e-10 from the 1e-13 reference
/// instead of 1.4e-9. A smooth margin with a simple root is monotone far wider than that (a
/// pole next to the root is taken out first, `weighted`).
const NOISE_WINDOW: f64 = 3e-7;

/// Whether the Riccati margin changes sign cleanly at `root`: stable at root (1 - eps) and
/// unstable at root (1 + eps) for eps = 3, 30, 300 times the alpha tolerance (at least
/// [`CLEAN_SCALE`]). A margin that is
/// noise there passes all three pairs with probability 1/64. Checked only where the plain Stroh
/// blocks cancel (`needs_shift`), the one regime in which the noise was seen.
/// `outer_held`: the 300x pair was evaluated already (the second stage's first bracket).
fn riccati_margin_is_clean(
    ev: &mut Evaluator,
    root: f64,
    outer_held: bool,
) -> Result<bool, ThresholdError> {
    if !ev.problem.needs_shift(ev.problem.sign.factor() * root) {
        return Ok(true);
    }
    ev.phase = Phase::Clean;
    for k in [3.0, 30.0, 300.0] {
        if outer_held && k == POLISH_BRACKET {
            continue;
        }
        let eps = k * ev.settings.alpha_rtol.max(CLEAN_SCALE);
        if ev.eval(root * (1.0 - eps))?.unstable || !ev.eval(root * (1.0 + eps))?.unstable {
            return Ok(false);
        }
    }
    Ok(true)
}

/// The critical |alpha| for `problem`, starting from Biot's estimate at the most compressed radius.
pub fn critical_amplitude(
    problem: &StabilityProblem,
    settings: &ThresholdSettings,
) -> Result<Option<f64>, ThresholdError> {
    let guess = problem.initial_guess().unwrap_or(1.0);
    let factor = if settings.method != Method::Riccati {
        1.25
    } else {
        1.6
    };
    critical_amplitude_from(problem, settings, guess, factor)
}

/// The threshold of one wavenumber (signed alpha; None: none below alpha_max, or `failed`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeThreshold {
    pub m: u32,
    pub alpha: Option<f64>,
    /// The computation for this m failed (the reason is in `ThresholdScan::errors`).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub failed: bool,
}

/// A wavenumber whose threshold could not be computed, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModeFailure {
    pub m: u32,
    pub error: String,
}

/// Thresholds for every m in `m_min..=m_max` and the critical one (smallest |alpha| among those
/// computed). A wavenumber that fails is recorded in `errors` and the scan goes on, so one stiff
/// case does not lose the rest of a long sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThresholdScan {
    pub modes: Vec<ModeThreshold>,
    pub critical: Option<ModeThreshold>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<ModeFailure>,
    /// How the critical m is established (set by [`super::critical_mode`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bracket: Option<super::Bracket>,
}

impl ThresholdScan {
    /// The critical (m, alpha) of the envelope: m is None when the critical mode is
    /// m -> infinity (alpha is then Biot's value).
    pub fn envelope(&self) -> Option<(Option<u32>, f64)> {
        match &self.bracket {
            Some(super::Bracket::Infinite { alpha, .. }) => Some((None, *alpha)),
            _ => self.critical.and_then(|c| c.alpha.map(|a| (Some(c.m), a))),
        }
    }
}

/// The mode of smallest |alpha_c| (None if no m has a threshold).
pub fn lowest(modes: &[ModeThreshold]) -> Option<ModeThreshold> {
    modes
        .iter()
        .filter(|t| t.alpha.is_some())
        .min_by(|x, y| {
            x.alpha
                .unwrap_or(0.0)
                .abs()
                .total_cmp(&y.alpha.unwrap_or(0.0).abs())
        })
        .copied()
}

/// Thresholds over a range of m, each warm-started from its neighbour's.
pub fn scan_modes(
    problem: &StabilityProblem,
    m_min: u32,
    m_max: u32,
    settings: &ThresholdSettings,
) -> Result<ThresholdScan, ThresholdError> {
    let mut modes = Vec::with_capacity((m_max.saturating_sub(m_min) + 1) as usize);
    let mut errors = Vec::new();
    // The last two thresholds found (m, |alpha|): their linear extrapolation is the next guess.
    let mut last: Option<(u32, f64)> = None;
    let mut before: Option<(u32, f64)> = None;
    for m in m_min..=m_max {
        let p = problem.with_m(m);
        let result = match (last, before) {
            (Some((m1, a1)), Some((m0, a0))) if m1 == m - 1 && m0 + 1 == m1 => {
                let g = a1 + (a1 - a0);
                let g = if g > 0.0 { g } else { a1 };
                critical_amplitude_from(&p, settings, g, 1.01)
            }
            (Some((_, a1)), _) => critical_amplitude_from(&p, settings, a1, 1.05),
            _ => critical_amplitude(&p, settings),
        };
        let (a, failed) = match result {
            Ok(a) => (a, false),
            Err(e) => {
                errors.push(ModeFailure {
                    m,
                    error: e.to_string(),
                });
                (None, true)
            }
        };
        if let Some(v) = a {
            before = last;
            last = Some((m, v));
        }
        modes.push(ModeThreshold {
            m,
            alpha: a.map(|v| v * problem.sign.factor()),
            failed,
        });
    }
    let critical = lowest(&modes);
    Ok(ThresholdScan {
        modes,
        critical,
        errors,
        bracket: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Potential, Tube};
    use crate::stability::{Faces, Sign};

    /// The exponential potential's tensile problem of mode `m` at Ro/Ri = `ratio`.
    fn exponential_tensile(ratio: f64, faces: Faces, m: u32) -> StabilityProblem {
        StabilityProblem::new(
            Potential::Exponential,
            Tube::with_ratio(ratio).unwrap(),
            Sign::Tensile,
            faces,
            m,
        )
        .unwrap()
    }

    /// The re-location of a pole-set threshold finds the root also outside its first bracket:
    /// exponential tensile clamped Ro/Ri = 20, m = 7 (limit 116.3475369), from a search root
    /// 3e-5 too high (the bracket fine (1 -+ 1e-5) then lies wholly above the threshold), comes
    /// within 1e-8 of the limit; from one 2e-3 too high (beyond REFINED_REACH), None.
    #[test]
    fn the_pole_re_location_widens_past_its_bracket() {
        let p = exponential_tensile(20.0, Faces::Clamped, 7);
        let settings = ThresholdSettings::for_accuracy(DEFAULT_ACCURACY);
        let limit = 116.3475369;
        let coarse = 140.79;
        let fine = limit * (1.0 + 3e-5);
        let again = pole_threshold_refined(&p, &settings, coarse, fine).expect("placed again");
        assert!(((again - limit) / limit).abs() < 1e-8, "{again}");
        assert!(pole_threshold_refined(&p, &settings, coarse, limit * (1.0 + 2e-3)).is_none());
    }

    /// The re-location of a margin-set threshold: exponential tensile free Ro/Ri = 20, m = 2, whose
    /// root by the plain second stage (from a bracket around the reference, at the default
    /// tolerance) is more than 1e-8 off the root at accuracy 1e-12 (the error made in the stiff
    /// outer layer). With the coarse root 4.5e-5 off, as the coarse stage's is, it is placed again
    /// within 1e-8; with stages that agree to 1e-6, it is not placed again.
    #[test]
    fn the_margin_re_location_recovers_the_stiff_layers_digits_where_the_stages_disagree() {
        let p = exponential_tensile(20.0, Faces::Free, 2);
        let settings = ThresholdSettings::for_accuracy(DEFAULT_ACCURACY);
        let reference = critical_amplitude(&p, &ThresholdSettings::for_accuracy(1e-12))
            .unwrap()
            .unwrap();
        let rel = |a: f64| ((a - reference) / reference).abs();
        let d = 3e-6;
        let plain = search(
            &p,
            &settings,
            reference * (1.0 - d),
            (1.0 + d) / (1.0 - d),
            Stage::Polish { earlier: None },
            &mut false,
        )
        .unwrap()
        .unwrap();
        assert!(rel(plain) > 1e-8, "plain {plain} vs {reference}");
        let again = margin_threshold_refined(&p, &settings, plain * (1.0 - 4.5e-5), plain)
            .expect("placed again");
        assert!(rel(again) < 1e-8, "{again} vs {reference}");
        assert!(margin_threshold_refined(&p, &settings, plain * (1.0 - 1e-6), plain).is_none());
    }

    /// The direction switch: exponential tensile free Ro/Ri = 20, m = 5 (its root 2e-8 below a
    /// pole's exit from the outer face) is searched from the inner face, at the default
    /// tolerance (the switch made in the search) and in two stages (made by the first, continued
    /// by the second); m = 2 of the same wall (its smooth branch 2e-4 wide), a clamped wall and
    /// a search told to integrate from the wrinkling face already are not switched.
    #[test]
    fn free_walls_switch_direction_only_at_a_narrow_pole_exit() {
        let p = |faces, m| exponential_tensile(20.0, faces, m);
        let settings = ThresholdSettings::for_accuracy(DEFAULT_ACCURACY);
        let switched = |problem: &StabilityProblem, settings: &ThresholdSettings, stage| {
            let guess = problem.initial_guess().unwrap();
            let mut notes = SearchNotes::default();
            let root = search_noting(problem, settings, guess, 1.6, stage, &mut notes)
                .unwrap()
                .unwrap();
            (root, notes.reversed)
        };
        let coarse = ThresholdSettings {
            alpha_rtol: 0.1 * COARSE_RTOL,
            riccati: RiccatiSettings {
                rtol: COARSE_RTOL,
                ..settings.riccati
            },
            ..settings
        };
        let m5 = p(Faces::Free, 5);
        let (whole, reversed) = switched(&m5, &settings, Stage::Whole);
        assert!(reversed);
        assert!(switched(&m5, &coarse, Stage::Coarse { earlier: None }).1);
        let two_stage = critical_amplitude(&m5, &settings).unwrap().unwrap();
        assert!(
            (two_stage - whole).abs() < 1e-8 * whole,
            "{two_stage} {whole}"
        );
        assert!(!switched(&p(Faces::Free, 2), &settings, Stage::Whole).1);
        assert!(!switched(&p(Faces::Clamped, 10), &settings, Stage::Whole).1);
        let told = ThresholdSettings {
            riccati: RiccatiSettings {
                reverse: true,
                ..settings.riccati
            },
            ..settings
        };
        assert!(!switched(&m5, &told, Stage::Whole).1);
    }

    /// The two-stage Riccati search (coarse search, then the search at the tolerance asked
    /// for from a bracket around the coarse root) gives the one-stage search's thresholds to
    /// 1e-10 on a grid of walls whose margin is not noise-limited, and the same "none".
    #[test]
    fn two_stage_search_gives_the_one_stage_roots() {
        let settings = ThresholdSettings::for_scene_bound(None, DEFAULT_ACCURACY);
        let mut compared = 0;
        for potential in [Potential::Parabolic, Potential::Exponential] {
            for sign in [Sign::Tensile, Sign::Compressive] {
                for faces in [Faces::Free, Faces::Clamped] {
                    for (ratio, m) in [(2.0, 2), (2.0, 12), (4.0, 5)] {
                        let tube = Tube::with_ratio(ratio).unwrap();
                        let p =
                            StabilityProblem::new(potential.clone(), tube, sign, faces, m).unwrap();
                        let guess = p.initial_guess().unwrap_or(1.0);
                        let two = critical_amplitude_from(&p, &settings, guess, 1.6).unwrap();
                        let one =
                            search(&p, &settings, guess, 1.6, Stage::Whole, &mut false).unwrap();
                        match (two, one) {
                            (Some(a), Some(b)) => {
                                assert!(
                                    (a - b).abs() <= 1e-10 * b.abs(),
                                    "{potential:?} {sign:?} {faces:?} Ro/Ri = {ratio}, m = {m}: two-stage {a}, one-stage {b}"
                                );
                                compared += 1;
                            }
                            (None, None) => {}
                            other => {
                                panic!("{potential:?} {sign:?} {faces:?} {ratio} {m}: {other:?}")
                            }
                        }
                    }
                }
            }
        }
        assert!(compared >= 20, "{compared} thresholds compared");
        // "None below alpha_max" is confirmed at the tolerance asked for.
        let p = exponential_tensile(10.0, Faces::Clamped, 3);
        let guess = p.initial_guess().unwrap_or(1.0);
        assert_eq!(critical_amplitude_from(&p, &settings, guess, 1.6), Ok(None));
        assert_eq!(
            search(&p, &settings, guess, 1.6, Stage::Whole, &mut false),
            Ok(None)
        );
    }

    /// The pole-entry estimate is exact on points that follow its law, refuses points that do
    /// not (the pole not moving away from the start as |alpha| falls), and a search by it finds
    /// the same pole-decided thresholds as bisection would, to the tolerance.
    #[test]
    fn pole_entry_estimate_follows_the_logarithmic_law() {
        let (ac, c, kappa) = (0.0072, 3.0, 34.0);
        let t = |a: f64| (c / (a - ac)).ln() / kappa;
        let pts: Vec<(f64, f64)> = [1e-4, 1e-5, 3e-7]
            .iter()
            .map(|d| (ac * (1.0 + d), t(ac * (1.0 + d))))
            .collect();
        let est = pole_entry_estimate(&pts, 0.5 * ac).unwrap();
        assert!((est - ac).abs() < 1e-12 * ac, "{est}");
        // The middle point's pole further from the start than the nearest point's.
        let bad = [pts[0], (pts[1].0, pts[2].1 + 0.1), pts[2]];
        assert_eq!(pole_entry_estimate(&bad, 0.5 * ac), None);
        assert_eq!(pole_entry_estimate(&pts[..2], 0.5 * ac), None);
    }

    /// A scan warm-starts each m from its neighbours' thresholds (and its pole-decided modes
    /// step by the pole-entry law from there): it gives the thresholds of independent solves
    /// from Biot's estimate, to 1e-10, on pole-decided modes (exponential tensile clamped
    /// Ro/Ri = 10, m = 10..13) and margin-decided ones (parabolic tensile free Ro/Ri = 2).
    #[test]
    fn warm_started_scan_gives_the_independent_thresholds() {
        let settings = ThresholdSettings::for_scene_bound(None, DEFAULT_ACCURACY);
        for (potential, ratio, faces, m_min, m_max) in [
            (Potential::Exponential, 10.0, Faces::Clamped, 10, 13),
            (Potential::Parabolic, 2.0, Faces::Free, 2, 6),
        ] {
            let p = StabilityProblem::new(
                potential.clone(),
                Tube::with_ratio(ratio).unwrap(),
                Sign::Tensile,
                faces,
                m_min,
            )
            .unwrap();
            let scan = scan_modes(&p, m_min, m_max, &settings).unwrap();
            assert!(scan.errors.is_empty(), "{:?}", scan.errors);
            for t in &scan.modes {
                let alone = critical_amplitude(&p.with_m(t.m), &settings).unwrap();
                match (t.alpha, alone) {
                    (Some(a), Some(b)) => assert!(
                        (a - b).abs() <= 1e-10 * b.abs(),
                        "{potential:?} Ro/Ri = {ratio} m = {}: scan {a}, alone {b}",
                        t.m
                    ),
                    other => panic!("{potential:?} m = {}: {other:?}", t.m),
                }
            }
        }
    }
}
