//! The finite-element model of one scene problem: the mesh (structured annulus, optionally
//! graded toward the wrinkling face or a periodic sector, or a Gmsh file), the element, the
//! residually stressed material at amplitude alpha, and the clamped face (the one that does not
//! wrinkle, as in the Riccati `Faces::Clamped` reference), partitioned into one part per rank.
//! Each rank holds its part plus one ghost layer (a [`LocalMesh`] generated directly, or sent by
//! rank 0 from a mesh file) in a [`distributed::Assembler`](Assembler) with the global
//! numbering (a periodic sector's ghost layer reaches across its cuts); where the whole problem
//! is asked for (`--whole-problem`, for comparisons), every rank builds the whole problem.
//! `restube buckle` builds its branch problem the same way. Counts of the whole mesh are summed
//! over the ranks' own cells and dofs.

use super::EigenError;
use crate::distributed::{pieces, Assembler};
use crate::fem::{ElementKind, FaceProfile, Problem, ResidualStress};
use crate::mesh::{
    gmsh, AnnulusMesh, BoundaryTag, CutCondition, GlobalIds, LocalMesh, Mesh, Partition, Sector,
};
use crate::model::{Potential, Tube};
use crate::petsc::Petsc;
use crate::scene::{Element, FeSpec};
use crate::stability::{Face, Sign};
use std::collections::HashSet;

/// The FE problem on this rank (its piece, or the whole problem) in its assembler, the material
/// it was built with, and its faces.
pub struct FeModel {
    /// This rank's problem and its layout (K, M, vectors: [`Assembler::matrix`], ...).
    pub asm: Assembler,
    /// The global ids of the piece's vertices and cells (None: the whole problem, whose own
    /// numbering is the global one).
    pub ids: Option<GlobalIds>,
    /// Which path built the problem: "pieces", or "whole (why)".
    pub assembly: String,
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
    /// The generated ring or periodic sector (not a mirror sector, not a mesh file): its
    /// rotations make every wavy eigenvalue a cos/sin pair.
    pub rotation_symmetric: bool,
    /// Of the whole mesh: cells, pressure dofs (nodes), edges on the free face.
    num_cells: usize,
    pressure_dofs: usize,
    free_face_edges: usize,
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

/// Why a model is built whole on every rank, if it is: only when asked for (comparisons).
pub fn whole_reason(fe: &FeSpec, whole: bool) -> Option<&'static str> {
    (whole || fe.whole).then_some("asked for")
}

/// This rank's problem on its piece `piece` of the mesh (`tube`: check the piece's radii against
/// it) with the `clamped` face held and the divergence penalty, in an assembler with the global
/// numbering; the piece's global ids. An error on one rank is an error on every rank.
/// Collective.
pub fn piece_assembler(
    petsc: &Petsc,
    piece: LocalMesh,
    kind: ElementKind,
    material: &ResidualStress,
    clamped: BoundaryTag,
    tube: Option<&Tube>,
    penalty: f64,
) -> Result<(Assembler, GlobalIds), EigenError> {
    let problem = piece.frames().map_err(Into::into).and_then(|frames| {
        Problem::on_piece(
            piece.mesh,
            frames,
            kind,
            material,
            piece.partition,
            &[clamped],
            tube,
        )
    });
    let ids = piece.ids;
    let problem = problem.and_then(|mut p| p.set_penalty(penalty).map(|()| p));
    let status = problem.as_ref().map(|_| ()).map_err(|e| e.to_string());
    if let Some((rank, why)) = petsc.agree(status) {
        return Err(match problem {
            Err(e) => e.into(),
            Ok(_) => EigenError::Search(format!("rank {rank}: {why}")),
        });
    }
    let problem = problem?;
    Ok((Assembler::on_piece(petsc, problem, &ids)?, ids))
}

impl FeModel {
    /// Builds this rank's part of the mesh of `fe` (one part per rank) and sets the problem up at
    /// `alpha` (signed) with the non-wrinkling face clamped. On pieces (each rank generates its
    /// part plus a ghost layer, or rank 0 reads a mesh file and sends the parts) unless `whole`
    /// or `fe.whole` asks for the whole problem on every rank. Collective.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        petsc: &Petsc,
        potential: &Potential,
        tube: &Tube,
        sign: Sign,
        free_face: Face,
        fe: &FeSpec,
        alpha: f64,
        whole: bool,
    ) -> Result<FeModel, EigenError> {
        fe.validate()?;
        let (free_face, clamped_face) = (tag(free_face), tag(free_face.other()));
        let kind = match fe.element {
            Element::Mini => ElementKind::MiniCondensed,
            Element::TaylorHood => ElementKind::TaylorHood,
        };
        let material = ResidualStress {
            tube: *tube,
            potential: potential.clone(),
            alpha,
        };
        let penalty = match fe.element {
            Element::TaylorHood => fe.penalty.unwrap_or(DEFAULT_PENALTY) * tube.mu,
            Element::Mini => 0.0,
        };
        let ranks = petsc.size() as usize;
        let reason = whole_reason(fe, whole);
        let (asm, ids) = match reason {
            Some(_) => {
                let mesh = Self::mesh(tube, free_face, fe)?;
                // The pieces' partition (so the two paths number the dofs alike).
                let partition = if fe.mesh.is_none() {
                    Self::annulus(tube, free_face, fe)?.strip_partition(ranks)?
                } else if mesh.sector.is_some() {
                    Partition::angular(&mesh, ranks)?
                } else {
                    Partition::bisection(&mesh, ranks)?
                };
                let mut problem =
                    Problem::for_tube(mesh, kind, &material, partition, &[clamped_face])?;
                problem.set_penalty(penalty)?;
                (Assembler::new(petsc, problem)?, None)
            }
            None => {
                let piece = Self::piece(petsc, tube, (free_face, clamped_face), fe)?;
                // Every rank checks the same potential; a piece's own checks may fail on one.
                material.potential.validate(tube, alpha)?;
                let (asm, ids) = piece_assembler(
                    petsc,
                    piece,
                    kind,
                    &material,
                    clamped_face,
                    Some(tube),
                    penalty,
                )?;
                (asm, Some(ids))
            }
        };
        let assembly = match reason {
            None => "pieces".to_string(),
            Some(why) => format!("whole ({why})"),
        };
        let mut model = FeModel {
            asm,
            ids,
            assembly,
            material,
            sign,
            free_face,
            clamped_face,
            sector: fe.sector,
            mirror: fe.mirror,
            penalty,
            rotation_symmetric: fe.mesh.is_none() && !(fe.mirror && fe.sector.is_some()),
            num_cells: 0,
            pressure_dofs: 0,
            free_face_edges: 0,
        };
        model.count(petsc);
        Ok(model)
    }

    /// The whole-mesh counts from this rank's owned cells and dofs, summed. Collective.
    fn count(&mut self, petsc: &Petsc) {
        let p = self.asm.problem();
        let part = self.asm.part();
        let mine = |c: usize| p.partition.part_of_cell[c] == part;
        let cells = (0..p.mesh.num_cells()).filter(|&c| mine(c)).count();
        let nodes = self.asm.owned_nodes();
        // A boundary facet is an edge of one cell: counted by that cell's part.
        let owned_edges: HashSet<[usize; 2]> = p
            .mesh
            .cells
            .iter()
            .enumerate()
            .filter(|&(c, _)| mine(c))
            .flat_map(|(_, t)| (0..3).map(move |i| (t[i], t[(i + 1) % 3])))
            .map(|(a, b)| [a.min(b), a.max(b)])
            .collect();
        let free = p
            .mesh
            .facets
            .iter()
            .filter(|f| f.tag == self.free_face)
            .filter(|f| {
                let [a, b] = f.vertices;
                owned_edges.contains(&[a.min(b), a.max(b)])
            })
            .count();
        self.num_cells = petsc.sum(cells as f64) as usize;
        self.pressure_dofs = petsc.sum(nodes as f64) as usize;
        self.free_face_edges = petsc.sum(free as f64) as usize;
    }

    /// This rank's piece of the mesh of `fe`: generated directly (angular strips), or a mesh file
    /// read on rank 0 and sent out in parts (recursive bisection). Collective.
    fn piece(
        petsc: &Petsc,
        tube: &Tube,
        (free_face, clamped_face): (BoundaryTag, BoundaryTag),
        fe: &FeSpec,
    ) -> Result<LocalMesh, EigenError> {
        if let Some(path) = &fe.mesh {
            Self::check_file_spec(fe)?;
            // Rank 0 reads and checks the whole mesh (as the whole path does) before sending it.
            let whole = (petsc.rank() == 0).then(|| {
                let mesh = gmsh::read_msh(path)?;
                crate::mesh::validate::validate(&mesh, Some(tube))?;
                if !mesh.facets.iter().any(|f| f.tag == clamped_face) {
                    return Err(crate::mesh::MeshError::MissingFace(clamped_face.name()));
                }
                Ok(mesh)
            });
            let status = match &whole {
                Some(Err(e)) => Err(e.to_string()),
                _ => Ok(()),
            };
            if let Some((_, why)) = petsc.agree(status) {
                return Err(match whole {
                    Some(Err(e)) => e.into(),
                    _ => crate::mesh::MeshError::Read {
                        path: path.display().to_string(),
                        reason: why,
                    }
                    .into(),
                });
            }
            return Ok(pieces::distribute(petsc, whole, Partition::bisection)?);
        }
        let spec = Self::annulus(tube, free_face, fe)?;
        Ok(spec.build_part(petsc.size() as usize, petsc.rank() as usize)?)
    }

    /// This rank's problem (its piece, or the whole problem).
    pub fn problem(&self) -> &Problem {
        self.asm.problem()
    }

    /// The number of dofs of the whole problem.
    pub fn num_dofs(&self) -> usize {
        self.asm.num_global_dofs()
    }

    /// The number of cells of the whole mesh.
    pub fn num_cells(&self) -> usize {
        self.num_cells
    }

    /// The global id of this rank's vertex `v`.
    pub fn vertex_id(&self, v: usize) -> usize {
        self.ids.as_ref().map_or(v, |ids| ids.vertex[v])
    }

    /// The global id of this rank's cell `c`.
    pub fn cell_id(&self, c: usize) -> usize {
        self.ids.as_ref().map_or(c, |ids| ids.cell[c])
    }

    /// Whether this rank's cell `c` is one of its own (not of the ghost layer, or another part's).
    pub fn owns_cell(&self, c: usize) -> bool {
        self.problem().partition.part_of_cell[c] == self.asm.part()
    }

    /// u_R on the free face of the whole mesh for the distributed state `x`, on every rank (each
    /// rank's face vertices of its own cells gathered, each vertex once). Collective.
    pub fn face_profile(&mut self, x: &crate::petsc::Vector) -> Result<FaceProfile, EigenError> {
        let values = self.asm.local_values(x)?;
        let (p, petsc) = (self.problem(), self.asm.petsc());
        let samples = p.face_samples(&values, self.free_face);
        let (mine, status) = match samples {
            Ok(s) => (s, Ok(())),
            Err(e) => (Vec::new(), Err(e.to_string())),
        };
        if let Some((rank, why)) = petsc.agree(status) {
            return Err(EigenError::Search(format!("rank {rank}: {why}")));
        }
        // A vertex only of the ghost layer's outer cells has no values here (NaN): it is
        // another rank's.
        let flat: Vec<f64> = mine
            .iter()
            .filter(|s| s.2.is_finite())
            .flat_map(|&(v, t, u)| [self.vertex_id(v) as f64, t, u])
            .collect();
        let mut all: Vec<[f64; 3]> = petsc
            .gather(&flat, true)
            .chunks_exact(3)
            .map(|w| [w[0], w[1], w[2]])
            .collect();
        all.sort_by(|a, b| a[0].total_cmp(&b[0]));
        all.dedup_by(|a, b| a[0] == b[0]);
        Ok(FaceProfile::from_samples(
            all.into_iter().map(|w| (w[1], w[2])).collect(),
            p.mesh.sector,
            self.free_face,
        )?)
    }

    fn check_file_spec(fe: &FeSpec) -> Result<(), EigenError> {
        if fe.sector.is_some() || fe.grading.is_some() || fe.ntheta.is_some() {
            return Err(EigenError::Search("a mesh file cannot be combined with sector, grading or ntheta (they describe the generated mesh)".into()));
        }
        Ok(())
    }

    fn annulus(
        tube: &Tube,
        free_face: BoundaryTag,
        fe: &FeSpec,
    ) -> Result<AnnulusMesh, EigenError> {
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
        Ok(spec)
    }

    fn mesh(tube: &Tube, free_face: BoundaryTag, fe: &FeSpec) -> Result<Mesh, EigenError> {
        if let Some(path) = &fe.mesh {
            Self::check_file_spec(fe)?;
            return Ok(gmsh::read_msh(path)?);
        }
        Ok(Self::annulus(tube, free_face, fe)?.build()?)
    }

    /// Sets the residual-stress amplitude (signed alpha).
    pub fn set_alpha(&mut self, alpha: f64) {
        self.material.alpha = alpha;
        self.asm.set_material(&self.material);
    }

    /// The number of pressure dofs (one per node): the negative eigenvalues of the saddle-point
    /// K while the ground state is stable.
    pub fn pressure_dofs(&self) -> usize {
        self.pressure_dofs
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
        self.free_face_edges
    }

    /// Elements per wavelength of mode m along the free face.
    pub fn elements_per_wavelength(&self, m: u32) -> f64 {
        let n = self.free_face_edges as f64;
        let span = self
            .problem()
            .mesh
            .sector
            .map_or(std::f64::consts::TAU, |s| s.angle());
        n * std::f64::consts::TAU / span / m.max(1) as f64
    }
}
