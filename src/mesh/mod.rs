//! Triangle meshes of the tube's cross-section (the reference annulus `r_inner <= |X| <= r_outer`).
//!
//! A [`Mesh`] is a list of vertices, counter-clockwise triangles and tagged boundary edges
//! (facets). It comes from the structured generator ([`annulus`]), possibly a sector of angle
//! `2 pi / k` whose two cut edges are periodic or mirror planes ([`Sector`]), or from a Gmsh
//! MSH 4.1 file ([`gmsh`]). [`validate`] rejects inverted or degenerate cells, missing face groups
//! and faces whose radii do not match the tube; [`partition`] splits the cells into K parts.

pub mod annulus;
mod error;
pub mod gmsh;
pub mod imperfection;
pub mod local;
pub mod partition;
pub mod sector;
pub mod validate;

pub use annulus::{AnnulusMesh, Diagonals, Grading};
pub use error::MeshError;
pub use imperfection::radial_imperfection;
pub use local::{GlobalIds, LocalMesh};
pub use partition::Partition;
pub use sector::{CutCondition, NodeFrames, Sector};

/// Which part of the boundary a facet (boundary edge) lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BoundaryTag {
    /// The inner face `|X| = r_inner`.
    Inner,
    /// The outer face `|X| = r_outer`.
    Outer,
    /// The cut edge of a sector at angle 0.
    CutStart,
    /// The cut edge of a sector at angle `2 pi / k`.
    CutEnd,
}

impl BoundaryTag {
    /// The physical-group name used in MSH files.
    pub fn name(self) -> &'static str {
        match self {
            BoundaryTag::Inner => "inner",
            BoundaryTag::Outer => "outer",
            BoundaryTag::CutStart => "cut_start",
            BoundaryTag::CutEnd => "cut_end",
        }
    }

    /// The tag named `name` in an MSH file (case-insensitive), if it is one of ours.
    pub fn from_name(name: &str) -> Option<Self> {
        let all = [
            BoundaryTag::Inner,
            BoundaryTag::Outer,
            BoundaryTag::CutStart,
            BoundaryTag::CutEnd,
        ];
        all.into_iter()
            .find(|t| t.name().eq_ignore_ascii_case(name.trim()))
    }
}

/// One boundary edge and the face it lies on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Facet {
    pub vertices: [usize; 2],
    pub tag: BoundaryTag,
}

/// A triangle mesh of (a sector of) the annulus.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Vertex coordinates X = (X1, X2).
    pub points: Vec<[f64; 2]>,
    /// Triangles as counter-clockwise vertex triples.
    pub cells: Vec<[usize; 3]>,
    /// Tagged boundary edges.
    pub facets: Vec<Facet>,
    /// `Some` for a sector of angle `2 pi / k` (the cut edges lie on angles 0 and `2 pi / k`).
    pub sector: Option<Sector>,
}

impl Mesh {
    pub fn num_vertices(&self) -> usize {
        self.points.len()
    }

    pub fn num_cells(&self) -> usize {
        self.cells.len()
    }

    /// The three vertex coordinates of cell `c`.
    #[inline]
    pub fn cell_points(&self, c: usize) -> [[f64; 2]; 3] {
        let [a, b, d] = self.cells[c];
        [self.points[a], self.points[b], self.points[d]]
    }

    /// Signed area of cell `c` (positive when counter-clockwise).
    pub fn signed_area(&self, c: usize) -> f64 {
        signed_area(&self.cell_points(c))
    }

    /// The sorted, deduplicated vertices of the facets tagged `tag`.
    pub fn face_vertices(&self, tag: BoundaryTag) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .facets
            .iter()
            .filter(|f| f.tag == tag)
            .flat_map(|f| f.vertices)
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// All edges as sorted vertex pairs, each once, in a deterministic order, and for every cell
    /// the indices of its three edges (edge `i` is opposite vertex `i`).
    pub fn edges(&self) -> (Vec<[usize; 2]>, Vec<[usize; 3]>) {
        let mut all: Vec<([usize; 2], usize, usize)> = Vec::with_capacity(3 * self.cells.len());
        for (c, t) in self.cells.iter().enumerate() {
            for i in 0..3 {
                let (a, b) = (t[(i + 1) % 3], t[(i + 2) % 3]);
                all.push(([a.min(b), a.max(b)], c, i));
            }
        }
        all.sort_unstable();
        let mut edges: Vec<[usize; 2]> = Vec::new();
        let mut cell_edges = vec![[0usize; 3]; self.cells.len()];
        for (e, c, i) in all {
            if edges.last() != Some(&e) {
                edges.push(e);
            }
            cell_edges[c][i] = edges.len() - 1;
        }
        (edges, cell_edges)
    }
}

/// Twice-halved cross product: the signed area of a triangle.
#[inline]
pub fn signed_area(p: &[[f64; 2]; 3]) -> f64 {
    0.5 * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
}
