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

use super::{signed_area, BoundaryTag, Facet, Mesh, MeshError, Sector};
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
        if let Some(s) = self.sector {
            s.validate()?;
        }
        let radii = self.radii()?;
        let nt = self.resolved_ntheta()?;
        let nr = self.nr;
        let span = self.span();
        let full = self.sector.is_none();
        let nj = if full { nt } else { nt + 1 };
        let polar = |r: f64, th: f64| [r * th.cos(), r * th.sin()];
        let mut points = Vec::with_capacity((nr + 1) * nj);
        for &r in &radii {
            for j in 0..nj {
                points.push(polar(r, span * j as f64 / nt as f64));
            }
        }
        let v = |i: usize, j: usize| i * nj + (j % nj);
        let mut cells = Vec::with_capacity(
            nr * nt
                * if self.diagonals == Diagonals::Crossed {
                    4
                } else {
                    2
                },
        );
        let mut push = |points: &Vec<[f64; 2]>, mut t: [usize; 3]| {
            if signed_area(&[points[t[0]], points[t[1]], points[t[2]]]) < 0.0 {
                t.swap(1, 2);
            }
            cells.push(t);
        };
        for i in 0..nr {
            for j in 0..nt {
                let (a, b, c, d) = (v(i, j), v(i, j + 1), v(i + 1, j + 1), v(i + 1, j));
                match self.diagonals {
                    Diagonals::Alternating if (i + j) % 2 == 0 => {
                        push(&points, [a, b, c]);
                        push(&points, [a, c, d]);
                    }
                    Diagonals::Alternating => {
                        push(&points, [a, b, d]);
                        push(&points, [b, c, d]);
                    }
                    Diagonals::Crossed => {
                        let m = points.len();
                        let th = span * (j as f64 + 0.5) / nt as f64;
                        points.push(polar(0.5 * (radii[i] + radii[i + 1]), th));
                        for (p, q) in [(a, b), (b, c), (c, d), (d, a)] {
                            push(&points, [p, q, m]);
                        }
                    }
                }
            }
        }
        let mut facets = Vec::with_capacity(2 * nt + 2 * nr);
        for j in 0..nt {
            facets.push(Facet {
                vertices: [v(0, j), v(0, j + 1)],
                tag: BoundaryTag::Inner,
            });
            facets.push(Facet {
                vertices: [v(nr, j), v(nr, j + 1)],
                tag: BoundaryTag::Outer,
            });
        }
        if !full {
            for i in 0..nr {
                facets.push(Facet {
                    vertices: [v(i, 0), v(i + 1, 0)],
                    tag: BoundaryTag::CutStart,
                });
                facets.push(Facet {
                    vertices: [v(i, nt), v(i + 1, nt)],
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
}
