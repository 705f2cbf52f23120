//! Splitting the cells into K parts (one per MPI rank later; plain Rust here).
//!
//! - [`Partition::angular`]: K blocks of consecutive cell-centroid angles, the natural split of an
//!   annulus (each part a sector, interfaces two radial lines);
//! - [`Partition::bisection`]: recursive coordinate bisection of the centroids, for any mesh
//!   (a Gmsh mesh of another shape): split along the longer extent of the bounding box, in
//!   proportion to the number of parts on each side.
//!
//! Both give parts whose sizes differ by at most one cell.

use super::{Mesh, MeshError};

/// The part each cell belongs to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Partition {
    pub parts: usize,
    pub part_of_cell: Vec<usize>,
}

impl Partition {
    /// One part holding every cell.
    pub fn serial(mesh: &Mesh) -> Self {
        Partition {
            parts: 1,
            part_of_cell: vec![0; mesh.num_cells()],
        }
    }

    /// K angular blocks of (nearly) equal cell counts.
    pub fn angular(mesh: &Mesh, parts: usize) -> Result<Self, MeshError> {
        check(mesh, parts)?;
        let centroids = centroids(mesh);
        let mut order: Vec<(f64, usize)> = centroids
            .iter()
            .enumerate()
            .map(|(c, x)| (x[1].atan2(x[0]).rem_euclid(std::f64::consts::TAU), c))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let idx: Vec<usize> = order.into_iter().map(|(_, c)| c).collect();
        let mut part_of_cell = vec![0; mesh.num_cells()];
        split_evenly(&idx, parts, 0, &mut part_of_cell);
        Ok(Partition {
            parts,
            part_of_cell,
        })
    }

    /// K parts by recursive coordinate bisection of the cell centroids.
    pub fn bisection(mesh: &Mesh, parts: usize) -> Result<Self, MeshError> {
        check(mesh, parts)?;
        let centroids = centroids(mesh);
        let mut part_of_cell = vec![0; mesh.num_cells()];
        let mut idx: Vec<usize> = (0..mesh.num_cells()).collect();
        bisect(&centroids, &mut idx, parts, 0, &mut part_of_cell);
        Ok(Partition {
            parts,
            part_of_cell,
        })
    }

    /// The cells of part `p`, in increasing order.
    pub fn cells_of(&self, p: usize) -> Vec<usize> {
        (0..self.part_of_cell.len())
            .filter(|&c| self.part_of_cell[c] == p)
            .collect()
    }
}

fn check(mesh: &Mesh, parts: usize) -> Result<(), MeshError> {
    if parts == 0 || parts > mesh.num_cells() {
        return Err(MeshError::Partition {
            cells: mesh.num_cells(),
            parts,
            why: "need 1 <= parts <= number of cells",
        });
    }
    Ok(())
}

fn centroids(mesh: &Mesh) -> Vec<[f64; 2]> {
    (0..mesh.num_cells())
        .map(|c| {
            let p = mesh.cell_points(c);
            [
                (p[0][0] + p[1][0] + p[2][0]) / 3.0,
                (p[0][1] + p[1][1] + p[2][1]) / 3.0,
            ]
        })
        .collect()
}

/// Gives `idx` (in order) to parts `first .. first + parts` in chunks differing by at most one.
fn split_evenly(idx: &[usize], parts: usize, first: usize, out: &mut [usize]) {
    let n = idx.len();
    for (i, &c) in idx.iter().enumerate() {
        out[c] = first + i * parts / n;
    }
}

fn bisect(x: &[[f64; 2]], idx: &mut [usize], parts: usize, first: usize, out: &mut [usize]) {
    if parts == 1 {
        idx.iter().for_each(|&c| out[c] = first);
        return;
    }
    let extent = |d: usize| {
        let (lo, hi) = idx
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &c| {
                (l.min(x[c][d]), h.max(x[c][d]))
            });
        hi - lo
    };
    let d = if extent(0) >= extent(1) { 0 } else { 1 };
    idx.sort_by(|&a, &b| x[a][d].total_cmp(&x[b][d]).then(a.cmp(&b)));
    let left = parts / 2;
    let cut = idx.len() * left / parts;
    let (l, r) = idx.split_at_mut(cut);
    bisect(x, l, left, first, out);
    bisect(x, r, parts - left, first + left, out);
}
