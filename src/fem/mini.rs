//! The Mini element: displacement P1 + cubic bubble `B = 27 λ0 λ1 λ2`, pressure deviation P1.
//!
//! On one cell, `u = Σ_a U_a λ_a + U_b B` and `q = Σ_c Q_c λ_c`, with `p = q + 2 Psi1`, and
//!
//! ```text
//! Pi_T = ∫_T 1/2 tr(A F^T F) - mu dX  -  ∫_T p (det F - 1) dX,      F = I + grad u.
//! ```
//! Write `F = F0 + U_b ⊗ grad B` with the constant `F0 = I + Σ_a U_a ⊗ grad λ_a`. In 2-D the
//! cofactor is linear, `det(F0 + u ⊗ b) = det F0 + u . cof(F0) b`, and `cof(u ⊗ b) b = 0`, so
//!
//! ```text
//! ∫ 1/2 F A : F   = 1/2 [F0 Ā : F0 + 2 U_b . F0 a_B + beta |U_b|^2]
//! ∫ p (det F - 1) = (det F0 - 1) P + U_b . cof(F0) p_B
//! ```
//! with the material moments `Ā = ∫A`, `a_B = ∫ A grad B`, `beta = ∫ grad B . A grad B`,
//! `P = ∫p = |T|/3 Σ Q_c + ∫2 Psi1`, `p_B = ∫ p grad B = Σ_c Q_c k_c + ∫ 2 Psi1 grad B`, and
//! the exact polynomial moment `k_c = ∫ λ_c grad B = -9/20 |T| grad λ_c`. Only the five material
//! moments need quadrature; they do not depend on the state and are computed once per mesh and
//! alpha ([`MiniMoments::new`], degree 6). The residual (gradient of Pi_T) and the tangent (its
//! Hessian, symmetric) below are then closed-form: no quadrature loop in the Newton iteration.
//!
//! Local dof order: `[U_0x, U_0y, U_1x, U_1y, U_2x, U_2y, U_bx, U_by, Q_0, Q_1, Q_2]`.

use super::material::MaterialField;
use super::quadrature::{point, DEGREE6};
use super::simplex::{cofactor, cross, dot, mat_mul, sym_mul, CellGeometry};

/// Local dofs per cell.
pub const N: usize = 11;
/// `k_c = K_BUBBLE |T| grad λ_c`.
const K_BUBBLE: f64 = -0.45;

/// The state-independent material moments of one cell.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MiniMoments {
    /// ∫ A dX as [A11, A12, A22].
    pub a: [f64; 3],
    /// ∫ A grad B dX.
    pub a_b: [f64; 2],
    /// ∫ grad B . A grad B dX.
    pub beta: f64,
    /// ∫ 2 Psi1 dX.
    pub psi: f64,
    /// ∫ 2 Psi1 grad B dX.
    pub psi_b: [f64; 2],
}

impl MiniMoments {
    /// The moments of the cell with vertices `p` (degree-6 quadrature).
    pub fn new(p: &[[f64; 2]; 3], geo: &CellGeometry, material: &dyn MaterialField) -> Self {
        let g = geo.grad;
        let mut m = MiniMoments::default();
        for (l, w) in DEGREE6.iter() {
            let w = w * geo.area;
            let (m0, m1, m2) = (27.0 * l[1] * l[2], 27.0 * l[0] * l[2], 27.0 * l[0] * l[1]);
            let gb = [
                m0 * g[0][0] + m1 * g[1][0] + m2 * g[2][0],
                m0 * g[0][1] + m1 * g[1][1] + m2 * g[2][1],
            ];
            let pm = material.at(point(p, l));
            let agb = sym_mul(pm.a, gb);
            for k in 0..3 {
                m.a[k] += w * pm.a[k];
            }
            for k in 0..2 {
                m.a_b[k] += w * agb[k];
                m.psi_b[k] += w * pm.two_psi1 * gb[k];
            }
            m.beta += w * dot(gb, agb);
            m.psi += w * pm.two_psi1;
        }
        m
    }
}

/// The state-dependent quantities shared by residual, tangent and energy.
struct Kinematics {
    f0: [f64; 4],
    cof: [f64; 4],
    ub: [f64; 2],
    /// P = ∫ p.
    p_int: f64,
    /// p_B = ∫ p grad B.
    p_b: [f64; 2],
    /// k_c = ∫ λ_c grad B.
    k: [[f64; 2]; 3],
}

#[inline(always)]
fn kinematics(geo: &CellGeometry, m: &MiniMoments, ue: &[f64; N]) -> Kinematics {
    let g = geo.grad;
    let mut f0 = [1.0, 0.0, 0.0, 1.0];
    for a in 0..3 {
        let (ux, uy) = (ue[2 * a], ue[2 * a + 1]);
        f0[0] += ux * g[a][0];
        f0[1] += ux * g[a][1];
        f0[2] += uy * g[a][0];
        f0[3] += uy * g[a][1];
    }
    let kb = K_BUBBLE * geo.area;
    let k = [
        [kb * g[0][0], kb * g[0][1]],
        [kb * g[1][0], kb * g[1][1]],
        [kb * g[2][0], kb * g[2][1]],
    ];
    let q = [ue[8], ue[9], ue[10]];
    let p_int = geo.area / 3.0 * (q[0] + q[1] + q[2]) + m.psi;
    let p_b = [
        q[0] * k[0][0] + q[1] * k[1][0] + q[2] * k[2][0] + m.psi_b[0],
        q[0] * k[0][1] + q[1] * k[1][1] + q[2] * k[2][1] + m.psi_b[1],
    ];
    Kinematics {
        f0,
        cof: cofactor(f0),
        ub: [ue[6], ue[7]],
        p_int,
        p_b,
        k,
    }
}

/// The local residual `dPi_T / d(local dofs)`.
#[inline]
pub fn residual(geo: &CellGeometry, m: &MiniMoments, ue: &[f64; N], re: &mut [f64; N]) {
    let g = geo.grad;
    let kin = kinematics(geo, m, ue);
    let Kinematics {
        f0,
        cof,
        ub,
        p_int,
        p_b,
        k,
    } = kin;
    let det_minus_one = f0[0] * f0[3] - f0[1] * f0[2] - 1.0;
    for a in 0..3 {
        let fag = mat_mul(f0, sym_mul(m.a, g[a]));
        let ag = dot(m.a_b, g[a]);
        let cg = mat_mul(cof, g[a]);
        let gp = cross(g[a], p_b);
        re[2 * a] = fag[0] + ub[0] * ag - p_int * cg[0] - ub[1] * gp;
        re[2 * a + 1] = fag[1] + ub[1] * ag - p_int * cg[1] + ub[0] * gp;
    }
    let fab = mat_mul(f0, m.a_b);
    let cpb = mat_mul(cof, p_b);
    re[6] = fab[0] + m.beta * ub[0] - cpb[0];
    re[7] = fab[1] + m.beta * ub[1] - cpb[1];
    for c in 0..3 {
        re[8 + c] = -(det_minus_one * geo.area / 3.0 + dot(ub, mat_mul(cof, k[c])));
    }
}

/// The local tangent (Hessian of Pi_T), row-major N x N, symmetric.
#[inline]
pub fn tangent(geo: &CellGeometry, m: &MiniMoments, ue: &[f64; N], ke: &mut [f64; N * N]) {
    let g = geo.grad;
    let Kinematics {
        cof,
        ub,
        p_int,
        p_b,
        k,
        ..
    } = kinematics(geo, m, ue);
    let mut set = |i: usize, j: usize, v: f64| {
        ke[i * N + j] = v;
        ke[j * N + i] = v;
    };
    let third = geo.area / 3.0;
    for a in 0..3 {
        let ag = sym_mul(m.a, g[a]);
        // vertex-vertex: δ_ij g_a.Ā g_b - p_int (g_a × g_b) on (x, y), + on (y, x)
        for b in a..3 {
            let s = dot(ag, g[b]);
            let c = p_int * cross(g[a], g[b]);
            set(2 * a, 2 * b, s);
            set(2 * a + 1, 2 * b + 1, s);
            set(2 * a, 2 * b + 1, -c);
            set(2 * a + 1, 2 * b, c);
        }
        // vertex-bubble
        let s = dot(g[a], m.a_b);
        let c = cross(g[a], p_b);
        set(2 * a, 6, s);
        set(2 * a + 1, 7, s);
        set(2 * a, 7, -c);
        set(2 * a + 1, 6, c);
        // vertex-pressure
        let cg = mat_mul(cof, g[a]);
        for (cc, kc) in k.iter().enumerate() {
            let gk = cross(g[a], *kc);
            set(2 * a, 8 + cc, -(cg[0] * third + ub[1] * gk));
            set(2 * a + 1, 8 + cc, -(cg[1] * third - ub[0] * gk));
        }
    }
    set(6, 6, m.beta);
    set(7, 7, m.beta);
    set(6, 7, 0.0);
    for (cc, kc) in k.iter().enumerate() {
        let ck = mat_mul(cof, *kc);
        set(6, 8 + cc, -ck[0]);
        set(7, 8 + cc, -ck[1]);
        for d in cc..3 {
            set(8 + cc, 8 + d, 0.0);
        }
    }
}

/// `(∫_T W(F), Pi_T)`: the strain energy and the Lagrangian of the cell.
#[inline]
pub fn energy(geo: &CellGeometry, m: &MiniMoments, mu: f64, ue: &[f64; N]) -> (f64, f64) {
    let Kinematics {
        f0,
        cof,
        ub,
        p_int,
        p_b,
        ..
    } = kinematics(geo, m, ue);
    let r1 = sym_mul(m.a, [f0[0], f0[1]]);
    let r2 = sym_mul(m.a, [f0[2], f0[3]]);
    let faf = f0[0] * r1[0] + f0[1] * r1[1] + f0[2] * r2[0] + f0[3] * r2[1];
    let w = 0.5 * (faf + 2.0 * dot(ub, mat_mul(f0, m.a_b)) + m.beta * dot(ub, ub)) - mu * geo.area;
    let det_minus_one = f0[0] * f0[3] - f0[1] * f0[2] - 1.0;
    (w, w - det_minus_one * p_int - dot(ub, mat_mul(cof, p_b)))
}

/// The displacement mass matrix `∫ u . v` (zero pressure block), row-major N x N.
pub fn mass(geo: &CellGeometry, me: &mut [f64; N * N]) {
    let t = geo.area;
    me.iter_mut().for_each(|v| *v = 0.0);
    // ∫ λ_a λ_b = |T|(1 + δ_ab)/12, ∫ λ_a B = 3|T|/20, ∫ B^2 = 81|T|/280.
    let slot = |a: usize, b: usize| -> f64 {
        match (a, b) {
            (3, 3) => 81.0 * t / 280.0,
            (3, _) | (_, 3) => 3.0 * t / 20.0,
            _ if a == b => t / 6.0,
            _ => t / 12.0,
        }
    };
    for a in 0..4 {
        for b in 0..4 {
            let v = slot(a, b);
            me[(2 * a) * N + 2 * b] = v;
            me[(2 * a + 1) * N + 2 * b + 1] = v;
        }
    }
}

/// Values of the four displacement shape functions (3 vertices, bubble) at barycentric `l`.
#[inline]
pub fn shape(l: &[f64; 3]) -> [f64; 4] {
    [l[0], l[1], l[2], 27.0 * l[0] * l[1] * l[2]]
}

/// Gradients of the four displacement shape functions at barycentric `l`.
#[inline]
pub fn shape_grad(geo: &CellGeometry, l: &[f64; 3]) -> [[f64; 2]; 4] {
    let g = geo.grad;
    let (m0, m1, m2) = (27.0 * l[1] * l[2], 27.0 * l[0] * l[2], 27.0 * l[0] * l[1]);
    [
        g[0],
        g[1],
        g[2],
        [
            m0 * g[0][0] + m1 * g[1][0] + m2 * g[2][0],
            m0 * g[0][1] + m1 * g[1][1] + m2 * g[2][1],
        ],
    ]
}

// ---------------------------------------------------------------------------------------------
// Static condensation of the bubble.
//
// Pi_T is quadratic in U_b with Hessian beta I (the pressure term is linear in U_b because
// cof(u ⊗ b) b = 0), so the bubble that makes Pi_T stationary for given vertex and pressure
// values is explicit:
//
//     U_b* = (cof(F0) p_B - F0 a_B) / beta.
//
// Eliminating it is exact, with no state kept per cell: the condensed residual is the P1 part of
// the residual at U_b* (there R_b = 0), and the condensed tangent is the Schur complement
// K_cc - K_cb K_bc / beta. Since K_bb = beta I is positive definite, det K = beta^2 det S cell by
// cell and the inertia of the global tangent drops by exactly the number of bubble dofs
// (Haynsworth): thresholds (K singular) and the count of negative eigenvalues are unchanged,
// while the global system loses two of every 3.5 unknowns per cell.
//
// Condensed local order: `[U_0x, U_0y, U_1x, U_1y, U_2x, U_2y, Q_0, Q_1, Q_2]`.
// ---------------------------------------------------------------------------------------------

/// Local dofs per cell with the bubble condensed.
pub const NC: usize = 9;

/// Full local index of condensed local index i.
#[inline(always)]
const fn full_index(i: usize) -> usize {
    if i < 6 {
        i
    } else {
        i + 2
    }
}

/// The local state with the stationary bubble U_b* of the condensed state `uc`.
#[inline]
pub fn expand(geo: &CellGeometry, m: &MiniMoments, uc: &[f64; NC]) -> [f64; N] {
    let mut ue = [0.0; N];
    for i in 0..NC {
        ue[full_index(i)] = uc[i];
    }
    let Kinematics { f0, cof, p_b, .. } = kinematics(geo, m, &ue);
    let fa = mat_mul(f0, m.a_b);
    let cp = mat_mul(cof, p_b);
    ue[6] = (cp[0] - fa[0]) / m.beta;
    ue[7] = (cp[1] - fa[1]) / m.beta;
    ue
}

/// The condensed residual (the P1 part of the residual at U_b*).
#[inline]
pub fn condensed_residual(geo: &CellGeometry, m: &MiniMoments, uc: &[f64; NC], re: &mut [f64; NC]) {
    let ue = expand(geo, m, uc);
    let mut full = [0.0; N];
    residual(geo, m, &ue, &mut full);
    for i in 0..NC {
        re[i] = full[full_index(i)];
    }
}

/// The condensed tangent `K_cc - K_cb K_bc / beta` at U_b*, row-major NC x NC, symmetric.
#[inline]
pub fn condensed_tangent(
    geo: &CellGeometry,
    m: &MiniMoments,
    uc: &[f64; NC],
    ke: &mut [f64; NC * NC],
) {
    let ue = expand(geo, m, uc);
    let mut k = [0.0; N * N];
    tangent(geo, m, &ue, &mut k);
    let inv = 1.0 / m.beta;
    for i in 0..NC {
        let fi = full_index(i);
        let (bi0, bi1) = (k[fi * N + 6], k[fi * N + 7]);
        for j in i..NC {
            let fj = full_index(j);
            let v = k[fi * N + fj] - inv * (bi0 * k[6 * N + fj] + bi1 * k[7 * N + fj]);
            ke[i * NC + j] = v;
            ke[j * NC + i] = v;
        }
    }
}

/// `(∫_T W(F), Pi_T)` at U_b*.
#[inline]
pub fn condensed_energy(
    geo: &CellGeometry,
    m: &MiniMoments,
    mu: f64,
    uc: &[f64; NC],
) -> (f64, f64) {
    energy(geo, m, mu, &expand(geo, m, uc))
}

/// The P1 displacement mass matrix (the vertex block of [`mass`]) for the condensed element.
pub fn condensed_mass(geo: &CellGeometry, me: &mut [f64; NC * NC]) {
    let mut full = [0.0; N * N];
    mass(geo, &mut full);
    for i in 0..NC {
        for j in 0..NC {
            me[i * NC + j] = full[full_index(i) * N + full_index(j)];
        }
    }
}
