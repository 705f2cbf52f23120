//! Degrees of freedom: which global unknowns each cell touches, numbered so that every part of a
//! [`Partition`] owns one contiguous range.
//!
//! Entities and their dofs:
//! - node (a vertex, or the class of identified vertices on periodic cuts): `ux, uy, q`;
//! - edge (Taylor–Hood): `ux, uy`; cell (Mini): the bubble's `bx, by`.
//!
//! An entity belongs to the lowest-numbered part among the cells that use it. Part `p` numbers
//! its nodes, then its edges, then its bubbles, after all dofs of parts `< p`. The ghosts of `p`
//! are the dofs its cells touch that other parts own. Displacement dofs are in the node's frame
//! ([`NodeFrames`]); the cell's slot angles rotate them into Cartesian components.

use super::FemError;
use crate::mesh::{BoundaryTag, Mesh, NodeFrames, Partition};
use std::collections::HashMap;
use std::ops::Range;

/// The mixed element.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ElementKind {
    /// P1 + cubic bubble / P1 (11 local dofs).
    Mini,
    /// The Mini element with the bubble statically condensed (9 local dofs; exact, see
    /// [`super::mini`]): the same discrete solution with 2 fewer unknowns per cell.
    MiniCondensed,
    /// P2 / P1 (15 local dofs).
    TaylorHood,
}

impl ElementKind {
    /// Local dofs per cell.
    pub fn local_dofs(self) -> usize {
        match self {
            ElementKind::Mini => super::mini::N,
            ElementKind::MiniCondensed => super::mini::NC,
            ElementKind::TaylorHood => super::taylor_hood::N,
        }
    }

    /// Displacement slots (2 dofs each) per cell: vertices, then bubble or edges.
    pub fn slots(self) -> usize {
        match self {
            ElementKind::Mini => 4,
            ElementKind::MiniCondensed => 3,
            ElementKind::TaylorHood => 6,
        }
    }
}

/// The most displacement slots of a cell (Taylor–Hood's three vertices and three edges).
const MAX_SLOTS: usize = 6;

/// The most local dofs of a cell (Taylor–Hood's 15).
const MAX_LOCAL_DOFS: usize = 15;

/// [`DofMap::cell`]: one cell's global dofs, a slice of `usize` by `Deref`.
#[derive(Debug, Clone, Copy)]
pub struct CellDofs {
    dofs: [usize; MAX_LOCAL_DOFS],
    len: usize,
}

impl std::ops::Deref for CellDofs {
    type Target = [usize];
    #[inline]
    fn deref(&self) -> &[usize] {
        &self.dofs[..self.len]
    }
}

/// The global numbering of one problem's dofs.
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    pub kind: ElementKind,
    pub num_dofs: usize,
    /// Global dofs of every cell, `kind.local_dofs()` per cell, in the element's local order
    /// (32-bit: 4 B per cell dof; [`DofMap::cell`] gives them as `usize`).
    pub cell_dofs: Vec<u32>,
    /// The cells with a non-zero slot frame angle (increasing): zero almost everywhere, so only
    /// these cells' angles are kept ([`DofMap::slot_angles`]).
    pub rotated_cells: Vec<usize>,
    /// Frame angle of each displacement slot of the rotated cells, `kind.slots()` per cell.
    pub rotated_angles: Vec<f64>,
    /// Whether any slot of the cell has a non-zero angle.
    pub rotated: Vec<bool>,
    /// First dof (`ux`; `uy` and `q` follow) of each node.
    pub node_dof: Vec<usize>,
    /// First dof of each edge node (Taylor–Hood), indexed like [`Self::edge_node_of_edge`].
    pub edge_dof: Vec<usize>,
    /// For each mesh edge ([`Mesh::edges`] order), its edge node (Taylor–Hood).
    pub edge_node_of_edge: Vec<usize>,
    /// Mesh edges ([`Mesh::edges`]), kept for diagnostics and interpolation (Taylor–Hood).
    pub edges: Vec<[usize; 2]>,
    /// First dof of each cell's bubble (Mini).
    pub bubble_dof: Vec<usize>,
    /// The dofs part `p` owns.
    pub owned: Vec<Range<usize>>,
    /// The dofs part `p`'s cells touch that other parts own (sorted).
    pub ghosts: Vec<Vec<usize>>,
}

impl DofMap {
    pub fn new(
        mesh: &Mesh,
        frames: &NodeFrames,
        kind: ElementKind,
        partition: &Partition,
    ) -> Result<Self, FemError> {
        let parts = partition.parts;
        let nc = mesh.num_cells();
        if partition.part_of_cell.len() != nc || partition.part_of_cell.iter().any(|&p| p >= parts)
        {
            return Err(crate::mesh::MeshError::Partition {
                cells: nc,
                parts,
                why: "the partition does not match the mesh",
            }
            .into());
        }
        let (edges, cell_edges) = if kind == ElementKind::TaylorHood {
            mesh.edges()
        } else {
            (Vec::new(), Vec::new())
        };
        // Edge nodes: edges with the same pair of nodes are one (periodic cuts).
        let mut edge_node_of_edge = Vec::with_capacity(edges.len());
        let mut key_to_node: HashMap<[usize; 2], usize> = HashMap::with_capacity(edges.len());
        for e in &edges {
            let (a, b) = (frames.node_of_vertex[e[0]], frames.node_of_vertex[e[1]]);
            let n = key_to_node.len();
            edge_node_of_edge.push(*key_to_node.entry([a.min(b), a.max(b)]).or_insert(n));
        }
        let num_edge_nodes = key_to_node.len();

        // Owners: the lowest part using the entity.
        let mut node_owner = vec![usize::MAX; frames.num_nodes];
        let mut edge_owner = vec![usize::MAX; num_edge_nodes];
        for (c, t) in mesh.cells.iter().enumerate() {
            let p = partition.part_of_cell[c];
            for &v in t {
                let n = frames.node_of_vertex[v];
                node_owner[n] = node_owner[n].min(p);
            }
            if kind == ElementKind::TaylorHood {
                for &e in &cell_edges[c] {
                    let n = edge_node_of_edge[e];
                    edge_owner[n] = edge_owner[n].min(p);
                }
            }
        }
        let bucket = |owner: &[usize]| {
            let mut b: Vec<Vec<usize>> = vec![Vec::new(); parts];
            for (i, &p) in owner.iter().enumerate() {
                if p != usize::MAX {
                    b[p].push(i);
                }
            }
            b
        };
        let (node_buckets, edge_buckets) = (bucket(&node_owner), bucket(&edge_owner));
        let cell_buckets = bucket(&partition.part_of_cell);

        let mut node_dof = vec![usize::MAX; frames.num_nodes];
        let mut edge_dof = vec![usize::MAX; num_edge_nodes];
        let mut bubble_dof = if kind == ElementKind::Mini {
            vec![0; nc]
        } else {
            Vec::new()
        };
        let mut owned = Vec::with_capacity(parts);
        let mut next = 0;
        for p in 0..parts {
            let start = next;
            for &n in &node_buckets[p] {
                node_dof[n] = next;
                next += 3;
            }
            for &e in &edge_buckets[p] {
                edge_dof[e] = next;
                next += 2;
            }
            if kind == ElementKind::Mini {
                for &c in &cell_buckets[p] {
                    bubble_dof[c] = next;
                    next += 2;
                }
            }
            owned.push(start..next);
        }

        let nl = kind.local_dofs();
        let ns = kind.slots();
        if u32::try_from(next).is_err() {
            return Err(FemError::Unsupported(
                "more dofs than 32-bit cell dof numbers hold",
            ));
        }
        let mut cell_dofs: Vec<u32> = Vec::with_capacity(nl * nc);
        let mut slot_angles = [0.0f64; MAX_SLOTS];
        let mut rotated = vec![false; nc];
        let (mut rotated_cells, mut rotated_angles) = (Vec::new(), Vec::new());
        for (c, t) in mesh.cells.iter().enumerate() {
            let slot_angles = &mut slot_angles[..ns];
            slot_angles.fill(0.0);
            for (s, &v) in t.iter().enumerate() {
                let d = node_dof[frames.node_of_vertex[v]];
                cell_dofs.extend([d as u32, d as u32 + 1]);
                slot_angles[s] = frames.angle_of_vertex[v];
            }
            match kind {
                ElementKind::Mini => {
                    cell_dofs.extend([bubble_dof[c] as u32, bubble_dof[c] as u32 + 1])
                }
                ElementKind::MiniCondensed => {}
                ElementKind::TaylorHood => {
                    for (i, &e) in cell_edges[c].iter().enumerate() {
                        let d = edge_dof[edge_node_of_edge[e]];
                        cell_dofs.extend([d as u32, d as u32 + 1]);
                        let (a, b) = (edges[e][0], edges[e][1]);
                        let (pa, pb) = (frames.angle_of_vertex[a], frames.angle_of_vertex[b]);
                        slot_angles[3 + i] = if pa == pb { pa } else { 0.0 };
                    }
                }
            }
            for &v in t {
                cell_dofs.push(node_dof[frames.node_of_vertex[v]] as u32 + 2);
            }
            rotated[c] = slot_angles.iter().any(|&a| a != 0.0);
            if rotated[c] {
                rotated_cells.push(c);
                rotated_angles.extend_from_slice(slot_angles);
            }
        }

        let mut ghosts = vec![Vec::new(); parts];
        for (c, &p) in partition.part_of_cell.iter().enumerate() {
            for d in cell_dofs[nl * c..nl * (c + 1)].iter().map(|&d| d as usize) {
                if !owned[p].contains(&d) {
                    ghosts[p].push(d);
                }
            }
        }
        for g in ghosts.iter_mut() {
            g.sort_unstable();
            g.dedup();
        }
        Ok(DofMap {
            kind,
            num_dofs: next,
            cell_dofs,
            rotated_cells,
            rotated_angles,
            rotated,
            node_dof,
            edge_dof,
            edge_node_of_edge,
            edges,
            bubble_dof,
            owned,
            ghosts,
        })
    }

    /// Renumbers dof `d` as `new_of_old[d]` (a permutation) on one part's piece of a mesh,
    /// where part `part` now owns `owned` and nothing is known of the other parts' ranges: they
    /// become empty, and only `part`'s ghosts (recomputed from its cells) are kept.
    pub fn renumber(
        &mut self,
        new_of_old: &[usize],
        part: usize,
        owned: Range<usize>,
        part_of_cell: &[usize],
    ) {
        let map = |v: &mut Vec<usize>| {
            v.iter_mut()
                .filter(|d| **d != usize::MAX)
                .for_each(|d| *d = new_of_old[*d])
        };
        self.cell_dofs
            .iter_mut()
            .for_each(|d| *d = new_of_old[*d as usize] as u32);
        map(&mut self.node_dof);
        map(&mut self.edge_dof);
        map(&mut self.bubble_dof);
        let parts = self.owned.len();
        self.owned = (0..parts)
            .map(|q| match q.cmp(&part) {
                std::cmp::Ordering::Less => owned.start..owned.start,
                std::cmp::Ordering::Equal => owned.clone(),
                std::cmp::Ordering::Greater => owned.end..owned.end,
            })
            .collect();
        let nl = self.kind.local_dofs();
        let mut ghosts: Vec<usize> = part_of_cell
            .iter()
            .enumerate()
            .filter(|(_, &p)| p == part)
            .flat_map(|(c, _)| {
                self.cell_dofs[nl * c..nl * (c + 1)]
                    .iter()
                    .map(|&d| d as usize)
            })
            .filter(|d| !owned.contains(d))
            .collect();
        ghosts.sort_unstable();
        ghosts.dedup();
        self.ghosts = vec![Vec::new(); parts];
        self.ghosts[part] = ghosts;
    }

    /// The frame angles of cell `c`'s displacement slots (`kind.slots()` of them).
    #[inline]
    pub fn slot_angles(&self, c: usize) -> &[f64] {
        const ZEROS: [f64; MAX_SLOTS] = [0.0; MAX_SLOTS];
        let ns = self.kind.slots();
        if !self.rotated[c] {
            return &ZEROS[..ns];
        }
        let k = self
            .rotated_cells
            .binary_search(&c)
            .expect("a rotated cell has angles");
        &self.rotated_angles[ns * k..ns * (k + 1)]
    }

    /// The global dofs of cell `c` (a copy, as `usize`).
    #[inline]
    pub fn cell(&self, c: usize) -> CellDofs {
        let n = self.kind.local_dofs();
        let mut dofs = [0usize; MAX_LOCAL_DOFS];
        for (d, &s) in dofs.iter_mut().zip(&self.cell_dofs[n * c..n * (c + 1)]) {
            *d = s as usize;
        }
        CellDofs { dofs, len: n }
    }

    /// The part owning dof `d`.
    pub fn owner(&self, d: usize) -> usize {
        self.owned.partition_point(|r| r.end <= d)
    }

    /// Displacement dofs to fix: both components on the faces `clamped`, and the normal
    /// (second frame) component on mirror cuts. Sorted, without repeats.
    pub fn constrained(
        &self,
        mesh: &Mesh,
        frames: &NodeFrames,
        clamped: &[BoundaryTag],
    ) -> Vec<usize> {
        let mut fixed = Vec::new();
        let edge_index: HashMap<[usize; 2], usize> = self
            .edges
            .iter()
            .enumerate()
            .map(|(i, &e)| (e, i))
            .collect();
        let edge_dof_of = |f: &crate::mesh::Facet| {
            let [a, b] = f.vertices;
            edge_index
                .get(&[a.min(b), a.max(b)])
                .map(|&e| self.edge_dof[self.edge_node_of_edge[e]])
        };
        for f in &mesh.facets {
            if clamped.contains(&f.tag) {
                for v in f.vertices {
                    let d = self.node_dof[frames.node_of_vertex[v]];
                    fixed.extend([d, d + 1]);
                }
                if let Some(d) = edge_dof_of(f) {
                    fixed.extend([d, d + 1]);
                }
            }
        }
        if !frames.normal_constrained.is_empty() {
            for &n in &frames.normal_constrained {
                fixed.push(self.node_dof[n] + 1);
            }
            for f in mesh
                .facets
                .iter()
                .filter(|f| matches!(f.tag, BoundaryTag::CutStart | BoundaryTag::CutEnd))
            {
                if let Some(d) = edge_dof_of(f) {
                    fixed.push(d + 1);
                }
            }
        }
        fixed.sort_unstable();
        fixed.dedup();
        fixed
    }
}
