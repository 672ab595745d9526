//! Analytic values of the stability analysis: limits, flags, threshold factors, SSP coefficients
//! and stable Δt, each compared with a closed form or an independent computation.

use crate::common::{LIMIT_RTOL, assert_rel};
use num_complex::Complex64;
use stepwise::analysis::{
    Limit, Polynomial, StabilityFunction, StableDt, analyze, imag_stability_limit, is_a_stable,
    is_l_stable, max_stable_dt, monotone_limit, real_stability_limit, ssp_coefficient,
    threshold_factor,
};
use stepwise::scheme::{self, ButcherTableau, Scheme, by_spec};

fn sf(s: &Scheme) -> StabilityFunction {
    StabilityFunction::from_tableau(s.tableau())
}

#[track_caller]
fn finite(l: Limit) -> f64 {
    l.finite()
        .unwrap_or_else(|| panic!("expected a finite limit, got {l:?}"))
}

/// A root of f in [a, b] by bisection (f(a), f(b) of opposite signs): an independent check.
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (f(m) > 0.0) == (fa > 0.0) {
            a = m
        } else {
            b = m
        }
    }
    0.5 * (a + b)
}

#[test]
fn forward_euler_limits() {
    let r = sf(&scheme::forward_euler());
    assert_eq!(real_stability_limit(&r), Limit::Finite(2.0));
    assert_eq!(imag_stability_limit(&r), Limit::Finite(0.0));
    assert_eq!(monotone_limit(&r), Limit::Finite(1.0));
    assert_eq!(threshold_factor(&r), Limit::Finite(1.0));
    assert_eq!(
        ssp_coefficient(scheme::forward_euler().tableau()),
        Limit::Finite(1.0)
    );
}

#[test]
fn rk4_limits() {
    let r = sf(&scheme::rk4());
    // The real root of 1 + x + x²/2 + x³/6 + x⁴/24 = −1 (Hairer & Wanner II, Table IV.2.?).
    assert_rel(
        finite(real_stability_limit(&r)),
        2.785293563405282,
        LIMIT_RTOL,
    );
    assert_rel(
        finite(imag_stability_limit(&r)),
        2.0 * 2f64.sqrt(),
        LIMIT_RTOL,
    );
    // R > 0 on the whole real axis (even degree, no real roots): monotone up to the real limit.
    assert_rel(finite(monotone_limit(&r)), 2.785293563405282, LIMIT_RTOL);
    assert_eq!(threshold_factor(&r), Limit::Finite(1.0));
    assert_eq!(ssp_coefficient(scheme::rk4().tableau()), Limit::Finite(0.0));
}

#[test]
fn rk3_limits() {
    for s in [scheme::rk3(), scheme::tvd_rk3()] {
        let r = sf(&s);
        assert_rel(finite(imag_stability_limit(&r)), 3f64.sqrt(), LIMIT_RTOL);
        // The real stability limit solves 1 + x + x²/2 + x³/6 = −1.
        let want = -bisect(|x| 2.0 + x + x * x / 2.0 + x * x * x / 6.0, -3.0, -2.0);
        assert_rel(finite(real_stability_limit(&r)), want, LIMIT_RTOL);
        // The monotone limit is the real root of 1 + x + x²/2 + x³/6.
        let root = -bisect(|x| 1.0 + x + x * x / 2.0 + x * x * x / 6.0, -2.0, -1.0);
        assert_rel(finite(monotone_limit(&r)), root, LIMIT_RTOL);
        assert_eq!(threshold_factor(&r), Limit::Finite(1.0));
    }
    // Same R, different methods: only the Shu–Osher one is SSP.
    assert_eq!(
        ssp_coefficient(scheme::tvd_rk3().tableau()),
        Limit::Finite(1.0)
    );
    assert_eq!(ssp_coefficient(scheme::rk3().tableau()), Limit::Finite(0.0));
}

#[test]
fn rk2_family_limits() {
    for s in [scheme::midpoint(), scheme::heun()] {
        let r = sf(&s);
        assert_eq!(real_stability_limit(&r), Limit::Finite(2.0));
        assert_eq!(imag_stability_limit(&r), Limit::Finite(0.0));
        assert_eq!(monotone_limit(&r), Limit::Finite(2.0));
        assert_eq!(threshold_factor(&r), Limit::Finite(1.0));
    }
    assert_eq!(
        ssp_coefficient(scheme::heun().tableau()),
        Limit::Finite(1.0)
    );
    assert_eq!(
        ssp_coefficient(scheme::midpoint().tableau()),
        Limit::Finite(0.0)
    );
}

/// Modified Euler, R = 1 + z + αz²: every limit in closed form as a function of α.
#[test]
fn modified_euler_limits_as_functions_of_alpha() {
    for alpha in [
        0.05,
        0.1,
        0.125,
        0.2,
        0.25,
        0.4,
        0.5,
        0.6,
        2.0 / 3.0,
        0.75,
        0.9,
        1.0,
    ] {
        let s = scheme::modified_euler(alpha).unwrap();
        let r = sf(&s);
        // R ≤ 1 ⟺ x ≥ −1/α; R ≥ −1 ⟺ αx² + x + 2 ≥ 0, violated between its roots when α < 1/8.
        // At α = 1/8 the roots coincide at x = −4: R touches −1 there and the limit runs on to 8.
        let real = if alpha < 0.125 {
            (1.0 / alpha).min((1.0 - (1.0 - 8.0 * alpha).sqrt()) / (2.0 * alpha))
        } else {
            1.0 / alpha
        };
        assert_rel(finite(real_stability_limit(&r)), real, LIMIT_RTOL);
        // |R(iy)|² − 1 = y²((2α − 1) ... ) : stable for y² ≤ (2α − 1)/α².
        let imag = if alpha > 0.5 {
            (2.0 * alpha - 1.0).sqrt() / alpha
        } else {
            0.0
        };
        match imag_stability_limit(&r) {
            Limit::Finite(y) if imag == 0.0 => assert_eq!(y, 0.0, "α = {alpha}"),
            l => assert_rel(finite(l), imag, LIMIT_RTOL),
        }
        // R ≥ 0 fails first at the root nearest 0 of 1 + x + αx², which exists for α < 1/4
        // (at α = 1/4, R = (1 + x/2)² only touches zero).
        let sign = if alpha < 0.25 {
            (1.0 - (1.0 - 4.0 * alpha).sqrt()) / (2.0 * alpha)
        } else {
            f64::INFINITY
        };
        assert_rel(finite(monotone_limit(&r)), real.min(sign), LIMIT_RTOL);
        // Absolute monotonicity: R' = 1 + 2αx ≥ 0 up to 1/(2α), R'' = 2α ≥ 0.
        assert_rel(
            finite(threshold_factor(&r)),
            (0.5 / alpha).min(sign),
            LIMIT_RTOL,
        );
        // Its tableau has b₁ = 0: not a convex combination of Euler steps.
        assert_eq!(ssp_coefficient(s.tableau()), Limit::Finite(0.0));
    }
}

/// An explicit tableau whose stability polynomial is `1 + Σ γ_k z^k` (γ₁ = 1): a chain
/// `a_{i+1,i}` with `b = e_s`, so that `bᵀA^{k−1}𝟙 = Π` of the last k − 1 chain entries.
fn tableau_for_polynomial(gamma: &[f64]) -> ButcherTableau {
    let s = gamma.len();
    let mut a = vec![vec![0.0; s]; s];
    for k in 2..=s {
        a[s - k + 1][s - k] = gamma[k - 1] / gamma[k - 2];
    }
    let mut b = vec![0.0; s];
    b[s - 1] = 1.0;
    ButcherTableau::new(a, b, None).unwrap()
}

/// Chebyshev stabilised polynomials `T_s(1 + x/s²)`: stable on [−2s², 0], with s − 1 interior
/// points where |R| touches 1 (double roots of 1 − R²). A sign test that stops at the first
/// touching point would report 2s²·(1 − cos(π/s))/2 instead.
#[test]
fn limit_behind_double_roots_chebyshev() {
    for s in 2..=10usize {
        // Chebyshev T_s by the three-term recurrence, then w = 1 + x/s².
        let mut t0 = Polynomial::new(vec![1.0]);
        let mut t1 = Polynomial::new(vec![0.0, 1.0]);
        for _ in 1..s {
            let t2 = t1
                .mul(&Polynomial::new(vec![0.0, 2.0]))
                .add_scaled(&t0, -1.0);
            t0 = t1;
            t1 = t2;
        }
        let w = 1.0 / (s * s) as f64;
        // Compose T_s(1 + w x).
        let mut composed = Polynomial::new(vec![]);
        let mut power = Polynomial::new(vec![1.0]);
        for &c in t1.coeffs() {
            composed = composed.add_scaled(&power, c);
            power = power.mul(&Polynomial::new(vec![1.0, w]));
        }
        let gamma: Vec<f64> = composed.coeffs()[1..].to_vec();
        assert!((gamma[0] - 1.0).abs() < 1e-13, "consistent: R'(0) = 1");
        let t = tableau_for_polynomial(&gamma);
        let r = StabilityFunction::from_tableau(&t);
        assert_rel(
            finite(real_stability_limit(&r)),
            2.0 * (s * s) as f64,
            LIMIT_RTOL,
        );
    }
}

#[test]
fn implicit_flags_and_limits() {
    let be = sf(&scheme::backward_euler());
    let tr = sf(&scheme::trapezoid());
    let im = sf(&scheme::implicit_midpoint());
    let sd = sf(&scheme::sdirk2());
    for (name, r, l_stable) in [
        ("be", &be, true),
        ("trapezoid", &tr, false),
        ("midpoint", &im, false),
        ("sdirk2", &sd, true),
    ] {
        assert!(is_a_stable(r), "{name} is A-stable");
        assert_eq!(is_l_stable(r), l_stable, "{name} L-stability");
        assert_eq!(real_stability_limit(r), Limit::Unbounded, "{name}");
        // nodepy reports 0 here for Backward Euler; the whole imaginary axis is stable.
        assert_eq!(imag_stability_limit(r), Limit::Unbounded, "{name}");
    }
    for s in scheme::catalogue().iter().filter(|s| s.is_explicit()) {
        assert!(
            !is_a_stable(&sf(s)),
            "{} is explicit, so not A-stable",
            s.id()
        );
    }
    // Backward Euler is unconditionally monotone; the trapezoidal rule only while R = (1 + x/2)/(1 − x/2) ≥ 0.
    assert_eq!(monotone_limit(&be), Limit::Unbounded);
    assert_eq!(threshold_factor(&be), Limit::Unbounded);
    assert_eq!(
        ssp_coefficient(scheme::backward_euler().tableau()),
        Limit::Unbounded
    );
    assert_eq!(monotone_limit(&tr), Limit::Finite(2.0));
    assert_rel(finite(threshold_factor(&tr)), 2.0, LIMIT_RTOL);
    assert_rel(
        finite(ssp_coefficient(scheme::trapezoid().tableau())),
        2.0,
        LIMIT_RTOL,
    );
    // SDIRK2: R = (1 + (1 − 2γ)z)/(1 − γz)², non-negative down to z = −1/(1 − 2γ) = −(1 + √2).
    assert_rel(finite(monotone_limit(&sd)), 1.0 + 2f64.sqrt(), LIMIT_RTOL);
    assert_rel(finite(threshold_factor(&sd)), 1.0 + 2f64.sqrt(), LIMIT_RTOL);
}

#[test]
fn stable_dt_for_eigenvalues() {
    let c = Complex64::new;
    let fe = sf(&scheme::forward_euler());
    match max_stable_dt(&fe, &[c(-10.0, 0.0), c(-1.0, 1.0)], 0.5).unwrap() {
        StableDt::Finite {
            dt,
            recommended,
            limiting,
        } => {
            assert_rel(dt, 0.2, 1e-15);
            assert_rel(recommended, 0.1, 1e-15);
            assert_eq!(limiting, c(-10.0, 0.0));
        }
        other => panic!("{other:?}"),
    }
    // |1 + (−1 + i)τ|² = (1 − τ)² + τ² ≤ 1 ⟺ τ ≤ 1.
    match max_stable_dt(&fe, &[c(-1.0, 1.0)], 0.9).unwrap() {
        StableDt::Finite { dt, .. } => assert_rel(dt, 1.0, LIMIT_RTOL),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        max_stable_dt(&fe, &[c(-1.0, 0.0), c(0.0, 3.0)], 0.9).unwrap(),
        StableDt::NoneStable { eigenvalue } if eigenvalue == c(0.0, 3.0)
    ));
    let rk4 = sf(&scheme::rk4());
    match max_stable_dt(&rk4, &[c(0.0, 3.0)], 0.9).unwrap() {
        StableDt::Finite { dt, .. } => assert_rel(dt, 2.0 * 2f64.sqrt() / 3.0, LIMIT_RTOL),
        other => panic!("{other:?}"),
    }
    let be = sf(&scheme::backward_euler());
    assert_eq!(
        max_stable_dt(&be, &[c(-1e6, 0.0), c(0.0, 5.0)], 0.9).unwrap(),
        StableDt::Unbounded
    );
    // Growing physics, λ = 1: Backward Euler is stable only for Δt ≥ 2, so not along the whole ray.
    assert!(matches!(
        max_stable_dt(&be, &[c(1.0, 0.0)], 0.9).unwrap(),
        StableDt::NoneStable { .. }
    ));
    assert!(max_stable_dt(&fe, &[c(-1.0, 0.0)], 0.0).is_err());
    assert!(max_stable_dt(&fe, &[c(-1.0, 0.0)], 1.5).is_err());
    assert!(max_stable_dt(&fe, &[c(f64::NAN, 0.0)], 0.9).is_err());
}

#[test]
fn analysis_summary_of_the_catalogue() {
    for s in scheme::catalogue() {
        let a = analyze(&s, &[], 0.9).unwrap();
        assert_eq!(Some(a.order), s.nominal_order(), "{}", s.id());
        assert_eq!(a.explicit, s.is_explicit());
        assert!(a.max_stable_dt.is_none());
        // Monotone ⊂ stable: the monotone limit never exceeds the real stability limit, and the
        // SSP coefficient never exceeds the threshold factor.
        assert_eq!(
            a.monotone_limit.min(a.real_stability_limit),
            a.monotone_limit,
            "{}",
            s.id()
        );
        assert_eq!(
            a.ssp_coefficient.min(a.threshold_factor),
            a.ssp_coefficient,
            "{}",
            s.id()
        );
    }
    let spec = by_spec("modified-euler:alpha=0.5").unwrap();
    assert_eq!(analyze(&spec, &[], 0.9).unwrap().order, 2);
}

/// Ketcheson's optimal s-stage second-order SSP methods, SSPRK(s,2), in Shu–Osher form:
/// `y_i = y_{i−1} + Δt/(s−1) v(y_{i−1})`, `x_{n+1} = x_n/s + (s−1)/s (y_{s−1} + Δt/(s−1) v(y_{s−1}))`.
/// Their SSP coefficient is s − 1 (D. I. Ketcheson, SIAM J. Sci. Comput. 30 (2008) 2113–2136, §3.1).
#[test]
fn ssprk_s2_has_ssp_coefficient_s_minus_1() {
    use stepwise::scheme::ShuOsher;
    for s in 2..=6usize {
        let h = 1.0 / (s - 1) as f64;
        let mut alpha = Vec::new();
        let mut beta = Vec::new();
        for i in 1..s {
            let mut a = vec![0.0; i];
            let mut b = vec![0.0; i];
            a[i - 1] = 1.0;
            b[i - 1] = h;
            alpha.push(a);
            beta.push(b);
        }
        let mut a = vec![0.0; s];
        let mut b = vec![0.0; s];
        a[0] = 1.0 / s as f64;
        a[s - 1] = (s - 1) as f64 / s as f64;
        b[s - 1] = 1.0 / s as f64;
        alpha.push(a);
        beta.push(b);
        let form = ShuOsher::new(alpha, beta).unwrap();
        let scheme = Scheme::from_shu_osher("ssprk", "SSPRK(s,2)", "", form);
        assert_eq!(
            stepwise::analysis::order_of_accuracy(scheme.tableau()),
            2,
            "s = {s}"
        );
        let c = finite(ssp_coefficient(scheme.tableau()));
        assert_rel(c, (s - 1) as f64, LIMIT_RTOL);
        // The linear threshold factor is s − 1 as well (Kraaijevanger 1986, Theorem 5.1).
        assert_rel(
            finite(threshold_factor(&sf(&scheme))),
            (s - 1) as f64,
            LIMIT_RTOL,
        );
    }
}

mod limits_are_sharp {
    use super::*;
    use proptest::prelude::*;

    fn explicit_tableau() -> impl Strategy<Value = ButcherTableau> {
        (1usize..=5).prop_flat_map(|s| {
            (
                prop::collection::vec(-1.0f64..1.5, s * s),
                prop::collection::vec(0.0f64..1.0, s),
            )
                .prop_map(move |(a, w)| {
                    let rows = (0..s)
                        .map(|i| {
                            (0..s)
                                .map(|j| if j < i { a[i * s + j] } else { 0.0 })
                                .collect()
                        })
                        .collect();
                    // Normalise b so the method is consistent (Σ b = 1).
                    let total: f64 = w.iter().sum::<f64>() + 1e-9;
                    let b = w
                        .iter()
                        .map(|x| (x + 1e-9 / w.len() as f64) / total)
                        .collect();
                    ButcherTableau::new(rows, b, None).unwrap()
                })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Independent check by sampling: |R| ≤ 1 on a fine grid of [−r, 0] and |R| > 1 somewhere
        /// just beyond r (unless the limit is a point where R only touches 1, which random
        /// tableaux essentially never produce).
        #[test]
        fn real_limit_is_sharp(t in explicit_tableau()) {
            let r = StabilityFunction::from_tableau(&t);
            let Limit::Finite(lim) = real_stability_limit(&r) else { return Err(TestCaseError::fail("polynomial R is bounded")) };
            prop_assume!(lim > 1e-6);
            for k in 0..=2000 {
                let x = -lim * k as f64 / 2000.0;
                prop_assert!(r.amplification_real(x).abs() <= 1.0 + 1e-9, "|R({x})| > 1 inside [−{lim}, 0]");
            }
            let beyond = (1..=50).any(|k| r.amplification_real(-lim * (1.0 + 1e-6 * k as f64)).abs() > 1.0);
            prop_assert!(beyond, "limit {lim} is not sharp");
        }

        /// The same for the imaginary axis, where R is complex.
        #[test]
        fn imag_limit_is_sharp(t in explicit_tableau()) {
            let r = StabilityFunction::from_tableau(&t);
            let Limit::Finite(lim) = imag_stability_limit(&r) else { return Err(TestCaseError::fail("bounded")) };
            prop_assume!(lim > 1e-6);
            for k in 0..=2000 {
                let y = lim * k as f64 / 2000.0;
                prop_assert!(r.amplification(Complex64::new(0.0, y)).norm() <= 1.0 + 1e-9);
            }
            let beyond = (1..=50).any(|k| r.amplification(Complex64::new(0.0, lim * (1.0 + 1e-6 * k as f64))).norm() > 1.0);
            prop_assert!(beyond, "limit {lim} is not sharp");
        }
    }
}

/// Δt along a ray scales exactly as 1/|λ|: the answer for λ equals the answer for λ/|λ| divided
/// by |λ|, at every magnitude (a margin polynomial built with |λ| in its powers loses its roots).
#[test]
fn stable_dt_scales_with_the_eigenvalue_at_every_magnitude() {
    let c = Complex64::new;
    for s in [
        scheme::rk4(),
        scheme::rk3(),
        scheme::heun(),
        scheme::forward_euler(),
    ] {
        let r = sf(&s);
        for dir in [c(-1.0, 0.0), c(-0.1135, 0.9935), c(-0.7, 0.7)] {
            let dir = dir / dir.norm();
            let Ok(StableDt::Finite { dt: unit, .. }) = max_stable_dt(&r, &[dir], 0.9) else {
                continue;
            };
            for mag in [1e-20, 1e-6, 3.7, 3700.0, 3.7e4, 3.7e15, 1e40] {
                match max_stable_dt(&r, &[dir * mag], 0.9).unwrap() {
                    StableDt::Finite { dt, .. } => assert_rel(dt * mag, unit, 1e-9),
                    other => panic!("{} at |λ| = {mag}: {other:?}", s.id()),
                }
            }
        }
    }
}

/// A polynomial R (explicit method) has a bounded region: no limit on any ray is unbounded, even
/// for 12-stage tableaux whose margin polynomial is badly conditioned.
#[test]
fn explicit_limits_are_never_unbounded() {
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for s in [4usize, 8, 12] {
        let a: Vec<Vec<f64>> = (0..s)
            .map(|i| {
                (0..s)
                    .map(|j| if j < i { next() / s as f64 } else { 0.0 })
                    .collect()
            })
            .collect();
        let w: Vec<f64> = (0..s).map(|_| next()).collect();
        let total: f64 = w.iter().sum();
        let t = ButcherTableau::new(a, w.iter().map(|x| x / total).collect(), None).unwrap();
        let r = StabilityFunction::from_tableau(&t);
        // `finite` panics on an unbounded limit.
        let y = finite(imag_stability_limit(&r));
        let beyond = |k: usize| (y * (1.0 + 1e-4 * k as f64)).max(1e-6 * k as f64);
        assert!(
            (1..=100).any(|k| r.amplification(Complex64::new(0.0, beyond(k))).norm() > 1.0),
            "s = {s}: the imaginary limit {y} is sharp"
        );
        // Independent check on the real axis: |R| ≤ 1 just inside, > 1 a little beyond.
        let lim = finite(real_stability_limit(&r));
        assert!(
            r.amplification_real(-0.999 * lim).abs() <= 1.0 + 1e-9,
            "s = {s}"
        );
        assert!(
            (1..=100).any(|k| r.amplification_real(-lim * (1.0 + 1e-4 * k as f64)).abs() > 1.0),
            "s = {s}"
        );
    }
}

/// Ketcheson's SSPRK(10,4) (D. I. Ketcheson, SIAM J. Sci. Comput. 30 (2008), §3.3): fourth order,
/// SSP coefficient 6; its R has R'' ∝ (z + 6)³ and R' ∝ (z + 6)⁴ factors, so the threshold factor
/// 6 sits at a triple root, where a sign test alone stops in the round-off band.
#[test]
fn ssprk_10_4_has_ssp_coefficient_6_at_a_multiple_root() {
    let text = "a=[[\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\"],[\"1/6\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\"],[\"1/6\",\"1/6\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\"],[\"1/6\",\"1/6\",\"1/6\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\"],[\"1/6\",\"1/6\",\"1/6\",\"1/6\",\"0\",\"0\",\"0\",\"0\",\"0\",\"0\"],[\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"0\",\"0\",\"0\",\"0\",\"0\"],[\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/6\",\"0\",\"0\",\"0\",\"0\"],[\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/6\",\"1/6\",\"0\",\"0\",\"0\"],[\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/6\",\"1/6\",\"1/6\",\"0\",\"0\"],[\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/15\",\"1/6\",\"1/6\",\"1/6\",\"1/6\",\"0\"]]\nb=[\"1/10\",\"1/10\",\"1/10\",\"1/10\",\"1/10\",\"1/10\",\"1/10\",\"1/10\",\"1/10\",\"1/10\"]\n";
    let s = stepwise::scheme::from_toml_str(text, "ssprk104").unwrap();
    assert_eq!(stepwise::analysis::order_of_accuracy(s.tableau()), 4);
    let r = sf(&s);
    assert_rel(finite(threshold_factor(&r)), 6.0, LIMIT_RTOL);
    assert_rel(finite(ssp_coefficient(s.tableau())), 6.0, LIMIT_RTOL);
    // The imaginary limit is finite and sharp (a degree-20 margin polynomial).
    let y = finite(imag_stability_limit(&r));
    assert!(r.amplification(Complex64::new(0.0, 0.999 * y)).norm() <= 1.0 + 1e-12);
    assert!(r.amplification(Complex64::new(0.0, 1.001 * y)).norm() > 1.0);
}

// ---------------------------------------------------------------------------------------------
// Certified analysis against exact values computed by sympy (tests/fixtures/make_certified.py).

mod certified {
    use super::*;
    use num_bigint::BigInt;
    use num_rational::BigRational;
    use num_traits::{One, Signed, Zero};
    use std::cmp::Ordering;
    use stepwise::numbers::{format_polynomial, parse_exact};
    use stepwise::scheme::exact::Exact;

    const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures");

    /// The promise: every limit is a lower bound within 1e-12 relative.
    const CERTIFIED_RTOL: f64 = 1e-12;

    fn load(name: &str) -> Scheme {
        if name.ends_with(".toml") {
            scheme::from_toml_file(&std::path::Path::new(FIXTURES).join(name)).unwrap()
        } else {
            by_spec(name).unwrap()
        }
    }

    fn fixtures() -> serde_json::Value {
        let text = std::fs::read_to_string(format!("{FIXTURES}/certified.json")).unwrap();
        serde_json::from_str(&text).unwrap()
    }

    /// `got` is at most the exact value `want` (an upper decimal from the fixture) and within
    /// the certified tolerance of it.
    #[track_caller]
    fn assert_lower_bound(what: &str, got: Limit, want: &str) {
        if want == "inf" {
            assert_eq!(got, Limit::Unbounded, "{what}");
            return;
        }
        let exact = parse_exact(want).unwrap();
        let v = got
            .finite()
            .unwrap_or_else(|| panic!("{what}: expected {want}, got {got:?}"));
        let e = Exact::from_f64(v).unwrap();
        assert!(e <= exact, "{what}: {v} is above the exact {want}");
        let gap = (&exact - &e).to_f64();
        let size = exact.to_f64();
        assert!(
            gap <= CERTIFIED_RTOL * size,
            "{what}: {v} is {gap:e} below the exact {want}"
        );
    }

    /// A fixture coefficient: an expression the parser reads, or a fraction of integers too
    /// long for it (Tsitouras 5's decimals give P coefficients of thousands of digits).
    fn fixture_number(text: &str) -> Exact {
        parse_exact(text).unwrap_or_else(|_| {
            let (n, d) = text.split_once('/').unwrap_or((text, "1"));
            let big = |v: &str| v.trim().parse::<BigInt>().unwrap();
            Exact::rational(BigRational::new(big(n), big(d)))
        })
    }

    #[test]
    fn every_limit_is_a_certified_lower_bound() {
        let fx = fixtures();
        let rows = fx["schemes"].as_array().unwrap();
        assert!(rows.len() >= 25);
        // Every catalogue scheme has its row and is certified, with no exception: Tsitouras 5,
        // stored as doubles, is certified for its published decimals read exactly (the
        // fixture's row is computed from the same digits, tests/fixtures/tsitouras5-digits.toml).
        for s in stepwise::scheme::catalogue() {
            assert!(
                rows.iter().any(|r| r["scheme"] == s.id()),
                "{} in the fixture",
                s.id()
            );
            assert!(analyze(&s, &[], 0.9).unwrap().certified, "{}", s.id());
        }
        for row in rows {
            let name = row["scheme"].as_str().unwrap();
            let s = load(name);
            let a = analyze(&s, &[], 0.9).unwrap();
            let field = |k: &str| row[k].as_str().map(str::to_string);
            for (key, got) in [
                ("real", a.real_stability_limit),
                ("imag", a.imag_stability_limit),
                ("monotone", a.monotone_limit),
                ("threshold", a.threshold_factor),
                ("ssp", a.ssp_coefficient),
            ] {
                if let Some(want) = field(key) {
                    assert_lower_bound(&format!("{name} {key}"), got, &want);
                }
            }
            // R = P/Q exactly as sympy's determinants give it.
            let exact = |v: &serde_json::Value| -> Vec<Exact> {
                v.as_array()
                    .unwrap()
                    .iter()
                    .map(|c| fixture_number(c.as_str().unwrap()))
                    .collect()
            };
            let ours = |v: &Option<Vec<String>>| -> Vec<Exact> {
                v.as_ref()
                    .unwrap_or_else(|| panic!("{name}: no exact R"))
                    .iter()
                    .map(|c| parse_exact(c).unwrap())
                    .collect()
            };
            let sf = &a.stability_function;
            // The R the limits are certified for is sympy's; it is printed exactly unless the
            // tableau is a float one carrying its published decimals (then its floats are the
            // doubles' R, and the exact R is the decimals').
            let r = StabilityFunction::from_tableau(s.tableau());
            let (p, q) = r.certified_exact().expect("an exact R");
            assert_eq!(p.coeffs(), &exact(&row["numerator"])[..], "{name} P");
            assert_eq!(q.coeffs(), &exact(&row["denominator"])[..], "{name} Q");
            if s.tableau().published().is_some() {
                assert!(sf.numerator_exact.is_none() && !a.order_exact, "{name}");
                continue;
            }
            assert_eq!(
                ours(&sf.numerator_exact),
                exact(&row["numerator"]),
                "{name} P"
            );
            assert_eq!(
                ours(&sf.denominator_exact),
                exact(&row["denominator"]),
                "{name} Q"
            );
        }
    }

    /// The Taylor coefficients of `P/Q` about `z0`, `n` of them, in floating point.
    fn taylor_at(p: &[f64], q: &[f64], z0: f64, n: usize) -> Vec<f64> {
        // coefficients of f(z0 + h) in h by repeated synthetic division
        let shift = |c: &[f64]| {
            let mut c = c.to_vec();
            for k in 0..c.len() {
                for j in (k..c.len() - 1).rev() {
                    c[j] += z0 * c[j + 1];
                }
            }
            c
        };
        let (ps, qs) = (shift(p), shift(q));
        let mut r = vec![0.0; n];
        for k in 0..n {
            let mut v = ps.get(k).copied().unwrap_or(0.0);
            for j in 1..=k.min(qs.len() - 1) {
                v -= qs[j] * r[k - j];
            }
            r[k] = v / qs[0];
        }
        r
    }

    /// Three-stage Gauss–Legendre has a real pole, and no exact rule decides its threshold
    /// factor: it is the floating-point search (uncertified), for the exact tableau and for
    /// the same tableau typed as 60-digit decimals alike (the exact derivative extents that
    /// used to bound that search took seconds on decimal coefficients, and over two minutes
    /// at 230 digits). The two agree to 1e-12 on the real, monotone and threshold limits (the
    /// imaginary one is not comparable: |R(iy)| = 1 exactly for Gauss, and the decimals'
    /// exact |R(iy)| exceeds 1 by ~1e-60), and the threshold is where R's Taylor coefficients
    /// at −r stop being non-negative (checked here in floating point).
    #[test]
    fn an_undecided_implicit_threshold_is_the_float_search_for_exact_and_decimal_entries() {
        let (exact, digits) = (load("gauss3.toml"), load("gauss3-digits60.toml"));
        let a = analyze(&exact, &[], 0.9).unwrap();
        let d = analyze(&digits, &[], 0.9).unwrap();
        assert!(!a.certified && !d.certified);
        for (x, y) in [
            (a.real_stability_limit, d.real_stability_limit),
            (a.monotone_limit, d.monotone_limit),
            (a.threshold_factor, d.threshold_factor),
        ] {
            match (x.finite(), y.finite()) {
                (Some(x), Some(y)) => {
                    assert!((x - y).abs() <= 1e-12 * x.abs().max(1e-300), "{x} vs {y}")
                }
                // A-stable exactly; the decimals' leading coefficients are off by ~1e-60, so
                // |R(−x)| of the decimals passes 1 only out where that matters (≈ 1e61)
                (None, Some(y)) => assert!(y > 1e50, "{x:?} vs {y}"),
                _ => assert_eq!(x, y),
            }
        }
        let thr = finite(a.threshold_factor);
        assert!(thr > 1.0, "{thr}");
        let (p, q) = (
            &a.stability_function.numerator,
            &a.stability_function.denominator,
        );
        let below = taylor_at(p, q, -0.999 * thr, 200);
        assert!(below.iter().all(|&c| c >= 0.0), "{below:?}");
        let above = taylor_at(p, q, -1.001 * thr, 200);
        assert!(above.iter().any(|&c| c < 0.0), "{above:?}");
    }

    /// The fixture file of Tsitouras 5's decimals is the catalogue's published digits, and the
    /// catalogue's doubles are their roundings; the analysis reports the doubles' R and float
    /// order (nominal 5, no exact-order claim from decimals whose order conditions hold only to
    /// about 1e-17) beside limits certified for the decimals.
    #[test]
    fn tsitouras5_is_certified_for_its_published_decimals() {
        let file = load("tsitouras5-digits.toml");
        let published = stepwise::scheme::published_digits("tsitouras5")
            .unwrap()
            .exact_tableau();
        let e = file.tableau().exact().unwrap();
        assert_eq!(
            (&e.a, &e.b, &e.c),
            (&published.a, &published.b, &published.c)
        );
        let ts = scheme::tsitouras5();
        let t = ts.tableau();
        assert!(t.exact().is_none());
        assert_eq!(t.published().map(|p| (&p.a, &p.b)), Some((&e.a, &e.b)));
        for (row, exact_row) in t.a().iter().zip(&e.a) {
            for (x, v) in row.iter().zip(exact_row) {
                assert_eq!(x.to_bits(), v.to_f64().to_bits());
            }
        }
        let a = analyze(&ts, &[], 0.9).unwrap();
        assert!(a.certified && !a.order_exact && a.warnings.is_empty());
        assert_eq!((a.order, a.nominal_order), (5, Some(5)));
        let doubles = StabilityFunction::from_tableau(t);
        assert_eq!(a.stability_function.numerator, doubles.numerator().coeffs());
        // The doubles' Σb is 1 − 2⁻⁵²: their own |R(iy)| exceeds 1 just off 0, so their exact
        // imaginary limit is 0; the decimals' is 0.478, and that is the one reported.
        assert_eq!(a.stability_function.numerator[1], 1.0 - f64::EPSILON);
        assert!(finite(a.imag_stability_limit) > 0.47);
        // The same decimals as a tableau file (an exact tableau: exact order 0, with the
        // diagnosis) give the same certified limits, by the same integer isolation (their
        // coefficients are longer than LONG_COEFFICIENT_BITS).
        let from_file = analyze(&file, &[], 0.9).unwrap();
        assert!(from_file.certified && from_file.order_exact);
        assert!(
            from_file
                .warnings
                .iter()
                .any(|w| w.contains("are these decimals exact?"))
        );
        assert_eq!(
            [
                from_file.real_stability_limit,
                from_file.imag_stability_limit,
                from_file.monotone_limit,
                from_file.threshold_factor,
                from_file.ssp_coefficient
            ],
            [
                a.real_stability_limit,
                a.imag_stability_limit,
                a.monotone_limit,
                a.threshold_factor,
                a.ssp_coefficient
            ]
        );
        // The embedded method (float b̂, no published digits for it) is not certified.
        let emb = stepwise::analysis::analyze_embedded(&ts, &[], 0.9).unwrap();
        assert!(!emb.embedded.unwrap().analysis.unwrap().certified);
    }

    #[test]
    fn stable_dt_along_hard_rays_is_certified() {
        let fx = fixtures();
        for row in fx["rays"].as_array().unwrap() {
            let name = row["scheme"].as_str().unwrap();
            let text = row["eigenvalue"].as_str().unwrap();
            let lambda = stepwise::numbers::parse_complex(text).unwrap();
            let r = sf(&load(name));
            let got = match max_stable_dt(&r, &[lambda], 0.9).unwrap() {
                StableDt::Finite { dt, .. } => Limit::Finite(dt),
                StableDt::Unbounded => Limit::Unbounded,
                StableDt::NoneStable { .. } => Limit::Finite(0.0),
            };
            assert_lower_bound(
                &format!("{name} at λ = {text}"),
                got,
                row["dt"].as_str().unwrap(),
            );
        }
    }

    #[test]
    fn exact_printing_and_order() {
        let rk4 = analyze(&scheme::rk4(), &[], 0.9).unwrap();
        let coeffs: Vec<Exact> = rk4
            .stability_function
            .numerator_exact
            .unwrap()
            .iter()
            .map(|c| parse_exact(c).unwrap())
            .collect();
        assert_eq!(
            format_polynomial(&coeffs, "z"),
            "1 + z + z^2/2 + z^3/6 + z^4/24"
        );
        assert!(rk4.order_exact && rk4.certified);
        let tvd = analyze(&scheme::tvd_rk3(), &[], 0.9).unwrap();
        assert_eq!(
            tvd.stability_function.numerator,
            vec![1.0, 1.0, 0.5, 1.0 / 6.0]
        );
        let be = analyze(&scheme::backward_euler(), &[], 0.9).unwrap();
        assert_eq!(
            be.stability_function.denominator_exact,
            Some(vec!["1".to_string(), "-1".to_string()])
        );
        let gauss = analyze(&load("gauss2.toml"), &[], 0.9).unwrap();
        assert_eq!((gauss.order, gauss.order_exact), (4, true));
        assert!(gauss.a_stable && !gauss.l_stable);
        let seven = analyze(&load("gauss2-7-digits.toml"), &[], 0.9).unwrap();
        assert!(seven.order < 4);
        assert!(
            seven
                .warnings
                .iter()
                .any(|w| w.contains("are these decimals exact?"))
        );
        // A declared order that disagrees.
        let rk3_as_4 = stepwise::scheme::from_toml_str(
            "order = 4\na = [[0,0,0],[\"1/2\",0,0],[-1,2,0]]\nb = [\"1/6\",\"2/3\",\"1/6\"]\n",
            "rk3-as-4",
        )
        .unwrap();
        let a = analyze(&rk3_as_4, &[], 0.9).unwrap();
        assert_eq!((a.order, a.nominal_order), (3, Some(4)));
        assert!(a.warnings.iter().any(|w| w.contains("declared order 4")));
    }

    /// Rational R: the threshold factor is decided exactly (no positive real pole: 0, by
    /// Pringsheim; diagonally implicit: exact partial fractions), so it is certified, equal to
    /// the double just below the exact value (TR-BDF2's 12/5 is the double 2.4, not 1 ulp
    /// above), and `certified` says so.
    #[test]
    fn rational_threshold_factors_are_exact() {
        let want = [
            ("backward-euler", Limit::Unbounded),
            ("trapezoid", Limit::Finite(2.0)),
            ("implicit-midpoint", Limit::Finite(2.0)),
            ("trbdf2.toml", Limit::Finite(2.4)),
            ("gauss2.toml", Limit::Finite(0.0)),
            ("sdirk3.toml", Limit::Finite(0.0)),
            ("lobatto-iiic2.toml", Limit::Finite(0.0)),
            (
                "../../examples/tableaux/radau-iia2.toml",
                Limit::Finite(0.0),
            ),
        ];
        for (name, limit) in want {
            let a = analyze(&load(name), &[], 0.9).unwrap();
            assert_eq!(a.threshold_factor, limit, "{name}");
            assert!(a.certified, "{name}");
        }
        // 1 + √2 (SDIRK2 and TR-BDF2 with γ = 2 − √2): the largest double below it.
        let root2 = &Exact::one() + &parse_exact("sqrt(2)").unwrap();
        for name in ["sdirk2", "trbdf2-sqrt2.toml"] {
            let a = analyze(&load(name), &[], 0.9).unwrap();
            let got = a.threshold_factor.finite().unwrap();
            assert!(Exact::from_f64(got).unwrap() < root2, "{name}");
            assert!(
                Exact::from_f64(got.next_up()).unwrap() > root2,
                "{name}: {got}"
            );
            assert!(a.certified, "{name}");
        }
    }

    /// SSPRK(s,2) with exact entries `a_ij = 1/(s−1)` (j < i) and `b_j = 1/s` (the Butcher
    /// form of Ketcheson's Shu–Osher form in `ssprk_s2_has_ssp_coefficient_s_minus_1`):
    /// `R = 1/s + (s−1)/s (1 + z/(s−1))^s`, whose threshold factor is s − 1 exactly
    /// (Kraaijevanger 1986, Theorem 5.1). Past 20 stages the margins are beyond Sturm's degree
    /// limit; the threshold factor is then decided by one exact integer Taylor shift per radius.
    #[test]
    fn ssprk_s2_threshold_is_s_minus_1_up_to_100_stages() {
        for s in [2usize, 3, 5, 8, 16, 21, 32, 41, 64, 100] {
            let row = |i: usize| -> String {
                let cells: Vec<String> = (0..s)
                    .map(|j| {
                        if j < i {
                            format!("\"1/{}\"", s - 1)
                        } else {
                            "0".to_string()
                        }
                    })
                    .collect();
                format!("[{}]", cells.join(","))
            };
            let a: Vec<String> = (0..s).map(row).collect();
            let b: Vec<String> = (0..s).map(|_| format!("\"1/{s}\"")).collect();
            let text = format!("a = [{}]\nb = [{}]\n", a.join(","), b.join(","));
            let scheme = stepwise::scheme::from_toml_str(&text, "ssprk-s2").unwrap();
            let r = sf(&scheme);
            assert!(r.exact().is_some(), "s = {s}: exact P");
            assert_eq!(
                threshold_factor(&r),
                Limit::Finite((s - 1) as f64),
                "s = {s}"
            );
            // With w = 1 − τ/(s−1): |R| ≤ 1 ⇔ −(s+1)/(s−1) ≤ w^s ≤ 1 and R ≥ 0 ⇔ w^s ≥ −1/(s−1),
            // so for even s both limits are 2(s − 1) (w = −1); for odd s they end where
            // w^s = −(s+1)/(s−1) and w^s = −1/(s−1). The imaginary limit is 0:
            // |R(iy)|² = 1 + y⁴(s + 1)/(12(s − 1)²) + O(y⁶).
            let m = (s - 1) as f64;
            let (real, mono) = if s % 2 == 0 {
                (2.0 * m, 2.0 * m)
            } else {
                let root = |v: f64| m * (1.0 + v.powf(1.0 / s as f64));
                (root((m + 2.0) / m), root(1.0 / m))
            };
            for (what, got, want) in [
                ("real", real_stability_limit(&r), real),
                ("monotone", monotone_limit(&r), mono),
            ] {
                let got = finite(got);
                assert!(
                    got <= want * (1.0 + 4e-16) && got >= want * (1.0 - CERTIFIED_RTOL),
                    "s = {s}: {what} {got} vs {want}"
                );
            }
            assert_eq!(imag_stability_limit(&r), Limit::Finite(0.0), "s = {s}");
            // P's exact coefficients: p_k = (s−1)^{1−k} C(s, k)/s for k ≥ 1.
            let (p, _) = r.exact().unwrap();
            let binom = |n: usize, k: usize| -> BigInt {
                (0..k).fold(BigInt::one(), |acc, i| acc * (n - i) / (i + 1))
            };
            for k in 1..=s {
                let want = BigRational::new(
                    binom(s, k),
                    BigInt::from(s) * BigInt::from(s - 1).pow(k as u32 - 1),
                );
                assert_eq!(p.coeffs()[k], Exact::rational(want), "s = {s}, k = {k}");
            }
        }
    }

    /// `A = hL` (L: ones below the diagonal), `b = 𝟙/s` as an exact explicit scheme.
    fn uniform_lower(s: usize, h: (i64, i64)) -> Scheme {
        let a = (0..s)
            .map(|i| {
                (0..s)
                    .map(|j| {
                        if j < i {
                            Exact::frac(h.0, h.1)
                        } else {
                            Exact::zero()
                        }
                    })
                    .collect()
            })
            .collect();
        let b = vec![Exact::frac(1, s as i64); s];
        let t = ButcherTableau::from_exact(a, b, None).unwrap();
        Scheme::new(format!("lower{s}"), "A = hL", "", t)
    }

    /// Kraaijevanger's SSP coefficient of `A = hL`, `b = 𝟙/s`, certified past 40 stages. With
    /// `c = rh` and `M = (I + rA)⁻¹`, `(I + cL)⁻¹ = (I − N)(I − (1 − c)N)⁻¹` (N the shift), so
    /// `M_ij = −c(1 − c)^{i−j−1}` below the diagonal and `X = K(I + rK)⁻¹` has the entries
    /// `h(1 − c)^{i−j−1}` (i > j) and `(1 − c)^{s−1−j}/s` (the b row): `X ≥ 0 ⇔ c ≤ 1`. The
    /// row sums of `rX` are `1 − (1 − c)^i` and `(1 − (1 − c)^s)/(sh)`. Hence
    /// * `h ≥ 1/s`: C = 1/h exactly — SSP(s,2) (h = 1/(s−1)) has C = s − 1, a double; h = 3/(2s)
    ///   has C = 2s/3, for s = 40 not a double (the answer is the largest double below 80/3);
    /// * `h < 1/s`: the b row binds, `(1 − Ch)^s = 1 − sh`, checked here exactly in rationals at
    ///   the reported r (holds) and at the next double (fails).
    #[test]
    fn ssp_coefficient_certified_past_40_stages() {
        for s in [5usize, 40, 41, 100] {
            let a = analyze(&uniform_lower(s, (1, s as i64 - 1)), &[], 0.9).unwrap();
            assert!(a.certified, "SSP({s},2)");
            assert_eq!(
                a.ssp_coefficient,
                Limit::Finite((s - 1) as f64),
                "SSP({s},2)"
            );
        }
        for s in [6usize, 40] {
            let a = analyze(&uniform_lower(s, (3, 2 * s as i64)), &[], 0.9).unwrap();
            let want = BigRational::new(BigInt::from(2 * s), BigInt::from(3));
            let got = finite(a.ssp_coefficient);
            let got_q = BigRational::from_float(got).unwrap();
            let next_q = BigRational::from_float(got.next_up()).unwrap();
            assert!(a.certified, "h = 3/(2s), s = {s}");
            assert!(got_q <= want && next_q > want, "s = {s}: {got} vs 2s/3");
        }
        for s in [8usize, 50] {
            // h = 1/(2s): C solves (1 − Ch)^s = 1/2.
            let h = BigRational::new(BigInt::one(), BigInt::from(2 * s));
            let a = analyze(&uniform_lower(s, (1, 2 * s as i64)), &[], 0.9).unwrap();
            let got = finite(a.ssp_coefficient);
            let holds = |r: f64| {
                let w = BigRational::one() - BigRational::from_float(r).unwrap() * &h;
                w.is_positive() && w.pow(s as i32) >= BigRational::new(1.into(), 2.into())
            };
            assert!(a.certified, "h = 1/(2s), s = {s}");
            assert!(holds(got) && !holds(got.next_up()), "s = {s}: {got}");
            let closed = 2.0 * s as f64 * (1.0 - 0.5f64.powf(1.0 / s as f64));
            assert!(
                (got - closed).abs() <= 1e-13 * closed,
                "s = {s}: {got} vs {closed}"
            );
        }
    }

    /// Undamped Chebyshev methods of many stages, `R = T_s(1 + z/s²)` as an exact chain
    /// tableau (`a_{s−k+1,s−k} = γ_k/γ_{k−1} = (s² − (k−1)²)/((2k−1) k s²)`, `b = e_s`): the
    /// threshold factor is `s²(1 − cos(π/(2s)))` (R and all its derivatives are ≥ 0 exactly
    /// right of T_s's largest root, cos(π/(2s)), in the variable 1 + z/s²), certified at every
    /// s. The real limit 2s² lies behind s − 1 points where |R| touches 1 (double roots of the
    /// margin, which a sampled or Sturm-less search stops at: s = 24 gave 575.3, s = 50 gave
    /// 477.0); past margin degree 40 it comes from the integer isolation (modular odd part,
    /// Descartes bisection), exactly 2s². The imaginary limit is 0: |R(iy)|² = 1 + y²(1 − 2γ₂) + …
    /// with γ₂ = (s² − 1)/(6s²) < 1/2.
    #[test]
    fn chebyshev_limits_with_many_stages() {
        for s in [12usize, 24, 50] {
            let s2 = (s * s) as i64;
            let mut rows = vec![vec!["0".to_string(); s]; s];
            for k in 2..=s {
                let (num, den) = (
                    s2 - ((k - 1) * (k - 1)) as i64,
                    (2 * k as i64 - 1) * k as i64 * s2,
                );
                rows[s - k + 1][s - k] = format!("\"{num}/{den}\"");
            }
            let a: Vec<String> = rows.iter().map(|r| format!("[{}]", r.join(","))).collect();
            let mut b = vec!["0".to_string(); s];
            b[s - 1] = "1".into();
            let text = format!("a = [{}]\nb = [{}]\n", a.join(","), b.join(","));
            let scheme = stepwise::scheme::from_toml_str(&text, "chebyshev").unwrap();
            let r = sf(&scheme);
            assert!(r.exact().is_some(), "s = {s}");
            for d in [Complex64::new(-1.0, 0.0), Complex64::new(0.0, 1.0)] {
                assert!(
                    stepwise::analysis::exact_ray_extent(&r, d).is_some(),
                    "s = {s}: isolated exactly along {d}"
                );
            }
            assert_eq!(
                real_stability_limit(&r),
                Limit::Finite(2.0 * (s * s) as f64),
                "s = {s}"
            );
            assert_eq!(imag_stability_limit(&r), Limit::Finite(0.0), "s = {s}");
            // 1 − cos x = 2 sin²(x/2), without cancellation.
            let half = (std::f64::consts::PI / (4.0 * s as f64)).sin();
            let want = (s * s) as f64 * 2.0 * half * half;
            let got = finite(threshold_factor(&r));
            assert!(
                (got - want).abs() <= 1e-12 * want,
                "s = {s}: threshold {got} vs {want}"
            );
            // The monotone limit is the first root of R(−τ), where T_s(1 − τ/s²) first
            // vanishes: τ = s²(1 − cos(π/(2s))) as well.
            let got = finite(monotone_limit(&r));
            assert!(
                got <= want * (1.0 + 1e-15) && got >= want * (1.0 - 1e-12),
                "s = {s}: {got}"
            );
        }
    }

    /// Damped Chebyshev methods `R(z) = T_s(w₀ + w₁z)/T_s(w₀)` with `w₀ = 1 + ε/s²` (ε = 1/20)
    /// and `w₁ = T_s(w₀)/T_s'(w₀)` (first order), as exact chain tableaux built here from T_s's
    /// integer coefficients: for even s the real limit is `2w₀/w₁` exactly (|T_s(w)| < T_s(w₀)
    /// for |w| < w₀ and T_s(−w₀) = T_s(w₀)), a rational computed here in exact arithmetic.
    #[test]
    fn damped_chebyshev_real_limits_are_certified() {
        use stepwise::analysis::exact_ray_extent;
        for s in [16usize, 30, 60] {
            // T_s by T_{k+1} = 2w T_k − T_{k−1}, integer coefficients.
            let (mut t0, mut t1) = (vec![BigInt::one()], vec![BigInt::zero(), BigInt::one()]);
            for _ in 1..s {
                let mut t2 = vec![BigInt::zero(); t1.len() + 1];
                for (k, c) in t1.iter().enumerate() {
                    t2[k + 1] += c * 2;
                }
                for (k, c) in t0.iter().enumerate() {
                    t2[k] -= c;
                }
                t0 = t1;
                t1 = t2;
            }
            let w0 = BigRational::new(BigInt::from(20 * s * s + 1), BigInt::from(20 * s * s));
            // Taylor coefficients of T_s at w₀: t_k = T_s^{(k)}(w₀)/k!, by repeated synthetic division.
            let mut c: Vec<BigRational> = t1
                .iter()
                .map(|v| BigRational::from_integer(v.clone()))
                .collect();
            let n = c.len();
            for i in 0..n - 1 {
                for j in (i..n - 1).rev() {
                    let add = &c[j + 1] * &w0;
                    c[j] = &c[j] + add;
                }
            }
            let w1 = &c[0] / &c[1];
            let mut gamma = Vec::with_capacity(s + 1);
            let mut pow = BigRational::one();
            for ck in &c {
                gamma.push(ck * &pow / &c[0]);
                pow *= &w1;
            }
            assert!(gamma[1].is_one(), "consistent");
            let mut a = vec![vec![Exact::zero(); s]; s];
            for k in 2..=s {
                a[s - k + 1][s - k] = Exact::rational(&gamma[k] / &gamma[k - 1]);
            }
            let mut b = vec![Exact::zero(); s];
            b[s - 1] = Exact::one();
            let t = ButcherTableau::from_exact(a, b, None).unwrap();
            let r = StabilityFunction::from_tableau(&t);
            let (p, _) = r.exact().unwrap();
            assert_eq!(p.coeffs().len(), s + 1, "s = {s}");
            assert!(exact_ray_extent(&r, Complex64::new(-1.0, 0.0)).is_some());
            let want = BigRational::from_integer(2.into()) * &w0 / &w1;
            let got = finite(real_stability_limit(&r));
            let e = BigRational::from_float(got).unwrap();
            assert!(e <= want, "s = {s}: {got} above the exact {want}");
            let tol = BigRational::from_float(CERTIFIED_RTOL).unwrap();
            assert!(
                e >= &want - &want * tol,
                "s = {s}: {got} too far below {want}"
            );
        }
    }

    /// Three-stage Radau IIA (fixture radau-iia3.toml, entries in ℚ(√6)): R is the (2,3) Padé
    /// approximant `(1 + 2z/5 + z²/20)/(1 − 3z/5 + 3z²/20 − z³/60)`, with one real pole a (the
    /// real root of z³ − 9z² + 36z − 60) and a complex pair p, p̄. The threshold factor is where
    /// the pair becomes as near to −x as a: x* = (60/a − a²)/(3a − 9), 40 digits from sympy
    /// (`nsolve` for a, then the closed form): 1.703416266987064630747485878349107075757…. It
    /// is not 0 (R has a positive real pole, so the no-real-pole argument does not apply), and
    /// the old float Taylor test on 200 coefficients gave 1.712, above the truth. Checked also
    /// against a Newton iteration in f64 here.
    #[test]
    fn radau_iia3_threshold_factor_is_certified() {
        let a = analyze(&load("radau-iia3.toml"), &[], 0.9).unwrap();
        assert_eq!((a.order, a.order_exact), (5, true));
        assert_eq!(
            a.stability_function.denominator_exact,
            Some(vec![
                "1".into(),
                "-3/5".into(),
                "3/20".into(),
                "-1/60".into()
            ])
        );
        assert_lower_bound(
            "radau-iia3 threshold",
            a.threshold_factor,
            "1.703416266987064630747485878349107075758",
        );
        assert!(a.certified, "every limit of Radau IIA 3 is certified");
        let mut r = 3.6f64;
        for _ in 0..60 {
            r -= (r * r * r - 9.0 * r * r + 36.0 * r - 60.0) / (3.0 * r * r - 18.0 * r + 36.0);
        }
        let want = (60.0 / r - r * r) / (3.0 * r - 9.0);
        let got = a.threshold_factor.finite().unwrap();
        assert!((got - want).abs() <= 1e-13 * want, "{got} vs {want}");
    }

    #[test]
    fn backward_euler_on_growth_says_where_stability_resumes() {
        let be = analyze(&scheme::backward_euler(), &[Complex64::new(1.0, 0.0)], 0.9).unwrap();
        let dt = be.max_stable_dt.unwrap();
        assert!(!dt.stable);
        assert_eq!(dt.stable_from, Some(2.0));
        assert!(dt.exact_solution_grows);
        let be = analyze(&scheme::backward_euler(), &[Complex64::new(4.0, 0.0)], 0.9).unwrap();
        assert_eq!(be.max_stable_dt.unwrap().stable_from, Some(0.5));
        // Forward Euler on a rotation never becomes stable again.
        let fe = analyze(&scheme::forward_euler(), &[Complex64::new(0.0, 1.0)], 0.9).unwrap();
        assert_eq!(fe.max_stable_dt.unwrap().stable_from, None);
    }

    #[test]
    fn subnormal_entries_end() {
        // Issue #14: these spun forever in the float root finder.
        let s = by_spec("modified-euler:alpha=1e-320").unwrap();
        let a = analyze(&s, &[], 0.9).unwrap();
        assert_eq!(a.real_stability_limit, Limit::Finite(2.0));
        let float = scheme::modified_euler(1e-320).unwrap();
        assert!(float.tableau().exact().is_none());
        let a = analyze(&float, &[], 0.9).unwrap();
        assert!(a.real_stability_limit.finite().is_some());
        let t =
            stepwise::scheme::from_toml_str("a = [[0,0],[1e-320,0]]\nb = [0,1]\n", "sub").unwrap();
        assert!(analyze(&t, &[], 0.9).is_ok());
    }

    // ---- An independent exact isolation for the property test: Descartes' rule of signs with
    // bisection (Collins–Akritas), on rational polynomials, instead of the library's Sturm.

    type Q = BigRational;

    fn q(n: i64, d: i64) -> Q {
        Q::new(BigInt::from(n), BigInt::from(d))
    }

    fn trim(mut p: Vec<Q>) -> Vec<Q> {
        while p.last().is_some_and(Zero::is_zero) {
            p.pop();
        }
        p
    }

    fn eval(p: &[Q], x: &Q) -> Q {
        p.iter().rev().fold(Q::zero(), |acc, c| acc * x + c)
    }

    fn pmul(a: &[Q], b: &[Q]) -> Vec<Q> {
        if a.is_empty() || b.is_empty() {
            return vec![];
        }
        let mut out = vec![Q::zero(); a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                out[i + j] += x * y;
            }
        }
        trim(out)
    }

    fn psub(a: &[Q], b: &[Q]) -> Vec<Q> {
        let n = a.len().max(b.len());
        trim(
            (0..n)
                .map(|i| {
                    a.get(i).cloned().unwrap_or_default() - b.get(i).cloned().unwrap_or_default()
                })
                .collect(),
        )
    }

    fn rem(a: &[Q], b: &[Q]) -> Vec<Q> {
        let mut r = a.to_vec();
        let lb = b.last().unwrap().clone();
        while r.len() >= b.len() && !r.is_empty() {
            let f = r.last().unwrap() / &lb;
            let shift = r.len() - b.len();
            for (j, c) in b.iter().enumerate() {
                r[shift + j] -= &f * c;
            }
            r.pop();
            r = trim(r);
        }
        r
    }

    fn div_exact(a: &[Q], b: &[Q]) -> Vec<Q> {
        let mut r = a.to_vec();
        let lb = b.last().unwrap().clone();
        let mut out = vec![Q::zero(); a.len() + 1 - b.len()];
        while r.len() >= b.len() && !r.is_empty() {
            let f = r.last().unwrap() / &lb;
            let shift = r.len() - b.len();
            for (j, c) in b.iter().enumerate() {
                r[shift + j] -= &f * c;
            }
            out[shift] = f;
            r.pop();
        }
        trim(out)
    }

    fn gcd(a: &[Q], b: &[Q]) -> Vec<Q> {
        let (mut a, mut b) = (a.to_vec(), b.to_vec());
        while !b.is_empty() {
            let r = rem(&a, &b);
            a = b;
            b = r;
        }
        a
    }

    fn derivative(p: &[Q]) -> Vec<Q> {
        trim(
            p.iter()
                .enumerate()
                .skip(1)
                .map(|(k, c)| c * Q::from_integer(k.into()))
                .collect(),
        )
    }

    /// Sign variations of the coefficients of `(1+x)^n p(a + (b−a)/(1+x))`: Descartes' bound on
    /// the roots of p in (a, b).
    fn descartes(p: &[Q], a: &Q, b: &Q) -> usize {
        let w = b - a;
        // p(a + w y), then reverse (y^n p(1/y)), then shift y → y + 1.
        let mut c: Vec<Q> = vec![Q::zero(); p.len()];
        let lin = [a.clone(), w];
        let mut pow = vec![Q::one()];
        for coef in p {
            for (i, v) in pow.iter().enumerate() {
                c[i] += coef * v;
            }
            pow = pmul(&pow, &lin);
        }
        c.reverse();
        let n = c.len();
        for i in 0..n {
            for j in (i..n - 1).rev() {
                let t = c[j + 1].clone();
                c[j] += t;
            }
        }
        let signs: Vec<bool> = c
            .iter()
            .filter(|v| !v.is_zero())
            .map(|v| v.is_positive())
            .collect();
        signs.windows(2).filter(|w| w[0] != w[1]).count()
    }

    /// Brackets `[lo, hi]` of the first τ > 0 where `p ≥ 0` ends, by Descartes bisection on the
    /// square-free part; `None` when p ≥ 0 on the whole half-line.
    fn first_sign_change_descartes(p: &[Q]) -> Option<(Q, Q)> {
        let p = trim(p.to_vec());
        let k = p.iter().take_while(|c| c.is_zero()).count();
        if p[k].is_negative() {
            return Some((Q::zero(), Q::zero()));
        }
        let p: Vec<Q> = p[k..].to_vec();
        let g = gcd(&p, &derivative(&p));
        let sqf = if g.len() <= 1 {
            p.clone()
        } else {
            div_exact(&p, &g)
        };
        let lead = sqf.last().unwrap().abs();
        let bound = Q::one()
            + sqf
                .iter()
                .map(|c| c.abs() / &lead)
                .fold(Q::zero(), |m, v| m.max(v));
        let mut stack = vec![(Q::zero(), bound)];
        let mut isolated: Vec<(Q, Q)> = Vec::new();
        while let Some((a, b)) = stack.pop() {
            match descartes(&sqf, &a, &b) {
                0 => {}
                1 => isolated.push((a, b)),
                _ => {
                    let m = (&a + &b) / q(2, 1);
                    if eval(&sqf, &m).is_zero() {
                        isolated.push((m.clone(), m.clone()));
                    }
                    stack.push((a, m.clone()));
                    stack.push((m, b));
                }
            }
        }
        isolated.sort();
        for (mut a, mut b) in isolated {
            if a == b {
                // An exact root: p changes sign there when it does so on either side.
                let eps = q(1, 1 << 40) * (&a + q(1, 1 << 40));
                let (l, h) = (&a - &eps, &a + &eps);
                if eval(&p, &l).is_positive() != eval(&p, &h).is_positive() {
                    return Some((a.clone(), a));
                }
                continue;
            }
            let sa = eval(&sqf, &a).cmp(&Q::zero());
            for _ in 0..200 {
                let m = (&a + &b) / q(2, 1);
                match eval(&sqf, &m).cmp(&Q::zero()) {
                    Ordering::Equal => {
                        a = m.clone();
                        b = m;
                        break;
                    }
                    s if s == sa => a = m,
                    _ => b = m,
                }
                if &b - &a < &a * q(1, 1 << 62) {
                    break;
                }
            }
            // Odd multiplicity in p ⇔ p changes sign across the isolated root.
            let probe = |x: &Q| eval(&p, x).cmp(&Q::zero());
            let (lo_s, hi_s) = if a == b {
                let eps = &a * q(1, 1 << 50);
                (probe(&(&a - &eps)), probe(&(&a + &eps)))
            } else {
                (probe(&a), probe(&b))
            };
            if lo_s != hi_s && lo_s != Ordering::Equal && hi_s != Ordering::Equal {
                return Some((a, b));
            }
        }
        None
    }

    /// Exact P of an explicit rational tableau, computed here: `p_k = bᵀA^{k−1}𝟙`.
    fn exact_p(a: &[Vec<Q>], b: &[Q]) -> Vec<Q> {
        let s = b.len();
        let mut v = vec![Q::one(); s];
        let mut p = vec![Q::one()];
        for _ in 0..s {
            p.push(b.iter().zip(&v).map(|(x, y)| x * y).sum());
            v = (0..s)
                .map(|i| (0..s).map(|j| &a[i][j] * &v[j]).sum())
                .collect();
        }
        trim(p)
    }

    /// `1 − P(−τ)²` and `1 − |P(iτ)|²`.
    fn axis_margins(p: &[Q]) -> (Vec<Q>, Vec<Q>) {
        let neg: Vec<Q> = p
            .iter()
            .enumerate()
            .map(|(k, c)| if k % 2 == 1 { -c } else { c.clone() })
            .collect();
        let real = psub(&[Q::one()], &pmul(&neg, &neg));
        // P(iτ) = Σ c_k i^k τ^k: real part from k ≡ 0, 2 (mod 4), imaginary part from 1, 3.
        let part = |odd: bool| -> Vec<Q> {
            p.iter()
                .enumerate()
                .map(|(k, c)| match (k % 4, odd) {
                    (0, false) | (1, true) => c.clone(),
                    (2, false) | (3, true) => -c,
                    _ => Q::zero(),
                })
                .collect()
        };
        let (re, im) = (trim(part(false)), trim(part(true)));
        let imag = psub(&psub(&[Q::one()], &pmul(&re, &re)), &pmul(&im, &im));
        (real, imag)
    }

    #[track_caller]
    fn assert_matches(what: &str, got: Limit, want: Option<(Q, Q)>) {
        match want {
            None => assert_eq!(got, Limit::Unbounded, "{what}"),
            Some((lo, hi)) => {
                let v = got
                    .finite()
                    .unwrap_or_else(|| panic!("{what}: {got:?}, want ~{lo}"));
                let e = Q::from_float(v).unwrap();
                assert!(e <= hi, "{what}: {v} above the exact bracket [{lo}, {hi}]");
                let tol = Q::from_float(CERTIFIED_RTOL).unwrap();
                assert!(
                    e >= &lo - &lo * tol,
                    "{what}: {v} too far below the exact bracket [{lo}, {hi}]"
                );
            }
        }
    }

    use proptest::prelude::*;

    fn rational() -> impl Strategy<Value = (i64, i64)> {
        (-6i64..=6, 1i64..=6)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Random explicit rational tableaux (2–4 stages, consistent weights): the library's
        /// certified real and imaginary limits (Sturm) match an exact Descartes isolation.
        #[test]
        fn random_rational_tableaux_match_descartes(
            s in 2usize..=4,
            entries in proptest::collection::vec(rational(), 10),
            weights in proptest::collection::vec(1i64..=5, 4),
        ) {
            let mut a = vec![vec![Q::zero(); s]; s];
            let mut it = entries.iter();
            for (i, row) in a.iter_mut().enumerate() {
                for v in row.iter_mut().take(i) {
                    let (n, d) = it.next().unwrap();
                    *v = q(*n, *d);
                }
            }
            let total: i64 = weights[..s].iter().sum();
            let b: Vec<Q> = weights[..s].iter().map(|w| q(*w, total)).collect();
            let text = |v: &Q| format!("\"{v}\"");
            let toml = format!(
                "a = [{}]\nb = [{}]\n",
                a.iter()
                    .map(|r| format!("[{}]", r.iter().map(text).collect::<Vec<_>>().join(", ")))
                    .collect::<Vec<_>>()
                    .join(", "),
                b.iter().map(text).collect::<Vec<_>>().join(", ")
            );
            let scheme = stepwise::scheme::from_toml_str(&toml, "random").unwrap();
            let r = sf(&scheme);
            let p = exact_p(&a, &b);
            let (real, imag) = axis_margins(&p);
            assert_matches("real", real_stability_limit(&r), first_sign_change_descartes(&real));
            assert_matches("imag", imag_stability_limit(&r), first_sign_change_descartes(&imag));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4))]

        /// Random sparse explicit rational tableaux of 21–22 stages: margins of degree 42–44,
        /// past Sturm's limit, so the library isolates them with its integer path (modular odd
        /// part, Descartes bisection on integer coefficients); they match the exact Descartes
        /// isolation over ℚ written here.
        #[test]
        #[ignore = "slow: the reference Descartes isolation over BigRational (binary gcds) takes over 20 minutes in the test profile; run with `cargo test --test it -- --ignored many_stage`"]
        fn many_stage_random_tableaux_match_descartes(
            s in 21usize..=22,
            sub in proptest::collection::vec((1i64..=6, 1i64..=6), 22),
            skip in proptest::collection::vec(rational(), 22),
            weights in proptest::collection::vec(1i64..=5, 3),
        ) {
            let mut a = vec![vec![Q::zero(); s]; s];
            for i in 1..s {
                a[i][i - 1] = q(sub[i].0, sub[i].1);
                if i >= 2 {
                    a[i][i - 2] = q(skip[i].0, skip[i].1);
                }
            }
            let total: i64 = weights.iter().sum();
            let mut b = vec![Q::zero(); s];
            for (k, w) in weights.iter().enumerate() {
                b[s - 3 + k] = q(*w, total);
            }
            let text = |v: &Q| format!("\"{v}\"");
            let toml = format!(
                "a = [{}]\nb = [{}]\n",
                a.iter()
                    .map(|r| format!("[{}]", r.iter().map(text).collect::<Vec<_>>().join(", ")))
                    .collect::<Vec<_>>()
                    .join(", "),
                b.iter().map(text).collect::<Vec<_>>().join(", ")
            );
            let scheme = stepwise::scheme::from_toml_str(&toml, "random").unwrap();
            let r = sf(&scheme);
            prop_assert!(
                stepwise::analysis::exact_ray_extent(&r, Complex64::new(-1.0, 0.0)).is_some()
            );
            let p = exact_p(&a, &b);
            let (real, imag) = axis_margins(&p);
            assert_matches("real", real_stability_limit(&r), first_sign_change_descartes(&real));
            assert_matches("imag", imag_stability_limit(&r), first_sign_change_descartes(&imag));
            // Along the ray of λ = −1 + i/2: 1 − |P(λτ)|², with λ^k carried exactly.
            let (mut pr, mut pi) = (Q::one(), Q::zero());
            let (mut re, mut im) = (Vec::new(), Vec::new());
            for c in &p {
                re.push(c * &pr);
                im.push(c * &pi);
                let nr = -&pr - &pi * q(1, 2);
                pi = &pr * q(1, 2) - &pi;
                pr = nr;
            }
            let (re, im) = (trim(re), trim(im));
            let ray = psub(&psub(&[Q::one()], &pmul(&re, &re)), &pmul(&im, &im));
            let lambda = Complex64::new(-1.0, 0.5);
            assert_matches(
                "ray",
                stepwise::analysis::ray_stability_limit(&r, lambda),
                first_sign_change_descartes(&ray),
            );
        }
    }
}
