//! Thresholds against the paper (Ro/Ri = 2, free faces) and against facts any correct solver must
//! reproduce: the logarithmic potential's exact sign symmetry, invariance under scaling of the
//! radii, and Biot's surface instability as m grows (physics.md §4).

use restube::model::{Potential, Tube};
use restube::stability::{
    critical_amplitude, scan_modes, Faces, Sign, StabilityProblem, ThresholdSettings,
};

fn problem(p: Potential, ratio: f64, sign: Sign, faces: Faces, m: u32) -> StabilityProblem {
    StabilityProblem::new(p, Tube::with_ratio(ratio).unwrap(), sign, faces, m).unwrap()
}

fn alpha_c(p: &StabilityProblem) -> f64 {
    critical_amplitude(p, &ThresholdSettings::default())
        .unwrap()
        .expect("a threshold")
        * p.sign.factor()
}

#[test]
fn parabolic_tensile_wrinkles_at_m8_with_the_papers_alpha() {
    let p = problem(Potential::Parabolic, 2.0, Sign::Tensile, Faces::Free, 2);
    let scan = scan_modes(&p, 2, 40, &ThresholdSettings::default()).unwrap();
    let c = scan.critical.unwrap();
    assert_eq!(c.m, 8);
    let a = c.alpha.unwrap();
    // The paper reports 10.05 in its Ro^2 normalisation: alpha_paper = (Ro/Ri)^2 alpha.
    assert!((4.0 * a - 10.05).abs() < 0.01, "4 alpha = {}", 4.0 * a);
    assert!((a - 2.5134).abs() < 1e-4, "alpha = {a}");
    assert!(scan.modes.iter().all(|t| t.alpha.unwrap() >= a));
}

#[test]
fn logarithmic_wrinkles_at_m13_with_exact_sign_symmetry() {
    for faces in [Faces::Free, Faces::Clamped] {
        for m in [2, 5, 13, 30] {
            if faces == Faces::Clamped && m == 2 {
                continue; // the clamp holds m = 2: no threshold (tested in `methods`)
            }
            let plus = alpha_c(&problem(
                Potential::Logarithmic,
                2.0,
                Sign::Tensile,
                faces,
                m,
            ));
            let minus = alpha_c(&problem(
                Potential::Logarithmic,
                2.0,
                Sign::Compressive,
                faces,
                m,
            ));
            assert!(plus > 0.0 && minus < 0.0);
            assert!(
                ((plus + minus) / plus).abs() < 1e-9,
                "{faces:?} m={m}: {plus} vs {minus}"
            );
        }
    }
    for sign in Sign::both() {
        let p = problem(Potential::Logarithmic, 2.0, sign, Faces::Free, 2);
        let c = scan_modes(&p, 2, 40, &ThresholdSettings::default())
            .unwrap()
            .critical
            .unwrap();
        assert_eq!(c.m, 13);
        assert!((c.alpha.unwrap().abs() - 4.0214).abs() < 1e-4, "{:?}", c);
        assert!((c.alpha.unwrap().abs() - 4.02).abs() < 0.005); // the paper's 4.02
    }
}

#[test]
fn exponential_tensile_wrinkles_at_m6() {
    let p = problem(Potential::Exponential, 2.0, Sign::Tensile, Faces::Free, 2);
    let c = scan_modes(&p, 2, 40, &ThresholdSettings::default())
        .unwrap()
        .critical
        .unwrap();
    assert_eq!(c.m, 6);
    // The paper prints 5.53 for the misprinted potential; the corrected one is about 1.5 % lower.
    let a = c.alpha.unwrap();
    assert!(a < 5.53 && a > 5.53 * 0.97, "alpha = {a}");
}

#[test]
fn thresholds_are_invariant_under_scaling_of_the_radii() {
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            for faces in [Faces::Free, Faces::Clamped] {
                let base = alpha_c(&problem(pot.clone(), 2.5, sign, faces, 9));
                for k in [1e-3, 0.37, 12.0, 1e4] {
                    let tube = Tube::new(k, 2.5 * k, 1.0).unwrap();
                    let p = StabilityProblem::new(pot.clone(), tube, sign, faces, 9).unwrap();
                    let a = alpha_c(&p);
                    assert!(
                        ((a - base) / base).abs() < 1e-9,
                        "{pot} {sign:?} {faces:?} k={k}: {a} vs {base}"
                    );
                }
            }
        }
    }
}

#[test]
fn thresholds_scale_with_the_shear_modulus_only_through_alpha_mu() {
    // f = alpha mu g(R): tau/mu depends on alpha alone, so alpha_c does not depend on mu.
    let p1 = problem(Potential::Parabolic, 2.0, Sign::Tensile, Faces::Free, 8);
    let tube = Tube::new(1.0, 2.0, 37.5).unwrap();
    let p2 =
        StabilityProblem::new(Potential::Parabolic, tube, Sign::Tensile, Faces::Free, 8).unwrap();
    assert!((alpha_c(&p1) - alpha_c(&p2)).abs() < 1e-9 * alpha_c(&p1));
}

#[test]
fn large_m_thresholds_approach_biots_surface_instability() {
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            let p = problem(pot.clone(), 2.0, sign, Faces::Free, 2);
            let biot = p.biot_amplitude().unwrap();
            let gaps: Vec<f64> = [50, 100, 200, 400]
                .iter()
                .map(|&m| (alpha_c(&p.with_m(m)).abs() / biot - 1.0).abs())
                .collect();
            assert!(gaps[3] < 0.02, "{pot} {sign:?}: gaps {gaps:?}");
            assert!(
                gaps[3] < gaps[1],
                "{pot} {sign:?}: not approaching Biot: {gaps:?}"
            );
        }
    }
}

#[test]
fn clamping_the_quiet_face_raises_every_threshold() {
    // Clamping restricts the admissible displacements: alpha_c can only grow.
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            for m in [3, 8, 20] {
                let free = alpha_c(&problem(pot.clone(), 2.0, sign, Faces::Free, m)).abs();
                let clamped = critical_amplitude(
                    &problem(pot.clone(), 2.0, sign, Faces::Clamped, m),
                    &ThresholdSettings::default(),
                )
                .unwrap()
                .unwrap_or(f64::INFINITY);
                assert!(
                    clamped >= free * (1.0 - 1e-12),
                    "{pot} {sign:?} m={m}: {clamped} < {free}"
                );
            }
        }
    }
}
