//! Embedded pairs and the error-based Δt (issue 11, items 1 and 2): the pairs' orders from the
//! order conditions, FSAL counted, the controller against SciPy's RK45, stiff Van der Pol, frame
//! landing to the bit, the step cap.

use crate::common::{run_cli, stderr, stdout};
use proptest::prelude::*;
use stepwise::analysis::{analyze, analyze_embedded, order_report};
use stepwise::error::StepError;
use stepwise::integrate::{DtPolicy, StepParams, Stepper};
use stepwise::scheme::{self, Scheme};
use stepwise::study::problems::Problem;

/// The pairs with their published orders p(p̂), FSAL, and whether the tableau is exact.
fn pairs() -> Vec<(Scheme, u32, u32, bool, bool)> {
    vec![
        (scheme::heun_euler(), 2, 1, false, true),
        (scheme::bogacki_shampine(), 3, 2, true, true),
        (scheme::dormand_prince(), 5, 4, true, true),
        // published as decimals: decided in floating point
        (scheme::tsitouras5(), 5, 4, true, false),
        (scheme::tr_bdf2(), 2, 3, false, true),
    ]
}

#[test]
fn pair_orders_from_the_order_conditions_equal_the_published_ones() {
    for (s, p, p_hat, fsal, exact) in pairs() {
        let t = s.tableau();
        let main = order_report(t);
        let emb = order_report(&t.embedded().unwrap());
        assert_eq!((main.order, emb.order), (p, p_hat), "{}", s.id());
        assert_eq!((main.exact, emb.exact), (exact, exact), "{}", s.id());
        assert_eq!(t.is_fsal(), fsal, "{}", s.id());
        assert_eq!(t.embedded_order(), Some(p_hat), "{}", s.id());
        let a = analyze(&s, &[], 0.9).unwrap();
        assert!(a.warnings.is_empty(), "{}: {:?}", s.id(), a.warnings);
        let e = a.embedded.unwrap();
        assert_eq!(
            (e.order, e.nominal_order, e.estimate_order, e.fsal),
            (p_hat, Some(p_hat), p.min(p_hat), fsal)
        );
        let stages = s.stages();
        assert_eq!(
            a.evaluations_per_step,
            if fsal { stages - 1 } else { stages }
        );
    }
    // TR-BDF2 is L-stable; its embedded method is not what propagates, and is analysed alone
    let a = analyze_embedded(&scheme::tr_bdf2(), &[], 0.9).unwrap();
    assert!(a.a_stable && a.l_stable);
    let inner = a.embedded.unwrap().analysis.unwrap();
    assert_eq!(inner.id, "tr-bdf2/embedded");
    assert_eq!(inner.order, 3);
    // a pair without b̂ has no embedded part
    assert!(
        analyze(&scheme::rk4(), &[], 0.9)
            .unwrap()
            .embedded
            .is_none()
    );
}

#[test]
fn a_wrong_declared_embedded_order_is_diagnosed() {
    let s = scheme::from_toml_str(
        "a = [[0, 0], [1, 0]]\nb = [0.5, 0.5]\nb_hat = [1, 0]\nembedded_order = 2\n",
        "bad-pair",
    )
    .unwrap();
    let a = analyze(&s, &[], 0.9).unwrap();
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("declared embedded order 2") && w.contains("give 1")),
        "{:?}",
        a.warnings
    );
}

#[test]
fn fsal_pairs_cost_one_evaluation_fewer_per_step_than_stages() {
    let p = Problem::by_name("van-der-pol:mu=1").unwrap();
    for (s, _, _, fsal, _) in pairs().into_iter().filter(|x| x.0.is_explicit()) {
        let mut st = Stepper::new(&s, StepParams::default()).unwrap();
        let (mut t, mut x) = (0.0, p.initial_state());
        let n = 40u64;
        for _ in 0..n {
            st.step(&p, &mut t, &mut x, 0.01).unwrap();
        }
        let stages = s.stages() as u64;
        let want = if fsal {
            1 + (stages - 1) * n
        } else {
            stages * n
        };
        assert_eq!(st.stats().v_evaluations, want, "{}", s.id());
        // the same steps, FSAL or not, give the same state as a fresh stepper per step would
        let mut fresh_x = p.initial_state();
        let mut ft = 0.0;
        for _ in 0..n {
            let mut one = Stepper::new(&s, StepParams::default()).unwrap();
            one.step(&p, &mut ft, &mut fresh_x, 0.01).unwrap();
        }
        assert_eq!(
            x,
            fresh_x,
            "{}: the reused slope is v at the new state",
            s.id()
        );
        // a state changed from outside is noticed: the slope is evaluated again
        let before = st.stats().v_evaluations;
        x[0] += 1e-3;
        st.step(&p, &mut t, &mut x, 0.01).unwrap();
        assert_eq!(st.stats().v_evaluations - before, stages, "{}", s.id());
    }
}

/// The SciPy fixture (tests/fixtures/make_scipy_counts.py).
fn scipy() -> serde_json::Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/scipy_counts.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// One adaptive run of `s` on `problem` to `t_end` (one frame): the final state and the counts.
fn adaptive_run(
    s: &Scheme,
    problem: &str,
    t_end: f64,
    rtol: f64,
    atol: f64,
) -> (Vec<f64>, stepwise::integrate::Stats) {
    let p = Problem::by_name(problem).unwrap();
    let mut st = Stepper::new(s, StepParams::default()).unwrap();
    let mut x = p.initial_state();
    st.run_frames(
        &p,
        0.0,
        &mut x,
        t_end,
        1,
        DtPolicy::Adaptive { rtol, atol },
        |_, _, _| {},
    )
    .unwrap();
    (x, *st.stats())
}

#[test]
fn dormand_prince_on_van_der_pol_matches_scipy_rk45_counts_and_tolerance() {
    let f = &scipy()["mu1"];
    let (rtol, atol) = (f["rtol"].as_f64().unwrap(), f["atol"].as_f64().unwrap());
    let (x, stats) = adaptive_run(
        &scheme::dormand_prince(),
        "van-der-pol:mu=1",
        20.0,
        rtol,
        atol,
    );
    let rk45 = &f["rk45"];
    let theirs = rk45["accepted"].as_u64().unwrap() + rk45["rejected"].as_u64().unwrap();
    let ours = stats.steps + stats.rejected_steps;
    let ratio = ours as f64 / theirs as f64;
    assert!(
        (1.0 / 1.5..=1.5).contains(&ratio),
        "ours {} + {} = {ours}, SciPy {theirs}: ratio {ratio}",
        stats.steps,
        stats.rejected_steps
    );
    // FSAL: 6 v-evaluations per attempt, 1 for the first slope, 2 for the starting step
    assert_eq!(stats.v_evaluations, 3 + 6 * ours, "{stats:?}");
    // Tolerance-proportional expectation: the global error at t = 20 is of the size of the
    // tolerance the controller keeps per step, E = rtol·‖x(20)‖∞ + atol. Within 10× of it
    // (either way).
    let reference = floats(&f["reference"]);
    let err = x
        .iter()
        .zip(&reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let size = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let expected = rtol * size + atol;
    assert!(
        err <= 10.0 * expected && err >= expected / 10.0,
        "error {err:e} vs expectation {expected:e}"
    );
    // and SciPy's own error is of the same size
    let theirs_err = floats(&rk45["x_end"])
        .iter()
        .zip(&reference)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        err <= 10.0 * theirs_err && theirs_err <= 10.0 * err,
        "{err:e} vs SciPy {theirs_err:e}"
    );
}

#[test]
fn the_error_shrinks_in_proportion_to_the_tolerance() {
    // 100× tighter tolerances: 100× smaller error at t = 20, within a factor 10
    let f = &scipy()["mu1"];
    let reference = floats(&f["reference"]);
    let err = |rtol: f64| {
        let (x, _) = adaptive_run(
            &scheme::dormand_prince(),
            "van-der-pol:mu=1",
            20.0,
            rtol,
            rtol * 1e-3,
        );
        x.iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let (coarse, fine) = (err(1e-5), err(1e-7));
    let ratio = coarse / fine;
    assert!(
        (10.0..=1000.0).contains(&ratio),
        "{coarse:e} / {fine:e} = {ratio}"
    );
}

#[test]
fn tr_bdf2_beats_rk45_on_stiff_van_der_pol() {
    let f = &scipy()["mu1000"];
    let (rtol, atol) = (f["rtol"].as_f64().unwrap(), f["atol"].as_f64().unwrap());
    let reference = floats(&f["reference"]);
    let dist = |x: &[f64]| {
        x.iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    let (xi, implicit) = adaptive_run(&scheme::tr_bdf2(), "van-der-pol", 3.0, rtol, atol);
    let (xe, explicit) = adaptive_run(&scheme::dormand_prince(), "van-der-pol", 3.0, rtol, atol);
    eprintln!("tr-bdf2: {implicit:?}\ndormand-prince: {explicit:?}");
    assert!(
        3 * implicit.v_evaluations <= explicit.v_evaluations,
        "tr-bdf2 {} v-evaluations ({} Jacobians) vs dormand-prince {}",
        implicit.v_evaluations,
        implicit.jacobian_evaluations,
        explicit.v_evaluations
    );
    // an analytic Jacobian: none of the v-evaluations is a finite difference
    assert!(implicit.jacobian_evaluations > 0 && explicit.jacobian_evaluations == 0);
    assert!(dist(&xi) <= 1e-3, "tr-bdf2 {xi:?} vs {reference:?}");
    assert!(dist(&xe) <= 1e-3, "dormand-prince {xe:?} vs {reference:?}");
}

#[test]
fn newton_failures_are_rejections_of_the_same_controller() {
    // one Newton iteration per stage is often too few on stiff Van der Pol: the controller
    // halves and carries on, and the run still ends at t = 3
    let p = Problem::by_name("van-der-pol").unwrap();
    let params = StepParams::default().with_max_newton_iters(1);
    let mut st = Stepper::new(&scheme::tr_bdf2(), params).unwrap();
    let mut x = p.initial_state();
    let policy = DtPolicy::Adaptive {
        rtol: 1e-4,
        atol: 1e-7,
    };
    st.run_frames(&p, 0.0, &mut x, 3.0, 1, policy, |_, _, _| {})
        .unwrap();
    let s = st.stats();
    assert!(s.halvings > 0, "{s:?}");
    assert!(s.rejected_steps >= s.halvings, "{s:?}");
}

#[test]
fn the_step_cap_stops_an_adaptive_run_with_a_clear_message() {
    let p = Problem::by_name("van-der-pol").unwrap();
    // RK45 on stiff Van der Pol at a tight tolerance needs far more than 200 attempts
    let params = StepParams::default().with_max_steps(200);
    let mut st = Stepper::new(&scheme::dormand_prince(), params).unwrap();
    let mut x = p.initial_state();
    let policy = DtPolicy::Adaptive {
        rtol: 1e-6,
        atol: 1e-9,
    };
    let e = st
        .run_frames(&p, 0.0, &mut x, 0.1, 30, policy, |_, _, _| {})
        .unwrap_err();
    assert!(
        matches!(
            e,
            StepError::StepCapReached {
                attempts: 200,
                limit: 200,
                ..
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("step cap of 2e2 attempts") && msg.contains("before t = 3"),
        "{msg}"
    );
    assert_eq!(st.stats().steps + st.stats().rejected_steps, 200);
    // a cap that is not reached does not hurt
    let mut st = Stepper::new(
        &scheme::dormand_prince(),
        StepParams::default().with_max_steps(5000),
    )
    .unwrap();
    let mut x = p.initial_state();
    let policy = DtPolicy::Adaptive {
        rtol: 1e-4,
        atol: 1e-7,
    };
    st.run_frames(&p, 0.0, &mut x, 0.1, 30, policy, |_, _, _| {})
        .unwrap();
}

#[test]
fn a_scheme_without_an_estimate_is_refused_and_bad_tolerances_are_named() {
    let p = Problem::by_name("decay").unwrap();
    let mut st = Stepper::new(&scheme::rk4(), StepParams::default()).unwrap();
    let (mut t, mut x) = (0.0, p.initial_state());
    let policy = DtPolicy::Adaptive {
        rtol: 1e-6,
        atol: 1e-9,
    };
    let e = st
        .advance_to(&p, &mut t, &mut x, 1.0, 1.0, policy)
        .unwrap_err();
    assert!(e.to_string().contains("no embedded weights b_hat"), "{e}");
    for (rtol, atol, name) in [
        (-1.0, 1e-9, "rtol"),
        (1.0, 1e-9, "rtol"),
        (1e-6, 0.0, "atol"),
        (f64::NAN, 1.0, "rtol"),
    ] {
        let e = DtPolicy::Adaptive { rtol, atol }.validate().unwrap_err();
        assert!(e.to_string().contains(&format!("`{name}`")), "{e}");
    }
}

#[test]
fn after_a_frame_the_controller_resumes_from_its_own_proposal() {
    // frames 1e-3 apart, far shorter than the Δt the tolerance allows on decay: every step is
    // clamped to the frame, and the proposal is the controller's, not the clamped step
    let p = Problem::by_name("decay").unwrap();
    let mut st = Stepper::new(&scheme::bogacki_shampine(), StepParams::default()).unwrap();
    let (mut t, mut x) = (0.0, p.initial_state());
    let policy = DtPolicy::Adaptive {
        rtol: 1e-3,
        atol: 1e-6,
    };
    // one long frame first, so the controller has grown its proposal
    st.advance_to(&p, &mut t, &mut x, 1.0, 1.0, policy).unwrap();
    let proposal = st.adaptive_dt().unwrap();
    assert!(proposal > 0.05, "{proposal}");
    for k in 1..=20 {
        let frame = 1.0 + k as f64 * 1e-3;
        let n = st
            .advance_to(&p, &mut t, &mut x, frame, 1e-3, policy)
            .unwrap();
        assert_eq!((n, t.to_bits()), (1, frame.to_bits()));
        assert_eq!(st.adaptive_dt(), Some(proposal), "frame {k}");
    }
    // the state is still accurate
    assert!(
        (x[0] - (-t).exp()).abs() < 1e-4,
        "{} vs {}",
        x[0],
        (-t).exp()
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn every_frame_time_is_hit_to_the_bit(
        fps in 1u32..240,
        frames in 1usize..40,
        rtol_exp in 2.0f64..8.0,
        atol_exp in 4.0f64..10.0,
        pick in 0usize..3,
    ) {
        let (scheme, problem) = [
            (scheme::dormand_prince(), "van-der-pol:mu=1"),
            (scheme::bogacki_shampine(), "rotation"),
            (scheme::tr_bdf2(), "van-der-pol:mu=100"),
        ][pick].clone();
        let p = Problem::by_name(problem).unwrap();
        let frame_dt = 1.0 / f64::from(fps);
        let policy = DtPolicy::Adaptive { rtol: 10f64.powf(-rtol_exp), atol: 10f64.powf(-atol_exp) };
        let mut st = Stepper::new(&scheme, StepParams::default()).unwrap();
        let t0 = 0.25;
        for f in st.frames(&p, t0, p.initial_state(), frame_dt, frames, policy) {
            let f = f.unwrap();
            let want = t0 + f.index as f64 * frame_dt;
            prop_assert_eq!(f.t.to_bits(), want.to_bits());
        }
        // and frame by frame through advance_to
        let mut st = Stepper::new(&scheme, StepParams::default()).unwrap();
        let (mut t, mut x) = (t0, p.initial_state());
        for k in 1..=frames {
            let target = t0 + k as f64 * frame_dt;
            st.advance_to(&p, &mut t, &mut x, target, frame_dt, policy).unwrap();
            prop_assert_eq!(t.to_bits(), target.to_bits());
        }
    }
}

#[test]
fn simulate_runs_adaptive_and_refuses_bad_input() {
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "dormand-prince",
        "--problem",
        "van-der-pol:mu=1",
        "--t-end",
        "20",
        "--frames",
        "4",
        "--dt",
        "adaptive",
        "--rtol",
        "1e-6",
        "--atol",
        "1e-9",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 5);
    assert_eq!(frames[4]["t"].as_f64(), Some(20.0));
    assert!(v["stats"]["rejected_steps"].as_u64().unwrap() > 0);
    assert!(v["dt_reason"].as_str().unwrap().starts_with("error-based"));
    for (args, needle) in [
        (
            vec!["--scheme", "rk4", "--dt", "adaptive"],
            "no embedded weights b_hat",
        ),
        (
            vec![
                "--scheme",
                "dormand-prince",
                "--dt",
                "0.1",
                "--rtol",
                "1e-3",
            ],
            "give --dt adaptive",
        ),
        (
            vec![
                "--scheme",
                "dormand-prince",
                "--dt",
                "adaptive",
                "--rtol",
                "-1",
            ],
            "`rtol`",
        ),
        (
            vec![
                "--scheme",
                "dormand-prince",
                "--dt",
                "adaptive",
                "--atol",
                "0",
            ],
            "`atol`",
        ),
    ] {
        let mut a = vec!["simulate", "--problem", "decay"];
        a.extend(args);
        let o = run_cli(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.contains(needle) && e.trim().lines().count() == 1,
            "{a:?}: {e}"
        );
    }
}
