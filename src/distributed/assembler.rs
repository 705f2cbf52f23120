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
use super::targets::{MatrixBlocks, OwnedAndStash};
use super::DistributedError;
use crate::fem::{GhostedValues, Problem};
use crate::petsc::{Int, Matrix, Petsc, Scatter, Vector};
use std::ops::Range;

/// This rank's layout, ghost scatter and preallocation for one problem.
pub struct Assembler<'p> {
    problem: &'p Problem,
    petsc: Petsc,
    part: usize,
    owned: Range<usize>,
    scatter: Scatter,
    diagonal_nnz: Vec<usize>,
    off_diagonal_nnz: Vec<usize>,
    off_rows: Vec<Int>,
    off_values: Vec<f64>,
}

impl<'p> Assembler<'p> {
    /// Prepares rank `petsc.rank()`'s share: part `rank` of `problem`'s partition, which must
    /// have `petsc.size()` parts. Collective.
    pub fn new(petsc: &Petsc, problem: &'p Problem) -> Result<Self, DistributedError> {
        let (parts, size) = (problem.partition.parts, petsc.size() as usize);
        if parts != size {
            return Err(DistributedError::Layout(format!("the problem has {parts} parts for {size} ranks")));
        }
        if Int::try_from(problem.num_dofs()).is_err() {
            return Err(DistributedError::Layout(format!("{} dofs exceed PetscInt", problem.num_dofs())));
        }
        let part = petsc.rank() as usize;
        let owned = problem.dofs.owned[part].clone();
        let (diagonal_nnz, off_diagonal_nnz) = problem.pattern().block_counts(owned.clone());
        let template = Vector::new(petsc, owned.len())?;
        let ghosts: Vec<Int> = problem.dofs.ghosts[part].iter().map(|&d| d as Int).collect();
        let scatter = Scatter::new(&template, &ghosts)?;
        Ok(Assembler {
            problem,
            petsc: petsc.clone(),
            part,
            owned,
            scatter,
            diagonal_nnz,
            off_diagonal_nnz,
            off_rows: Vec::new(),
            off_values: Vec::new(),
        })
    }

    pub fn problem(&self) -> &'p Problem {
        self.problem
    }

    /// The part (= rank) this assembler works for.
    pub fn part(&self) -> usize {
        self.part
    }

    /// The global dofs this rank owns.
    pub fn owned(&self) -> Range<usize> {
        self.owned.clone()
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
        v.write(|local| local.copy_from_slice(&x[self.owned.clone()]))?;
        Ok(v)
    }

    /// The tangent's matrix, preallocated exactly for the problem's pattern (entries zero until
    /// [`Assembler::tangent`]). Collective.
    pub fn matrix(&self) -> Result<Matrix, DistributedError> {
        let n = self.owned.len();
        Ok(Matrix::new(&self.petsc, n, n, &self.diagonal_nnz, &self.off_diagonal_nnz)?)
    }

    /// `r = R(x)`: the residual at the distributed state `x`. Collective.
    pub fn residual(&mut self, x: &Vector, r: &mut Vector) -> Result<(), DistributedError> {
        self.check_layout(x)?;
        self.check_layout(r)?;
        let ghost_values = self.scatter.gather(x)?;
        let (problem, part, owned) = (self.problem, self.part, self.owned.clone());
        let (off_rows, off_values) = (&mut self.off_rows, &mut self.off_values);
        off_rows.clear();
        off_values.clear();
        // The local array of r is written directly; x is read through its own array.
        let assembled = x.read(|owned_values| {
            let state = GhostedValues {
                num_dofs: problem.num_dofs(),
                owned: owned.clone(),
                owned_values,
                ghosts: &problem.dofs.ghosts[part],
                ghost_values: &ghost_values,
            };
            r.write(|local| {
                local.fill(0.0);
                let mut target = OwnedAndStash { owned: owned.clone(), local, off_rows, off_values };
                problem.residual(&state, Some(part), &mut target)
            })
        });
        // Every rank reaches the collective assembly, also after a local failure.
        let local = match assembled {
            Ok(Ok(Ok(()))) => r.add_values(&self.off_rows, &self.off_values).map_err(DistributedError::from),
            Ok(Ok(Err(e))) => Err(e.into()),
            Ok(Err(e)) | Err(e) => Err(e.into()),
        };
        let finished = r.assemble();
        self.agree(local)?;
        Ok(finished?)
    }

    /// `k = K(x)`: the consistent tangent at the distributed state `x`, into a matrix from
    /// [`Assembler::matrix`]. Collective.
    pub fn tangent(&mut self, x: &Vector, k: &mut Matrix) -> Result<(), DistributedError> {
        self.check_layout(x)?;
        if k.ownership_range()? != self.owned {
            return Err(DistributedError::Layout("the matrix rows are not this rank's dofs".into()));
        }
        let ghost_values = self.scatter.gather(x)?;
        k.zero_entries()?;
        let (problem, part) = (self.problem, self.part);
        let assembled = x.read(|owned_values| {
            let state = GhostedValues {
                num_dofs: problem.num_dofs(),
                owned: self.owned.clone(),
                owned_values,
                ghosts: &problem.dofs.ghosts[part],
                ghost_values: &ghost_values,
            };
            problem.tangent(&state, Some(part), &mut MatrixBlocks(k))
        });
        let local = match assembled {
            Ok(r) => r.map_err(DistributedError::from),
            Err(e) => Err(e.into()),
        };
        let finished = k.assemble();
        self.agree(local)?;
        Ok(finished?)
    }

    /// An error on any rank becomes an error on every rank (the same message).
    fn agree(&self, local: Result<(), DistributedError>) -> Result<(), DistributedError> {
        match self.petsc.agree(local.map_err(|e| e.to_string())) {
            None => Ok(()),
            Some((rank, why)) => Err(DistributedError::Layout(format!("rank {rank}: {why}"))),
        }
    }

    fn check_global(&self, n: usize) -> Result<(), DistributedError> {
        if n != self.problem.num_dofs() {
            return Err(DistributedError::Layout(format!("a state of {n} values for {} dofs", self.problem.num_dofs())));
        }
        Ok(())
    }

    fn check_layout(&self, v: &Vector) -> Result<(), DistributedError> {
        if v.ownership_range()? != self.owned {
            return Err(DistributedError::Layout("the vector's entries are not this rank's dofs".into()));
        }
        Ok(())
    }
}
