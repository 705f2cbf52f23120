//! Self-contact of the deformed free face: the crease has formed when the face's polygon touches
//! or crosses itself. A sector's face is completed to the whole ring from its images first
//! (rotations of a periodic sector; reflections and rotations of a mirror one), so contact with
//! a neighbouring image counts too. No contact mechanics: restube stops there.

use crate::mesh::{CutCondition, Sector};

/// Where two non-adjacent edges of the face polygon cross.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// The crossing point (deformed configuration).
    pub point: [f64; 2],
    /// The polar angle of the crossing point.
    pub theta: f64,
}

fn rotate(p: [f64; 2], phi: f64) -> [f64; 2] {
    let (s, c) = phi.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

/// The reflection about the line through the origin at angle `phi`.
fn reflect(p: [f64; 2], phi: f64) -> [f64; 2] {
    let (s, c) = (2.0 * phi).sin_cos();
    [c * p[0] + s * p[1], s * p[0] - c * p[1]]
}

/// The closed polygon of the whole ring's face from the face polyline of the mesh (ordered by
/// reference angle; for a sector it runs from the start cut to the end cut, both included).
pub fn ring_polygon(face: &[[f64; 2]], sector: Option<Sector>) -> Vec<[f64; 2]> {
    let Some(s) = sector else {
        return face.to_vec();
    };
    if face.len() < 2 {
        return face.to_vec();
    }
    let beta = s.angle();
    let open = &face[..face.len() - 1]; // the end-cut point starts the next image
    match s.cut {
        CutCondition::Periodic => (0..s.k)
            .flat_map(|j| open.iter().map(move |&p| rotate(p, j as f64 * beta)))
            .collect(),
        CutCondition::Mirror => {
            // One period: the face, then its mirror image about the end cut, walked back.
            let mut period: Vec<[f64; 2]> = open.to_vec();
            period.extend(
                face[1..]
                    .iter()
                    .rev()
                    .map(|&p| reflect(p, beta))
                    .take(face.len() - 1),
            );
            let copies = s.k.div_ceil(2);
            (0..copies)
                .flat_map(|j| {
                    period
                        .iter()
                        .map(move |&p| rotate(p, 2.0 * j as f64 * beta))
                })
                .collect()
        }
    }
}

/// Whether segments ab and cd intersect (touching included); the point if so.
fn intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> Option<[f64; 2]> {
    let r = [b[0] - a[0], b[1] - a[1]];
    let s = [d[0] - c[0], d[1] - c[1]];
    let denom = r[0] * s[1] - r[1] * s[0];
    let q = [c[0] - a[0], c[1] - a[1]];
    if denom.abs() <= 1e-300 {
        return None; // parallel (collinear overlap does not happen between non-adjacent edges of a face)
    }
    let t = (q[0] * s[1] - q[1] * s[0]) / denom;
    let u = (q[0] * r[1] - q[1] * r[0]) / denom;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u))
        .then(|| [a[0] + t * r[0], a[1] + t * r[1]])
}

/// The first crossing of two non-adjacent edges of the closed polygon `p`, if any. Edges are
/// swept in order of their smallest x, so the cost is about n log n for a wrinkled circle.
pub fn self_crossing(p: &[[f64; 2]]) -> Option<Crossing> {
    let n = p.len();
    if n < 4 {
        return None;
    }
    let edge = |i: usize| (p[i], p[(i + 1) % n]);
    let mut order: Vec<(f64, f64, usize)> = (0..n)
        .map(|i| {
            let (a, b) = edge(i);
            (a[0].min(b[0]), a[0].max(b[0]), i)
        })
        .collect();
    order.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut active: Vec<(f64, usize)> = Vec::new();
    let mut best: Option<(f64, Crossing)> = None;
    for &(lo, hi, i) in &order {
        active.retain(|&(end, _)| end >= lo);
        let (a, b) = edge(i);
        for &(_, j) in &active {
            let adjacent = (i + 1) % n == j || (j + 1) % n == i;
            if adjacent {
                continue;
            }
            let (c, d) = edge(j);
            if let Some(x) = intersect(a, b, c, d) {
                let theta = x[1].atan2(x[0]);
                // Report the crossing nearest angle 0 so the answer does not depend on the sweep.
                let key = theta.rem_euclid(std::f64::consts::TAU);
                if best.is_none_or(|(k, _)| key < k) {
                    best = Some((key, Crossing { point: x, theta }));
                }
            }
        }
        active.push((hi, i));
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    fn wrinkled(n: usize, m: f64, a: f64) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = TAU * i as f64 / n as f64;
                let r = 1.0 + a * (m * t).cos();
                [r * t.cos(), r * t.sin()]
            })
            .collect()
    }

    #[test]
    fn circles_and_wrinkles_do_not_cross_but_a_fold_does() {
        assert!(self_crossing(&wrinkled(400, 8.0, 0.0)).is_none());
        assert!(self_crossing(&wrinkled(400, 8.0, 0.1)).is_none());
        // A lobe folded back over its neighbour: the radius wraps the angle past itself.
        let folded: Vec<[f64; 2]> = (0..400)
            .map(|i| {
                let t = TAU * i as f64 / 400.0;
                let phi = t + 0.3 * (8.0 * t).sin(); // angle non-monotone for 0.3 * 8 > 1
                let r = 1.0 + 0.05 * (8.0 * t).cos();
                [r * phi.cos(), r * phi.sin()]
            })
            .collect();
        let c = self_crossing(&folded).expect("a folded face crosses itself");
        assert!((c.point[0].hypot(c.point[1]) - 1.0).abs() < 0.1);
    }

    #[test]
    fn sector_images_rebuild_the_ring() {
        let ring = wrinkled(64, 4.0, 0.1);
        // Periodic sector 2 pi / 4: points 0..=16.
        let periodic = ring_polygon(
            &ring[..=16],
            Some(Sector {
                k: 4,
                cut: CutCondition::Periodic,
            }),
        );
        assert_eq!(periodic.len(), 64);
        for (p, q) in periodic.iter().zip(&ring) {
            assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
        }
        // Mirror sector pi / 4 (k = 8) of the even mode cos(4 theta): points 0..=8.
        let mirror = ring_polygon(
            &ring[..=8],
            Some(Sector {
                k: 8,
                cut: CutCondition::Mirror,
            }),
        );
        assert_eq!(mirror.len(), 64);
        for (p, q) in mirror.iter().zip(&ring) {
            assert!(
                (p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12,
                "{p:?} vs {q:?}"
            );
        }
        assert!((reflect([1.0, 0.0], PI / 4.0)[1] - 1.0).abs() < 1e-15);
    }
}
