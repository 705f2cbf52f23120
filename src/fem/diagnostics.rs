//! Diagnostics of a state: the radial displacement of a face, `u_R(Theta) = u . e_R` at the face's
//! vertices, and its Fourier content
//!
//! ```text
//! c_m = (2 - δ_m0) / span ∫_0^span u_R(Theta) e^{-i m Theta} dTheta,   |c_m| the amplitude of mode m
//! ```
//! (span = 2 pi for the full annulus, the sector angle otherwise; trapezoidal rule on the
//! piecewise-linear trace, so resolved for m well below the number of face vertices).

use super::{FemError, Problem};
use crate::mesh::BoundaryTag;
use std::f64::consts::TAU;

/// The radial displacement along one face, sorted by angle.
#[derive(Debug, Clone, PartialEq)]
pub struct FaceProfile {
    pub theta: Vec<f64>,
    pub u_r: Vec<f64>,
    /// The angle the profile covers (2 pi, or the sector angle).
    pub span: f64,
}

impl Problem {
    /// u_R at the vertices of face `tag` for state `x`.
    pub fn face_profile(&self, x: &[f64], tag: BoundaryTag) -> Result<FaceProfile, FemError> {
        if x.len() != self.num_dofs() {
            return Err(FemError::StateLength { got: x.len(), expected: self.num_dofs() });
        }
        let verts = self.mesh.face_vertices(tag);
        if verts.is_empty() {
            return Err(crate::mesh::MeshError::MissingFace(tag.name()).into());
        }
        let mut pts: Vec<(f64, f64)> = verts
            .iter()
            .map(|&v| {
                let [x1, x2] = self.mesh.points[v];
                let d = self.dofs.node_dof[self.frames.node_of_vertex[v]];
                let (sn, cs) = self.frames.angle_of_vertex[v].sin_cos();
                let (a, b) = (x[d], x[d + 1]);
                let u = [cs * a - sn * b, sn * a + cs * b];
                let r = x1.hypot(x2);
                (x2.atan2(x1).rem_euclid(TAU), (u[0] * x1 + u[1] * x2) / r)
            })
            .collect();
        let span = self.mesh.sector.map_or(TAU, |s| s.angle());
        if self.mesh.sector.is_some() {
            // the end cut sits at angle span; keep it there rather than at 0 after rem_euclid
            for p in pts.iter_mut() {
                if p.0 > span + 1e-9 {
                    p.0 -= TAU;
                }
            }
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(FaceProfile { theta: pts.iter().map(|p| p.0).collect(), u_r: pts.iter().map(|p| p.1).collect(), span })
    }
}

/// `|c_m|` for m = 0..=m_max of a face profile (see the module docs).
pub fn fourier_amplitudes(profile: &FaceProfile, m_max: usize) -> Vec<f64> {
    let (th, u) = (&profile.theta, &profile.u_r);
    let n = th.len();
    let full = (profile.span - TAU).abs() < 1e-12;
    // segments (i, i+1), plus the wrap-around segment for the full annulus
    let segs = if full { n } else { n.saturating_sub(1) };
    (0..=m_max)
        .map(|m| {
            let (mut re, mut im) = (0.0, 0.0);
            for i in 0..segs {
                let j = (i + 1) % n;
                let (t0, mut t1) = (th[i], th[j]);
                if j == 0 {
                    t1 += TAU;
                }
                let h = 0.5 * (t1 - t0);
                for (t, v) in [(t0, u[i]), (t1, u[j])] {
                    re += h * v * (m as f64 * t).cos();
                    im -= h * v * (m as f64 * t).sin();
                }
            }
            let scale = if m == 0 { 1.0 } else { 2.0 } / profile.span;
            scale * re.hypot(im)
        })
        .collect()
}
