//! The incremental mode shape U(R), V(R) at a threshold (paper, after eq. bcZ):
//!
//! ```text
//! dU/ds = (G1 + G2 Z) U          (Z chart),       d(R S)/ds = (G3 Y - G1^T) R S   (Y chart).
//! ```
//! The impedance is integrated from the start face with every step stored; at the free end face
//! the mode is the null vector of the end stiffness, and the equation above is integrated
//! *backwards* towards the start face on the stored Z (cubic Hermite interpolation between steps,
//! RK4 sub-steps). Backwards, the mode grows towards the wrinkling face, so the projection through
//! Z keeps it free of the spurious exponentially growing solutions of the 4x4 Stroh system.

use super::ode::hermite;
use super::riccati::{
    integrate_impedance, riccati_rhs, sym_eigenvalues, sym_inverse, Chart, Node, RiccatiSettings,
};
use super::{StabilityProblem, StrohBlocks};
use serde::Serialize;

/// U(R) and V(R) through the wall (ascending R), normalised so that |U| has maximum 1 and U > 0
/// on the wrinkling face; u = U cos mΘ, v = V sin mΘ.
#[derive(Debug, Clone, Serialize)]
pub struct ModeShape {
    pub m: u32,
    pub alpha: f64,
    pub r: Vec<f64>,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
}

/// Why a mode shape could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModeError {
    #[error("the impedance at the end face is singular: alpha = {0} is not a free-face threshold")]
    SingularEnd(f64),
}

const SUBSTEPS: usize = 8;

fn apply(g: &StrohBlocks, chart: Chart, x: &[f64; 3], w: [f64; 2]) -> [f64; 2] {
    let g1 = g.g1;
    match chart {
        // U' = G1 U + G2 Z U.
        Chart::Impedance => {
            let zu1 = x[1] * w[0] + x[2] * w[1];
            [
                g1[0][0] * w[0] + g1[0][1] * w[1],
                g1[1][0] * w[0] + g1[1][1] * w[1] + g.g2 * zu1,
            ]
        }
        // (RS)' = G3 U - G1^T RS, U = Y RS.
        Chart::Compliance => {
            let u = [x[0] * w[0] + x[1] * w[1], x[1] * w[0] + x[2] * w[1]];
            [
                g.g3[0] * u[0] + g.g3[1] * u[1] - (g1[0][0] * w[0] + g1[1][0] * w[1]),
                g.g3[1] * u[0] + g.g3[2] * u[1] - (g1[0][1] * w[0] + g1[1][1] * w[1]),
            ]
        }
    }
}

fn mat_vec(x: &[f64; 3], w: [f64; 2]) -> [f64; 2] {
    [x[0] * w[0] + x[1] * w[1], x[1] * w[0] + x[2] * w[1]]
}

/// The mode shape of `problem` at amplitude `alpha` (signed, normally its threshold).
pub fn mode_shape(
    problem: &StabilityProblem,
    alpha: f64,
    settings: &RiccatiSettings,
) -> Result<ModeShape, ModeError> {
    let mut nodes: Vec<Node> = Vec::new();
    let end = integrate_impedance(problem, alpha, settings, Some(&mut nodes));
    let d = end.stiffness;
    if !d.iter().all(|v| v.is_finite()) {
        return Err(ModeError::SingularEnd(alpha));
    }
    let (lmin, _) = sym_eigenvalues(&d);
    // Null vector of D - lmin I (the eigenvector of the smallest eigenvalue).
    let n = {
        let (a, b, c) = (d[0] - lmin, d[1], d[2] - lmin);
        let v = if a.abs() + b.abs() >= b.abs() + c.abs() {
            [-b, a]
        } else {
            [c, -b]
        };
        let norm = v[0].hypot(v[1]);
        if norm > 0.0 {
            [v[0] / norm, v[1] / norm]
        } else {
            [1.0, 0.0]
        }
    };
    // The trajectory is of the shifted impedance (Z~ = Z + S, Y~ = Z~^{-1}) when the wall needs it;
    // U' = (G1~ + G2~ Z~) U and (R S + S U)' = (G3~ Y~ - G1~^T)(R S + S U) with its blocks.
    let shifted = problem.needs_shift(alpha);
    let last = nodes.len() - 1;
    // The mode state in the chart of the last interval.
    let mut chart = nodes[last.saturating_sub(1)].chart;
    let z_end = match nodes[last].chart {
        Chart::Impedance => nodes[last].x,
        Chart::Compliance => sym_inverse(&nodes[last].x).ok_or(ModeError::SingularEnd(alpha))?,
    };
    let mut w = match chart {
        Chart::Impedance => n,
        Chart::Compliance => mat_vec(&z_end, n),
    };
    let to_u = |chart: Chart, x: &[f64; 3], w: [f64; 2]| match chart {
        Chart::Impedance => w,
        Chart::Compliance => mat_vec(x, w),
    };
    let mut s_out = vec![nodes[last].s];
    let mut u_out = vec![n];
    for k in (1..=last).rev() {
        let (a, b) = (nodes[k - 1], nodes[k]);
        let c = a.chart;
        if c != chart {
            // Change the mode's representation at node k, where both charts are valid.
            let xb = b.x; // in chart `chart`
                          // Z chart -> Y chart: R S = Z U; Y chart -> Z chart: U = Y R S.
            w = mat_vec(&xb, w);
            chart = c;
        }
        // Endpoint values of the chart-c matrix on this interval, and their derivatives.
        let xa = a.x;
        let xb = if b.chart == c {
            b.x
        } else {
            sym_inverse(&b.x).ok_or(ModeError::SingularEnd(alpha))?
        };
        let fa = riccati_rhs(problem, alpha, c, a.s, &xa);
        let fb = riccati_rhs(problem, alpha, c, b.s, &xb);
        let hs = b.s - a.s;
        let interp = |s: f64| -> [f64; 3] { hermite((s - a.s) / hs, hs, (&xa, &fa), (&xb, &fb)) };
        let f = |s: f64, w: [f64; 2]| -> [f64; 2] {
            let x = interp(s);
            apply(&problem.stroh_shifted(alpha, s, shifted).0, c, &x, w)
        };
        let h = -hs / SUBSTEPS as f64;
        let mut s = b.s;
        for _ in 0..SUBSTEPS {
            let k1 = f(s, w);
            let k2 = f(
                s + 0.5 * h,
                [w[0] + 0.5 * h * k1[0], w[1] + 0.5 * h * k1[1]],
            );
            let k3 = f(
                s + 0.5 * h,
                [w[0] + 0.5 * h * k2[0], w[1] + 0.5 * h * k2[1]],
            );
            let k4 = f(s + h, [w[0] + h * k3[0], w[1] + h * k3[1]]);
            for i in 0..2 {
                w[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            s += h;
            s_out.push(s);
            u_out.push(to_u(c, &interp(s), w));
        }
    }
    // Ascending R, normalised.
    let mut rows: Vec<(f64, [f64; 2])> = s_out
        .iter()
        .zip(&u_out)
        .map(|(s, u)| (s.exp(), *u))
        .collect();
    rows.sort_by(|x, y| x.0.total_cmp(&y.0));
    rows.dedup_by(|x, y| (x.0 - y.0).abs() <= 1e-14 * y.0);
    let umax = rows.iter().map(|r| r.1[0].abs()).fold(0.0, f64::max);
    let face_u = u_out[0][0];
    let scale = if umax > 0.0 {
        face_u.signum() / umax
    } else {
        1.0
    };
    Ok(ModeShape {
        m: problem.m,
        alpha,
        r: rows.iter().map(|r| r.0).collect(),
        u: rows.iter().map(|r| r.1[0] * scale).collect(),
        v: rows.iter().map(|r| r.1[1] * scale).collect(),
    })
}
