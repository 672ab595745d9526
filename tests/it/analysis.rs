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
