//! One discrete problem: mesh + element + material + clamped faces, and its assembly.
//!
//! ```text
//! R(x) = dPi/dx,   K(x) = d^2 Pi/dx^2,   M = ∫ u . v,   Pi = Σ_T Pi_T
//! ```
//! Dirichlet conditions (clamped faces, mirror cuts) are applied symmetrically: the rows and
//! columns of constrained dofs are dropped from every element contribution, and the owning part
//! adds `dirichlet_diagonal` on their diagonal; their residual entries are zero. The state must
//! already hold the prescribed values on constrained dofs (zero for a clamped face), so a Newton
//! update there is zero. K stays symmetric, which the eigen and inertia work needs.
//!
//! Every assembly takes `part`: `None` assembles everything, `Some(p)` only the cells of part
//! `p` (and the Dirichlet diagonal of dofs `p` owns); the sum over parts is the serial result.

use super::dofmap::{DofMap, ElementKind};
use super::material::{MaterialField, PointMaterial, ResidualStress};
use super::mini::{self, MiniMoments};
use super::quadrature::{point, DEGREE6};
use super::simplex::CellGeometry;
use super::target::{CsrPattern, DofValues, MatrixTarget, VectorTarget};
use super::taylor_hood::{self, NQ};
use super::FemError;
use crate::mesh::{validate, BoundaryTag, Mesh, NodeFrames, Partition};

/// Material data cached per cell (it does not depend on the state).
#[derive(Debug, Clone)]
enum Cache {
    Mini(Vec<MiniMoments>),
    TaylorHood(Vec<[PointMaterial; NQ]>),
}

/// Strain energy ∫W(F) and Lagrangian Pi = ∫W(F) - ∫p(det F - 1) of a state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Energy {
    pub strain: f64,
    pub lagrangian: f64,
}

/// How far a state is from inverting or losing volume, over (part of) the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deformation {
    /// The smallest det F at any quadrature point (degree 6; Mini with its bubble).
    pub min_det: f64,
    /// The largest cell-wise volume error |(1/|T|) ∫_T det F - 1| (exactly incompressible: 0).
    pub max_volume_error: f64,
}

impl Deformation {
    /// The identity of [`Deformation::combine`].
    pub const NONE: Deformation = Deformation {
        min_det: f64::INFINITY,
        max_volume_error: 0.0,
    };

    /// The worse of two (e.g. two parts).
    pub fn combine(self, o: Deformation) -> Deformation {
        Deformation {
            min_det: self.min_det.min(o.min_det),
            max_volume_error: self.max_volume_error.max(o.max_volume_error),
        }
    }
}

/// Discretisation errors against an exact solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorNorms {
    /// ||u_h - u||_L2.
    pub u_l2: f64,
    /// |u_h - u|_H1 = ||grad(u_h - u)||_L2.
    pub u_h1: f64,
    /// ||q_h - q||_L2.
    pub q_l2: f64,
}

/// A mesh, an element and a material, ready to assemble.
#[derive(Debug, Clone)]
pub struct Problem {
    pub mesh: Mesh,
    pub frames: NodeFrames,
    pub partition: Partition,
    pub dofs: DofMap,
    /// The value put on the diagonal of constrained rows (1 for the tangent; use 0 in M for
    /// a generalized eigenproblem whose constrained modes should be infinite).
    pub dirichlet_diagonal: f64,
    mu: f64,
    /// kappa of the Taylor–Hood divergence penalty kappa/2 ∫ (det F - 1)^2 (0: none).
    penalty: f64,
    geometry: Vec<CellGeometry>,
    cache: Cache,
    constrained: Vec<bool>,
    /// Per cell, bit i set when local dof i is constrained.
    cell_mask: Vec<u16>,
    cells_of_part: Vec<Vec<usize>>,
}

impl Problem {
    /// Validates the mesh, numbers the dofs over `partition`, and caches the material.
    pub fn new(
        mesh: Mesh,
        kind: ElementKind,
        material: &dyn MaterialField,
        partition: Partition,
        clamped: &[BoundaryTag],
    ) -> Result<Self, FemError> {
        validate::validate(&mesh, None)?;
        for &t in clamped {
            if !mesh.facets.iter().any(|f| f.tag == t) {
                return Err(FemError::Clamp(t.name()));
            }
        }
        let frames = NodeFrames::new(&mesh)?;
        Problem::build(mesh, frames, kind, material, partition, clamped)
    }

    /// The problem on one part's piece of a mesh ([`crate::mesh::LocalMesh`]: its `mesh`,
    /// `frames` ([`crate::mesh::LocalMesh::frames`]) and `partition`), numbered on the piece
    /// alone (part p's dofs after those the piece sees of parts < p); assemble with
    /// `part = Some(p)`. Only the checks a piece can make are made (cells, facets on its
    /// boundary, and with `tube` the face radii); a piece need not touch a clamped face.
    /// `distributed::Assembler::on_piece` gives it the global numbering.
    pub fn on_piece(
        mesh: Mesh,
        frames: NodeFrames,
        kind: ElementKind,
        material: &dyn MaterialField,
        partition: Partition,
        clamped: &[BoundaryTag],
        tube: Option<&crate::model::Tube>,
    ) -> Result<Self, FemError> {
        validate::validate_cells(&mesh)?;
        if let Some(tube) = tube {
            validate::check_radii(&mesh, tube)?;
        }
        if frames.node_of_vertex.len() != mesh.num_vertices() {
            return Err(FemError::Unsupported(
                "the piece's node frames are not those of its mesh",
            ));
        }
        Problem::build(mesh, frames, kind, material, partition, clamped)
    }

    /// Numbers the dofs, finds the constrained ones and caches geometry and material.
    fn build(
        mesh: Mesh,
        frames: NodeFrames,
        kind: ElementKind,
        material: &dyn MaterialField,
        partition: Partition,
        clamped: &[BoundaryTag],
    ) -> Result<Self, FemError> {
        let dofs = DofMap::new(&mesh, &frames, kind, &partition)?;
        let mut constrained = vec![false; dofs.num_dofs];
        for d in dofs.constrained(&mesh, &frames, clamped) {
            constrained[d] = true;
        }
        let cell_mask = (0..mesh.num_cells())
            .map(|c| {
                dofs.cell(c).iter().enumerate().fold(0u16, |m, (i, &d)| {
                    if constrained[d] {
                        m | 1 << i
                    } else {
                        m
                    }
                })
            })
            .collect();
        let geometry = (0..mesh.num_cells())
            .map(|c| CellGeometry::new(&mesh.cell_points(c)))
            .collect();
        let cells_of_part = (0..partition.parts)
            .map(|p| partition.cells_of(p))
            .collect();
        let mut problem = Problem {
            mesh,
            frames,
            partition,
            dofs,
            dirichlet_diagonal: 1.0,
            mu: material.mu(),
            penalty: 0.0,
            geometry,
            cache: Cache::Mini(Vec::new()),
            constrained,
            cell_mask,
            cells_of_part,
        };
        problem.set_material(material);
        Ok(problem)
    }

    /// The residually stressed tube problem: also checks that the mesh's faces lie at the
    /// tube's radii and that the potential describes the tube.
    pub fn for_tube(
        mesh: Mesh,
        kind: ElementKind,
        material: &ResidualStress,
        partition: Partition,
        clamped: &[BoundaryTag],
    ) -> Result<Self, FemError> {
        material
            .potential
            .validate(&material.tube, material.alpha)?;
        validate::validate(&mesh, Some(&material.tube))?;
        Problem::new(mesh, kind, material, partition, clamped)
    }

    /// Renumbers dof `d` as `new_of_old[d]` (a permutation; see [`DofMap::renumber`]): part
    /// `part` then owns `owned`. For a problem on a piece of a mesh given its global order.
    pub fn renumber(&mut self, new_of_old: &[usize], part: usize, owned: std::ops::Range<usize>) {
        self.dofs
            .renumber(new_of_old, part, owned, &self.partition.part_of_cell);
        let mut constrained = vec![false; self.constrained.len()];
        for (d, &c) in self.constrained.iter().enumerate() {
            constrained[new_of_old[d]] = c;
        }
        self.constrained = constrained;
    }

    /// Recomputes the cached material (e.g. a new alpha).
    pub fn set_material(&mut self, material: &dyn MaterialField) {
        self.mu = material.mu();
        let pts = |c: usize| self.mesh.cell_points(c);
        self.cache = match self.dofs.kind {
            ElementKind::Mini | ElementKind::MiniCondensed => Cache::Mini(
                (0..self.mesh.num_cells())
                    .map(|c| MiniMoments::new(&pts(c), &self.geometry[c], material))
                    .collect(),
            ),
            ElementKind::TaylorHood => Cache::TaylorHood(
                (0..self.mesh.num_cells())
                    .map(|c| taylor_hood::qp_material(&pts(c), material))
                    .collect(),
            ),
        };
    }

    /// Adds the augmented-Lagrangian term `kappa/2 ∫ (det F - 1)^2` to Pi (Taylor–Hood only; 0
    /// removes it). It vanishes on incompressible fields, so it changes no continuous solution;
    /// its tangent at u = 0 is `kappa ∫ div u div v`, which stiffens the weakly divergence-free
    /// P2 fields whose local dilations otherwise carry the negative energy `1/2 tr(tau) |div u|^2`.
    pub fn set_penalty(&mut self, kappa: f64) -> Result<(), FemError> {
        if !(kappa.is_finite() && kappa >= 0.0) {
            return Err(FemError::Unsupported(
                "the divergence penalty must be finite and >= 0",
            ));
        }
        if kappa > 0.0 && self.kind() != ElementKind::TaylorHood {
            return Err(FemError::Unsupported(
                "the divergence penalty is implemented for the Taylor-Hood element only",
            ));
        }
        self.penalty = kappa;
        Ok(())
    }

    /// The divergence penalty kappa (0: none).
    pub fn penalty(&self) -> f64 {
        self.penalty
    }

    pub fn kind(&self) -> ElementKind {
        self.dofs.kind
    }

    pub fn num_dofs(&self) -> usize {
        self.dofs.num_dofs
    }

    /// Removes the rigid rotation of a full annulus, the near-zero ("Goldstone") mode of its
    /// wrinkled states, by holding the tangential displacement `u . e_Theta = u_y` on the ray
    /// Theta = 0 (its vertices, and its edges for Taylor–Hood). Reflection-symmetric states
    /// (`u_R` even in Theta) have `u_Theta = 0` there already, so they are unchanged; the
    /// rotated copies of a pattern are excluded. Returns the number of held dofs (an error if
    /// the mesh has no vertex on the ray, or is a sector). Call before assembling.
    pub fn fix_rotation(&mut self) -> Result<usize, FemError> {
        let held = self.fix_rotation_of_piece()?;
        if held == 0 {
            return Err(FemError::Unsupported(
                "no mesh vertex lies on the ray Theta = 0 to fix the rotation",
            ));
        }
        Ok(held)
    }

    /// [`Problem::fix_rotation`] on a piece of the mesh, which may hold none of the ray (0 held
    /// dofs: the caller checks that some piece holds it).
    pub fn fix_rotation_of_piece(&mut self) -> Result<usize, FemError> {
        if self.mesh.sector.is_some() {
            return Err(FemError::Unsupported(
                "a sector has no rigid rotation to fix",
            ));
        }
        let on_ray: Vec<bool> = self
            .mesh
            .points
            .iter()
            .map(|p| p[0] > 0.0 && p[1].abs() <= 1e-12 * p[0])
            .collect();
        let mut held: Vec<usize> = (0..self.mesh.num_vertices())
            .filter(|&v| on_ray[v])
            .map(|v| self.dofs.node_dof[self.frames.node_of_vertex[v]] + 1)
            .collect();
        for (e, &[a, b]) in self.dofs.edges.iter().enumerate() {
            if on_ray[a] && on_ray[b] {
                held.push(self.dofs.edge_dof[self.dofs.edge_node_of_edge[e]] + 1);
            }
        }
        for &d in &held {
            self.constrained[d] = true;
        }
        for (c, mask) in self.cell_mask.iter_mut().enumerate() {
            for (i, &d) in self.dofs.cell(c).iter().enumerate() {
                if self.constrained[d] {
                    *mask |= 1 << i;
                }
            }
        }
        Ok(held.len())
    }

    /// The constrained dofs, sorted.
    pub fn constrained_dofs(&self) -> Vec<usize> {
        (0..self.num_dofs())
            .filter(|&d| self.constrained[d])
            .collect()
    }

    /// The sparsity pattern of K and M (all couplings of each cell's dofs, and the diagonal).
    ///
    /// Built from the dof -> cells adjacency; consecutive dofs of one entity (a node's ux, uy, q)
    /// touch the same cells and share their row, which is computed once.
    pub fn pattern(&self) -> CsrPattern {
        let n = self.num_dofs();
        let nl = self.kind().local_dofs();
        let adjacency = self.cells_of_dofs();
        let mut row_ptr = Vec::with_capacity(n + 1);
        let mut col = Vec::with_capacity(n * 4 * nl);
        let mut scratch = Vec::with_capacity(16 * nl);
        row_ptr.push(0);
        for d in 0..n {
            if d > 0 && adjacency.same_cells(d - 1, d) {
                let (a, b) = (row_ptr[d - 1], row_ptr[d]);
                col.extend_from_within(a..b);
            } else {
                col.extend_from_slice(adjacency.row(self, d, &mut scratch));
            }
            row_ptr.push(col.len());
        }
        CsrPattern { row_ptr, col }
    }

    /// The cells of each dof, for the pattern's rows one at a time ([`CellsOfDofs::row`]) without
    /// the whole pattern: 4 B per cell dof and 8 B per dof.
    pub fn cells_of_dofs(&self) -> CellsOfDofs {
        let n = self.num_dofs();
        let nc = self.mesh.num_cells();
        assert!(u32::try_from(nc).is_ok(), "{nc} cells exceed u32");
        let mut start = vec![0usize; n + 1];
        for &d in &self.dofs.cell_dofs {
            start[d as usize + 1] += 1;
        }
        for d in 0..n {
            start[d + 1] += start[d];
        }
        let mut fill = start.clone();
        let mut cells = vec![0u32; start[n]];
        for c in 0..nc {
            for &d in self.dofs.cell(c).iter() {
                cells[fill[d]] = c as u32;
                fill[d] += 1;
            }
        }
        CellsOfDofs { start, cells }
    }

    fn cells(&self, part: Option<usize>) -> Result<Box<dyn Iterator<Item = usize> + '_>, FemError> {
        match part {
            None => Ok(Box::new(0..self.mesh.num_cells())),
            Some(p) if p < self.partition.parts => {
                Ok(Box::new(self.cells_of_part[p].iter().copied()))
            }
            Some(p) => Err(FemError::Part {
                part: p,
                parts: self.partition.parts,
            }),
        }
    }

    fn check_state<X: DofValues + ?Sized>(&self, x: &X) -> Result<(), FemError> {
        if x.num_dofs() != self.num_dofs() {
            return Err(FemError::StateLength {
                got: x.num_dofs(),
                expected: self.num_dofs(),
            });
        }
        Ok(())
    }

    /// Gathers cell `c`'s local state in Cartesian components.
    #[inline(always)]
    fn gather<const N: usize, X: DofValues + ?Sized>(&self, c: usize, x: &X) -> [f64; N] {
        let dofs = self.dofs.cell(c);
        let mut ue: [f64; N] = std::array::from_fn(|i| x.value(dofs[i]));
        if self.dofs.rotated[c] {
            self.rotate_vec(c, &mut ue, false);
        }
        ue
    }

    /// The local state of cell `c` (zero without a state: mass and load).
    #[inline(always)]
    fn local_state<const N: usize, X: DofValues + ?Sized>(
        &self,
        c: usize,
        x: Option<&X>,
    ) -> [f64; N] {
        x.map_or([0.0; N], |x| self.gather::<N, X>(c, x))
    }

    /// Slot-wise `v <- Q v` (`transpose = false`) or `v <- Q^T v` for the cell's frames.
    fn rotate_vec<const N: usize>(&self, c: usize, v: &mut [f64; N], transpose: bool) {
        for (s, &phi) in self.dofs.slot_angles(c).iter().enumerate() {
            if phi != 0.0 {
                let (sn, cs) = phi.sin_cos();
                let sn = if transpose { -sn } else { sn };
                let (a, b) = (v[2 * s], v[2 * s + 1]);
                v[2 * s] = cs * a - sn * b;
                v[2 * s + 1] = sn * a + cs * b;
            }
        }
    }

    /// `K <- T^T K T` with T the block-diagonal slot rotations.
    fn rotate_mat<const N: usize, const NN: usize>(&self, c: usize, k: &mut [f64; NN]) {
        for (s, &phi) in self.dofs.slot_angles(c).iter().enumerate() {
            if phi != 0.0 {
                let (sn, cs) = phi.sin_cos();
                for j in 0..N {
                    // rows: Q^T
                    let (a, b) = (k[2 * s * N + j], k[(2 * s + 1) * N + j]);
                    k[2 * s * N + j] = cs * a + sn * b;
                    k[(2 * s + 1) * N + j] = -sn * a + cs * b;
                }
                for i in 0..N {
                    // columns: Q
                    let (a, b) = (k[i * N + 2 * s], k[i * N + 2 * s + 1]);
                    k[i * N + 2 * s] = cs * a + sn * b;
                    k[i * N + 2 * s + 1] = -sn * a + cs * b;
                }
            }
        }
    }

    fn assemble_vector<const N: usize, X: DofValues + ?Sized, V: VectorTarget + ?Sized>(
        &self,
        x: Option<&X>,
        part: Option<usize>,
        out: &mut V,
        kernel: impl Fn(usize, &[f64; N], &mut [f64; N]),
    ) -> Result<(), FemError> {
        let mut re = [0.0; N];
        for c in self.cells(part)? {
            kernel(c, &self.local_state::<N, X>(c, x), &mut re);
            if self.dofs.rotated[c] {
                self.rotate_vec(c, &mut re, true);
            }
            let mask = self.cell_mask[c];
            if mask != 0 {
                for (i, r) in re.iter_mut().enumerate() {
                    if mask & (1 << i) != 0 {
                        *r = 0.0;
                    }
                }
            }
            out.add_vector(&self.dofs.cell(c), &re);
        }
        Ok(())
    }

    fn assemble_matrix<
        const N: usize,
        const NN: usize,
        X: DofValues + ?Sized,
        M: MatrixTarget + ?Sized,
    >(
        &self,
        x: Option<&X>,
        part: Option<usize>,
        out: &mut M,
        diagonal: f64,
        kernel: impl Fn(usize, &[f64; N], &mut [f64; NN]),
    ) -> Result<(), FemError> {
        let mut ke = [0.0; NN];
        for c in self.cells(part)? {
            kernel(c, &self.local_state::<N, X>(c, x), &mut ke);
            if self.dofs.rotated[c] {
                self.rotate_mat::<N, NN>(c, &mut ke);
            }
            let mask = self.cell_mask[c];
            if mask != 0 {
                for i in 0..N {
                    for j in 0..N {
                        if mask & (1 << i | 1 << j) != 0 {
                            ke[i * N + j] = 0.0;
                        }
                    }
                }
            }
            let dofs = self.dofs.cell(c);
            out.add_matrix(&dofs, &dofs, &ke);
        }
        let range = match part {
            None => 0..self.num_dofs(),
            Some(p) => self.dofs.owned[p].clone(),
        };
        for d in range.filter(|&d| self.constrained[d]) {
            out.add_matrix(&[d], &[d], &[diagonal]);
        }
        Ok(())
    }

    /// Adds the residual R(x) = dPi/dx of (part of) the mesh to `out`.
    ///
    /// `x` is the whole state, or (with `part = Some(p)`) part `p`'s owned and ghost values.
    pub fn residual<X: DofValues + ?Sized, V: VectorTarget + ?Sized>(
        &self,
        x: &X,
        part: Option<usize>,
        out: &mut V,
    ) -> Result<(), FemError> {
        self.check_state(x)?;
        match &self.cache {
            Cache::Mini(m) if self.kind() == ElementKind::MiniCondensed => self
                .assemble_vector::<{ mini::NC }, X, V>(Some(x), part, out, |c, ue, re| {
                    mini::condensed_residual(&self.geometry[c], &m[c], ue, re)
                }),
            Cache::Mini(m) => {
                self.assemble_vector::<{ mini::N }, X, V>(Some(x), part, out, |c, ue, re| {
                    mini::residual(&self.geometry[c], &m[c], ue, re)
                })
            }
            Cache::TaylorHood(m) => {
                self.assemble_vector::<{ taylor_hood::N }, X, V>(Some(x), part, out, |c, ue, re| {
                    taylor_hood::residual(&self.geometry[c], &m[c], self.penalty, ue, re)
                })
            }
        }
    }

    /// Adds the consistent tangent K(x) = d^2 Pi/dx^2 (symmetric) to `out`.
    pub fn tangent<X: DofValues + ?Sized, M: MatrixTarget + ?Sized>(
        &self,
        x: &X,
        part: Option<usize>,
        out: &mut M,
    ) -> Result<(), FemError> {
        self.tangent_then(x, part, out, |_, _, _| {})
    }

    /// Adds the block preconditioner's matrix at `x` to `out`: each cell's tangent with its
    /// couplings between displacement and pressure dropped, its displacement block augmented by
    /// `gamma ∫ div u div v` and its pressure block `C_T` (Mini's condensed bubble: `C_T <= 0`;
    /// Taylor–Hood: 0) replaced by `M_p,T / mu_eff - C_T`, so that
    ///
    /// ```text
    /// P = diag(K_uu + gamma D, M_p / mu_eff - C)      (-S = B K_uu^-1 B^T - C ~ M_p / mu - C)
    /// ```
    /// (`M_p` the P1 pressure mass matrix, exact: |T|(1 + δ_cd)/12). K's displacement block alone
    /// is indefinite (at u = 0 and alpha = 0 it is `mu ∫ 2 ε(u):ε(v) - div u div v`); with
    /// `gamma = mu` it becomes `2 mu ε:ε` there, positive definite on a clamped tube, and keeps
    /// the residual stress's anisotropy. P is symmetric, and positive definite wherever
    /// `K_uu + gamma D` is (MINRES needs it); for a stable state and an inf-sup stable element,
    /// `P^-1 K` has eigenvalues bounded independently of the mesh (Mardal and Winther, 2011).
    pub fn block_preconditioner<X: DofValues + ?Sized, M: MatrixTarget + ?Sized>(
        &self,
        x: &X,
        part: Option<usize>,
        gamma: f64,
        mu_eff: f64,
        out: &mut M,
    ) -> Result<(), FemError> {
        let slots = self.kind().slots();
        self.tangent_then(x, part, out, |c, ke, n| {
            let area = self.geometry[c].area;
            let np = n - 3; // the pressure's three vertex values are the last local dofs
            for i in 0..np {
                for j in np..n {
                    ke[i * n + j] = 0.0;
                    ke[j * n + i] = 0.0;
                }
            }
            for a in 0..3 {
                for b in 0..3 {
                    let m = if a == b { area / 6.0 } else { area / 12.0 };
                    let k = (np + a) * n + np + b;
                    ke[k] = m / mu_eff - ke[k];
                }
            }
            for (l, w) in DEGREE6.iter() {
                let g = self.shape_grads(c, l);
                for s in 0..slots {
                    for t in 0..slots {
                        for i in 0..2 {
                            for j in 0..2 {
                                ke[(2 * s + i) * n + 2 * t + j] +=
                                    gamma * w * area * g[s][i] * g[t][j];
                            }
                        }
                    }
                }
            }
        })
    }

    /// The tangent's element matrices, each changed by `modify(cell, ke, N)` (in the element's
    /// own frame, before rotation and constraints), added to `out`.
    fn tangent_then<X: DofValues + ?Sized, M: MatrixTarget + ?Sized>(
        &self,
        x: &X,
        part: Option<usize>,
        out: &mut M,
        modify: impl Fn(usize, &mut [f64], usize),
    ) -> Result<(), FemError> {
        self.check_state(x)?;
        let d = self.dirichlet_diagonal;
        match &self.cache {
            Cache::Mini(m) if self.kind() == ElementKind::MiniCondensed => self
                .assemble_matrix::<{ mini::NC }, { mini::NC * mini::NC }, X, M>(
                    Some(x),
                    part,
                    out,
                    d,
                    |c, ue, ke| {
                        mini::condensed_tangent(&self.geometry[c], &m[c], ue, ke);
                        modify(c, ke, mini::NC)
                    },
                ),
            Cache::Mini(m) => self.assemble_matrix::<{ mini::N }, { mini::N * mini::N }, X, M>(
                Some(x),
                part,
                out,
                d,
                |c, ue, ke| {
                    mini::tangent(&self.geometry[c], &m[c], ue, ke);
                    modify(c, ke, mini::N)
                },
            ),
            Cache::TaylorHood(m) => self
                .assemble_matrix::<{ taylor_hood::N }, { taylor_hood::N * taylor_hood::N }, X, M>(
                    Some(x),
                    part,
                    out,
                    d,
                    |c, ue, ke| {
                        taylor_hood::tangent(&self.geometry[c], &m[c], self.penalty, ue, ke);
                        modify(c, ke, taylor_hood::N)
                    },
                ),
        }
    }

    /// Adds the displacement mass matrix ∫ u . v (zero pressure block; `diagonal` on
    /// constrained rows) to `out`.
    pub fn mass<M: MatrixTarget + ?Sized>(
        &self,
        part: Option<usize>,
        diagonal: f64,
        out: &mut M,
    ) -> Result<(), FemError> {
        match self.kind() {
            ElementKind::Mini => self.assemble_matrix::<{ mini::N }, { mini::N * mini::N }, [f64], M>(
                None,
                part,
                out,
                diagonal,
                |c, _, me| mini::mass(&self.geometry[c], me),
            ),
            ElementKind::MiniCondensed => self.assemble_matrix::<{ mini::NC }, { mini::NC * mini::NC }, [f64], M>(
                None,
                part,
                out,
                diagonal,
                |c, _, me| mini::condensed_mass(&self.geometry[c], me),
            ),
            ElementKind::TaylorHood => self
                .assemble_matrix::<{ taylor_hood::N }, { taylor_hood::N * taylor_hood::N }, [f64], M>(
                    None,
                    part,
                    out,
                    diagonal,
                    |c, _, me| taylor_hood::mass(&self.geometry[c], me),
                ),
        }
    }

    /// The pressure dofs (each node's q), sorted.
    pub fn pressure_dofs(&self) -> Vec<usize> {
        let mut q: Vec<usize> = self.dofs.node_dof.iter().map(|&d| d + 2).collect();
        q.sort_unstable();
        q
    }

    /// Adds the load vector ∫ b . v of a body force b(X) (degree-6 quadrature) to `out`.
    /// For [`ElementKind::MiniCondensed`] only the P1 share is assembled (the stationary bubble
    /// of the condensed element does not include a load): use [`ElementKind::Mini`] with loads.
    pub fn load<V: VectorTarget + ?Sized>(
        &self,
        b: impl Fn([f64; 2]) -> [f64; 2],
        part: Option<usize>,
        out: &mut V,
    ) -> Result<(), FemError> {
        let kernel = |c: usize, fe: &mut [f64]| {
            let geo = &self.geometry[c];
            let p = self.mesh.cell_points(c);
            fe.iter_mut().for_each(|v| *v = 0.0);
            for (l, w) in DEGREE6.iter() {
                let f = b(point(&p, l));
                let w = w * geo.area;
                let phi = self.shape_values(l);
                for (s, ph) in phi.iter().enumerate().take(self.kind().slots()) {
                    fe[2 * s] -= w * ph * f[0];
                    fe[2 * s + 1] -= w * ph * f[1];
                }
            }
        };
        // The load enters the residual with a minus sign (Pi - ∫ b.u); returned as +∫ b.v.
        let flip = |c: usize, _ue: &[f64], re: &mut [f64]| {
            kernel(c, re);
            re.iter_mut().for_each(|v| *v = -*v);
        };
        match self.kind() {
            ElementKind::Mini => {
                self.assemble_vector::<{ mini::N }, [f64], V>(None, part, out, |c, ue, re| {
                    flip(c, ue, re)
                })
            }
            ElementKind::MiniCondensed => {
                self.assemble_vector::<{ mini::NC }, [f64], V>(None, part, out, |c, ue, re| {
                    flip(c, ue, re)
                })
            }
            ElementKind::TaylorHood => self.assemble_vector::<{ taylor_hood::N }, [f64], V>(
                None,
                part,
                out,
                |c, ue, re| flip(c, ue, re),
            ),
        }
    }

    /// Displacement shape values at barycentric `l` (4 for Mini, 6 for Taylor–Hood; padded).
    fn shape_values(&self, l: &[f64; 3]) -> [f64; 6] {
        match self.kind() {
            ElementKind::Mini | ElementKind::MiniCondensed => {
                let s = mini::shape(l);
                [s[0], s[1], s[2], s[3], 0.0, 0.0]
            }
            ElementKind::TaylorHood => taylor_hood::shape(l),
        }
    }

    /// Displacement shape gradients at barycentric `l` (padded like [`Self::shape_values`]).
    fn shape_grads(&self, c: usize, l: &[f64; 3]) -> [[f64; 2]; 6] {
        let geo = &self.geometry[c];
        match self.kind() {
            ElementKind::Mini | ElementKind::MiniCondensed => {
                let g = mini::shape_grad(geo, l);
                [g[0], g[1], g[2], g[3], [0.0; 2], [0.0; 2]]
            }
            ElementKind::TaylorHood => taylor_hood::shape_grad(geo, l),
        }
    }

    /// Strain energy and Lagrangian of state `x`.
    pub fn energy(&self, x: &[f64]) -> Result<Energy, FemError> {
        self.energy_of_part(x, None)
    }

    /// The energies of the cells of `part` (all cells for `None`); they add up over parts.
    pub fn energy_of_part<X: DofValues + ?Sized>(
        &self,
        x: &X,
        part: Option<usize>,
    ) -> Result<Energy, FemError> {
        self.check_state(x)?;
        let mut e = Energy {
            strain: 0.0,
            lagrangian: 0.0,
        };
        for c in self.cells(part)? {
            let (w, pi) = match &self.cache {
                Cache::Mini(m) if self.kind() == ElementKind::MiniCondensed => {
                    mini::condensed_energy(
                        &self.geometry[c],
                        &m[c],
                        self.mu,
                        &self.gather::<{ mini::NC }, X>(c, x),
                    )
                }
                Cache::Mini(m) => mini::energy(
                    &self.geometry[c],
                    &m[c],
                    self.mu,
                    &self.gather::<{ mini::N }, X>(c, x),
                ),
                Cache::TaylorHood(m) => {
                    let ue = self.gather::<{ taylor_hood::N }, X>(c, x);
                    taylor_hood::energy(&self.geometry[c], &m[c], self.mu, self.penalty, &ue)
                }
            };
            e.strain += w;
            e.lagrangian += pi;
        }
        Ok(e)
    }

    /// det F at the degree-6 points and the volume error of the cells of `part` (all cells for
    /// `None`) at state `x`.
    pub fn deformation<X: DofValues + ?Sized>(
        &self,
        x: &X,
        part: Option<usize>,
    ) -> Result<Deformation, FemError> {
        self.check_state(x)?;
        let det = |f: [f64; 4]| f[0] * f[3] - f[1] * f[2];
        let mut d = Deformation::NONE;
        for c in self.cells(part)? {
            let geo = &self.geometry[c];
            // The displacement slots of the cell (Mini: 3 vertices + bubble; Taylor–Hood: 6).
            let (ue, grads): ([f64; 15], fn(&CellGeometry, &[f64; 3]) -> [[f64; 2]; 6]) =
                match &self.cache {
                    Cache::Mini(m) => {
                        let full = if self.kind() == ElementKind::MiniCondensed {
                            mini::expand(geo, &m[c], &self.gather::<{ mini::NC }, X>(c, x))
                        } else {
                            self.gather::<{ mini::N }, X>(c, x)
                        };
                        let mut v = [0.0; 15];
                        v[..8].copy_from_slice(&full[..8]);
                        (v, |g, l| {
                            let s = mini::shape_grad(g, l);
                            [s[0], s[1], s[2], s[3], [0.0; 2], [0.0; 2]]
                        })
                    }
                    Cache::TaylorHood(_) => (
                        self.gather::<{ taylor_hood::N }, X>(c, x),
                        taylor_hood::shape_grad,
                    ),
                };
            let mut average = 0.0;
            for (l, w) in DEGREE6.iter() {
                let g = grads(geo, l);
                let mut f = [1.0, 0.0, 0.0, 1.0];
                for (s, gs) in g.iter().enumerate() {
                    f[0] += ue[2 * s] * gs[0];
                    f[1] += ue[2 * s] * gs[1];
                    f[2] += ue[2 * s + 1] * gs[0];
                    f[3] += ue[2 * s + 1] * gs[1];
                }
                let j = det(f);
                d.min_det = d.min_det.min(j);
                average += w * j;
            }
            d.max_volume_error = d.max_volume_error.max((average - 1.0).abs());
        }
        Ok(d)
    }

    /// E_theo = ∫ W(I) dX on this mesh (the ground state's energy, physics.md §5).
    pub fn e_theo(&self) -> f64 {
        self.energy(&vec![0.0; self.num_dofs()])
            .map(|e| e.strain)
            .unwrap_or(f64::NAN)
    }

    /// The reference positions of cell `c`'s displacement slots (vertices, then edge midpoints;
    /// the Mini bubble slot gets the centroid).
    fn slot_points(&self, c: usize) -> [[f64; 2]; 6] {
        let p = self.mesh.cell_points(c);
        let mid = |a: usize, b: usize| [(p[a][0] + p[b][0]) / 2.0, (p[a][1] + p[b][1]) / 2.0];
        match self.kind() {
            ElementKind::Mini | ElementKind::MiniCondensed => [
                p[0],
                p[1],
                p[2],
                point(&p, &[1.0 / 3.0; 3]),
                [0.0; 2],
                [0.0; 2],
            ],
            ElementKind::TaylorHood => [p[0], p[1], p[2], mid(1, 2), mid(0, 2), mid(0, 1)],
        }
    }

    /// The nodal interpolant of (u, q) (bubble coefficients zero), in node frames.
    pub fn interpolate(
        &self,
        u: impl Fn([f64; 2]) -> [f64; 2],
        q: impl Fn([f64; 2]) -> f64,
    ) -> Vec<f64> {
        let mut x = vec![0.0; self.num_dofs()];
        let nl = self.kind().local_dofs();
        let nodal = if self.kind() == ElementKind::TaylorHood {
            6
        } else {
            3
        };
        for c in 0..self.mesh.num_cells() {
            let pts = self.slot_points(c);
            let dofs = self.dofs.cell(c);
            for s in 0..nodal {
                let v = u(pts[s]);
                let (sn, cs) = self.dofs.slot_angles(c)[s].sin_cos();
                x[dofs[2 * s]] = cs * v[0] + sn * v[1];
                x[dofs[2 * s + 1]] = -sn * v[0] + cs * v[1];
            }
            for a in 0..3 {
                x[dofs[nl - 3 + a]] = q(pts[a]);
            }
        }
        x
    }

    /// The errors of state `x` against the exact `u`, `grad u` (row i = grad u_i) and `q`
    /// (degree-6 quadrature).
    pub fn errors(
        &self,
        x: &[f64],
        u: impl Fn([f64; 2]) -> [f64; 2],
        grad_u: impl Fn([f64; 2]) -> [[f64; 2]; 2],
        q: impl Fn([f64; 2]) -> f64,
    ) -> Result<ErrorNorms, FemError> {
        self.check_state(x)?;
        // The condensed Mini element is measured with its stationary bubble, as the full one.
        let (nl, ns) = match self.kind() {
            ElementKind::MiniCondensed => (mini::N, 4),
            k => (k.local_dofs(), k.slots()),
        };
        let (mut eu, mut eg, mut eq) = (0.0, 0.0, 0.0);
        for c in 0..self.mesh.num_cells() {
            let ue: [f64; 15] = {
                let mut v = [0.0; 15];
                match (&self.cache, self.kind()) {
                    (Cache::Mini(m), ElementKind::MiniCondensed) => {
                        v[..11].copy_from_slice(&mini::expand(
                            &self.geometry[c],
                            &m[c],
                            &self.gather::<{ mini::NC }, [f64]>(c, x),
                        ))
                    }
                    (_, ElementKind::Mini) => {
                        v[..11].copy_from_slice(&self.gather::<{ mini::N }, [f64]>(c, x))
                    }
                    _ => v.copy_from_slice(&self.gather::<{ taylor_hood::N }, [f64]>(c, x)),
                }
                v
            };
            let p = self.mesh.cell_points(c);
            let area = self.geometry[c].area;
            for (l, w) in DEGREE6.iter() {
                let xq = point(&p, l);
                let (phi, dphi) = (self.shape_values(l), self.shape_grads(c, l));
                let (mut uh, mut gh) = ([0.0; 2], [[0.0; 2]; 2]);
                for s in 0..ns {
                    for i in 0..2 {
                        uh[i] += ue[2 * s + i] * phi[s];
                        gh[i][0] += ue[2 * s + i] * dphi[s][0];
                        gh[i][1] += ue[2 * s + i] * dphi[s][1];
                    }
                }
                let qh = l[0] * ue[nl - 3] + l[1] * ue[nl - 2] + l[2] * ue[nl - 1];
                let (ux, gx) = (u(xq), grad_u(xq));
                let w = w * area;
                eu += w * ((uh[0] - ux[0]).powi(2) + (uh[1] - ux[1]).powi(2));
                eg += w
                    * (0..2)
                        .map(|i| (gh[i][0] - gx[i][0]).powi(2) + (gh[i][1] - gx[i][1]).powi(2))
                        .sum::<f64>();
                eq += w * (qh - q(xq)).powi(2);
            }
        }
        Ok(ErrorNorms {
            u_l2: eu.sqrt(),
            u_h1: eg.sqrt(),
            q_l2: eq.sqrt(),
        })
    }
}

/// [`Problem::cells_of_dofs`]: for each dof the cells it belongs to.
pub struct CellsOfDofs {
    start: Vec<usize>,
    cells: Vec<u32>,
}

impl CellsOfDofs {
    /// Whether dofs `a` and `b` touch the same (non-empty) cells, so that their rows coincide.
    pub fn same_cells(&self, a: usize, b: usize) -> bool {
        let (ca, cb) = (
            &self.cells[self.start[a]..self.start[a + 1]],
            &self.cells[self.start[b]..self.start[b + 1]],
        );
        !ca.is_empty() && ca == cb
    }

    /// Row `d` of `problem`'s pattern ([`Problem::pattern`]'s): its sorted columns, in `scratch`.
    pub fn row<'s>(&self, problem: &Problem, d: usize, scratch: &'s mut Vec<usize>) -> &'s [usize] {
        scratch.clear();
        scratch.push(d);
        for &c in &self.cells[self.start[d]..self.start[d + 1]] {
            scratch.extend_from_slice(&problem.dofs.cell(c as usize));
        }
        scratch.sort_unstable();
        scratch.dedup();
        scratch
    }
}
