//! lambda_min(alpha) by SLEPc and the threshold search on it.
//!
//! One evaluation at amplitude a = |alpha| assembles K(alpha) and computes the `nev` finite
//! eigenvalues of `K x = lambda M x` nearest a target sigma < 0, with `K - sigma M` factored
//! once by MUMPS LDL^T; lambda_min is the smallest. The factor's inertia gives
//! `#{lambda < sigma} = negative(K - sigma M) - n_p` (n_p pressure dofs), an independent count.
//! When a block of nearly right vectors is known (the previous evaluation's eigenvectors, or the
//! Riccati cos/sin pair, plus a random guard vector), block inverse iteration does it in a few
//! solves ([`super::subspace`]: 3 + 2 for a pair from the previous evaluation, each sweep's in
//! one blocked MUMPS solve); otherwise, or when that does not settle or the inertia shows an
//! eigenvalue below sigma it did not find, SLEPc's Krylov–Schur (`EPS_GHEP`, shift-and-invert).
//!
//! The root of lambda_min(a) is found by Newton's method, safeguarded:
//!
//! ```text
//! a_{k+1} = a_k - lambda_k / lambda'_k,   lambda' = x^T (K(a + d) - K(a)) x / (d x^T M x)
//! ```
//! (`x^T K(a + d) x` summed over the element matrices, K not reassembled)
//! limited to [0.7 a_k, 1.5 a_k] until a sign change brackets the root, then kept inside the
//! bracket (bisection otherwise). It stops when the step is below `rtol * a`. The first point
//! is the Riccati clamped-face threshold a_R: FE thresholds lie above it and converge as O(h^2),
//! so the first steps go up; the bracket [0.98 a_R, 1.2 a_R] of a plain root finder is found
//! in passing.

use super::subspace::{guard_vector, BlockInverse};
use super::{EigenError, Operators};
use crate::fem::{DofValues, MatrixTarget};
use crate::petsc::{Eigensolver, Factor, Petsc, ProblemType, Vector};

/// Settings of the eigensolver and the search.
#[derive(Debug, Clone, Copy)]
pub struct EigenSettings {
    /// Eigenpairs per solve (>= 3: a Krylov method finds the second copy of a cos/sin pair only
    /// with room beyond it); also the block iteration's block: up to nev - 1 known vectors and
    /// guards for the rest.
    pub nev: usize,
    /// Krylov subspace size (> nev).
    pub ncv: usize,
    /// The shift-and-invert target, in units of mu / Ri^2 (slightly negative: K - sigma M stays
    /// regular at the threshold itself).
    pub target: f64,
    /// SLEPc's tolerance.
    pub eps_tol: f64,
    /// Relative tolerance on alpha_c.
    pub rtol: f64,
    pub max_iterations: usize,
    /// Also count eigenvalues below the target from the factor's inertia (MUMPS only).
    pub inertia: bool,
    /// Sweeps of block inverse iteration before SLEPc takes over (0: SLEPc always).
    pub block_sweeps: usize,
}

impl Default for EigenSettings {
    fn default() -> Self {
        EigenSettings {
            nev: 3,
            ncv: 10,
            target: -1e-2,
            eps_tol: 1e-10,
            rtol: 1e-8,
            max_iterations: 40,
            inertia: true,
            block_sweeps: 10,
        }
    }
}

// One evaluation's record is plain data of the report (the output layer knows no driver).
pub use crate::output::eigen_report::{EigenMethod, Evaluation};

/// The FE threshold.
pub struct FeThreshold {
    /// Signed alpha_c.
    pub alpha: f64,
    /// The last evaluation (nearest the root) and its eigenvectors, ascending like its lambdas.
    pub last: Evaluation,
    pub vectors: Vec<Vector>,
    /// Every evaluation, in order.
    pub history: Vec<Evaluation>,
    /// Whether the inertia counts agreed with the eigenvalue signs at every evaluation
    /// (None: no inertia available).
    pub inertia_agrees: Option<bool>,
}

/// The eigensolvers on the operators, with the previous eigenvectors kept as the next start.
struct Spectrum {
    /// SLEPc, created at its first use.
    eps: Option<Eigensolver>,
    block: Option<BlockInverse>,
    previous: Vec<Vector>,
    settings: EigenSettings,
    scale: f64,
    /// The mesh is rotation-symmetric (ring or periodic sector): eigenvalues come in pairs.
    expect_pairs: bool,
}

impl Spectrum {
    fn new(
        petsc: &Petsc,
        ops: &Operators,
        settings: EigenSettings,
    ) -> Result<Spectrum, EigenError> {
        let ri = ops.model.material.tube.r_inner;
        let scale = ops.model.material.tube.mu / (ri * ri);
        if settings.inertia {
            // MUMPS null pivots and no ScaLAPACK root (platform.md), unless the user chose otherwise.
            for (name, value) in [
                ("-st_mat_mumps_icntl_24", "1"),
                ("-st_mat_mumps_icntl_13", "1"),
            ] {
                if !petsc.has_option(name)? {
                    petsc.insert_options(&format!("{name} {value}"))?;
                }
            }
        }
        // The options database decides: `-eigen_block_sweeps N` (0: SLEPc always), and any
        // `-eps_*` option asks for SLEPc's solver, which they configure.
        let mut settings = settings;
        if let Some(n) = petsc.option_int("-eigen_block_sweeps")? {
            settings.block_sweeps = n.max(0) as usize;
        }
        if petsc.option_names()?.iter().any(|o| o.starts_with("-eps_")) {
            settings.block_sweeps = 0;
        }
        let block = if settings.block_sweeps > 0 && settings.inertia {
            Some(BlockInverse::new(ops, settings.target * scale)?)
        } else {
            None
        };
        let expect_pairs = ops.model.rotation_symmetric;
        Ok(Spectrum {
            eps: None,
            block,
            previous: Vec::new(),
            settings,
            scale,
            expect_pairs,
        })
    }

    /// SLEPc's solver for the operators, created the first time.
    fn krylov_schur(&mut self, ops: &Operators) -> Result<&mut Eigensolver, EigenError> {
        if self.eps.is_none() {
            let mut eps = Eigensolver::new(&ops.k, Some(&ops.m))?;
            eps.set_problem_type(ProblemType::GeneralizedHermitian)?;
            eps.set_subspace(self.settings.nev, self.settings.ncv)?;
            eps.set_tolerances(self.settings.eps_tol, 1000)?;
            eps.shift_and_invert(self.settings.target * self.scale, Factor::Cholesky)?;
            self.eps = Some(eps);
        }
        Ok(self.eps.as_mut().expect("created above"))
    }

    /// The block iteration from the previous vectors (completed to `nev` by guard vectors), or
    /// None when it is off, has no start, does not settle, or missed an eigenvalue below the
    /// target that the inertia counts. Collective.
    fn by_block(
        &mut self,
        ops: &mut Operators,
        alpha: f64,
        pressure_dofs: usize,
    ) -> Result<Option<(Evaluation, Vec<Vector>, usize)>, EigenError> {
        let Some(block) = self.block.as_mut() else {
            return Ok(None);
        };
        if self.previous.is_empty() {
            return Ok(None);
        }
        // The lowest previous vectors (at most nev - 1) and guards completing the block to nev:
        // a guard's components grow fastest along whatever eigenvector nearest sigma the block
        // lacks (e.g. the partner of a cos/sin pair, which the others are orthogonal to by
        // symmetry). Only the lowest value (and its partner on a symmetric mesh) must settle,
        // and the sweeps after the first apply the inverse to those alone.
        let nev = self.settings.nev.max(2);
        let kept = self.previous.len().min(nev - 1);
        let guards = (1..=(nev - kept) as u64)
            .map(|seed| guard_vector(&self.previous[0], seed))
            .collect::<Result<Vec<Vector>, EigenError>>()?;
        let start: Vec<&Vector> = self.previous[..kept].iter().chain(&guards).collect();
        let wanted = kept.min(if self.expect_pairs { 2 } else { 1 });
        let Some(pairs) = block.solve(
            ops,
            &start,
            pressure_dofs,
            self.settings.eps_tol,
            self.scale,
            self.settings.block_sweeps,
            wanted,
        )?
        else {
            return Ok(None);
        };
        // On the ring (or a periodic sector) rotation makes every wavy eigenvalue a cos/sin
        // pair: a lowest Ritz value without its partner means the block lacks the partner,
        // which the guard brings in only slowly when the next eigenvalue is close.
        if pairs.settled && self.expect_pairs {
            let v = &pairs.values;
            let tol = 1e-6 * self.scale.max(v[0].abs());
            if v.len() < 2 || (v[1] - v[0]).abs() > tol {
                return Ok(None);
            }
        }
        let sigma = self.settings.target * self.scale;
        let found_below = pairs.values.iter().filter(|&&l| l < sigma).count() as i64;
        // Settled but blind to an eigenvalue below sigma that the count sees: SLEPc looks.
        if pairs.settled && pairs.below_sigma > found_below {
            return Ok(None);
        }
        let eval = Evaluation {
            alpha,
            lambdas: pairs.values.iter().map(|l| l / self.scale).collect(),
            below_target: Some(pairs.below_sigma),
            method: EigenMethod::BlockInverse,
            solves: Some(pairs.solves),
            converged: pairs.settled,
        };
        Ok(Some((eval, pairs.vectors, kept)))
    }

    /// The spectrum at signed `alpha` (K is reassembled). Collective.
    fn evaluate(
        &mut self,
        ops: &mut Operators,
        alpha: f64,
        pressure_dofs: usize,
    ) -> Result<(Evaluation, Vec<Vector>), EigenError> {
        ops.assemble_tangent(alpha)?;
        if let Some((eval, vectors, kept)) = self.by_block(ops, alpha, pressure_dofs)? {
            // The settled vectors start the next evaluation (the guards' are rough). Rough
            // vectors (a single sweep far above the threshold) belong to other modes: then the
            // last settled ones stay.
            if eval.converged {
                self.keep(&vectors[..kept])?;
            }
            return Ok((eval, vectors));
        }
        let previous = std::mem::take(&mut self.previous);
        let (inertia, scale) = (self.settings.inertia, self.scale);
        let eps = self.krylov_schur(ops)?;
        // SLEPc refuses operators modified after EPSSetOperators: hand them over again.
        eps.set_operators(&ops.k, Some(&ops.m))?;
        if !previous.is_empty() {
            let refs: Vec<&Vector> = previous.iter().collect();
            eps.set_initial_space(&refs)?;
        }
        let n = eps.solve()?;
        if n == 0 {
            return Err(EigenError::Search(format!("SLEPc converged no eigenpair at alpha = {alpha} (try -eps_ncv, -eps_max_it, or another -eps_target)")));
        }
        let mut pairs = Vec::with_capacity(n);
        for i in 0..n {
            let (mut x, _) = ops.k.create_vectors()?;
            let ev = eps.eigenpair(i, &mut x)?;
            if ev.re.is_finite() {
                pairs.push((ev.re, x));
            }
        }
        if pairs.is_empty() {
            return Err(EigenError::Search(format!(
                "SLEPc converged only non-finite eigenvalues at alpha = {alpha}"
            )));
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let below_target = if inertia {
            eps.shift_inertia()
                .ok()
                .map(|i| i.negative as i64 - pressure_dofs as i64)
        } else {
            None
        };
        let (lambdas, vectors): (Vec<f64>, Vec<Vector>) = pairs.into_iter().unzip();
        let eval = Evaluation {
            alpha,
            lambdas: lambdas.iter().map(|l| l / scale).collect(),
            below_target,
            method: EigenMethod::KrylovSchur,
            solves: None,
            converged: true,
        };
        self.keep(&vectors)?;
        Ok((eval, vectors))
    }

    /// Copies `vectors` as the next start.
    fn keep(&mut self, vectors: &[Vector]) -> Result<(), EigenError> {
        self.previous = vectors
            .iter()
            .map(|v| -> Result<Vector, EigenError> {
                let mut c = v.duplicate()?;
                c.copy_from(v)?;
                Ok(c)
            })
            .collect::<Result<_, _>>()?;
        Ok(())
    }
}

/// The spectrum at each signed alpha of `alphas` (e.g. just below and above a threshold).
/// Collective.
pub fn evaluate_at(
    petsc: &Petsc,
    ops: &mut Operators,
    alphas: &[f64],
    settings: &EigenSettings,
) -> Result<Vec<Evaluation>, EigenError> {
    let np = ops.model.pressure_dofs();
    let mut spectrum = Spectrum::new(petsc, ops, *settings)?;
    alphas
        .iter()
        .map(|&a| spectrum.evaluate(ops, a, np).map(|(e, _)| e))
        .collect()
}

/// The FE threshold of `ops`'s model, starting from |alpha| = `start` (the Riccati value) with
/// `guess` (e.g. the Riccati mode, see [`Operators::vector_from`]) as the first initial space.
/// Eigenvalues are reported in units of mu / Ri^2. Collective.
pub fn find_threshold(
    petsc: &Petsc,
    ops: &mut Operators,
    start: f64,
    guess: Vec<Vector>,
    settings: &EigenSettings,
) -> Result<FeThreshold, EigenError> {
    if !(start.is_finite() && start > 0.0) {
        return Err(EigenError::Search(format!(
            "the starting amplitude must be positive and finite (got {start})"
        )));
    }
    let sign = ops.model.sign.factor();
    let np = ops.model.pressure_dofs();
    let mut spectrum = Spectrum::new(petsc, ops, *settings)?;
    spectrum.previous = guess;
    let mut history: Vec<Evaluation> = Vec::new();
    // The largest stable and the smallest unstable |alpha| seen.
    let (mut lo, mut hi): (Option<f64>, Option<f64>) = (None, None);
    let mut a = start;
    for _ in 0..settings.max_iterations {
        let (eval, vectors) = spectrum.evaluate(ops, sign * a, np)?;
        let lam = eval.lambda_min();
        let found_below = eval
            .lambdas
            .iter()
            .filter(|&&l| l < settings.target)
            .count() as i64;
        // Trusted: SLEPc saw every eigenvalue below the target, so lambda_min is the smallest
        // one (without inertia, trust the eigenvalues).
        let trusted = eval.converged && eval.below_target.is_none_or(|c| c == found_below);
        let unstable = lam < 0.0 || eval.below_target.is_some_and(|c| c > 0);
        history.push(eval.clone());
        if unstable {
            hi = Some(hi.map_or(a, |h: f64| h.min(a)));
        } else {
            lo = Some(lo.map_or(a, |l: f64| l.max(a)));
        }
        let newton = if trusted {
            // dlambda/da from the Rayleigh quotient of K(a + d), summed over the element
            // matrices (K is not reassembled).
            let d = 1e-6 * a;
            let rq = rayleigh_at(petsc, ops, sign * (a + d), &vectors[0])?;
            let slope = (rq / spectrum.scale - lam) / d;
            Some(a - lam / slope).filter(|x| x.is_finite() && *x > 0.0)
        } else {
            None
        };
        let next = match (lo, hi, newton) {
            (Some(l), Some(h), Some(x)) if x > l && x < h => x,
            (Some(l), Some(h), _) => 0.5 * (l + h),
            (_, None, Some(x)) => x.clamp(a, 1.5 * a),
            (_, None, None) => 1.2 * a,
            (None, _, Some(x)) => x.clamp(0.7 * a, a),
            (None, _, None) => 0.8 * a,
        };
        let step = (next - a).abs();
        let narrow = matches!((lo, hi), (Some(l), Some(h)) if (h - l) <= settings.rtol * h);
        if (trusted && step <= settings.rtol * a) || narrow || lam == 0.0 {
            let alpha = if narrow {
                0.5 * (lo.unwrap_or(a) + hi.unwrap_or(a))
            } else {
                next
            };
            let inertia_agrees = inertia_consistency(&history, settings.target);
            // The model back at the alpha K holds (the slope moved it to a + d).
            ops.model.set_alpha(ops.alpha);
            return Ok(FeThreshold {
                alpha: sign * alpha,
                last: eval,
                vectors,
                history,
                inertia_agrees,
            });
        }
        a = next;
        if !(1e-8 * start..=1e8 * start).contains(&a) {
            return Err(EigenError::Search(format!("no sign change of lambda_min between |alpha| = {} and {}: no FE threshold found near the Riccati value {start}", start * 1e-8, start * 1e8)));
        }
    }
    Err(EigenError::Search(format!(
        "the threshold search did not converge in {} evaluations (last |alpha| = {a}, lambda_min history {:?})",
        settings.max_iterations,
        history.iter().map(|e| (e.alpha, e.lambda_min())).collect::<Vec<_>>()
    )))
}

/// The Rayleigh quotient `x^T K(alpha) x / x^T M x` at signed `alpha`, `x^T K x` summed over
/// this rank's element matrices (as [`Operators::assemble_tangent`] would add them, clamped
/// rows and columns zeroed and their unit diagonal included) and over the ranks: no insertion
/// into PETSc, and K keeps its values. Leaves the model at `alpha`. Collective.
fn rayleigh_at(
    petsc: &Petsc,
    ops: &mut Operators,
    alpha: f64,
    x: &Vector,
) -> Result<f64, EigenError> {
    // In this rank's problem's numbering (its piece's, or the whole problem's): the values of
    // its own cells' dofs, which are all its element matrices touch.
    let x_local = ops.model.asm.local_values(x)?;
    ops.model.set_alpha(alpha);
    let mut form = QuadraticForm {
        x: &x_local,
        sum: 0.0,
    };
    let problem = ops.model.problem();
    let state = ZeroState(problem.num_dofs());
    problem.tangent(&state, Some(ops.model.asm.part()), &mut form)?;
    let xkx = petsc.sum(form.sum);
    let mut mx = x.duplicate()?;
    ops.m.mult(x, &mut mx)?;
    Ok(xkx / x.dot(&mx)?)
}

/// Accumulates `x^T A x` of the element matrices added to it.
struct QuadraticForm<'a> {
    x: &'a [f64],
    sum: f64,
}

impl MatrixTarget for QuadraticForm<'_> {
    fn add_matrix(&mut self, rows: &[usize], cols: &[usize], values: &[f64]) {
        let n = cols.len();
        for (i, &r) in rows.iter().enumerate() {
            let xr = self.x[r];
            if xr != 0.0 {
                let row = &values[i * n..(i + 1) * n];
                let ax: f64 = row.iter().zip(cols).map(|(v, &c)| v * self.x[c]).sum();
                self.sum += xr * ax;
            }
        }
    }
}

/// The ground state u = 0, q = 0.
struct ZeroState(usize);

impl DofValues for ZeroState {
    fn num_dofs(&self) -> usize {
        self.0
    }
    fn value(&self, _: usize) -> f64 {
        0.0
    }
}

/// Whether the inertia counts agree with the eigenvalues: never fewer eigenvalues below the
/// target than SLEPc found there (more is possible: SLEPc finds only the nev nearest). None
/// without inertia.
fn inertia_consistency(history: &[Evaluation], target: f64) -> Option<bool> {
    let counts: Vec<(i64, i64)> = history
        .iter()
        .filter_map(|e| {
            e.below_target
                .map(|c| (c, e.lambdas.iter().filter(|&&l| l < target).count() as i64))
        })
        .collect();
    (!counts.is_empty()).then(|| counts.iter().all(|&(c, found)| c >= found))
}
