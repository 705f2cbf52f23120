//! The structured annulus mesh: `nr` radial layers x `ntheta` angular layers of quadrilaterals in
//! polar coordinates, each cut into triangles.
//!
//! ```text
//! R_i = r_inner + (r_outer - r_inner) s_i,   s_0 = 0 < s_1 < ... < s_nr = 1
//! Theta_j = j * span / ntheta,               span = 2 pi (full annulus) or 2 pi / k (sector)
//! ```
//! Uniform layers have `s_i = i / nr`; [`Grading`] makes the layer thicknesses a geometric
//! progression, thinnest at the face that wrinkles. The default `ntheta` makes the cells square at
//! the mid radius: `ntheta = round(span R_mid / h_R)`. The diagonals either alternate in a
//! checkerboard or cross (four triangles about each quad's centre): a single diagonal direction
//! everywhere would give the mesh a handedness that biases the wrinkling mode.

use super::local::{GlobalCell, LocalMesh};
use super::{signed_area, BoundaryTag, Facet, Mesh, MeshError, Partition, Sector};
use crate::model::Tube;
use std::f64::consts::PI;

/// How each polar quadrilateral is cut into triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Diagonals {
    /// Two triangles per quad, the diagonal direction alternating in a checkerboard. The default
    /// `ntheta` of the full annulus is even; an odd one given explicitly leaves one seam (the
    /// columns `ntheta - 1` and `0` have the same diagonal), as in the legacy FEniCS meshes.
    Alternating,
    /// Four triangles per quad about an extra vertex at its centre ("union jack").
    Crossed,
}

/// Radial grading: layer thicknesses in geometric progression, the thinnest at `toward`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grading {
    /// The face the layers are refined toward ([`BoundaryTag::Inner`] or [`BoundaryTag::Outer`]).
    pub toward: BoundaryTag,
    /// Thickest over thinnest layer (>= 1; 1 is uniform).
    pub ratio: f64,
}

/// Parameters of a structured annulus (or sector) mesh; [`AnnulusMesh::build`] makes it.
#[derive(Debug, Clone, PartialEq)]
pub struct AnnulusMesh {
    pub r_inner: f64,
    pub r_outer: f64,
    /// Number of radial layers.
    pub nr: usize,
    /// Number of angular layers; `None` picks square cells at the mid radius.
    pub ntheta: Option<usize>,
    pub diagonals: Diagonals,
    pub grading: Option<Grading>,
    /// `Some` meshes only the sector `0 <= Theta <= 2 pi / k`.
    pub sector: Option<Sector>,
}

impl AnnulusMesh {
    /// The full annulus of `tube` with `nr` uniform radial layers and alternating diagonals.
    pub fn new(tube: &Tube, nr: usize) -> Self {
        AnnulusMesh {
            r_inner: tube.r_inner,
            r_outer: tube.r_outer,
            nr,
            ntheta: None,
            diagonals: Diagonals::Alternating,
            grading: None,
            sector: None,
        }
    }

    pub fn ntheta(mut self, n: usize) -> Self {
        self.ntheta = Some(n);
        self
    }

    pub fn diagonals(mut self, d: Diagonals) -> Self {
        self.diagonals = d;
        self
    }

    pub fn graded(mut self, toward: BoundaryTag, ratio: f64) -> Self {
        self.grading = Some(Grading { toward, ratio });
        self
    }

    pub fn sector(mut self, s: Sector) -> Self {
        self.sector = Some(s);
        self
    }

    /// The angle the mesh spans: 2 pi, or 2 pi / k for a sector.
    pub fn span(&self) -> f64 {
        self.sector.map_or(2.0 * PI, |s| s.angle())
    }

    /// The radii `R_0 = r_inner < ... < R_nr = r_outer` of the layer interfaces.
    pub fn radii(&self) -> Result<Vec<f64>, MeshError> {
        let nr = self.nr;
        let (ri, ro) = (self.r_inner, self.r_outer);
        if !(ri.is_finite() && ro.is_finite() && ri > 0.0 && ro > ri) {
            return Err(MeshError::Parameter {
                name: "r_inner",
                value: ri,
                why: "need 0 < r_inner < r_outer",
            });
        }
        if nr == 0 {
            return Err(MeshError::Parameter {
                name: "nr",
                value: 0.0,
                why: "need at least one radial layer",
            });
        }
        // Layer thicknesses t_l (l = 0 at the inner face), normalised to sum 1.
        let mut t: Vec<f64> = vec![1.0; nr];
        if let Some(g) = self.grading {
            if !(g.ratio.is_finite() && g.ratio >= 1.0) {
                return Err(MeshError::Parameter {
                    name: "grading ratio",
                    value: g.ratio,
                    why: "need a finite ratio >= 1",
                });
            }
            let q = if nr > 1 {
                g.ratio.powf(1.0 / (nr - 1) as f64)
            } else {
                1.0
            };
            match g.toward {
                BoundaryTag::Inner => t
                    .iter_mut()
                    .enumerate()
                    .for_each(|(l, x)| *x = q.powi(l as i32)),
                BoundaryTag::Outer => t
                    .iter_mut()
                    .enumerate()
                    .for_each(|(l, x)| *x = q.powi((nr - 1 - l) as i32)),
                _ => {
                    return Err(MeshError::Parameter {
                        name: "grading",
                        value: 0.0,
                        why: "grade toward the inner or the outer face",
                    })
                }
            }
        }
        let total: f64 = t.iter().sum();
        let mut r = Vec::with_capacity(nr + 1);
        let mut s = 0.0;
        r.push(ri);
        for x in &t[..nr - 1] {
            s += x / total;
            r.push(ri + (ro - ri) * s);
        }
        r.push(ro);
        Ok(r)
    }

    /// The number of angular layers: given, or square cells at the mid radius.
    pub fn resolved_ntheta(&self) -> Result<usize, MeshError> {
        let span = self.span();
        let n = match self.ntheta {
            Some(n) => n,
            None => {
                let h = (self.r_outer - self.r_inner) / self.nr.max(1) as f64;
                let n = (span * 0.5 * (self.r_inner + self.r_outer) / h)
                    .round()
                    .max(1.0) as usize;
                // Even on the ring (the checkerboard closes) and on mirror sectors (the mesh is
                // then symmetric about the sector's midline, as the modes are).
                let mirror = self
                    .sector
                    .is_some_and(|s| s.cut == super::CutCondition::Mirror);
                if (self.sector.is_none() || mirror) && self.diagonals == Diagonals::Alternating {
                    n + n % 2
                } else {
                    n
                }
            }
        };
        let min = if self.sector.is_some() { 1 } else { 3 };
        if n < min {
            return Err(MeshError::Parameter {
                name: "ntheta",
                value: n as f64,
                why: "need >= 3 (full annulus) or >= 1 (sector)",
            });
        }
        Ok(n)
    }

    /// Builds the mesh.
    pub fn build(&self) -> Result<Mesh, MeshError> {
        let g = self.layout()?;
        let mut points = Vec::with_capacity(g.num_vertices());
        for &r in &g.radii {
            for j in 0..g.nj {
                points.push(g.polar(r, j as f64));
            }
        }
        if g.crossed {
            for i in 0..g.nr {
                for j in 0..g.nt {
                    points.push(g.point(g.centre(i, j)));
                }
            }
        }
        let mut cells = Vec::with_capacity(g.nr * g.nt * g.per_quad());
        for i in 0..g.nr {
            for j in 0..g.nt {
                g.quad_cells(i, j, &mut |_, t| cells.push(t));
            }
        }
        let mut facets = Vec::with_capacity(2 * g.nt + 2 * g.nr);
        for j in 0..g.nt {
            g.column_facets(j, &mut |f| facets.push(f), false);
        }
        if !g.full {
            for i in 0..g.nr {
                facets.push(Facet {
                    vertices: [g.vertex(i, 0), g.vertex(i + 1, 0)],
                    tag: BoundaryTag::CutStart,
                });
                facets.push(Facet {
                    vertices: [g.vertex(i, g.nt), g.vertex(i + 1, g.nt)],
                    tag: BoundaryTag::CutEnd,
                });
            }
        }
        Ok(Mesh {
            points,
            cells,
            facets,
            sector: self.sector,
        })
    }

    /// The angular strip partition of [`AnnulusMesh::build`]'s mesh into `parts` parts: part p
    /// holds the quad columns `p nt / parts <= j < (p + 1) nt / parts`, all radial layers. The
    /// partition [`AnnulusMesh::build_part`] generates a piece of.
    pub fn strip_partition(&self, parts: usize) -> Result<Partition, MeshError> {
        let g = self.layout()?;
        g.check_parts(parts)?;
        let cells = g.nr * g.nt * g.per_quad();
        Ok(Partition {
            parts,
            part_of_cell: (0..cells)
                .map(|c| g.part_of_column((c / g.per_quad()) % g.nt, parts))
                .collect(),
        })
    }

    /// Part `part`'s piece (its cells plus one ghost layer, [`LocalMesh`]) of the mesh
    /// partitioned by [`AnnulusMesh::strip_partition`], generated directly: only the part's
    /// columns and their two neighbours are visited, nothing of the size of the whole mesh is made.
    /// Equal to `LocalMesh::extract(&self.build()?, &self.strip_partition(parts)?, part)`.
    pub fn build_part(&self, parts: usize, part: usize) -> Result<LocalMesh, MeshError> {
        let g = self.layout()?;
        g.check_parts(parts)?;
        if part >= parts {
            return Err(MeshError::Partition {
                cells: g.nr * g.nt * g.per_quad(),
                parts,
                why: "the part is not one of the partition",
            });
        }
        let (j0, j1) = (part * g.nt / parts, (part + 1) * g.nt / parts);
        // The part's columns, then the neighbour columns (wrapping on the ring, and across the
        // cuts of a periodic sector, whose end-cut vertices are start-cut nodes).
        let mut columns: Vec<usize> = (j0..j1).collect();
        let wraps = g.full || g.periodic;
        let before = if wraps {
            Some((j0 + g.nt - 1) % g.nt)
        } else {
            j0.checked_sub(1)
        };
        let after = if wraps {
            Some(j1 % g.nt)
        } else {
            (j1 < g.nt).then_some(j1)
        };
        for j in [before, after].into_iter().flatten() {
            if !(j0..j1).contains(&j) && !columns.contains(&j) {
                columns.push(j);
            }
        }
        let mut owned = Vec::new();
        let mut candidates = Vec::new();
        for &j in &columns {
            let mine = (j0..j1).contains(&j);
            for i in 0..g.nr {
                g.quad_cells(i, j, &mut |id, t| {
                    let c = GlobalCell {
                        id,
                        vertices: t,
                        part: g.part_of_column(j, parts),
                    };
                    if mine {
                        owned.push(c)
                    } else {
                        candidates.push(c)
                    }
                });
            }
        }
        let owned_nodes: std::collections::HashSet<usize> = owned
            .iter()
            .flat_map(|c| c.vertices.map(|v| g.node_vertex(v)))
            .collect();
        owned.extend(candidates.into_iter().filter(|c| {
            c.vertices
                .iter()
                .any(|&v| owned_nodes.contains(&g.node_vertex(v)))
        }));
        let mut facets = Vec::new();
        for &j in &columns {
            g.column_facets(j, &mut |f| facets.push(f), false);
            if !g.full && (j == 0 || j == g.nt - 1) {
                g.column_facets(j, &mut |f| facets.push(f), true);
            }
        }
        LocalMesh::from_cells(
            part,
            parts,
            g.nr * g.nt * g.per_quad(),
            owned,
            |v| (g.point(v), g.node_vertex(v)),
            facets.into_iter(),
            self.sector,
        )
    }

    /// The resolved structure of the mesh (checked parameters).
    fn layout(&self) -> Result<Layout, MeshError> {
        if let Some(s) = self.sector {
            s.validate()?;
        }
        let radii = self.radii()?;
        let nt = self.resolved_ntheta()?;
        let full = self.sector.is_none();
        Ok(Layout {
            nr: self.nr,
            nt,
            nj: if full { nt } else { nt + 1 },
            span: self.span(),
            full,
            periodic: self
                .sector
                .is_some_and(|s| s.cut == super::CutCondition::Periodic),
            crossed: self.diagonals == Diagonals::Crossed,
            radii,
        })
    }
}

/// The structured mesh's numbering: vertex `(i, j)` (radius i, angle j) is `i nj + j`, the centre
/// of quad `(i, j)` (crossed diagonals) `(nr + 1) nj + i nt + j`; quad `(i, j)`'s cells are
/// `(i nt + j) per_quad + t`.
struct Layout {
    nr: usize,
    nt: usize,
    nj: usize,
    span: f64,
    full: bool,
    /// A periodic sector: vertex `(i, nt)` of the end cut is the node of `(i, 0)`.
    periodic: bool,
    crossed: bool,
    radii: Vec<f64>,
}

impl Layout {
    fn num_vertices(&self) -> usize {
        (self.nr + 1) * self.nj + if self.crossed { self.nr * self.nt } else { 0 }
    }

    fn per_quad(&self) -> usize {
        if self.crossed {
            4
        } else {
            2
        }
    }

    fn vertex(&self, i: usize, j: usize) -> usize {
        i * self.nj + (j % self.nj)
    }

    /// The vertex standing for `v`'s node ([`crate::mesh::GlobalIds::node`]).
    fn node_vertex(&self, v: usize) -> usize {
        let grid = (self.nr + 1) * self.nj;
        if self.periodic && v < grid && v % self.nj == self.nt {
            v - self.nt
        } else {
            v
        }
    }

    fn centre(&self, i: usize, j: usize) -> usize {
        (self.nr + 1) * self.nj + i * self.nt + j
    }

    fn polar(&self, r: f64, j: f64) -> [f64; 2] {
        let th = self.span * j / self.nt as f64;
        [r * th.cos(), r * th.sin()]
    }

    /// The coordinates of global vertex `v`.
    fn point(&self, v: usize) -> [f64; 2] {
        let grid = (self.nr + 1) * self.nj;
        if v < grid {
            self.polar(self.radii[v / self.nj], (v % self.nj) as f64)
        } else {
            let (i, j) = ((v - grid) / self.nt, (v - grid) % self.nt);
            self.polar(0.5 * (self.radii[i] + self.radii[i + 1]), j as f64 + 0.5)
        }
    }

    /// The part of quad column `j` in the strip partition: the largest p with p nt / parts <= j.
    fn part_of_column(&self, j: usize, parts: usize) -> usize {
        ((j + 1) * parts - 1) / self.nt
    }

    fn check_parts(&self, parts: usize) -> Result<(), MeshError> {
        if parts == 0 || parts > self.nt {
            return Err(MeshError::Partition {
                cells: self.nr * self.nt * self.per_quad(),
                parts,
                why: "the strip partition needs 1 <= parts <= ntheta",
            });
        }
        Ok(())
    }

    /// Quad `(i, j)`'s counter-clockwise triangles with their global ids.
    fn quad_cells(&self, i: usize, j: usize, out: &mut impl FnMut(usize, [usize; 3])) {
        let (a, b, c, d) = (
            self.vertex(i, j),
            self.vertex(i, j + 1),
            self.vertex(i + 1, j + 1),
            self.vertex(i + 1, j),
        );
        let first = (i * self.nt + j) * self.per_quad();
        let mut k = 0;
        let mut push = |mut t: [usize; 3]| {
            if signed_area(&t.map(|v| self.point(v))) < 0.0 {
                t.swap(1, 2);
            }
            out(first + k, t);
            k += 1;
        };
        if self.crossed {
            let m = self.centre(i, j);
            for (p, q) in [(a, b), (b, c), (c, d), (d, a)] {
                push([p, q, m]);
            }
        } else if (i + j).is_multiple_of(2) {
            push([a, b, c]);
            push([a, c, d]);
        } else {
            push([a, b, d]);
            push([b, c, d]);
        }
    }

    /// The inner and outer facets of column `j` (`cuts = false`), or its cut facets (`cuts =
    /// true`: the start cut of column 0, the end cut of column nt - 1, of a sector).
    fn column_facets(&self, j: usize, out: &mut impl FnMut(Facet), cuts: bool) {
        if !cuts {
            out(Facet {
                vertices: [self.vertex(0, j), self.vertex(0, j + 1)],
                tag: BoundaryTag::Inner,
            });
            out(Facet {
                vertices: [self.vertex(self.nr, j), self.vertex(self.nr, j + 1)],
                tag: BoundaryTag::Outer,
            });
            return;
        }
        for i in 0..self.nr {
            if j == 0 {
                out(Facet {
                    vertices: [self.vertex(i, 0), self.vertex(i + 1, 0)],
                    tag: BoundaryTag::CutStart,
                });
            }
            if j == self.nt - 1 {
                out(Facet {
                    vertices: [self.vertex(i, self.nt), self.vertex(i + 1, self.nt)],
                    tag: BoundaryTag::CutEnd,
                });
            }
        }
    }
}
