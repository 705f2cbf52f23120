//! Assembly throughput (cells/s) of the residual and the tangent into a CSR target, for the Mini
//! (full and bubble-condensed) and Taylor–Hood elements on structured annulus meshes of about 1e4 and 1e5 cells.
//!
//! Goal (issue 4): the Mini Jacobian at >= 9e5 cells/s on one core (5x legacy FEniCS).
//! Run: `cargo bench --bench assembly`; criterion prints the throughput as elements/s.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use restube::fem::{CsrMatrix, ElementKind, MatrixTarget, Problem, ResidualStress};
use restube::mesh::{AnnulusMesh, BoundaryTag, Partition};
use restube::model::{Potential, Tube};

fn setup(kind: ElementKind, nr: usize) -> (Problem, Vec<f64>) {
    let tube = Tube::with_ratio(2.0).unwrap();
    let mesh = AnnulusMesh::new(&tube, nr).build().unwrap();
    let part = Partition::serial(&mesh);
    let mat = ResidualStress {
        tube,
        potential: Potential::Parabolic,
        alpha: 2.0,
    };
    let p = Problem::new(mesh, kind, &mat, part, &[BoundaryTag::Outer]).unwrap();
    let mut x: Vec<f64> = (0..p.num_dofs())
        .map(|i| 1e-3 * ((i * 37 % 101) as f64 / 101.0 - 0.5))
        .collect();
    for d in p.constrained_dofs() {
        x[d] = 0.0;
    }
    (p, x)
}

/// A target that only looks at the values: times the element kernels without the CSR insertion.
struct Sink(f64);

impl MatrixTarget for Sink {
    fn add_matrix(&mut self, _rows: &[usize], _cols: &[usize], values: &[f64]) {
        self.0 += black_box(values)[0];
    }
}

fn assembly(c: &mut Criterion) {
    let mut group = c.benchmark_group("assembly");
    group
        .sample_size(10)
        .measurement_time(std::time::Duration::from_secs(3))
        .warm_up_time(std::time::Duration::from_secs(1));
    // nr = 23 -> 10 028 cells, nr = 73 -> 100 448 cells (square cells at the mid radius)
    for (nr, label) in [(23, "1e4"), (73, "1e5")] {
        for kind in [
            ElementKind::Mini,
            ElementKind::MiniCondensed,
            ElementKind::TaylorHood,
        ] {
            let (p, x) = setup(kind, nr);
            let cells = p.mesh.num_cells() as u64;
            group.throughput(Throughput::Elements(cells));
            let mut k = CsrMatrix::zeros(p.pattern());
            group.bench_with_input(
                BenchmarkId::new(format!("{kind:?}/tangent"), label),
                &x,
                |b, x| {
                    b.iter(|| {
                        k.values.iter_mut().for_each(|v| *v = 0.0);
                        p.tangent(x, None, &mut k).unwrap();
                    })
                },
            );
            if nr == 73 {
                let mut sink = Sink(0.0);
                group.bench_with_input(
                    BenchmarkId::new(format!("{kind:?}/tangent-kernel-only"), label),
                    &x,
                    |b, x| b.iter(|| p.tangent(x, None, &mut sink).unwrap()),
                );
            }
            let mut r = vec![0.0; p.num_dofs()];
            group.bench_with_input(
                BenchmarkId::new(format!("{kind:?}/residual"), label),
                &x,
                |b, x| {
                    b.iter(|| {
                        r.iter_mut().for_each(|v| *v = 0.0);
                        p.residual(x, None, &mut r).unwrap();
                    })
                },
            );
        }
    }
    group.finish();
}

criterion_group!(benches, assembly);
criterion_main!(benches);
