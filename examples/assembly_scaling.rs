//! Distributed assembly benchmark: residual and tangent of the Ro/Ri = 2 annulus (parabolic,
//! alpha = 2, outer face clamped) at a smooth non-zero state, on however many ranks `mpirun`
//! starts (`scripts/bench-assembly` runs 1 and 2 and prints the table).
//!
//! ```text
//! mpirun -n 2 target/release/examples/assembly_scaling [--element mini|condensed|taylor-hood]
//!        [--repeat 3] CELLS...
//! ```
//! Per mesh size, rank 0 prints one markdown row: element, cells, dofs, ranks, residual s,
//! tangent s, tangent cells/s, peak memory MiB. Times are the slowest rank's wall time of one
//! collective assembly (ghost gather, element loop, `VecAssembly`/`MatAssembly`), the best of
//! `--repeat` runs into the same preallocated objects (what a Newton loop pays per iteration);
//! the memory is `VmHWM` summed over the ranks (every rank holds the whole mesh and material
//! cache and its share of PETSc's matrix).
use mpi::collective::CommunicatorCollectives;
use restube::distributed::memory::peak_rss_bytes;
use restube::distributed::Assembler;
use restube::fem::{ElementKind, Problem, ResidualStress};
use restube::mesh::{AnnulusMesh, BoundaryTag, Partition};
use restube::model::{Potential, Tube};
use restube::petsc::Petsc;
use std::time::Instant;

fn main() {
    let mut kind = ElementKind::Mini;
    let mut repeat = 3;
    let mut sizes = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--element" => {
                kind = match args.next().as_deref() {
                    Some("mini") => ElementKind::Mini,
                    Some("condensed") => ElementKind::MiniCondensed,
                    Some("taylor-hood") => ElementKind::TaylorHood,
                    other => panic!("--element mini|condensed|taylor-hood, not {other:?}"),
                }
            }
            "--repeat" => {
                repeat = args
                    .next()
                    .and_then(|n| n.parse().ok())
                    .expect("--repeat N")
            }
            n => sizes.push(
                n.parse::<f64>()
                    .unwrap_or_else(|_| panic!("a cell count, not {n:?}")) as usize,
            ),
        }
    }
    let petsc = Petsc::initialize(&[]).expect("PETSc initialises");
    for cells in sizes {
        run(&petsc, kind, cells, repeat);
    }
}

/// The radial layer count whose default mesh (square cells at mid radius) has about `cells`.
fn layers_for(tube: &Tube, cells: usize) -> usize {
    let count = |nr: usize| 2 * nr * AnnulusMesh::new(tube, nr).resolved_ntheta().unwrap();
    let mut nr = 1;
    while count(nr + 1) <= cells {
        nr += 1;
    }
    if count(nr + 1) - cells < cells.saturating_sub(count(nr)) {
        nr + 1
    } else {
        nr
    }
}

/// The slowest rank's time of `f`, started together.
fn timed(petsc: &Petsc, mut f: impl FnMut()) -> f64 {
    petsc.comm().barrier();
    let t = Instant::now();
    f();
    petsc.max(t.elapsed().as_secs_f64())
}

fn run(petsc: &Petsc, kind: ElementKind, cells: usize, repeat: usize) {
    let tube = Tube::with_ratio(2.0).unwrap();
    let mut problem = None;
    let setup = timed(petsc, || {
        let mesh = AnnulusMesh::new(&tube, layers_for(&tube, cells))
            .build()
            .unwrap();
        let partition = Partition::angular(&mesh, petsc.size() as usize).unwrap();
        let material = ResidualStress {
            tube,
            potential: Potential::Parabolic,
            alpha: 2.0,
        };
        problem = Some(
            Problem::for_tube(mesh, kind, &material, partition, &[BoundaryTag::Outer]).unwrap(),
        );
    });
    let p = problem.expect("built");
    let ro = tube.r_outer;
    let x_all = p.interpolate(
        |x| {
            let (r, th) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
            let ur = 0.05 * (r - ro) * (4.0 * th).cos();
            [ur * th.cos(), ur * th.sin()]
        },
        |x| 0.05 * (4.0 * x[1].atan2(x[0])).cos(),
    );
    let (mut assembler, mut problem) = (None, Some(p));
    let layout = timed(petsc, || {
        assembler = problem.take().map(|p| Assembler::new(petsc, p).unwrap())
    });
    let mut asm = assembler.expect("made");
    let x = asm.vector_from(&x_all).unwrap();
    drop(x_all);
    let mut r = asm.vector().unwrap();
    let mut k = asm.matrix().unwrap();
    let first = timed(petsc, || asm.tangent(&x, &mut k).unwrap());
    let best = |f: &mut dyn FnMut()| {
        (0..repeat)
            .map(|_| timed(petsc, &mut *f))
            .fold(f64::INFINITY, f64::min)
    };
    let residual = best(&mut || asm.residual(&x, &mut r).unwrap());
    let tangent = best(&mut || asm.tangent(&x, &mut k).unwrap());
    let info = k.info().unwrap();
    assert_eq!(info.mallocs, 0, "exact preallocation");
    let mib = petsc.sum(peak_rss_bytes().unwrap_or(0) as f64) / (1024.0 * 1024.0);
    if petsc.rank() == 0 {
        let name = match kind {
            ElementKind::Mini => "Mini",
            ElementKind::MiniCondensed => "Mini (condensed)",
            ElementKind::TaylorHood => "Taylor-Hood",
        };
        println!(
            "| {name} | {} | {} | {} | {residual:.4} | {tangent:.4} | {:.2e} | {mib:.0} | {setup:.2} + {layout:.2} | {first:.4} | {} |",
            asm.problem().mesh.num_cells(),
            asm.problem().num_dofs(),
            petsc.size(),
            asm.problem().mesh.num_cells() as f64 / tangent,
            info.nonzeros_used,
        );
    }
}
