//! Quadrature on triangles in barycentric coordinates: `∫_T g dX ≈ |T| Σ_q w_q g(Σ_a λ_qa X_a)`.
//!
//! Degree 6 (Dunavant's 12-point rule, all weights positive, all points inside). Why degree 6
//! (physics.md §5): the coefficients A = tau + 2 Psi1 I and 2 Psi1 contain sqrt, exp and ln of |X|
//! and are not polynomials; the polynomial factors they multiply reach degree 4 (the Mini bubble's
//! gradient squared) or 2 (P2 gradients squared), so degree 6 integrates those factors exactly and
//! still resolves the quadratic part of the coefficient on each cell. The quadrature error is then
//! far below the O(h^2) polygonal-boundary error of the ground-state residual.

/// Barycentric points and weights (summing to 1) of the degree-6 rule.
pub const DEGREE6: [([f64; 3], f64); 12] = {
    const A1: f64 = 0.501_426_509_658_179;
    const B1: f64 = 0.249_286_745_170_910;
    const W1: f64 = 0.116_786_275_726_379;
    const A2: f64 = 0.873_821_971_016_996;
    const B2: f64 = 0.063_089_014_491_502;
    const W2: f64 = 0.050_844_906_370_207;
    const A3: f64 = 0.053_145_049_844_817;
    const B3: f64 = 0.310_352_451_033_784;
    const C3: f64 = 0.636_502_499_121_399;
    const W3: f64 = 0.082_851_075_618_374;
    [
        ([A1, B1, B1], W1),
        ([B1, A1, B1], W1),
        ([B1, B1, A1], W1),
        ([A2, B2, B2], W2),
        ([B2, A2, B2], W2),
        ([B2, B2, A2], W2),
        ([A3, B3, C3], W3),
        ([A3, C3, B3], W3),
        ([B3, A3, C3], W3),
        ([B3, C3, A3], W3),
        ([C3, A3, B3], W3),
        ([C3, B3, A3], W3),
    ]
};

/// The physical point of barycentric `l` in the triangle `p`.
#[inline]
pub fn point(p: &[[f64; 2]; 3], l: &[f64; 3]) -> [f64; 2] {
    [
        l[0] * p[0][0] + l[1] * p[1][0] + l[2] * p[2][0],
        l[0] * p[0][1] + l[1] * p[1][1] + l[2] * p[2][1],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫_T λ0^a λ1^b λ2^c = 2|T| a! b! c! / (a+b+c+2)!, exactly for a+b+c <= 6.
    #[test]
    fn degree6_rule_is_exact_to_degree_6() {
        let fact = |n: u32| (1..=n).map(f64::from).product::<f64>();
        for a in 0..=6u32 {
            for b in 0..=(6 - a) {
                for c in 0..=(6 - a - b) {
                    let q: f64 = DEGREE6
                        .iter()
                        .map(|(l, w)| {
                            w * l[0].powi(a as i32) * l[1].powi(b as i32) * l[2].powi(c as i32)
                        })
                        .sum();
                    let exact = 2.0 * fact(a) * fact(b) * fact(c) / fact(a + b + c + 2);
                    assert!((q - exact).abs() < 1e-14, "λ^({a},{b},{c}): {q} vs {exact}");
                }
            }
        }
    }
}
