//! The paper's geometric imperfection (section 4): every vertex moved radially by
//!
//! ```text
//! dR = A cos(m Theta) s,      s = (R - R_clamped) / (R_free - R_clamped)
//! ```
//! (1 on the free face, 0 on the clamped one), so the free face becomes `R_free + A cos(m Theta)`
//! and the clamped face stays a circle. The moved mesh is the reference configuration: the
//! residual stress is evaluated at its points, `u = 0` is no longer an equilibrium, and the
//! mode m is seeded.

use super::{Mesh, MeshError};

/// The mesh with every vertex moved radially by `amplitude cos(m Theta) s` (see the module docs).
/// The moved mesh must stay valid (no cell inverted), which holds while `|amplitude|` is small
/// against the cells' radial size.
pub fn radial_imperfection(
    mesh: &Mesh,
    m: u32,
    amplitude: f64,
    r_free: f64,
    r_clamped: f64,
) -> Result<Mesh, MeshError> {
    if !(amplitude.is_finite()
        && r_free.is_finite()
        && r_clamped.is_finite()
        && r_free != r_clamped)
    {
        return Err(MeshError::Parameter {
            name: "imperfection",
            value: amplitude,
            why: "need a finite amplitude and two distinct face radii",
        });
    }
    let mut moved = mesh.clone();
    for p in moved.points.iter_mut() {
        let r = p[0].hypot(p[1]);
        let theta = p[1].atan2(p[0]);
        let s = (r - r_clamped) / (r_free - r_clamped);
        let scale = (r + amplitude * (m as f64 * theta).cos() * s) / r;
        p[0] *= scale;
        p[1] *= scale;
    }
    if (0..moved.num_cells()).any(|c| moved.signed_area(c) <= 0.0) {
        return Err(MeshError::Parameter {
            name: "imperfection",
            value: amplitude,
            why:
                "the imperfection inverts a cell: use a smaller amplitude or a coarser radial mesh",
        });
    }
    Ok(moved)
}
