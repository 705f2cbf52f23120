//! Numerical stability at the extremes (issue 10): the critical m bracketed past the default
//! range, thin walls to Ro/Ri = 1.001, thick walls to Ro/Ri = 20 (50), m up to 1e5 against Biot's
//! closed form, |alpha| up to 1e8. Every answer is checked against an independent fact: a dense
//! scan over m, the compound-matrix method, Biot's limit, or the thin-wall trend.

use restube::model::{Potential, Tube};
use restube::stability::{
    critical_amplitude, critical_mode, integrate_impedance, scan_modes, Bracket, Confirmation,
    DiagonalControl, Faces, Method, RiccatiSettings, Sign, StabilityProblem, ThresholdSettings,
};

fn problem(p: Potential, ratio: f64, sign: Sign, faces: Faces, m: u32) -> StabilityProblem {
    StabilityProblem::new(p, Tube::with_ratio(ratio).unwrap(), sign, faces, m).unwrap()
}

/// The CLI's settings: default accuracy, automatic alpha_max.
fn auto() -> ThresholdSettings {
    ThresholdSettings::for_scene_bound(None, restube::stability::DEFAULT_ACCURACY)
}

/// |alpha_c| by the compound-matrix method.
fn compound(p: &StabilityProblem, s: &ThresholdSettings) -> Option<f64> {
    critical_amplitude(
        p,
        &ThresholdSettings {
            method: Method::Compound,
            ..*s
        },
    )
    .unwrap()
}

/// Exponential tensile, clamped, Ro/Ri = 20: the stiffest wall of the thick-wall grid.
fn wall_20(m: u32) -> StabilityProblem {
    problem(
        Potential::Exponential,
        20.0,
        Sign::Tensile,
        Faces::Clamped,
        m,
    )
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// The bracketed critical mode from the default range m = 2..40 against a dense scan around it
/// (an independent minimum over the integers), and the compound method at the minimum.
fn check_bracketed(p: &StabilityProblem, dense: (u32, u32)) -> (u32, f64) {
    let s = auto();
    let scan = critical_mode(p, 2, 40, true, &s).unwrap();
    assert!(
        matches!(scan.bracket, Some(Bracket::Interior { .. })),
        "{:?}",
        scan.bracket
    );
    let c = scan.critical.unwrap();
    let (m_c, a_c) = (c.m, c.alpha.unwrap().abs());
    assert!(
        m_c > 40,
        "the minimum lies past the default range: m = {m_c}"
    );
    let d = scan_modes(&p.with_m(dense.0), dense.0, dense.1, &s).unwrap();
    let best = d.critical.unwrap();
    assert_eq!(best.m, m_c, "dense scan {dense:?}");
    assert!(rel(best.alpha.unwrap().abs(), a_c) < 1e-9);
    let b = compound(&p.with_m(m_c), &s).unwrap();
    assert!(rel(a_c, b) < 1e-8, "compound {b} vs {a_c}");
    (m_c, a_c)
}

#[test]
fn thin_wall_critical_m_is_90_not_40() {
    // Issue 10: parabolic tensile at Ro/Ri = 1.1 is m = 90, alpha = 27.89, not m = 40 (31.04).
    let p = problem(Potential::Parabolic, 1.1, Sign::Tensile, Faces::Free, 2);
    let (m, a) = check_bracketed(&p, (70, 115));
    assert_eq!(m, 90);
    assert!((a - 27.89).abs() < 0.005, "{a}");
    // Thin walls approach Biot's limit from below.
    assert!(a < p.biot_amplitude().unwrap());
}

#[test]
fn exponential_compressive_critical_m_is_51() {
    let p = problem(
        Potential::Exponential,
        2.0,
        Sign::Compressive,
        Faces::Free,
        2,
    );
    let (m, _) = check_bracketed(&p, (41, 65));
    assert_eq!(m, 51);
}

#[test]
fn very_thin_wall_critical_m_lies_past_600() {
    // Ro/Ri = 1.01: the minimum lies beyond m = 600 (issue 10). Its neighbours are higher (a
    // local minimum on the integers), and it lies below Biot's limit, which it approaches.
    let p = problem(Potential::Parabolic, 1.01, Sign::Tensile, Faces::Free, 2);
    let s = auto();
    let scan = critical_mode(&p, 2, 40, true, &s).unwrap();
    assert!(matches!(scan.bracket, Some(Bracket::Interior { .. })));
    let c = scan.critical.unwrap();
    let a_c = c.alpha.unwrap();
    assert!(c.m > 600, "m = {}", c.m);
    for m in [c.m - 1, c.m + 1, c.m / 2, 2 * c.m] {
        let a = critical_amplitude(&p.with_m(m), &s).unwrap().unwrap();
        assert!(a > a_c, "m = {m}: {a} <= {a_c}");
    }
    assert!(a_c < p.biot_amplitude().unwrap());
    let b = compound(&p.with_m(c.m), &s).unwrap();
    assert!(rel(a_c, b) < 1e-8, "compound {b} vs {a_c}");
}

#[test]
fn an_explicit_range_whose_edge_is_the_minimum_says_so() {
    let p = problem(Potential::Parabolic, 1.1, Sign::Tensile, Faces::Free, 2);
    let scan = critical_mode(&p, 2, 40, false, &auto()).unwrap();
    assert_eq!(scan.critical.unwrap().m, 40);
    assert_eq!(scan.bracket, Some(Bracket::RangeEdge { edge: 40 }));
}

#[test]
fn large_m_thresholds_converge_to_biots_closed_form() {
    // |alpha_c|(m) = alpha_B (1 + c/m + O(1/m^2)): Richardson's extrapolation of m = 5e4 and 1e5
    // removes the 1/m term; what is left must be Biot's amplitude on the wrinkling face (the
    // closed form (lambda^2 - lambda^-2) mu over the face's hoop stress per unit alpha).
    let s = auto();
    for pot in Potential::builtins() {
        for sign in Sign::both() {
            let p = problem(pot.clone(), 2.0, sign, Faces::Free, 2);
            let b = p.biot_amplitude().unwrap();
            let a1 = critical_amplitude(&p.with_m(50_000), &s).unwrap().unwrap();
            let a2 = critical_amplitude(&p.with_m(100_000), &s).unwrap().unwrap();
            let limit = 2.0 * a2 - a1;
            assert!(
                rel(limit, b) < 1e-6,
                "{pot} {sign:?}: extrapolated {limit} vs Biot {b} (m = 1e5: {a2})"
            );
            assert!(rel(a2, b) < 1e-3, "{pot} {sign:?}: m = 1e5 {a2} vs {b}");
        }
    }
}

/// Riccati against compound at one case: both find the same threshold (to `tol`) or both none.
fn agree(p: &StabilityProblem, s: &ThresholdSettings, tol: f64) -> Option<f64> {
    let r = critical_amplitude(p, s).unwrap_or_else(|e| panic!("{p:?}: {e}"));
    let c = critical_amplitude(
        p,
        &ThresholdSettings {
            method: Method::Compound,
            ..*s
        },
    )
    .unwrap_or_else(|e| panic!("compound {p:?}: {e}"));
    match (r, c) {
        (Some(a), Some(b)) => {
            assert!(
                a.is_finite() && rel(a, b) < tol,
                "{} {:?} {:?} Ro/Ri = {} m = {}: {a} vs {b}",
                p.potential,
                p.sign,
                p.faces,
                p.tube.ratio(),
                p.m
            );
        }
        (None, None) => {}
        other => panic!(
            "{} {:?} {:?} Ro/Ri = {} m = {}: the methods disagree on existence: {other:?}",
            p.potential,
            p.sign,
            p.faces,
            p.tube.ratio(),
            p.m
        ),
    }
    r
}

fn user() -> Potential {
    Potential::parse("alpha*mu*R*(R-Ri)*(R-Ro)^2/Ri^3").unwrap()
}

#[test]
fn thin_walls_to_ratio_1_001_are_answered_and_follow_the_thin_wall_trend() {
    // At Ro/Ri = 1.001 the low modes' thresholds lie far above the old fixed bound 1e4; the
    // automatic bound finds them, and the compound method agrees. Low modes of a thin wall buckle
    // like a thin shell: alpha_c grows like 1/(Ro/Ri - 1)^2 (the stress per unit alpha falls like
    // the thickness, the bending stiffness like its square), so halving the thickness multiplies
    // alpha_c by about 4.
    // Precision: here the threshold is set by stresses ~ 1e3 mu whose net effect on the thin
    // wall is a small difference; both methods then wander by a few 1e-6 as their tolerances
    // change (measured: m = 2 at 1.001, Riccati 1565724.4 / 1565727.3 / 1565724.6 and compound
    // 1565972 / 1565735 / 1565728 at accuracy 1e-8 / 1e-10 / 1e-12), so they are held together
    // to 1e-4, not 1e-8 (README, "Extremes").
    let s = auto();
    for pot in [Potential::Parabolic, Potential::Logarithmic, user()] {
        for sign in Sign::both() {
            let thin = problem(pot.clone(), 1.001, sign, Faces::Free, 2);
            let Some(a) = agree(&thin, &s, 1e-4) else {
                // Both methods agree there is none (the user cubic's tensile m = 2); the
                // built-in potentials must have one.
                assert!(
                    matches!(pot, Potential::User(_)),
                    "{pot} {sign:?}: no threshold"
                );
                continue;
            };
            assert!(a > 1e4, "{pot} {sign:?}: {a}");
            let thicker = problem(pot.clone(), 1.002, sign, Faces::Free, 2);
            let b = critical_amplitude(&thicker, &s).unwrap().unwrap();
            let slope = (a / b).ln() / 2f64.ln();
            assert!(
                (1.8..2.2).contains(&slope),
                "{pot} {sign:?}: alpha_c ~ (Ro/Ri - 1)^-{slope}"
            );
        }
    }
}

#[test]
fn thin_walls_agree_to_1e_8_where_rounding_allows() {
    // The two methods' thin-wall spread is rounding, not truncation: alpha_c wanders by about
    // 3e-15 / (Ro/Ri - 1)^3 whatever the tolerance (examples/thin_wall_floor.rs, tolerances
    // 1e-9..1e-14: 1e-12 at 1.1, 3e-9 at 1.01, 2e-7 at 1.003, 4e-6 at 1.001; README, "Extremes").
    // Where that floor is below 1e-8 the methods must agree to 1e-8 at accuracy 1e-12.
    let s = ThresholdSettings::for_scene_bound(None, 1e-12);
    for pot in [Potential::Parabolic, Potential::Logarithmic] {
        for sign in Sign::both() {
            let p = problem(pot.clone(), 1.01, sign, Faces::Free, 2);
            let a = agree(&p, &s, 1e-8).unwrap_or_else(|| panic!("{pot} {sign:?}: none"));
            assert!(a > 1e3, "{pot} {sign:?}: {a}");
        }
    }
}

#[test]
fn large_amplitudes_up_to_1e8_both_signs_every_potential() {
    // With alpha_max = 1e8 the search at Ro/Ri = 1.001 ends in a threshold the compound method
    // confirms (to 1e-4: see the thin-wall test), never NaN. (Integrating the paper's tube at
    // |alpha| = 1e8 itself, far past every threshold, exceeds the step budget: the search never
    // goes there, and if it did it would end with "the wall is too stiff".)
    let s = ThresholdSettings {
        alpha_max: 1e8,
        ..ThresholdSettings::default()
    };
    let mut found = 0;
    for pot in Potential::builtins().into_iter().chain([user()]) {
        for sign in Sign::both() {
            for m in [2, 40] {
                let p = problem(pot.clone(), 1.001, sign, Faces::Free, m);
                if let Some(a) = agree(&p, &s, 1e-4) {
                    assert!(a <= 1e8);
                    found += 1;
                }
            }
        }
    }
    assert!(found >= 12, "{found}");
}

/// The compound method's check of a Riccati answer where its own search runs out of steps
/// (`restube::stability::compound_confirm`): a threshold must be bracketed by the end functional
/// at tolerance 1e-12 within alpha_c (1 -+ 1e-8); "none below the bound" must be certified stable
/// (two coarse tolerances that agree, no pole) at the bound and every tenth of it down to the
/// natural scale.
fn compound_confirms(p: &StabilityProblem, answer: Option<f64>, s: &ThresholdSettings) {
    let c = restube::stability::compound_confirm(p, answer, s.bound(p))
        .unwrap_or_else(|e| panic!("{p:?}, answer {answer:?}: compound: {e}"));
    match (answer, c) {
        (Some(_), Confirmation::Bracketed) => {}
        (None, Confirmation::NoneBelowBound { rungs }) => assert!(rungs >= 1),
        other => panic!("{p:?}: {other:?}"),
    }
}

#[test]
fn thick_walls_every_potential_answered_and_methods_agree() {
    // A representative subset of the thick-wall grid (the full grid, every m = 2..40, is
    // examples/extremes_grid.rs; it takes minutes): Ro/Ri = 20 for every potential and 50 for
    // the parabolic and logarithmic ones, both signs and face conditions, low, middle and high m,
    // at the default accuracy: the Riccati and compound searches agree to 1e-8, or both find
    // none below the bound.
    //
    // Except the stiff-layer walls: exponential tensile at Ro/Ri = 20, m = 2 and 5. Their outer
    // face carries a hoop tension ~ 1.8e8 alpha mu (Stroh exponents ~ m tau_TT/mu, 1e9..1e13 at
    // the bound 1e4), too stiff for the compound *search* at the default tolerance (its step
    // budget runs out). There the Riccati search, at the default accuracy, gives
    // - a threshold (free m = 2: 0.00997306027): the compound end functional at tolerance 1e-12
    //   changes sign within alpha_c (1 -+ 1e-8) (before the second stage controlled the small
    //   diagonal entries of its compliance charts, `DiagonalControl::Floor`, the Riccati root
    //   was 3.9e-8 off there, and this needed accuracy 1e-12; README, "Extremes");
    // - or none below the bound (clamped m = 2, 5; the bound 1e4 is confirmed by a verdict at two
    //   coarse tolerances where the fine one runs out of steps): the compound method's certified
    //   verdicts, in its plain variables, say stable from the bound down to the natural scale.
    let s = auto();
    let (mut stiff_thresholds, mut stiff_none) = (0, 0);
    for pot in Potential::builtins() {
        let ratios: &[f64] = match pot {
            Potential::Exponential => &[20.0],
            _ => &[20.0, 50.0],
        };
        for sign in Sign::both() {
            for faces in [Faces::Free, Faces::Clamped] {
                for &ratio in ratios {
                    for m in [2, 5, 20, 40] {
                        let p = problem(pot.clone(), ratio, sign, faces, m);
                        let stiff_layer = matches!(pot, Potential::Exponential)
                            && sign == Sign::Tensile
                            && m <= 5;
                        if !stiff_layer {
                            agree(&p, &s, 1e-8);
                            continue;
                        }
                        match critical_amplitude(&p, &s).unwrap_or_else(|e| panic!("{p:?}: {e}")) {
                            Some(a) => {
                                compound_confirms(&p, Some(a), &s);
                                stiff_thresholds += 1;
                            }
                            None => {
                                compound_confirms(&p, None, &s);
                                stiff_none += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    // Both kinds of answer are covered.
    assert!(
        stiff_thresholds >= 1 && stiff_none >= 1,
        "{stiff_thresholds} {stiff_none}"
    );
}

#[test]
fn stiff_clamped_walls_at_ratio_10_have_none_below_the_bound_by_both_methods() {
    // Exponential tensile, clamped, Ro/Ri = 10, m = 2..4: none below the bound 1e4 by the Riccati
    // search and by the compound method's certified verdicts (its search runs out of steps:
    // the balanced variables cannot step through the outer layer of hoop tension ~ 8e3 alpha mu).
    let s = auto();
    for m in 2..=4 {
        let p = problem(
            Potential::Exponential,
            10.0,
            Sign::Tensile,
            Faces::Clamped,
            m,
        );
        assert_eq!(s.bound(&p), 1e4);
        assert_eq!(critical_amplitude(&p, &s), Ok(None), "m = {m}");
        compound_confirms(&p, None, &s);
    }
}

#[test]
fn certified_compound_verdicts_see_the_thresholds_of_stiff_walls() {
    // The verdicts that prove "none" above must see a threshold where there is one: in the same
    // stiff-layer walls, either side of a Riccati threshold (clamped m = 5 at Ro/Ri = 10,
    // +243.97, confirmed by the compound search on the grid; free m = 2 at Ro/Ri = 20, +0.00997,
    // bracketed by the compound functional above).
    // A verdict may be undecided (its two tolerances disagree: in the free Ro/Ri = 20 wall about
    // half of them are, with spreads near the 1e-4 limit, and which ones moves with alpha_c's
    // last digits), never wrong: every decided verdict within 5 % of alpha_c is on its side, and
    // each side has decided ones.
    let s = auto();
    for (ratio, faces, m) in [(10.0, Faces::Clamped, 5), (20.0, Faces::Free, 2)] {
        let p = problem(Potential::Exponential, ratio, Sign::Tensile, faces, m);
        let a = critical_amplitude(&p, &s).unwrap().expect("a threshold");
        for (side, factors) in [
            (true, [0.95, 0.97, 0.98, 0.985, 0.99]),
            (false, [1.01, 1.015, 1.02, 1.03, 1.05]),
        ] {
            let decided: Vec<_> = factors
                .iter()
                .filter_map(|&f| restube::stability::compound_verdict(&p, f * a).map(|v| (f, v)))
                .collect();
            assert!(
                !decided.is_empty(),
                "{p:?}: no verdict at {factors:?} alpha_c"
            );
            for (f, v) in decided {
                assert_eq!(v.stable, side, "{p:?} at {f} alpha_c: {v:?}");
            }
        }
    }
}

/// |alpha_c| by `method` (None: none below the bound), panicking on failure.
fn by(method: Method, p: &StabilityProblem, s: &ThresholdSettings) -> Option<f64> {
    critical_amplitude(p, &ThresholdSettings { method, ..*s })
        .unwrap_or_else(|e| panic!("{method:?} {p:?}: {e}"))
}

#[test]
fn collocation_agrees_with_compound_on_the_thick_wall_grid() {
    // The Chebyshev collocation (a third method, no step control) against the compound-matrix
    // method on a representative thick-wall grid: parabolic and logarithmic at Ro/Ri = 10, 20,
    // 50, both signs and face conditions, m = 2, 5, 20, 40 in rotation (every m at every ratio
    // over the sign/face cases); exponential at Ro/Ri = 10 and 20 where the collocation's
    // subdomain budget suffices (compressive; tensile from m = 8: the low tensile modes are
    // stiffer and left to `examples/extremes_grid.rs collocation`). Agreement to 1e-8 on alpha_c, and on
    // "none below alpha_max" with the bound put halfway below the compound threshold.
    let s = auto();
    let ms = [2u32, 5, 20, 40];
    let mut cases = Vec::new();
    for pot in [Potential::Parabolic, Potential::Logarithmic] {
        let mut k = 0;
        for sign in Sign::both() {
            for faces in [Faces::Free, Faces::Clamped] {
                for ratio in [10.0, 20.0, 50.0] {
                    cases.push(problem(pot.clone(), ratio, sign, faces, ms[k % 4]));
                    k += 1;
                }
            }
        }
    }
    for (ratio, m, faces) in [
        (10.0, 5, Faces::Free),
        (10.0, 20, Faces::Clamped),
        (20.0, 2, Faces::Clamped),
        (20.0, 40, Faces::Free),
    ] {
        cases.push(problem(
            Potential::Exponential,
            ratio,
            Sign::Compressive,
            faces,
            m,
        ));
    }
    for (ratio, m, faces) in [(10.0, 8, Faces::Free), (10.0, 20, Faces::Clamped)] {
        cases.push(problem(
            Potential::Exponential,
            ratio,
            Sign::Tensile,
            faces,
            m,
        ));
    }
    for (i, p) in cases.iter().enumerate() {
        let name = format!(
            "{} {:?} {:?} Ro/Ri = {} m = {}",
            p.potential,
            p.sign,
            p.faces,
            p.tube.ratio(),
            p.m
        );
        let c = by(Method::Collocation, p, &s);
        let b = by(Method::Compound, p, &s);
        let (Some(c), Some(b)) = (c, b) else {
            panic!("{name}: collocation {c:?}, compound {b:?}");
        };
        assert!(rel(c, b) < 1e-8, "{name}: collocation {c} vs compound {b}");
        // "None below alpha_max": a bound below the threshold, both methods agreeing (every
        // third case, to keep the test short).
        if i % 3 == 0 {
            let low = ThresholdSettings {
                alpha_max: 0.5 * b,
                auto_alpha_max: false,
                ..s
            };
            assert_eq!(by(Method::Collocation, p, &low), None, "{name}");
            assert_eq!(by(Method::Compound, p, &low), None, "{name}");
        }
    }
}

#[test]
fn collocation_and_compound_end_functionals_agree_either_side_of_the_threshold() {
    // The two methods share the end functional det(R S)/|phi| of the solution plane: at a fixed
    // alpha they must give the same number (not only the same root), below the threshold (no
    // pole) and above it (sign changed), for a free and a clamped start.
    for faces in [Faces::Free, Faces::Clamped] {
        let p = problem(Potential::Parabolic, 2.0, Sign::Tensile, faces, 8);
        let a_c = by(Method::Compound, &p, &auto()).unwrap();
        for f in [0.5, 0.9, 1.02] {
            let c = restube::stability::collocation_integrate(&p, f * a_c, 1e-12, false).unwrap();
            let d = restube::stability::compound_integrate(&p, f * a_c, 1e-12, false).unwrap();
            assert_eq!(c.poles, d.poles, "{faces:?} {f}");
            assert!(
                (c.value - d.value).abs() < 1e-7 * d.value.abs().max(1e-3),
                "{faces:?} {f}: {} vs {}",
                c.value,
                d.value
            );
            assert_eq!(c.value.signum(), d.value.signum());
        }
    }
}

#[test]
fn stiff_layer_riccati_thresholds_are_bracketed_by_the_compound_determinant() {
    // Exponential tensile Ro/Ri = 10: a layer at the outer face where one pair of Stroh exponents
    // rises to ~1e6. The Riccati margin used to be noise near these roots (O(1) over 1e-4 in
    // alpha: its compliance chart was integrated through poles, and was too small to keep its
    // digits in the rest of the wall), and the search finished with the collocation or compound
    // method in seconds; its charts are now chosen by the local stiffness (riccati.rs,
    // `switch_chart_soft`). Checked here without a second search: the compound-matrix end
    // functional, at tolerance 1e-12 (in the plain shifted variables where their count of poles
    // is certain, from the clamped face; else the balanced ones), changes sign between
    // alpha_c (1 -+ 1e-8) of the default Riccati search, so the two methods' roots agree to 1e-8.
    let s = auto();
    for (faces, m) in [(Faces::Free, 2), (Faces::Clamped, 6), (Faces::Clamped, 7)] {
        let p = problem(Potential::Exponential, 10.0, Sign::Tensile, faces, m);
        let a = critical_amplitude(&p, &s).unwrap().expect("a threshold");
        compound_confirms(&p, Some(a), &s);
    }
}

#[test]
fn stiff_clamped_ratio_20_pole_set_thresholds_are_bracketed_by_the_plain_compound_functional() {
    // Exponential tensile, clamped, Ro/Ri = 20, m = 8..10: thresholds set by the entry of a pole
    // of Z, which lies in the middle of the wall just above them (s = ln R ~ 1.5..2.3 for
    // alpha_c (1 + 1e-7..1e-3)). The compound search and `compound_confirm` do not finish here
    // (their step budgets, at 1e-12 and in the balanced variables); the plain shifted variables
    // do, but do not resolve det U all through the wall, so their verdicts are asked for at two
    // tolerances (`compound_bracket`).
    // - m = 9, 10: the default Riccati threshold is bracketed within 1e-8. References, by
    //   bisection on each method's verdict (examples/pole_convergence.rs), at tolerances 1e-12
    //   and 1e-13 and with the wall scaled to Ri = 1, 1.3, 2.3 (the same exact thresholds, other
    //   rounding): m = 10 6.11963258657e-3..6.11963258679e-3, m = 9 6.2073553621e-2..
    //   6.2073553626e-2 by both methods; the default answers lie 6e-11 and 3.0e-9 from them.
    // - m = 8: within 1e-8 by the plain compound functional at 1e-12 (its roots 1.4045135714 /
    //   1.4045135937 / 1.4045135669 at 1e-10..1e-12, but at 1e-10 its pole count is not resolved
    //   at 1e-8 below the root; before the crossing of the principal stresses at R = 19.02 was
    //   resolved, `crossing.rs`, 1.4045139429 at 1e-10),
    //   and within 1e-8 of the Riccati references 1.4045135684..1.4045135700 (forward at 1e-13,
    //   from the wrinkling face at 1e-13; examples/pole_convergence.rs).
    let s = auto();
    for (m, bracket, rtols) in [
        (10, 1e-8, &[1e-11, 1e-12][..]),
        (9, 1e-8, &[1e-11, 1e-12]),
        (8, 1e-8, &[1e-12]),
    ] {
        let p = wall_20(m);
        let a = critical_amplitude(&p, &s).unwrap().expect("a threshold");
        restube::stability::compound_bracket(&p, a, bracket, rtols)
            .unwrap_or_else(|e| panic!("m = {m}, Riccati {a}: {e}"));
        if m == 8 {
            assert!(rel(a, 1.4045135697) < 1e-8, "m = 8: {a}");
        }
    }
    // m = 7 is answered to 1e-8: the Riccati integrations from both faces at 1e-14 give
    //   116.3475369478 and 116.3475369371 (1e-10 apart; at 1e-10..1e-13 the forward roots are
    //   116.34781931 / 116.34763615 / 116.34754593 / 116.34753742 with the plain tolerance, so
    //   the search places such a threshold again at 1e-2 of its tolerance with the diagonal one,
    //   threshold.rs `pole_threshold_refined`). A second integration, not a second method: the
    //   compound one does not finish below 1e-10 here (116.34776429 at 1e-10).
    let a = critical_amplitude(&wall_20(7), &s)
        .unwrap()
        .expect("a threshold");
    assert!(rel(a, 116.3475369) < 1e-8, "m = 7: {a}");
}

#[test]
fn a_thin_crossing_of_the_principal_stresses_is_integrated_in_few_steps() {
    // Exponential tensile clamped Ro/Ri = 20: tau_RR = tau_TT at R = 19.02 (s = 2.9457), where
    // they are ~3e6 alpha mu, so the layer in which the incremental moduli turn (|x| ~ mu) is
    // ~1e-10 thin in s at alpha ~ 100 and ~1e-12 at 1e4. Integrated in s, the steps fell below
    // the spacing of the doubles there and stalled: 116 396 steps at m = 7, alpha = 116.3478,
    // rtol 1e-10 (115 690 of them at that s), and more than 200 000 at m = 2, alpha = 1e4 (the
    // "none below 1e4" confirmations then fell back to certified verdicts).
    let at = |p: &StabilityProblem, alpha: f64, rtol: f64| {
        let settings = RiccatiSettings {
            rtol,
            ..RiccatiSettings::default()
        };
        integrate_impedance(p, alpha, &settings, None)
    };
    let p7 = wall_20(7);
    let c = p7.stress_crossing(116.347).expect("a thin crossing");
    assert!((c.s.exp() - 19.02).abs() < 0.01, "R = {}", c.s.exp());
    // Just below the threshold (116.3475369): 1 121 steps at 1e-10, and the margin converges
    // with the tolerance (50.1034396 / 50.1034368 / 50.1034367 at 1e-10, 1e-12, 1e-13).
    let (e10, e13) = (at(&p7, 116.347, 1e-10), at(&p7, 116.347, 1e-13));
    assert!(e10.steps < 5_000, "{} steps", e10.steps);
    assert!(e10.poles == 0 && e13.poles == 0);
    assert!(
        rel(e10.margin, e13.margin) < 1e-6,
        "{} {}",
        e10.margin,
        e13.margin
    );
    let e = at(&wall_20(2), 1e4, 1e-10);
    assert!(e.steps < 20_000 && e.margin > 1e4, "{e:?}");
}

#[test]
fn a_free_wall_whose_root_sits_at_a_poles_exit_is_searched_from_the_wrinkling_face() {
    // Exponential tensile free Ro/Ri = 20, m = 5: integrated from the outer face, the margin's
    // root lies 2e-8 below the alpha at which a pole of Z leaves through the inner face, and the
    // search bisected toward that narrow smooth branch (59 evaluations); from the inner face the
    // margin changes sign smoothly and the search switches there (`threshold.rs`,
    // REVERSE_WIDTH). The answer must be the usual direction's threshold: that integration, at
    // a hundredth of the tolerance, is stable at alpha_c (1 - 1e-8) and unstable at
    // alpha_c (1 + 1e-8).
    let p = problem(Potential::Exponential, 20.0, Sign::Tensile, Faces::Free, 5);
    let a = critical_amplitude(&p, &auto())
        .unwrap()
        .expect("a threshold");
    let forward = |alpha: f64| {
        let settings = RiccatiSettings {
            rtol: 1e-12,
            stop_at_pole: true,
            ..RiccatiSettings::default()
        };
        integrate_impedance(&p, alpha, &settings, None)
    };
    let (below, above) = (forward(a * (1.0 - 1e-8)), forward(a * (1.0 + 1e-8)));
    assert!(!below.is_unstable(), "{a}: {below:?}");
    assert!(above.is_unstable(), "{a}: {above:?}");
}

#[test]
fn the_diagonal_tolerance_resolves_a_pole_set_threshold_at_a_moderate_tolerance() {
    // Exponential tensile clamped Ro/Ri = 20, m = 7 (threshold 116.3475369, the limit of both
    // faces' integrations at 1e-14): the error of the plain tolerance's root (8.3e-7 at 1e-11)
    // is made in the stiff outer layer, where the compliance's entry along the stiff direction
    // is ~1e-11 of the others and the plain absolute tolerance leaves it no digit. Controlled
    // relative to itself (`DiagonalControl::Own`), the integration at 1e-11 is
    // stable at alpha_c (1 - 1e-7) and meets a pole at alpha_c (1 + 1e-7), in a few thousand
    // steps (the plain tolerance needs 1e-13 for that, ~2e4 steps).
    let p = wall_20(7);
    let settings = RiccatiSettings {
        rtol: 1e-11,
        stop_at_pole: true,
        diagonal: DiagonalControl::Own,
        ..RiccatiSettings::default()
    };
    let alpha_c = 116.3475369;
    let below = integrate_impedance(&p, alpha_c * (1.0 - 1e-7), &settings, None);
    let above = integrate_impedance(&p, alpha_c * (1.0 + 1e-7), &settings, None);
    assert!(!below.is_unstable(), "{below:?}");
    assert!(above.is_unstable(), "{above:?}");
    assert!(
        below.steps < 10_000 && above.steps < 10_000,
        "{below:?} {above:?}"
    );
}
