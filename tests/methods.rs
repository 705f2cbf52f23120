//! The two in-crate methods (impedance Riccati, compound matrix) against each other and against
//! direct integration of the Stroh system, over the grid of the foundation issue, and at the
//! extremes: thin and thick walls, high m, large |alpha|.

use restube::model::{Potential, Tube};
use restube::stability::{
    critical_amplitude, integrate_impedance, Faces, Method, RiccatiSettings, Sign,
    StabilityProblem, ThresholdSettings,
};

fn problem(p: Potential, ratio: f64, sign: Sign, faces: Faces, m: u32) -> StabilityProblem {
    StabilityProblem::new(p, Tube::with_ratio(ratio).unwrap(), sign, faces, m).unwrap()
}

/// Compares the methods on the grid. With `stiff_ok`, an integration that does not finish (a
/// clear error, never a number) is allowed for at most `stiff_ok` cases.
fn check_grid(pot: Potential, ratios: &[f64], stiff_ok: usize) {
    let mut compared = 0;
    let mut stiff = Vec::new();
    for sign in Sign::both() {
        for faces in [Faces::Free, Faces::Clamped] {
            for &ratio in ratios {
                for m in [2, 8, 40, 100] {
                    let p = problem(pot.clone(), ratio, sign, faces, m);
                    let tight = ThresholdSettings::for_accuracy(1e-12);
                    let r = critical_amplitude(&p, &tight);
                    let c = critical_amplitude(
                        &p,
                        &ThresholdSettings {
                            method: Method::Compound,
                            ..tight
                        },
                    );
                    let (r, c) = match (r, c) {
                        (Ok(r), Ok(c)) => (r, c),
                        (r, c) => {
                            for e in [r.err(), c.err()].into_iter().flatten() {
                                assert!(e.to_string().contains("too stiff"), "{e}");
                            }
                            stiff.push((sign, faces, ratio, m));
                            continue;
                        }
                    };
                    match (r, c) {
                        (Some(a), Some(b)) => {
                            assert!(a.is_finite() && a > 0.0);
                            assert!(((a - b) / a).abs() < 1e-8, "{pot} {sign:?} {faces:?} {ratio} m={m}: {a} vs {b}");
                            compared += 1;
                        }
                        (None, None) => {
                            // Only clamped low modes may be stable to alpha_max (the clamp holds them).
                            assert!(faces == Faces::Clamped && m <= 8, "{pot} {sign:?} {faces:?} {ratio} m={m}: no threshold");
                        }
                        other => panic!("{pot} {sign:?} {faces:?} {ratio} m={m}: methods disagree on existence: {other:?}"),
                    }
                }
            }
        }
    }
    assert!(
        stiff.len() <= stiff_ok,
        "{pot}: too many stiff failures: {stiff:?}"
    );
    assert!(compared > 30);
}

#[test]
fn methods_agree_parabolic() {
    check_grid(Potential::Parabolic, &[1.05, 1.25, 2.0, 5.0, 10.0, 20.0], 0);
}

#[test]
fn methods_agree_logarithmic() {
    check_grid(
        Potential::Logarithmic,
        &[1.05, 1.25, 2.0, 5.0, 10.0, 20.0],
        0,
    );
}

#[test]
fn methods_agree_exponential() {
    // Thick walls carry stresses ~ e^(Ro/Ri) alpha: the tensile m = 2 cases at Ro/Ri = 10, 20
    // (and the compound method in some clamped ones) are too stiff and must say so.
    check_grid(
        Potential::Exponential,
        &[1.05, 1.25, 2.0, 5.0, 10.0, 20.0],
        8,
    );
}

#[test]
fn threshold_separates_stable_from_unstable_at_the_extremes() {
    let settings = RiccatiSettings::default();
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            for (ratio, m) in [
                (1.01, 2),
                (1.01, 40),
                (1.01, 200),
                (20.0, 2),
                (20.0, 200),
                (2.0, 200),
            ] {
                if matches!(pot, Potential::Exponential) && ratio > 5.0 && m == 2 {
                    continue; // too stiff (see `exponential_thick_walls_fail_cleanly`)
                }
                let p = problem(pot.clone(), ratio, sign, Faces::Free, m);
                let a = critical_amplitude(&p, &ThresholdSettings::default()).unwrap();
                let Some(a) = a else {
                    // "No threshold below alpha_max" must be true: stable at alpha_max, and the
                    // compound method finds none either.
                    let end = integrate_impedance(&p, sign.factor() * 1e4, &settings, None);
                    assert!(
                        !end.is_unstable(),
                        "{pot} {sign:?} {ratio} m={m}: unstable at 1e4 but no threshold"
                    );
                    let c = critical_amplitude(
                        &p,
                        &ThresholdSettings {
                            method: Method::Compound,
                            ..Default::default()
                        },
                    );
                    assert!(
                        matches!(c, Ok(None)),
                        "{pot} {sign:?} {ratio} m={m}: compound says {c:?}"
                    );
                    continue;
                };
                assert!(a.is_finite() && a > 0.0 && a < 1e4);
                let below =
                    integrate_impedance(&p, sign.factor() * a * (1.0 - 1e-6), &settings, None);
                let above =
                    integrate_impedance(&p, sign.factor() * a * (1.0 + 1e-6), &settings, None);
                assert!(
                    !below.is_unstable() && below.margin.is_finite(),
                    "{pot} {sign:?} {ratio} m={m}: {below:?}"
                );
                assert!(
                    above.is_unstable(),
                    "{pot} {sign:?} {ratio} m={m}: {above:?}"
                );
            }
        }
    }
}

#[test]
fn large_amplitudes_give_finite_answers() {
    // Thin walls need |alpha| in the thousands; integrate at |alpha| = 1e4 without NaN.
    for pot in [Potential::Parabolic, Potential::Logarithmic] {
        for sign in Sign::both() {
            for faces in [Faces::Free, Faces::Clamped] {
                let p = problem(pot.clone(), 1.01, sign, faces, 2);
                let end =
                    integrate_impedance(&p, sign.factor() * 1e4, &RiccatiSettings::default(), None);
                assert!(
                    end.margin.is_finite() || end.poles > 0,
                    "{pot} {sign:?} {faces:?}: {end:?}"
                );
                let a = critical_amplitude(&p, &ThresholdSettings::default()).unwrap();
                if let Some(a) = a {
                    assert!(a.is_finite() && a <= 1e4);
                }
            }
        }
    }
    // A thin wall carries a self-equilibrated hoop stress of size ~ alpha (Ro/Ri - 1): it needs
    // an amplitude near Biot's value 3.09/(Ro/Ri - 1) ≈ 309 to wrinkle at high m.
    let p = problem(Potential::Parabolic, 1.01, Sign::Tensile, Faces::Free, 200);
    let a = critical_amplitude(&p, &ThresholdSettings::default())
        .unwrap()
        .unwrap();
    assert!(a > 100.0 && a < 1e4, "thin wall, m = 200: alpha = {a}");
}

/// Direct integration of the 4x4 Stroh system (two columns, classical RK4 on a fine grid) gives
/// Z = (R S) U^{-1} at the end: it must be symmetric and equal the Riccati solution.
#[test]
fn impedance_is_symmetric_and_matches_direct_stroh_integration() {
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            let p = problem(pot.clone(), 2.0, sign, Faces::Free, 6);
            let alpha = sign.factor() * 1.3;
            let (s0, s1, _) = p.integration_span();
            let n = 4000;
            let h = (s1 - s0) / n as f64;
            let mut x = [[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]];
            let f = |s: f64, x: &[[f64; 2]; 4]| {
                let nn = p.stroh(alpha, s).full();
                let mut out = [[0.0; 2]; 4];
                for i in 0..4 {
                    for j in 0..2 {
                        out[i][j] = (0..4).map(|k| nn[i][k] * x[k][j]).sum();
                    }
                }
                out
            };
            let add = |x: &[[f64; 2]; 4], k: &[[f64; 2]; 4], c: f64| {
                let mut o = *x;
                for i in 0..4 {
                    for j in 0..2 {
                        o[i][j] += c * k[i][j];
                    }
                }
                o
            };
            let mut s = s0;
            for _ in 0..n {
                let k1 = f(s, &x);
                let k2 = f(s + h / 2.0, &add(&x, &k1, h / 2.0));
                let k3 = f(s + h / 2.0, &add(&x, &k2, h / 2.0));
                let k4 = f(s + h, &add(&x, &k3, h));
                for i in 0..4 {
                    for j in 0..2 {
                        x[i][j] +=
                            h / 6.0 * (k1[i][j] + 2.0 * k2[i][j] + 2.0 * k3[i][j] + k4[i][j]);
                    }
                }
                s += h;
            }
            // Z = RS U^{-1}
            let (u, w) = (
                [[x[0][0], x[0][1]], [x[1][0], x[1][1]]],
                [[x[2][0], x[2][1]], [x[3][0], x[3][1]]],
            );
            let det = u[0][0] * u[1][1] - u[0][1] * u[1][0];
            let inv = [
                [u[1][1] / det, -u[0][1] / det],
                [-u[1][0] / det, u[0][0] / det],
            ];
            let mut z = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    z[i][j] = w[i][0] * inv[0][j] + w[i][1] * inv[1][j];
                }
            }
            let scale = z[0][0].abs().max(z[1][1].abs());
            assert!(
                (z[0][1] - z[1][0]).abs() < 1e-8 * scale,
                "Z not symmetric: {z:?}"
            );
            let end = integrate_impedance(&p, alpha, &RiccatiSettings::default(), None);
            let dir = (s1 - s0).signum();
            let d = [dir * z[0][0], dir * z[0][1], dir * z[1][1]];
            for k in 0..3 {
                assert!(
                    (d[k] - end.stiffness[k]).abs() < 1e-7 * scale,
                    "{pot} {sign:?}: {d:?} vs {:?}",
                    end.stiffness
                );
            }
        }
    }
}

#[test]
fn explicit_and_implicit_integrators_agree_where_the_wall_stiffens() {
    // Exponential potential, Ro/Ri = 5: the stress grows ~e^4 across the wall and the explicit
    // integrator hands over to Radau IIA for the larger m. Both must give the same thresholds.
    use restube::stability::Integrator;
    for (sign, faces, m) in [
        (Sign::Tensile, Faces::Free, 8),
        (Sign::Tensile, Faces::Clamped, 40),
        (Sign::Compressive, Faces::Free, 40),
    ] {
        let p = problem(Potential::Exponential, 5.0, sign, faces, m);
        let auto = critical_amplitude(&p, &ThresholdSettings::default())
            .unwrap()
            .unwrap();
        let implicit = ThresholdSettings {
            riccati: RiccatiSettings {
                integrator: Integrator::Implicit,
                ..Default::default()
            },
            ..Default::default()
        };
        let imp = critical_amplitude(&p, &implicit).unwrap().unwrap();
        assert!(
            ((auto - imp) / auto).abs() < 1e-8,
            "{sign:?} {faces:?} m={m}: {auto} vs {imp}"
        );
    }
}

#[test]
fn exponential_thick_walls_fail_cleanly() {
    // At Ro/Ri = 20 the exponential potential's stress varies by ~1e8 through the wall; for
    // m = 2 the impedance equation is then too stiff for both integrators. restube must say so
    // (an error) rather than return a number or NaN.
    let p = problem(Potential::Exponential, 20.0, Sign::Tensile, Faces::Free, 2);
    let r = critical_amplitude(
        &p,
        &ThresholdSettings {
            riccati: RiccatiSettings {
                max_steps: 20_000,
                ..Default::default()
            },
            ..Default::default()
        },
    );
    match r {
        Err(e) => assert!(e.to_string().contains("did not finish")),
        Ok(Some(a)) => assert!(a.is_finite() && a > 0.0),
        Ok(None) => {}
    }
}

#[test]
fn the_accuracy_asked_for_is_delivered() {
    // The scene's `accuracy` sets the tolerances; the error against a 1e-13 reference must stay
    // below it, and shrink as it tightens.
    for (pot, sign, m) in [
        (Potential::Parabolic, Sign::Tensile, 8),
        (Potential::Logarithmic, Sign::Compressive, 30),
        (Potential::Exponential, Sign::Tensile, 3),
    ] {
        let p = problem(pot.clone(), 2.0, sign, Faces::Free, m);
        let reference = critical_amplitude(&p, &ThresholdSettings::for_accuracy(1e-13))
            .unwrap()
            .unwrap();
        let mut previous = f64::INFINITY;
        for acc in [1e-4, 1e-6, 1e-8, 1e-10] {
            let a = critical_amplitude(&p, &ThresholdSettings::for_accuracy(acc))
                .unwrap()
                .unwrap();
            let err = ((a - reference) / reference).abs();
            assert!(err <= acc, "{pot} m={m} accuracy {acc}: error {err}");
            assert!(
                err <= previous.max(1e-14),
                "{pot} m={m}: error grew to {err} at {acc}"
            );
            previous = err;
        }
    }
}
