//! Mode shapes: incompressible, localised on the wrinkling face, and solutions of the Stroh system.

use restube::model::{Potential, Tube};
use restube::stability::mode::mode_shape;
use restube::stability::{critical_amplitude, Faces, Sign, StabilityProblem, ThresholdSettings};

#[test]
fn mode_shapes_are_incompressible_and_localised_on_the_wrinkling_face() {
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            for faces in [Faces::Free, Faces::Clamped] {
                let m = 12;
                let p = StabilityProblem::new(
                    pot.clone(),
                    Tube::with_ratio(2.0).unwrap(),
                    sign,
                    faces,
                    m,
                )
                .unwrap();
                let a = critical_amplitude(&p, &ThresholdSettings::default())
                    .unwrap()
                    .unwrap()
                    * sign.factor();
                let mode = mode_shape(&p, a, &Default::default()).unwrap();
                let n = mode.r.len();
                assert!(n > 20);
                assert!(mode.u.iter().chain(&mode.v).all(|x| x.is_finite()));
                // tr Gamma = 0: dU/ds = -U - m V (s = ln R), checked by central differences.
                let mut worst: f64 = 0.0;
                for i in 1..n - 1 {
                    let (s0, s1) = (mode.r[i - 1].ln(), mode.r[i + 1].ln());
                    let du = (mode.u[i + 1] - mode.u[i - 1]) / (s1 - s0);
                    let rhs = -mode.u[i] - m as f64 * mode.v[i];
                    worst = worst.max((du - rhs).abs());
                }
                assert!(
                    worst < 2e-2 * m as f64,
                    "{pot} {sign:?} {faces:?}: incompressibility residual {worst}"
                );
                // Largest on the wrinkling face (inner for tensile, outer for compressive).
                let face = if sign == Sign::Tensile { 0 } else { n - 1 };
                let umax = mode.u.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                assert!((umax - 1.0).abs() < 1e-12);
                assert!(
                    mode.u[face] > 0.5,
                    "{pot} {sign:?}: U = {} on the face",
                    mode.u[face]
                );
                let other = if sign == Sign::Tensile { n - 1 } else { 0 };
                assert!(
                    mode.u[other].abs() < 0.2,
                    "{pot} {sign:?} {faces:?}: not localised: {}",
                    mode.u[other]
                );
                if faces == Faces::Clamped {
                    assert!(
                        mode.u[other].abs() < 1e-6 && mode.v[other].abs() < 1e-6,
                        "clamp: {} {}",
                        mode.u[other],
                        mode.v[other]
                    );
                }
            }
        }
    }
}
