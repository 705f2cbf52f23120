//! Distributed assembly (`restube::distributed`) on 1 and 2 MPI ranks against the serial CSR
//! assembly of `fem`.
//!
//! Each test re-runs this test binary under `timeout mpirun -n N` (N = 1, 2) with
//! `RESTUBE_DIST_CHILD` set; every rank assembles the residual and the tangent of its part at a
//! non-trivial state (a smooth interpolated displacement and pressure plus bubble values,
//! parabolic alpha = 2, outer face clamped) and writes its owned rows to a JSON file. The parent
//! (no MPI) checks, to 1e-12 relative:
//! - N ranks == the serial CSR assembly of the same N-part numbering (residual, tangent, mass;
//!   the tangent also by element-wise `MatSetValues` through `targets::MatrixBlocks`);
//! - 2 ranks == 1 rank, through the map between the two dof numberings (same nodes, edges, cells);
//! - no PETSc malloc during assembly (`MatGetInfo`), allocated == used nonzeros == the pattern's,
//!   an entry outside the pattern, a matrix of another pattern and a partition with the wrong
//!   number of parts are errors, and `-malloc_dump` reports no leak.
use restube::distributed::targets::MatrixBlocks;
use restube::distributed::Assembler;
use restube::fem::{CsrMatrix, ElementKind, Problem, ResidualStress};
use restube::mesh::gmsh::read_msh;
use restube::mesh::{AnnulusMesh, BoundaryTag, Mesh, Partition};
use restube::model::{Potential, Tube};
use restube::petsc::Petsc;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

const CHILD: &str = "RESTUBE_DIST_CHILD";
const RESULTS: &str = "RESTUBE_DIST_RESULTS";

// ---------------------------------------------------------------------------------------------
// The problems (the same in the children and the parent)

#[derive(Clone, Copy)]
enum Source {
    /// Generated annulus, angular partition.
    Annulus,
    /// `meshes/annulus_coarse.msh`, recursive bisection.
    Gmsh,
}

fn mesh(source: Source) -> Mesh {
    match source {
        Source::Annulus => AnnulusMesh::new(&Tube::with_ratio(2.0).unwrap(), 5)
            .build()
            .unwrap(),
        Source::Gmsh => {
            read_msh(&Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/annulus_coarse.msh"))
                .unwrap()
        }
    }
}

fn problem(source: Source, kind: ElementKind, parts: usize) -> Problem {
    let m = mesh(source);
    let partition = match source {
        Source::Annulus => Partition::angular(&m, parts).unwrap(),
        Source::Gmsh => Partition::bisection(&m, parts).unwrap(),
    };
    let material = ResidualStress {
        tube: Tube::with_ratio(2.0).unwrap(),
        potential: Potential::Parabolic,
        alpha: 2.0,
    };
    Problem::for_tube(m, kind, &material, partition, &[BoundaryTag::Outer]).unwrap()
}

/// A smooth state vanishing on the outer face (Ro = 2), plus bubble values from the centroids:
/// u = eps (R - Ro) (cos 3Th e_R + 1/2 sin 3Th e_Th), q = eps R cos 3Th.
fn state(p: &Problem) -> Vec<f64> {
    let (eps, ro) = (0.08, 2.0);
    let u = |x: [f64; 2]| {
        let (r, th) = (x[0].hypot(x[1]), x[1].atan2(x[0]));
        let (ur, ut) = (
            eps * (r - ro) * (3.0 * th).cos(),
            0.5 * eps * (r - ro) * (3.0 * th).sin(),
        );
        [ur * th.cos() - ut * th.sin(), ur * th.sin() + ut * th.cos()]
    };
    let q = |x: [f64; 2]| eps * x[0].hypot(x[1]) * (3.0 * x[1].atan2(x[0])).cos();
    let mut x = p.interpolate(u, q);
    if p.kind() == ElementKind::Mini {
        for c in 0..p.mesh.num_cells() {
            let pts = p.mesh.cell_points(c);
            let (cx, cy) = (
                (pts[0][0] + pts[1][0] + pts[2][0]) / 3.0,
                (pts[0][1] + pts[1][1] + pts[2][1]) / 3.0,
            );
            let b = p.dofs.bubble_dof[c];
            x[b] = 0.01 * (2.0 * cx).sin();
            x[b + 1] = 0.01 * (3.0 * cy).cos();
        }
    }
    x
}

/// `map[d]` = the number in `to` of dof `d` of `from` (same mesh and element, other partition).
fn dof_map(from: &Problem, to: &Problem) -> Vec<usize> {
    let mut map = vec![usize::MAX; from.num_dofs()];
    let mut link = |a: &[usize], b: &[usize], n: usize| {
        for (&x, &y) in a.iter().zip(b) {
            for k in 0..n {
                map[x + k] = y + k;
            }
        }
    };
    link(&from.dofs.node_dof, &to.dofs.node_dof, 3);
    link(&from.dofs.edge_dof, &to.dofs.edge_dof, 2);
    link(&from.dofs.bubble_dof, &to.dofs.bubble_dof, 2);
    assert!(map.iter().all(|&d| d < to.num_dofs()), "every dof mapped");
    map
}

// ---------------------------------------------------------------------------------------------
// The MPI child

/// Each rank: assemble at the state, report owned residual entries, owned matrix rows, storage
/// statistics, and that an entry outside the preallocation and a wrong part count are refused.
fn child_body(petsc: &Petsc, source: Source, kind: ElementKind) -> Value {
    let p = problem(source, kind, petsc.size() as usize);
    let x_all = state(&p);
    let mut asm = Assembler::new(petsc, p.clone()).unwrap();
    let x = asm.vector_from(&x_all).unwrap();
    let mut r = asm.vector().unwrap();
    let mut k = asm.matrix().unwrap();
    asm.residual(&x, &mut r).unwrap();
    asm.tangent(&x, &mut k).unwrap();
    // A second assembly into the same objects gives the same values (zeroed first).
    asm.residual(&x, &mut r).unwrap();
    asm.tangent(&x, &mut k).unwrap();
    let info = k.info().unwrap();
    // The same tangent by element-wise MatSetValues (fem's target on the PETSc matrix).
    let mut by_element = asm.matrix().unwrap();
    p.tangent(
        &restube::fem::GhostedValues {
            num_dofs: p.num_dofs(),
            owned: asm.owned(),
            owned_values: &x_all[asm.owned()],
            ghosts: &p.dofs.ghosts[asm.part()],
            ghost_values: &p.dofs.ghosts[asm.part()]
                .iter()
                .map(|&g| x_all[g])
                .collect::<Vec<_>>(),
        },
        Some(asm.part()),
        &mut MatrixBlocks(&mut by_element),
    )
    .unwrap();
    by_element.assemble().unwrap();
    let mut mass = asm.matrix().unwrap();
    asm.mass(0.0, &mut mass).unwrap();
    let owned = asm.owned();
    let residual = r.local_values().unwrap();
    let rows_of = |m: &restube::petsc::Matrix| -> Vec<Value> {
        owned
            .clone()
            .map(|row| {
                let (c, v) = m.row(row).unwrap();
                json!([c, v])
            })
            .collect()
    };
    let (rows, element_rows, mass_rows) = (rows_of(&k), rows_of(&by_element), rows_of(&mass));
    drop((by_element, mass));

    // After assembly the pattern is exact: an entry outside it is an error on every rank (with
    // MAT_NEW_NONZERO_ALLOCATION_ERR), not a silent malloc.
    let pattern = p.pattern();
    let row = owned.start;
    let col = owned
        .clone()
        .chain(0..p.num_dofs())
        .find(|c| !pattern.row(row).contains(c))
        .unwrap();
    k.add_block(&[row], &[col], &[1.0]);
    let outside = k.assemble().is_err();

    // A matrix with another pattern (here: no entries) is refused, not written past its rows.
    let n = owned.len();
    let mut foreign = restube::petsc::Matrix::new(petsc, n, n, &vec![1; n], &vec![0; n]).unwrap();
    foreign.assemble().unwrap();
    let foreign_refused = asm.tangent(&x, &mut foreign).is_err();
    drop(foreign);

    // A problem with the wrong number of parts is refused (on 2 ranks: a 1-part problem).
    let wrong = problem(source, kind, if petsc.size() == 1 { 2 } else { 1 });
    let wrong_parts = Assembler::new(petsc, wrong).err().map(|e| e.to_string());
    drop((asm, x, r, k));
    json!({
        "owned": [owned.start, owned.end],
        "residual": residual,
        "rows": rows,
        "element_rows": element_rows,
        "mass_rows": mass_rows,
        "mallocs": info.mallocs,
        "nz_allocated": info.nonzeros_allocated,
        "nz_used": info.nonzeros_used,
        "outside_refused": outside,
        "foreign_refused": foreign_refused,
        "wrong_parts": wrong_parts,
    })
}

/// In a child: run the case on this rank, write its JSON, return true. In the parent: false.
fn child(source: Source, kind: ElementKind) -> bool {
    if std::env::var_os(CHILD).is_none() {
        return false;
    }
    let options: Vec<String> = ["-malloc_debug", "-malloc_dump"].map(String::from).to_vec();
    let petsc = Petsc::initialize(&options).expect("PETSc initialises");
    let result = child_body(&petsc, source, kind);
    let dir = PathBuf::from(std::env::var(RESULTS).expect("results directory"));
    std::fs::write(dir.join(petsc.rank().to_string()), result.to_string()).expect("result written");
    true
}

// ---------------------------------------------------------------------------------------------
// The parent

/// The children's results directory, removed when the run is over (also when it failed).
struct ResultsDir(PathBuf);

impl Drop for ResultsDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The whole residual and matrix (as dense rows of (column, value)) the ranks assembled.
struct Assembled {
    residual: Vec<f64>,
    rows: Vec<Vec<(usize, f64)>>,
    /// The same tangent by element-wise `MatSetValues`.
    element_rows: Vec<Vec<(usize, f64)>>,
    /// The mass matrix (0 on constrained rows).
    mass_rows: Vec<Vec<(usize, f64)>>,
}

/// Runs `test` of this binary on `ranks` ranks; checks exit, hang and leaks, and returns each
/// rank's JSON result, in rank order.
fn run_children(test: &str, ranks: usize) -> Vec<Value> {
    let dir = ResultsDir(std::env::temp_dir().join(format!(
        "restube-dist-{}-{test}-{ranks}",
        std::process::id()
    )));
    std::fs::create_dir_all(&dir.0).expect("results directory");
    let out = Command::new("timeout")
        .args([
            "-k",
            "10",
            "120",
            "mpirun",
            "-n",
            &ranks.to_string(),
            "--oversubscribe",
        ])
        .arg(std::env::current_exe().expect("test binary"))
        .args([test, "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD, test)
        .env(RESULTS, &dir.0)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("mpirun (openmpi-bin) and timeout (coreutils) run");
    let text = format!(
        "{}\n--- stderr ---\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_ne!(
        out.status.code(),
        Some(124),
        "{test} on {ranks} ranks timed out (hang):\n{text}"
    );
    assert!(
        out.status.success(),
        "{test} on {ranks} ranks failed ({}):\n{text}",
        out.status
    );
    // A -malloc_dump report line: "[ 0]48 bytes VecCreate() ...".
    let leak = text.lines().find(|l| {
        let l = l.trim_start();
        l.starts_with('[')
            && l.split_once(']')
                .is_some_and(|(_, rest)| rest.trim_start().split(' ').nth(1) == Some("bytes"))
    });
    assert!(
        leak.is_none(),
        "{test} on {ranks} ranks leaked PETSc memory:\n{text}"
    );

    (0..ranks)
        .map(|rank| {
            let file = std::fs::read_to_string(dir.0.join(rank.to_string()))
                .unwrap_or_else(|_| panic!("rank {rank} wrote no result:\n{text}"));
            serde_json::from_str(&file).expect("JSON")
        })
        .collect()
}

/// Runs `test` of this binary on `ranks` ranks; checks storage and collects the ranks' rows.
fn mpirun(test: &str, ranks: usize, pattern_nnz: usize, num_dofs: usize) -> Assembled {
    let mut all = Assembled {
        residual: vec![f64::NAN; num_dofs],
        rows: vec![Vec::new(); num_dofs],
        element_rows: vec![Vec::new(); num_dofs],
        mass_rows: vec![Vec::new(); num_dofs],
    };
    let mut end = 0;
    for v in run_children(test, ranks) {
        let owned: [usize; 2] = serde_json::from_value(v["owned"].clone()).unwrap();
        assert_eq!(owned[0], end, "contiguous ownership");
        end = owned[1];
        assert_eq!(
            v["mallocs"], 0,
            "{ranks} ranks: PETSc allocated during assembly"
        );
        assert_eq!(
            v["nz_allocated"], v["nz_used"],
            "{ranks} ranks: preallocation not exact"
        );
        assert_eq!(
            v["nz_used"].as_u64(),
            Some(pattern_nnz as u64),
            "{ranks} ranks: stored nonzeros"
        );
        assert_eq!(
            v["outside_refused"], true,
            "{ranks} ranks: an entry outside the pattern was accepted"
        );
        assert_eq!(
            v["foreign_refused"], true,
            "{ranks} ranks: a matrix of another pattern was accepted"
        );
        let wrong = v["wrong_parts"]
            .as_str()
            .unwrap_or_else(|| panic!("a wrong part count was accepted: {v}"));
        assert!(wrong.contains("parts for"), "{wrong}");
        let residual: Vec<f64> = serde_json::from_value(v["residual"].clone()).unwrap();
        all.residual[owned[0]..owned[1]].copy_from_slice(&residual);
        for (key, into) in [
            ("rows", &mut all.rows),
            ("element_rows", &mut all.element_rows),
            ("mass_rows", &mut all.mass_rows),
        ] {
            for (i, row) in v[key].as_array().unwrap().iter().enumerate() {
                let (c, x): (Vec<usize>, Vec<f64>) = serde_json::from_value(row.clone()).unwrap();
                into[owned[0] + i] = c.into_iter().zip(x).collect();
            }
        }
    }
    assert_eq!(end, num_dofs, "every dof owned");
    all
}

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Rows (numbering `from`) equal the CSR matrix `k_ref` through `map`, entry by entry and in
/// pattern, to 1e-12 of its largest entry.
fn assert_rows_equal(what: &str, rows: &[Vec<(usize, f64)>], map: &[usize], k_ref: &CsrMatrix) {
    let ks = max_abs(k_ref.values.iter().copied());
    let mut count = 0;
    for (d, row) in rows.iter().enumerate() {
        assert_eq!(
            row.len(),
            k_ref.pattern.row(map[d]).len(),
            "{what}: row {d} length"
        );
        for &(c, x) in row {
            let y = k_ref.get(map[d], map[c]);
            assert!((x - y).abs() <= 1e-12 * ks, "{what}: [{d}, {c}] {x} vs {y}");
            count += 1;
        }
    }
    assert_eq!(count, k_ref.pattern.nnz(), "{what}: nonzeros");
}

/// The ranks' residual, tangent (both ways) and mass equal the references through `map`.
fn assert_equal(
    what: &str,
    a: &Assembled,
    map: &[usize],
    r_ref: &[f64],
    k_ref: &CsrMatrix,
    m_ref: &CsrMatrix,
) {
    let rs = max_abs(r_ref.iter().copied());
    assert!(rs > 1e-3, "{what}: a non-trivial residual ({rs})");
    for (d, &x) in a.residual.iter().enumerate() {
        let y = r_ref[map[d]];
        assert!(
            (x - y).abs() <= 1e-12 * rs,
            "{what}: residual[{d}] {x} vs {y}"
        );
    }
    assert_rows_equal(&format!("{what}, tangent"), &a.rows, map, k_ref);
    assert_rows_equal(
        &format!("{what}, tangent by element"),
        &a.element_rows,
        map,
        k_ref,
    );
    assert_rows_equal(&format!("{what}, mass"), &a.mass_rows, map, m_ref);
}

/// The CSR matrix of rows given as (column, value) lists.
fn csr(pattern: &restube::fem::CsrPattern, rows: &[Vec<(usize, f64)>]) -> CsrMatrix {
    let mut m = CsrMatrix::zeros(pattern.clone());
    for (r, row) in rows.iter().enumerate() {
        for &(c, v) in row {
            restube::fem::MatrixTarget::add_matrix(&mut m, &[r], &[c], &[v]);
        }
    }
    m
}

fn check(test: &str, source: Source, kind: ElementKind) {
    let serial = |parts: usize| {
        let p = problem(source, kind, parts);
        let x = state(&p);
        let mut r = vec![0.0; p.num_dofs()];
        p.residual(&x, None, &mut r).unwrap();
        let (mut k, mut m) = (CsrMatrix::zeros(p.pattern()), CsrMatrix::zeros(p.pattern()));
        p.tangent(&x, None, &mut k).unwrap();
        p.mass(None, 0.0, &mut m).unwrap();
        (p, r, k, m)
    };
    let (p1, r1, k1, m1) = serial(1);
    let (p2, r2, k2, m2) = serial(2);
    let one = mpirun(test, 1, k1.pattern.nnz(), p1.num_dofs());
    let two = mpirun(test, 2, k2.pattern.nnz(), p2.num_dofs());
    let id: Vec<usize> = (0..p1.num_dofs()).collect();
    assert_equal("1 rank vs serial CSR", &one, &id, &r1, &k1, &m1);
    let id: Vec<usize> = (0..p2.num_dofs()).collect();
    assert_equal(
        "2 ranks vs serial CSR (2-part numbering)",
        &two,
        &id,
        &r2,
        &k2,
        &m2,
    );
    // 2 ranks vs 1 rank: the 1-rank PETSc assembly as the reference, renumbered.
    let (k_one, m_one) = (
        csr(&k1.pattern, &one.rows),
        csr(&k1.pattern, &one.mass_rows),
    );
    assert_equal(
        "2 ranks vs 1 rank",
        &two,
        &dof_map(&p2, &p1),
        &one.residual,
        &k_one,
        &m_one,
    );
}

/// One test per case: the parent runs `check`, the MPI children the case's body.
macro_rules! case {
    ($name:ident, $source:expr, $kind:expr) => {
        #[test]
        fn $name() {
            if child($source, $kind) {
                return;
            }
            check(stringify!($name), $source, $kind);
        }
    };
}

case!(
    mini_on_1_and_2_ranks_equals_serial,
    Source::Annulus,
    ElementKind::Mini
);
case!(
    condensed_mini_on_1_and_2_ranks_equals_serial,
    Source::Annulus,
    ElementKind::MiniCondensed
);
case!(
    taylor_hood_on_1_and_2_ranks_equals_serial,
    Source::Annulus,
    ElementKind::TaylorHood
);
case!(
    gmsh_mesh_bisection_on_1_and_2_ranks_equals_serial,
    Source::Gmsh,
    ElementKind::Mini
);
case!(
    gmsh_mesh_taylor_hood_on_1_and_2_ranks_equals_serial,
    Source::Gmsh,
    ElementKind::TaylorHood
);

// ---------------------------------------------------------------------------------------------
// Pieces: each rank builds (or receives) only its cells plus one ghost layer (issue 12)

/// The generated meshes split into pieces.
#[derive(Clone, Copy)]
enum Generated {
    /// The full ring, alternating diagonals.
    Ring,
    /// A mirror sector (k = 4), crossed diagonals: cut frames, normal constraints.
    MirrorSector,
}

fn generator(g: Generated) -> AnnulusMesh {
    let tube = Tube::with_ratio(2.0).unwrap();
    match g {
        Generated::Ring => AnnulusMesh::new(&tube, 4).ntheta(18),
        Generated::MirrorSector => AnnulusMesh::new(&tube, 3)
            .ntheta(7)
            .diagonals(restube::mesh::Diagonals::Crossed)
            .sector(restube::mesh::Sector::new(4, restube::mesh::CutCondition::Mirror).unwrap()),
    }
}

fn material() -> ResidualStress {
    ResidualStress {
        tube: Tube::with_ratio(2.0).unwrap(),
        potential: Potential::Parabolic,
        alpha: 2.0,
    }
}

/// Each piece cell is the part's or shares a vertex with one of the part's cells, every cell
/// of the whole mesh that shares such a vertex is in the piece, and the piece's vertices, cells
/// and facets are the whole mesh's under the global ids.
fn assert_piece(whole: &Mesh, partition: &Partition, piece: &restube::mesh::LocalMesh) {
    let p = piece.part();
    let mut owned_vertex = vec![false; whole.num_vertices()];
    for (c, t) in whole.cells.iter().enumerate() {
        if partition.part_of_cell[c] == p {
            t.iter().for_each(|&v| owned_vertex[v] = true);
        }
    }
    let expected: Vec<usize> = (0..whole.num_cells())
        .filter(|&c| {
            partition.part_of_cell[c] == p || whole.cells[c].iter().any(|&v| owned_vertex[v])
        })
        .collect();
    assert_eq!(
        piece.ids.cell, expected,
        "part {p}: the part's cells + one ghost layer"
    );
    assert!(
        piece.ids.cell.len() < whole.num_cells() || partition.parts == 1,
        "part {p}: a piece smaller than the mesh"
    );
    assert!(piece.ids.vertex.windows(2).all(|w| w[0] < w[1]));
    for (l, &c) in piece.ids.cell.iter().enumerate() {
        let t = piece.mesh.cells[l].map(|v| piece.ids.vertex[v]);
        assert_eq!(t, whole.cells[c], "part {p}: cell {c}'s vertices");
        assert_eq!(piece.partition.part_of_cell[l], partition.part_of_cell[c]);
    }
    for (l, &v) in piece.ids.vertex.iter().enumerate() {
        assert_eq!(
            piece.mesh.points[l], whole.points[v],
            "part {p}: vertex {v}"
        );
    }
    let mut facets: Vec<([usize; 2], BoundaryTag)> = piece
        .mesh
        .facets
        .iter()
        .map(|f| (f.vertices.map(|v| piece.ids.vertex[v]), f.tag))
        .collect();
    facets.sort_by_key(|f| (f.0, f.1));
    let in_piece = |v: usize| piece.ids.vertex.binary_search(&v).is_ok();
    let mut expected: Vec<([usize; 2], BoundaryTag)> = whole
        .facets
        .iter()
        .filter(|f| {
            f.vertices.iter().all(|&v| in_piece(v))
                && expected
                    .iter()
                    .any(|&c| f.vertices.iter().all(|v| whole.cells[c].contains(v)))
        })
        .map(|f| (f.vertices, f.tag))
        .collect();
    expected.sort_by_key(|f| (f.0, f.1));
    assert_eq!(
        facets, expected,
        "part {p}: the facets on the piece's cells"
    );
}

#[test]
fn generated_pieces_are_the_parts_cells_plus_one_ghost_layer() {
    for g in [Generated::Ring, Generated::MirrorSector] {
        let gen = generator(g);
        let whole = gen.build().unwrap();
        for parts in [1, 2, 3, 5] {
            let partition = gen.strip_partition(parts).unwrap();
            let mut total = 0;
            for p in 0..parts {
                let piece = gen.build_part(parts, p).unwrap();
                assert_piece(&whole, &partition, &piece);
                let extracted = restube::mesh::LocalMesh::extract(&whole, &partition, p).unwrap();
                assert_eq!(
                    piece, extracted,
                    "generated == extracted, part {p} of {parts}"
                );
                total += piece.owned_cells().len();
            }
            assert_eq!(total, whole.num_cells(), "every cell in one part");
        }
        assert!(
            gen.build_part(2, 2).is_err(),
            "a part outside the partition"
        );
        assert!(gen.strip_partition(0).is_err());
    }
}

/// The entity key of each local dof: (kind, global ids, component); kind 0 node (vertex id),
/// 1 edge (sorted vertex pair), 2 bubble (cell id).
fn dof_keys(p: &Problem, vertex: &[usize], cell: &[usize]) -> Vec<[usize; 4]> {
    let mut keys = vec![[usize::MAX; 4]; p.num_dofs()];
    for (v, &n) in p.frames.node_of_vertex.iter().enumerate() {
        for k in 0..3 {
            keys[p.dofs.node_dof[n] + k] = [0, vertex[v], usize::MAX, k];
        }
    }
    for (e, &[a, b]) in p.dofs.edges.iter().enumerate() {
        let (ga, gb) = (vertex[a].min(vertex[b]), vertex[a].max(vertex[b]));
        for k in 0..2 {
            keys[p.dofs.edge_dof[p.dofs.edge_node_of_edge[e]] + k] = [1, ga, gb, k];
        }
    }
    for (c, &d) in p.dofs.bubble_dof.iter().enumerate() {
        for k in 0..2 {
            keys[d + k] = [2, cell[c], usize::MAX, k];
        }
    }
    keys
}

/// Each rank: its piece (generated, or `None`: a Gmsh mesh read on rank 0 and sent), the
/// problem on it, residual, tangent and mass at the state; reports its owned rows (global
/// numbering), the keys of its owned dofs and its piece's size.
fn piece_body(petsc: &Petsc, piece: restube::mesh::LocalMesh, kind: ElementKind) -> Value {
    let ids = piece.ids.clone();
    let cells = piece.mesh.num_cells();
    let tube = Tube::with_ratio(2.0).unwrap();
    let p = Problem::on_piece(
        piece.mesh,
        kind,
        &material(),
        piece.partition,
        &[BoundaryTag::Outer],
        Some(&tube),
    )
    .unwrap();
    let mut asm = Assembler::on_piece(petsc, p, &ids).unwrap();
    let x_local = state(asm.problem());
    let x = asm.vector_from_local(&x_local).unwrap();
    let mut r = asm.vector().unwrap();
    let mut k = asm.matrix().unwrap();
    asm.residual(&x, &mut r).unwrap();
    asm.tangent(&x, &mut k).unwrap();
    asm.tangent(&x, &mut k).unwrap();
    let info = k.info().unwrap();
    let mut mass = asm.matrix().unwrap();
    asm.mass(0.0, &mut mass).unwrap();
    let owned = asm.owned();
    let keys = dof_keys(asm.problem(), &ids.vertex, &ids.cell);
    let owned_keys: Vec<[usize; 4]> = asm.owned_local().map(|d| keys[d]).collect();
    let rows_of = |m: &restube::petsc::Matrix| -> Vec<Value> {
        owned
            .clone()
            .map(|row| {
                let (c, v) = m.row(row).unwrap();
                json!([c, v])
            })
            .collect()
    };
    let (rows, mass_rows) = (rows_of(&k), rows_of(&mass));
    let residual = r.local_values().unwrap();
    let global = asm.num_global_dofs();
    drop((asm, x, r, k, mass));
    json!({
        "owned": [owned.start, owned.end],
        "num_dofs": global,
        "keys": owned_keys,
        "residual": residual,
        "rows": rows,
        "mass_rows": mass_rows,
        "mallocs": info.mallocs,
        "nz_allocated": info.nonzeros_allocated,
        "nz_used": info.nonzeros_used,
        "piece_cells": cells,
        "piece_ids": ids.cell,
    })
}

fn piece_child(
    test: &str,
    make: impl FnOnce(&Petsc) -> (restube::mesh::LocalMesh, ElementKind),
) -> bool {
    if std::env::var_os(CHILD).is_none_or(|t| t != test) {
        return false;
    }
    let options: Vec<String> = ["-malloc_debug", "-malloc_dump"].map(String::from).to_vec();
    let petsc = Petsc::initialize(&options).expect("PETSc initialises");
    let (piece, kind) = make(&petsc);
    let result = piece_body(&petsc, piece, kind);
    let dir = PathBuf::from(std::env::var(RESULTS).expect("results directory"));
    std::fs::write(dir.join(petsc.rank().to_string()), result.to_string()).expect("result written");
    true
}

/// The pieces on 1, 2 and 3 ranks assemble the serial residual, tangent and mass of the whole
/// mesh to 1e-12 (through the dofs' keys), with exact preallocation; each piece is the part's
/// cells plus one ghost layer of `partition(ranks)`.
fn check_pieces(
    test: &str,
    whole: &Mesh,
    kind: ElementKind,
    partition: impl Fn(usize) -> Partition,
) {
    let p = Problem::for_tube(
        whole.clone(),
        kind,
        &material(),
        Partition::serial(whole),
        &[BoundaryTag::Outer],
    )
    .unwrap();
    let x = state(&p);
    let mut r_ref = vec![0.0; p.num_dofs()];
    p.residual(&x, None, &mut r_ref).unwrap();
    let (mut k_ref, mut m_ref) = (CsrMatrix::zeros(p.pattern()), CsrMatrix::zeros(p.pattern()));
    p.tangent(&x, None, &mut k_ref).unwrap();
    p.mass(None, 0.0, &mut m_ref).unwrap();
    let identity: Vec<usize> = (0..whole.num_vertices()).collect();
    let cell_ids: Vec<usize> = (0..whole.num_cells()).collect();
    let serial_of_key: std::collections::HashMap<[usize; 4], usize> =
        dof_keys(&p, &identity, &cell_ids)
            .into_iter()
            .enumerate()
            .map(|(d, k)| (k, d))
            .collect();
    for ranks in [1, 2, 3] {
        let results = run_children(test, ranks);
        let n = results[0]["num_dofs"].as_u64().unwrap() as usize;
        assert_eq!(n, p.num_dofs(), "{ranks} ranks: global dofs");
        let parts = partition(ranks);
        let mut a = Assembled {
            residual: vec![f64::NAN; n],
            rows: vec![Vec::new(); n],
            element_rows: Vec::new(),
            mass_rows: vec![Vec::new(); n],
        };
        let mut map = vec![usize::MAX; n];
        let mut end = 0;
        for (rank, v) in results.iter().enumerate() {
            let owned: [usize; 2] = serde_json::from_value(v["owned"].clone()).unwrap();
            assert_eq!(owned[0], end, "contiguous ownership");
            end = owned[1];
            assert_eq!(
                v["mallocs"], 0,
                "{ranks} ranks: PETSc allocated during assembly"
            );
            assert_eq!(
                v["nz_allocated"], v["nz_used"],
                "{ranks} ranks: preallocation not exact"
            );
            assert_eq!(
                v["nz_used"].as_u64(),
                Some(k_ref.pattern.nnz() as u64),
                "{ranks} ranks: nonzeros"
            );
            // The piece: exactly the part's cells and the cells sharing a vertex with them.
            let ids: Vec<usize> = serde_json::from_value(v["piece_ids"].clone()).unwrap();
            let expected = restube::mesh::LocalMesh::extract(whole, &parts, rank).unwrap();
            assert_eq!(ids, expected.ids.cell, "{ranks} ranks: rank {rank}'s piece");
            if ranks > 1 {
                assert!(
                    ids.len() < whole.num_cells(),
                    "rank {rank} holds less than the mesh"
                );
            }
            let keys: Vec<[usize; 4]> = serde_json::from_value(v["keys"].clone()).unwrap();
            for (i, key) in keys.iter().enumerate() {
                map[owned[0] + i] = serial_of_key[key];
            }
            let residual: Vec<f64> = serde_json::from_value(v["residual"].clone()).unwrap();
            a.residual[owned[0]..owned[1]].copy_from_slice(&residual);
            for (key, into) in [("rows", &mut a.rows), ("mass_rows", &mut a.mass_rows)] {
                for (i, row) in v[key].as_array().unwrap().iter().enumerate() {
                    let (c, x): (Vec<usize>, Vec<f64>) =
                        serde_json::from_value(row.clone()).unwrap();
                    into[owned[0] + i] = c.into_iter().zip(x).collect();
                }
            }
        }
        assert_eq!(end, n, "every dof owned");
        let mut seen = map.clone();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(
            seen.len(),
            n,
            "{ranks} ranks: the keys are the serial dofs, each once"
        );
        let what = format!("{ranks} ranks (pieces) vs serial");
        let rs = max_abs(r_ref.iter().copied());
        assert!(rs > 1e-3, "a non-trivial residual");
        for (d, &x) in a.residual.iter().enumerate() {
            let y = r_ref[map[d]];
            assert!(
                (x - y).abs() <= 1e-12 * rs,
                "{what}: residual[{d}] {x} vs {y}"
            );
        }
        assert_rows_equal(&format!("{what}, tangent"), &a.rows, &map, &k_ref);
        assert_rows_equal(&format!("{what}, mass"), &a.mass_rows, &map, &m_ref);
    }
}

macro_rules! generated_case {
    ($name:ident, $gen:expr, $kind:expr) => {
        #[test]
        fn $name() {
            let test = stringify!($name);
            if piece_child(test, |petsc| {
                let piece = generator($gen)
                    .build_part(petsc.size() as usize, petsc.rank() as usize)
                    .unwrap();
                (piece, $kind)
            }) {
                return;
            }
            let gen = generator($gen);
            check_pieces(test, &gen.build().unwrap(), $kind, |n| {
                gen.strip_partition(n).unwrap()
            });
        }
    };
}

generated_case!(
    ring_pieces_mini_on_1_2_3_ranks_equal_serial,
    Generated::Ring,
    ElementKind::Mini
);
generated_case!(
    ring_pieces_condensed_on_1_2_3_ranks_equal_serial,
    Generated::Ring,
    ElementKind::MiniCondensed
);
generated_case!(
    mirror_sector_pieces_taylor_hood_on_1_2_3_ranks_equal_serial,
    Generated::MirrorSector,
    ElementKind::TaylorHood
);

#[test]
fn gmsh_pieces_from_one_reader_on_1_2_3_ranks_equal_serial() {
    let test = "gmsh_pieces_from_one_reader_on_1_2_3_ranks_equal_serial";
    if piece_child(test, |petsc| {
        // Only rank 0 reads (and holds) the whole mesh.
        let whole = (petsc.rank() == 0).then(|| {
            read_msh(&Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/annulus_coarse.msh"))
        });
        let piece =
            restube::distributed::pieces::distribute(petsc, whole, Partition::bisection).unwrap();
        (piece, ElementKind::Mini)
    }) {
        return;
    }
    let whole = mesh(Source::Gmsh);
    check_pieces(test, &whole, ElementKind::Mini, |n| {
        Partition::bisection(&whole, n).unwrap()
    });
}

#[test]
fn a_piece_survives_its_words_and_malformed_words_are_errors() {
    let gen = generator(Generated::MirrorSector);
    let piece = gen.build_part(3, 1).unwrap();
    let w = piece.to_words();
    assert_eq!(restube::mesh::LocalMesh::from_words(&w).unwrap(), piece);
    let mut short = w.clone();
    short.ints.pop();
    assert!(restube::mesh::LocalMesh::from_words(&short).is_err());
    let mut out_of_range = w.clone();
    let last = out_of_range.ints.len() - 2;
    out_of_range.ints[last] = u64::MAX;
    assert!(restube::mesh::LocalMesh::from_words(&out_of_range).is_err());
}
