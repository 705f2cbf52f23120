//! One part's piece of a partitioned mesh: the part's cells plus one ghost layer (the cells of
//! other parts that share a node with one of its cells), with local indices and the global
//! vertex and cell ids they stand for.
//!
//! ```text
//! local cells    = { c : part(c) = p }  ∪  { c : c shares a node with a cell of part p }
//! local vertices = the vertices of the local cells, sorted by global id
//! local facets   = the global boundary facets that are edges of local cells
//! ```
//! A node is a vertex, or on a periodic sector the pair of a start-cut vertex and its end-cut
//! partner ([`super::NodeFrames`]): there the first and last parts are neighbours across the
//! cuts, and each local vertex records the global vertex standing for its node
//! ([`GlobalIds::node`]), from which [`LocalMesh::frames`] makes the piece's frames.
//! Every cell that touches a node, edge or bubble of part p's cells is local, so which part
//! owns such an entity (the lowest part among its cells, [`crate::fem::DofMap`]) is decided
//! from the local mesh alone. Local cells and vertices keep the global order, and nodes the
//! order of their standing vertices, so a numbering made in global order stays in global order
//! on each piece.
//!
//! A [`LocalMesh`] comes from [`LocalMesh::extract`] (a whole mesh and a partition, e.g. a Gmsh
//! mesh on the rank that read it) or directly from the structured generator
//! ([`super::AnnulusMesh::build_part`]), which never builds the whole mesh.

use super::{BoundaryTag, CutCondition, Facet, Mesh, MeshError, NodeFrames, Partition, Sector};
use std::collections::{HashMap, HashSet};

/// Global ids of a [`LocalMesh`]'s vertices and cells.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GlobalIds {
    /// The part whose piece this is.
    pub part: usize,
    /// Global id of each local vertex (increasing).
    pub vertex: Vec<usize>,
    /// Global id of the vertex standing for each local vertex's node: its own, except on a
    /// periodic sector's end cut, whose vertices share the node of their start-cut partners
    /// (which need not be on the piece).
    pub node: Vec<usize>,
    /// Global id of each local cell (increasing).
    pub cell: Vec<usize>,
    /// The number of cells of the whole mesh.
    pub num_cells: usize,
}

/// One part's cells plus one ghost layer (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct LocalMesh {
    /// The piece with local vertex and cell indices.
    pub mesh: Mesh,
    /// The part of each local cell (`parts` as in the whole partition).
    pub partition: Partition,
    pub ids: GlobalIds,
}

/// A cell of the whole mesh: global id, global vertices (counter-clockwise) and part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct GlobalCell {
    pub id: usize,
    pub vertices: [usize; 3],
    pub part: usize,
}

impl LocalMesh {
    /// Part `part`'s piece of `mesh` partitioned by `partition`.
    pub fn extract(mesh: &Mesh, partition: &Partition, part: usize) -> Result<Self, MeshError> {
        check_part(partition, mesh.num_cells(), part)?;
        // Nodes (not vertices): across a periodic sector's cuts, the ghost layer is the cells
        // on the other cut. Elsewhere every vertex is its own node.
        let identified = match mesh.sector {
            Some(s) if s.cut == CutCondition::Periodic => {
                Some(NodeFrames::new(mesh)?.node_vertices())
            }
            _ => None,
        };
        let node = |v: usize| identified.as_ref().map_or(v, |n| n[v]);
        let mut owned_node = vec![false; mesh.num_vertices()];
        for (c, t) in mesh.cells.iter().enumerate() {
            if partition.part_of_cell[c] == part {
                t.iter().for_each(|&v| owned_node[node(v)] = true);
            }
        }
        let cells = mesh
            .cells
            .iter()
            .enumerate()
            .filter(|(c, t)| {
                partition.part_of_cell[*c] == part || t.iter().any(|&v| owned_node[node(v)])
            })
            .map(|(c, &t)| GlobalCell {
                id: c,
                vertices: t,
                part: partition.part_of_cell[c],
            })
            .collect();
        Self::from_cells(
            part,
            partition.parts,
            mesh.num_cells(),
            cells,
            |v| (mesh.points[v], node(v)),
            mesh.facets.iter().copied(),
            mesh.sector,
        )
    }

    /// The piece made of `cells` (global ids and vertices, any order, each once), each global
    /// vertex's point and the vertex standing for its node ([`GlobalIds::node`]) from
    /// `vertex_of(global vertex)`, and those of `facets` (global vertices) that are edges of
    /// `cells`.
    pub(crate) fn from_cells(
        part: usize,
        parts: usize,
        num_cells: usize,
        mut cells: Vec<GlobalCell>,
        vertex_of: impl Fn(usize) -> ([f64; 2], usize),
        facets: impl Iterator<Item = Facet>,
        sector: Option<Sector>,
    ) -> Result<Self, MeshError> {
        cells.sort_unstable_by_key(|c| c.id);
        if !cells.iter().any(|c| c.part == part) {
            return Err(MeshError::Partition {
                cells: num_cells,
                parts,
                why: "a part has no cells",
            });
        }
        let mut vertex: Vec<usize> = cells.iter().flat_map(|c| c.vertices).collect();
        vertex.sort_unstable();
        vertex.dedup();
        let local_of: HashMap<usize, usize> =
            vertex.iter().enumerate().map(|(l, &g)| (g, l)).collect();
        let edges: HashSet<[usize; 2]> = cells
            .iter()
            .flat_map(|c| {
                let t = c.vertices;
                (0..3).map(move |i| {
                    let (a, b) = (t[i], t[(i + 1) % 3]);
                    [a.min(b), a.max(b)]
                })
            })
            .collect();
        let key = |f: &Facet| {
            let [a, b] = f.vertices;
            ([a.min(b), a.max(b)], f.tag)
        };
        let mut facets: Vec<Facet> = facets.filter(|f| edges.contains(&key(f).0)).collect();
        // One order whatever the source's (the global facets' sorted by their vertices).
        facets.sort_by_key(key);
        facets.dedup_by_key(|f| key(f));
        let facets = facets
            .into_iter()
            .map(|f| Facet {
                vertices: f.vertices.map(|v| local_of[&v]),
                tag: f.tag,
            })
            .collect();
        let mesh = Mesh {
            points: vertex.iter().map(|&v| vertex_of(v).0).collect(),
            cells: cells
                .iter()
                .map(|c| c.vertices.map(|v| local_of[&v]))
                .collect(),
            facets,
            sector,
        };
        Ok(LocalMesh {
            mesh,
            partition: Partition {
                parts,
                part_of_cell: cells.iter().map(|c| c.part).collect(),
            },
            ids: GlobalIds {
                part,
                node: vertex.iter().map(|&v| vertex_of(v).1).collect(),
                vertex,
                cell: cells.iter().map(|c| c.id).collect(),
                num_cells,
            },
        })
    }

    /// The part whose piece this is.
    pub fn part(&self) -> usize {
        self.ids.part
    }

    /// The local indices of the part's own cells.
    pub fn owned_cells(&self) -> Vec<usize> {
        self.partition.cells_of(self.ids.part)
    }

    /// The piece's node frames: from its own cuts on a mirror sector, from the global
    /// identification ([`GlobalIds::node`]) on a periodic one.
    pub fn frames(&self) -> Result<NodeFrames, MeshError> {
        match self.mesh.sector {
            Some(s) if s.cut == CutCondition::Periodic => {
                NodeFrames::periodic(&self.mesh, &self.ids.vertex, &self.ids.node, s.angle())
            }
            _ => NodeFrames::new(&self.mesh),
        }
    }
}

/// A [`LocalMesh`] as integers and coordinates, to send it to its rank
/// ([`LocalMesh::to_words`], [`LocalMesh::from_words`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Words {
    pub ints: Vec<u64>,
    pub reals: Vec<f64>,
}

const TAGS: [BoundaryTag; 4] = [
    BoundaryTag::Inner,
    BoundaryTag::Outer,
    BoundaryTag::CutStart,
    BoundaryTag::CutEnd,
];

impl LocalMesh {
    /// The piece flattened: `[part, parts, num_cells, nv, nc, nf, sector k (0: none), cut
    /// (0 periodic, 1 mirror)]`, vertex ids, node vertex ids, cell ids, cells, cell parts, facets
    /// `(a, b, tag)`;
    /// the points' coordinates.
    pub fn to_words(&self) -> Words {
        let m = &self.mesh;
        let (k, cut) = m.sector.map_or((0, 0), |s| {
            (s.k as u64, u64::from(s.cut == CutCondition::Mirror))
        });
        let mut ints = vec![
            self.ids.part as u64,
            self.partition.parts as u64,
            self.ids.num_cells as u64,
            m.num_vertices() as u64,
            m.num_cells() as u64,
            m.facets.len() as u64,
            k,
            cut,
        ];
        ints.extend(self.ids.vertex.iter().map(|&v| v as u64));
        ints.extend(self.ids.node.iter().map(|&v| v as u64));
        ints.extend(self.ids.cell.iter().map(|&c| c as u64));
        ints.extend(m.cells.iter().flatten().map(|&v| v as u64));
        ints.extend(self.partition.part_of_cell.iter().map(|&p| p as u64));
        for f in &m.facets {
            let tag = TAGS.iter().position(|&t| t == f.tag).unwrap_or(0) as u64;
            ints.extend([f.vertices[0] as u64, f.vertices[1] as u64, tag]);
        }
        Words {
            ints,
            reals: m.points.iter().flatten().copied().collect(),
        }
    }

    /// The piece [`LocalMesh::to_words`] flattened (an error if the words are not one).
    pub fn from_words(w: &Words) -> Result<Self, MeshError> {
        let bad = |why: &str| MeshError::Msh(format!("a received mesh piece is malformed: {why}"));
        let head = w.ints.get(..8).ok_or_else(|| bad("short header"))?;
        let [part, parts, num_cells, nv, nc, nf, k, cut] =
            [0, 1, 2, 3, 4, 5, 6, 7].map(|i| head[i] as usize);
        if w.ints.len() != 8 + 2 * nv + 5 * nc + 3 * nf || w.reals.len() != 2 * nv {
            return Err(bad("lengths do not match its header"));
        }
        let mut at = 8;
        let mut take = |n: usize| {
            let s = &w.ints[at..at + n];
            at += n;
            s.iter().map(|&x| x as usize).collect::<Vec<usize>>()
        };
        let (vertex, node, cell, flat, part_of_cell, facets) = (
            take(nv),
            take(nv),
            take(nc),
            take(3 * nc),
            take(nc),
            take(3 * nf),
        );
        if flat.iter().any(|&v| v >= nv)
            || facets
                .chunks(3)
                .any(|f| f[0] >= nv || f[1] >= nv || f[2] >= 4)
            || part_of_cell.iter().any(|&p| p >= parts)
        {
            return Err(bad("an index out of range"));
        }
        let sector = match k {
            0 => None,
            k => Some(Sector::new(
                k,
                if cut == 1 {
                    CutCondition::Mirror
                } else {
                    CutCondition::Periodic
                },
            )?),
        };
        Ok(LocalMesh {
            mesh: Mesh {
                points: w.reals.chunks_exact(2).map(|p| [p[0], p[1]]).collect(),
                cells: flat.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
                facets: facets
                    .chunks_exact(3)
                    .map(|f| Facet {
                        vertices: [f[0], f[1]],
                        tag: TAGS[f[2]],
                    })
                    .collect(),
                sector,
            },
            partition: Partition {
                parts,
                part_of_cell,
            },
            ids: GlobalIds {
                part,
                vertex,
                node,
                cell,
                num_cells,
            },
        })
    }
}

pub(crate) fn check_part(
    partition: &Partition,
    cells: usize,
    part: usize,
) -> Result<(), MeshError> {
    if partition.part_of_cell.len() != cells || part >= partition.parts {
        return Err(MeshError::Partition {
            cells,
            parts: partition.parts,
            why: "the partition does not match the mesh, or the part is not one of it",
        });
    }
    Ok(())
}
