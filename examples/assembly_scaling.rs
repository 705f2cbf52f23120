//! Distributed assembly benchmark: residual and tangent of the Ro/Ri = 2 annulus (parabolic,
//! alpha = 2, outer face clamped) at a smooth non-zero state, on however many ranks `mpirun`
//! starts (`scripts/bench-assembly` runs 1 and 2 and prints the table).
//!
//! ```text
//! mpirun -n 2 target/release/examples/assembly_scaling [--element mini|condensed|taylor-hood]
//!        [--repeat 3] [--whole] CELLS...
//! ```
//! Per mesh size, rank 0 prints one markdown row: element, cells, dofs, ranks, residual s,
//! tangent s, tangent cells/s, peak memory MiB. Times are the slowest rank's wall time of one
//! collective assembly (ghost gather, element loop, `VecAssembly`/`MatAssembly`), the best of
//! `--repeat` runs into the same preallocated objects (what a Newton loop pays per iteration);
//! the memory is `VmHWM`, the largest rank's and the sum over the ranks. By default each rank
//! generates only its piece of the mesh (`AnnulusMesh::build_part`, `Assembler::on_piece`);
//! `--whole` takes the earlier path, every rank building the whole mesh, problem and pattern.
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
    let mut whole = false;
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
            "--whole" => whole = true,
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
        run(&petsc, kind, cells, repeat, whole);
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

/// With `RESTUBE_BENCH_STAGES` set, rank 0 prints its `VmHWM` after each stage to stderr (where
/// the peak comes).
fn stage(petsc: &Petsc, what: &str) {
    if std::env::var_os("RESTUBE_BENCH_STAGES").is_some() && petsc.rank() == 0 {
        let mib = peak_rss_bytes().unwrap_or(0) as f64 / (1024.0 * 1024.0);
        let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
        let rss = status
            .lines()
            .find(|l| l.starts_with("VmRSS:"))
            .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
            .map_or(0.0, |kib| kib / 1024.0);
        eprintln!("stage {what}: VmHWM {mib:.0} MiB, VmRSS {rss:.0} MiB (rank 0)");
    }
}

/// The slowest rank's time of `f`, started together.
fn timed(petsc: &Petsc, mut f: impl FnMut()) -> f64 {
    petsc.comm().barrier();
    let t = Instant::now();
    f();
    petsc.max(t.elapsed().as_secs_f64())
}

fn run(petsc: &Petsc, kind: ElementKind, cells: usize, repeat: usize, whole: bool) {
    let tube = Tube::with_ratio(2.0).unwrap();
    let material = ResidualStress {
        tube,
        potential: Potential::Parabolic,
        alpha: 2.0,
    };
    let ro = tube.r_outer;
    let u = |x: [f64; 2]| {
        let (r, th) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
        let ur = 0.05 * (r - ro) * (4.0 * th).cos();
        [ur * th.cos(), ur * th.sin()]
    };
    let q = |x: [f64; 2]| 0.05 * (4.0 * x[1].atan2(x[0])).cos();
    let generator = AnnulusMesh::new(&tube, layers_for(&tube, cells));
    let (size, rank) = (petsc.size() as usize, petsc.rank() as usize);
    let mut made = None;
    let (setup, layout);
    if whole {
        setup = timed(petsc, || {
            let mesh = generator.build().unwrap();
            let partition = Partition::angular(&mesh, size).unwrap();
            made = Some(
                Problem::for_tube(mesh, kind, &material, partition, &[BoundaryTag::Outer]).unwrap(),
            );
        });
        let p = made.take().expect("built");
        let x_all = p.interpolate(u, q);
        let mut problem = Some(p);
        let mut assembler = None;
        layout = timed(petsc, || {
            assembler = problem.take().map(|p| Assembler::new(petsc, p).unwrap())
        });
        let asm = assembler.expect("made");
        let x = asm.vector_from(&x_all).unwrap();
        drop(x_all);
        measure(petsc, kind, asm, x, repeat, setup, layout);
    } else {
        let mut ids = None;
        setup = timed(petsc, || {
            let piece = generator.build_part(size, rank).unwrap();
            ids = Some(piece.ids.clone());
            let frames = piece.frames().unwrap();
            made = Some(
                Problem::on_piece(
                    piece.mesh,
                    frames,
                    kind,
                    &material,
                    piece.partition,
                    &[BoundaryTag::Outer],
                    Some(&tube),
                )
                .unwrap(),
            );
        });
        stage(petsc, "problem on the piece");
        let (mut problem, ids) = (made.take(), ids.expect("built"));
        let mut assembler = None;
        layout = timed(petsc, || {
            assembler = problem
                .take()
                .map(|p| Assembler::on_piece(petsc, p, &ids).unwrap())
        });
        stage(petsc, "assembler");
        let asm = assembler.expect("made");
        let x_local = asm.problem().interpolate(u, q);
        let x = asm.vector_from_local(&x_local).unwrap();
        drop(x_local);
        measure(petsc, kind, asm, x, repeat, setup, layout);
    }
}

/// Times the residual and tangent, prints the row.
fn measure(
    petsc: &Petsc,
    kind: ElementKind,
    mut asm: Assembler,
    x: restube::petsc::Vector,
    repeat: usize,
    setup: f64,
    layout: f64,
) {
    let mut r = asm.vector().unwrap();
    stage(petsc, "state and residual vectors");
    let mut k = asm.matrix().unwrap();
    stage(petsc, "matrix");
    let first = timed(petsc, || asm.tangent(&x, &mut k).unwrap());
    stage(petsc, "first tangent");
    let best = |f: &mut dyn FnMut()| {
        (0..repeat)
            .map(|_| timed(petsc, &mut *f))
            .fold(f64::INFINITY, f64::min)
    };
    let residual = best(&mut || asm.residual(&x, &mut r).unwrap());
    let tangent = best(&mut || asm.tangent(&x, &mut k).unwrap());
    let info = k.info().unwrap();
    assert_eq!(info.mallocs, 0, "exact preallocation");
    let mine = peak_rss_bytes().unwrap_or(0) as f64 / (1024.0 * 1024.0);
    let (mib, max_mib) = (petsc.sum(mine), petsc.max(mine));
    let cells = petsc.sum(asm.problem().partition.cells_of(asm.part()).len() as f64) as usize;
    if petsc.rank() == 0 {
        let name = match kind {
            ElementKind::Mini => "Mini",
            ElementKind::MiniCondensed => "Mini (condensed)",
            ElementKind::TaylorHood => "Taylor-Hood",
        };
        println!(
            "| {name} | {cells} | {} | {} | {residual:.4} | {tangent:.4} | {:.2e} | {max_mib:.0} | {mib:.0} | {:.0} | {setup:.2} + {layout:.2} | {first:.4} | {} |",
            asm.num_global_dofs(),
            petsc.size(),
            cells as f64 / tangent,
            max_mib * 1024.0 * 1024.0 / cells as f64,
            info.nonzeros_used,
        );
    }
}
