//! Assembly across mesh sources and partitions, sectors against the full annulus, the mass
//! matrix and the face diagnostics.

use restube::fem::{
    fourier_amplitudes, CsrMatrix, ElementKind, GhostedValues, MaterialField, Problem,
    ResidualStress,
};
use restube::mesh::gmsh::{parse_msh, read_msh, to_msh_string};
use restube::mesh::{AnnulusMesh, BoundaryTag, CutCondition, Diagonals, Mesh, Partition, Sector};
use restube::model::{Potential, Tube};
use std::f64::consts::PI;
use std::path::Path;

fn tube() -> Tube {
    Tube::with_ratio(2.0).unwrap()
}

fn material(alpha: f64) -> ResidualStress {
    ResidualStress {
        tube: tube(),
        potential: Potential::Parabolic,
        alpha,
    }
}

fn problem(mesh: Mesh, kind: ElementKind, mat: &dyn MaterialField, part: Partition) -> Problem {
    Problem::new(mesh, kind, mat, part, &[BoundaryTag::Outer]).unwrap()
}

/// A smooth state that vanishes on the outer face:
/// u = eps (R - Ro) (cos(m Th) e_R + 1/2 sin(m Th) e_Th), q = eps R cos(m Th).
#[allow(clippy::type_complexity)]
fn mode(m: f64, eps: f64) -> (impl Fn([f64; 2]) -> [f64; 2], impl Fn([f64; 2]) -> f64) {
    let ro = tube().r_outer;
    let u = move |x: [f64; 2]| {
        let (r, th) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
        let (ur, ut) = (
            eps * (r - ro) * (m * th).cos(),
            0.5 * eps * (r - ro) * (m * th).sin(),
        );
        let (c, s) = (th.cos(), th.sin());
        [ur * c - ut * s, ur * s + ut * c]
    };
    let q = move |x: [f64; 2]| eps * (x[1].atan2(x[0]) * m).cos() * x[0].hypot(x[1]);
    (u, q)
}

fn csr_tangent(p: &Problem, x: &[f64], part: Option<usize>, into: Option<CsrMatrix>) -> CsrMatrix {
    let mut k = into.unwrap_or_else(|| CsrMatrix::zeros(p.pattern()));
    p.tangent(x, part, &mut k).unwrap();
    k
}

#[test]
fn msh_round_trip_assembles_the_same_matrix() {
    let t = tube();
    for kind in [ElementKind::Mini, ElementKind::TaylorHood] {
        let m = AnnulusMesh::new(&t, 3)
            .diagonals(Diagonals::Crossed)
            .build()
            .unwrap();
        let back = parse_msh(to_msh_string(&m).as_bytes()).unwrap();
        let (pa, pb) = (
            problem(m.clone(), kind, &material(1.0), Partition::serial(&m)),
            problem(back.clone(), kind, &material(1.0), Partition::serial(&back)),
        );
        let (u, q) = mode(3.0, 0.05);
        let x = pa.interpolate(&u, &q);
        assert_eq!(pa.pattern(), pb.pattern());
        assert_eq!(
            csr_tangent(&pa, &x, None, None).values,
            csr_tangent(&pb, &x, None, None).values,
            "{kind:?}"
        );
    }
}

#[test]
fn gmsh_mesh_gives_the_same_energies_as_the_generated_mesh() {
    let t = tube();
    let mat = material(2.0);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    let mut e_gmsh = Vec::new();
    for name in [
        "annulus_coarse.msh",
        "annulus_medium.msh",
        "annulus_fine.msh",
    ] {
        let m = read_msh(&dir.join(name)).unwrap();
        let p = problem(m.clone(), ElementKind::Mini, &mat, Partition::serial(&m));
        let (u, q) = mode(4.0, 0.05);
        let x = p.interpolate(&u, &q);
        e_gmsh.push((m.num_cells(), p.e_theo(), p.energy(&x).unwrap().strain));
    }
    let g = AnnulusMesh::new(&t, 20).build().unwrap();
    let p = problem(g.clone(), ElementKind::Mini, &mat, Partition::serial(&g));
    let (u, q) = mode(4.0, 0.05);
    let e_gen = (p.e_theo(), p.energy(&p.interpolate(&u, &q)).unwrap().strain);
    eprintln!(
        "gmsh (cells, E_theo, E(mode)): {e_gmsh:?}\ngenerated nr = 20 ({} cells): {e_gen:?}",
        g.num_cells()
    );
    // Differences shrink with refinement (discretisation error, O(h^2)) and are small on the finest.
    let d: Vec<f64> = e_gmsh.iter().map(|e| (e.1 - e_gen.0).abs()).collect();
    assert!(
        d[2] < d[0] / 4.0 && d[2] < 2e-3 * e_gen.0.abs(),
        "E_theo differences {d:?}"
    );
    let d: Vec<f64> = e_gmsh.iter().map(|e| (e.2 - e_gen.1).abs()).collect();
    assert!(
        d[2] < d[0] / 4.0 && d[2] < 2e-3 * e_gen.1.abs(),
        "mode-energy differences {d:?}"
    );
}

#[test]
fn partitioned_assembly_equals_serial() {
    let t = tube();
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    let meshes = [
        AnnulusMesh::new(&t, 4).build().unwrap(),
        read_msh(&dir.join("annulus_coarse.msh")).unwrap(),
    ];
    for (mi, mesh) in meshes.iter().enumerate() {
        for kind in [
            ElementKind::Mini,
            ElementKind::MiniCondensed,
            ElementKind::TaylorHood,
        ] {
            for parts in [2, 3] {
                let partition = if mi == 0 {
                    Partition::angular(mesh, parts).unwrap()
                } else {
                    Partition::bisection(mesh, parts).unwrap()
                };
                let pp = problem(mesh.clone(), kind, &material(-1.5), partition);
                let ps = problem(mesh.clone(), kind, &material(-1.5), Partition::serial(mesh));
                // contiguous ownership, every dof owned once, ghosts outside the own range
                let mut end = 0;
                for p in 0..parts {
                    assert_eq!(pp.dofs.owned[p].start, end);
                    end = pp.dofs.owned[p].end;
                    assert!(pp.dofs.ghosts[p]
                        .iter()
                        .all(|g| !pp.dofs.owned[p].contains(g) && pp.dofs.owner(*g) != p));
                    // an entity belongs to the lowest part using it: part 0 has no ghosts, the others do
                    assert_eq!(pp.dofs.ghosts[p].is_empty(), p == 0, "part {p}");
                }
                assert_eq!(end, pp.num_dofs());
                assert_eq!(pp.num_dofs(), ps.num_dofs());
                // Same state in both numberings: interpolate the same fields.
                let (u, q) = mode(3.0, 0.1);
                let (xp, xs) = (pp.interpolate(&u, &q), ps.interpolate(&u, &q));
                let mut r_sum = vec![0.0; pp.num_dofs()];
                let mut k_sum = CsrMatrix::zeros(pp.pattern());
                let mut e_sum = 0.0;
                for p in 0..parts {
                    // each part sees only its owned and ghost values (NaN elsewhere)
                    let owned = pp.dofs.owned[p].clone();
                    let ghost_values: Vec<f64> = pp.dofs.ghosts[p].iter().map(|&g| xp[g]).collect();
                    let view = GhostedValues {
                        num_dofs: pp.num_dofs(),
                        owned: owned.clone(),
                        owned_values: &xp[owned],
                        ghosts: &pp.dofs.ghosts[p],
                        ghost_values: &ghost_values,
                    };
                    pp.residual(&view, Some(p), &mut r_sum).unwrap();
                    pp.tangent(&view, Some(p), &mut k_sum).unwrap();
                    e_sum += pp.energy_of_part(&view, Some(p)).unwrap().lagrangian;
                }
                assert!(
                    (e_sum - pp.energy(&xp).unwrap().lagrangian).abs() < 1e-12,
                    "{kind:?}: energy over parts"
                );
                let mut r_all = vec![0.0; pp.num_dofs()];
                pp.residual(&xp, None, &mut r_all).unwrap();
                let k_all = csr_tangent(&pp, &xp, None, None);
                let dr = r_sum
                    .iter()
                    .zip(&r_all)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                let dk = k_sum
                    .values
                    .iter()
                    .zip(&k_all.values)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                assert!(
                    dr < 1e-14 && dk < 1e-12,
                    "{kind:?} {parts} parts: residual {dr:e}, matrix {dk:e}"
                );
                // and the serial numbering gives the same residual norm, energy and nnz
                let mut rs = vec![0.0; ps.num_dofs()];
                ps.residual(&xs, None, &mut rs).unwrap();
                let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
                assert!((norm(&rs) - norm(&r_all)).abs() < 1e-12 * norm(&rs));
                assert!(
                    (ps.energy(&xs).unwrap().lagrangian - pp.energy(&xp).unwrap().lagrangian).abs()
                        < 1e-12
                );
                assert_eq!(ps.pattern().nnz(), pp.pattern().nnz());
                let pattern = pp.pattern();
                let (d, o) = pattern.block_counts(pp.dofs.owned[1].clone());
                assert_eq!(
                    d.iter().sum::<usize>() + o.iter().sum::<usize>(),
                    pp.dofs.owned[1]
                        .clone()
                        .map(|r| pattern.row(r).len())
                        .sum::<usize>()
                );
                assert!(
                    o.iter().any(|&n| n > 0),
                    "part 1 couples to dofs it does not own"
                );
            }
        }
    }
}

/// A k-periodic state on the full annulus has k times the energy of the same state on the
/// sector (periodic or mirror cuts), so the identification and frame rotations are right.
#[test]
fn sectors_reproduce_the_full_annulus() {
    let t = tube();
    let k = 4;
    for kind in [
        ElementKind::Mini,
        ElementKind::MiniCondensed,
        ElementKind::TaylorHood,
    ] {
        let full = AnnulusMesh::new(&t, 4).ntheta(4 * k).build().unwrap();
        let pf = problem(full.clone(), kind, &material(1.0), Partition::serial(&full));
        let (u, q) = mode(k as f64, 0.1);
        let xf = pf.interpolate(&u, &q);
        let ef = pf.energy(&xf).unwrap();
        for cut in [CutCondition::Periodic, CutCondition::Mirror] {
            let sec = AnnulusMesh::new(&t, 4)
                .ntheta(4)
                .sector(Sector::new(k, cut).unwrap())
                .build()
                .unwrap();
            let ps = problem(sec.clone(), kind, &material(1.0), Partition::serial(&sec));
            let xs = ps.interpolate(&u, &q);
            let es = ps.energy(&xs).unwrap();
            assert!(
                (ef.lagrangian - k as f64 * es.lagrangian).abs() < 1e-12 * ef.lagrangian.abs(),
                "{kind:?} {cut:?}: {} vs {} x {}",
                ef.lagrangian,
                k,
                es.lagrangian
            );
            assert!((pf.e_theo() - k as f64 * ps.e_theo()).abs() < 1e-12 * pf.e_theo().abs());
            // the mode's state satisfies the constraints (for Taylor–Hood the outer edge midpoints
            // lie inside the circle, where the mode is not zero)
            for d in ps
                .constrained_dofs()
                .into_iter()
                .filter(|_| kind != ElementKind::TaylorHood)
            {
                assert!(
                    xs[d].abs() < 1e-14,
                    "{kind:?} {cut:?}: constrained dof {d} = {}",
                    xs[d]
                );
            }
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_and_integrates_constants() {
    let t = tube();
    for kind in [ElementKind::Mini, ElementKind::TaylorHood] {
        let m = AnnulusMesh::new(&t, 3).build().unwrap();
        let area: f64 = (0..m.num_cells()).map(|c| m.signed_area(c)).sum();
        let p = Problem::new(m.clone(), kind, &material(1.0), Partition::serial(&m), &[]).unwrap();
        let mut mm = CsrMatrix::zeros(p.pattern());
        p.mass(None, 0.0, &mut mm).unwrap();
        let d = mm.to_dense();
        assert!((&d - d.transpose()).amax() < 1e-15);
        // u = (1, 0): nodal values 1 on x-components (bubble 0) ⇒ 1^T M 1 = area.
        let ones = p.interpolate(|_| [1.0, 0.0], |_| 0.0);
        let mx = mm.mul_vec(&ones);
        let total: f64 = ones.iter().zip(&mx).map(|(a, b)| a * b).sum();
        assert!(
            (total - area).abs() < 1e-12 * area,
            "{kind:?}: {total} vs {area}"
        );
        // zero pressure block
        let q = p.interpolate(|_| [0.0, 0.0], |_| 1.0);
        assert!(mm.mul_vec(&q).iter().all(|v| *v == 0.0));
    }
}

#[test]
fn free_face_profile_and_fourier_content_find_the_mode() {
    let t = tube();
    let m = AnnulusMesh::new(&t, 3).ntheta(64).build().unwrap();
    let p = problem(
        m.clone(),
        ElementKind::Mini,
        &material(1.0),
        Partition::serial(&m),
    );
    let (u, q) = mode(6.0, 0.01);
    let x = p.interpolate(&u, &q);
    let prof = p.face_profile(&x, BoundaryTag::Inner).unwrap();
    assert_eq!(prof.theta.len(), 64);
    let amp = fourier_amplitudes(&prof, 12);
    let expected = 0.01 * (t.r_outer - t.r_inner); // |u_R| at the inner face
    let (best, _) = amp
        .iter()
        .enumerate()
        .fold((0, 0.0), |b, (i, &a)| if a > b.1 { (i, a) } else { b });
    eprintln!("amplitudes {amp:?}");
    assert_eq!(best, 6);
    assert!(
        (amp[6] - expected).abs() < 1e-2 * expected,
        "{} vs {expected}",
        amp[6]
    );
    assert!(amp
        .iter()
        .enumerate()
        .all(|(i, &a)| i == 6 || a < 1e-3 * expected));
    // sector: the profile spans the sector and finds the same amplitude
    let s = AnnulusMesh::new(&t, 3)
        .ntheta(16)
        .sector(Sector::new(4, CutCondition::Periodic).unwrap())
        .build()
        .unwrap();
    let ps = problem(
        s.clone(),
        ElementKind::Mini,
        &material(1.0),
        Partition::serial(&s),
    );
    let prof = ps
        .face_profile(
            &ps.interpolate(&mode(8.0, 0.01).0, |_| 0.0),
            BoundaryTag::Inner,
        )
        .unwrap();
    assert!((prof.span - PI / 2.0).abs() < 1e-15 && prof.theta.len() == 17);
    let amp = fourier_amplitudes(&prof, 8);
    assert!((amp[8] - expected).abs() < 2e-2 * expected, "{amp:?}");
}

#[test]
fn tube_problems_check_the_mesh_radii() {
    let mesh = AnnulusMesh::new(&Tube::new(1.0, 2.5, 1.0).unwrap(), 2)
        .build()
        .unwrap();
    let part = Partition::serial(&mesh);
    let err = Problem::for_tube(
        mesh,
        ElementKind::Mini,
        &material(1.0),
        part,
        &[BoundaryTag::Outer],
    )
    .unwrap_err();
    assert!(err.to_string().contains("outer radius is 2"), "{err}");
    let mesh = AnnulusMesh::new(&tube(), 2).build().unwrap();
    let part = Partition::serial(&mesh);
    let err = Problem::for_tube(
        mesh,
        ElementKind::Mini,
        &material(1.0),
        part,
        &[BoundaryTag::CutEnd],
    )
    .unwrap_err();
    assert!(
        err.to_string().contains("cut_end face cannot be clamped"),
        "{err}"
    );
}
