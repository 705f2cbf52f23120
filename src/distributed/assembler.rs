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
//! The tangent (and the mass matrix) is summed straight into PETSc's storage of the owned rows
//! ([`crate::petsc::Matrix::with_local_rows`]: the diagonal and off-diagonal SeqAIJ blocks'
//! arrays; each element row is merged into the stored row, whose columns are the pattern's in
//! increasing order, so there is no search, and an entry outside the pattern is an error), and the
//! ghost rows (rows of the part's cells that other ranks own) into a small local CSR of just
//! those rows, added once through PETSc's stash. [`Assembler::matrix`] sets the pattern once
//! (zeros). Nothing of the pattern's size is kept beside PETSc's matrix: the pattern's rows are
//! made when a matrix is made, from the cells of each dof ([`Problem::cells_of_dofs`]).
//! (Earlier the sums went into a rank-local CSR of the owned and ghost rows, 16 B per stored
//! entry, then copied row by row; element-wise `MatSetValues` was 2.3x slower than that.)
use super::numbering::{number, Numbering};
use super::targets::OwnedAndStash;
use super::DistributedError;
use crate::fem::{CsrMatrix, CsrPattern, FemError, GhostedValues, MatrixTarget, Problem};
use crate::mesh::GlobalIds;
use crate::petsc::{BlockMut, Int, LocalRows, Matrix, Petsc, Scatter, Vector};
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
    pub(super) off_rows: Vec<Int>,
    pub(super) off_values: Vec<f64>,
    /// The sums of the ghost rows (`problem.dofs.ghosts[part]`, row `g` for the `g`-th ghost),
    /// their columns in the problem's numbering.
    pub(super) ghost_rows: CsrMatrix,
    /// The number of nonzeros of the whole pattern (checked against a matrix handed in).
    pub(super) pattern_nnz: u64,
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
        Self::with_layout(petsc, problem, part, owned, None)
    }

    /// What both constructors end with: the ghost rows' sums, the number of stored entries, the
    /// scatter of the ghosts' global values, and the assembler. Collective.
    pub(super) fn with_layout(
        petsc: &Petsc,
        problem: Problem,
        part: usize,
        owned: Range<usize>,
        numbering: Option<Numbering>,
    ) -> Result<Self, DistributedError> {
        let ghost_dofs = &problem.dofs.ghosts[part];
        let cells_of = problem.cells_of_dofs();
        let mut scratch = Vec::new();
        let mut mine = 0u64;
        for r in owned.clone() {
            mine += cells_of.row(&problem, r, &mut scratch).len() as u64;
        }
        let pattern_nnz = petsc.sum(mine as f64) as u64;
        let mut row_ptr = Vec::with_capacity(ghost_dofs.len() + 1);
        let mut col = Vec::new();
        row_ptr.push(0);
        for &r in ghost_dofs {
            col.extend_from_slice(cells_of.row(&problem, r, &mut scratch));
            row_ptr.push(col.len());
        }
        drop(cells_of);
        let ghost_rows = CsrMatrix::zeros(CsrPattern { row_ptr, col });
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
            off_rows: Vec::new(),
            off_values: Vec::new(),
            ghost_rows,
            pattern_nnz,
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
        Self::with_layout(petsc, problem, part, owned, Some(numbering))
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

    /// The tangent's matrix, preallocated exactly for the problem's pattern and assembled once
    /// with zeros in it (so its storage order is the pattern's). The pattern's rows are made one
    /// at a time (twice: counts, then columns), never the whole pattern. Collective.
    pub fn matrix(&self) -> Result<Matrix, DistributedError> {
        let n = self.owned.len();
        let cells_of = self.problem.cells_of_dofs();
        let mut scratch = Vec::new();
        let (mut diagonal, mut off) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for r in self.owned.clone() {
            let row = cells_of.row(&self.problem, r, &mut scratch);
            let inside = row.iter().filter(|c| self.owned.contains(c)).count();
            diagonal.push(inside);
            off.push(row.len() - inside);
        }
        let mut k = Matrix::new(&self.petsc, n, n, &diagonal, &off)?;
        drop((diagonal, off));
        let (mut cols, mut zeros): (Vec<Int>, Vec<f64>) = (Vec::new(), Vec::new());
        for r in self.owned.clone() {
            let row = cells_of.row(&self.problem, r, &mut scratch);
            cols.clear();
            cols.extend(row.iter().map(|&c| self.global(c) as Int));
            zeros.resize(cols.len(), 0.0);
            k.add_values(&[self.global(r) as Int], &cols, &zeros)?;
        }
        drop(cells_of);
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
        let summed = self.sum_at(x, k, |problem, part, state, target| {
            problem.tangent(state, Some(part), target)
        });
        self.hand_over(summed, k)
    }

    /// `m = M`: the displacement mass matrix (`diagonal` on constrained rows; 0 makes their
    /// modes infinite in `K v = lambda M v`), into a matrix from [`Assembler::matrix`] (or one
    /// sharing its pattern, [`Matrix::duplicate_pattern`]). Collective.
    pub fn mass(&mut self, diagonal: f64, m: &mut Matrix) -> Result<(), DistributedError> {
        self.check_matrix(m)?;
        let summed = self.sum_constant(m, |problem, part, target| {
            problem.mass(Some(part), diagonal, target)
        });
        self.hand_over(summed, m)
    }

    /// `add(problem, part, state, target)` at the distributed state `x`, summed into `k`'s owned
    /// rows and the ghost rows' sums ([`sum_into`]). Collective (the ghost gather).
    pub(super) fn sum_at(
        &mut self,
        x: &Vector,
        k: &mut Matrix,
        add: impl FnOnce(&Problem, usize, &GhostedValues, &mut DirectSums) -> Result<(), FemError>,
    ) -> Result<(), DistributedError> {
        self.sum_at_then(x, k, add, |_, _| Ok(()))
    }

    /// [`Assembler::sum_at`], then `then` on the lent storage ([`sum_into`]).
    pub(super) fn sum_at_then(
        &mut self,
        x: &Vector,
        k: &mut Matrix,
        add: impl FnOnce(&Problem, usize, &GhostedValues, &mut DirectSums) -> Result<(), FemError>,
        then: impl FnOnce(&mut LocalRows, &Range<usize>) -> Result<(), DistributedError>,
    ) -> Result<(), DistributedError> {
        let ghost_values = self.scatter.gather(x)?;
        let part = self.part;
        let (problem, ghost_rows) = (&self.problem, &mut self.ghost_rows);
        let numbering = &self.numbering;
        x.read(|owned_values| {
            let state = GhostedValues {
                num_dofs: problem.num_dofs(),
                owned: problem.dofs.owned[part].clone(),
                owned_values,
                ghosts: &problem.dofs.ghosts[part],
                ghost_values: &ghost_values,
            };
            sum_into(
                problem,
                part,
                numbering,
                ghost_rows,
                k,
                |target| Ok(add(problem, part, &state, target)?),
                then,
            )
        })?
    }

    /// [`sum_into`] without a state (the mass matrix).
    pub(super) fn sum_constant(
        &mut self,
        k: &mut Matrix,
        add: impl FnOnce(&Problem, usize, &mut DirectSums) -> Result<(), FemError>,
    ) -> Result<(), DistributedError> {
        let (problem, part) = (&self.problem, self.part);
        sum_into(
            problem,
            part,
            &self.numbering,
            &mut self.ghost_rows,
            k,
            |target| Ok(add(problem, part, target)?),
            |_, _| Ok(()),
        )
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

    /// Ends a matrix assembly whose owned rows were summed into `k`'s storage and ghost rows into
    /// `self.ghost_rows` (if `summed` is Ok): ghost rows added through the stash, final assembly;
    /// an error on any rank is an error on every rank. Collective.
    pub(super) fn hand_over(
        &mut self,
        summed: Result<(), DistributedError>,
        k: &mut Matrix,
    ) -> Result<(), DistributedError> {
        // Every rank reaches the collective assembly, also after a local failure.
        let added = summed.and_then(|()| self.add_ghost_rows(k));
        let finished = k.assemble();
        self.agree(added)?;
        Ok(finished?)
    }

    /// The ghost rows' sums to their owners (PETSc's stash, added at assembly).
    pub(super) fn add_ghost_rows(&mut self, k: &mut Matrix) -> Result<(), DistributedError> {
        let (pattern, values) = (&self.ghost_rows.pattern, &self.ghost_rows.values);
        let numbering = &self.numbering;
        let global = |d: usize| numbering.as_ref().map_or(d, |n| n.global_of_local[d]) as Int;
        for (g, &r) in self.problem.dofs.ghosts[self.part].iter().enumerate() {
            self.off_rows.clear();
            self.off_rows
                .extend(pattern.row(g).iter().map(|&c| global(c)));
            k.add_values(
                &[global(r)],
                &self.off_rows,
                &values[pattern.row_ptr[g]..pattern.row_ptr[g + 1]],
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

/// Sums `add`'s element matrices of part `part` into `k`'s owned rows in PETSc's storage (both
/// blocks zeroed first) and into `ghost_rows` (zeroed first), then runs `then` on the lent
/// storage (with the owned range, in the problem's numbering). An entry outside the pattern is an
/// error. Local.
pub(super) fn sum_into(
    problem: &Problem,
    part: usize,
    numbering: &Option<Numbering>,
    ghost_rows: &mut CsrMatrix,
    k: &mut Matrix,
    add: impl FnOnce(&mut DirectSums) -> Result<(), DistributedError>,
    then: impl FnOnce(&mut LocalRows, &Range<usize>) -> Result<(), DistributedError>,
) -> Result<(), DistributedError> {
    let owned = problem.dofs.owned[part].clone();
    let ghosts = &problem.dofs.ghosts[part][..];
    ghost_rows.values.fill(0.0);
    k.with_local_rows(|mut rows| {
        if rows.diagonal.row_ptr.len() < owned.len() + 1 {
            return Err(DistributedError::Layout(
                "the matrix has fewer rows than the owned dofs".into(),
            ));
        }
        rows.diagonal.values.fill(0.0);
        // The off-diagonal block's column of each ghost (-1: none, its column is in no owned row).
        let mut off_column = vec![-1 as Int; ghosts.len()];
        if let Some((block, garray)) = &mut rows.off_diagonal {
            block.values.fill(0.0);
            for (g, &d) in ghosts.iter().enumerate() {
                let global = numbering.as_ref().map_or(d, |n| n.global_of_local[d]) as Int;
                if let Ok(p) = garray.binary_search(&global) {
                    off_column[g] = p as Int;
                }
            }
        }
        let mut target = DirectSums {
            owned: owned.clone(),
            ghosts,
            off_column: &off_column,
            rows: &mut rows,
            ghost_rows,
            outside: None,
        };
        add(&mut target)?;
        if let Some((r, c)) = target.outside {
            return Err(DistributedError::Layout(format!(
                "entry ({r}, {c}) (local dofs) outside the matrix's pattern"
            )));
        }
        then(&mut rows, &owned)
    })?
}

/// Largest element matrix [`DirectSums`] takes (Taylor–Hood's 15 local dofs fit).
const MAX_LOCAL: usize = 32;

/// fem's matrix target on the lent storage of a PETSc matrix's owned rows ([`sum_into`]): each
/// element row merged into the stored row (its columns sorted once per element), other ranks'
/// rows into the ghost rows' local sums. The problem's numbering is the global order (a piece is
/// renumbered so), so a row's columns in it are in PETSc's storage order; an owned column `c` is
/// the diagonal block's column `c - owned.start`, a ghost's is given by `off_column`.
pub(super) struct DirectSums<'a, 'b> {
    owned: Range<usize>,
    ghosts: &'a [usize],
    off_column: &'a [Int],
    rows: &'a mut LocalRows<'b>,
    ghost_rows: &'a mut CsrMatrix,
    /// The first entry outside the pattern (local row, column).
    outside: Option<(usize, usize)>,
}

impl DirectSums<'_, '_> {
    /// Adds `local[order[s]]` at the columns `key[s]` (sorted) of `block`'s row `row`; false if
    /// one is not stored.
    #[inline]
    fn merge(
        block: &mut BlockMut,
        row: usize,
        key: &[Int],
        order: &[usize],
        local: &[f64],
    ) -> bool {
        let (start, end) = (block.row_ptr[row] as usize, block.row_ptr[row + 1] as usize);
        let cols = &block.col[start..end];
        let vals = &mut block.values[start..end];
        let mut k = 0;
        for (&c, &j) in key.iter().zip(order) {
            while k < cols.len() && cols[k] < c {
                k += 1;
            }
            if k == cols.len() || cols[k] != c {
                return false;
            }
            vals[k] += local[j];
        }
        true
    }
}

impl MatrixTarget for DirectSums<'_, '_> {
    fn add_matrix(&mut self, rows: &[usize], cols: &[usize], values: &[f64]) {
        let n = cols.len();
        if self.outside.is_some() {
            return;
        }
        if n > MAX_LOCAL {
            self.outside = Some((rows[0], cols[0]));
            return;
        }
        let mut order = [0usize; MAX_LOCAL];
        for (j, o) in order.iter_mut().enumerate().take(n) {
            *o = j;
        }
        order[..n].sort_unstable_by_key(|&j| cols[j]);
        // The sorted columns split into the diagonal block's (owned, the middle of the order)
        // and the off-diagonal block's (ghosts, before and after).
        let (mut dkey, mut dorder, mut nd) = ([0 as Int; MAX_LOCAL], [0usize; MAX_LOCAL], 0);
        let (mut okey, mut oorder, mut no) = ([0 as Int; MAX_LOCAL], [0usize; MAX_LOCAL], 0);
        let mut no_column = None;
        for &j in &order[..n] {
            let c = cols[j];
            if self.owned.contains(&c) {
                dkey[nd] = (c - self.owned.start) as Int;
                dorder[nd] = j;
                nd += 1;
            } else {
                match self.ghosts.binary_search(&c).map(|g| self.off_column[g]) {
                    Ok(p) if p >= 0 => {
                        okey[no] = p;
                        oorder[no] = j;
                        no += 1;
                    }
                    _ => no_column = Some(c),
                }
            }
        }
        for (i, &r) in rows.iter().enumerate() {
            let local = &values[i * n..(i + 1) * n];
            if self.owned.contains(&r) {
                let row = r - self.owned.start;
                let stored = no_column.is_none()
                    && Self::merge(
                        &mut self.rows.diagonal,
                        row,
                        &dkey[..nd],
                        &dorder[..nd],
                        local,
                    )
                    && (no == 0
                        || self.rows.off_diagonal.as_mut().is_some_and(|(block, _)| {
                            Self::merge(block, row, &okey[..no], &oorder[..no], local)
                        }));
                if !stored {
                    self.outside = Some((r, no_column.unwrap_or(cols[0])));
                    return;
                }
            } else {
                let Ok(g) = self.ghosts.binary_search(&r) else {
                    self.outside = Some((r, cols[0]));
                    return;
                };
                let pattern = &self.ghost_rows.pattern;
                let (start, end) = (pattern.row_ptr[g], pattern.row_ptr[g + 1]);
                let row_cols = &pattern.col[start..end];
                let row_vals = &mut self.ghost_rows.values[start..end];
                let mut k = 0;
                for &j in &order[..n] {
                    let c = cols[j];
                    while k < row_cols.len() && row_cols[k] < c {
                        k += 1;
                    }
                    if k == row_cols.len() || row_cols[k] != c {
                        self.outside = Some((r, c));
                        return;
                    }
                    row_vals[k] += local[j];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The merge adds at the stored columns and refuses a column the row does not store.
    #[test]
    fn merge_adds_stored_entries_and_refuses_others() {
        let row_ptr: Vec<Int> = vec![0, 3, 5];
        let col: Vec<Int> = vec![0, 2, 5, 1, 2];
        let mut values = vec![0.0; 5];
        let mut block = BlockMut {
            row_ptr: &row_ptr,
            col: &col,
            values: &mut values,
        };
        // Element columns (local order) 5, 0: sorted 0, 5 at order 1, 0.
        let local = [10.0, 20.0];
        assert!(DirectSums::merge(&mut block, 0, &[0, 5], &[1, 0], &local));
        assert!(DirectSums::merge(&mut block, 1, &[2], &[0], &local));
        assert_eq!(block.values, &[20.0, 0.0, 10.0, 0.0, 10.0]);
        assert!(!DirectSums::merge(&mut block, 0, &[1], &[0], &local));
        assert!(!DirectSums::merge(&mut block, 1, &[2, 3], &[0, 1], &local));
        assert!(!DirectSums::merge(&mut block, 1, &[0], &[0], &local));
    }
}
