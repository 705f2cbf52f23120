//! The finite-element model of one scene problem: the mesh (structured annulus, optionally
//! graded toward the wrinkling face or a periodic sector, or a Gmsh file), the element, the
//! residually stressed material at amplitude alpha, and the clamped face (the one that does not
//! wrinkle, as in the Riccati `Faces::Clamped` reference), partitioned into one part per rank.

use super::EigenError;
use crate::fem::{ElementKind, Problem, ResidualStress};
use crate::mesh::{gmsh, AnnulusMesh, BoundaryTag, CutCondition, Mesh, Partition, Sector};
use crate::model::{Potential, Tube};
use crate::scene::{Element, FeSpec};
use crate::stability::{Face, Sign};

/// The FE problem, the material it was built with, and its faces.
pub struct FeModel {
    pub problem: Problem,
    pub material: ResidualStress,
    pub sign: Sign,
    /// The face that wrinkles (traction-free).
    pub free_face: BoundaryTag,
    /// The face held fixed.
    pub clamped_face: BoundaryTag,
    /// The sector's k, if only a sector 2 pi / k is meshed.
    pub sector: Option<usize>,
    /// Whether the sector's cuts are mirror planes (else periodic).
    pub mirror: bool,
    /// kappa of the divergence penalty kappa ∫ div u div v added to K (Taylor–Hood), absolute.
    pub penalty: f64,
}

/// The default Taylor–Hood penalty, in units of mu: enough to remove the spurious modes on the
/// paper's tube (2 mu is not), small enough to leave the error O(h^3) (README).
pub const DEFAULT_PENALTY: f64 = 10.0;

pub fn tag(face: Face) -> BoundaryTag {
    match face {
        Face::Inner => BoundaryTag::Inner,
        Face::Outer => BoundaryTag::Outer,
    }
}

impl FeModel {
    /// Builds the mesh of `fe`, partitions it into `parts`, and sets the problem up at `alpha`
    /// (signed) with the non-wrinkling face `clamped_face` clamped.
    pub fn new(
        potential: &Potential,
        tube: &Tube,
        sign: Sign,
        free_face: Face,
        fe: &FeSpec,
        parts: usize,
        alpha: f64,
    ) -> Result<FeModel, EigenError> {
        fe.validate()?;
        let (free_face, clamped_face) = (tag(free_face), tag(free_face.other()));
        let mesh = Self::mesh(tube, free_face, fe)?;
        let partition = if mesh.sector.is_some() || fe.mesh.is_none() {
            Partition::angular(&mesh, parts)?
        } else {
            Partition::bisection(&mesh, parts)?
        };
        let kind = match fe.element {
            Element::Mini => ElementKind::MiniCondensed,
            Element::TaylorHood => ElementKind::TaylorHood,
        };
        let material = ResidualStress {
            tube: *tube,
            potential: potential.clone(),
            alpha,
        };
        let mut problem = Problem::for_tube(mesh, kind, &material, partition, &[clamped_face])?;
        let penalty = match fe.element {
            Element::TaylorHood => fe.penalty.unwrap_or(DEFAULT_PENALTY) * tube.mu,
            Element::Mini => 0.0,
        };
        problem.set_penalty(penalty)?;
        Ok(FeModel {
            problem,
            material,
            sign,
            free_face,
            clamped_face,
            sector: fe.sector,
            mirror: fe.mirror,
            penalty,
        })
    }

    fn mesh(tube: &Tube, free_face: BoundaryTag, fe: &FeSpec) -> Result<Mesh, EigenError> {
        if let Some(path) = &fe.mesh {
            if fe.sector.is_some() || fe.grading.is_some() || fe.ntheta.is_some() {
                return Err(EigenError::Search("a mesh file cannot be combined with sector, grading or ntheta (they describe the generated mesh)".into()));
            }
            return Ok(gmsh::read_msh(path)?);
        }
        let mut spec = AnnulusMesh::new(tube, fe.mesh_n);
        if let Some(n) = fe.ntheta {
            spec = spec.ntheta(n);
        }
        if let Some(g) = fe.grading {
            spec = spec.graded(free_face, g);
        }
        if let Some(k) = fe.sector {
            let cut = if fe.mirror {
                CutCondition::Mirror
            } else {
                CutCondition::Periodic
            };
            spec = spec.sector(Sector::new(k, cut)?);
        }
        Ok(spec.build()?)
    }

    /// Sets the residual-stress amplitude (signed alpha).
    pub fn set_alpha(&mut self, alpha: f64) {
        self.material.alpha = alpha;
        self.problem.set_material(&self.material);
    }

    /// The number of pressure dofs (one per node): the negative eigenvalues of the saddle-point
    /// K while the ground state is stable.
    pub fn pressure_dofs(&self) -> usize {
        self.problem.frames.num_nodes
    }

    /// The wavenumbers the mesh holds are the multiples of this: 1 on the ring, k on a periodic
    /// sector 2 pi / k, k / 2 on a mirror one.
    pub fn mode_step(&self) -> usize {
        match self.sector {
            None => 1,
            Some(k) if self.mirror => (k / 2).max(1),
            Some(k) => k,
        }
    }

    /// The mesh in words (reports): the file, or "structured N x NT" with its grading and sector.
    pub fn describe_mesh(&self, fe: &FeSpec) -> String {
        match &fe.mesh {
            Some(f) => f.display().to_string(),
            None => {
                let mut d = format!("structured {} x {}", fe.mesh_n, self.free_face_edges());
                if let Some(g) = fe.grading {
                    d += &format!(", graded {g} toward the {} face", self.free_face.name());
                }
                if let Some(k) = fe.sector {
                    d += &format!(
                        ", {} sector 2pi/{k}",
                        if fe.mirror { "mirror" } else { "periodic" }
                    );
                }
                d
            }
        }
    }

    /// The number of mesh edges on the free face.
    pub fn free_face_edges(&self) -> usize {
        self.problem
            .mesh
            .facets
            .iter()
            .filter(|f| f.tag == self.free_face)
            .count()
    }

    /// Elements per wavelength of mode m along the free face.
    pub fn elements_per_wavelength(&self, m: u32) -> f64 {
        let n = self.free_face_edges() as f64;
        let span = self
            .problem
            .mesh
            .sector
            .map_or(std::f64::consts::TAU, |s| s.angle());
        n * std::f64::consts::TAU / span / m.max(1) as f64
    }
}
