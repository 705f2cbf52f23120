//! States between the ranks' pieces and rank 0, for output and `--resume`: a distributed vector
//! gathered on rank 0 only (in the global numbering: the owned ranges are contiguous in rank
//! order) and a vector rank 0 holds sent out in pieces; and a rank's dense view of its own
//! problem's dofs (owned and ghost values) for the measures of its own cells. Rank 0 holds the
//! gathered state only transiently, while it writes it.
use super::{Assembler, DistributedError};
use crate::fem::{DofValues, Problem};
use crate::petsc::Vector;

impl Assembler {
    /// The whole vector `x` in the global numbering on rank 0 (`None` elsewhere). Collective.
    pub fn gather_to_root(&self, x: &Vector) -> Result<Option<Vec<f64>>, DistributedError> {
        self.check_layout(x)?;
        let mine = x.local_values()?;
        let all = self.petsc.gather(&mine, false);
        Ok((self.petsc.rank() == 0).then_some(all))
    }

    /// A vector of this layout from the whole vector `x` on rank 0 (in the global numbering;
    /// `None` on the other ranks): each rank receives its owned entries. A wrong length on rank 0
    /// is an error on every rank. Collective.
    pub fn vector_from_root(&self, x: Option<&[f64]>) -> Result<Vector, DistributedError> {
        let mine = self
            .petsc
            .scatter(x, self.owned.len())
            .map_err(DistributedError::Layout)?;
        let mut v = self.vector()?;
        v.write(|local| local.copy_from_slice(&mine))?;
        Ok(v)
    }

    /// This rank's values of `x` at every dof of its problem (its piece's numbering): the owned
    /// ones and the ghosts; NaN at a dof of the ghost layer's outer cells, which it neither owns
    /// nor reads (no own cell has one). Collective.
    pub fn local_values(&mut self, x: &Vector) -> Result<Vec<f64>, DistributedError> {
        self.with_state(x, |p: &Problem, _, state| {
            Ok((0..p.num_dofs()).map(|d| state.value(d)).collect())
        })
    }

    /// The number of mesh nodes whose dofs this rank owns (the pressure dofs: one per node).
    pub fn owned_nodes(&self) -> usize {
        let owned = &self.owned;
        self.problem
            .dofs
            .node_dof
            .iter()
            .filter(|d| owned.contains(d))
            .count()
    }

    /// Whether this rank's cell `c` is one of its own (not of the ghost layer).
    pub fn owns_cell(&self, c: usize) -> bool {
        self.problem.partition.part_of_cell[c] == self.part
    }

    /// `f` applied to the problem, the assembler rebuilt on it with the same numbering (e.g.
    /// more constrained dofs: the pattern and layout do not change). Collective.
    pub fn rebuilt<E: ToString>(
        self,
        f: impl FnOnce(&mut Problem) -> Result<(), E>,
    ) -> Result<Assembler, DistributedError> {
        let Assembler {
            mut problem,
            petsc,
            part,
            owned,
            numbering,
            ..
        } = self;
        let changed = f(&mut problem).map_err(|e| e.to_string());
        if let Some((rank, why)) = petsc.agree(changed) {
            return Err(DistributedError::Layout(format!("rank {rank}: {why}")));
        }
        Self::with_layout(&petsc, problem, part, owned, numbering)
    }
}
