//! The Taylor–Hood element: displacement P2, pressure deviation P1 (straight-sided cells).
//!
//! Shape functions: vertex `a`: `λ_a (2 λ_a - 1)`; edge `i` (opposite vertex `i`, between `j`
//! and `k`): `4 λ_j λ_k`. With `F = I + grad u` and `p = q + 2 Psi1`, at each quadrature point
//!
//! ```text
//! residual:  r_(s,i) = ∫ [(F A - p cof F) grad φ_s]_i,    r_c = -∫ λ_c (det F - 1)
//! tangent:   K_(s,i)(t,j) = ∫ δ_ij grad φ_s . A grad φ_t - p ε_ij (grad φ_s × grad φ_t)
//!            K_(s,i)c = -∫ λ_c [cof F grad φ_s]_i,          K_cd = 0
//! ```
//! (`ε_xy = 1 = -ε_yx`, the second derivative of det in 2-D). All integrals use the degree-6
//! rule with A and 2 Psi1 precomputed at its points ([`qp_material`]).
//!
//! With a divergence penalty `kappa > 0` (an augmented Lagrangian) the Lagrangian gains
//! `kappa/2 ∫ (det F - 1)^2`, which vanishes on incompressible fields; in the formulas above `p`
//! becomes `p - kappa (det F - 1)` and the tangent gains `kappa [cof F grad φ_s]_i [cof F grad φ_t]_j`
//! (at u = 0: `kappa ∫ div u div v`).
//!
//! Local dof order: `[U_0x, U_0y, ..., U_5x, U_5y, Q_0, Q_1, Q_2]` (slots 0–2 vertices,
//! 3–5 edges).

use super::material::{MaterialField, PointMaterial};
use super::quadrature::{point, DEGREE6};
use super::simplex::{cofactor, cross, dot, mat_mul, sym_mul, CellGeometry};

/// Local dofs per cell.
pub const N: usize = 15;
/// Quadrature points per cell.
pub const NQ: usize = DEGREE6.len();

/// A and 2 Psi1 at the cell's quadrature points.
pub fn qp_material(p: &[[f64; 2]; 3], material: &dyn MaterialField) -> [PointMaterial; NQ] {
    std::array::from_fn(|q| material.at(point(p, &DEGREE6[q].0)))
}

/// Values of the six P2 shape functions at barycentric `l`.
#[inline]
pub fn shape(l: &[f64; 3]) -> [f64; 6] {
    [
        l[0] * (2.0 * l[0] - 1.0),
        l[1] * (2.0 * l[1] - 1.0),
        l[2] * (2.0 * l[2] - 1.0),
        4.0 * l[1] * l[2],
        4.0 * l[0] * l[2],
        4.0 * l[0] * l[1],
    ]
}

/// Gradients of the six P2 shape functions at barycentric `l`.
#[inline]
pub fn shape_grad(geo: &CellGeometry, l: &[f64; 3]) -> [[f64; 2]; 6] {
    let g = geo.grad;
    let lin = |a: usize| [(4.0 * l[a] - 1.0) * g[a][0], (4.0 * l[a] - 1.0) * g[a][1]];
    let edge = |j: usize, k: usize| {
        [
            4.0 * (l[j] * g[k][0] + l[k] * g[j][0]),
            4.0 * (l[j] * g[k][1] + l[k] * g[j][1]),
        ]
    };
    [lin(0), lin(1), lin(2), edge(1, 2), edge(0, 2), edge(0, 1)]
}

/// F = I + grad u, p, and the shape gradients at quadrature point `q`.
#[inline(always)]
fn at_point(
    geo: &CellGeometry,
    mat: &PointMaterial,
    q: usize,
    ue: &[f64; N],
) -> ([[f64; 2]; 6], [f64; 4], f64) {
    let l = &DEGREE6[q].0;
    let dg = shape_grad(geo, l);
    let mut f = [1.0, 0.0, 0.0, 1.0];
    for (s, d) in dg.iter().enumerate() {
        let (ux, uy) = (ue[2 * s], ue[2 * s + 1]);
        f[0] += ux * d[0];
        f[1] += ux * d[1];
        f[2] += uy * d[0];
        f[3] += uy * d[1];
    }
    let p = l[0] * ue[12] + l[1] * ue[13] + l[2] * ue[14] + mat.two_psi1;
    (dg, f, p)
}

/// The local residual (`kappa`: the divergence penalty, 0 for none).
pub fn residual(
    geo: &CellGeometry,
    mat: &[PointMaterial; NQ],
    kappa: f64,
    ue: &[f64; N],
    re: &mut [f64; N],
) {
    re.iter_mut().for_each(|v| *v = 0.0);
    for q in 0..NQ {
        let (l, w) = (&DEGREE6[q].0, DEGREE6[q].1 * geo.area);
        let (dg, f, p) = at_point(geo, &mat[q], q, ue);
        let det_minus_one = f[0] * f[3] - f[1] * f[2] - 1.0;
        let p = p - kappa * det_minus_one;
        let cof = cofactor(f);
        let a = mat[q].a;
        // P = F A - p cof F
        let r1 = sym_mul(a, [f[0], f[1]]);
        let r2 = sym_mul(a, [f[2], f[3]]);
        let pk = [
            r1[0] - p * cof[0],
            r1[1] - p * cof[1],
            r2[0] - p * cof[2],
            r2[1] - p * cof[3],
        ];
        for (s, d) in dg.iter().enumerate() {
            let v = mat_mul(pk, *d);
            re[2 * s] += w * v[0];
            re[2 * s + 1] += w * v[1];
        }
        for c in 0..3 {
            re[12 + c] -= w * l[c] * det_minus_one;
        }
    }
}

/// The local tangent, row-major N x N, symmetric (`kappa`: the divergence penalty).
pub fn tangent(
    geo: &CellGeometry,
    mat: &[PointMaterial; NQ],
    kappa: f64,
    ue: &[f64; N],
    ke: &mut [f64; N * N],
) {
    ke.iter_mut().for_each(|v| *v = 0.0);
    for q in 0..NQ {
        let (l, w) = (&DEGREE6[q].0, DEGREE6[q].1 * geo.area);
        let (dg, f, p) = at_point(geo, &mat[q], q, ue);
        let p = p - kappa * (f[0] * f[3] - f[1] * f[2] - 1.0);
        let cof = cofactor(f);
        let cgs: [[f64; 2]; 6] = std::array::from_fn(|s| mat_mul(cof, dg[s]));
        for s in 0..6 {
            let ag = sym_mul(mat[q].a, dg[s]);
            for t in s..6 {
                let e = w * dot(ag, dg[t]);
                let c = w * p * cross(dg[s], dg[t]);
                ke[(2 * s) * N + 2 * t] += e;
                ke[(2 * s + 1) * N + 2 * t + 1] += e;
                ke[(2 * s) * N + 2 * t + 1] -= c;
                ke[(2 * s + 1) * N + 2 * t] += c;
                if kappa != 0.0 {
                    let kw = kappa * w;
                    for i in 0..2 {
                        for j in 0..2 {
                            ke[(2 * s + i) * N + 2 * t + j] += kw * cgs[s][i] * cgs[t][j];
                        }
                    }
                }
            }
            let cg = cgs[s];
            for c in 0..3 {
                ke[(2 * s) * N + 12 + c] -= w * l[c] * cg[0];
                ke[(2 * s + 1) * N + 12 + c] -= w * l[c] * cg[1];
            }
        }
    }
    // Every entry above was filled in the upper triangle (the slot-diagonal (y, x) entries get
    // p (g × g) = 0): mirror it.
    for i in 0..N {
        for j in 0..i {
            ke[i * N + j] = ke[j * N + i];
        }
    }
}

/// `(∫_T W(F), Pi_T)` (Pi_T with the divergence penalty `kappa/2 ∫ (det F - 1)^2`).
pub fn energy(
    geo: &CellGeometry,
    mat: &[PointMaterial; NQ],
    mu: f64,
    kappa: f64,
    ue: &[f64; N],
) -> (f64, f64) {
    let (mut w_sum, mut pi) = (0.0, 0.0);
    for q in 0..NQ {
        let w = DEGREE6[q].1 * geo.area;
        let (_, f, p) = at_point(geo, &mat[q], q, ue);
        let a = mat[q].a;
        let r1 = sym_mul(a, [f[0], f[1]]);
        let r2 = sym_mul(a, [f[2], f[3]]);
        let wf = 0.5 * (f[0] * r1[0] + f[1] * r1[1] + f[2] * r2[0] + f[3] * r2[1]) - mu;
        w_sum += w * wf;
        let det_minus_one = f[0] * f[3] - f[1] * f[2] - 1.0;
        pi += w * (wf - p * det_minus_one + 0.5 * kappa * det_minus_one * det_minus_one);
    }
    (w_sum, pi)
}

/// The displacement mass matrix `∫ u . v` (zero pressure block).
pub fn mass(geo: &CellGeometry, me: &mut [f64; N * N]) {
    me.iter_mut().for_each(|v| *v = 0.0);
    for (l, w) in DEGREE6.iter() {
        let phi = shape(l);
        for s in 0..6 {
            for t in 0..6 {
                let v = w * geo.area * phi[s] * phi[t];
                me[(2 * s) * N + 2 * t] += v;
                me[(2 * s + 1) * N + 2 * t + 1] += v;
            }
        }
    }
}
