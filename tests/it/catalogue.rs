//! The conformance suite over the whole catalogue and over user tableaux: every scheme's tableau
//! validates, its order conditions give its nominal order, and `R(z)` equals one step of the
//! scheme (solved stage by stage, an independent code path) on `dx/dt = λx`.

use num_complex::Complex64;
use proptest::prelude::*;
use stepwise::analysis::{
    StabilityFunction, analyze, order_of_accuracy, order_report, stability_order,
};
use stepwise::blowup::linear_step;
use stepwise::numbers::format_polynomial;
use stepwise::scheme::{ButcherTableau, Scheme, SchemeId, by_spec, catalogue, from_toml_str};

/// R(z) and a step agree to round-off, relative to the size of the numbers involved.
const STEP_RTOL: f64 = 1e-12;

fn sample_points() -> Vec<Complex64> {
    let mut v = Vec::new();
    for re in [-3.0, -1.5, -0.4, 0.0, 0.3] {
        for im in [-2.5, -0.7, 0.0, 1.1, 3.0] {
            v.push(Complex64::new(re, im));
        }
    }
    v
}

fn check_scheme(s: &Scheme) {
    let t = s.tableau();
    assert!(t.c_is_row_sum(), "{}: c must be the row sums of A", s.id());
    if let Some(p) = s.nominal_order() {
        assert_eq!(
            order_of_accuracy(t),
            p,
            "{}: order conditions vs nominal order",
            s.id()
        );
    }
    let r = StabilityFunction::from_tableau(t);
    assert!(stability_order(&r) >= order_of_accuracy(t), "{}", s.id());
    for z in sample_points() {
        let one = Complex64::new(1.0, 0.0);
        let stepped = linear_step(s, z, one);
        let formula = r.amplification(z);
        let scale = 1.0 + formula.norm();
        assert!(
            (stepped - formula).norm() <= STEP_RTOL * scale,
            "{} at z = {z}: step {stepped} vs R(z) {formula}",
            s.id()
        );
    }
}

#[test]
fn every_catalogue_scheme_conforms() {
    let all = catalogue();
    assert_eq!(all.len(), SchemeId::ALL.len());
    for s in &all {
        check_scheme(s);
        assert_eq!(
            s.id(),
            SchemeId::ALL[all.iter().position(|x| x.id() == s.id()).unwrap()].as_str()
        );
    }
}

#[test]
fn modified_euler_family_conforms() {
    for alpha in ["0.5", "0.6", "2/3", "0.75", "1", "0.125"] {
        check_scheme(&by_spec(&format!("modified-euler:alpha={alpha}")).unwrap());
    }
    assert_eq!(
        by_spec("modified-euler:alpha=0.5").unwrap().nominal_order(),
        Some(2)
    );
    assert_eq!(
        order_of_accuracy(by_spec("modified-euler:alpha=0.5").unwrap().tableau()),
        2
    );
    assert_eq!(
        order_of_accuracy(by_spec("modified-euler:alpha=0.6").unwrap().tableau()),
        1
    );
}

#[test]
fn tvd_rk3_shu_osher_form_matches_its_butcher_form() {
    let tvd = stepwise::scheme::tvd_rk3();
    let form = tvd.shu_osher().expect("TVD-RK3 keeps its Shu–Osher form");
    let t = form.to_butcher();
    // Shu & Osher (1988), eq. (2.18): c = (0, 1, 1/2), b = (1/6, 1/6, 2/3).
    assert_eq!(t.c(), &[0.0, 1.0, 0.5]);
    assert_eq!(t.b(), &[1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0]);
    assert_eq!(t.a()[2], vec![0.25, 0.25, 0.0]);
    assert_eq!(form.certified_ssp(), Some(1.0));
    let butcher_only = Scheme::new("tvd-butcher", "TVD-RK3 (Butcher)", "", t);
    for z in sample_points() {
        let one = Complex64::new(1.0, 0.0);
        let a = linear_step(&tvd, z, one);
        let b = linear_step(&butcher_only, z, one);
        assert!(
            (a - b).norm() <= 1e-13 * (1.0 + a.norm()),
            "{z}: {a} vs {b}"
        );
    }
}

/// Ralston's RK2 and the two-stage Gauss method, as a user would write them.
const RALSTON: &str =
    "name = \"Ralston\"\norder = 2\na = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", \"3/4\"]\n";
const GAUSS2: &str = "name = \"Gauss 2\"\norder = 4\n\
    a = [[\"1/4\", \"1/4 - sqrt(3)/6\"], [\"1/4 + sqrt(3)/6\", \"1/4\"]]\nb = [\"1/2\", \"1/2\"]\n";
/// Gauss–Legendre 2 typed as 17-digit decimals: an exact tableau of order 2 that meets the
/// order-4 conditions to about 1e-17.
const GAUSS2_DECIMALS: &str = "name = \"Gauss 2\"\norder = 4\n\
    a = [[0.25, -0.038675134594812866], [0.5386751345948129, 0.25]]\nb = [\"1/2\", \"1/2\"]\n";
/// The same with 7 digits.
const GAUSS2_7_DIGITS: &str =
    "a = [[0.25, -0.03867513], [0.5386751, 0.25]]\nb = [0.5, 0.5]\norder = 4\n";

#[test]
fn user_tableaux_conform() {
    let ralston = from_toml_str(RALSTON, "ralston").unwrap();
    check_scheme(&ralston);
    let gauss = from_toml_str(GAUSS2, "gauss2").unwrap();
    check_scheme(&gauss);
    let report = order_report(gauss.tableau());
    assert_eq!((report.order, report.exact), (4, true));
    // The two-stage Gauss method's R is the (2,2) Padé approximant of e^z, exactly.
    let r = StabilityFunction::from_tableau(gauss.tableau());
    let (p, q) = r.exact().expect("an exact tableau has an exact R");
    let text = |c: &[stepwise::scheme::exact::Exact]| format_polynomial(c, "z");
    assert_eq!(text(p.coeffs()), "1 + z/2 + z^2/12");
    assert_eq!(text(q.coeffs()), "1 - z/2 + z^2/12");
    let a = analyze(&gauss, &[], 0.9).unwrap();
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    assert_eq!(
        a.stability_function.numerator_exact,
        Some(vec!["1".into(), "1/2".into(), "1/12".into()])
    );
}

#[test]
fn decimal_tableaux_are_diagnosed() {
    for (text, near_residual) in [(GAUSS2_DECIMALS, 1e-15), (GAUSS2_7_DIGITS, 1e-6)] {
        let gauss = from_toml_str(text, "gauss-decimals").unwrap();
        let report = order_report(gauss.tableau());
        assert!(report.exact);
        assert!(report.order < 4, "{report:?}");
        assert_eq!(report.near_order, 4, "{report:?}");
        assert!(
            report.near_residual > 0.0 && report.near_residual < near_residual,
            "{report:?}"
        );
        let a = analyze(&gauss, &[], 0.9).unwrap();
        assert_eq!(a.order, report.order);
        assert!(
            a.warnings.iter().any(|w| w.contains("declared order 4")),
            "{:?}",
            a.warnings
        );
        assert!(
            a.warnings
                .iter()
                .any(|w| w.contains("order conditions of order 4 hold only to")
                    && w.contains("are these decimals exact?")),
            "{:?}",
            a.warnings
        );
    }
}

fn tableau_strategy(explicit: bool) -> impl Strategy<Value = ButcherTableau> {
    (1usize..=5).prop_flat_map(move |s| {
        (
            prop::collection::vec(-1.0f64..1.0, s * s),
            prop::collection::vec(-1.0f64..1.0, s),
        )
            .prop_map(move |(a, b)| {
                let rows = (0..s)
                    .map(|i| {
                        (0..s)
                            .map(|j| {
                                if explicit && j >= i {
                                    0.0
                                } else {
                                    a[i * s + j]
                                }
                            })
                            .collect()
                    })
                    .collect();
                ButcherTableau::new(rows, b, None).unwrap()
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// R(z) from the determinant formula equals a step for any explicit tableau.
    #[test]
    fn amplification_equals_a_step_explicit(t in tableau_strategy(true), re in -3.0f64..1.0, im in -3.0f64..3.0) {
        let s = Scheme::new("random", "random", "", t.clone());
        let z = Complex64::new(re, im);
        let r = StabilityFunction::from_tableau(&t).amplification(z);
        let x1 = linear_step(&s, z, Complex64::new(1.0, 0.0));
        prop_assert!((r - x1).norm() <= 1e-11 * (1.0 + r.norm()), "{r} vs {x1}");
    }

    /// The same for fully implicit tableaux, away from the poles of R.
    #[test]
    fn amplification_equals_a_step_implicit(t in tableau_strategy(false), re in -3.0f64..1.0, im in -3.0f64..3.0) {
        let s = Scheme::new("random", "random", "", t.clone());
        let z = Complex64::new(re, im);
        let f = StabilityFunction::from_tableau(&t);
        let q = f.denominator().eval_complex(z);
        prop_assume!(q.norm() > 1e-3);
        let r = f.amplification(z);
        let x1 = linear_step(&s, z, Complex64::new(1.0, 0.0));
        prop_assert!((r - x1).norm() <= 1e-9 * (1.0 + r.norm()) / q.norm().min(1.0), "{r} vs {x1}");
    }

    /// Every catalogue scheme, at random points.
    #[test]
    fn catalogue_amplification_equals_a_step(k in 0usize..16, re in -4.0f64..1.0, im in -4.0f64..4.0) {
        let s = SchemeId::ALL[k].scheme();
        let z = Complex64::new(re, im);
        let r = StabilityFunction::from_tableau(s.tableau()).amplification(z);
        prop_assume!(r.norm().is_finite());
        let x1 = linear_step(&s, z, Complex64::new(1.0, 0.0));
        prop_assert!((r - x1).norm() <= 1e-12 * (1.0 + r.norm()), "{}: {r} vs {x1}", s.id());
    }
}
