//! Affine triangle geometry: area and the constant gradients of the barycentric coordinates,
//! `grad λ_a = (Y_{a+1} - Y_{a+2}, X_{a+2} - X_{a+1}) / (2 |T|)` (indices mod 3, counter-clockwise).

/// Area and barycentric gradients of one triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellGeometry {
    pub area: f64,
    pub grad: [[f64; 2]; 3],
}

impl CellGeometry {
    #[inline]
    pub fn new(p: &[[f64; 2]; 3]) -> Self {
        let two_area =
            (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]);
        let inv = 1.0 / two_area;
        let mut grad = [[0.0; 2]; 3];
        for (a, g) in grad.iter_mut().enumerate() {
            let (j, k) = ((a + 1) % 3, (a + 2) % 3);
            *g = [(p[j][1] - p[k][1]) * inv, (p[k][0] - p[j][0]) * inv];
        }
        CellGeometry {
            area: 0.5 * two_area,
            grad,
        }
    }
}

/// a × b = a1 b2 - a2 b1.
#[inline(always)]
pub fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// a . b.
#[inline(always)]
pub fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// S v for symmetric S = [S11, S12, S22].
#[inline(always)]
pub fn sym_mul(s: [f64; 3], v: [f64; 2]) -> [f64; 2] {
    [s[0] * v[0] + s[1] * v[1], s[1] * v[0] + s[2] * v[1]]
}

/// M v for M = [[m0, m1], [m2, m3]].
#[inline(always)]
pub fn mat_mul(m: [f64; 4], v: [f64; 2]) -> [f64; 2] {
    [m[0] * v[0] + m[1] * v[1], m[2] * v[0] + m[3] * v[1]]
}

/// cof M = [[M22, -M21], [-M12, M11]] (so that d det M = cof M : dM).
#[inline(always)]
pub fn cofactor(m: [f64; 4]) -> [f64; 4] {
    [m[3], -m[2], -m[1], m[0]]
}
