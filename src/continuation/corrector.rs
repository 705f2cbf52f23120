//! Newton correctors, both through PETSc SNES (so `-snes_monitor`, `-snes_linesearch_type`,
//! `-ksp_*`, `-pc_*` apply after `--`):
//!
//! - **natural**: `R(x, alpha) = 0` at fixed alpha, Jacobian K (MUMPS LDL^T, or with
//!   `--solver iterative` MINRES + a block preconditioner: AMG on the displacements, the pressure
//!   mass matrix for the Schur complement, `crate::petsc::ITERATIVE_OPTIONS`);
//! - **pseudo-arclength** (Keller): the extended system in `X = (x, alpha)`,
//!
//! ```text
//! F(X) = [ R(x, alpha)                                  ]     J = [ K      R_alpha ]
//!        [ <T0, X - X0> - ds = w0.(x - x0) + theta a0 (alpha - alpha0) - ds ]  [ w0^T  theta a0 ]
//! ```
//! with `(x0, alpha0)` the last point, `T0 = (t0, a0)` its unit tangent and `w0 = M t0 / (|Omega|
//! Ri^2)` (the path's inner product). J is assembled whole and factored by MUMPS LU: it stays
//! regular at a fold, where K is singular (block elimination with K alone would divide two
//! vanishing quantities there). The same factorisation, at the converged point, gives the next
//! tangent: `J T = (0, 1)` with the old tangent in the border, then normalised — its alpha
//! component changes sign exactly at a fold. MUMPS's symbolic factorisation is kept between
//! iterations and steps (the pattern never changes).
use super::branch::BranchProblem;
use super::ContinuationError;
use crate::petsc::{Factor, Snes, Vector};
use std::cell::RefCell;

/// A point of a branch: the state and alpha.
pub struct Point {
    pub x: Vector,
    pub alpha: f64,
}

/// A unit tangent of a branch (in the path's inner product).
pub struct Tangent {
    pub x: Vector,
    pub alpha: f64,
}

impl Point {
    pub fn copy(&self) -> Result<Point, ContinuationError> {
        Ok(Point {
            x: copy(&self.x)?,
            alpha: self.alpha,
        })
    }
}

impl Tangent {
    pub fn copy(&self) -> Result<Tangent, ContinuationError> {
        Ok(Tangent {
            x: copy(&self.x)?,
            alpha: self.alpha,
        })
    }
}

pub(super) fn copy(v: &Vector) -> Result<Vector, ContinuationError> {
    let mut c = v.duplicate()?;
    c.copy_from(v)?;
    Ok(c)
}

pub use crate::scene::LinearSolverChoice;

/// Newton's tolerances, and its linear solver in alpha.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    pub rtol: f64,
    pub atol: f64,
    pub stol: f64,
    pub max_iterations: usize,
    /// The natural corrector's linear solver (the arclength corrector is always MUMPS LU).
    pub solver: LinearSolverChoice,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            rtol: 1e-10,
            atol: 1e-11,
            stol: 1e-14,
            max_iterations: 12,
            solver: LinearSolverChoice::Direct,
        }
    }
}

/// The arclength constraint of the current step, and the alpha of a natural solve.
struct Constraint {
    w: Vector,
    w_x0: f64,
    a0: f64,
    alpha0: f64,
    ds: f64,
    alpha: f64,
}

/// Scratch vectors of the callbacks (dof layout).
struct Work {
    x: Vector,
    r: Vector,
    c: Vector,
}

/// What the callbacks share with the corrector.
pub struct Shared {
    pub problem: RefCell<BranchProblem>,
    constraint: RefCell<Constraint>,
    work: RefCell<Work>,
}

impl Shared {
    pub fn new(problem: BranchProblem) -> Result<Shared, ContinuationError> {
        let v = || problem.asm.vector();
        let constraint = Constraint {
            w: v()?,
            w_x0: 0.0,
            a0: 0.0,
            alpha0: 0.0,
            ds: 0.0,
            alpha: problem.material.alpha,
        };
        let work = Work {
            x: v()?,
            r: v()?,
            c: v()?,
        };
        Ok(Shared {
            problem: RefCell::new(problem),
            constraint: RefCell::new(constraint),
            work: RefCell::new(work),
        })
    }
}

/// A converged corrector solve.
pub struct Solved {
    pub point: Point,
    pub iterations: usize,
    /// Linear (KSP) iterations over the Newton steps (1 per step for a direct solve).
    pub linear_iterations: usize,
}

/// The correctors of one run (their SNES objects live as long as the run, which keeps MUMPS's
/// analysis).
pub struct Corrector<'a> {
    shared: &'a Shared,
    extended: Snes<'a>,
    natural: Option<Snes<'a>>,
    settings: NewtonSettings,
    big: Vector,
}

fn boxed(e: ContinuationError) -> Box<dyn std::error::Error + Send + Sync> {
    Box::new(e)
}

impl<'a> Corrector<'a> {
    /// Collective.
    pub fn new(shared: &'a Shared, settings: NewtonSettings) -> Result<Self, ContinuationError> {
        let (big, jacobian) = {
            let p = shared.problem.borrow();
            (p.asm.bordered_vector()?, p.asm.bordered_matrix()?)
        };
        let residual = move |xx: &Vector, f: &mut Vector| -> crate::petsc::CallbackResult {
            let mut p = shared.problem.borrow_mut();
            let mut w = shared.work.borrow_mut();
            let c = shared.constraint.borrow();
            let Work { x, r, .. } = &mut *w;
            let alpha = p.asm.split(xx, x).map_err(|e| boxed(e.into()))?;
            p.residual(x, alpha, r).map_err(boxed)?;
            let n = c.w.dot(x)? - c.w_x0 + c.a0 * (alpha - c.alpha0) - c.ds;
            p.asm.join(r, n, f).map_err(|e| boxed(e.into()))?;
            Ok(())
        };
        let jac =
            move |xx: &Vector, j: &mut crate::petsc::Matrix| -> crate::petsc::CallbackResult {
                let mut p = shared.problem.borrow_mut();
                let mut w = shared.work.borrow_mut();
                let c = shared.constraint.borrow();
                let Work { x, c: col, .. } = &mut *w;
                let alpha = p.asm.split(xx, x).map_err(|e| boxed(e.into()))?;
                p.residual_alpha(x, alpha, col).map_err(boxed)?;
                p.bordered(x, alpha, col, &c.w, c.a0, j).map_err(boxed)?;
                Ok(())
            };
        let mut extended = Snes::new(&big, jacobian, residual, jac)?;
        extended.use_direct_solver(Factor::Lu)?;
        extended.set_tolerances(
            settings.rtol,
            settings.atol,
            settings.stol,
            settings.max_iterations,
        )?;
        extended.set_line_search("basic")?;
        Ok(Corrector {
            shared,
            extended,
            natural: None,
            settings,
            big,
        })
    }

    fn natural_snes(&mut self) -> Result<&mut Snes<'a>, ContinuationError> {
        if self.natural.is_none() {
            let shared = self.shared;
            let (template, k) = {
                let p = shared.problem.borrow();
                (p.asm.vector()?, p.matrix()?)
            };
            let residual = move |x: &Vector, r: &mut Vector| -> crate::petsc::CallbackResult {
                let alpha = shared.constraint.borrow().alpha;
                shared
                    .problem
                    .borrow_mut()
                    .residual(x, alpha, r)
                    .map_err(boxed)
            };
            let jac =
                move |x: &Vector, k: &mut crate::petsc::Matrix| -> crate::petsc::CallbackResult {
                    let alpha = shared.constraint.borrow().alpha;
                    shared
                        .problem
                        .borrow_mut()
                        .tangent(x, alpha, k)
                        .map_err(boxed)
                };
            let mut snes = Snes::new(&template, k, residual, jac)?;
            match self.settings.solver {
                LinearSolverChoice::Direct => snes.use_direct_solver(Factor::Cholesky)?,
                LinearSolverChoice::Iterative => {
                    let block = shared.problem.borrow().asm.block_fields()?;
                    let pre = move |x: &Vector,
                                    p: &mut crate::petsc::Matrix|
                          -> crate::petsc::CallbackResult {
                        let alpha = shared.constraint.borrow().alpha;
                        let mut b = shared.problem.borrow_mut();
                        b.set_alpha(alpha);
                        let mu = b.material.tube.mu;
                        Ok(b.asm.block_preconditioner(x, mu, p)?)
                    };
                    snes.use_block_preconditioner(block, pre)?;
                }
            }
            let s = self.settings;
            snes.set_tolerances(s.rtol, s.atol, s.stol, s.max_iterations)?;
            self.natural = Some(snes);
        }
        Ok(self.natural.as_mut().expect("made above"))
    }

    /// `R(x, alpha) = 0` by Newton from `guess`. Collective.
    pub fn natural(&mut self, alpha: f64, guess: &Vector) -> Result<Solved, ContinuationError> {
        self.shared.constraint.borrow_mut().alpha = alpha;
        let mut x = copy(guess)?;
        let report = self.natural_snes()?.solve(&mut x)?;
        finite(&x)?;
        Ok(Solved {
            point: Point { x, alpha },
            iterations: report.iterations,
            linear_iterations: report.linear_iterations,
        })
    }

    /// The point at arclength `ds` from `from` along `tangent`: predictor `from + ds tangent`,
    /// Newton on the extended system. Collective.
    pub fn arclength(
        &mut self,
        from: &Point,
        tangent: &Tangent,
        ds: f64,
    ) -> Result<Solved, ContinuationError> {
        {
            let p = self.shared.problem.borrow();
            let mut c = self.shared.constraint.borrow_mut();
            p.weigh(&tangent.x, &mut c.w)?;
            c.w_x0 = c.w.dot(&from.x)?;
            c.a0 = p.alpha_weight() * tangent.alpha;
            c.alpha0 = from.alpha;
            c.ds = ds;
        }
        let mut x = copy(&from.x)?;
        x.axpy(ds, &tangent.x)?;
        let alpha = from.alpha + ds * tangent.alpha;
        {
            let p = self.shared.problem.borrow();
            p.asm.join(&x, alpha, &mut self.big)?;
        }
        let report = self.extended.solve(&mut self.big)?;
        let alpha = self.shared.problem.borrow().asm.split(&self.big, &mut x)?;
        finite(&x)?;
        if !alpha.is_finite() {
            return Err(ContinuationError::Diverged("alpha is not finite".into()));
        }
        Ok(Solved {
            point: Point { x, alpha },
            iterations: report.iterations,
            linear_iterations: report.linear_iterations,
        })
    }

    /// The unit tangent at `at`, oriented along `previous` (`J T = (0, 1)` with `previous` in
    /// the border). `previous = (0, ±1)` gives the natural-parameter tangent. Collective.
    pub fn tangent(
        &mut self,
        at: &Point,
        previous: &Tangent,
    ) -> Result<Tangent, ContinuationError> {
        {
            let mut p = self.shared.problem.borrow_mut();
            let mut w = p.asm.vector()?;
            let mut col = p.asm.vector()?;
            p.weigh(&previous.x, &mut w)?;
            p.residual_alpha(&at.x, at.alpha, &mut col)?;
            let corner = p.alpha_weight() * previous.alpha;
            p.bordered(
                &at.x,
                at.alpha,
                &col,
                &w,
                corner,
                self.extended.jacobian_mut(),
            )?;
        }
        self.solve_tangent()
    }

    /// After an arclength solve that took at least one Newton iteration: the tangent from the
    /// factor of its last Jacobian (at the last iterate but one, with the step's tangent in the
    /// border), which costs one solve instead of a factorisation. Collective.
    pub fn tangent_from_last_factor(&mut self) -> Result<Tangent, ContinuationError> {
        self.solve_tangent()
    }

    /// `J T = (0, 1)` with the matrix the extended solver holds, normalised.
    fn solve_tangent(&mut self) -> Result<Tangent, ContinuationError> {
        let (rhs, mut sol) = {
            let p = self.shared.problem.borrow();
            let zero = p.asm.vector()?;
            let mut rhs = p.asm.bordered_vector()?;
            p.asm.join(&zero, 1.0, &mut rhs)?;
            (rhs, p.asm.bordered_vector()?)
        };
        self.extended.linear_solve(&rhs, &mut sol)?;
        let mut p = self.shared.problem.borrow_mut();
        let mut tx = p.asm.vector()?;
        let ta = p.asm.split(&sol, &mut tx)?;
        let norm = (p.inner(&tx, &tx)? + p.alpha_weight() * ta * ta).sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(ContinuationError::Diverged(format!(
                "the tangent has norm {norm}"
            )));
        }
        tx.scale(1.0 / norm)?;
        Ok(Tangent {
            x: tx,
            alpha: ta / norm,
        })
    }

    /// The problem (between solves).
    pub fn problem(&self) -> std::cell::RefMut<'_, BranchProblem> {
        self.shared.problem.borrow_mut()
    }
}

fn finite(x: &Vector) -> Result<(), ContinuationError> {
    let n = x.norm()?;
    if n.is_finite() {
        Ok(())
    } else {
        Err(ContinuationError::Diverged(
            "the Newton iterate is not finite".into(),
        ))
    }
}
