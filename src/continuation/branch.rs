//! The discrete problem along a branch (BifurcationKit's "problem"): on this rank's part,
//!
//! ```text
//! R(x, alpha) = dPi/dx (x; alpha) - g(alpha),      K = dR/dx,      R_alpha = dR/dalpha
//! ```
//! with the material (tau, Psi1) at amplitude alpha. `g` is the **ground-state correction**: on a
//! mesh, `u = 0` leaves an O(h^2) residual `R0(alpha) = dPi/dx (0; alpha)` (the polygonal faces,
//! the quadrature of the curved material), so the discrete ground state is a tiny displacement,
//! not the `u = 0` that `restube eigen` linearises about. With `g = R0` (branch switching),
//! `u = 0` is the exact discrete ground state for every alpha and the bifurcation on it is the
//! eigen threshold of the same mesh; the change is of the discretisation's own order. With
//! `g = 0` (the paper's imperfect path) the residual is the plain one.
//!
//! `R_alpha` is a central difference in alpha of two residuals (the material is smooth in alpha;
//! the Mini element's condensation makes it non-affine in the material moments). The path's
//! inner product weighs displacements by the mass matrix, per unit area and Ri^2, so that steps
//! are mesh- and sector-independent, and alpha relative to its scale |alpha_c|, so that a unit of
//! path length is as much a 200 % change of alpha as an RMS displacement of Ri:
//! `<(x, a), (y, b)> = x^T M y / (|Omega| Ri^2) + theta a b`, `theta = 1 / (2 alpha_c)^2`. (The
//! wrinkle is localised at the free face, so the domain's RMS displacement is a few times smaller
//! than the wrinkle's amplitude; with a heavier alpha the path would be measured almost in alpha
//! alone, and long steps could land on the nearby trivial branch.)
//!
//! The problem is this rank's piece of the mesh (one ghost layer, [`Assembler::on_piece`]) or the
//! whole problem; everything here is local work on the rank's own cells and dofs plus reductions,
//! and the free face (O(sqrt cells) nodes) is gathered on every rank for the measures.
use super::ContinuationError;
use crate::distributed::Assembler;
use crate::fem::{Deformation, DeformedFace, Energy, FaceProfile, Problem, ResidualStress};
use crate::mesh::{BoundaryTag, GlobalIds};
use crate::petsc::{Factor, LinearSolver, Matrix, Petsc, Vector};

/// The distributed branch problem of one rank.
pub struct BranchProblem {
    pub asm: Assembler,
    /// The global ids of the piece's vertices and cells (None: the whole problem).
    pub ids: Option<GlobalIds>,
    /// Which path built the problem: "pieces", or "whole (why)".
    pub assembly: String,
    /// The face that wrinkles, and the number of its nodes and vertices on the whole mesh.
    pub free: BoundaryTag,
    face_nodes: usize,
    face_vertices: usize,
    /// Of the whole problem: the pressure dofs (one per node), the cells.
    pressure_dofs: usize,
    num_cells: usize,
    pub material: ResidualStress,
    /// Subtract `dPi/dx (0; alpha)` (see the module docs).
    ground_correction: bool,
    /// The alpha the material cache holds.
    cached_alpha: f64,
    /// The scale of alpha for difference steps (e.g. |alpha_c|).
    alpha_scale: f64,
    zero: Vector,
    scratch: Vector,
    /// The displacement mass matrix (0 on pressure and constrained rows).
    mass: Matrix,
    /// |Omega| Ri^2: the inner product's weight.
    weight: f64,
    pub petsc: Petsc,
}

impl BranchProblem {
    /// The problem of `asm` (this rank's piece with its global `ids`, or the whole problem:
    /// `ids` None) with `material`; `alpha_scale` sets the difference step of `R_alpha`, `free`
    /// is the face that wrinkles. Collective.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        petsc: &Petsc,
        mut asm: Assembler,
        ids: Option<GlobalIds>,
        assembly: String,
        material: ResidualStress,
        ground_correction: bool,
        alpha_scale: f64,
        free: BoundaryTag,
    ) -> Result<Self, ContinuationError> {
        let problem = asm.problem();
        let own: Vec<usize> = (0..problem.mesh.num_cells())
            .filter(|&c| asm.owns_cell(c))
            .collect();
        let area = petsc.sum(own.iter().map(|&c| problem.mesh.signed_area(c)).sum());
        let num_cells = petsc.sum(own.len() as f64) as usize;
        drop(own);
        let pressure_dofs = petsc.sum(asm.owned_nodes() as f64) as usize;
        let ri = material.tube.r_inner;
        asm.set_material(&material);
        let mut mass = asm.matrix()?;
        asm.mass(0.0, &mut mass)?;
        let zero = asm.vector()?;
        let scratch = asm.vector()?;
        let mut branch = BranchProblem {
            cached_alpha: material.alpha,
            asm,
            ids,
            assembly,
            free,
            face_nodes: 0,
            face_vertices: 0,
            pressure_dofs,
            num_cells,
            material,
            ground_correction,
            alpha_scale: alpha_scale.abs().max(f64::MIN_POSITIVE),
            zero,
            scratch,
            mass,
            weight: area * ri * ri,
            petsc: petsc.clone(),
        };
        let zero = branch.asm.vector()?;
        let (face, profile) = branch.gather_face(&zero)?;
        branch.face_nodes = face.deformed.len();
        branch.face_vertices = profile.theta.len();
        Ok(branch)
    }

    /// [`BranchProblem::new`] on the whole `problem` (one part per rank) on every rank.
    /// Collective.
    pub fn whole(
        petsc: &Petsc,
        problem: Problem,
        material: ResidualStress,
        ground_correction: bool,
        alpha_scale: f64,
        free: BoundaryTag,
    ) -> Result<Self, ContinuationError> {
        let asm = Assembler::new(petsc, problem)?;
        let assembly = "whole (asked for)".to_string();
        Self::new(
            petsc,
            asm,
            None,
            assembly,
            material,
            ground_correction,
            alpha_scale,
            free,
        )
    }

    /// The free face at the state `x` on every rank: its deformed polyline and the profile of
    /// u_R at its vertices, from every rank's nodes of its own cells (each node once).
    /// Collective.
    pub fn face(&mut self, x: &Vector) -> Result<(DeformedFace, FaceProfile), ContinuationError> {
        let (face, profile) = self.gather_face(x)?;
        if face.deformed.len() != self.face_nodes || profile.theta.len() != self.face_vertices {
            return Err(ContinuationError::Diverged(format!(
                "the state has values at {} of the free face's {} nodes",
                face.deformed.len(),
                self.face_nodes
            )));
        }
        Ok((face, profile))
    }

    fn gather_face(
        &mut self,
        x: &Vector,
    ) -> Result<(DeformedFace, FaceProfile), ContinuationError> {
        let values = self.asm.local_values(x)?;
        let p = self.asm.problem();
        let free = self.free;
        // The nodes [theta, X, Y, x, y] and vertex samples [theta, u_R] this rank knows (a dof of
        // the ghost layer's outer cells is NaN here: each of those nodes is another rank's).
        let local = (|| -> Result<(Vec<f64>, Vec<f64>), crate::fem::FemError> {
            if p.mesh.face_vertices(free).is_empty() {
                return Ok((Vec::new(), Vec::new()));
            }
            let face = p.deformed_face(&values, free)?;
            let mut nodes = Vec::with_capacity(5 * face.theta.len());
            for ((t, r), d) in face.theta.iter().zip(&face.reference).zip(&face.deformed) {
                if d[0].is_finite() && d[1].is_finite() {
                    nodes.extend([*t, r[0], r[1], d[0], d[1]]);
                }
            }
            let samples = p
                .face_samples(&values, free)?
                .into_iter()
                .filter(|s| s.2.is_finite())
                .flat_map(|(_, t, u)| [t, u])
                .collect();
            Ok((nodes, samples))
        })();
        let status = local.as_ref().map(|_| ()).map_err(|e| e.to_string());
        if let Some((rank, why)) = self.petsc.agree(status) {
            return Err(ContinuationError::Diverged(format!("rank {rank}: {why}")));
        }
        let (nodes, samples) = local.unwrap_or_default();
        let mut nodes: Vec<[f64; 5]> = self
            .petsc
            .gather(&nodes, true)
            .chunks_exact(5)
            .map(|w| [w[0], w[1], w[2], w[3], w[4]])
            .collect();
        nodes.sort_by(|a, b| {
            a[0].total_cmp(&b[0])
                .then(a[1].total_cmp(&b[1]))
                .then(a[2].total_cmp(&b[2]))
        });
        nodes.dedup_by(|a, b| a[1] == b[1] && a[2] == b[2]);
        let mut samples: Vec<(f64, f64)> = self
            .petsc
            .gather(&samples, true)
            .chunks_exact(2)
            .map(|w| (w[0], w[1]))
            .collect();
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        samples.dedup_by(|a, b| a.0 == b.0);
        let face = DeformedFace {
            theta: nodes.iter().map(|w| w[0]).collect(),
            reference: nodes.iter().map(|w| [w[1], w[2]]).collect(),
            deformed: nodes.iter().map(|w| [w[3], w[4]]).collect(),
        };
        let profile = FaceProfile::from_samples(samples, p.mesh.sector, free)
            .map_err(|e| ContinuationError::Diverged(e.to_string()))?;
        Ok((face, profile))
    }

    /// The number of vertices of the whole mesh's free face.
    pub fn face_vertices(&self) -> usize {
        self.face_vertices
    }

    /// The number of cells of the whole mesh.
    pub fn num_cells(&self) -> usize {
        self.num_cells
    }

    /// The number of dofs of the whole problem.
    pub fn num_dofs(&self) -> usize {
        self.asm.num_global_dofs()
    }

    /// The state `x` on the whole mesh as output fields (nodes, cells, displacement, pressure in
    /// global order), on rank 0 only (None elsewhere): rank 0 holds them while it writes them.
    /// Collective.
    pub fn gather_fields(
        &mut self,
        x: &Vector,
    ) -> Result<Option<crate::fem::NodalFields>, ContinuationError> {
        let values = self.asm.local_values(x)?;
        let (asm, ids) = (&self.asm, &self.ids);
        let state = crate::eigen::mode::gather_local(
            asm.petsc(),
            asm.problem(),
            &values,
            |c| asm.owns_cell(c),
            |v| ids.as_ref().map_or(v, |i| i.vertex[v]),
            |c| ids.as_ref().map_or(c, |i| i.cell[c]),
        );
        drop(values);
        Ok(state.map(|s| {
            let (nodes, cells, displacement, pressure) = s.nodal();
            crate::fem::NodalFields {
                nodes,
                cells,
                displacement,
                pressure,
            }
        }))
    }

    pub fn problem(&self) -> &Problem {
        self.asm.problem()
    }

    /// The material at `alpha` (recomputed only when alpha changes).
    pub fn set_alpha(&mut self, alpha: f64) {
        if alpha != self.cached_alpha {
            self.material.alpha = alpha;
            self.asm.set_material(&self.material);
            self.cached_alpha = alpha;
        }
    }

    /// `r = R(x, alpha)`. Collective.
    pub fn residual(
        &mut self,
        x: &Vector,
        alpha: f64,
        r: &mut Vector,
    ) -> Result<(), ContinuationError> {
        self.set_alpha(alpha);
        self.asm.residual(x, r)?;
        if self.ground_correction {
            self.asm.residual(&self.zero, &mut self.scratch)?;
            r.axpy(-1.0, &self.scratch)?;
        }
        Ok(())
    }

    /// `c = dR/dalpha (x, alpha)` by a central difference. Collective.
    pub fn residual_alpha(
        &mut self,
        x: &Vector,
        alpha: f64,
        c: &mut Vector,
    ) -> Result<(), ContinuationError> {
        let h = 1e-6 * alpha.abs().max(self.alpha_scale);
        let mut minus = self.asm.vector()?;
        self.residual(x, alpha + h, c)?;
        self.residual(x, alpha - h, &mut minus)?;
        c.axpy(-1.0, &minus)?;
        c.scale(0.5 / h)?;
        Ok(())
    }

    /// A matrix laid out for the tangent.
    pub fn matrix(&self) -> Result<Matrix, ContinuationError> {
        let mut k = self.asm.matrix()?;
        k.set_symmetric(true)?;
        Ok(k)
    }

    /// `k = K(x, alpha)`. Collective.
    pub fn tangent(
        &mut self,
        x: &Vector,
        alpha: f64,
        k: &mut Matrix,
    ) -> Result<(), ContinuationError> {
        self.set_alpha(alpha);
        Ok(self.asm.tangent(x, k)?)
    }

    /// `j = [K(x, alpha) c; w^T d]` (a matrix from `asm.bordered_matrix()`). Collective.
    pub fn bordered(
        &mut self,
        x: &Vector,
        alpha: f64,
        c: &Vector,
        w: &Vector,
        d: f64,
        j: &mut Matrix,
    ) -> Result<(), ContinuationError> {
        self.set_alpha(alpha);
        Ok(self.asm.bordered_tangent(x, c, w, d, j)?)
    }

    /// `w = M v / (|Omega| Ri^2)`: then `<(v, a), (y, b)> = w . y + theta a b`. Collective.
    pub fn weigh(&self, v: &Vector, w: &mut Vector) -> Result<(), ContinuationError> {
        self.mass.mult(v, w)?;
        w.scale(1.0 / self.weight)?;
        Ok(())
    }

    /// `x^T M y / (|Omega| Ri^2)`. Collective.
    pub fn inner(&mut self, x: &Vector, y: &Vector) -> Result<f64, ContinuationError> {
        self.mass.mult(x, &mut self.scratch)?;
        Ok(self.scratch.dot(y)? / self.weight)
    }

    /// The mass matrix (for shifted inertia counts).
    pub fn mass(&self) -> &Matrix {
        &self.mass
    }

    /// The energies of state `x` at alpha, summed over the ranks. Collective.
    pub fn energy(&mut self, x: &Vector, alpha: f64) -> Result<Energy, ContinuationError> {
        self.set_alpha(alpha);
        let e = self
            .asm
            .with_state(x, |p, part, state| Ok(p.energy_of_part(state, Some(part))?))?;
        Ok(Energy {
            strain: self.petsc.sum(e.strain),
            lagrangian: self.petsc.sum(e.lagrangian),
        })
    }

    /// The energy of `u = 0` at alpha on this mesh (E_theo). Collective.
    pub fn e_theo(&mut self, alpha: f64) -> Result<f64, ContinuationError> {
        let zero = self.asm.vector()?;
        Ok(self.energy(&zero, alpha)?.lagrangian)
    }

    /// The worst det F and volume error over every rank's cells. Collective.
    pub fn deformation(&mut self, x: &Vector) -> Result<Deformation, ContinuationError> {
        let d = self
            .asm
            .with_state(x, |p, part, state| Ok(p.deformation(state, Some(part))?))?;
        Ok(Deformation {
            min_det: -self.petsc.max(-d.min_det),
            max_volume_error: self.petsc.max(d.max_volume_error),
        })
    }

    /// theta, the weight of alpha in the path's inner product (see the module docs).
    pub fn alpha_weight(&self) -> f64 {
        0.25 / (self.alpha_scale * self.alpha_scale)
    }

    /// The number of pressure unknowns (negative eigenvalues of a stable saddle-point tangent).
    pub fn pressure_dofs(&self) -> usize {
        self.pressure_dofs
    }
}

/// The number of unstable directions at a state: the eigenvalues of `K x = lambda M x` below
/// `-shift` (`shift` >= 0, in mu / Ri^2), from the MUMPS LDL^T inertia of `K + shift M`:
/// `negative(K + shift M) - n_p` (every pressure dof adds one negative eigenvalue to the
/// saddle-point matrix; the Mini bubble's condensation keeps the count, see `fem::mini`).
/// A small shift hides the near-zero rotation (Goldstone) mode of a full ring.
pub struct StabilityCount {
    k: Matrix,
    solver: LinearSolver,
    shift: f64,
}

impl StabilityCount {
    /// Options for this solver take the prefix `inertia_` (so `-ksp_type` for Newton leaves it a
    /// direct factorisation). Collective.
    pub fn new(problem: &BranchProblem, shift: f64) -> Result<Self, ContinuationError> {
        let k = problem.matrix()?;
        let mut solver = LinearSolver::direct(&k, Factor::Cholesky)?;
        solver.set_options_prefix("inertia_")?;
        solver.enable_inertia();
        let mu = problem.material.tube.mu;
        let ri = problem.material.tube.r_inner;
        Ok(StabilityCount {
            k,
            solver,
            shift: shift * mu / (ri * ri),
        })
    }

    /// The count at `(x, alpha)`. Collective.
    pub fn unstable(
        &mut self,
        problem: &mut BranchProblem,
        x: &Vector,
        alpha: f64,
    ) -> Result<i64, ContinuationError> {
        problem.tangent(x, alpha, &mut self.k)?;
        if self.shift != 0.0 {
            self.k.axpy(self.shift, problem.mass())?;
        }
        let inertia = self.solver.inertia()?;
        Ok(inertia.negative as i64 - problem.pressure_dofs() as i64)
    }
}
