//! Multidomain Chebyshev collocation of the Stroh system (paper eq. stroh, §3.4; physics.md §3):
//! a third, independent evaluation of stability at one alpha, without step-size control.
//!
//! The wall s = ln R in [s0, s1] is cut into subdomains. On each, `y' = N(s) y` (N the 4x4 Stroh
//! matrix in the balanced shifted variables of the compound method, [`balanced_stroh`]) is
//! collocated by the rectangular Chebyshev scheme (Driscoll & Hale 2016): the unknowns are y at
//! the n + 1 Chebyshev–Lobatto points, the equations `D y = N y` at the n first-kind points
//! (values resampled there by barycentric interpolation) plus 4 rows fixing y at the subdomain's
//! start. Solved for the two columns of the solution plane carried in from the previous
//! subdomain, this gives the plane at its end, which is re-orthonormalised (a change of basis of
//! the plane, det > 0, so no minor changes sign). The threshold functional is that of the
//! compound method, `det(R S) / |phi|` of the plane's Plücker coordinates phi at the end face
//! ([`end_value`]), and poles are sign changes of det U between subdomains.
//!
//! A subdomain is accepted when the last Chebyshev coefficients of both solutions are below
//! [`COEFFICIENT_TOL`] times the tolerance (relative to the largest), and its length times the
//! largest Stroh exponent on it is at most `2 REACH` (so the plane's two directions do not
//! separate by more than e^{2 REACH}, which would lose the weaker one to rounding); otherwise it
//! is halved. Each accepted subdomain lets the next grow by 1.5.

use super::compound::{
    balanced_stroh, dominant_exponents, end_value, plucker, start_basis, CompoundEnd, PoleCount,
};
use super::StabilityProblem;
use nalgebra::{DMatrix, Dyn, LU};

/// Collocation points per subdomain less one (polynomial degree).
const DEGREE: usize = 20;
/// The first subdomain length, and the growth cap, in units of 1 / (largest Stroh exponent).
const REACH: f64 = 4.0;
/// The tail of Chebyshev coefficients must be below this times the integration tolerance.
const COEFFICIENT_TOL: f64 = 1e-2;
/// More subdomains than this: the wall is too stiff for collocation (None).
const MAX_DOMAINS: u32 = 4000;

/// The Chebyshev matrices of one degree on [-1, 1]: Lobatto points (ascending), the
/// differentiation matrix there, and the resampling to the first-kind points with its product
/// with the differentiation.
struct Chebyshev {
    n: usize,
    /// First-kind points, where the equations are collocated.
    xi: Vec<f64>,
    /// Resampling from Lobatto values to first-kind values (n x (n+1)).
    p: Vec<Vec<f64>>,
    /// p times the differentiation matrix (n x (n+1)).
    pd: Vec<Vec<f64>>,
    /// cos(pi k j / n), for the Chebyshev coefficients.
    cos: Vec<Vec<f64>>,
}

impl Chebyshev {
    fn new(n: usize) -> Self {
        let pi = std::f64::consts::PI;
        let nf = n as f64;
        let t: Vec<f64> = (0..=n).map(|j| -(pi * j as f64 / nf).cos()).collect();
        let c = |j: usize| if j == 0 || j == n { 2.0 } else { 1.0 };
        let sgn = |k: usize| if k.is_multiple_of(2) { 1.0 } else { -1.0 };
        // Barycentric weights of the Lobatto points.
        let w: Vec<f64> = (0..=n).map(|j| sgn(j) / c(j)).collect();
        let mut d = vec![vec![0.0; n + 1]; n + 1];
        for i in 0..=n {
            let mut diag = 0.0;
            for j in 0..=n {
                if i != j {
                    // t_i - t_j without cancellation.
                    let dt = 2.0
                        * (pi * (i + j) as f64 / (2.0 * nf)).sin()
                        * (pi * (i as f64 - j as f64) / (2.0 * nf)).sin();
                    d[i][j] = w[j] / w[i] / dt;
                    diag -= d[i][j];
                }
            }
            d[i][i] = diag;
        }
        let xi: Vec<f64> = (0..n)
            .map(|k| -(pi * (k as f64 + 0.5) / nf).cos())
            .collect();
        let p: Vec<Vec<f64>> = xi
            .iter()
            .map(|&x| {
                let terms: Vec<f64> = (0..=n).map(|j| w[j] / (x - t[j])).collect();
                let sum: f64 = terms.iter().sum();
                terms.iter().map(|v| v / sum).collect()
            })
            .collect();
        let pd: Vec<Vec<f64>> = p
            .iter()
            .map(|row| {
                (0..=n)
                    .map(|j| (0..=n).map(|k| row[k] * d[k][j]).sum())
                    .collect()
            })
            .collect();
        let cos = (0..=n)
            .map(|k| {
                (0..=n)
                    .map(|j| (pi * ((k * j) % (2 * n)) as f64 / nf).cos())
                    .collect()
            })
            .collect();
        Chebyshev { n, xi, p, pd, cos }
    }

    /// The largest of the last three Chebyshev coefficients of the values `v` at the Lobatto
    /// points, over the largest coefficient.
    fn tail(&self, v: &[f64]) -> f64 {
        let n = self.n;
        let mut big = 0.0f64;
        let mut tail = 0.0f64;
        for k in 0..=n {
            let row = &self.cos[k];
            let mut a = 0.5 * (v[0] * row[0] + v[n] * row[n]);
            for j in 1..n {
                a += v[j] * row[j];
            }
            let a = a.abs() * if k == 0 || k == n { 0.5 } else { 1.0 };
            big = big.max(a);
            if k + 3 > n {
                tail = tail.max(a);
            }
        }
        if big > 0.0 {
            tail / big
        } else {
            0.0
        }
    }
}

/// The plane `y` (4x2) carried through one subdomain [a, b] (b < a when integrating inward):
/// the plane at b and the coefficient tail and reach (length times largest exponent), or None
/// if the collocation matrix is singular.
fn subdomain(
    cheb: &Chebyshev,
    problem: &StabilityProblem,
    alpha: f64,
    shifted: bool,
    a: f64,
    b: f64,
    y: &[[f64; 2]; 4],
) -> Option<([[f64; 2]; 4], f64, f64)> {
    let n = cheb.n;
    // y_0 is given: the unknowns are y_1..y_n (index 4 (j - 1) + c), the equations the 4 n
    // collocated rows, whose y_0 part goes to the right-hand side.
    let size = 4 * n;
    let scale = 2.0 / (b - a);
    let mut mat = DMatrix::<f64>::zeros(size, size);
    let mut rhs = DMatrix::<f64>::zeros(size, 2);
    let mut reach = 0.0f64;
    for k in 0..n {
        let s = a + 0.5 * (cheb.xi[k] + 1.0) * (b - a);
        let nm = balanced_stroh(problem, alpha, s, shifted, true);
        reach = reach.max(dominant_exponents(&nm).1 * (b - a).abs());
        for j in 0..=n {
            let (pd, p) = (scale * cheb.pd[k][j], cheb.p[k][j]);
            for r in 0..4 {
                for c in 0..4 {
                    let mut v = -nm[r][c] * p;
                    if r == c {
                        v += pd;
                    }
                    if j == 0 {
                        for col in 0..2 {
                            rhs[(4 * k + r, col)] -= v * y[c][col];
                        }
                    } else {
                        mat[(4 * k + r, 4 * (j - 1) + c)] = v;
                    }
                }
            }
        }
    }
    let lu: LU<f64, Dyn, Dyn> = mat.lu();
    let sol = lu.solve(&rhs)?;
    // y at Lobatto point j, component r, column col.
    let at = |j: usize, r: usize, col: usize| {
        if j == 0 {
            y[r][col]
        } else {
            sol[(4 * (j - 1) + r, col)]
        }
    };
    let mut tail = 0.0f64;
    for col in 0..2 {
        // Per column: the largest tail among the components, relative to the column's largest
        // coefficient overall (components of the plane differ in size).
        let mut big = 0.0f64;
        let mut worst = 0.0f64;
        for r in 0..4 {
            let v: Vec<f64> = (0..=n).map(|j| at(j, r, col)).collect();
            let m = v.iter().fold(0.0f64, |x, w| x.max(w.abs()));
            big = big.max(m);
            worst = worst.max(cheb.tail(&v) * m);
        }
        if big > 0.0 {
            tail = tail.max(worst / big);
        }
    }
    let mut out = [[0.0; 2]; 4];
    // The end value is y at the last Lobatto point, index n.
    for r in 0..4 {
        for col in 0..2 {
            out[r][col] = at(n, r, col);
        }
    }
    if !out.iter().flatten().all(|v| v.is_finite()) {
        return None;
    }
    Some((out, tail, reach))
}

/// Orthonormalises the columns of `y` (modified Gram–Schmidt; the plane is unchanged and the
/// basis change has positive determinant).
fn orthonormalise(y: &mut [[f64; 2]; 4]) -> Option<()> {
    let norm = |y: &[[f64; 2]; 4], c: usize| (0..4).map(|r| y[r][c] * y[r][c]).sum::<f64>().sqrt();
    let n0 = norm(y, 0);
    if !(n0 > 0.0 && n0.is_finite()) {
        return None;
    }
    (0..4).for_each(|r| y[r][0] /= n0);
    let dot: f64 = (0..4).map(|r| y[r][0] * y[r][1]).sum();
    (0..4).for_each(|r| y[r][1] -= dot * y[r][0]);
    let n1 = norm(y, 1);
    if !(n1 > 0.0 && n1.is_finite()) {
        return None;
    }
    (0..4).for_each(|r| y[r][1] /= n1);
    Some(())
}

/// The collocation evaluation through the wall at `alpha` (signed), with the compound method's
/// end functional and pole count (`steps` counts subdomains); None if the wall needs more than
/// `MAX_DOMAINS` subdomains or a collocation matrix is singular.
pub fn collocation_integrate(
    problem: &StabilityProblem,
    alpha: f64,
    rtol: f64,
    stop_at_pole: bool,
) -> Option<CompoundEnd> {
    let cheb = Chebyshev::new(DEGREE);
    let (s0, s1, clamped_start) = problem.integration_span();
    let span = s1 - s0;
    let dir = span.signum();
    let shifted = problem.needs_shift(alpha);
    let tol = (COEFFICIENT_TOL * rtol).max(1e-15);
    let mut y = start_basis(problem, alpha, s0, shifted, clamped_start, true);
    orthonormalise(&mut y)?;
    // Give up at once where the subdomains the exponents alone ask for exceed the budget.
    let samples = 256;
    let reach_needed: f64 = (0..samples)
        .map(|k| {
            let s = s0 + span * (k as f64 + 0.5) / samples as f64;
            dominant_exponents(&balanced_stroh(problem, alpha, s, shifted, true)).1
        })
        .sum::<f64>()
        * span.abs()
        / samples as f64;
    if reach_needed / (1.5 * REACH) > MAX_DOMAINS as f64 {
        return None;
    }
    let rho0 = dominant_exponents(&balanced_stroh(problem, alpha, s0, shifted, true)).1;
    let mut h = (REACH / rho0.max(1e-300)).min(0.25 * span.abs());
    let mut s = s0;
    let mut domains = 0u32;
    let mut tries = 0u32;
    let mut poles = PoleCount::new(clamped_start, rtol);
    while (s1 - s) * dir > 1e-14 * span.abs() {
        tries += 1;
        if tries > 4 * MAX_DOMAINS {
            return None;
        }
        let h_now = h.min((s1 - s) * dir);
        let b = if h_now >= (s1 - s) * dir {
            s1
        } else {
            s + dir * h_now
        };
        let (mut next, tail, reach) = subdomain(&cheb, problem, alpha, shifted, s, b, &y)?;
        if tail > tol || reach > 2.0 * REACH {
            h = 0.5 * h_now;
            continue;
        }
        domains += 1;
        if domains > MAX_DOMAINS {
            return None;
        }
        orthonormalise(&mut next)?;
        y = next;
        s = b;
        if poles.crossed(plucker(&y)[0]) && stop_at_pole {
            return Some(CompoundEnd {
                value: f64::NAN,
                poles: poles.count,
                steps: domains,
                poles_resolved: poles.resolved,
                first_sign: poles.first,
            });
        }
        h = (1.5 * h_now).min(1.5 * REACH * h_now / reach.max(1e-300));
    }
    Some(CompoundEnd {
        value: end_value(problem, alpha, s1, shifted, &plucker(&y), true),
        poles: poles.count,
        steps: domains,
        poles_resolved: poles.resolved,
        first_sign: poles.first,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chebyshev_differentiation_and_resampling_are_exact_for_polynomials() {
        let cheb = Chebyshev::new(DEGREE);
        let n = DEGREE;
        let t: Vec<f64> = (0..=n)
            .map(|j| -(std::f64::consts::PI * j as f64 / n as f64).cos())
            .collect();
        // f = x^n - 3 x^2 + x: degree n, exactly represented.
        let f = |x: f64| x.powi(n as i32) - 3.0 * x * x + x;
        let df = |x: f64| n as f64 * x.powi(n as i32 - 1) - 6.0 * x + 1.0;
        let v: Vec<f64> = t.iter().map(|&x| f(x)).collect();
        for k in 0..n {
            let x = cheb.xi[k];
            let pv: f64 = (0..=n).map(|j| cheb.p[k][j] * v[j]).sum();
            let pdv: f64 = (0..=n).map(|j| cheb.pd[k][j] * v[j]).sum();
            assert!((pv - f(x)).abs() < 1e-13, "{k}: {pv} vs {}", f(x));
            assert!((pdv - df(x)).abs() < 1e-10, "{k}: {pdv} vs {}", df(x));
        }
        // The tail of a low-degree polynomial is zero; of e^{10 x} not.
        let low: Vec<f64> = t.iter().map(|&x| 1.0 + x * x).collect();
        assert!(cheb.tail(&low) < 1e-15);
        let e: Vec<f64> = t.iter().map(|&x| (10.0 * x).exp()).collect();
        assert!(cheb.tail(&e) > 1e-10);
    }
}
