//! The eigenvalues of `K x = lambda M x` nearest a target sigma by block inverse iteration with
//! Rayleigh–Ritz, from a block X that already nearly spans the wanted eigenvectors (the
//! previous evaluation's, or the Riccati cos/sin pair) plus a guard vector:
//!
//! ```text
//! sweep 1:  Y = A^{-1} M X,  A = K - sigma M          (one LDL^T factor, p solves)
//!           V = Y;  Rayleigh–Ritz of (K, M) on V       -> Z (p Ritz vectors, M-orthonormal)
//! sweep k:  Y = A^{-1} M Z_w  (the w wanted Ritz vectors only: w solves)
//!           V = [Z, Y] (Y M-orthogonalised against Z); Rayleigh–Ritz on V -> Z
//! ```
//! Every basis vector carries its images M v and A v (A y = M x needs no product), so the
//! projected pencil `V^T K V = V^T A V + sigma V^T M V` costs dot products only. Each basis
//! holds the last Ritz vectors, so the wanted values fall monotonically and their change
//! between sweeps is the error of the previous ones; the iteration stops when it is below the
//! tolerance. Each sweep shrinks the error of a wanted Ritz vector by about |lambda_i - sigma|
//! / |lambda_j - sigma| (lambda_j the nearest eigenvalue the basis lacks) and that of its value
//! by the square of it. Near a threshold lambda_1 ~ 0 lies a hundredth of the spectrum's scale
//! from sigma, so from a good block two sweeps give the value to 1e-12: p + w solves (3 + 2
//! for a cos/sin pair and one guard), where SLEPc's Krylov–Schur spends 15–20 solves building
//! a fresh space. Far from the threshold (lambda_1 many times |sigma|) the sweeps separate
//! close eigenvalues slowly, and the block can settle on a nearby higher one: values there are
//! indicative; near the root, where the search decides, the eigenvalues nearest sigma dominate
//! after one sweep and the factor's inertia counts every one below sigma.
//! `K - sigma M` is factored in place (`K <- K - sigma M`, restored after), so the iteration
//! holds no second matrix; the factor's inertia counts the eigenvalues below sigma as before.
//! The solver takes the options of SLEPc's spectral transformation (prefix `st_`), so
//! `-st_pc_factor_mat_solver_type` and `-st_mat_mumps_icntl_*` apply to either path; its
//! MUMPS analysis (the symbolic factorisation) is done once, every later evaluation
//! refactors numerically on the same pattern.

use super::{EigenError, Operators};
use crate::petsc::{Factor, LinearSolver, Vector};
use nalgebra::{DMatrix, SymmetricEigen};

/// The converged Ritz pairs of one evaluation.
pub struct RitzPairs {
    /// Ritz values in PETSc's units, ascending.
    pub values: Vec<f64>,
    /// The Ritz vectors, M-orthonormal, in the order of `values`.
    pub vectors: Vec<Vector>,
    /// Eigenvalues below sigma by the factor's inertia, pressure dofs taken off.
    pub below_sigma: i64,
    /// Linear solves spent (p in the first sweep, one per wanted vector in each later one).
    pub solves: usize,
    /// Whether the values settled to the tolerance (false: a single sweep with more
    /// eigenvalues below sigma than the block holds; the values are upper bounds).
    pub settled: bool,
}

/// Block inverse iteration on the operators' K and M about `sigma` (PETSc units).
pub struct BlockInverse {
    solver: LinearSolver,
    sigma: f64,
    /// Solves of every call so far.
    pub solves: usize,
}

impl BlockInverse {
    /// The MUMPS LDL^T solver of `ops.k` (factored at the first iteration). Collective.
    pub fn new(ops: &Operators, sigma: f64) -> Result<BlockInverse, EigenError> {
        let mut solver = LinearSolver::direct(&ops.k, Factor::Cholesky)?;
        solver.set_options_prefix("st_")?;
        solver.enable_inertia();
        Ok(BlockInverse {
            solver,
            sigma,
            solves: 0,
        })
    }

    /// The Ritz pairs of K (as assembled in `ops`) from the block `start` (the first `wanted`
    /// of which are the vectors that must settle, the rest guards), or None when the
    /// `wanted` lowest did not settle to `tol` (relative to `scale`, the eigenvalue unit) within `max_sweeps`
    /// sweeps (given up early when the observed rate cannot get there). With more eigenvalues
    /// below sigma than the block holds, one sweep and unsettled values. K is restored on
    /// return. Collective.
    pub fn solve(
        &mut self,
        ops: &mut Operators,
        start: &[&Vector],
        pressure_dofs: usize,
        tol: f64,
        scale: f64,
        max_sweeps: usize,
        wanted: usize,
    ) -> Result<Option<RitzPairs>, EigenError> {
        ops.k.axpy(-self.sigma, &ops.m)?;
        let result = self.sweeps(ops, start, pressure_dofs, tol, scale, max_sweeps, wanted);
        ops.k.axpy(self.sigma, &ops.m)?;
        result
    }

    fn sweeps(
        &mut self,
        ops: &Operators,
        start: &[&Vector],
        pressure_dofs: usize,
        tol: f64,
        scale: f64,
        max_sweeps: usize,
        wanted: usize,
    ) -> Result<Option<RitzPairs>, EigenError> {
        let p = start.len();
        let wanted = wanted.clamp(1, p);
        // The factor first: with p or more eigenvalues below sigma (far above the threshold)
        // the block cannot hold them all, and their values are not needed: the count says
        // unstable, and one sweep gives rough Ritz values (upper bounds) for the report.
        let inertia = self.solver.inertia()?;
        let below_sigma = inertia.negative as i64 - pressure_dofs as i64;
        let rough = below_sigma >= p as i64;
        let max_sweeps = if rough { 1 } else { max_sweeps };
        // The right-hand sides M x of the first sweep: the whole start block.
        let mut rhs = start
            .iter()
            .map(|x| {
                let mut y = x.duplicate()?;
                ops.m.mult(x, &mut y)?;
                Ok(y)
            })
            .collect::<Result<Vec<Vector>, EigenError>>()?;
        // The Ritz vectors of the last Rayleigh–Ritz (M-orthonormal, ascending), with images.
        let mut ritz_block: Vec<Column> = Vec::new();
        let mut previous: Option<Vec<f64>> = None;
        let mut last_change: Option<f64> = None;
        let mut solves = 0;
        for sweep in 0..max_sweeps {
            // Y = A^{-1} (M X), A = K - sigma M, so A y = M x needs no product.
            let mut basis: Vec<Column> = std::mem::take(&mut ritz_block);
            let kept = basis.len();
            // All right-hand sides in one blocked solve.
            let mut ys = rhs
                .iter()
                .map(|b| b.duplicate())
                .collect::<Result<Vec<Vector>, _>>()?;
            self.solver
                .solve_many(&rhs.iter().collect::<Vec<_>>(), &mut ys)?;
            solves += ys.len();
            for (b, v) in rhs.drain(..).zip(ys) {
                let mut mv = v.duplicate()?;
                ops.m.mult(&v, &mut mv)?;
                let mut col = Column { v, mv, av: b };
                // M-orthogonal to the kept Ritz vectors (twice: classical Gram–Schmidt loses
                // orthogonality when y nearly lies in their span, i.e. when it has converged).
                let norm0 = col.v.dot(&col.mv)?.max(0.0).sqrt();
                for _ in 0..2 {
                    for z in &basis[..kept] {
                        let c = z.mv.dot(&col.v)?;
                        col.axpy(-c, z)?;
                    }
                }
                let norm = col.v.dot(&col.mv)?.max(0.0).sqrt();
                // Nothing new (the target is an eigenvector to round-off) or M-null: dropped.
                if !norm.is_finite() || norm <= 1e-10 * norm0 {
                    continue;
                }
                col.scale(1.0 / norm)?;
                basis.push(col);
            }
            let n = basis.len();
            if n < wanted {
                self.solves += solves;
                return Ok(None);
            }
            // The projected pencil (V^T K V, V^T M V), symmetrised against round-off.
            let (mut kp, mut mp) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
            for i in 0..n {
                for j in i..n {
                    let m_ij =
                        0.5 * (basis[i].v.dot(&basis[j].mv)? + basis[j].v.dot(&basis[i].mv)?);
                    let a_ij =
                        0.5 * (basis[i].v.dot(&basis[j].av)? + basis[j].v.dot(&basis[i].av)?);
                    mp[(i, j)] = m_ij;
                    mp[(j, i)] = m_ij;
                    kp[(i, j)] = a_ij + self.sigma * m_ij;
                    kp[(j, i)] = kp[(i, j)];
                }
            }
            let Some((mut theta, c)) = ritz(&kp, &mp) else {
                // The block lost rank (e.g. two equal start vectors): let the caller fall back.
                self.solves += solves;
                return Ok(None);
            };
            // The lowest p Ritz vectors stay (the rest, at most the new directions, go).
            let keep = p.min(n);
            theta.truncate(keep);
            ritz_block = (0..keep)
                .map(|j| Column::combine(&basis, &c, j))
                .collect::<Result<_, _>>()?;
            drop(basis);
            // The wanted (lowest) values settle; the rest of the block, the guards that keep
            // its span growing toward eigenvalues nearer sigma, converge slowest. The values
            // fall monotonically (each basis holds the last Ritz vectors), so a change is the
            // error of the last values, and the new ones are far better.
            let change = previous.as_ref().map(|old: &Vec<f64>| {
                (0..wanted)
                    .map(|i| (theta[i] - old[i]).abs() / (tol * scale.max(theta[i].abs())))
                    .fold(0.0, f64::max)
            });
            let settled = change.is_some_and(|c| c <= 1.0);
            if settled || rough {
                self.solves += solves;
                return Ok(Some(RitzPairs {
                    values: theta,
                    vectors: ritz_block.into_iter().map(|c| c.v).collect(),
                    below_sigma,
                    solves,
                    settled,
                }));
            }
            // Linear convergence at the observed rate: give up early when the sweeps left
            // cannot reach the tolerance (far from the threshold the rate is poor).
            if let (Some(c), Some(c_old)) = (change, last_change) {
                let rate = c / c_old;
                let left = (max_sweeps - sweep - 1) as f64;
                if !(rate < 1.0) || c * rate.powf(left) > 1.0 {
                    break;
                }
            }
            last_change = change;
            previous = Some(theta);
            // The next sweep applies the inverse to the wanted Ritz vectors only.
            rhs = ritz_block[..wanted]
                .iter()
                .map(|z| {
                    let mut b = z.mv.duplicate()?;
                    b.copy_from(&z.mv)?;
                    Ok(b)
                })
                .collect::<Result<_, EigenError>>()?;
        }
        self.solves += solves;
        Ok(None)
    }
}

/// A basis vector v with its images M v and A v (A = K - sigma M), kept through linear
/// combinations so that the projected pencil needs dot products only.
struct Column {
    v: Vector,
    mv: Vector,
    av: Vector,
}

impl Column {
    /// `self += a other`.
    fn axpy(&mut self, a: f64, other: &Column) -> Result<(), EigenError> {
        self.v.axpy(a, &other.v)?;
        self.mv.axpy(a, &other.mv)?;
        self.av.axpy(a, &other.av)?;
        Ok(())
    }

    fn scale(&mut self, a: f64) -> Result<(), EigenError> {
        self.v.scale(a)?;
        self.mv.scale(a)?;
        self.av.scale(a)?;
        Ok(())
    }

    /// `sum_i c[(i, j)] basis[i]`.
    fn combine(basis: &[Column], c: &DMatrix<f64>, j: usize) -> Result<Column, EigenError> {
        let zero = |like: &Vector| -> Result<Vector, EigenError> {
            let mut x = like.duplicate()?;
            x.set(0.0)?;
            Ok(x)
        };
        let mut out = Column {
            v: zero(&basis[0].v)?,
            mv: zero(&basis[0].mv)?,
            av: zero(&basis[0].av)?,
        };
        for (i, b) in basis.iter().enumerate() {
            out.axpy(c[(i, j)], b)?;
        }
        Ok(out)
    }
}

/// The Ritz values (ascending) and M-orthonormal coefficient vectors of the symmetric pencil
/// (kp, mp), mp positive definite; None if it is not.
fn ritz(kp: &DMatrix<f64>, mp: &DMatrix<f64>) -> Option<(Vec<f64>, DMatrix<f64>)> {
    let l = mp.clone().cholesky()?.unpack();
    let l_inv = l.clone().try_inverse()?;
    let reduced = &l_inv * kp * l_inv.transpose();
    let reduced = 0.5 * (&reduced + reduced.transpose());
    let eig = SymmetricEigen::new(reduced);
    let mut order: Vec<usize> = (0..eig.eigenvalues.len()).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let values = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let w = DMatrix::from_fn(kp.nrows(), order.len(), |r, c| {
        eig.eigenvectors[(r, order[c])]
    });
    Some((values, l_inv.transpose() * w))
}

/// A fixed pseudo-random vector of `like`'s layout (the same on any number of ranks): the
/// guard member of a block built from a known cos/sin pair.
pub fn guard_vector(like: &Vector, seed: u64) -> Result<Vector, EigenError> {
    let mut v = like.duplicate()?;
    let range = v.ownership_range()?;
    v.write(|local| {
        for (k, x) in local.iter_mut().enumerate() {
            // SplitMix64 of the global index.
            let mut z = (range.start + k) as u64 ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            *x = (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
    })?;
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ritz_solves_a_small_pencil_in_ascending_order_with_m_orthonormal_vectors() {
        let k = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 1.0]);
        let m = DMatrix::from_row_slice(3, 3, &[2.0, 0.1, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 0.5]);
        let (theta, c) = ritz(&k, &m).unwrap();
        assert!(theta.windows(2).all(|w| w[0] <= w[1]));
        let ctmc = c.transpose() * &m * &c;
        assert!((ctmc - DMatrix::identity(3, 3)).norm() < 1e-12);
        for (j, t) in theta.iter().enumerate() {
            let r = &k * c.column(j) - *t * (&m * c.column(j));
            assert!(r.norm() < 1e-12, "residual {}", r.norm());
        }
        // Not positive definite: refused.
        let bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(ritz(&DMatrix::identity(2, 2), &bad).is_none());
    }
}
