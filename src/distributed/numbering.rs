//! The global dof numbering of a problem on a piece of a mesh ([`crate::mesh::LocalMesh`]), made
//! without anything global: each rank numbers its piece ([`crate::fem::DofMap`]), knows which
//! entities it owns (the lowest part among an entity's cells, all of them on the piece), and
//!
//! ```text
//! offset_p = sum_{q < p} owned_q                      (exclusive scan)
//! global(owned local dof d) = offset_p + d - first owned local dof
//! round 1: owner -> every part with a cell on the entity:  (entity key, global first dof)
//! round 2: a cell's part -> every part whose piece holds the cell:  (cell id, its global dofs)
//! ```
//! Keys are global ids: the vertex standing for a node ([`GlobalIds::node`]: itself, or across a
//! periodic sector's cuts its start-cut partner), an edge's sorted pair of node keys (bubbles come
//! with their cell in round 2). After round 1 a rank knows the numbers of every dof of its own cells, after
//! round 2 those of its ghost layer too. Each round is one all-to-all exchange (rsmpi) between
//! neighbouring pieces. The piece's problem is then renumbered in global order (so its owned dofs
//! are one range and each matrix row's columns keep PETSc's order), and the map kept.

use super::DistributedError;
use crate::fem::{ElementKind, Problem};
use crate::mesh::GlobalIds;
use crate::petsc::Petsc;
use mpi::collective::{CommunicatorCollectives, SystemOperation};
use mpi::datatype::{Partition, PartitionMut};
use mpi::traits::Communicator;
use mpi::Count;
use std::collections::{HashMap, HashSet};
use std::ops::Range;

/// The piece's dofs in the global numbering.
#[derive(Debug, Clone, PartialEq)]
pub struct Numbering {
    /// Global number of each local dof (increasing, after [`number`]'s renumbering).
    pub global_of_local: Vec<usize>,
    /// The local dofs this rank owns.
    pub owned: Range<usize>,
    /// Their global numbers.
    pub owned_global: Range<usize>,
    /// The number of dofs of the whole problem.
    pub num_global: usize,
}

/// No vertex (the second half of a node's key).
const NONE: u64 = u64::MAX;

/// Numbers `problem` (on the piece `ids` of rank `ids.part`) globally and renumbers it in global
/// order. Collective; an error on any rank is an error on every rank.
pub fn number(
    petsc: &Petsc,
    problem: &mut Problem,
    ids: &GlobalIds,
) -> Result<Numbering, DistributedError> {
    let comm = petsc.comm();
    let part = ids.part;
    let size = comm.size() as usize;
    let dofs = &problem.dofs;
    let owned = dofs.owned[part].clone();
    let n = problem.num_dofs();
    let mine = owned.len() as u64;
    let (mut offset, mut total) = (0u64, 0u64);
    comm.exclusive_scan_into(&mine, &mut offset, SystemOperation::sum());
    if part == 0 {
        offset = 0; // MPI leaves rank 0's exclusive scan undefined
    }
    comm.all_reduce_into(&mine, &mut total, SystemOperation::sum());
    let mut global = vec![usize::MAX; n];
    for d in owned.clone() {
        global[d] = offset as usize + d - owned.start;
    }

    let cells = &problem.mesh.cells;
    let parts_of_cell = &problem.partition.part_of_cell;
    let nl = problem.kind().local_dofs();
    let th = problem.kind() == ElementKind::TaylorHood;
    // A node is keyed by the global vertex standing for it (on a periodic sector's end cut, the
    // start-cut partner), an edge node by the pair of its nodes' keys.
    let vertex_key = |v: usize| [ids.node[v] as u64, NONE];
    let edge_key = |a: usize, b: usize| {
        let (ga, gb) = (ids.node[a] as u64, ids.node[b] as u64);
        [ga.min(gb), ga.max(gb)]
    };
    // The entities of cell c's displacement slots (vertices, then Taylor–Hood edges) with their
    // first dof and dof count (3 for a node: ux, uy, q; 2 for an edge).
    let entities = |c: usize| {
        let t = cells[c];
        let cd = dofs.cell(c);
        let mut out: Vec<([u64; 2], usize, usize)> =
            (0..3).map(|s| (vertex_key(t[s]), cd[2 * s], 3)).collect();
        if th {
            for i in 0..3 {
                let (a, b) = (t[(i + 1) % 3], t[(i + 2) % 3]);
                out.push((edge_key(a, b), cd[6 + 2 * i], 2));
            }
        }
        out
    };

    // Round 1: owned entities to the other parts with a cell on them.
    let mut sends: Vec<Vec<u64>> = vec![Vec::new(); size];
    let mut sent: HashSet<(usize, usize)> = HashSet::new();
    for (c, &q) in parts_of_cell.iter().enumerate() {
        if q == part {
            continue;
        }
        for (key, first, _) in entities(c) {
            if owned.contains(&first) && sent.insert((q, first)) {
                sends[q].extend([key[0], key[1], global[first] as u64]);
            }
        }
    }
    drop(sent);
    let received = exchange(comm, &sends)?;
    let mut failure: Option<String> = None;
    {
        let mut local_entity: HashMap<[u64; 2], (usize, usize)> = HashMap::new();
        for c in 0..cells.len() {
            if parts_of_cell[c] == part {
                for (key, first, count) in entities(c) {
                    local_entity.insert(key, (first, count));
                }
            }
        }
        for r in received.chunks_exact(3) {
            match local_entity.get(&[r[0], r[1]]) {
                Some(&(first, count)) => {
                    for k in 0..count {
                        global[first + k] = r[2] as usize + k;
                    }
                }
                None => {
                    failure.get_or_insert_with(|| {
                        format!(
                            "rank {part} was sent an entity {:?} none of its cells has",
                            [r[0], r[1]]
                        )
                    });
                }
            }
        }
    }

    // Round 2: own cells (with every global dof) to the parts whose pieces hold them: those
    // with a cell sharing one of its nodes.
    let node = &problem.frames.node_of_vertex;
    let mut cells_of_node: Vec<Vec<usize>> = vec![Vec::new(); problem.frames.num_nodes];
    for (c, t) in cells.iter().enumerate() {
        t.iter().for_each(|&v| cells_of_node[node[v]].push(c));
    }
    let mut sends: Vec<Vec<u64>> = vec![Vec::new(); size];
    for (c, t) in cells.iter().enumerate() {
        if parts_of_cell[c] != part {
            continue;
        }
        let mut to: Vec<usize> = t
            .iter()
            .flat_map(|&v| cells_of_node[node[v]].iter().map(|&d| parts_of_cell[d]))
            .filter(|&q| q != part)
            .collect();
        to.sort_unstable();
        to.dedup();
        for q in to {
            sends[q].push(ids.cell[c] as u64);
            sends[q].extend(dofs.cell(c).iter().map(|&d| {
                if global[d] == usize::MAX {
                    NONE
                } else {
                    global[d] as u64
                }
            }));
        }
    }
    drop(cells_of_node);
    let received = exchange(comm, &sends)?;
    for r in received.chunks_exact(nl + 1) {
        let Ok(c) = ids.cell.binary_search(&(r[0] as usize)) else {
            failure.get_or_insert_with(|| {
                format!("rank {part} was sent cell {} it does not hold", r[0])
            });
            continue;
        };
        for (i, &d) in dofs.cell(c).iter().enumerate() {
            let g = r[1 + i];
            if g == NONE || (global[d] != usize::MAX && global[d] != g as usize) {
                failure.get_or_insert_with(|| {
                    format!(
                        "cell {} has no consistent global dof in slot {i} on rank {part}",
                        r[0]
                    )
                });
            } else {
                global[d] = g as usize;
            }
        }
    }
    if let Some(d) = global.iter().position(|&g| g == usize::MAX) {
        failure.get_or_insert_with(|| format!("local dof {d} of rank {part} got no global number"));
    }
    if let Some((rank, why)) = petsc.agree(failure.map_or(Ok(()), Err)) {
        return Err(DistributedError::Layout(format!(
            "numbering on rank {rank}: {why}"
        )));
    }

    // Global order: sort the local dofs by their global numbers.
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by_key(|&d| global[d]);
    let mut new_of_old = vec![0; n];
    for (new, &old) in order.iter().enumerate() {
        new_of_old[old] = new;
    }
    let global_of_local: Vec<usize> = order.iter().map(|&d| global[d]).collect();
    drop((order, global));
    let owned_global = offset as usize..(offset + mine) as usize;
    let first = global_of_local.partition_point(|&g| g < owned_global.start);
    let owned_local = first..first + owned_global.len();
    problem.renumber(&new_of_old, part, owned_local.clone());
    Ok(Numbering {
        global_of_local,
        owned: owned_local,
        owned_global,
        num_global: total as usize,
    })
}

/// Sends `sends[q]` to rank q, returns what every rank sent here (in rank order). Collective.
fn exchange<C: CommunicatorCollectives>(
    comm: &C,
    sends: &[Vec<u64>],
) -> Result<Vec<u64>, DistributedError> {
    let count = |n: usize| {
        Count::try_from(n)
            .map_err(|_| DistributedError::Layout(format!("{n} values exceed an MPI count")))
    };
    let send_counts: Vec<Count> = sends
        .iter()
        .map(|s| count(s.len()))
        .collect::<Result<_, _>>()?;
    let mut recv_counts = vec![0 as Count; sends.len()];
    comm.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
    let displs = |c: &[Count]| {
        c.iter()
            .scan(0 as Count, |s, &x| {
                let d = *s;
                *s += x;
                Some(d)
            })
            .collect::<Vec<Count>>()
    };
    let (send_displs, recv_displs) = (displs(&send_counts), displs(&recv_counts));
    let flat: Vec<u64> = sends.concat();
    let mut received = vec![0u64; recv_counts.iter().map(|&c| c as usize).sum()];
    {
        let send = Partition::new(&flat[..], &send_counts[..], &send_displs[..]);
        let mut recv = PartitionMut::new(&mut received[..], &recv_counts[..], &recv_displs[..]);
        comm.all_to_all_varcount_into(&send, &mut recv);
    }
    Ok(received)
}
