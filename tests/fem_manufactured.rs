//! Manufactured solutions: the linearised (Stokes) problem at the stress-free ground state
//! converges at each element's optimal rates.
//!
//! With A = I and 2 Psi1 = 1 (tau = 0, mu = 1) the tangent at u = 0, q = 0 is the weak form of
//! `-div(grad u + grad u^T - (div u) I - q I) = b`, `div u = 0`, i.e. `-Δu + grad q = b` for a
//! divergence-free u. Take `u = curl(sin(a X) sin(b Y))` and `q = cos X sin Y` on a thin sector of
//! the annulus (as a polygon: Dirichlet data are the exact values at the boundary dofs, so there
//! is no geometric error), pin q at one vertex (then shift q by the best constant), and solve `K u = F` with dense LU.
//!
//! Optimal rates: Mini |u|_H1 = O(h), ||u||_L2 = O(h^2), ||q||_L2 = O(h) (often O(h^1.5));
//! Taylor–Hood |u|_H1 = O(h^2), ||u||_L2 = O(h^3), ||q||_L2 = O(h^2).

use nalgebra::{DMatrix, DVector};
use restube::fem::{ElementKind, ErrorNorms, Problem, Uniform};
use restube::mesh::{AnnulusMesh, BoundaryTag, CutCondition, Partition, Sector};
use restube::model::Tube;

const A: f64 = 1.3;
const B: f64 = 0.7;

fn u_exact(x: [f64; 2]) -> [f64; 2] {
    let (s1, c1) = (A * x[0]).sin_cos();
    let (s2, c2) = (B * x[1]).sin_cos();
    [B * s1 * c2, -A * c1 * s2]
}

fn grad_u_exact(x: [f64; 2]) -> [[f64; 2]; 2] {
    let (s1, c1) = (A * x[0]).sin_cos();
    let (s2, c2) = (B * x[1]).sin_cos();
    [
        [A * B * c1 * c2, -B * B * s1 * s2],
        [A * A * s1 * s2, -A * B * c1 * c2],
    ]
}

fn q_exact(x: [f64; 2]) -> f64 {
    x[0].cos() * x[1].sin()
}

/// b = -Δu + grad q, with Δu = -(A^2 + B^2) u.
fn body_force(x: [f64; 2]) -> [f64; 2] {
    let u = u_exact(x);
    let k = A * A + B * B;
    [
        k * u[0] - x[0].sin() * x[1].sin(),
        k * u[1] + x[0].cos() * x[1].cos(),
    ]
}

fn solve(kind: ElementKind, nr: usize) -> ErrorNorms {
    let tube = Tube::with_ratio(2.0).unwrap();
    let mut mesh = AnnulusMesh::new(&tube, nr)
        .ntheta(nr / 2)
        .sector(Sector::new(16, CutCondition::Periodic).unwrap())
        .build()
        .unwrap();
    mesh.sector = None; // a plain polygon: all four sides are Dirichlet boundaries
    let part = Partition::serial(&mesh);
    let p = Problem::new(mesh, kind, &Uniform::stress_free(1.0), part, &[]).unwrap();
    let n = p.num_dofs();
    let mut k = DMatrix::zeros(n, n);
    p.tangent(&vec![0.0; n], None, &mut k).unwrap();
    let mut f = vec![0.0; n];
    p.load(body_force, None, &mut f).unwrap();

    // Dirichlet dofs: the displacement on every side, and one pressure dof (then the best constant shift).
    let exact = p.interpolate(u_exact, q_exact);
    let probe = Problem::new(
        p.mesh.clone(),
        kind,
        &Uniform::stress_free(1.0),
        p.partition.clone(),
        &[
            BoundaryTag::Inner,
            BoundaryTag::Outer,
            BoundaryTag::CutStart,
            BoundaryTag::CutEnd,
        ],
    )
    .unwrap();
    let mut fixed = vec![false; n];
    for d in probe.constrained_dofs() {
        fixed[d] = true;
    }
    let q_dof = p.dofs.cell(0)[kind.local_dofs() - 1];
    fixed[q_dof] = true;
    let free: Vec<usize> = (0..n).filter(|&d| !fixed[d]).collect();
    let fixed_list: Vec<usize> = (0..n).filter(|&d| fixed[d]).collect();
    let kff = DMatrix::from_fn(free.len(), free.len(), |i, j| k[(free[i], free[j])]);
    let rhs = DVector::from_fn(free.len(), |i, _| {
        f[free[i]]
            - fixed_list
                .iter()
                .map(|&d| k[(free[i], d)] * exact[d])
                .sum::<f64>()
    });
    let sol = kff.lu().solve(&rhs).expect("singular Stokes system");
    let mut x = exact.clone();
    for (i, &d) in free.iter().enumerate() {
        x[d] = sol[i];
    }
    // q is fixed only up to a constant: report the error of the best shift, from
    // e(c)^2 = e(0)^2 + 2 c ∫(q_h - q) + c^2 |Ω| sampled at c = -1, 0, 1.
    let shifted = |c: f64| {
        let mut y = x.clone();
        for cell in 0..p.mesh.num_cells() {
            for &d in &p.dofs.cell(cell)[kind.local_dofs() - 3..] {
                y[d] = x[d] + c;
            }
        }
        p.errors(&y, u_exact, grad_u_exact, q_exact).unwrap()
    };
    let (e0, ep, em) = (shifted(0.0), shifted(1.0), shifted(-1.0));
    let (mean, area) = (
        (ep.q_l2.powi(2) - em.q_l2.powi(2)) / 4.0,
        (ep.q_l2.powi(2) + em.q_l2.powi(2) - 2.0 * e0.q_l2.powi(2)) / 2.0,
    );
    ErrorNorms {
        q_l2: (e0.q_l2.powi(2) - mean * mean / area).max(0.0).sqrt(),
        ..e0
    }
}

fn rates(kind: ElementKind, levels: &[usize]) -> (Vec<ErrorNorms>, [f64; 3]) {
    let e: Vec<ErrorNorms> = levels.iter().map(|&nr| solve(kind, nr)).collect();
    let (a, b) = (&e[e.len() - 2], &e[e.len() - 1]);
    let r = [
        (a.u_l2 / b.u_l2).log2(),
        (a.u_h1 / b.u_h1).log2(),
        (a.q_l2 / b.q_l2).log2(),
    ];
    eprintln!("{kind:?}: {e:?}\n  rates (L2 u, H1 u, L2 q) = {r:.2?}");
    (e, r)
}

#[test]
fn mini_stokes_converges_at_optimal_rates() {
    let (_, r) = rates(ElementKind::Mini, &[4, 8, 16]);
    assert!(r[0] > 1.85, "Mini L2(u) rate {r:?}");
    assert!(r[1] > 0.95, "Mini H1(u) rate {r:?}");
    assert!(r[2] > 0.95, "Mini L2(q) rate {r:?}");
}

#[test]
fn taylor_hood_stokes_converges_at_optimal_rates() {
    let (_, r) = rates(ElementKind::TaylorHood, &[4, 8, 16]);
    assert!(r[0] > 2.85, "Taylor-Hood L2(u) rate {r:?}");
    assert!(r[1] > 1.9, "Taylor-Hood H1(u) rate {r:?}");
    assert!(r[2] > 1.9, "Taylor-Hood L2(q) rate {r:?}");
}
