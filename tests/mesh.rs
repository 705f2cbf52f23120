//! Mesh generation, validation, MSH 4.1 input/output and partitioning.

use restube::mesh::gmsh::{parse_msh, read_msh, to_msh_string};
use restube::mesh::validate::validate;
use restube::mesh::{
    AnnulusMesh, BoundaryTag, CutCondition, Diagonals, Mesh, MeshError, NodeFrames, Partition,
    Sector,
};
use restube::model::Tube;
use std::f64::consts::PI;
use std::path::Path;

fn tube() -> Tube {
    Tube::with_ratio(2.0).unwrap()
}

fn area(m: &Mesh) -> f64 {
    (0..m.num_cells()).map(|c| m.signed_area(c)).sum()
}

#[test]
fn generated_annuli_are_valid_and_converge_to_the_annulus_area() {
    let t = tube();
    let exact = PI * (t.r_outer.powi(2) - t.r_inner.powi(2));
    for d in [Diagonals::Alternating, Diagonals::Crossed] {
        let errs: Vec<f64> = [4, 8]
            .iter()
            .map(|&nr| {
                let m = AnnulusMesh::new(&t, nr).diagonals(d).build().unwrap();
                validate(&m, Some(&t)).unwrap();
                (area(&m) - exact).abs()
            })
            .collect();
        assert!(
            errs[1] < errs[0] / 3.5,
            "{d:?}: polygonal area error should be O(h^2): {errs:?}"
        );
    }
    // default ntheta: square cells at the mid radius, even for alternating diagonals
    let g = AnnulusMesh::new(&t, 4);
    let nt = g.resolved_ntheta().unwrap();
    assert_eq!(nt % 2, 0);
    assert!(
        (nt as f64 - 2.0 * PI * 1.5 / 0.25).abs() <= 1.0,
        "ntheta = {nt}"
    );
    assert_eq!(g.build().unwrap().num_cells(), 2 * 4 * nt);
    assert_eq!(
        AnnulusMesh::new(&t, 4)
            .ntheta(10)
            .diagonals(Diagonals::Crossed)
            .build()
            .unwrap()
            .num_cells(),
        4 * 4 * 10
    );
}

/// Alternating diagonals: as many quads cut along (i, j)-(i+1, j+1) as along (i, j+1)-(i+1, j),
/// so the mesh has no handedness to bias the mode.
#[test]
fn alternating_diagonals_have_no_handedness() {
    let (nr, nt) = (4, 16);
    let m = AnnulusMesh::new(&tube(), nr).ntheta(nt).build().unwrap();
    let (edges, _) = m.edges();
    let mut counts = [0usize; 2];
    for [a, b] in edges {
        let ((i1, j1), (i2, j2)) = ((a / nt, a % nt), (b / nt, b % nt));
        if i2 == i1 + 1 && j2 == (j1 + 1) % nt {
            counts[0] += 1;
        } else if i2 == i1 + 1 && j1 == (j2 + 1) % nt {
            counts[1] += 1;
        }
    }
    assert_eq!(counts[0] + counts[1], nr * nt);
    assert_eq!(counts[0], counts[1], "{counts:?}");
}

#[test]
fn grading_refines_toward_the_chosen_face() {
    let t = tube();
    for (face, thin_first) in [(BoundaryTag::Inner, true), (BoundaryTag::Outer, false)] {
        let r = AnnulusMesh::new(&t, 6).graded(face, 4.0).radii().unwrap();
        let h: Vec<f64> = r.windows(2).map(|w| w[1] - w[0]).collect();
        let (first, last) = (h[0], h[5]);
        let ratio = if thin_first {
            last / first
        } else {
            first / last
        };
        assert!((ratio - 4.0).abs() < 1e-12, "{face:?}: ratio {ratio}");
        assert!((r[6] - t.r_outer).abs() < 1e-15 && r[0] == t.r_inner);
    }
    let err = AnnulusMesh::new(&t, 6)
        .graded(BoundaryTag::Inner, 0.5)
        .build()
        .unwrap_err();
    assert!(err.to_string().contains("grading ratio"), "{err}");
}

#[test]
fn bad_meshes_get_clear_errors() {
    let t = tube();
    let good = AnnulusMesh::new(&t, 2).ntheta(8).build().unwrap();

    let mut m = good.clone();
    m.cells[3].swap(1, 2);
    assert!(matches!(
        validate(&m, None),
        Err(MeshError::Inverted { cell: 3, .. })
    ));

    let mut m = good.clone();
    m.cells[5] = [m.cells[5][0], m.cells[5][1], m.cells[5][1]];
    assert!(matches!(
        validate(&m, None),
        Err(MeshError::Degenerate { cell: 5, .. })
    ));

    let mut m = good.clone();
    m.facets.retain(|f| f.tag != BoundaryTag::Outer);
    let e = validate(&m, None).unwrap_err();
    assert!(matches!(e, MeshError::UntaggedBoundary(..)), "{e}");

    let mut m = good.clone();
    m.facets.iter_mut().for_each(|f| f.tag = BoundaryTag::Outer);
    let e = validate(&m, None).unwrap_err();
    assert_eq!(e, MeshError::MissingFace("inner"));
    assert!(e.to_string().contains("physical group named 'inner'"));

    let other = Tube::new(1.0, 2.5, 1.0).unwrap();
    let e = validate(&good, Some(&other)).unwrap_err();
    assert!(matches!(e, MeshError::Radius { face: "outer", .. }), "{e}");
    assert!(e.to_string().contains("outer radius is 2.5"), "{e}");

    let mut m = good.clone();
    m.cells[0][0] = 10_000;
    assert!(matches!(
        validate(&m, None),
        Err(MeshError::VertexIndex { cell: 0, .. })
    ));

    assert!(AnnulusMesh::new(&t, 0).build().is_err());
    // An odd ntheta with alternating diagonals (the legacy FEniCS meshes) is valid, with one seam
    // where two neighbouring columns share a diagonal direction.
    let odd = AnnulusMesh::new(&t, 2).ntheta(7).build().unwrap();
    validate(&odd, Some(&t)).unwrap();
    assert_eq!(odd.num_cells(), 2 * 2 * 7);
    assert!(Sector::new(1, CutCondition::Periodic).is_err());
    assert!(parse_msh(b"garbage").is_err());
    assert!(matches!(
        read_msh(Path::new("/nonexistent.msh")),
        Err(MeshError::Read { .. })
    ));
}

fn sorted_facets(m: &Mesh) -> Vec<(BoundaryTag, [usize; 2])> {
    let mut f: Vec<_> = m.facets.iter().map(|f| (f.tag, f.vertices)).collect();
    f.sort();
    f
}

#[test]
fn msh_round_trip_gives_the_same_mesh() {
    let t = tube();
    let meshes = [
        AnnulusMesh::new(&t, 3).build().unwrap(),
        AnnulusMesh::new(&t, 3)
            .diagonals(Diagonals::Crossed)
            .graded(BoundaryTag::Inner, 3.0)
            .build()
            .unwrap(),
        AnnulusMesh::new(&t, 2)
            .ntheta(5)
            .sector(Sector::new(6, CutCondition::Periodic).unwrap())
            .build()
            .unwrap(),
    ];
    for m in meshes {
        let text = to_msh_string(&m);
        let mut back = parse_msh(text.as_bytes()).unwrap();
        back.sector = m.sector;
        assert_eq!(back.points, m.points);
        assert_eq!(back.cells, m.cells);
        assert_eq!(sorted_facets(&back), sorted_facets(&m));
        validate(&back, Some(&t)).unwrap();
    }
}

fn gmsh_path(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("meshes")
        .join(name)
}

#[test]
fn gmsh_meshes_read_and_validate() {
    let t = tube();
    let mut cells = Vec::new();
    for name in [
        "annulus_coarse.msh",
        "annulus_medium.msh",
        "annulus_fine.msh",
    ] {
        let m = read_msh(&gmsh_path(name)).unwrap();
        validate(&m, Some(&t)).unwrap();
        assert!(
            !m.face_vertices(BoundaryTag::Inner).is_empty()
                && !m.face_vertices(BoundaryTag::Outer).is_empty()
        );
        cells.push(m.num_cells());
    }
    assert!(cells[0] < cells[1] && cells[1] < cells[2], "{cells:?}");
    // the same file without its physical names: a clear missing-face error
    let text = std::fs::read_to_string(gmsh_path("annulus_coarse.msh")).unwrap();
    let stripped = text.replace("\"inner\"", "\"hole\"");
    let m = parse_msh(stripped.as_bytes()).unwrap();
    assert!(matches!(
        validate(&m, None),
        Err(MeshError::UntaggedBoundary(..))
    ));
}

#[test]
fn partitions_are_balanced_and_cover_every_cell() {
    let t = tube();
    let meshes = [
        AnnulusMesh::new(&t, 4).build().unwrap(),
        read_msh(&gmsh_path("annulus_coarse.msh")).unwrap(),
    ];
    for m in &meshes {
        for k in [1, 2, 3, 5] {
            for p in [
                Partition::angular(m, k).unwrap(),
                Partition::bisection(m, k).unwrap(),
            ] {
                let sizes: Vec<usize> = (0..k).map(|i| p.cells_of(i).len()).collect();
                assert_eq!(sizes.iter().sum::<usize>(), m.num_cells());
                assert!(
                    sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1,
                    "{sizes:?}"
                );
            }
        }
    }
    assert!(Partition::angular(&meshes[0], 0).is_err());
    assert!(Partition::bisection(&meshes[0], 1_000_000).is_err());
}

#[test]
fn periodic_sector_identifies_cut_vertices() {
    let t = tube();
    let m = AnnulusMesh::new(&t, 3)
        .ntheta(4)
        .sector(Sector::new(4, CutCondition::Periodic).unwrap())
        .build()
        .unwrap();
    validate(&m, Some(&t)).unwrap();
    let f = NodeFrames::new(&m).unwrap();
    assert_eq!(f.num_nodes, m.num_vertices() - 4);
    for v in m.face_vertices(BoundaryTag::CutEnd) {
        assert!((f.angle_of_vertex[v] - PI / 2.0).abs() < 1e-15);
        let s = m
            .face_vertices(BoundaryTag::CutStart)
            .into_iter()
            .find(|&s| f.node_of_vertex[s] == f.node_of_vertex[v])
            .unwrap();
        let (rs, rv) = (
            m.points[s][0].hypot(m.points[s][1]),
            m.points[v][0].hypot(m.points[v][1]),
        );
        assert!((rs - rv).abs() < 1e-12);
    }
    let thin = AnnulusMesh::new(&t, 3)
        .ntheta(1)
        .sector(Sector::new(4, CutCondition::Periodic).unwrap())
        .build()
        .unwrap();
    let e = NodeFrames::new(&thin).unwrap_err();
    assert!(e.to_string().contains("touches both cut edges"), "{e}");
    let mirror = AnnulusMesh::new(&t, 3)
        .ntheta(4)
        .sector(Sector::new(4, CutCondition::Mirror).unwrap())
        .build()
        .unwrap();
    let f = NodeFrames::new(&mirror).unwrap();
    assert_eq!(f.num_nodes, mirror.num_vertices());
    assert_eq!(f.normal_constrained.len(), 8);
}
