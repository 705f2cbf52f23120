//! End to end: the tangent at the ground state loses positivity (gains negative eigenvalues
//! beyond those of the pressure constraint) between the paper's wrinkling threshold and a coarse
//! mesh's over-estimate.
//!
//! Parabolic potential, Ro/Ri = 2, outer face clamped, inner face free: the threshold is
//! alpha ≈ 2.5 with m = 8 (physics.md §4–5; FE thresholds converge to it from above). A periodic
//! sector of angle 2 pi / 8 carries the m = 8 pair (cos and sin), so the inertia jumps by 2.
//! On this coarse mesh (8 x 8 cells, graded toward the inner face) the jump lies in (2.9, 3.0);
//! with 16 x 16 cells in (2.6, 2.7).

use nalgebra::DMatrix;
use restube::fem::{ElementKind, Problem, ResidualStress};
use restube::mesh::{AnnulusMesh, BoundaryTag, CutCondition, Partition, Sector};
use restube::model::{Potential, Tube};

fn negative_eigenvalues(p: &Problem) -> usize {
    let n = p.num_dofs();
    let mut k = DMatrix::zeros(n, n);
    p.tangent(&vec![0.0; n], None, &mut k).unwrap();
    k.symmetric_eigen()
        .eigenvalues
        .iter()
        .filter(|&&l| l < 0.0)
        .count()
}

#[test]
fn tangent_inertia_brackets_the_wrinkling_threshold() {
    let tube = Tube::with_ratio(2.0).unwrap();
    let mesh = AnnulusMesh::new(&tube, 8)
        .ntheta(8)
        .graded(BoundaryTag::Inner, 3.0)
        .sector(Sector::new(8, CutCondition::Periodic).unwrap())
        .build()
        .unwrap();
    for kind in [ElementKind::MiniCondensed, ElementKind::Mini] {
        let mut mat = ResidualStress {
            tube,
            potential: Potential::Parabolic,
            alpha: 0.0,
        };
        let mut p = Problem::new(
            mesh.clone(),
            kind,
            &mat,
            Partition::serial(&mesh),
            &[BoundaryTag::Outer],
        )
        .unwrap();
        let base = negative_eigenvalues(&p);
        let mut extra = Vec::new();
        for alpha in [2.4, 3.1] {
            mat.alpha = alpha;
            p.set_material(&mat);
            extra.push(negative_eigenvalues(&p) - base);
        }
        assert_eq!(
            extra,
            vec![0, 2],
            "{kind:?}: extra negative eigenvalues at alpha = 2.4, 3.1"
        );
    }
}
