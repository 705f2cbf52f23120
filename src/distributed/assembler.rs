//! [`Assembler`]: one rank's share of a [`Problem`] whose partition has one part per rank.
//!
//! Layout: rank p owns the contiguous dofs `DofMap::owned[p]` (rows of K, entries of x and R),
//! and reads the values of `DofMap::ghosts[p]` (dofs of its cells that other ranks own) through a
//! `VecScatter`. The tangent's MPIAIJ preallocation is exact: for each owned row, the number of
//! pattern columns inside (diagonal block) and outside (off-diagonal block) the owned range
//! (`CsrPattern::block_counts`), so PETSc never allocates during assembly; `Matrix::new` makes
//! an entry outside the preallocation an error.
//!
//! Each assembly is collective: gather the ghosts, add the part's element contributions (owned
//! rows locally, other rows through PETSc's stash), then `assemble` (which also reports, on every
//! rank, an error any rank met).
//!
//! The tangent (and the mass matrix) is first summed into a rank-local CSR matrix holding the global pattern's rows
//! this part touches (owned and ghost rows; fem's merge insertion, no search), then handed to
//! PETSc row by row: an owned row is one memory copy into the assembled MPIAIJ storage
//! (`MatSetValuesRow`: its stored columns are the pattern's, in the same increasing order), a
//! ghost row one `MatSetValues(ADD_VALUES)` through the stash. [`Assembler::matrix`] sets the
//! pattern once (zeros) so that every later assembly takes this path. Element-wise
//! `MatSetValues` (`targets::MatrixBlocks`, which searches each entry in PETSc's rows) was 2.3x
//! slower: 0.128 s against 0.056 s for the Mini tangent of 1e5 cells on one rank.
use super::numbering::{number, Numbering};
use super::targets::OwnedAndStash;
use super::DistributedError;
use crate::fem::{CsrMatrix, CsrPattern, GhostedValues, Problem};
use crate::mesh::GlobalIds;
use crate::petsc::{Int, Matrix, Petsc, Scatter, Vector};
use std::ops::Range;

/// This rank's layout, ghost scatter and preallocation for one problem, which it owns: the
/// material may change between assemblies ([`Assembler::set_material`]), the mesh and dofs not.
pub struct Assembler {
    pub(super) problem: Problem,
    pub(super) petsc: Petsc,
    pub(super) part: usize,
    /// The owned dofs in the problem's numbering.
    pub(super) owned: Range<usize>,
    /// `None` for a whole problem (its numbering is the global one), else a piece's global numbers.
    pub(super) numbering: Option<Numbering>,
    /// The owned dofs in the global numbering (PETSc's rows of this rank).
    pub(super) owned_global: Range<usize>,
    pub(super) scatter: Scatter,
    pub(super) diagonal_nnz: Vec<usize>,
    pub(super) off_diagonal_nnz: Vec<usize>,
    pub(super) off_rows: Vec<Int>,
    pub(super) off_values: Vec<f64>,
    /// The global pattern's owned and ghost rows (other rows empty): the tangent's local sums.
    pub(super) local: CsrMatrix,
    /// The number of nonzeros of the whole pattern (checked against a matrix handed in).
    pub(super) pattern_nnz: u64,
    /// The local sums were dropped ([`Assembler::drop_local_sums`]): matrices are assembled
    /// element by element.
    pub(super) lean: bool,
}

impl Assembler {
    /// Prepares rank `petsc.rank()`'s share: part `rank` of `problem`'s partition, which must
    /// have `petsc.size()` parts. Collective.
    pub fn new(petsc: &Petsc, problem: Problem) -> Result<Self, DistributedError> {
        let (parts, size) = (problem.partition.parts, petsc.size() as usize);
        if parts != size {
            return Err(DistributedError::Layout(format!(
                "the problem has {parts} parts for {size} ranks"
            )));
        }
        if Int::try_from(problem.num_dofs()).is_err() {
            return Err(DistributedError::Layout(format!(
                "{} dofs exceed PetscInt",
                problem.num_dofs()
            )));
        }
        let part = petsc.rank() as usize;
        let owned = problem.dofs.owned[part].clone();
        let pattern = problem.pattern();
        let (diagonal_nnz, off_diagonal_nnz) = pattern.block_counts(owned.clone());
        let pattern_nnz = pattern.nnz() as u64;
        let counts = (diagonal_nnz, off_diagonal_nnz);
        Self::with_layout(
            petsc,
            problem,
            part,
            owned,
            None,
            pattern,
            counts,
            pattern_nnz,
        )
    }

    /// What both constructors end with: the local sums' rows (owned and ghost rows of
    /// `pattern`), the scatter of the ghosts' global values, and the assembler.
    #[allow(clippy::too_many_arguments)]
    fn with_layout(
        petsc: &Petsc,
        problem: Problem,
        part: usize,
        owned: Range<usize>,
        numbering: Option<Numbering>,
        pattern: CsrPattern,
        (diagonal_nnz, off_diagonal_nnz): (Vec<usize>, Vec<usize>),
        pattern_nnz: u64,
    ) -> Result<Self, DistributedError> {
        let ghost_dofs = &problem.dofs.ghosts[part];
        let local = CsrMatrix::zeros(rows_of(pattern, &owned, ghost_dofs));
        let template = Vector::new(petsc, owned.len())?;
        let global = |d: usize| numbering.as_ref().map_or(d, |n| n.global_of_local[d]);
        let ghosts: Vec<Int> = ghost_dofs.iter().map(|&d| global(d) as Int).collect();
        let scatter = Scatter::new(&template, &ghosts)?;
        let owned_global = numbering
            .as_ref()
            .map_or_else(|| owned.clone(), |n| n.owned_global.clone());
        Ok(Assembler {
            problem,
            petsc: petsc.clone(),
            part,
            owned,
            owned_global,
            numbering,
            scatter,
            diagonal_nnz,
            off_diagonal_nnz,
            off_rows: Vec::new(),
            off_values: Vec::new(),
            local,
            pattern_nnz,
            lean: false,
        })
    }

    /// Prepares rank `petsc.rank()`'s share of a problem on its piece of the mesh
    /// ([`Problem::on_piece`] on a [`crate::mesh::LocalMesh`] whose ids are `ids`): the global
    /// numbering is found from the pieces ([`super::numbering`]) and the problem renumbered in
    /// global order; the pattern, preallocation and ghost rows come from the piece's owned and
    /// ghost cells alone. Collective.
    pub fn on_piece(
        petsc: &Petsc,
        mut problem: Problem,
        ids: &GlobalIds,
    ) -> Result<Self, DistributedError> {
        let (parts, size) = (problem.partition.parts, petsc.size() as usize);
        let local = if parts != size || ids.part != petsc.rank() as usize {
            Err(format!(
                "a piece of part {} of {parts} parts on rank {} of {size}",
                ids.part,
                petsc.rank()
            ))
        } else {
            Ok(())
        };
        if let Some((rank, why)) = petsc.agree(local) {
            return Err(DistributedError::Layout(format!("rank {rank}: {why}")));
        }
        let numbering = number(petsc, &mut problem, ids)?;
        if Int::try_from(numbering.num_global).is_err() {
            return Err(DistributedError::Layout(format!(
                "{} dofs exceed PetscInt",
                numbering.num_global
            )));
        }
        let part = ids.part;
        let owned = numbering.owned.clone();
        let pattern = problem.pattern();
        let (mut diagonal_nnz, mut off_diagonal_nnz) = (Vec::new(), Vec::new());
        let mut mine = 0u64;
        for r in owned.clone() {
            let row = pattern.row(r);
            let inside = row.iter().filter(|&&c| owned.contains(&c)).count();
            diagonal_nnz.push(inside);
            off_diagonal_nnz.push(row.len() - inside);
            mine += row.len() as u64;
        }
        let pattern_nnz = petsc.sum(mine as f64) as u64;
        let counts = (diagonal_nnz, off_diagonal_nnz);
        let numbering = Some(numbering);
        Self::with_layout(
            petsc,
            problem,
            part,
            owned,
            numbering,
            pattern,
            counts,
            pattern_nnz,
        )
    }

    /// The global number of the problem's dof `d`.
    #[inline]
    pub fn global(&self, d: usize) -> usize {
        self.numbering.as_ref().map_or(d, |n| n.global_of_local[d])
    }

    /// The global numbers of a piece's dofs (`None` for a whole problem: its own numbering).
    pub fn numbering(&self) -> Option<&Numbering> {
        self.numbering.as_ref()
    }

    /// The number of dofs of the whole problem.
    pub fn num_global_dofs(&self) -> usize {
        self.numbering
            .as_ref()
            .map_or(self.problem.num_dofs(), |n| n.num_global)
    }

    /// The owned dofs in the problem's numbering (the global range for a whole problem).
    pub fn owned_local(&self) -> Range<usize> {
        self.owned.clone()
    }

    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The library handle (and communicator) the assembler works on.
    pub fn petsc(&self) -> &Petsc {
        &self.petsc
    }

    /// Gives the problem back.
    pub fn into_problem(self) -> Problem {
        self.problem
    }

    /// Recomputes the problem's material cache (e.g. at a new alpha). Local (every rank holds
    /// the material of the whole mesh).
    pub fn set_material(&mut self, material: &dyn crate::fem::MaterialField) {
        self.problem.set_material(material);
    }

    /// `f(problem, part, state)` on this rank's view of the distributed state `x` (owned values
    /// and gathered ghosts), e.g. the energy or deformation measures of the part's cells.
    /// Collective (the ghost gather); reduce the results over the ranks yourself.
    pub fn with_state<T>(
        &mut self,
        x: &Vector,
        f: impl FnOnce(&Problem, usize, &GhostedValues) -> Result<T, DistributedError>,
    ) -> Result<T, DistributedError> {
        self.check_layout(x)?;
        let (problem, part) = (&self.problem, self.part);
        let mut out = None;
        let local = at_state(problem, part, &mut self.scatter, x, |state| {
            out = Some(f(problem, part, state)?);
            Ok(())
        });
        self.agree(local)?;
        out.ok_or_else(|| DistributedError::Layout("no value computed".into()))
    }

    /// The part (= rank) this assembler works for.
    pub fn part(&self) -> usize {
        self.part
    }

    /// The global dofs this rank owns (PETSc's rows).
    pub fn owned(&self) -> Range<usize> {
        self.owned_global.clone()
    }

    /// A zero vector laid out like the dofs (this rank's entries are its owned range). Collective.
    pub fn vector(&self) -> Result<Vector, DistributedError> {
        let mut v = Vector::new(&self.petsc, self.owned.len())?;
        v.set(0.0)?;
        Ok(v)
    }

    /// A vector holding the owned entries of a whole state `x` (every rank passes the same `x`,
    /// e.g. an interpolant). Collective.
    pub fn vector_from(&self, x: &[f64]) -> Result<Vector, DistributedError> {
        self.check_global(x.len())?;
        let mut v = self.vector()?;
        v.write(|local| local.copy_from_slice(&x[self.owned_global.clone()]))?;
        Ok(v)
    }

    /// A vector holding the owned entries of `x`, a state in the problem's numbering (for a
    /// piece: its local dofs, e.g. [`Problem::interpolate`] on the piece). Collective.
    pub fn vector_from_local(&self, x: &[f64]) -> Result<Vector, DistributedError> {
        if x.len() != self.problem.num_dofs() {
            return Err(DistributedError::Layout(format!(
                "a local state of {} values for {} local dofs",
                x.len(),
                self.problem.num_dofs()
            )));
        }
        let mut v = self.vector()?;
        v.write(|local| local.copy_from_slice(&x[self.owned.clone()]))?;
        Ok(v)
    }

    /// Drops the local sums (the pattern's owned and ghost rows and their values, 16 B per
    /// stored entry, as much again as PETSc's own matrix): later tangents and masses are added
    /// element by element by `MatSetValues` into the matrices made before (2.3x slower at 1e5 Mini
    /// cells, module docs), and [`Assembler::matrix`] refuses. For a driver that holds its
    /// matrices and assembles them a few times against many solves (`eigen`).
    pub fn drop_local_sums(&mut self) {
        self.local = CsrMatrix::zeros(CsrPattern {
            row_ptr: vec![0],
            col: Vec::new(),
        });
        self.lean = true;
    }

    /// The tangent's matrix, preallocated exactly for the problem's pattern and assembled once
    /// with zeros in it (so its storage order is the pattern's). Collective.
    pub fn matrix(&self) -> Result<Matrix, DistributedError> {
        if self.lean {
            return Err(DistributedError::Layout(
                "the local sums were dropped: make the matrices before".into(),
            ));
        }
        let n = self.owned.len();
        let mut k = Matrix::new(
            &self.petsc,
            n,
            n,
            &self.diagonal_nnz,
            &self.off_diagonal_nnz,
        )?;
        let mut cols: Vec<Int> = Vec::new();
        for r in self.owned.clone() {
            cols.clear();
            cols.extend(
                self.local
                    .pattern
                    .row(r)
                    .iter()
                    .map(|&c| self.global(c) as Int),
            );
            let zeros = vec![0.0; cols.len()];
            k.add_values(&[self.global(r) as Int], &cols, &zeros)?;
        }
        k.assemble()?;
        Ok(k)
    }

    /// `r = R(x)`: the residual at the distributed state `x`. Collective.
    pub fn residual(&mut self, x: &Vector, r: &mut Vector) -> Result<(), DistributedError> {
        self.check_layout(x)?;
        self.check_layout(r)?;
        let (problem, part, owned) = (&self.problem, self.part, self.owned.clone());
        let (off_rows, off_values) = (&mut self.off_rows, &mut self.off_values);
        off_rows.clear();
        off_values.clear();
        // r's local array is written directly, other ranks' rows collected for the stash.
        let summed = at_state(problem, part, &mut self.scatter, x, |state| {
            Ok(r.write(|local| {
                local.fill(0.0);
                let mut target = OwnedAndStash {
                    owned,
                    local,
                    off_rows,
                    off_values,
                };
                problem.residual(state, Some(part), &mut target)
            })??)
        });
        if let Some(n) = &self.numbering {
            for row in self.off_rows.iter_mut() {
                *row = n.global_of_local[*row as usize] as Int;
            }
        }
        // Every rank reaches the collective assembly, also after a local failure.
        let local = summed.and_then(|()| Ok(r.add_values(&self.off_rows, &self.off_values)?));
        let finished = r.assemble();
        self.agree(local)?;
        Ok(finished?)
    }

    /// `k = K(x)`: the consistent tangent at the distributed state `x`, into a matrix from
    /// [`Assembler::matrix`] (every stored value is overwritten). Collective.
    pub fn tangent(&mut self, x: &Vector, k: &mut Matrix) -> Result<(), DistributedError> {
        self.check_layout(x)?;
        self.check_matrix(k)?;
        if self.lean {
            let (problem, part) = (&self.problem, self.part);
            let numbering = &self.numbering;
            k.zero_entries()?;
            let summed = at_state(problem, part, &mut self.scatter, x, |state| {
                let mut target = GlobalBlocks::new(k, numbering);
                Ok(problem.tangent(state, Some(part), &mut target)?)
            });
            return self.finish_blocks(summed, k);
        }
        let summed = self.sum_tangent(x);
        self.hand_over(summed, k)
    }

    /// Ends an element-by-element assembly: final assembly (collective, also after a local
    /// failure), an error on any rank an error on every rank.
    fn finish_blocks(
        &self,
        summed: Result<(), DistributedError>,
        k: &mut Matrix,
    ) -> Result<(), DistributedError> {
        let finished = k.assemble();
        self.agree(summed)?;
        Ok(finished?)
    }

    /// The part's tangent contributions at `x` summed into `self.local` (owned and ghost rows).
    /// Collective (the ghost gather).
    pub(super) fn sum_tangent(&mut self, x: &Vector) -> Result<(), DistributedError> {
        if self.lean {
            return Err(DistributedError::Layout(
                "the local sums were dropped (Assembler::drop_local_sums)".into(),
            ));
        }
        let (problem, part) = (&self.problem, self.part);
        let local = &mut self.local;
        local.values.fill(0.0);
        at_state(problem, part, &mut self.scatter, x, |state| {
            Ok(problem.tangent(state, Some(part), local)?)
        })
    }

    /// `m = M`: the displacement mass matrix (`diagonal` on constrained rows; 0 makes their
    /// modes infinite in `K v = lambda M v`), into a matrix from [`Assembler::matrix`]. Collective.
    pub fn mass(&mut self, diagonal: f64, m: &mut Matrix) -> Result<(), DistributedError> {
        self.check_matrix(m)?;
        if self.lean {
            m.zero_entries()?;
            let mut target = GlobalBlocks::new(m, &self.numbering);
            let summed = self
                .problem
                .mass(Some(self.part), diagonal, &mut target)
                .map_err(DistributedError::from);
            return self.finish_blocks(summed, m);
        }
        self.local.values.fill(0.0);
        let summed = self
            .problem
            .mass(Some(self.part), diagonal, &mut self.local)
            .map_err(DistributedError::from);
        self.hand_over(summed, m)
    }

    pub(super) fn check_matrix(&self, k: &Matrix) -> Result<(), DistributedError> {
        if k.ownership_range()? != self.owned_global || k.info()?.nonzeros_used != self.pattern_nnz
        {
            return Err(DistributedError::Layout(
                "the matrix is not this assembler's (use Assembler::matrix)".into(),
            ));
        }
        Ok(())
    }

    /// Ends a matrix assembly whose local sums are in `self.local` (if `summed` is Ok): owned rows
    /// copied, a flush (PETSc needs one between inserting and adding), ghost rows added, final
    /// assembly; an error on any rank is an error on every rank. Collective.
    pub(super) fn hand_over(
        &mut self,
        summed: Result<(), DistributedError>,
        k: &mut Matrix,
    ) -> Result<(), DistributedError> {
        // Every rank reaches the collective steps, also after a local failure.
        let owned_rows = summed.and_then(|()| self.copy_owned_rows(k));
        let flushed = k.flush();
        let ghost_rows = match (&owned_rows, flushed) {
            (Ok(()), Ok(())) => self.add_ghost_rows(k),
            (_, Err(e)) => Err(e.into()),
            (Err(_), _) => Ok(()),
        };
        let copied = owned_rows.and(ghost_rows);
        let finished = k.assemble();
        self.agree(copied)?;
        Ok(finished?)
    }

    /// The local sums of the owned rows into `k`'s storage (a copy per row).
    fn copy_owned_rows(&self, k: &mut Matrix) -> Result<(), DistributedError> {
        let (pattern, values) = (&self.local.pattern, &self.local.values);
        Ok(k.set_rows(
            self.owned_global.start,
            &pattern.row_ptr[self.owned.start..=self.owned.end],
            values,
        )?)
    }

    /// The local sums of the ghost rows to their owners (PETSc's stash, added at assembly).
    pub(super) fn add_ghost_rows(&mut self, k: &mut Matrix) -> Result<(), DistributedError> {
        let (pattern, values) = (&self.local.pattern, &self.local.values);
        let numbering = &self.numbering;
        let global = |d: usize| numbering.as_ref().map_or(d, |n| n.global_of_local[d]) as Int;
        for &r in &self.problem.dofs.ghosts[self.part] {
            self.off_rows.clear();
            self.off_rows
                .extend(pattern.row(r).iter().map(|&c| global(c)));
            k.add_values(
                &[global(r)],
                &self.off_rows,
                &values[pattern.row_ptr[r]..pattern.row_ptr[r + 1]],
            )?;
        }
        Ok(())
    }

    /// An error on any rank becomes an error on every rank (the same message).
    pub(super) fn agree(
        &self,
        local: Result<(), DistributedError>,
    ) -> Result<(), DistributedError> {
        match self.petsc.agree(local.map_err(|e| e.to_string())) {
            None => Ok(()),
            Some((rank, why)) => Err(DistributedError::Layout(format!("rank {rank}: {why}"))),
        }
    }

    fn check_global(&self, n: usize) -> Result<(), DistributedError> {
        if n != self.num_global_dofs() {
            return Err(DistributedError::Layout(format!(
                "a state of {n} values for {} dofs",
                self.num_global_dofs()
            )));
        }
        Ok(())
    }

    pub(super) fn check_layout(&self, v: &Vector) -> Result<(), DistributedError> {
        if v.ownership_range()? != self.owned_global {
            return Err(DistributedError::Layout(
                "the vector's entries are not this rank's dofs".into(),
            ));
        }
        Ok(())
    }
}

/// Runs `f` on part `part`'s view of the state `x`: its owned entries and the values of its
/// ghosts (gathered, collectively).
pub(super) fn at_state(
    problem: &Problem,
    part: usize,
    scatter: &mut Scatter,
    x: &Vector,
    f: impl FnOnce(&GhostedValues) -> Result<(), DistributedError>,
) -> Result<(), DistributedError> {
    let ghost_values = scatter.gather(x)?;
    x.read(|owned_values| {
        f(&GhostedValues {
            num_dofs: problem.num_dofs(),
            owned: problem.dofs.owned[part].clone(),
            owned_values,
            ghosts: &problem.dofs.ghosts[part],
            ghost_values: &ghost_values,
        })
    })?
}

/// fem's matrix target on a PETSc matrix through the global numbers of a piece's dofs (the
/// problem's own for a whole problem): element blocks by `MatSetValues(ADD_VALUES)`, other ranks'
/// rows through the stash, errors kept until `Matrix::assemble`.
struct GlobalBlocks<'a> {
    k: &'a mut Matrix,
    numbering: &'a Option<Numbering>,
    rows: Vec<usize>,
    cols: Vec<usize>,
}

impl<'a> GlobalBlocks<'a> {
    fn new(k: &'a mut Matrix, numbering: &'a Option<Numbering>) -> Self {
        GlobalBlocks {
            k,
            numbering,
            rows: Vec::new(),
            cols: Vec::new(),
        }
    }
}

impl crate::fem::MatrixTarget for GlobalBlocks<'_> {
    fn add_matrix(&mut self, rows: &[usize], cols: &[usize], values: &[f64]) {
        let Some(n) = self.numbering else {
            return self.k.add_block(rows, cols, values);
        };
        let global = |d: &usize| n.global_of_local[*d];
        self.rows.clear();
        self.rows.extend(rows.iter().map(global));
        self.cols.clear();
        self.cols.extend(cols.iter().map(global));
        self.k.add_block(&self.rows, &self.cols, values);
    }
}

/// The rows `owned` and `ghosts` of `pattern`, other rows empty (the global row numbering kept).
fn rows_of(pattern: CsrPattern, owned: &Range<usize>, ghosts: &[usize]) -> CsrPattern {
    if owned.len() == pattern.num_rows() {
        return pattern;
    }
    let keep = |r: usize| owned.contains(&r) || ghosts.binary_search(&r).is_ok();
    let mut row_ptr = Vec::with_capacity(pattern.row_ptr.len());
    let mut col = Vec::new();
    row_ptr.push(0);
    for r in 0..pattern.num_rows() {
        if keep(r) {
            col.extend_from_slice(pattern.row(r));
        }
        row_ptr.push(col.len());
    }
    CsrPattern { row_ptr, col }
}
