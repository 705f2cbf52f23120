//! The ground state u = 0, q = 0 and the consistency of residual, tangent and energy.

use nalgebra::DMatrix;
use restube::fem::{ElementKind, MaterialField, Problem, ResidualStress};
use restube::mesh::{AnnulusMesh, BoundaryTag, CutCondition, Diagonals, Partition, Sector};
use restube::model::{Potential, Tube};

fn tube() -> Tube {
    Tube::with_ratio(2.0).unwrap()
}

fn material(potential: Potential, alpha: f64) -> ResidualStress {
    ResidualStress {
        tube: tube(),
        potential,
        alpha,
    }
}

fn problem(
    mesh: AnnulusMesh,
    kind: ElementKind,
    mat: &dyn MaterialField,
    clamped: &[BoundaryTag],
) -> Problem {
    let mesh = mesh.build().unwrap();
    let part = Partition::serial(&mesh);
    Problem::new(mesh, kind, mat, part, clamped).unwrap()
}

fn ground_residual_norm(p: &Problem) -> f64 {
    let mut r = vec![0.0; p.num_dofs()];
    p.residual(&vec![0.0; p.num_dofs()], None, &mut r).unwrap();
    r.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// physics.md §5: the u = 0, q = 0 residual is not zero on a polygonal mesh but converges as
/// O(h^2) (Euclidean norm of the assembled vector), for every potential and both signs of alpha.
#[test]
fn ground_state_residual_converges_at_order_two() {
    for kind in [
        ElementKind::Mini,
        ElementKind::MiniCondensed,
        ElementKind::TaylorHood,
    ] {
        for potential in Potential::builtins() {
            for alpha in [1.5, -1.5] {
                let mat = material(potential.clone(), alpha);
                let norms: Vec<f64> = [4, 8, 16]
                    .iter()
                    .map(|&nr| {
                        ground_residual_norm(&problem(
                            AnnulusMesh::new(&tube(), nr),
                            kind,
                            &mat,
                            &[BoundaryTag::Outer],
                        ))
                    })
                    .collect();
                let rates: Vec<f64> = norms.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
                eprintln!(
                    "{kind:?} {potential} alpha = {alpha}: |R| = {norms:?}, rates {rates:.2?}"
                );
                assert!(
                    norms[2] < norms[0] / 10.0,
                    "{kind:?} {potential} {alpha}: residual does not shrink: {norms:?}"
                );
                assert!(
                    rates[1] > 1.8,
                    "{kind:?} {potential} {alpha}: rate {rates:?} below 2"
                );
            }
        }
    }
}

/// A deterministic pseudo-random state of size `scale`, zero on constrained dofs.
fn state(p: &Problem, scale: f64) -> Vec<f64> {
    let mut s: u64 = 0x9E3779B97F4A7C15;
    let mut x: Vec<f64> = (0..p.num_dofs())
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            scale * ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        })
        .collect();
    for d in p.constrained_dofs() {
        x[d] = 0.0;
    }
    x
}

fn dense_tangent(p: &Problem, x: &[f64]) -> DMatrix<f64> {
    let mut k = DMatrix::zeros(p.num_dofs(), p.num_dofs());
    p.tangent(x, None, &mut k).unwrap();
    k
}

fn residual(p: &Problem, x: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; p.num_dofs()];
    p.residual(x, None, &mut r).unwrap();
    r
}

/// Central differences of the residual against the assembled tangent at a non-trivial state,
/// and the tangent's symmetry, for both elements, full annulus and periodic / mirror sectors.
#[test]
fn tangent_matches_finite_differences_and_is_symmetric() {
    let t = tube();
    let cases = [
        (
            ElementKind::Mini,
            AnnulusMesh::new(&t, 3).ntheta(10),
            "annulus",
        ),
        (
            ElementKind::MiniCondensed,
            AnnulusMesh::new(&t, 3).ntheta(10),
            "annulus",
        ),
        (
            ElementKind::MiniCondensed,
            AnnulusMesh::new(&t, 3)
                .ntheta(4)
                .sector(Sector::new(4, CutCondition::Periodic).unwrap()),
            "periodic sector",
        ),
        (
            ElementKind::TaylorHood,
            AnnulusMesh::new(&t, 2).ntheta(8),
            "annulus",
        ),
        (
            ElementKind::Mini,
            AnnulusMesh::new(&t, 3)
                .ntheta(4)
                .diagonals(Diagonals::Crossed)
                .sector(Sector::new(4, CutCondition::Periodic).unwrap()),
            "periodic sector",
        ),
        (
            ElementKind::TaylorHood,
            AnnulusMesh::new(&t, 2)
                .ntheta(4)
                .sector(Sector::new(4, CutCondition::Periodic).unwrap()),
            "periodic sector",
        ),
        (
            ElementKind::Mini,
            AnnulusMesh::new(&t, 3)
                .ntheta(4)
                .sector(Sector::new(3, CutCondition::Mirror).unwrap()),
            "mirror sector",
        ),
        (
            ElementKind::TaylorHood,
            AnnulusMesh::new(&t, 2)
                .ntheta(4)
                .sector(Sector::new(3, CutCondition::Mirror).unwrap()),
            "mirror sector",
        ),
    ];
    for (kind, mesh, name) in cases {
        let mat = material(Potential::Logarithmic, 2.0);
        let p = problem(mesh, kind, &mat, &[BoundaryTag::Outer]);
        let x = state(&p, 0.2);
        let k = dense_tangent(&p, &x);
        let n = p.num_dofs();
        let asym = (&k - k.transpose()).amax() / k.amax();
        assert!(
            asym < 1e-14,
            "{kind:?} {name}: tangent not symmetric ({asym:e})"
        );
        let h = 1e-6;
        let mut fd = DMatrix::zeros(n, n);
        let mut xp = x.clone();
        for j in 0..n {
            xp[j] = x[j] + h;
            let rp = residual(&p, &xp);
            xp[j] = x[j] - h;
            let rm = residual(&p, &xp);
            xp[j] = x[j];
            for i in 0..n {
                fd[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        // Symmetric elimination: constrained rows and columns are dropped, 1 on the diagonal.
        for d in p.constrained_dofs() {
            fd.row_mut(d).fill(0.0);
            fd.column_mut(d).fill(0.0);
            fd[(d, d)] = p.dirichlet_diagonal;
        }
        let err = (&fd - &k).amax() / k.amax();
        eprintln!("{kind:?} {name}: {n} dofs, |K - FD|/|K| = {err:.2e}, asymmetry {asym:.1e}");
        assert!(
            err < 1e-7,
            "{kind:?} {name}: tangent differs from FD by {err:e}"
        );
    }
}

/// The residual is the gradient of the Lagrangian (central differences of `energy`).
#[test]
fn residual_is_gradient_of_lagrangian() {
    let t = tube();
    for kind in [
        ElementKind::Mini,
        ElementKind::MiniCondensed,
        ElementKind::TaylorHood,
    ] {
        let mat = material(Potential::Exponential, -1.0);
        let p = problem(AnnulusMesh::new(&t, 2).ntheta(8), kind, &mat, &[]);
        let x = state(&p, 0.2);
        let r = residual(&p, &x);
        let h = 1e-5;
        let mut worst: f64 = 0.0;
        let mut xp = x.clone();
        for j in 0..p.num_dofs() {
            xp[j] = x[j] + h;
            let ep = p.energy(&xp).unwrap().lagrangian;
            xp[j] = x[j] - h;
            let em = p.energy(&xp).unwrap().lagrangian;
            xp[j] = x[j];
            worst = worst.max(((ep - em) / (2.0 * h) - r[j]).abs());
        }
        let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        eprintln!("{kind:?}: |dPi/dx - R| / |R| = {:.2e}", worst / scale);
        assert!(
            worst < 1e-7 * scale,
            "{kind:?}: residual is not dPi/dx ({worst:e})"
        );
    }
}

/// Exact E_theo = ∫ W(I) dA = ∫ 2 pi R (1/2 (d_rr + d_tt) - mu) dR, against the FE value.
#[test]
fn e_theo_converges_to_the_exact_integral() {
    let t = tube();
    for potential in Potential::builtins() {
        let mat = material(potential.clone(), 2.0);
        // Gauss–Legendre-free reference: composite Simpson with many panels.
        let n = 20000;
        let h = t.thickness() / n as f64;
        let f = |r: f64| {
            let s =
                restube::model::LocalStress::from_potential(potential.eval(&t, 2.0, r), r, t.mu);
            2.0 * std::f64::consts::PI * r * (0.5 * (s.d_rr + s.d_tt) - t.mu)
        };
        let exact: f64 = (0..n)
            .map(|i| {
                let a = t.r_inner + i as f64 * h;
                h / 6.0 * (f(a) + 4.0 * f(a + h / 2.0) + f(a + h))
            })
            .sum();
        let errs: Vec<f64> = [8, 16]
            .iter()
            .map(|&nr| {
                (problem(AnnulusMesh::new(&t, nr), ElementKind::Mini, &mat, &[]).e_theo() - exact)
                    .abs()
            })
            .collect();
        eprintln!("{potential}: E_theo exact {exact:.6e}, errors {errs:?}");
        assert!(
            errs[1] < errs[0] / 3.0 && errs[1] < 1e-2 * exact.abs().max(1e-3),
            "{potential}: {errs:?} vs {exact}"
        );
    }
}

/// The condensed Mini element is the exact Schur complement of the full one: at the same P1 state
/// (the full state carrying the stationary bubbles) the P1 residual rows agree, the condensed
/// tangent equals K_cc - K_cb K_bb^-1 K_bc of the global full tangent, and both have the same
/// number of negative eigenvalues.
#[test]
fn condensed_mini_is_the_exact_schur_complement() {
    use restube::fem::mini::{expand, MiniMoments};
    use restube::fem::simplex::CellGeometry;
    let t = tube();
    let mat = material(Potential::Parabolic, 2.0);
    let mesh = AnnulusMesh::new(&t, 2).ntheta(8);
    let (pc, pf) = (
        problem(
            mesh.clone(),
            ElementKind::MiniCondensed,
            &mat,
            &[BoundaryTag::Outer],
        ),
        problem(mesh, ElementKind::Mini, &mat, &[BoundaryTag::Outer]),
    );
    let xc = state(&pc, 0.3);
    // the same P1 values in the full numbering, plus the stationary bubbles
    let mut xf = vec![0.0; pf.num_dofs()];
    for c in 0..pc.mesh.num_cells() {
        let (dc, df) = (pc.dofs.cell(c), pf.dofs.cell(c));
        let uc: [f64; 9] = std::array::from_fn(|i| xc[dc[i]]);
        let pts = pc.mesh.cell_points(c);
        let geo = CellGeometry::new(&pts);
        let ue = expand(&geo, &MiniMoments::new(&pts, &geo, &mat), &uc);
        for i in 0..11 {
            xf[df[i]] = ue[i];
        }
    }
    let map: Vec<usize> = {
        let mut m = vec![usize::MAX; pc.num_dofs()];
        for c in 0..pc.mesh.num_cells() {
            for i in 0..9 {
                m[pc.dofs.cell(c)[i]] = pf.dofs.cell(c)[if i < 6 { i } else { i + 2 }];
            }
        }
        m
    };
    let (rc, rf) = (residual(&pc, &xc), residual(&pf, &xf));
    let scale = rf.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for (i, &j) in map.iter().enumerate() {
        assert!(
            (rc[i] - rf[j]).abs() < 1e-13 * scale,
            "residual row {i}: {} vs {}",
            rc[i],
            rf[j]
        );
    }
    let bubbles: Vec<usize> = pf
        .dofs
        .bubble_dof
        .iter()
        .flat_map(|&d| [d, d + 1])
        .collect();
    for &b in &bubbles {
        assert!(
            rf[b].abs() < 1e-13 * scale,
            "bubble residual {} not stationary",
            rf[b]
        );
    }
    let (kc, kf) = (dense_tangent(&pc, &xc), dense_tangent(&pf, &xf));
    let kcb = DMatrix::from_fn(map.len(), bubbles.len(), |i, j| kf[(map[i], bubbles[j])]);
    let kbb = DMatrix::from_fn(bubbles.len(), bubbles.len(), |i, j| {
        kf[(bubbles[i], bubbles[j])]
    });
    let kcc = DMatrix::from_fn(map.len(), map.len(), |i, j| kf[(map[i], map[j])]);
    let schur = &kcc - &kcb * kbb.clone().try_inverse().unwrap() * kcb.transpose();
    let err = (&schur - &kc).amax() / kc.amax();
    assert!(
        err < 1e-12,
        "condensed tangent differs from the Schur complement by {err:e}"
    );
    let negatives = |m: &DMatrix<f64>| {
        m.clone()
            .symmetric_eigen()
            .eigenvalues
            .iter()
            .filter(|&&l| l < 0.0)
            .count()
    };
    assert!(kbb
        .clone()
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .all(|&l| l > 0.0));
    assert_eq!(negatives(&kc), negatives(&kf));
    assert_eq!(pf.num_dofs() - pc.num_dofs(), 2 * pc.mesh.num_cells());
}

/// Nonlinear patch test: a homogeneous, isochoric finite deformation F with a constant pressure
/// is an exact equilibrium of the stress-free solid when every face is clamped at its values:
/// P = F - p cof F is constant, so every free residual row vanishes (and the bubble is zero).
#[test]
fn homogeneous_finite_deformation_passes_the_patch_test() {
    use restube::fem::Uniform;
    let t = tube();
    let f = [[1.3, 0.4], [0.1, (1.0 + 0.4 * 0.1) / 1.3]]; // det F = 1
    let p0 = 1.7; // q = p0 - 2 Psi1 = p0 - 1
    for kind in [
        ElementKind::Mini,
        ElementKind::MiniCondensed,
        ElementKind::TaylorHood,
    ] {
        let p = problem(
            AnnulusMesh::new(&t, 3).ntheta(12),
            kind,
            &Uniform::stress_free(1.0),
            &[BoundaryTag::Inner, BoundaryTag::Outer],
        );
        let x = p.interpolate(
            |x| {
                [
                    (f[0][0] - 1.0) * x[0] + f[0][1] * x[1],
                    f[1][0] * x[0] + (f[1][1] - 1.0) * x[1],
                ]
            },
            |_| p0 - 1.0,
        );
        let r = residual(&p, &x);
        let worst = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(
            worst < 1e-13,
            "{kind:?}: residual {worst:e} at an exact homogeneous equilibrium"
        );
        // and the mesh sees a non-trivial state: unclamped, the boundary rows carry the traction
        let free = problem(
            AnnulusMesh::new(&t, 3).ntheta(12),
            kind,
            &Uniform::stress_free(1.0),
            &[],
        );
        let xf = free.interpolate(
            |x| {
                [
                    (f[0][0] - 1.0) * x[0] + f[0][1] * x[1],
                    f[1][0] * x[0] + (f[1][1] - 1.0) * x[1],
                ]
            },
            |_| p0 - 1.0,
        );
        assert!(residual(&free, &xf).iter().any(|v| v.abs() > 1e-3));
    }
}

/// Objectivity: a finite rigid rotation of the ground state leaves the energy at E_theo and only
/// rotates the residual (its norm is the ground-state residual's), since W(QF) = W(F).
#[test]
fn rigid_rotation_is_objective() {
    let t = tube();
    let mat = material(Potential::Parabolic, 2.0);
    let angle: f64 = 0.7;
    let (s, c) = angle.sin_cos();
    for kind in [ElementKind::Mini, ElementKind::TaylorHood] {
        let p = problem(AnnulusMesh::new(&t, 3).ntheta(12), kind, &mat, &[]);
        let x = p.interpolate(
            |x| [(c - 1.0) * x[0] - s * x[1], s * x[0] + (c - 1.0) * x[1]],
            |_| 0.0,
        );
        let e = p.energy(&x).unwrap();
        assert!(
            (e.strain - p.e_theo()).abs() < 1e-12 * p.e_theo().abs(),
            "{kind:?}: {} vs {}",
            e.strain,
            p.e_theo()
        );
        assert!((e.lagrangian - p.e_theo()).abs() < 1e-12 * p.e_theo().abs());
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let (r, r0) = (residual(&p, &x), residual(&p, &vec![0.0; p.num_dofs()]));
        assert!(
            (norm(&r) - norm(&r0)).abs() < 1e-10 * norm(&r0),
            "{kind:?}: |R| {} vs {}",
            norm(&r),
            norm(&r0)
        );
    }
}
