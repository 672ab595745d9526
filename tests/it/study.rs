//! Accuracy and cost studies: observed orders against the nominal ones on every smooth problem,
//! user tableaux, the fit's detection of pre-asymptotic and round-off levels, the problems'
//! exact solutions and reference, work-precision counters and ranking, and the `convergence` /
//! `cost` commands (JSON shapes, bad input, untrustworthy fits).

use crate::common::{run_cli, stderr, stdout};
use serde_json::Value;
use stepwise::error::StudyError;
use stepwise::integrate::{StepParams, Stepper, System};
use stepwise::scheme::{Scheme, by_spec, catalogue, from_toml_str};
use stepwise::study::convergence::{
    Case, ConvergenceStudy, LevelClass, MIN_ASYMPTOTIC, fit_order, smooth_cases,
};
use stepwise::study::cost::{CostMeasure, CostRow, CostStudy, WorkPrecision, rank};
use stepwise::study::problems::{Problem, REFERENCE_TOLERANCE, SMOOTH};

/// The issue: observed orders within ±0.1 of nominal.
const ORDER_TOL: f64 = 0.1;

/// Ralston's RK2 (order 2), as a user would type it.
const RALSTON: &str = r#"
name = "Ralston's RK2"
order = 2
a = [[0, 0], ["2/3", 0]]
b = ["1/4", "3/4"]
"#;

/// Kutta's 3/8 rule (order 4).
const THREE_EIGHTHS: &str = r#"
name = "3/8 rule"
order = 4
a = [[0, 0, 0, 0], ["1/3", 0, 0, 0], ["-1/3", 1, 0, 0], [1, -1, 1, 0]]
b = ["1/8", "3/8", "3/8", "1/8"]
"#;

/// The 2-stage Gauss–Legendre method (order 4, fully implicit: stepped by Newton on both stages
/// at once), `a₁₂ = 1/4 − √3/6`, `a₂₁ = 1/4 + √3/6`.
const GAUSS2: &str = r#"
name = "Gauss-Legendre 2"
order = 4
a = [["1/4", -0.038675134594812866], [0.5386751345948129, "1/4"]]
b = ["1/2", "1/2"]
"#;

/// Check `scheme` shows `order` within ORDER_TOL on every smooth problem; returns the misses.
fn misses(scheme: &Scheme, order: f64, cases: &[Case<Problem>]) -> Vec<String> {
    let study = ConvergenceStudy::default();
    let mut bad = Vec::new();
    for case in cases {
        let c = study.run(scheme, case).unwrap();
        match c.observed_order() {
            Ok(p) if (p - order).abs() <= ORDER_TOL => {}
            other => bad.push(format!(
                "{} on {}: {other:?}, local orders {:?}",
                c.id,
                c.problem,
                c.local_orders()
            )),
        }
        // the ladder: Δt halves, steps double, no level failed or was halved
        for w in c.levels.windows(2) {
            assert_eq!(w[1].steps, 2 * w[0].steps);
            assert!((w[0].dt / w[1].dt - 2.0).abs() < 1e-12);
        }
        for l in &c.levels {
            assert!(l.failure.is_none(), "{}: {:?}", c.id, l.failure);
            assert_eq!(l.stats.halvings, 0);
            assert_eq!(l.stats.steps, l.steps);
            assert!(l.final_error <= l.error);
        }
    }
    bad
}

#[test]
fn observed_orders_match_nominal_for_every_catalogue_scheme_on_every_smooth_problem() {
    let cases = smooth_cases();
    assert_eq!(cases.len(), SMOOTH.len());
    let mut bad = Vec::new();
    // The fifth-order pairs reach round-off after about three levels of the default ladder
    // (one step per frame at the coarsest): fewer than the 4 asymptotic levels a fit needs, so
    // the fit is refused, not wrong. Not covered here (issue 11 report).
    for scheme in catalogue()
        .into_iter()
        .filter(|s| !["dormand-prince", "tsitouras5"].contains(&s.id()))
    {
        let nominal = scheme.nominal_order().unwrap() as f64;
        bad.extend(misses(&scheme, nominal, &cases));
    }
    // the modified Euler family: first order unless α = 1/2
    for (spec, order) in [
        ("modified-euler:alpha=1/2", 2.0),
        ("modified-euler:alpha=0.6", 1.0),
        ("modified-euler:alpha=1", 1.0),
    ] {
        bad.extend(misses(&by_spec(spec).unwrap(), order, &cases));
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn fifth_order_pairs_fit_within_0_1_on_every_smooth_problem_in_double_double() {
    // Issue 11's must-show: observed orders within 0.1 on the study problems, for
    // Dormand–Prince 5(4) and Tsitouras 5(4) too, under the fit's unchanged rules (7 asymptotic
    // levels spanning three halvings of Δt, local orders agreeing to 0.1, nothing at or below
    // the round-off floor 100·ε·√steps·max‖x‖ or 30× the reference's accuracy). The
    // high-order study steps them in double-double, so ε is 2⁻¹⁰⁴.
    use stepwise::study::convergence::{
        AGREEMENT, Arithmetic, HIGH_ORDER_FRAMES_PER_STEP, HIGH_ORDER_LEVELS, REFERENCE_MARGIN,
        ROUNDOFF_FACTOR,
    };
    use stepwise::study::precise;
    let study = ConvergenceStudy::high_order();
    assert_eq!(study.arithmetic, Arithmetic::DoubleDouble);
    assert_eq!(study.min_asymptotic, 7);
    let double = study.with_arithmetic(Arithmetic::Double);
    let mut fitted = Vec::new();
    for scheme in [
        stepwise::scheme::dormand_prince(),
        stepwise::scheme::tsitouras5(),
    ] {
        for case in smooth_cases() {
            let c = study.run(&scheme, &case).unwrap();
            let what = format!("{} on {}", c.id, c.problem);
            assert_eq!(c.arithmetic, Arithmetic::DoubleDouble, "{what}");
            assert_eq!(c.levels.len(), HIGH_ORDER_LEVELS);
            // the ladder: from 5/16 of a frame, measured every 5 frames, Δt shrinking by √2
            let frame = case.t_end() / case.frames() as f64;
            assert!((c.levels[0].dt - frame * 5.0 / 16.0).abs() < 1e-12 * frame);
            for w in c.levels.windows(2) {
                let r = w[0].dt / w[1].dt;
                assert!(r > 1.35 && r < 1.48, "{r}");
            }
            let intervals = (case.frames() as u64 / HIGH_ORDER_FRAMES_PER_STEP) as f64;
            let scale = case
                .solution()
                .iter()
                .flatten()
                .chain(case.initial_state())
                .fold(1.0f64, |m, v| m.max(v.abs()));
            let tolerance = case.precise_solution().unwrap().1;
            for l in &c.levels {
                assert_eq!(l.stats.steps, l.steps);
                // first same as last: 7 stages, 6 evaluations per step after the first
                assert_eq!(l.stats.v_evaluations, 6 * l.steps + 1, "{what}");
                assert!((l.steps as f64 * l.dt - intervals * 5.0 * frame).abs() < 1e-9);
                // the floor is the study's rule with double-double's ε
                let floor = (ROUNDOFF_FACTOR * precise::EPSILON * (l.steps as f64).sqrt() * scale)
                    .max(REFERENCE_MARGIN * tolerance);
                assert_eq!(l.floor, floor, "{what}");
                assert!(l.error.is_finite() && l.failure.is_none(), "{what}");
            }
            let fit = c.fit.as_ref().unwrap_or_else(|e| panic!("{what}: {e}"));
            assert!((fit.order - 5.0).abs() <= ORDER_TOL, "{what}: {fit:?}");
            // the asymptotic run: ≥ 7 levels, local orders within 0.1, errors above the floor
            assert!(fit.last - fit.first + 1 >= 7, "{what}: {fit:?}");
            let q = &c.local_orders()[fit.first..fit.last];
            let (lo, hi) = q
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
            assert!(hi - lo <= AGREEMENT, "{what}: {q:?}");
            for l in &c.levels[fit.first..=fit.last] {
                assert_eq!(l.class, LevelClass::Asymptotic);
                assert!(l.error > l.floor, "{what}");
            }
            // the double-double stepper against the double-precision Stepper on the same
            // ladder: the same steps, and the same errors wherever the double run is above its
            // own (double) floor
            let d = double.run(&scheme, &case).unwrap();
            assert_eq!(d.arithmetic, Arithmetic::Double);
            let mut compared = 0;
            for (a, b) in c.levels.iter().zip(&d.levels) {
                assert_eq!(a.stats.steps, b.stats.steps, "{what}");
                if b.error > b.floor {
                    assert!(
                        (a.error - b.error).abs() <= 0.05 * a.error,
                        "{what}: {} vs {}",
                        a.error,
                        b.error
                    );
                    compared += 1;
                }
            }
            // (decay has the fewest: Tsitouras's coarsest level alone is above 100·ε·√steps
            // there; the exact decay ladder in
            // `fifth_order_regime_on_decay_lies_below_double_precision_round_off` checks every
            // level of the double-double stepper)
            assert!(compared >= 1, "{what}: {compared}");
            fitted.push(what);
        }
    }
    assert_eq!(fitted.len(), 12);
}

#[test]
fn van_der_pol_reference_in_double_double_is_accurate_to_its_tolerance() {
    // The double-double reference (RK4 at 2⁻¹², 2⁻¹³, 2⁻¹⁴ extrapolated twice) against the
    // same extrapolation from 2⁻¹³, whose error is 64× smaller: their difference bounds the
    // reference's error. And the double-precision reference agrees within its own tolerance.
    use stepwise::study::precise::{
        PreciseProblem, REFERENCE_STEPS_PER_UNIT, REFERENCE_TOLERANCE as DD_TOLERANCE,
    };
    let case = Case::by_spec("van-der-pol:mu=1").unwrap();
    let (reference, tol) = case.precise_solution().unwrap().clone();
    assert_eq!(tol, DD_TOLERANCE);
    let problem = PreciseProblem::of(&Problem::by_name("van-der-pol:mu=1").unwrap());
    let times = case.precise_frame_times();
    let finer = problem
        .richardson_reference(&times, 2.0 * REFERENCE_STEPS_PER_UNIT)
        .unwrap();
    let mut worst = 0.0f64;
    for (((r, f), x), t) in reference
        .iter()
        .zip(&finer)
        .zip(case.solution())
        .zip(&times)
    {
        for ((a, b), c) in r.iter().zip(f).zip(x) {
            worst = worst.max((*a - *b).abs().to_f64());
            assert!(
                (a.to_f64() - c).abs() <= REFERENCE_TOLERANCE,
                "t = {}: {a:?} vs {c}",
                t.to_f64()
            );
        }
    }
    assert!(worst <= DD_TOLERANCE, "{worst:e}");
    // and it is not trivially so: the reference moves the solution by more than round-off
    assert!(reference[9][0].to_f64().abs() > 0.1);
}

/// Fixed-point reals `v · 2^FIX` in big integers: the exact-arithmetic check below.
const FIX: u32 = 320;

fn fix_mul(a: &num_bigint::BigInt, b: &num_bigint::BigInt) -> num_bigint::BigInt {
    (a * b) >> FIX
}

/// A double as a fixed-point number (exact down to 2^−FIX).
fn fix_of(v: f64) -> num_bigint::BigInt {
    use num_traits::Float;
    let (mantissa, exponent, sign) = Float::integer_decode(v);
    let m = num_bigint::BigInt::from(mantissa) * i64::from(sign);
    let shift = i32::from(exponent) + FIX as i32;
    if shift >= 0 {
        m << shift as u32
    } else {
        m >> (-shift) as u32
    }
}

fn fix_to_f64(v: &num_bigint::BigInt) -> f64 {
    use num_traits::ToPrimitive;
    v.to_f64().unwrap() * (-f64::from(FIX)).exp2()
}

/// `e^{−1/n}` in fixed point (Taylor series, 2^−FIX accurate).
fn fix_exp_neg_inv(n: u64) -> num_bigint::BigInt {
    let one = num_bigint::BigInt::from(1) << FIX;
    let (mut term, mut sum) = (one.clone(), one);
    for k in 1..120u64 {
        term = -term / (k * n);
        sum += &term;
    }
    sum
}

#[test]
fn fifth_order_regime_on_decay_lies_below_double_precision_round_off() {
    // Why the fifth-order pairs are refused on decay: the same high-order ladder computed in
    // exact arithmetic (x_{n+1} = R(−Δt) x_n, R the pair's stability polynomial, in 320-bit
    // fixed point) has local orders that settle on 5 only where the error is below the
    // study's double-precision round-off floor. With that floor the fit is refused on the exact
    // errors too (so it is the range, not noise); without it the same fit gives 5 ± 0.1.
    use stepwise::analysis::StabilityFunction;
    use stepwise::study::convergence::{Arithmetic, HIGH_ORDER_FRAMES_PER_STEP, ROUNDOFF_FACTOR};
    // the high-order ladder of session 5, in doubles: from 4 steps per interval, 18 levels
    let study = ConvergenceStudy::high_order()
        .with_arithmetic(Arithmetic::Double)
        .with_steps_per_frame(4)
        .with_levels(18);
    let case = Case::by_spec("decay").unwrap();
    // measured every 5 frames of 1/10: at t = 1/2 and t = 1
    let per = HIGH_ORDER_FRAMES_PER_STEP as f64 / case.frames() as f64 * case.t_end();
    assert_eq!(per, 0.5);
    let (e_half, e_one) = (fix_exp_neg_inv(2), fix_exp_neg_inv(1));
    for scheme in [
        stepwise::scheme::dormand_prince(),
        stepwise::scheme::tsitouras5(),
    ] {
        let r = StabilityFunction::from_tableau(scheme.tableau());
        assert_eq!(r.denominator().coeffs(), &[1.0]);
        // p_k = 1/k! for k ≤ 5 (the order conditions; a tableau given in doubles meets them
        // only to ~1e-16, an error of ~1e-16 at every Δt that would end the exact ladder), the
        // rest (the error terms) as computed from the tableau
        let mut factorial = 1u64;
        let p: Vec<_> = (r.numerator().coeffs().iter().enumerate())
            .map(|(k, &c)| {
                factorial *= (k as u64).max(1);
                if k <= 5 {
                    assert!(
                        (c * factorial as f64 - 1.0).abs() < 1e-14,
                        "{}: p{k} = {c}",
                        scheme.id()
                    );
                    (num_bigint::BigInt::from(1) << FIX) / factorial
                } else {
                    fix_of(c)
                }
            })
            .collect();
        let (mut dts, mut errors, mut floors) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..study.levels {
            let m = study.steps_per_frame_at(k);
            // z = −Δt = −1/(2m); one step multiplies by R(z)
            let z = -(num_bigint::BigInt::from(1) << FIX) / (2 * m);
            let step = p
                .iter()
                .rev()
                .fold(num_bigint::BigInt::from(0), |acc, c| fix_mul(&acc, &z) + c);
            let (mut x, mut base, mut n) = (num_bigint::BigInt::from(1) << FIX, step, m);
            while n > 0 {
                if n & 1 == 1 {
                    x = fix_mul(&x, &base);
                }
                base = fix_mul(&base, &base);
                n >>= 1;
            }
            let x_one = fix_mul(&x, &x);
            let err = fix_to_f64(&(&x - &e_half))
                .abs()
                .max(fix_to_f64(&(&x_one - &e_one)).abs());
            dts.push(0.5 / m as f64);
            errors.push(err);
            floors.push(ROUNDOFF_FACTOR * f64::EPSILON * ((2 * m) as f64).sqrt());
        }
        let (_, with_floor) = fit_order(&dts, &errors, &floors, study.min_asymptotic);
        assert!(with_floor.is_err(), "{}: {with_floor:?}", scheme.id());
        let (_, exact) = fit_order(
            &dts,
            &errors,
            &vec![0.0; errors.len()],
            study.min_asymptotic,
        );
        let fit = exact.unwrap_or_else(|e| panic!("{}: {e}", scheme.id()));
        assert!(
            (fit.order - 5.0).abs() <= ORDER_TOL,
            "{}: {fit:?}",
            scheme.id()
        );
        // the fit needs levels below the floor: the regime double precision cannot see
        assert!(
            errors[fit.last] < floors[fit.last],
            "{}: {fit:?}",
            scheme.id()
        );
        // the double-precision study: refused, and above its floor it agrees with the exact
        // computation (round-off ends the ladder, not a defect of the stepper)
        let c = study.run(&scheme, &case).unwrap();
        assert!(c.observed_order().is_err(), "{}", scheme.id());
        // and says why: its local orders are still falling when it reaches round-off
        let (from, to) = c.drifting_at_round_off().unwrap();
        assert!(from > to && to > 5.0, "{}: {from} → {to}", scheme.id());
        for (l, e) in c.levels.iter().zip(&errors) {
            if l.class != LevelClass::RoundOff {
                assert!(
                    (l.error - e).abs() <= 0.05 * e,
                    "{}: {} vs {e}",
                    scheme.id(),
                    l.error
                );
            }
        }
        // the same ladder in double-double: every level agrees with the exact computation
        // (to 10⁻⁶ relative, down to errors of 10⁻²⁰), and the fit is trustworthy and 5 ± 0.1
        let dd = study
            .with_arithmetic(Arithmetic::DoubleDouble)
            .run(&scheme, &case)
            .unwrap();
        assert_eq!(dd.arithmetic, Arithmetic::DoubleDouble);
        for (l, e) in dd.levels.iter().zip(&errors) {
            assert!(
                (l.error - e).abs() <= 1e-6 * e,
                "{}: {} vs {e}",
                scheme.id(),
                l.error
            );
        }
        let p = dd.observed_order().unwrap();
        assert!((p - 5.0).abs() <= ORDER_TOL, "{}: {p}", scheme.id());
    }
}

#[test]
fn user_tableaux_are_measured_at_their_order() {
    let cases = smooth_cases();
    let ralston = from_toml_str(RALSTON, "ralston").unwrap();
    let r38 = from_toml_str(THREE_EIGHTHS, "three-eighths").unwrap();
    let mut bad = misses(&ralston, 2.0, &cases);
    bad.extend(misses(&r38, 4.0, &cases));
    // Gauss–Legendre keeps quadratic invariants, and the vortex particle's r² is one: there it
    // converges faster than order 4, so the vortex is left out of this check.
    let gauss = from_toml_str(GAUSS2, "gauss2").unwrap();
    let not_vortex: Vec<Case<Problem>> = smooth_cases()
        .into_iter()
        .filter(|c| c.name() != "vortex")
        .collect();
    bad.extend(misses(&gauss, 4.0, &not_vortex));
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn fit_detects_pre_asymptotic_and_round_off_levels() {
    let dts: Vec<f64> = (0..10).map(|k| 0.5 / 2f64.powi(k)).collect();
    // e = 2 Δt³ (1 + 5Δt): pre-asymptotic at the coarse end; round-off below 1e-12
    let errors: Vec<f64> = dts
        .iter()
        .map(|&h| (2.0 * h.powi(3) * (1.0 + 5.0 * h)).max(3e-13))
        .collect();
    let (classes, fit) = fit_order(&dts, &errors, &[1e-12; 10], MIN_ASYMPTOTIC);
    let fit = fit.unwrap();
    assert!((fit.order - 3.0).abs() < 0.1, "{fit:?}");
    assert_eq!(classes[0], LevelClass::PreAsymptotic);
    // 2 (0.5/2⁹)³ ≈ 2e-9 > 1e-12: nothing at round-off here, so the finest level is fitted
    assert_eq!(fit.last, 9);
    // now the same with an accurate floor: levels below 1e-8 are round-off
    let (classes, fit) = fit_order(&dts, &errors, &[1e-8; 10], MIN_ASYMPTOTIC);
    let fit = fit.unwrap();
    assert!(
        classes[fit.last + 1..]
            .iter()
            .all(|c| *c == LevelClass::RoundOff)
    );
    assert!(errors[fit.last] > 1e-8 && errors[fit.last + 1] <= 1e-8);
    // a level that blew up counts as failed, not as data
    let mut blown = errors.clone();
    blown[0] = f64::INFINITY;
    let (classes, fit) = fit_order(&dts, &blown, &[1e-12; 10], MIN_ASYMPTOTIC);
    assert_eq!(classes[0], LevelClass::Failed);
    assert!((fit.unwrap().order - 3.0).abs() < 0.1);
}

#[test]
fn too_few_asymptotic_levels_is_an_error_not_a_number() {
    let dts: Vec<f64> = (0..6).map(|k| 0.1 / 2f64.powi(k)).collect();
    // order 2 on three levels, then a round-off plateau
    let errors = [1e-9, 2.5e-10, 6.25e-11, 5e-14, 6e-14, 4e-14];
    let (classes, fit) = fit_order(&dts, &errors, &[1e-13; 6], 4);
    match fit {
        Err(StudyError::TooFewAsymptoticLevels {
            asymptotic,
            needed,
            levels,
            round_off,
            ..
        }) => {
            assert_eq!((asymptotic, needed, levels, round_off), (3, 4, 6, 3));
        }
        other => panic!("{other:?}"),
    }
    assert!(classes.iter().all(|c| *c != LevelClass::Asymptotic));
    // errors that never converge (the scheme is exact: x' = 1) give no order either
    struct Drift;
    impl System for Drift {
        fn dim(&self) -> usize {
            1
        }
        fn velocity(&self, _t: f64, _x: &[f64], v: &mut [f64]) {
            v[0] = 1.0;
        }
    }
    let case = Case::new("drift", Drift, vec![0.0], 1.0, 10, |t| vec![t]).unwrap();
    let c = ConvergenceStudy::default()
        .run(&stepwise::scheme::rk4(), &case)
        .unwrap();
    let e = c.observed_order().unwrap_err();
    assert!(e.to_string().contains("not trustworthy"), "{e}");
    assert!(c.levels.iter().all(|l| l.class == LevelClass::RoundOff));
    // explicit RK4 on a stiff decay: every level is unstable
    let case = Case::by_spec("stiff-decay").unwrap();
    let c = ConvergenceStudy::default()
        .run(&stepwise::scheme::rk4(), &case)
        .unwrap();
    assert!(matches!(
        c.observed_order(),
        Err(StudyError::TooFewAsymptoticLevels { asymptotic: 0, .. })
    ));
}

#[test]
fn study_settings_are_checked() {
    let case = Case::by_spec("decay").unwrap();
    let rk4 = stepwise::scheme::rk4();
    for levels in [0, 5, 21] {
        let e = ConvergenceStudy::default()
            .with_levels(levels)
            .run(&rk4, &case)
            .unwrap_err();
        assert!(matches!(e, StudyError::BadParameter { name: "levels", .. }));
    }
    assert!(matches!(
        Case::by_spec("robertson").unwrap_err(),
        stepwise::Error::Study(StudyError::NoSolution { .. })
    ));
    assert!(
        Case::by_spec("van-der-pol").is_err(),
        "μ = 1000 has no reference"
    );
    struct Two;
    impl System for Two {
        fn dim(&self) -> usize {
            2
        }
        fn velocity(&self, _t: f64, x: &[f64], v: &mut [f64]) {
            v.copy_from_slice(x);
        }
    }
    assert!(Case::new("bad", Two, vec![1.0], 1.0, 10, |_| vec![1.0, 1.0]).is_err());
    assert!(Case::new("bad", Two, vec![1.0, 1.0], 0.0, 10, |_| vec![1.0, 1.0]).is_err());
}

#[test]
fn new_problems_satisfy_their_equations() {
    // the exact solution's derivative (central differences) equals v, and the analytic
    // Jacobian equals finite differences of v
    for name in ["time-dependent", "logistic", "vortex"] {
        let p = Problem::by_name(name).unwrap();
        let n = p.dim();
        for &t in &[0.3, 1.7, 4.1] {
            let x = p.exact(t).unwrap();
            let h = 1e-5;
            let (xp, xm) = (p.exact(t + h).unwrap(), p.exact(t - h).unwrap());
            let mut v = vec![0.0; n];
            p.velocity(t, &x, &mut v);
            for i in 0..n {
                let d = (xp[i] - xm[i]) / (2.0 * h);
                assert!(
                    (d - v[i]).abs() < 1e-8,
                    "{name} at t = {t}: {d} vs {}",
                    v[i]
                );
            }
            let mut jac = nalgebra::DMatrix::zeros(n, n);
            assert!(p.jacobian(t, &x, &mut jac));
            for j in 0..n {
                let (mut a, mut b) = (x.clone(), x.clone());
                a[j] += h;
                b[j] -= h;
                let (mut va, mut vb) = (vec![0.0; n], vec![0.0; n]);
                p.velocity(t, &a, &mut va);
                p.velocity(t, &b, &mut vb);
                for i in 0..n {
                    let d = (va[i] - vb[i]) / (2.0 * h);
                    assert!((d - jac[(i, j)]).abs() < 1e-8, "{name} J[{i},{j}]");
                }
            }
        }
    }
    // the vortex particle keeps its radius 1/2 and turns at ω = 1/(1 + 1/4) = 4/5: a quarter
    // turn at t = 5π/8
    let p = Problem::by_name("vortex").unwrap();
    let x = p.exact(5.0 * std::f64::consts::PI / 8.0).unwrap();
    assert!(x[0].abs() < 1e-15 && (x[1] - 0.5).abs() < 1e-15, "{x:?}");
}

#[test]
fn van_der_pol_reference_is_tight() {
    // An independent check: RK4 at 2⁻¹⁴ (error ≈ C·2⁻⁵⁶ ≈ 1e-16 C), straight through.
    let p = Problem::by_name("van-der-pol:mu=1").unwrap();
    let times = [2.5, 5.0];
    let reference = p.solution_at(&times).unwrap();
    let mut stepper = Stepper::new(&stepwise::scheme::rk4(), StepParams::default()).unwrap();
    let (mut x, dt) = (p.initial_state(), 1.0 / 16384.0);
    let mut k = 0u64;
    for (target, r) in times.iter().zip(&reference) {
        while (k as f64) * dt < target - 0.5 * dt {
            let mut t = k as f64 * dt;
            stepper.step(&p, &mut t, &mut x, dt).unwrap();
            k += 1;
        }
        for (a, b) in x.iter().zip(r) {
            assert!((a - b).abs() < REFERENCE_TOLERANCE, "{a} vs {b}");
        }
    }
}

#[test]
fn work_precision_counts_and_ranks() {
    let case = Case::by_spec("decay").unwrap();
    let schemes = [
        stepwise::scheme::forward_euler(),
        stepwise::scheme::rk4(),
        stepwise::scheme::backward_euler(),
    ];
    let wp = CostStudy::default().run(&schemes, &case, false).unwrap();
    // explicit: stages × steps exactly (10 frames, 1 step per frame at the coarsest level)
    for r in wp.rows.iter().filter(|r| r.id != "backward-euler") {
        let stages = if r.id == "rk4" { 4 } else { 1 };
        let steps = (1.0 / r.dt).round() as u64;
        assert_eq!(r.v_evaluations, stages * steps, "{} at Δt = {}", r.id, r.dt);
    }
    // implicit on a linear problem: v at the start, one Newton iteration (one v) per step,
    // one Jacobian and two linear solves per step (the correction, and the simplified
    // correction of the monotonicity test that shows convergence)
    for r in wp.rows.iter().filter(|r| r.id == "backward-euler") {
        assert_eq!(r.stats.newton_iterations, r.stats.steps);
        assert_eq!(r.stats.linear_solves, 2 * r.stats.steps);
        assert_eq!(r.v_evaluations, 2 * r.stats.steps);
    }
    // The cheapest for 1e-6: Forward Euler's error ≈ Δt e⁻¹/2·(max over frames) never gets
    // there on the ladder (finest Δt = 0.1/512); RK4 does at its coarsest level
    // (error ≈ Δt⁴/120·t e⁻ᵗ ≈ 3e-7 at Δt = 0.1).
    let ranking = rank(&wp, 1e-6, CostMeasure::Evaluations).unwrap();
    assert_eq!(ranking[0].row.id, "rk4");
    assert_eq!(ranking[0].row.v_evaluations, 40);
    assert!(ranking.iter().all(|c| c.row.id != "forward-euler"));
    // a target no one reaches, and a bad one
    assert!(matches!(
        rank(&wp, 1e-30, CostMeasure::Evaluations),
        Err(StudyError::TargetNotReached { .. })
    ));
    assert!(rank(&wp, -1.0, CostMeasure::Evaluations).is_err());
    assert!(rank(&wp, 1e-6, CostMeasure::Seconds).is_err(), "untimed");
}

#[test]
fn rank_picks_each_schemes_cheapest_row_and_the_ratio() {
    let row = |id: &str, error: f64, v: u64| CostRow {
        id: id.into(),
        name: id.into(),
        dt: 0.1,
        error,
        v_evaluations: v,
        stats: Default::default(),
        timing: None,
    };
    let wp = WorkPrecision {
        problem: "synthetic".into(),
        rows: vec![
            row("a", 1e-3, 10),
            row("a", 1e-5, 40),
            row("a", 1e-7, 160),
            row("b", 1e-4, 30),
            row("b", 1e-6, 60),
            row("c", 1e-2, 5),
        ],
    };
    let r = rank(&wp, 1e-5, CostMeasure::Evaluations).unwrap();
    let got: Vec<(&str, u64, f64)> = r
        .iter()
        .map(|c| (c.row.id.as_str(), c.row.v_evaluations, c.ratio))
        .collect();
    assert_eq!(got, vec![("a", 40, 1.0), ("b", 60, 1.5)]);
}

#[test]
fn timed_cost_study_reports_median_and_spread() {
    let case = Case::by_spec("decay").unwrap();
    let study = CostStudy {
        min_sample_seconds: 1e-4,
        ..CostStudy::default()
    }
    .with_repeats(3);
    let rows = study
        .run_scheme(&stepwise::scheme::heun(), &case, true)
        .unwrap();
    assert_eq!(rows.len(), 10);
    for r in &rows {
        let t = r.timing.unwrap();
        assert_eq!(t.repeats, 3);
        assert!(t.min <= t.median && t.median <= t.max && t.min > 0.0);
    }
}

#[test]
fn figures_show_observed_orders_and_costs() {
    let svg = stepwise::plot::render_figure("convergence.svg").unwrap();
    for s in [
        "Classic RK4",
        "order 4, observed 3.9",
        "slope 1",
        "slope 4",
        "Δt",
    ] {
        assert!(svg.contains(s), "convergence.svg lacks {s}");
    }
    let svg = stepwise::plot::render_figure("work-precision.svg").unwrap();
    for s in ["SDIRK2", "v-evaluations", "max error"] {
        assert!(svg.contains(s), "work-precision.svg lacks {s}");
    }
    assert!(
        !svg.contains("wall time"),
        "the committed figure is untimed"
    );
}

/// The keys appear in `text` in this order (the issue's order; checked on the raw output).
fn printed_in_order(text: &str, keys: &[&str]) -> bool {
    let mut at = 0;
    keys.iter()
        .all(|k| match text[at..].find(&format!("\"{k}\"")) {
            Some(i) => {
                at += i + 1;
                true
            }
            None => false,
        })
}

#[test]
fn convergence_json_has_the_issue_shape() {
    let o = run_cli(&[
        "convergence",
        "--scheme",
        "rk4",
        "--scheme",
        "backward-euler",
        "--problem",
        "logistic",
        "--levels",
        "7",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).is_empty(), "nothing extra with --json");
    let v: Value = serde_json::from_str(&stdout(&o)).expect("stdout is JSON only");
    assert!(printed_in_order(
        &stdout(&o),
        &[
            "id",
            "problem",
            "nominal_order",
            "observed_order",
            "levels",
            "dt",
            "error"
        ]
    ));
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 2);
    for obj in arr {
        let keys: Vec<&str> = obj
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        // (serde_json's map sorts keys; the printed order follows the issue)
        assert_eq!(
            keys,
            ["id", "levels", "nominal_order", "observed_order", "problem"]
        );
        assert_eq!(obj["problem"], "logistic");
        let levels = obj["levels"].as_array().unwrap();
        assert_eq!(levels.len(), 7);
        assert_eq!(levels[0]["dt"].as_f64(), Some(1.0)); // T = 10, 10 frames, 1 step each
        assert!(levels[0]["error"].as_f64().unwrap() > 0.0);
        let p = obj["observed_order"].as_f64().unwrap();
        let nominal = obj["nominal_order"].as_f64().unwrap();
        assert!((p - nominal).abs() <= ORDER_TOL);
    }
}

#[test]
fn cost_json_has_the_issue_shape() {
    for (by, keys) in [
        ("evaluations", &["dt", "error", "id", "v_evaluations"][..]),
        (
            "seconds",
            &["dt", "error", "id", "seconds", "spread", "v_evaluations"][..],
        ),
    ] {
        let o = run_cli(&[
            "cost",
            "--scheme",
            "rk4",
            "--scheme",
            "heun",
            "--problem",
            "decay",
            "--target-error",
            "1e-6",
            "--repeats",
            "1",
            "--by",
            by,
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: Value = serde_json::from_str(&stdout(&o)).expect("stdout is JSON only");
        let printed = stdout(&o);
        assert!(printed_in_order(
            &printed,
            &["rows", "id", "dt", "error", "v_evaluations", "cheapest"]
        ));
        let cheapest = &printed[printed.find("\"cheapest\"").unwrap()..];
        assert!(printed_in_order(
            cheapest,
            &["id", "dt", "error", "v_evaluations"]
        ));
        assert_eq!(v["by"], by);
        // sorted (serde_json's map); the printed order is the issue's: id, dt, error, …
        let rows = v["rows"].as_array().unwrap();
        assert_eq!(rows.len(), 20);
        for r in rows {
            let k: Vec<&str> = r.as_object().unwrap().keys().map(|k| k.as_str()).collect();
            assert_eq!(k, keys);
            if by == "seconds" {
                assert!(r["seconds"].as_f64().unwrap() > 0.0);
                assert_eq!(r["spread"].as_f64(), Some(0.0), "one sample: no spread");
            }
        }
        let c = &v["cheapest"];
        let k: Vec<&str> = c.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        assert_eq!(k, keys);
        if by == "evaluations" {
            assert_eq!(c["id"], "rk4");
            assert_eq!(c["v_evaluations"].as_u64(), Some(40));
            assert!(v.get("within_noise").is_none());
        } else {
            assert!(v["within_noise"].is_boolean());
        }
    }
}

#[test]
fn cost_ranks_by_v_evaluations_by_default_and_is_deterministic() {
    let args = [
        "cost",
        "--scheme",
        "rk4",
        "--scheme",
        "tvd-rk3",
        "--scheme",
        "sdirk2",
        "--target-error",
        "1e-6",
    ];
    let a = run_cli(&args);
    let b = run_cli(&args);
    assert!(a.status.success(), "{}", stderr(&a));
    assert_eq!(stdout(&a), stdout(&b), "the same command, the same table");
    let out = stdout(&a);
    assert!(out.contains("cheapest by v-evaluations is rk4"), "{out}");
    // rk4 at 320 v-evaluations, tvd-rk3 at 480 on the vortex (see the book's ranking)
    assert!(
        out.contains("1.50× cheaper than the runner-up, tvd-rk3\n"),
        "{out}"
    );
    assert!(
        !out.contains("seconds") || out.contains("--by seconds"),
        "{out}"
    );
    assert!(
        !out.contains("µs") && !out.contains(" ms"),
        "no wall time: {out}"
    );
}

#[test]
fn cost_by_seconds_reports_the_spread_and_the_noise() {
    let o = run_cli(&[
        "cost",
        "--scheme",
        "rk4",
        "--scheme",
        "tvd-rk3",
        "--problem",
        "decay",
        "--levels",
        "6",
        "--repeats",
        "3",
        "--by",
        "seconds",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("median of 3 samples") && out.contains("spread"),
        "{out}"
    );
    assert!(out.contains("cheapest by median wall time"), "{out}");
    // either verdict is possible on a busy machine; one of them is always said
    let within = out.contains("within the noise: the samples overlap");
    let beyond = out.contains("beyond the noise");
    assert!(within != beyond, "{out}");
}

#[test]
fn timings_within_the_noise_are_told_apart_from_real_differences() {
    use stepwise::integrate::Stats;
    use stepwise::study::cost::{Choice, CostRow, Timing};
    let choice = |timing: Option<Timing>| Choice {
        row: CostRow {
            id: "x".into(),
            name: "x".into(),
            dt: 0.1,
            error: 1e-7,
            v_evaluations: 10,
            stats: Stats::default(),
            timing,
        },
        cost: 1.0,
        ratio: 1.0,
    };
    let t = |min: f64, max: f64| Timing {
        median: 0.5 * (min + max),
        min,
        max,
        repeats: 5,
        runs_per_sample: 1,
    };
    let fast = choice(Some(t(1.0, 1.2)));
    assert!(choice(Some(t(1.1, 3.0))).within_noise_of(&fast));
    assert!(!choice(Some(t(1.3, 1.4))).within_noise_of(&fast));
    // v-evaluations are exact: never within the noise
    assert!(!choice(None).within_noise_of(&choice(None)));
}

#[test]
fn untrustworthy_fit_exits_1_with_a_reason() {
    let o = run_cli(&["convergence", "--scheme", "rk4", "--problem", "stiff-decay"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("not trustworthy") && err.contains("rk4 on stiff-decay"),
        "{err}"
    );
    assert!(!err.contains("  "), "one line, no runs of spaces: {err}");
    assert!(
        !err.contains("round-off:"),
        "unstable levels are not a drift: {err}"
    );
    assert!(
        stdout(&o).is_empty(),
        "a command that fails prints nothing on stdout (issue 14)"
    );
    // a fifth-order pair that in doubles was still converging at round-off (the reason said
    // so: `Convergence::drifting_at_round_off`) fits in double-double, and says in which
    let o = run_cli(&[
        "convergence",
        "--scheme",
        "tsitouras5",
        "--problem",
        "vortex",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    let head = out.lines().next().unwrap();
    assert!(
        head.starts_with("tsitouras5 on vortex: nominal order 5, observed 5.0")
            && head.ends_with(", in double-double arithmetic"),
        "{head}"
    );
    let o = run_cli(&[
        "convergence",
        "--scheme",
        "dormand-prince",
        "--problem",
        "decay",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v[0]["arithmetic"], "double-double");
    assert_eq!(v[0]["levels"].as_array().unwrap().len(), 20);
    assert!((v[0]["observed_order"].as_f64().unwrap() - 5.0).abs() <= ORDER_TOL);
    // JSON output fails the same way: no wrong order, nothing on stdout
    let o = run_cli(&[
        "convergence",
        "--scheme",
        "rk4",
        "--problem",
        "stiff-decay",
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stdout(&o).is_empty(), "no JSON from a failed command");
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
    // a target no scheme reaches
    let o = run_cli(&[
        "cost",
        "--scheme",
        "forward-euler",
        "--problem",
        "decay",
        "--target-error",
        "1e-12",
        "--repeats",
        "1",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("no scheme reaches the target error"));
}

#[test]
fn bad_study_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.toml");
    let missing = missing.to_str().unwrap();
    for (args, needle) in [
        (vec!["convergence", "--levels", "3"], "levels = 3"),
        (vec!["convergence", "--levels", "21"], "levels = 21"),
        (vec!["convergence", "--levels", "x"], "invalid value"),
        (
            vec!["convergence", "--problem", "lorenz"],
            "unknown problem `lorenz`",
        ),
        (
            vec!["convergence", "--problem", "robertson"],
            "no exact or reference",
        ),
        (
            vec!["convergence", "--problem", "van-der-pol"],
            "no exact or reference",
        ),
        (
            vec!["convergence", "--scheme", "rk5"],
            "unknown scheme `rk5`",
        ),
        (vec!["convergence", "--tableau", missing], "missing.toml"),
        (
            vec!["cost", "--target-error", "-1"],
            "--target-error must be positive",
        ),
        (
            vec!["cost", "--target-error", "0"],
            "--target-error must be positive",
        ),
        (
            vec!["cost", "--repeats", "0"],
            "--repeats must be 1 to 1000",
        ),
        (
            vec!["cost", "--problem", "robertson"],
            "no exact or reference",
        ),
        (vec!["cost", "--by", "money"], "invalid value"),
        (vec!["cost", "--levels", "2"], "levels = 2"),
    ] {
        let o = run_cli(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(stdout(&o).is_empty(), "{args:?}");
    }
}

#[test]
fn convergence_writes_a_figure_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("conv.svg");
    let o = run_cli(&[
        "convergence",
        "--scheme",
        "heun",
        "--problem",
        "decay",
        "--problem",
        "vortex",
        "-o",
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.contains("Convergence on decay") && svg.contains("Convergence on vortex"));
    assert!(svg.contains("order 2, observed 2.0"));
}

#[test]
fn convergence_measures_a_tableau_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ralston.toml");
    std::fs::write(&path, RALSTON).unwrap();
    let o = run_cli(&[
        "convergence",
        "--tableau",
        path.to_str().unwrap(),
        "--problem",
        "time-dependent",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v[0]["id"], "ralston");
    assert_eq!(v[0]["nominal_order"].as_u64(), Some(2));
    assert!((v[0]["observed_order"].as_f64().unwrap() - 2.0).abs() <= ORDER_TOL);
}

proptest::proptest! {
    /// On an exact power law `e = C Δtᵖ` every level is asymptotic and the fit returns p and C
    /// to round-off, whatever the coarsest Δt and the constant.
    #[test]
    fn fit_recovers_an_exact_power_law(
        p in 0.6f64..6.0,
        log_c in -3.0f64..3.0,
        log_h0 in -2.0f64..0.5,
    ) {
        let c = 10f64.powf(log_c);
        let dts: Vec<f64> = (0..8).map(|k| 10f64.powf(log_h0) / 2f64.powi(k)).collect();
        let errors: Vec<f64> = dts.iter().map(|h| c * h.powf(p)).collect();
        let floor = errors.iter().copied().fold(f64::INFINITY, f64::min) * 0.5;
        let (classes, fit) = fit_order(&dts, &errors, &[floor; 8], MIN_ASYMPTOTIC);
        let fit = fit.unwrap();
        proptest::prop_assert!((fit.order - p).abs() < 1e-9);
        proptest::prop_assert!((fit.constant / c - 1.0).abs() < 1e-8);
        proptest::prop_assert!(classes.iter().all(|k| *k == LevelClass::Asymptotic));
    }

    /// Adding a round-off floor below which errors stop decreasing never changes the order by
    /// more than the agreement tolerance: those levels are detected, not fitted.
    #[test]
    fn fit_ignores_a_round_off_plateau(p in 1.0f64..5.0, plateau in -13.0f64..-9.0) {
        let dts: Vec<f64> = (0..12).map(|k| 0.5 / 2f64.powi(k)).collect();
        let errors: Vec<f64> = dts.iter().map(|h| (h.powf(p)).max(10f64.powf(plateau))).collect();
        let floors = vec![10f64.powf(plateau) * 1.01; 12];
        let (_, fit) = fit_order(&dts, &errors, &floors, MIN_ASYMPTOTIC);
        match fit {
            Ok(f) => proptest::prop_assert!((f.order - p).abs() < 1e-9),
            Err(StudyError::TooFewAsymptoticLevels { round_off, .. }) => {
                proptest::prop_assert!(round_off > 0)
            }
            Err(e) => proptest::prop_assert!(false, "{e}"),
        }
    }
}

#[test]
fn fsal_pairs_reuse_their_last_slope_on_every_step_of_a_double_precision_ladder() {
    // Issue 11: a first-same-as-last pair wastes no v-evaluation. Every step of a ladder level
    // runs from one index time to the next, so it ends where the next one starts, to the bit,
    // and the pair's last slope is the next step's first: s − 1 evaluations per step, plus the
    // very first. (With t + Δt for the end, some steps missed the next index time by an ulp and
    // evaluated their first stage again: Dormand–Prince on decay, 288 evaluations for 46 steps
    // instead of 277; Bogacki–Shampine on vortex at 320 steps, 1013 instead of 961.) The cost
    // study counts the same runs.
    use stepwise::study::convergence::Arithmetic;
    let high = ConvergenceStudy::high_order().with_arithmetic(Arithmetic::Double);
    for scheme in [
        stepwise::scheme::dormand_prince(),
        stepwise::scheme::tsitouras5(),
        stepwise::scheme::bogacki_shampine(),
    ] {
        assert!(scheme.tableau().is_fsal());
        let s = scheme.tableau().stages() as u64;
        for (study, problem) in [
            (&high, "decay"),
            (&high, "vortex"),
            (&ConvergenceStudy::default(), "vortex"),
            (&ConvergenceStudy::default(), "time-dependent"),
            (&ConvergenceStudy::default(), "logistic"),
        ] {
            let case = Case::by_spec(problem).unwrap();
            let c = study.run(&scheme, &case).unwrap();
            assert_eq!(c.arithmetic, Arithmetic::Double);
            for l in &c.levels {
                assert!(l.failure.is_none(), "{}", scheme.id());
                assert_eq!(l.stats.steps, l.steps);
                assert_eq!(
                    l.stats.v_evaluations,
                    (s - 1) * l.steps + 1,
                    "{} on {problem} at Δt = {}",
                    scheme.id(),
                    l.dt
                );
            }
        }
    }
}
