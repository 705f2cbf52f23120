use restube::fem::{CsrMatrix, ElementKind, Problem, ResidualStress};
use restube::mesh::{AnnulusMesh, BoundaryTag, Partition};
use restube::model::{Potential, Tube};
use std::time::Instant;
fn main() {
    let tube = Tube::with_ratio(2.0).unwrap();
    for kind in [ElementKind::Mini, ElementKind::MiniCondensed, ElementKind::TaylorHood] {
        let mesh = AnnulusMesh::new(&tube, 89).build().unwrap();
        let part = Partition::serial(&mesh);
        let mat = ResidualStress { tube, potential: Potential::Parabolic, alpha: 2.0 };
        let t0 = Instant::now();
        let p = Problem::new(mesh, kind, &mat, part, &[BoundaryTag::Outer]).unwrap();
        let setup = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let pat = p.pattern();
        let tpat = t0.elapsed().as_secs_f64();
        let x = vec![1e-3; p.num_dofs()];
        let mut k = CsrMatrix::zeros(pat);
        let n = p.mesh.num_cells() as f64;
        let t0 = Instant::now();
        for _ in 0..5 { p.tangent(&x, None, &mut k).unwrap(); }
        let tk = t0.elapsed().as_secs_f64() / 5.0;
        let mut r = vec![0.0; p.num_dofs()];
        let t0 = Instant::now();
        for _ in 0..5 { p.residual(&x, None, &mut r).unwrap(); }
        let tr = t0.elapsed().as_secs_f64() / 5.0;
        println!("{kind:?}: {} cells, {} dofs; setup {setup:.3}s pattern {tpat:.3}s; tangent {:.3e} cells/s; residual {:.3e} cells/s", n, p.num_dofs(), n / tk, n / tr);
    }
}
