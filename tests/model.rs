//! The model layer: potentials, Psi1 without cancellation, user expressions with exact derivatives.

use restube::model::{LocalStress, Potential, Tube};
use restube::stability::{critical_amplitude, Faces, Sign, StabilityProblem, ThresholdSettings};

#[test]
fn builtin_potentials_are_traction_free_and_their_derivatives_match_finite_differences() {
    let tube = Tube::new(0.5, 1.3, 1.0).unwrap();
    for p in Potential::builtins() {
        for alpha in [-3.0, 0.7] {
            assert!(p.eval(&tube, alpha, tube.r_inner).f.abs() < 1e-15);
            assert!(p.eval(&tube, alpha, tube.r_outer).f.abs() < 1e-15);
            for k in 1..10 {
                let r = 0.5 + 0.08 * k as f64;
                let h = 1e-5;
                let v = p.eval(&tube, alpha, r);
                let (vp, vm) = (p.eval(&tube, alpha, r + h), p.eval(&tube, alpha, r - h));
                assert!(
                    ((vp.f - vm.f) / (2.0 * h) - v.df).abs() < 1e-8 * (1.0 + v.df.abs()),
                    "{p} f'"
                );
                assert!(
                    ((vp.df - vm.df) / (2.0 * h) - v.ddf).abs() < 1e-7 * (1.0 + v.ddf.abs()),
                    "{p} f''"
                );
            }
        }
    }
}

#[test]
fn psi1_solves_det_a_equals_mu_squared_at_any_stress_size() {
    for &mu in &[1.0, 1e-3, 250.0] {
        for &a in &[0.0, 1e-6, -2.0, 3.0, 1e4, -1e4, 1e8] {
            for &b in &[0.0, 5.0, -7.0, 1e4, -1e4, 1e-8] {
                let s = LocalStress::from_stress(a * mu, b * mu, mu);
                assert!(s.psi1.is_finite() && s.d_rr > 0.0 && s.d_tt > 0.0);
                // det(tau + 2 Psi1 I) = mu^2, computed from the returned pieces.
                assert!(
                    ((s.d_rr * s.d_tt) / (mu * mu) - 1.0).abs() < 1e-12,
                    "a={a} b={b}"
                );
                // d_rr = tau_rr + 2 Psi1 and d_tt = tau_tt + 2 Psi1, to rounding of the larger term.
                let scale = a.abs().max(b.abs()).max(1.0) * mu;
                assert!((s.d_rr - (a * mu + 2.0 * s.psi1)).abs() < 1e-12 * scale);
                assert!((s.d_tt - (b * mu + 2.0 * s.psi1)).abs() < 1e-12 * scale);
            }
        }
    }
    // No cancellation: a = 1e8, b = 0 gives Psi1 ≈ mu^2 / (2 a) exactly, not 0.
    let s = LocalStress::from_stress(1e8, 0.0, 1.0);
    assert!((s.psi1 / (0.5e-8) - 1.0).abs() < 1e-7, "{}", s.psi1);
    // Without residual stress Psi1 = mu/2 (the neo-Hookean W = mu/2 (I1 - 2)).
    assert!((LocalStress::from_stress(0.0, 0.0, 3.0).psi1 - 1.5).abs() < 1e-15);
}

#[test]
fn a_user_expression_equal_to_a_builtin_gives_its_thresholds() {
    let tube = Tube::with_ratio(2.0).unwrap();
    let user = Potential::parse("alpha*mu*R*(R-Ri)*(R-Ro)/Ri^2").unwrap();
    for r in [1.0, 1.3, 1.77, 2.0] {
        let (u, b) = (
            user.eval(&tube, 1.7, r),
            Potential::Parabolic.eval(&tube, 1.7, r),
        );
        assert!(
            (u.f - b.f).abs() < 1e-13
                && (u.df - b.df).abs() < 1e-13
                && (u.ddf - b.ddf).abs() < 1e-12
        );
    }
    let user_exp = Potential::parse("alpha*mu*R*(exp(R/Ri-1)-1)*(exp(R/Ro-1)-1)").unwrap();
    for (pu, pb) in [
        (user, Potential::Parabolic),
        (user_exp, Potential::Exponential),
    ] {
        let a = |p: Potential| {
            let pr = StabilityProblem::new(p, tube, Sign::Tensile, Faces::Free, 7).unwrap();
            critical_amplitude(&pr, &ThresholdSettings::default())
                .unwrap()
                .unwrap()
        };
        let (x, y) = (a(pu), a(pb));
        assert!(((x - y) / y).abs() < 1e-9, "{x} vs {y}");
    }
}

#[test]
fn bad_potentials_are_rejected_with_a_reason() {
    let tube = Tube::with_ratio(2.0).unwrap();
    assert!(Potential::parse("parabolik")
        .unwrap_err()
        .to_string()
        .contains("unknown potential"));
    assert!(Potential::parse("alpha*R*(R-Ri")
        .unwrap_err()
        .to_string()
        .contains("does not parse"));
    assert!(Potential::parse("alpha*R*(R-Ri)*(R-Rx)")
        .unwrap_err()
        .to_string()
        .contains("unknown variable"));
    let not_free = Potential::parse("alpha*mu*R*(R-Ri)").unwrap();
    assert!(not_free
        .validate(&tube, 1.0)
        .unwrap_err()
        .to_string()
        .contains("not traction-free"));
    let singular = Potential::parse("alpha*(R-Ri)*(R-Ro)/(R-1.5)").unwrap();
    assert!(singular.validate(&tube, 1.0).is_err());
    assert!(Tube::new(2.0, 1.0, 1.0).is_err());
    assert!(Tube::new(-1.0, 1.0, 1.0).is_err());
    assert!(Tube::new(1.0, f64::NAN, 1.0).is_err());
    assert!(Tube::new(1.0, f64::INFINITY, 1.0).is_err());
    assert!(Tube::new(1.0, 2.0, 0.0).is_err());
}
