//! Following a branch: the predictor–corrector loop, its step control, the events on the way
//! and the stop conditions.
//!
//! ```text
//! pseudo-arclength:  X_{k+1} = corrector(X_k + ds T_k),   T_{k+1}: J T = (0, 1), |T| = 1
//! natural:           x_{k+1} = corrector(x_k + (x_k - x_{k-1}) d_{k+1} / d_k) at alpha_k + d_{k+1}
//! ```
//! Step control: a failed corrector (any SNES/KSP/PC failure, a non-finite iterate) or a turn of
//! the tangent by more than `max_turn` halves the step and retries from the same point; an easy
//! step (<= `easy` Newton iterations) lets the next grow by `grow`, a hard one (>= `hard`)
//! shrinks it. Below `ds_min` the run stops (`min_step`), the last good state kept.
//!
//! Events between two accepted points, located by re-solving from the earlier point with a
//! shorter step (arclength sigma in (0, ds)):
//! - **fold**: the tangent's alpha component changes sign (an extremum of alpha along the
//!   branch); secant (Illinois) on that component until the bracket is below `sqrt(rtol) ds`,
//!   where alpha, quadratic about the fold, is within `rtol`;
//! - **bifurcation**: the number of unstable directions changes other than by the fold's one;
//!   bisection on the count until alpha is bracketed to `rtol`;
//! - **self-contact** and **inversion** (stops): bisection to the first sigma where the face
//!   crosses itself / det F <= 0; the last state before it is the run's last step.
use super::branch::{BranchProblem, StabilityCount};
use super::corrector::{copy, Corrector, Point, Solved, Tangent};
use super::measures::{measure, Measures};
use super::ContinuationError;

/// The algorithm's parameters (the scene's `[buckle]` table and the flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSettings {
    /// The first arclength step (path norm: RMS displacement / Ri and alpha).
    pub ds: f64,
    pub ds_min: f64,
    pub ds_max: f64,
    pub grow: f64,
    pub shrink: f64,
    /// Newton iterations of an easy step (the next may grow) and of a hard one (it shrinks).
    pub easy: usize,
    pub hard: usize,
    /// The largest angle (radians) between consecutive tangents of an accepted step.
    pub max_turn: f64,
    /// The largest corrector displacement from the predictor, relative to the step: larger
    /// means the corrector jumped (e.g. back onto another branch), and the step is retried shorter.
    pub max_correction: f64,
    pub max_steps: usize,
    /// Stop once |alpha| reaches this.
    pub alpha_max: f64,
    /// Relative tolerance of located events (in alpha).
    pub locate_rtol: f64,
    /// Natural continuation: the first alpha step and the smallest one.
    pub natural_step: f64,
    pub natural_step_min: f64,
}

impl Default for PathSettings {
    fn default() -> Self {
        PathSettings {
            ds: 5e-4,
            ds_min: 1e-6,
            ds_max: 5e-2,
            grow: 1.5,
            shrink: 0.5,
            easy: 3,
            hard: 7,
            max_turn: 0.35,
            max_correction: 0.5,
            max_steps: 200,
            alpha_max: f64::INFINITY,
            locate_rtol: 1e-8,
            natural_step: 0.1,
            natural_step_min: 1e-4,
        }
    }
}

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    AlphaMax,
    /// The free face touched itself (the crease), at angle `theta`.
    SelfContact {
        theta: f64,
    },
    /// An element inverted (det F <= 0).
    Inverted,
    /// The corrector failed at the smallest step; the message of the last failure.
    MinStep(String),
    MaxSteps,
}

impl Stop {
    /// The name scripts see (JSON `stop`).
    pub fn name(&self) -> &'static str {
        match self {
            Stop::AlphaMax => "alpha_max",
            Stop::SelfContact { .. } => "self_contact",
            Stop::Inverted => "inverted",
            Stop::MinStep(_) => "min_step",
            Stop::MaxSteps => "max_steps",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    Bifurcation,
    Fold,
    SelfContact,
    Inversion,
}

impl EventKind {
    /// The code stored in the run file.
    pub fn code(self) -> i64 {
        match self {
            EventKind::Bifurcation => 0,
            EventKind::Fold => 1,
            EventKind::SelfContact => 2,
            EventKind::Inversion => 3,
        }
    }
    /// The name in reports (as serialized).
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Bifurcation => "bifurcation",
            EventKind::Fold => "fold",
            EventKind::SelfContact => "self_contact",
            EventKind::Inversion => "inversion",
        }
    }
    pub fn from_code(c: i64) -> Option<Self> {
        [
            EventKind::Bifurcation,
            EventKind::Fold,
            EventKind::SelfContact,
            EventKind::Inversion,
        ]
        .into_iter()
        .find(|k| k.code() == c)
    }
}

/// A located point of interest on a branch.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Event {
    pub kind: EventKind,
    pub alpha: f64,
    pub amplitude: f64,
    /// Arclength from the start of the path.
    pub arclength: f64,
    /// The step after which it lies.
    pub step: usize,
    pub unstable_before: i64,
    pub unstable_after: i64,
    /// For self-contact: the polar angle of the contact point.
    pub theta: Option<f64>,
}

/// Everything measured at a point.
pub struct Evaluated {
    pub measures: Measures,
    pub unstable: i64,
}

/// One accepted step, for the observer (which writes it).
pub struct Accepted<'p> {
    pub point: &'p Point,
    /// The unit tangent (None on natural continuation).
    pub tangent: Option<&'p Tangent>,
    pub evaluated: &'p Evaluated,
    pub iterations: usize,
    /// The step that reached this point, and the next one.
    pub ds: f64,
    pub ds_next: f64,
    pub arclength: f64,
    /// 0: the trivial branch (sampled), 1: the followed path.
    pub branch: u8,
}

/// Where a path continues from (a fresh start or a resumed run).
pub struct Resume {
    pub point: Point,
    pub tangent: Tangent,
    pub ds: f64,
    pub arclength: f64,
    pub steps: usize,
    /// The count at `point` (None: unknown, e.g. at the bifurcation point itself, where K is
    /// singular; the first step then detects no count change).
    pub unstable: Option<i64>,
}

/// Where natural continuation goes on from.
pub struct Natural {
    pub previous: Option<Point>,
    pub current: Point,
    /// The next alpha step and the last one (signed).
    pub d: f64,
    pub d_previous: f64,
    pub unstable: i64,
    pub arclength: f64,
}

/// What a run does with accepted steps and located events.
pub trait Observer {
    /// A step is accepted (`problem`: to turn the state into output fields). Collective.
    fn accepted(
        &mut self,
        step: &Accepted,
        problem: &mut BranchProblem,
    ) -> Result<(), ContinuationError>;
    fn event(&mut self, event: &Event) -> Result<(), ContinuationError>;
}

/// The algorithm's state over one run.
pub struct Path<'c, 'a> {
    pub corrector: &'c mut Corrector<'a>,
    pub stability: StabilityCount,
    pub settings: PathSettings,
    /// Accepted steps so far (the observer's numbering).
    pub steps: usize,
    /// How many of them are not on the path (trivial-branch samples): `max_steps` counts the rest.
    pub samples: usize,
}

fn sign(v: f64) -> f64 {
    if v < 0.0 {
        -1.0
    } else {
        1.0
    }
}

impl<'c, 'a> Path<'c, 'a> {
    /// Measures the state, with the unstable count. Collective.
    pub fn evaluate(&mut self, p: &Point) -> Result<Evaluated, ContinuationError> {
        let mut problem = self.corrector.problem();
        let measures = measure(&mut problem, &p.x, p.alpha)?;
        let unstable = self.stability.unstable(&mut problem, &p.x, p.alpha)?;
        Ok(Evaluated { measures, unstable })
    }

    fn inner(&mut self, a: &Tangent, b: &Tangent) -> Result<f64, ContinuationError> {
        let p = &mut *self.corrector.problem();
        Ok(p.inner(&a.x, &b.x)? + p.alpha_weight() * a.alpha * b.alpha)
    }

    /// Pseudo-arclength continuation from `start` until a stop condition. Collective.
    pub fn arclength(
        &mut self,
        start: Resume,
        observer: &mut dyn Observer,
    ) -> Result<Stop, ContinuationError> {
        let s = self.settings;
        let Resume {
            mut point,
            mut tangent,
            mut ds,
            mut arclength,
            steps,
            mut unstable,
        } = start;
        self.steps = steps;
        let mut last_failure = String::new();
        loop {
            if self.steps >= s.max_steps + self.samples {
                return Ok(Stop::MaxSteps);
            }
            if ds < s.ds_min {
                return Ok(Stop::MinStep(last_failure));
            }
            let solved = match self.corrector.arclength(&point, &tangent, ds) {
                Ok(v) => v,
                Err(e) => {
                    last_failure = e.to_string();
                    ds *= s.shrink;
                    continue;
                }
            };
            // A hard step (more than `hard` Newton iterations) is retried shorter: it is how a
            // corrector that jumps to another branch shows itself.
            if solved.iterations > s.hard && ds * s.shrink >= s.ds_min {
                last_failure = format!("Newton needed {} iterations", solved.iterations);
                ds *= s.shrink;
                continue;
            }
            let next_tangent = match if solved.iterations > 0 {
                self.corrector.tangent_from_last_factor()
            } else {
                self.corrector.tangent(&solved.point, &tangent)
            } {
                Ok(t) => t,
                Err(e) => {
                    last_failure = e.to_string();
                    ds *= s.shrink;
                    continue;
                }
            };
            // The corrector's distance from the predictor point + ds T.
            let correction = {
                let mut dx = copy(&solved.point.x)?;
                dx.axpy(-1.0, &point.x)?;
                dx.axpy(-ds, &tangent.x)?;
                let d = Tangent {
                    x: dx,
                    alpha: solved.point.alpha - point.alpha - ds * tangent.alpha,
                };
                self.inner(&d, &d)?.sqrt()
            };
            if correction > s.max_correction * ds && ds * s.shrink >= s.ds_min {
                last_failure = format!(
                    "the corrector moved {:.2} step lengths from the predictor",
                    correction / ds
                );
                ds *= s.shrink;
                continue;
            }
            let turn = self.inner(&tangent, &next_tangent)?.clamp(-1.0, 1.0).acos();
            if turn > s.max_turn && ds * s.shrink >= s.ds_min {
                last_failure = format!("the tangent turned by {turn:.2} rad");
                ds *= s.shrink;
                continue;
            }
            let evaluated = self.evaluate(&solved.point)?;
            let m = &evaluated.measures;
            if m.contact.is_some() || m.min_det_f <= 0.0 {
                return self.stop_at_boundary(
                    &point,
                    &tangent,
                    ds,
                    arclength,
                    unstable.unwrap_or(evaluated.unstable),
                    observer,
                );
            }
            let Solved {
                point: next,
                iterations,
                ..
            } = solved;
            // A fold: alpha's direction along the path reverses (not at a start tangent with
            // alpha' = 0, the pitchfork's, which has no direction yet).
            let folded = tangent.alpha != 0.0 && sign(tangent.alpha) != sign(next_tangent.alpha);
            if folded {
                let before = unstable.unwrap_or(evaluated.unstable);
                let e = self.locate_fold(
                    &point,
                    &tangent,
                    ds,
                    (&next, next_tangent.alpha),
                    arclength,
                    (before, evaluated.unstable),
                )?;
                observer.event(&e)?;
            }
            if let Some(u) = unstable.filter(|&u| {
                u != evaluated.unstable && !(folded && (evaluated.unstable - u).abs() == 1)
            }) {
                let e = self.locate_count_change(
                    &point,
                    &tangent,
                    ds,
                    arclength,
                    (u, evaluated.unstable),
                )?;
                observer.event(&e)?;
            }
            arclength += ds;
            let ds_next = if iterations <= s.easy {
                (ds * s.grow).min(s.ds_max)
            } else if iterations >= s.hard {
                (ds * s.shrink).max(s.ds_min)
            } else {
                ds
            };
            let a = Accepted {
                point: &next,
                tangent: Some(&next_tangent),
                evaluated: &evaluated,
                iterations,
                ds,
                ds_next,
                arclength,
                branch: 1,
            };
            observer.accepted(&a, &mut self.corrector.problem())?;
            self.steps += 1;
            (point, tangent, unstable, ds) =
                (next, next_tangent, Some(evaluated.unstable), ds_next);
            if point.alpha.abs() >= s.alpha_max {
                return Ok(Stop::AlphaMax);
            }
        }
    }

    /// The step of length `ds` from `point` met self-contact or an inverted element: bisect for
    /// the first sigma where it happens, record the last state before it, and stop.
    fn stop_at_boundary(
        &mut self,
        point: &Point,
        tangent: &Tangent,
        ds: f64,
        arclength: f64,
        unstable: i64,
        observer: &mut dyn Observer,
    ) -> Result<Stop, ContinuationError> {
        let bad = |m: &Measures| m.contact.is_some() || m.min_det_f <= 0.0;
        let (mut lo, mut hi) = (0.0, ds);
        let mut good: Option<(Solved, Evaluated, f64)> = None;
        let mut crossing: Option<(Measures, f64)> = None;
        for _ in 0..60 {
            let sigma = 0.5 * (lo + hi);
            let Ok(solved) = self.corrector.arclength(point, tangent, sigma) else {
                hi = sigma;
                continue;
            };
            let ev = self.evaluate(&solved.point)?;
            let alpha = solved.point.alpha;
            if bad(&ev.measures) {
                hi = sigma;
                crossing = Some((ev.measures, alpha));
            } else {
                lo = sigma;
                good = Some((solved, ev, sigma));
            }
            let alpha_lo = good.as_ref().map_or(point.alpha, |g| g.0.point.alpha);
            let alpha_hi = crossing.as_ref().map_or(alpha_lo, |c| c.1);
            if (alpha_hi - alpha_lo).abs() <= self.settings.locate_rtol * alpha_lo.abs()
                && (hi - lo) <= 1e-3 * ds
            {
                break;
            }
        }
        let contact = crossing.as_ref().and_then(|c| c.0.contact);
        let kind = if contact.is_some() {
            EventKind::SelfContact
        } else {
            EventKind::Inversion
        };
        if let Some((solved, ev, sigma)) = &good {
            let t = match self.corrector.tangent(&solved.point, tangent) {
                Ok(t) => t,
                Err(_) => tangent.copy()?,
            };
            let a = Accepted {
                point: &solved.point,
                tangent: Some(&t),
                evaluated: ev,
                iterations: solved.iterations,
                ds: *sigma,
                ds_next: *sigma,
                arclength: arclength + sigma,
                branch: 1,
            };
            observer.accepted(&a, &mut self.corrector.problem())?;
            self.steps += 1;
        }
        let (alpha, amplitude) = match (&good, &crossing) {
            (Some(g), _) => (g.0.point.alpha, g.1.measures.amplitude),
            (None, Some(c)) => (c.1, c.0.amplitude),
            (None, None) => (point.alpha, f64::NAN),
        };
        observer.event(&Event {
            kind,
            alpha,
            amplitude,
            arclength: arclength + lo,
            step: self.steps.saturating_sub(1),
            unstable_before: unstable,
            unstable_after: good.as_ref().map_or(unstable, |g| g.1.unstable),
            theta: contact.map(|c| c.theta),
        })?;
        Ok(match contact {
            Some(c) => Stop::SelfContact { theta: c.theta },
            None => Stop::Inverted,
        })
    }

    /// The fold between `point` and the point at `ds`: secant (Illinois) on the tangent's
    /// alpha component.
    #[allow(clippy::too_many_arguments)]
    fn locate_fold(
        &mut self,
        point: &Point,
        tangent: &Tangent,
        ds: f64,
        end: (&Point, f64),
        arclength: f64,
        counts: (i64, i64),
    ) -> Result<Event, ContinuationError> {
        let (mut lo, mut hi) = (0.0, ds);
        let (mut g_lo, mut g_hi) = (tangent.alpha, end.1);
        let mut best: (f64, Point) = (g_hi.abs(), end.0.copy()?);
        let mut best_sigma = ds;
        let (mut side, tol) = (0i8, self.settings.locate_rtol.sqrt() * ds);
        for _ in 0..60 {
            if hi - lo <= tol {
                break;
            }
            let mut sigma = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
            if !(sigma > lo && sigma < hi) {
                sigma = 0.5 * (lo + hi);
            }
            // A corrector failure inside the bracket ends the search with the best point so far.
            let Ok(solved) = self.corrector.arclength(point, tangent, sigma) else {
                break;
            };
            let Ok(g) = self
                .corrector
                .tangent(&solved.point, tangent)
                .map(|t| t.alpha)
            else {
                break;
            };
            if g.abs() < best.0 {
                best_sigma = sigma;
                best = (g.abs(), solved.point);
            }
            // Illinois: halve the stale end's value when the same side moves twice.
            if sign(g) == sign(g_lo) {
                (lo, g_lo) = (sigma, g);
                if side == -1 {
                    g_hi *= 0.5;
                }
                side = -1;
            } else {
                (hi, g_hi) = (sigma, g);
                if side == 1 {
                    g_lo *= 0.5;
                }
                side = 1;
            }
            if g == 0.0 {
                break;
            }
        }
        let at = &best.1;
        let ev = self.evaluate(at)?;
        Ok(Event {
            kind: EventKind::Fold,
            alpha: at.alpha,
            amplitude: ev.measures.amplitude,
            arclength: arclength + best_sigma,
            step: self.steps.saturating_sub(1),
            unstable_before: counts.0,
            unstable_after: counts.1,
            theta: None,
        })
    }

    /// A change of the unstable count between `point` and the point at `ds`: bisection.
    fn locate_count_change(
        &mut self,
        point: &Point,
        tangent: &Tangent,
        ds: f64,
        arclength: f64,
        counts: (i64, i64),
    ) -> Result<Event, ContinuationError> {
        let (mut lo, mut hi) = (0.0, ds);
        let (mut alpha_lo, mut alpha_hi) = (point.alpha, f64::NAN);
        let mut amplitude = f64::NAN;
        for _ in 0..60 {
            let sigma = 0.5 * (lo + hi);
            // A corrector failure inside the bracket ends the search with what is known.
            let Ok(solved) = self.corrector.arclength(point, tangent, sigma) else {
                break;
            };
            let ev = self.evaluate(&solved.point)?;
            if ev.unstable == counts.0 {
                (lo, alpha_lo) = (sigma, solved.point.alpha);
            } else {
                (hi, alpha_hi) = (sigma, solved.point.alpha);
                amplitude = ev.measures.amplitude;
            }
            if (alpha_hi - alpha_lo).abs() <= self.settings.locate_rtol * alpha_lo.abs()
                || hi - lo <= 1e-12 * ds
            {
                break;
            }
        }
        Ok(Event {
            kind: EventKind::Bifurcation,
            alpha: if alpha_hi.is_finite() {
                0.5 * (alpha_lo + alpha_hi)
            } else {
                alpha_lo
            },
            amplitude,
            arclength: arclength + 0.5 * (lo + hi),
            step: self.steps.saturating_sub(1),
            unstable_before: counts.0,
            unstable_after: counts.1,
            theta: None,
        })
    }

    /// The first point of natural continuation: Newton at `alpha` from `guess`, recorded.
    /// Returns where natural continuation goes on from (with steps `step`, signed), or the stop
    /// if the first state already touches itself or inverts. Collective.
    pub fn natural_start(
        &mut self,
        alpha: f64,
        guess: &crate::petsc::Vector,
        step: f64,
        observer: &mut dyn Observer,
    ) -> Result<Result<Natural, Stop>, ContinuationError> {
        // A failed first solve is retried closer to alpha = 0 (where u = 0 is nearly the
        // solution), down to the smallest step.
        let mut alpha = alpha;
        let first = loop {
            match self.corrector.natural(alpha, guess) {
                Ok(first) => break first,
                Err(_)
                    if (alpha * self.settings.shrink).abs() >= self.settings.natural_step_min =>
                {
                    alpha *= self.settings.shrink;
                }
                Err(e) => return Ok(Err(Stop::MinStep(e.to_string()))),
            }
        };
        let ev = self.evaluate(&first.point)?;
        if let Some(stop) = self.boundary(&ev, alpha, 0.0, ev.unstable, observer)? {
            return Ok(Err(stop));
        }
        let a = Accepted {
            point: &first.point,
            tangent: None,
            evaluated: &ev,
            iterations: first.iterations,
            ds: 0.0,
            ds_next: step,
            arclength: 0.0,
            branch: 1,
        };
        observer.accepted(&a, &mut self.corrector.problem())?;
        self.steps += 1;
        Ok(Ok(Natural {
            previous: None,
            current: first.point,
            d: step,
            d_previous: step,
            unstable: ev.unstable,
            arclength: 0.0,
        }))
    }

    /// Natural continuation in alpha from `state` until a stop condition. Collective.
    /// With `hand_over`, the first failed or hard Newton solve, or one where the unstable count
    /// changes, returns the last state instead: pseudo-arclength takes over from there (the steep
    /// part of an imperfect path, where Newton in alpha struggles, is where a fold may come).
    /// Collective.
    pub fn natural(
        &mut self,
        state: Natural,
        hand_over: bool,
        observer: &mut dyn Observer,
    ) -> Result<Result<Stop, Natural>, ContinuationError> {
        let s = self.settings;
        let Natural {
            mut previous,
            mut current,
            mut d,
            mut d_previous,
            mut unstable,
            mut arclength,
        } = state;
        let mut last_failure = String::new();
        loop {
            if self.steps >= s.max_steps + self.samples {
                return Ok(Ok(Stop::MaxSteps));
            }
            if current.alpha.abs() >= s.alpha_max {
                return Ok(Ok(Stop::AlphaMax));
            }
            if d.abs() < s.natural_step_min {
                return Ok(Ok(Stop::MinStep(last_failure)));
            }
            let alpha = current.alpha + d;
            let mut guess = copy(&current.x)?;
            if let Some(p) = &previous {
                let mut secant = copy(&current.x)?;
                secant.axpy(-1.0, &p.x)?;
                guess.axpy(d / d_previous, &secant)?;
            }
            let solved = match self.corrector.natural(alpha, &guess) {
                Ok(v) => v,
                Err(_) if hand_over => {
                    return Ok(Err(Natural {
                        previous,
                        current,
                        d,
                        d_previous,
                        unstable,
                        arclength,
                    }));
                }
                Err(e) => {
                    last_failure = e.to_string();
                    d *= s.shrink;
                    continue;
                }
            };
            let ev = self.evaluate(&solved.point)?;
            if let Some(stop) = self.boundary(&ev, alpha, arclength, unstable, observer)? {
                return Ok(Ok(stop));
            }
            // Handing over, a hard Newton solve or a changed count (a fold may be near, and Newton
            // in alpha can jump over it onto another branch) leaves the rest to arclength.
            if hand_over && (solved.iterations > s.easy || ev.unstable != unstable) {
                return Ok(Err(Natural {
                    previous,
                    current,
                    d,
                    d_previous,
                    unstable,
                    arclength,
                }));
            }
            if ev.unstable != unstable {
                let e = self.locate_natural_change(
                    &current,
                    alpha,
                    (unstable, ev.unstable),
                    arclength,
                )?;
                observer.event(&e)?;
            }
            arclength += d.abs();
            let ds_next = if solved.iterations <= s.easy {
                d * s.grow
            } else {
                d
            };
            let a = Accepted {
                point: &solved.point,
                tangent: None,
                evaluated: &ev,
                iterations: solved.iterations,
                ds: d,
                ds_next,
                arclength,
                branch: 1,
            };
            observer.accepted(&a, &mut self.corrector.problem())?;
            self.steps += 1;
            previous = Some(std::mem::replace(&mut current, solved.point));
            (d_previous, d, unstable) = (d, ds_next, ev.unstable);
        }
    }

    /// On natural continuation, a state that touches itself or inverts ends the run (its event
    /// is recorded; the state is not).
    fn boundary(
        &mut self,
        ev: &Evaluated,
        alpha: f64,
        arclength: f64,
        unstable: i64,
        observer: &mut dyn Observer,
    ) -> Result<Option<Stop>, ContinuationError> {
        let m = &ev.measures;
        if m.contact.is_none() && m.min_det_f > 0.0 {
            return Ok(None);
        }
        let kind = if m.contact.is_some() {
            EventKind::SelfContact
        } else {
            EventKind::Inversion
        };
        observer.event(&Event {
            kind,
            alpha,
            amplitude: m.amplitude,
            arclength,
            step: self.steps.saturating_sub(1),
            unstable_before: unstable,
            unstable_after: ev.unstable,
            theta: m.contact.map(|c| c.theta),
        })?;
        Ok(Some(match m.contact {
            Some(c) => Stop::SelfContact { theta: c.theta },
            None => Stop::Inverted,
        }))
    }

    /// A count change between `from` and alpha `to` on natural continuation: bisection in alpha.
    fn locate_natural_change(
        &mut self,
        from: &Point,
        to: f64,
        counts: (i64, i64),
        arclength: f64,
    ) -> Result<Event, ContinuationError> {
        let (mut lo, mut hi) = (from.alpha, to);
        let mut amplitude = f64::NAN;
        for _ in 0..60 {
            if (hi - lo).abs() <= self.settings.locate_rtol * lo.abs() {
                break;
            }
            let mid = 0.5 * (lo + hi);
            let Ok(solved) = self.corrector.natural(mid, &from.x) else {
                break;
            };
            let ev = self.evaluate(&solved.point)?;
            if ev.unstable == counts.0 {
                lo = mid;
            } else {
                hi = mid;
                amplitude = ev.measures.amplitude;
            }
        }
        Ok(Event {
            kind: EventKind::Bifurcation,
            alpha: 0.5 * (lo + hi),
            amplitude,
            arclength: arclength + (0.5 * (lo + hi) - from.alpha).abs(),
            step: self.steps.saturating_sub(1),
            unstable_before: counts.0,
            unstable_after: counts.1,
            theta: None,
        })
    }
}
