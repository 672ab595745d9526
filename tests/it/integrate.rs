//! The integrators on real systems: conformance of every scheme with its `R(z)`, the hard
//! cases (each with a variant that must fail), frame landing, stable Δt, block-diagonal solves,
//! bad input, and the `simulate` command.

use crate::common::{assert_rel, run_cli, stderr, stdout};
use nalgebra::DMatrix;
use num_complex::Complex64;
use std::cell::RefCell;
use stepwise::analysis::StabilityFunction;
use stepwise::error::StepError;
use stepwise::integrate::{
    DtPolicy, ImplicitSolve, StepParams, Stepper, System, landing_dt, measured_amplification,
};
use stepwise::scheme::{self, ButcherTableau, Scheme};
use stepwise::study::problems::{Problem, ProblemKind};

/// The issue: the measured amplification reproduces `R(λΔt)` to 1e-12.
const AMPLIFICATION_TOL: f64 = 1e-12;

fn stepper(s: &Scheme) -> Stepper {
    Stepper::new(s, StepParams::default()).unwrap()
}

fn run_steps<S: System>(st: &mut Stepper, sys: &S, x: &mut [f64], dt: f64, n: usize) {
    let mut t = 0.0;
    for _ in 0..n {
        st.step(sys, &mut t, x, dt).unwrap();
    }
}

// ---------------------------------------------------------------- conformance

fn user_dirk() -> Scheme {
    // A 2-stage SDIRK from a TOML file, as a user would load it (Crouzeix's order-3 SDIRK).
    let g = 0.5 + 3f64.sqrt() / 6.0;
    let text = format!("a = [[{g}, 0], [{}, {g}]]\nb = [0.5, 0.5]\n", 1.0 - 2.0 * g);
    scheme::from_toml_str(&text, "crouzeix").unwrap()
}

fn user_ralston() -> Scheme {
    scheme::from_toml_str(
        "a = [[0, 0], [\"2/3\", 0]]\nb = [\"1/4\", \"3/4\"]\n",
        "ralston",
    )
    .unwrap()
}

#[test]
fn every_scheme_measures_its_own_stability_function() {
    let zs = [
        Complex64::new(-0.5, 0.0),
        Complex64::new(-2.0, 1.0),
        Complex64::new(0.0, 0.3),
        Complex64::new(-10.0, 0.0),
        Complex64::new(-0.2, 1.5),
        Complex64::new(0.2, 0.0),
        Complex64::new(-3.0, -4.0),
    ];
    let mut schemes = scheme::catalogue();
    schemes.push(user_dirk());
    schemes.push(user_ralston());
    schemes.push(gauss2());
    for s in &schemes {
        let r = StabilityFunction::from_tableau(s.tableau());
        for &z in &zs {
            let want = r.amplification(z);
            let got = measured_amplification(s, z).unwrap();
            assert!(
                (got - want).norm() <= AMPLIFICATION_TOL * want.norm().max(1.0),
                "{}: R({z}) = {want}, measured {got}",
                s.id()
            );
        }
    }
}

fn gauss2() -> Scheme {
    // 2-stage Gauss–Legendre: A is full, order 4, R(z) is the (2, 2) Padé approximant of e^z.
    let r = 3f64.sqrt() / 6.0;
    Scheme::new(
        "gauss2",
        "Gauss 2",
        "",
        ButcherTableau::new(
            vec![vec![0.25, 0.25 - r], vec![0.25 + r, 0.25]],
            vec![0.5, 0.5],
            None,
        )
        .unwrap(),
    )
}

#[test]
fn fully_implicit_gauss2_is_stepped_by_coupled_newton() {
    let g = gauss2();
    for z in [
        Complex64::new(-1.0, 0.5),
        Complex64::new(0.0, 2.0),
        Complex64::new(-8.0, 0.0),
    ] {
        let pade = (1.0 + z / 2.0 + z * z / 12.0) / (1.0 - z / 2.0 + z * z / 12.0);
        let got = measured_amplification(&g, z).unwrap();
        assert!(
            (got - pade).norm() < AMPLIFICATION_TOL,
            "{z}: {got} vs {pade}"
        );
    }
    // symplectic: the radius of a rotation is kept
    let p = Problem::by_name("rotation").unwrap();
    let mut x = p.initial_state();
    run_steps(&mut stepper(&g), &p, &mut x, 0.1, 10_000);
    assert!((x[0].hypot(x[1]) - 1.0).abs() < 1e-12);
    // fourth order on a nonlinear problem: halving Δt divides the error by about 16
    let q = Problem::by_name("cubic-decay").unwrap();
    let err = |dt: f64| {
        let mut x = vec![10.0];
        let n = (0.01 / dt).round() as usize;
        run_steps(&mut stepper(&g), &q, &mut x, dt, n);
        (x[0] - 10.0 / (1.0f64 + 200.0 * 0.01).sqrt()).abs()
    };
    let ratio = err(0.0005) / err(0.00025);
    assert!(ratio > 12.0 && ratio < 20.0, "{ratio}");
}

#[test]
fn fully_implicit_tableaux_refuse_block_diagonal_systems_with_the_reason() {
    let (sys, mut x) = oscillators(4, true, true);
    let mut st = stepper(&gauss2());
    let e = st.step(&sys, &mut 0.0, &mut x, 0.1).unwrap_err();
    assert!(matches!(e, StepError::Unsupported { .. }));
    assert!(e.to_string().contains("diagonally implicit"), "{e}");
}

#[test]
fn counters_match_stages_times_steps() {
    let p = Problem::by_name("decay").unwrap();
    let mut rk4 = stepper(&scheme::rk4());
    run_steps(&mut rk4, &p, &mut p.initial_state(), 0.1, 40);
    assert_eq!(rk4.stats().v_evaluations, 160);
    assert_eq!(rk4.stats().steps, 40);
    assert_eq!(rk4.stats().jacobian_evaluations, 0);
    // Backward Euler on a linear problem: one Newton iteration per step (v at the guess, one
    // Jacobian, one solve, v at the update, and the simplified correction there — a second
    // solve with the same factorisation — which shows convergence).
    let mut be = stepper(&scheme::backward_euler());
    run_steps(&mut be, &p, &mut p.initial_state(), 0.1, 10);
    let s = be.stats();
    assert_eq!(
        (s.v_evaluations, s.jacobian_evaluations, s.linear_solves),
        (20, 10, 20)
    );
    assert_eq!((s.newton_iterations, s.line_search_backtracks), (10, 0));
}

#[test]
fn tableau_rk4_equals_a_hand_written_rk4_on_a_nonlinear_problem() {
    let p = Problem::by_name("van-der-pol:mu=2").unwrap();
    let (dt, n) = (0.01, 300);
    let mut x = p.initial_state();
    run_steps(&mut stepper(&scheme::rk4()), &p, &mut x, dt, n);
    let mut y = p.initial_state();
    let f = |y: &[f64]| {
        let mut o = vec![0.0; 2];
        p.velocity(0.0, y, &mut o);
        o
    };
    let add = |a: &[f64], s: f64, b: &[f64]| -> Vec<f64> {
        a.iter().zip(b).map(|(a, b)| a + s * b).collect()
    };
    for _ in 0..n {
        let k1 = f(&y);
        let k2 = f(&add(&y, dt / 2.0, &k1));
        let k3 = f(&add(&y, dt / 2.0, &k2));
        let k4 = f(&add(&y, dt, &k3));
        for i in 0..2 {
            y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    for i in 0..2 {
        assert_rel(x[i], y[i], 1e-13);
    }
}

#[test]
fn tvd_rk3_shu_osher_path_matches_its_butcher_form_and_the_lecture() {
    let so = scheme::tvd_rk3();
    assert!(so.shu_osher().is_some());
    let butcher = Scheme::new("tvd-butcher", "TVD-RK3 (Butcher)", "", so.tableau().clone());
    let p = Problem::by_name("van-der-pol:mu=3").unwrap();
    let (dt, n) = (0.01, 400);
    let mut a = p.initial_state();
    let mut st = stepper(&so);
    run_steps(&mut st, &p, &mut a, dt, n);
    assert_eq!(st.stats().v_evaluations, 3 * n as u64);
    let mut b = p.initial_state();
    run_steps(&mut stepper(&butcher), &p, &mut b, dt, n);
    // the lecture's five lines, written out
    let mut c = p.initial_state();
    let f = |y: &[f64]| {
        let mut o = vec![0.0; 2];
        p.velocity(0.0, y, &mut o);
        o
    };
    for _ in 0..n {
        let v0 = f(&c);
        let x1: Vec<f64> = (0..2).map(|i| c[i] + dt * v0[i]).collect();
        let v1 = f(&x1);
        let x2: Vec<f64> = (0..2).map(|i| x1[i] + dt * v1[i]).collect();
        let xh: Vec<f64> = (0..2).map(|i| 0.75 * c[i] + 0.25 * x2[i]).collect();
        let vh = f(&xh);
        let x32: Vec<f64> = (0..2).map(|i| xh[i] + dt * vh[i]).collect();
        c = (0..2).map(|i| c[i] / 3.0 + 2.0 / 3.0 * x32[i]).collect();
    }
    for i in 0..2 {
        // round-off only: a wrong stage would differ by O(Δt³) per step, ~1e-6 here
        assert_rel(a[i], b[i], 1e-11);
        assert_rel(a[i], c[i], 1e-11);
    }
}

// ---------------------------------------------------------------- linear hard cases

#[test]
fn stiff_decay_backward_euler_is_monotone_and_trapezoid_flips_sign() {
    let p = Problem::by_name("stiff-decay").unwrap();
    let mut be = stepper(&scheme::backward_euler());
    let mut tr = stepper(&scheme::trapezoid());
    let (mut t1, mut t2) = (0.0, 0.0);
    let (mut x, mut y) = (p.initial_state(), p.initial_state());
    for n in 1..=8 {
        let prev = x[0];
        be.step(&p, &mut t1, &mut x, 1.0).unwrap();
        tr.step(&p, &mut t2, &mut y, 1.0).unwrap();
        // R(z) = 1/(1 − z) and (1 + z/2)/(1 − z/2) at z = −10⁶; the Newton update
        // Y = x_n + Δx cancels 1 − 10⁻⁶ of x_n, losing ~10⁶ ε ≈ 2·10⁻¹⁰ relative per step
        assert_rel(x[0], (1.0 / (1.0 + 1e6f64)).powi(n), 1e-8);
        assert!(x[0] > 0.0 && x[0] < prev, "monotone decay");
        assert_rel(y[0], ((1.0 - 5e5) / (1.0 + 5e5f64)).powi(n), 1e-10);
        assert!(y[0].abs() <= 1.0, "bounded");
        assert_eq!(y[0] < 0.0, n % 2 == 1, "sign flips every step");
    }
}

#[test]
fn rotation_trapezoid_and_implicit_midpoint_keep_the_radius_over_a_million_steps() {
    let p = Problem::by_name("rotation").unwrap();
    for s in [scheme::trapezoid(), scheme::implicit_midpoint()] {
        let mut x = p.initial_state();
        run_steps(&mut stepper(&s), &p, &mut x, 0.01, 1_000_000);
        let r = x[0].hypot(x[1]);
        assert!((r - 1.0).abs() < 1e-12, "{}: |x| = {r}", s.id());
    }
}

#[test]
fn rotation_forward_euler_grows_and_backward_euler_decays_by_the_predicted_factor() {
    let p = Problem::by_name("rotation").unwrap();
    let (dt, n) = (0.05, 2000);
    for (s, sign) in [
        (scheme::forward_euler(), 1.0),
        (scheme::backward_euler(), -1.0),
    ] {
        let mut x = p.initial_state();
        run_steps(&mut stepper(&s), &p, &mut x, dt, n);
        let r = StabilityFunction::from_tableau(s.tableau())
            .amplification(Complex64::new(0.0, dt))
            .norm();
        // |1 + iΔt| = √(1 + Δt²), |1/(1 − iΔt)| = 1/√(1 + Δt²)
        assert_rel(r, (1.0 + dt * dt).powf(sign * 0.5), 1e-15);
        assert_rel(x[0].hypot(x[1]), r.powi(n as i32), 1e-10);
    }
}

#[test]
fn forward_euler_just_below_and_above_two_over_lambda() {
    let p = Problem::by_name("decay:lambda=-100").unwrap();
    let n = 1000;
    for (dt, grows) in [(0.0199, false), (0.0201, true)] {
        let mut x = p.initial_state();
        run_steps(&mut stepper(&scheme::forward_euler()), &p, &mut x, dt, n);
        assert_rel(x[0], (1.0 - 100.0 * dt).powi(n as i32), 1e-10);
        assert_eq!(x[0].abs() > 1.0, grows, "Δt = {dt}: x = {}", x[0]);
    }
}

// ---------------------------------------------------------------- nonlinear hard cases

/// `dx/dt = −k atan(x)`: Backward Euler's equation `y + Δt k atan(y) = x_n` is the textbook case
/// where plain Newton from `x_n` overshoots and diverges (atan flattens), and the line search
/// (or a smaller Δt) makes it converge.
struct Atan;
impl System for Atan {
    fn dim(&self) -> usize {
        1
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        out[0] = -x[0].atan();
    }
    fn jacobian(&self, _t: f64, x: &[f64], jac: &mut DMatrix<f64>) -> bool {
        jac[(0, 0)] = -1.0 / (1.0 + x[0] * x[0]);
        true
    }
}

/// The root of `y + Δt atan(y) = x` by bisection (independent of Newton).
fn atan_be_root(x: f64, dt: f64) -> f64 {
    let (mut lo, mut hi) = (-x.abs() - 1.0, x.abs() + 1.0);
    for _ in 0..200 {
        let m = 0.5 * (lo + hi);
        if m + dt * m.atan() > x {
            hi = m;
        } else {
            lo = m;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn atan_decay_needs_the_line_search_or_the_halving() {
    let be = scheme::backward_euler();
    let step = |params: StepParams| {
        let mut st = Stepper::new(&be, params).unwrap();
        let (mut t, mut x) = (0.0, vec![10.0]);
        let r = st.step(&Atan, &mut t, &mut x, 100.0);
        (r, x[0], *st.stats())
    };
    let plain = StepParams::default()
        .with_line_search(false)
        .with_max_halvings(0);
    let (r, x, _) = step(plain);
    assert!(matches!(r, Err(StepError::NewtonDiverged { .. })), "{r:?}");
    assert_rel(x, 10.0, 0.0); // last good state kept
    let (r, x, s) = step(plain.with_line_search(true));
    r.unwrap();
    assert_rel(x, atan_be_root(10.0, 100.0), 1e-9);
    assert!(s.line_search_backtracks > 0 && s.rejected_steps == 0);
    // The work: the first iteration backtracks from λ = 1 to λ ≈ 0.03; later, when a full step
    // is refused, the first backtrack goes straight to Deuflhard's a-priori λ instead of the
    // a-posteriori 0.3 that is refused too (before: 24 v-evaluations and 12 backtracks).
    assert!(
        s.v_evaluations <= 12 && s.line_search_backtracks <= 4,
        "{s:?}"
    );
    let (r, x, s) = step(plain.with_max_halvings(10));
    r.unwrap();
    assert!(s.halvings > 0 && s.rejected_steps == s.halvings);
    assert!(x.is_finite() && x > 0.0 && x < 10.0);
}

#[test]
fn cubic_decay_with_a_small_newton_budget_is_rescued_by_halving() {
    // x' = −x³ from 10 with Δt = 100: Newton from x_n decreases the residual at every full step
    // (the line search never backtracks), but needs 12 iterations; with a budget of 8 the step
    // fails, and halving Δt is what makes it succeed.
    let p = Problem::by_name("cubic-decay").unwrap();
    let run = |params: StepParams| {
        let mut st = Stepper::new(&scheme::backward_euler(), params).unwrap();
        let (mut t, mut x) = (0.0, p.initial_state());
        let r = st.step(&p, &mut t, &mut x, 100.0);
        (r, x[0], *st.stats())
    };
    let (r, x, s) = run(StepParams::default());
    r.unwrap();
    assert_eq!(s.line_search_backtracks, 0);
    // the Backward Euler root of y + 100 y³ = 10
    assert_rel(x + 100.0 * x * x * x, 10.0, 1e-10);
    let budget = StepParams::default().with_max_newton_iters(8);
    let (r, x, _) = run(budget.with_max_halvings(0));
    assert!(
        matches!(r, Err(StepError::NewtonDiverged { halvings: 0, .. })),
        "{r:?}"
    );
    assert_rel(x, 10.0, 0.0);
    let (r, x, s) = run(budget);
    r.unwrap();
    assert!(s.halvings > 0, "{s:?}");
    let exact = p.exact(100.0).unwrap()[0];
    assert!(
        x.is_finite() && x > exact && x < 10.0,
        "{x} vs exact {exact}"
    );
}

#[test]
fn van_der_pol_stiff_backward_euler_over_three_periods_needs_the_halving() {
    // μ = 1000: period ≈ 1.61, fast time scale 10⁻³; Δt = 0.01 is ten fast time scales. At the
    // fold |x| → 1 the slow branch ends and the next state lies across the jump, out of Newton's
    // reach from x_n: without halving the step fails there (t ≈ 0.8); with it, the run goes on.
    let p = Problem::by_name("van-der-pol:mu=1000").unwrap();
    let run = |params: StepParams| {
        let mut st = Stepper::new(&scheme::backward_euler(), params).unwrap();
        let (mut t, mut x) = (0.0, p.initial_state());
        let mut crossings = 0;
        while t < 5.0 - 1e-9 {
            let last = x[0];
            if let Err(e) = st.step(&p, &mut t, &mut x, 0.01) {
                return (Err(e), t, x, *st.stats(), crossings);
            }
            assert!(
                x.iter().all(|v| v.is_finite()) && x[0].abs() <= 2.0 + 1e-9,
                "{x:?}"
            );
            if x[0] * last < 0.0 {
                crossings += 1;
            }
        }
        (Ok(()), t, x, *st.stats(), crossings)
    };
    let plain = StepParams::default().with_line_search(false);
    let (r, t, _, _, _) = run(plain.with_max_halvings(0));
    assert!(matches!(r, Err(StepError::NewtonDiverged { .. })), "{r:?}");
    assert!(t > 0.7 && t < 0.9, "fails at the first fold, t = {t}");
    let (r, _, _, s, crossings) = run(plain);
    r.unwrap();
    assert!(s.halvings > 0 && s.rejected_steps == s.halvings);
    // an RK4 reference at Δt = 2·10⁻⁴ crosses zero 5 times by t = 5; Backward Euler's damped
    // jumps land short of |x| = 2, so it crosses more often: stable, but not accurate
    assert!(crossings >= 5, "{crossings}");
}

#[test]
fn van_der_pol_line_search_can_stall_at_a_nonzero_residual_minimum() {
    // A finding, kept as a test: at Δt = 1 plain Newton converges on every step, while the
    // lecture's line search stalls at a local minimum of ‖base + Δt v(Y) − Y‖ and the step fails.
    let p = Problem::by_name("van-der-pol:mu=1000").unwrap();
    let run = |ls: bool| {
        let params = StepParams::default()
            .with_line_search(ls)
            .with_max_halvings(0);
        let mut st = Stepper::new(&scheme::backward_euler(), params).unwrap();
        let mut x = p.initial_state();
        st.run_frames(
            &p,
            0.0,
            &mut x,
            100.0,
            5,
            DtPolicy::Constant(1.0),
            |_, _, _| {},
        )
    };
    run(false).unwrap();
    assert!(run(true).is_err());
}

#[test]
fn robertson_to_1e5_in_ten_steps_converges_within_budget_only_with_the_line_search() {
    // Backward Euler with Δt = 10⁴ from (1, 0, 0): plain Newton needs 24 iterations on the first
    // step; with a budget of 20 it fails, while the line search converges in fewer.
    let p = Problem::by_name("robertson").unwrap();
    let run = |ls: bool| {
        let params = StepParams::default()
            .with_line_search(ls)
            .with_max_newton_iters(20)
            .with_max_halvings(0);
        let mut st = Stepper::new(&scheme::backward_euler(), params).unwrap();
        let (mut t, mut x) = (0.0, p.initial_state());
        for _ in 0..10 {
            st.step(&p, &mut t, &mut x, 1e4)?;
            assert!(x.iter().all(|v| v.is_finite() && *v >= 0.0), "{x:?}");
            assert_rel(x.iter().sum(), 1.0, 1e-9); // every RK method conserves the mass
        }
        Ok::<_, StepError>((x, *st.stats()))
    };
    assert!(matches!(run(false), Err(StepError::NewtonDiverged { .. })));
    let (x, s) = run(true).unwrap();
    assert!(s.line_search_backtracks > 0);
    assert!(x[0] > 0.0 && x[0] < 0.05, "y₁ has mostly decayed: {x:?}");
}

#[test]
fn robertson_to_1e5_stays_physical_and_meets_the_reference_at_40() {
    let p = Problem::by_name("robertson").unwrap();
    let (t_ref, x_ref) = p.reference().unwrap();
    let mut st = stepper(&scheme::sdirk2());
    let mut x = p.initial_state();
    st.run_frames(
        &p,
        0.0,
        &mut x,
        t_ref / 4.0,
        4,
        DtPolicy::Constant(0.01),
        |_, _, x| {
            assert!(x.iter().all(|v| v.is_finite() && *v > -1e-12), "{x:?}");
        },
    )
    .unwrap();
    for i in 0..3 {
        assert_rel(x[i], x_ref[i], 1e-4);
    }
    // then on to t = 10⁵ with Backward Euler frames of growing length
    let mut be = stepper(&scheme::backward_euler());
    let mut t = t_ref;
    for t_frame in [1e2, 1e3, 1e4, 1e5] {
        let len = t_frame - t;
        be.advance_to(
            &p,
            &mut t,
            &mut x,
            t_frame,
            len,
            DtPolicy::FrameFraction(0.01),
        )
        .unwrap();
        assert!(x.iter().all(|v| v.is_finite() && *v >= 0.0), "{x:?}");
        assert_rel(x.iter().sum(), 1.0, 1e-9);
    }
    assert!(
        x[0] < x_ref[0] && x[2] > x_ref[2],
        "y₁ keeps decaying into y₃"
    );
}

#[test]
fn semi_implicit_is_one_linearised_backward_euler_solve() {
    let p = Problem::by_name("cubic-decay").unwrap();
    let params = StepParams::default().with_implicit(ImplicitSolve::Linearised);
    let mut st = Stepper::new(&scheme::backward_euler(), params).unwrap();
    let (mut t, mut x) = (0.0, vec![10.0]);
    st.step(&p, &mut t, &mut x, 100.0).unwrap();
    // x_{n+1} = x_n + Δt v(x_n) / (1 − Δt ∂v/∂x(x_n))
    let want = 10.0 + 100.0 * (-1000.0) / (1.0 + 100.0 * 300.0);
    assert_rel(x[0], want, 1e-14);
    assert_eq!(st.stats().newton_iterations, 1);
}

// ---------------------------------------------------------------- frames and Δt

/// Records the time of every v-evaluation: with Forward Euler, the start of every step.
struct Recorder {
    times: RefCell<Vec<f64>>,
}
impl System for Recorder {
    fn dim(&self) -> usize {
        1
    }
    fn velocity(&self, t: f64, x: &[f64], out: &mut [f64]) {
        self.times.borrow_mut().push(t);
        out[0] = -x[0];
    }
}

#[test]
fn frames_land_bit_exactly_without_sliver_steps() {
    for (dt, fps) in [
        (0.013, 24.0),
        (0.01, 30.0),
        (0.03, 24.0),
        (0.05, 24.0),
        (0.007, 60.0),
    ] {
        let sys = Recorder {
            times: RefCell::new(Vec::new()),
        };
        let frame_dt = 1.0 / fps;
        let mut st = stepper(&scheme::forward_euler());
        let mut x = vec![1.0];
        let mut frame_times = Vec::new();
        st.run_frames(
            &sys,
            0.0,
            &mut x,
            frame_dt,
            48,
            DtPolicy::Constant(dt),
            |k, t, _| {
                assert_eq!(t.to_bits(), (k as f64 * frame_dt).to_bits(), "frame {k}");
                frame_times.push(t);
            },
        )
        .unwrap();
        let mut times = sys.times.into_inner();
        times.push(*frame_times.last().unwrap());
        let steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        for w in steps.windows(2) {
            assert!(w[1] >= 0.25 * w[0], "Δt {dt}: step {} after {}", w[1], w[0]);
        }
        for f in &frame_times[1..] {
            assert!(
                times.contains(f),
                "a step starts exactly at each frame time"
            );
        }
    }
}

#[test]
fn the_half_remainder_rule_is_what_prevents_slivers() {
    // Without the lecture's "t + 1.5Δt ≥ t_frame" branch, t = 0.96 towards 1 with Δt = 0.0399
    // would step to 0.9999 and then take a sliver of 10⁻⁴.
    let naive = |t: f64, t_frame: f64, dt: f64| if t + dt >= t_frame { t_frame - t } else { dt };
    let dt = 0.0399;
    let s1 = naive(0.96, 1.0, dt);
    assert!(naive(0.96 + s1, 1.0, dt) < 0.25 * s1);
    let (h1, lands) = landing_dt(0.96, 1.0, dt);
    assert!(!lands);
    let (h2, lands) = landing_dt(0.96 + h1, 1.0, dt);
    assert!(lands && h2 >= 0.25 * h1);
}

#[test]
fn stable_dt_keeps_rk4_stable_on_a_stiff_spring_and_a_larger_dt_does_not() {
    let p = Problem::by_name("spring:k=1e4").unwrap();
    let energy = |x: &[f64]| 1e4 * x[0] * x[0] + x[1] * x[1];
    let run = |policy: DtPolicy| {
        let mut st = stepper(&scheme::rk4());
        let mut x = p.initial_state();
        st.run_frames(&p, 0.0, &mut x, 1.0, 2, policy, |_, _, _| {})
            .unwrap();
        energy(&x)
    };
    let e0 = energy(&p.initial_state());
    let stable = run(DtPolicy::Stable);
    assert!(stable <= e0 * (1.0 + 1e-12), "{stable} vs {e0}");
    // RK4's imaginary limit is 2√2: Δt = 0.03 > 2√2/100 grows
    let unstable = run(DtPolicy::Constant(0.03));
    assert!(unstable > 1e3 * e0, "{unstable}");
}

#[test]
fn stable_dt_for_forward_euler_on_rotation_is_an_error_suggesting_schemes() {
    let p = Problem::by_name("spring").unwrap();
    let mut st = stepper(&scheme::forward_euler());
    let mut x = p.initial_state();
    let e = st
        .run_frames(&p, 0.0, &mut x, 0.1, 1, DtPolicy::Stable, |_, _, _| {})
        .unwrap_err();
    let StepError::NoStableDt {
        eigenvalue,
        suggestion,
        ..
    } = &e
    else {
        panic!("{e}")
    };
    assert!(eigenvalue.re.abs() < 1e-9 && eigenvalue.im.abs() > 0.0);
    for id in ["rk4", "backward-euler", "trapezoid"] {
        assert!(suggestion.contains(id), "{suggestion}");
    }
    assert!(!suggestion.split(", ").any(|s| s == "forward-euler"));
}

#[test]
fn stable_dt_on_decay_is_the_analysis_limit_times_the_fudge() {
    let p = Problem::by_name("decay:lambda=-50").unwrap();
    let mut st = Stepper::new(&scheme::rk4(), StepParams::default().with_fudge(0.5)).unwrap();
    let dt = match st.stable_dt(&p, 0.0, &p.initial_state()).unwrap() {
        stepwise::analysis::StableDt::Finite { recommended, .. } => recommended,
        other => panic!("{other:?}"),
    };
    assert_rel(dt, 0.5 * 2.785293563405282 / 50.0, 1e-9);
}

// ---------------------------------------------------------------- block-diagonal systems

/// Independent damped cubic oscillators `(p, q)' = (q, −a p³ − q)`, one per particle.
struct Oscillators {
    a: Vec<f64>,
    blocks: bool,
    analytic: bool,
}
impl System for Oscillators {
    fn dim(&self) -> usize {
        2 * self.a.len()
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        for ((o, x), a) in out.chunks_exact_mut(2).zip(x.chunks_exact(2)).zip(&self.a) {
            o[0] = x[1];
            o[1] = -a * x[0] * x[0] * x[0] - x[1];
        }
    }
    fn jacobian(&self, _t: f64, x: &[f64], jac: &mut DMatrix<f64>) -> bool {
        if !self.analytic {
            return false;
        }
        for (i, a) in self.a.iter().enumerate() {
            jac[(2 * i, 2 * i + 1)] = 1.0;
            jac[(2 * i + 1, 2 * i)] = -3.0 * a * x[2 * i] * x[2 * i];
            jac[(2 * i + 1, 2 * i + 1)] = -1.0;
        }
        true
    }
    fn jacobian_block_size(&self) -> Option<usize> {
        self.blocks.then_some(2)
    }
    fn block_jacobian(&self, _t: f64, x: &[f64], blocks: &mut [f64]) -> bool {
        if !self.analytic {
            return false;
        }
        for ((b, x), a) in blocks
            .chunks_exact_mut(4)
            .zip(x.chunks_exact(2))
            .zip(&self.a)
        {
            // column-major [[0, 1], [−3a p², −1]]
            b[0] = 0.0;
            b[1] = -3.0 * a * x[0] * x[0];
            b[2] = 1.0;
            b[3] = -1.0;
        }
        true
    }
}

fn oscillators(n: usize, blocks: bool, analytic: bool) -> (Oscillators, Vec<f64>) {
    let a = (0..n).map(|i| 1.0 + 50.0 * (i as f64 / n as f64)).collect();
    let x0 = (0..2 * n)
        .map(|i| {
            if i % 2 == 0 {
                2.0 + (i % 7) as f64
            } else {
                0.0
            }
        })
        .collect();
    (
        Oscillators {
            a,
            blocks,
            analytic,
        },
        x0,
    )
}

#[test]
fn block_solves_agree_with_the_dense_solve() {
    for s in [scheme::backward_euler(), scheme::sdirk2()] {
        let mut results = Vec::new();
        for (blocks, analytic) in [(false, true), (true, true), (true, false), (false, false)] {
            let (sys, mut x) = oscillators(20, blocks, analytic);
            let mut st = stepper(&s);
            run_steps(&mut st, &sys, &mut x, 0.5, 6);
            results.push((x, *st.stats()));
        }
        let (dense, _) = &results[0];
        for (x, _) in &results[1..] {
            for (a, b) in x.iter().zip(dense) {
                assert!((a - b).abs() < 1e-8 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
        // finite differences over blocks cost 2 evaluations of v per Jacobian, dense ones 40
        let (fd_blocks, fd_dense) = (&results[2].1, &results[3].1);
        let extra = |s: &stepwise::integrate::Stats| s.v_evaluations - s.newton_iterations * 2;
        assert!(extra(fd_blocks) < extra(fd_dense));
    }
}

#[test]
fn a_hundred_thousand_particle_implicit_step_stays_linear_in_memory() {
    // A dense Jacobian here would be (2·10⁵)² × 8 bytes = 320 GB: this test could not run.
    let (sys, mut x) = oscillators(100_000, true, false);
    let mut st = stepper(&scheme::backward_euler());
    let (mut t, x0) = (0.0, x.clone());
    st.step(&sys, &mut t, &mut x, 0.1).unwrap();
    // each particle solved its own Backward Euler equation: check the residual per unknown
    let mut v = vec![0.0; x.len()];
    sys.velocity(0.1, &x, &mut v);
    for i in 0..x.len() {
        assert!((x0[i] + 0.1 * v[i] - x[i]).abs() < 1e-8 * x[i].abs().max(1.0));
    }
}

// ---------------------------------------------------------------- bad input

/// 10⁵ independent decays declared without a block structure.
struct ManyDense;
impl System for ManyDense {
    fn dim(&self) -> usize {
        100_000
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        for (o, x) in out.iter_mut().zip(x) {
            *o = -x;
        }
    }
}

#[test]
fn a_huge_dense_jacobian_is_an_error_not_an_allocation() {
    let mut x = vec![1.0; 100_000];
    let e = stepper(&scheme::backward_euler())
        .step(&ManyDense, &mut 0.0, &mut x, 0.1)
        .unwrap_err();
    assert!(
        matches!(e, StepError::DenseTooLarge { n: 100_000, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("block-diagonal"), "{e}");
    let e = stepper(&scheme::rk4())
        .run_frames(
            &ManyDense,
            0.0,
            &mut x,
            0.1,
            1,
            DtPolicy::Stable,
            |_, _, _| {},
        )
        .unwrap_err();
    assert!(matches!(e, StepError::DenseTooLarge { .. }), "{e}");
    // an explicit scheme with a fixed Δt needs no Jacobian
    stepper(&scheme::rk4())
        .step(&ManyDense, &mut 0.0, &mut x, 0.1)
        .unwrap();
    assert_rel(x[0], 0.9048375, 1e-6);
}

/// `dx/dt = −x`, but NaN from t > 0.5 on (a user's v that breaks).
struct Breaks;
impl System for Breaks {
    fn dim(&self) -> usize {
        1
    }
    fn velocity(&self, t: f64, x: &[f64], out: &mut [f64]) {
        out[0] = if t > 0.5 { f64::NAN } else { -x[0] };
    }
}

#[test]
fn nan_from_the_users_v_stops_with_step_and_time_and_keeps_the_state() {
    for s in [
        scheme::forward_euler(),
        scheme::backward_euler(),
        scheme::rk4(),
    ] {
        let mut st = stepper(&s);
        let (mut t, mut x) = (0.0, vec![1.0]);
        let mut good = (t, x.clone());
        let e = loop {
            match st.step(&Breaks, &mut t, &mut x, 0.1) {
                Ok(()) => good = (t, x.clone()),
                Err(e) => break e,
            }
            assert!(t < 10.0, "{}: never stops", s.id());
        };
        assert_eq!(
            (t.to_bits(), x[0].to_bits()),
            (good.0.to_bits(), good.1[0].to_bits())
        );
        let StepError::NonFiniteState { step, t: at } = e else {
            panic!("{}: {e}", s.id())
        };
        assert_rel(at, t, 0.0);
        assert!(at > 0.4 && at < 0.6 + 1e-9, "{at}");
        assert_eq!(step, st.stats().steps);
        assert!(e.to_string().contains("non-finite"));
    }
}

struct WrongJacobian;
impl System for WrongJacobian {
    fn dim(&self) -> usize {
        2
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        out.copy_from_slice(x);
        out[0] = -out[0];
    }
    fn jacobian(&self, _t: f64, _x: &[f64], jac: &mut DMatrix<f64>) -> bool {
        *jac = DMatrix::zeros(3, 3);
        true
    }
}

#[test]
fn bad_arguments_are_clear_errors() {
    let p = Problem::by_name("decay").unwrap();
    let mut st = stepper(&scheme::backward_euler());
    let (mut t, mut x) = (0.0, vec![1.0]);
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            st.step(&p, &mut t, &mut x, dt),
            Err(StepError::BadDt { .. })
        ));
    }
    let e = st
        .run_frames(&p, 0.0, &mut x, 0.1, 0, DtPolicy::Stable, |_, _, _| {})
        .unwrap_err();
    assert!(matches!(e, StepError::BadFrames { .. }), "{e}");
    let e = st
        .run_frames(&p, 0.0, &mut x, 0.0, 3, DtPolicy::Stable, |_, _, _| {})
        .unwrap_err();
    assert!(matches!(e, StepError::BadFrames { .. }), "{e}");
    let e = st
        .run_frames(
            &p,
            0.0,
            &mut x,
            0.1,
            3,
            DtPolicy::Constant(-1.0),
            |_, _, _| {},
        )
        .unwrap_err();
    assert!(matches!(e, StepError::BadDt { .. }), "{e}");
    let e = st.step(&p, &mut t, &mut [1.0, 2.0], 0.1).unwrap_err();
    assert!(matches!(
        e,
        StepError::DimensionMismatch {
            expected: 1,
            got: 2
        }
    ));
    let e = st
        .step(&WrongJacobian, &mut t, &mut [1.0, 2.0], 0.1)
        .unwrap_err();
    assert!(matches!(e, StepError::JacobianShape { .. }), "{e}");
    assert!(e.to_string().contains("3×3"));
    assert!(Stepper::new(&scheme::rk4(), StepParams::default().with_fudge(1.5)).is_err());
    assert!(Stepper::new(&scheme::rk4(), StepParams::default().with_newton_tol(0.0)).is_err());
    assert_eq!(t.to_bits(), 0.0f64.to_bits());
}

#[test]
fn frames_iterator_yields_the_same_frames_as_the_callback() {
    let p = Problem::by_name("rotation").unwrap();
    let mut a = Vec::new();
    let mut x = p.initial_state();
    stepper(&scheme::rk4())
        .run_frames(
            &p,
            0.0,
            &mut x,
            0.25,
            8,
            DtPolicy::FrameFraction(0.1),
            |_, t, x| a.push((t, x.to_vec())),
        )
        .unwrap();
    let mut st = stepper(&scheme::rk4());
    let b: Vec<_> = st
        .frames(
            &p,
            0.0,
            p.initial_state(),
            0.25,
            8,
            DtPolicy::FrameFraction(0.1),
        )
        .map(|f| f.unwrap())
        .collect();
    assert_eq!(a.len(), 9);
    assert_eq!(b.len(), 9);
    for ((t, x), f) in a.iter().zip(&b) {
        assert_eq!(t.to_bits(), f.t.to_bits());
        assert_eq!(x, &f.x);
        let e = p.exact(f.t).unwrap();
        assert!((e[0] - f.x[0]).abs() < 1e-5);
    }
}

#[test]
fn problems_know_their_exact_solutions() {
    // each exact solution satisfies its ODE: central difference of x(t) equals v(x(t))
    for name in ["decay", "stiff-decay", "rotation", "cubic-decay", "spring"] {
        let p = Problem::by_name(name).unwrap();
        let t = match p.kind() {
            ProblemKind::Decay { lambda } => 0.5 / lambda.abs(),
            _ => 0.3,
        };
        let h = 1e-6 * t;
        let (a, b, m) = (
            p.exact(t - h).unwrap(),
            p.exact(t + h).unwrap(),
            p.exact(t).unwrap(),
        );
        let mut v = vec![0.0; p.dim()];
        p.velocity(t, &m, &mut v);
        for i in 0..p.dim() {
            let d = (b[i] - a[i]) / (2.0 * h);
            assert!(
                (d - v[i]).abs() < 1e-5 * v[i].abs().max(1.0),
                "{name}: {d} vs {}",
                v[i]
            );
        }
        assert_eq!(p.exact(0.0).unwrap(), p.initial_state());
    }
    assert!(
        Problem::by_name("van-der-pol:mu=5")
            .unwrap()
            .exact(1.0)
            .is_none()
    );
    assert!(Problem::by_name("spring:k=-1").is_err());
    assert!(Problem::by_name("decay:mu=1").is_err());
}

// ---------------------------------------------------------------- simulate

#[test]
fn simulate_json_has_frames_and_stats() {
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "backward-euler",
        "--problem",
        "stiff-decay",
        "--dt",
        "0.5",
        "--t-end",
        "1",
        "--frames",
        "2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON only");
    let frames = v["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 3);
    assert_eq!(frames[2]["t"].as_f64(), Some(1.0));
    assert_rel(frames[1]["x"][0].as_f64().unwrap(), 1.0 / (1.0 + 5e5), 1e-9);
    for key in [
        "steps",
        "v_evaluations",
        "jacobian_evaluations",
        "linear_solves",
        "newton_iterations",
        "line_search_backtracks",
        "rejected_steps",
        "halvings",
    ] {
        assert!(v["stats"][key].is_u64(), "missing {key}");
    }
    assert_eq!(v["stats"]["steps"].as_u64(), Some(2));
}

#[test]
fn simulate_table_prints_frames_and_counters() {
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "rk4",
        "--problem",
        "rotation",
        "--dt",
        "0.1",
        "--frames",
        "4",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("v-evaluations"), "{out}");
    assert_eq!(
        out.lines()
            .filter(|l| l.trim_start().starts_with(char::is_numeric))
            .count(),
        5
    );
}

#[test]
fn simulate_failures_exit_1_with_time_and_reason() {
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "forward-euler",
        "--problem",
        "stiff-decay",
        "--dt",
        "0.01",
        "--t-end",
        "100",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("non-finite") && e.contains("t = "), "{e}");
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "forward-euler",
        "--problem",
        "rotation",
        "--dt",
        "stable",
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("rk4"), "{}", stderr(&o));
}

#[test]
fn simulate_help_has_examples() {
    let o = run_cli(&["simulate", "--help"]);
    assert!(o.status.success());
    let h = stdout(&o);
    assert!(
        h.contains("Examples:") && h.contains("stability-plot simulate --scheme"),
        "{h}"
    );
}

#[test]
fn simulate_bad_arguments_exit_2() {
    for args in [
        &["simulate", "--scheme", "rk4", "--problem", "lorenz"][..],
        &["simulate", "--scheme", "rk5", "--problem", "decay"],
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "decay",
            "--dt",
            "0",
        ],
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "decay",
            "--dt",
            "-1",
        ],
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "decay",
            "--dt",
            "nan",
        ],
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "decay",
            "--dt",
            "fast",
        ],
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "decay",
            "--frames",
            "0",
        ],
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "decay",
            "--t-end",
            "-1",
        ],
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "decay",
            "--fudge",
            "2",
        ],
        &[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "van-der-pol:mu=x",
        ],
        &["simulate", "--problem", "decay"],
        &["simulate", "--scheme", "rk4"],
    ] {
        let o = run_cli(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(!e.trim().is_empty(), "{args:?}");
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// The lecture's controller for any good Δt and frame rate: every frame time hit bit for bit,
    /// never past a frame, and no step below a quarter of the one before it.
    #[test]
    fn landing_holds_for_any_dt_and_frame_rate(dt in 1e-4f64..0.3, fps in 1u32..120, t0 in 0.0f64..10.0) {
        let frame_dt = 1.0 / fps as f64;
        let sys = Recorder { times: RefCell::new(Vec::new()) };
        let mut st = stepper(&scheme::forward_euler());
        let mut x = vec![1.0];
        let mut last = t0;
        st.run_frames(&sys, t0, &mut x, frame_dt, 6, DtPolicy::Constant(dt), |k, t, _| {
            assert_eq!(t.to_bits(), (t0 + k as f64 * frame_dt).to_bits());
            last = t;
        }).unwrap();
        let mut times = sys.times.into_inner();
        times.push(last);
        for w in times.windows(3) {
            let (a, b) = (w[1] - w[0], w[2] - w[1]);
            proptest::prop_assert!(b >= 0.25 * a, "step {} after {}", b, a);
        }
        for w in times.windows(2) {
            proptest::prop_assert!(w[1] > w[0]);
        }
    }
}

// ---------------------------------------------------------------- issue 10: one controller

/// Records the end time of every accepted step.
struct Times(Vec<f64>);

impl stepwise::integrate::StepHook for Times {
    fn after_step(&mut self, t: f64, _x: &mut [f64]) -> bool {
        self.0.push(t);
        false
    }
}

/// `dx/dt = −x`, one unknown: cheap enough for a million steps.
struct Unit;

impl System for Unit {
    fn dim(&self) -> usize {
        1
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        out[0] = -x[0];
    }
}

#[test]
fn frame_fractions_take_exactly_k_steps_on_every_frame_and_hit_frame_times_to_the_bit() {
    let fe = scheme::forward_euler();
    for fps in [24.0, 25.0, 30.0, 48.0, 60.0, 120.0] {
        let frame = 1.0 / fps;
        for k in [1u64, 2, 3, 4, 5, 7, 8, 10, 16, 64] {
            for policy in [
                DtPolicy::FrameFraction(1.0 / k as f64),
                DtPolicy::Constant(frame / k as f64),
            ] {
                let mut st = stepper(&fe);
                let (mut t, mut x) = (0.0, vec![1.0]);
                for f in 1..=1000u32 {
                    let t_frame = f64::from(f) * frame;
                    let steps = st
                        .advance_to(&Unit, &mut t, &mut x, t_frame, frame, policy)
                        .unwrap();
                    assert_eq!(steps, k, "{fps} fps, k = {k}, frame {f}, {policy:?}");
                    assert_eq!(t.to_bits(), t_frame.to_bits());
                }
                assert_eq!(st.stats().steps, 1000 * k);
                assert_eq!(st.stats().v_evaluations, 1000 * k);
            }
        }
    }
}

#[test]
fn a_dt_that_does_not_divide_the_frame_never_leaves_a_sliver() {
    let fe = scheme::forward_euler();
    for fps in [24.0, 30.0, 60.0] {
        let frame = 1.0 / fps;
        for ratio in [0.3, 0.45, 0.7, 0.99, 1.01, 0.123] {
            let dt = ratio * frame;
            let mut st = stepper(&fe);
            let (mut t, mut x) = (0.0, vec![1.0]);
            let mut times = Times(vec![0.0]);
            for f in 1..=200u32 {
                let t_frame = f64::from(f) * frame;
                let start = times.0.len();
                st.advance_to_with(
                    &Unit,
                    &mut t,
                    &mut x,
                    t_frame,
                    frame,
                    DtPolicy::Constant(dt),
                    &mut times,
                )
                .unwrap();
                assert_eq!(t.to_bits(), t_frame.to_bits());
                let ts = &times.0;
                for i in start..ts.len() {
                    let h = ts[i] - ts[i - 1];
                    let first_of_frame = i == start;
                    let last_of_frame = i + 1 == ts.len();
                    if !first_of_frame {
                        let before = ts[i - 1] - ts[i - 2];
                        // below half the step before only at the landing, and only when the
                        // exact remainder is that short
                        if h < 0.5 * before * (1.0 - 1e-9) {
                            assert!(last_of_frame, "sliver inside a frame: {h} after {before}");
                            let exact = frame - ((ts[i - 1] - f64::from(f - 1) * frame) % frame);
                            assert!(exact < 0.5 * before * (1.0 + 1e-9));
                        }
                    }
                    assert!(
                        h <= 1.5 * dt * (1.0 + 1e-12) || last_of_frame,
                        "{h} > 1.5 Δt"
                    );
                }
            }
        }
    }
}

#[test]
fn rk4_on_decay_to_one_in_steps_of_a_tenth_takes_ten_steps() {
    let p = Problem::by_name("decay").unwrap();
    let mut st = stepper(&scheme::rk4());
    let mut x = p.initial_state();
    st.run_frames(
        &p,
        0.0,
        &mut x,
        1.0,
        1,
        DtPolicy::Constant(0.1),
        |_, _, _| {},
    )
    .unwrap();
    assert_eq!((st.stats().steps, st.stats().v_evaluations), (10, 40));
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "rk4",
        "--problem",
        "decay",
        "--dt",
        "0.1",
        "--t-end",
        "1",
        "--frames",
        "1",
        "--json",
    ]);
    let j: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(j["stats"]["steps"], 10);
    assert_eq!(j["stats"]["v_evaluations"], 40);
    // Δt = one frame at 24 fps for 200 frames: 200 steps
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "rk4",
        "--problem",
        "decay",
        "--dt",
        "0.041666666666666664",
        "--t-end",
        "8.333333333333334",
        "--frames",
        "200",
        "--json",
    ]);
    let j: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(j["stats"]["steps"], 200);
}

#[test]
fn forward_euler_on_rotation_grows_by_exactly_ten_factors_of_one_plus_a_tenth_i() {
    let p = Problem::by_name("rotation").unwrap();
    let mut st = stepper(&scheme::forward_euler());
    let mut x = p.initial_state();
    let r0 = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    st.run_frames(
        &p,
        0.0,
        &mut x,
        1.0,
        1,
        DtPolicy::Constant(0.1),
        |_, _, _| {},
    )
    .unwrap();
    assert_eq!(st.stats().steps, 10);
    let r = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    let want = Complex64::new(1.0, 0.1).norm().powi(10);
    assert!((r / r0 - want).abs() < 1e-12, "{} vs {want}", r / r0);
}

fn radau_iia2() -> Scheme {
    scheme::from_toml_str(
        "a = [[\"5/12\", \"-1/12\"], [\"3/4\", \"1/4\"]]\nb = [\"3/4\", \"1/4\"]\n",
        "radau-iia-2",
    )
    .unwrap()
}

fn lobatto_iiic2() -> Scheme {
    scheme::from_toml_str(
        "a = [[\"1/2\", \"-1/2\"], [\"1/2\", \"1/2\"]]\nb = [\"1/2\", \"1/2\"]\n",
        "lobatto-iiic-2",
    )
    .unwrap()
}

#[test]
fn every_step_of_every_scheme_reproduces_r_of_z_even_at_extreme_stiffness() {
    let zs = [
        Complex64::new(-1.0, 0.0),
        Complex64::new(-1e3, 0.0),
        Complex64::new(-1e6, 0.0),
        Complex64::new(-1e12, 0.0),
        Complex64::new(0.0, 10.0),
        Complex64::new(-1.0, 10.0),
    ];
    let mut schemes = scheme::catalogue();
    schemes.extend([gauss2(), radau_iia2(), lobatto_iiic2(), user_dirk()]);
    for s in &schemes {
        let r = StabilityFunction::from_tableau(s.tableau());
        for &z in &zs {
            let want = r.amplification(z);
            if want.norm().is_nan() || want.norm() > 1.0 {
                continue; // an unstable step grows past f64 after a few steps
            }
            // five steps from (1, 0): each must multiply by R(z)
            let sys = ComplexDecay(z);
            let params = StepParams::default().with_max_halvings(0);
            let mut st = Stepper::new(s, params).unwrap();
            let (mut t, mut x) = (0.0, vec![1.0, 0.0]);
            for n in 0..5 {
                let before = Complex64::new(x[0], x[1]);
                st.step(&sys, &mut t, &mut x, 1.0).unwrap();
                let got = Complex64::new(x[0], x[1]);
                let expect = before * want;
                let tol = 1e-12 * want.norm().max(1e-3) * before.norm();
                assert!(
                    (got - expect).norm() <= tol,
                    "{} at z = {z}, step {n}: {got} vs {expect}",
                    s.id()
                );
            }
        }
    }
}

/// `dx/dt = λx` as a real 2 × 2 system with its Jacobian.
struct ComplexDecay(Complex64);

impl System for ComplexDecay {
    fn dim(&self) -> usize {
        2
    }
    fn velocity(&self, _t: f64, x: &[f64], out: &mut [f64]) {
        let (a, b) = (self.0.re, self.0.im);
        out[0] = a * x[0] - b * x[1];
        out[1] = b * x[0] + a * x[1];
    }
    fn jacobian(&self, _t: f64, _x: &[f64], jac: &mut DMatrix<f64>) -> bool {
        let (a, b) = (self.0.re, self.0.im);
        jac[(0, 0)] = a;
        jac[(0, 1)] = -b;
        jac[(1, 0)] = b;
        jac[(1, 1)] = a;
        true
    }
}

#[test]
fn radau_iia_on_robertson_is_solved_tightly() {
    let p = Problem::by_name("robertson").unwrap();
    let run = |params: StepParams| {
        let mut st = Stepper::new(&radau_iia2(), params).unwrap();
        let mut x = p.initial_state();
        st.run_frames(
            &p,
            0.0,
            &mut x,
            40.0,
            1,
            DtPolicy::Constant(0.03),
            |_, _, _| {},
        )
        .unwrap();
        x
    };
    let x = run(StepParams::default());
    // the same steps with Newton converged to round-off
    let tight = run(StepParams::default().with_newton_tol(1e-15));
    for (a, b) in x.iter().zip(&tight) {
        assert!((a - b).abs() < 1e-8, "{x:?} vs {tight:?}");
    }
    assert!(
        (x[1] - tight[1]).abs() < 1e-8 * 1e-2,
        "y₂ {} vs {}",
        x[1],
        tight[1]
    );
}

#[test]
fn stiff_decay_into_the_subnormal_range_never_fails() {
    for id in ["backward-euler", "sdirk2"] {
        let p = Problem::by_name("stiff-decay").unwrap();
        let mut st = stepper(&scheme::by_spec(id).unwrap());
        let mut x = p.initial_state();
        st.run_frames(
            &p,
            0.0,
            &mut x,
            100.0,
            10,
            DtPolicy::Constant(1.0),
            |_, _, _| {},
        )
        .unwrap_or_else(|e| panic!("{id}: {e}"));
        assert!(x[0].abs() < 1e-300, "{id}: {x:?}");
        assert_eq!(st.stats().rejected_steps, 0, "{id}");
    }
    let p = Problem::by_name("decay:lambda=-1e6").unwrap();
    let mut st = stepper(&scheme::backward_euler());
    let mut x = p.initial_state();
    st.run_frames(
        &p,
        0.0,
        &mut x,
        1.0,
        5,
        DtPolicy::Constant(0.01),
        |_, _, _| {},
    )
    .unwrap();
    assert!(x[0].abs() < 1e-300 && x[0] >= 0.0);
}

#[test]
fn van_der_pol_at_dt_one_to_3000_succeeds_with_the_damping_on() {
    let p = Problem::by_name("van-der-pol:mu=1000").unwrap();
    let mut st = stepper(&scheme::backward_euler());
    let mut x = p.initial_state();
    st.run_frames(
        &p,
        0.0,
        &mut x,
        300.0,
        10,
        DtPolicy::Constant(1.0),
        |_, _, _| {},
    )
    .unwrap();
    assert!(x.iter().all(|v| v.is_finite()) && x[0].abs() <= 2.0 + 1e-9);
}

#[test]
fn after_a_newton_failure_dt_halves_and_grows_back_by_at_most_two_per_step() {
    // x' = −atan x from 10 with Δt = 100, plain Newton: the full step fails, Δt = 50 … until
    // one succeeds; then each next step at most doubles.
    let params = StepParams::default().with_line_search(false);
    let mut st = Stepper::new(&scheme::backward_euler(), params).unwrap();
    let (mut t, mut x) = (0.0, vec![10.0]);
    let mut times = Times(vec![0.0]);
    st.advance_to_with(
        &Atan,
        &mut t,
        &mut x,
        400.0,
        400.0,
        DtPolicy::Constant(100.0),
        &mut times,
    )
    .unwrap();
    let s = *st.stats();
    assert!(s.halvings > 0 && s.rejected_steps == s.halvings, "{s:?}");
    let h: Vec<f64> = times.0.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(h[0] < 100.0, "{h:?}");
    for w in h.windows(2) {
        assert!(
            w[1] <= 2.0 * w[0] * (1.0 + 1e-12),
            "grew by more than 2×: {h:?}"
        );
    }
    assert_eq!(*h.last().unwrap(), 100.0, "back to the requested Δt: {h:?}");
}

#[test]
fn the_stable_dt_limit_is_root_found_once_per_direction() {
    // rotation: the Jacobian is constant, so every step asks for the same directions; the
    // cached limits give exactly the analysis' Δt on every step
    let p = Problem::by_name("rotation").unwrap();
    let mut st = stepper(&scheme::rk4());
    let x = p.initial_state();
    let a = st.stable_dt(&p, 0.0, &x).unwrap();
    let b = st.stable_dt(&p, 1.0, &x).unwrap();
    assert_eq!(a, b);
    let r = StabilityFunction::from_tableau(scheme::rk4().tableau());
    let stepwise::analysis::StableDt::Finite { dt, .. } = a else {
        panic!("{a:?}")
    };
    // the uncached analysis on the same spectrum bound
    let mut bound = stepwise::integrate::linear::SpectrumBound::new();
    bound.add_matrix(&mut [0.0, 1.0, -1.0, 0.0], 2);
    let stepwise::analysis::StableDt::Finite { dt: want, .. } =
        stepwise::analysis::max_stable_dt(&r, &bound.candidates(), 0.9).unwrap()
    else {
        panic!()
    };
    // the grid of directions never overestimates by more than round-off, and costs < 10⁻³
    assert!(
        dt <= want * (1.0 + 1e-12) && dt >= want * (1.0 - 1e-3),
        "{dt} vs {want}"
    );
    // on the real axis (a grid direction) the limit is exact: FE at λ = −10 gives 0.2
    let p = Problem::by_name("decay:lambda=-10").unwrap();
    let mut fe = stepper(&scheme::forward_euler());
    let stepwise::analysis::StableDt::Finite { dt, .. } =
        fe.stable_dt(&p, 0.0, &p.initial_state()).unwrap()
    else {
        panic!()
    };
    assert_rel(dt, 0.2, 1e-14);
}

#[test]
fn every_dt_policy_has_the_step_cap() {
    let p = Problem::by_name("decay:lambda=-1e9").unwrap();
    let mut st = stepper(&scheme::rk4());
    let mut x = p.initial_state();
    let e = st
        .run_frames(&p, 0.0, &mut x, 1.0, 2, DtPolicy::Stable, |_, _, _| {})
        .unwrap_err();
    assert!(matches!(e, StepError::TooManySteps { .. }), "{e}");
    assert_eq!(st.stats().steps, 0, "refused before stepping");
    let e = e.to_string();
    assert!(e.contains("stability-based") && e.contains("at most 1e8") && e.contains("t = 0"));
    let small = StepParams::default().with_max_steps(5);
    let mut st = Stepper::new(&scheme::rk4(), small).unwrap();
    let mut x = vec![1.0];
    let e = st
        .run_frames(
            &Unit,
            0.0,
            &mut x,
            1.0,
            2,
            DtPolicy::FrameFraction(0.25),
            |_, _, _| {},
        )
        .unwrap_err();
    assert!(matches!(e, StepError::TooManySteps { limit: 5, .. }), "{e}");
    // the cap does not hurt a run within it
    let mut st = Stepper::new(&scheme::rk4(), StepParams::default().with_max_steps(8)).unwrap();
    st.run_frames(
        &Unit,
        0.0,
        &mut x,
        1.0,
        2,
        DtPolicy::FrameFraction(0.25),
        |_, _, _| {},
    )
    .unwrap();
}

#[test]
fn unbounded_reproducers_end_at_once_with_the_cap_named() {
    let cases: &[&[&str]] = &[
        &[
            "--scheme",
            "rk4",
            "--problem",
            "decay:lambda=-1e9",
            "--frames",
            "2",
        ],
        &["--scheme", "rk4", "--problem", "decay", "--fudge", "1e-300"],
        &["--scheme", "rk4", "--problem", "decay", "--t-end", "1e12"],
        &["--scheme", "rk4", "--problem", "spring:k=1e300"],
    ];
    for args in cases {
        let mut a = vec!["simulate"];
        a.extend_from_slice(args);
        let o = run_cli(&a);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(
            e.contains("step cap") && e.contains("at t = "),
            "{args:?}: {e}"
        );
        assert_eq!(e.trim().lines().count(), 1, "{e}");
    }
    // a fixed Δt over the cap is known up front: exit 2, the same message
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "rk4",
        "--problem",
        "decay",
        "--dt",
        "1e-12",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("step cap"), "{}", stderr(&o));
}

// ---------------------------------------------------------------- a method from outside src/

/// Heun–Euler written by hand, outside the crate, through the public `Method` trait.
#[derive(Debug, Clone, Default)]
struct HeunEuler {
    k1: Vec<f64>,
    k2: Vec<f64>,
    y: Vec<f64>,
}

impl stepwise::integrate::Method for HeunEuler {
    fn id(&self) -> &str {
        "heun-euler"
    }
    fn clone_box(&self) -> Box<dyn stepwise::integrate::Method> {
        Box::new(self.clone())
    }
    fn resize(&mut self, n: usize) {
        self.k1 = vec![0.0; n];
        self.k2 = vec![0.0; n];
        self.y = vec![0.0; n];
    }
    fn try_step(
        &mut self,
        sys: &dyn System,
        ctx: &mut stepwise::integrate::StepContext<'_>,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<stepwise::integrate::StepReport, stepwise::integrate::StepFailure> {
        if !ctx.velocity(sys, t, x, &mut self.k1) {
            return Err(stepwise::integrate::StepFailure::NonFinite);
        }
        for ((y, x), k) in self.y.iter_mut().zip(x.iter()).zip(&self.k1) {
            *y = x + dt * k;
        }
        ctx.velocity(sys, t + dt, &self.y, &mut self.k2);
        let mut err = 0.0f64;
        for ((x, a), b) in x.iter_mut().zip(&self.k1).zip(&self.k2) {
            let new = *x + 0.5 * dt * (a + b);
            err = err.max((0.5 * dt * (b - a)).abs());
            *x = new;
        }
        Ok(stepwise::integrate::StepReport { error: Some(err) })
    }
}

#[test]
fn a_method_defined_outside_the_crate_steps_to_frame_times() {
    let p = Problem::by_name("decay").unwrap();
    let mut st =
        Stepper::with_method(Box::new(HeunEuler::default()), StepParams::default()).unwrap();
    let mut x = p.initial_state();
    let mut ts = Vec::new();
    st.run_frames(
        &p,
        0.0,
        &mut x,
        0.25,
        4,
        DtPolicy::FrameFraction(0.25),
        |_, t, _| ts.push(t),
    )
    .unwrap();
    assert_eq!(ts, [0.0, 0.25, 0.5, 0.75, 1.0]);
    assert_eq!((st.stats().steps, st.stats().v_evaluations), (16, 32));
    // the catalogue's Heun (the same tableau, summed in another order)
    let mut heun = stepper(&scheme::by_spec("heun").unwrap());
    let mut y = p.initial_state();
    heun.run_frames(
        &p,
        0.0,
        &mut y,
        0.25,
        4,
        DtPolicy::FrameFraction(0.25),
        |_, _, _| {},
    )
    .unwrap();
    assert_rel(x[0], y[0], 1e-15);
    assert_eq!(st.id(), "heun-euler");
    assert!(st.scheme().is_none());
    // a method without R(z) gets a clear error for the stability-based Δt, not a wrong Δt
    let e = st.run_frames(&p, 0.0, &mut x, 0.25, 1, DtPolicy::Stable, |_, _, _| {});
    assert!(matches!(e, Err(StepError::Unsupported { .. })), "{e:?}");
}

#[test]
fn van_der_pol_at_a_tenth_costs_no_more_with_the_damping_than_without() {
    let be = scheme::backward_euler();
    let run = |damped: bool| {
        let (stats, xs) = frame_run(&be, "van-der-pol:mu=1000", (0.1, 0.1), 100, damped);
        (stats, xs[1..].iter().map(|x| x[0]).collect::<Vec<_>>())
    };
    let (damped, xd) = run(true);
    let (plain, xp) = run(false);
    assert!(
        damped.v_evaluations <= plain.v_evaluations,
        "{damped:?} vs {plain:?}"
    );
    // The work (issue 10): under 5 000 v-evaluations with the damping. At the folds the
    // damped iteration gives up as soon as a Newton correction is larger than the one before
    // (a few evaluations, then the controller halves) instead of backtracking to λ ≈ 10⁻⁴ three
    // times per iteration first: 7 032 v-evaluations and 2 328 backtracks before.
    assert!(damped.v_evaluations < 5_000, "{damped:?}");
    // A finding: plain Newton is cheap here because from the fold it converges to a spurious
    // Backward Euler root on the repelling middle branch (|x| < 1 at most frames after the
    // first jump), while the damped iteration follows the relaxation oscillation (|x| > 1).
    let middle = |xs: &[f64]| xs.iter().filter(|x| x.abs() < 1.0).count();
    assert!(
        middle(&xd) < 10 && middle(&xp) > 50,
        "{} {}",
        middle(&xd),
        middle(&xp)
    );
}

/// `frames` frames of length `frame` from the problem's initial state under a constant Δt,
/// with or without the damping: the counters and the states at the frame times, t = 0 first.
fn frame_run(
    scheme: &Scheme,
    problem: &str,
    (frame, dt): (f64, f64),
    frames: usize,
    damped: bool,
) -> (stepwise::integrate::Stats, Vec<Vec<f64>>) {
    let p = Problem::by_name(problem).unwrap();
    let params = StepParams::default().with_line_search(damped);
    let mut st = Stepper::new(scheme, params).unwrap();
    let mut x = p.initial_state();
    let mut xs = Vec::new();
    st.run_frames(
        &p,
        0.0,
        &mut x,
        frame,
        frames,
        DtPolicy::Constant(dt),
        |_, _, x| xs.push(x.to_vec()),
    )
    .unwrap();
    (*st.stats(), xs)
}

#[test]
fn where_the_damping_costs_more_than_plain_newton_plain_newton_lands_on_a_spurious_root() {
    // Issue 10's fold cases, kept as findings: the damped iteration costs more than plain
    // Newton only where plain Newton's wandering, non-monotone path converges to a root the
    // solution does not pass through, and the damped run is the one that follows the physics.
    //
    // (1) Backward Euler, Van der Pol μ = 1000 (limit cycle |x| ≤ 2, relaxation jumps between
    // the attracting branches |x| > 1), Δt = 1 (over half a period). Plain Newton converges on
    // every step, to the repelling middle branch: a spurious period-2 orbit x ≈ ±0.7057 of the
    // Backward Euler map. The damped iteration refuses those paths, the controller halves, and
    // the run stays on the attracting branches.
    let be = scheme::backward_euler();
    let (damped, xd) = frame_run(&be, "van-der-pol:mu=1000", (1.0, 1.0), 300, true);
    let (plain, xp) = frame_run(&be, "van-der-pol:mu=1000", (1.0, 1.0), 300, false);
    assert_eq!((plain.rejected_steps, plain.steps), (0, 300), "{plain:?}");
    let middle = |xs: &[Vec<f64>]| xs.iter().filter(|x| x[0].abs() < 1.0).count();
    assert_eq!(xp.len(), 301);
    assert_eq!(middle(&xp[1..]), 300);
    for w in xp[10..].windows(2) {
        // period 2: x flips sign each frame at |x| ≈ 0.7057
        assert!(
            w[0][0] * w[1][0] < 0.0 && (w[0][0].abs() - 0.7057).abs() < 1e-3,
            "{w:?}"
        );
    }
    assert!(middle(&xd[1..]) < 30, "{} of 300 frames", middle(&xd));
    assert!(xd.iter().all(|x| x[0].abs() <= 2.0 + 1e-9));
    assert!(damped.halvings > 0 && damped.v_evaluations > plain.v_evaluations);
    // (2) TR-BDF2, same problem, Δt = 0.1: at the first fold plain Newton jumps to x ≈ −6,
    // three times outside the limit cycle, and creeps back from there; damped, the run stays
    // within the overshoot of a one-step jump (|x| < 3) and keeps oscillating.
    let tr = scheme::tr_bdf2();
    let (damped, xd) = frame_run(&tr, "van-der-pol:mu=1000", (0.1, 0.1), 100, true);
    let (plain, xp) = frame_run(&tr, "van-der-pol:mu=1000", (0.1, 0.1), 100, false);
    let peak = |xs: &[Vec<f64>]| xs.iter().map(|x| x[0].abs()).fold(0.0, f64::max);
    assert!(
        peak(&xp) > 5.5 && peak(&xd) < 3.0,
        "{} {}",
        peak(&xp),
        peak(&xd)
    );
    let sign_changes = |xs: &[Vec<f64>]| xs.windows(2).filter(|w| w[0][0] * w[1][0] < 0.0).count();
    assert!(sign_changes(&xp) <= 1 && sign_changes(&xd) >= 3);
    assert!(damped.v_evaluations > plain.v_evaluations);
}

#[test]
fn the_trapezoid_on_robertson_at_a_hundred_leaves_the_physical_states_damped_or_not() {
    // Issue 10's third fold case, kept as a finding: the trapezoid rule (A-stable, R(−∞) = −1)
    // at Δt = 100 against Robertson's fast rate ≈ 10⁴ does not damp the stiff mode, and both
    // runs leave the physical states (concentrations ≥ 0, y₁ ≈ 0.018 at t = 10⁵) long before
    // the end: y₁ < 0 within 10⁴. The damped iteration costs many times more here (it
    // refuses the non-monotone Newton paths and halves), for an answer no better; Backward
    // Euler (L-stable) at the same Δt costs about the same with and without damping and stays
    // physical.
    let (damped, xd) = frame_run(&scheme::trapezoid(), "robertson", (1e4, 100.0), 2, true);
    let (plain, xp) = frame_run(&scheme::trapezoid(), "robertson", (1e4, 100.0), 2, false);
    for xs in [&xd, &xp] {
        assert!(xs[1..].iter().all(|x| x[0] < 0.0 && x[2] > 1.0), "{xs:?}");
    }
    assert!(
        damped.v_evaluations > 5 * plain.v_evaluations,
        "{damped:?} {plain:?}"
    );
    let be = scheme::backward_euler();
    let (d, xd) = frame_run(&be, "robertson", (1e4, 100.0), 10, true);
    let (p, xp) = frame_run(&be, "robertson", (1e4, 100.0), 10, false);
    for x in [xd.last().unwrap(), xp.last().unwrap()] {
        assert!(
            x.iter().all(|&c| c >= 0.0) && (x[0] - 0.018).abs() < 0.002,
            "{x:?}"
        );
    }
    assert!(d.v_evaluations <= p.v_evaluations, "{d:?} {p:?}");
}

// ------------------------------------------------ what the controller did (issue 13)

/// The number after `key` in `text` (up to the next space, `)` or `;`).
fn number_after(text: &str, key: &str) -> f64 {
    let rest = &text[text
        .find(key)
        .unwrap_or_else(|| panic!("no `{key}` in {text}"))
        + key.len()..];
    let end = rest
        .find(|c: char| " );,\n".contains(c))
        .unwrap_or(rest.len());
    rest[..end]
        .parse()
        .unwrap_or_else(|_| panic!("no number after `{key}` in {text}"))
}

#[test]
fn frame_steps_record_the_clamp_and_the_stable_bound() {
    use stepwise::analysis::StableDt;
    // a fixed Δt = 1 on frames 0.1 apart: one step of 0.1 per frame, clamped
    let p = Problem::by_name("stiff-decay").unwrap();
    let mut st = stepper(&scheme::backward_euler());
    let frames: Vec<_> = st
        .frames(&p, 0.0, p.initial_state(), 0.1, 10, DtPolicy::Constant(1.0))
        .map(Result::unwrap)
        .collect();
    assert_eq!(frames[0].steps.steps, 0);
    for f in &frames[1..] {
        assert_eq!(f.steps.steps, 1);
        assert_rel(f.steps.dt_max, 0.1, 1e-12);
        assert_eq!(f.steps.requested, 1.0);
        assert!(f.steps.clamped() && f.steps.shortened());
        assert!(f.steps.bound.is_none());
    }
    // not clamped when the Δt divides the frame: 2 steps of 0.05, neither clamped nor shortened
    let mut st = stepper(&scheme::backward_euler());
    for f in st
        .frames(
            &p,
            0.0,
            p.initial_state(),
            0.1,
            10,
            DtPolicy::Constant(0.05),
        )
        .skip(1)
    {
        let s = f.unwrap().steps;
        assert_eq!(s.steps, 2);
        assert_rel(s.dt_min, 0.05, 1e-12);
        assert_rel(s.dt_max, 0.05, 1e-12);
        assert!(!s.clamped() && !s.shortened(), "{s:?}");
    }
    // stable: the bound recorded is the one the stepper computes, times the fudge
    let spring = Problem::by_name("spring").unwrap();
    for fudge in [0.9, 0.5] {
        let params = StepParams::default().with_fudge(fudge);
        let mut probe = Stepper::new(&scheme::rk4(), params).unwrap();
        let StableDt::Finite {
            dt: bound,
            limiting,
            ..
        } = probe
            .stable_dt(&spring, 0.0, &spring.initial_state())
            .unwrap()
        else {
            panic!("rk4 has a finite bound on the spring")
        };
        let mut st = Stepper::new(&scheme::rk4(), params).unwrap();
        let mut total = 0;
        for f in st
            .frames(
                &spring,
                0.0,
                spring.initial_state(),
                0.1,
                10,
                DtPolicy::Stable,
            )
            .skip(1)
        {
            let s = f.unwrap().steps;
            let Some(StableDt::Finite {
                dt,
                recommended,
                limiting: l,
            }) = s.bound
            else {
                panic!("a finite bound per frame: {s:?}")
            };
            assert_eq!(
                (dt, l),
                (bound, limiting),
                "linear: the same bound every frame"
            );
            assert_rel(recommended, fudge * bound, 1e-15);
            assert_eq!(s.fudge, fudge);
            assert_eq!(s.requested, recommended);
            assert!(s.dt_max <= recommended * (1.0 + 1e-12));
            total += s.steps;
        }
        assert_eq!(
            total,
            st.stats().steps,
            "the frames' steps add up to the run's"
        );
    }
}

/// `fmt_num` prints 9 decimals below 1 (0.021127761): a relative 1e-6 at the sizes printed here.
const PRINTED: f64 = 1e-6;

#[test]
fn simulate_prints_the_stable_dt_its_bound_eigenvalue_and_fudge() {
    use stepwise::analysis::StableDt;
    let spring = Problem::by_name("spring").unwrap();
    for fudge in ["0.9", "0.5"] {
        let f: f64 = fudge.parse().unwrap();
        let o = run_cli(&[
            "simulate",
            "--scheme",
            "rk4",
            "--problem",
            "spring",
            "--dt",
            "stable",
            "--fudge",
            fudge,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = stdout(&o);
        let mut probe = Stepper::new(&scheme::rk4(), StepParams::default().with_fudge(f)).unwrap();
        let StableDt::Finite {
            dt,
            recommended,
            limiting,
        } = probe
            .stable_dt(&spring, 0.0, &spring.initial_state())
            .unwrap()
        else {
            panic!("finite")
        };
        assert_eq!(number_after(&out, "fudge "), f, "{out}");
        assert_rel(number_after(&out, "largest stable Δt "), dt, PRINTED);
        assert_rel(
            number_after(&out, "spectrum at the start of each step) = "),
            recommended,
            PRINTED,
        );
        let key = "limiting eigenvalue λ = ";
        let lambda = &out[out.find(key).unwrap() + key.len()..];
        // `a+bi` or `a−bi` (the bound's limiting point may be either of a conjugate pair)
        let (re, im, sign) = match lambda.split_once('+') {
            Some((re, im)) if !re.is_empty() => (re, im, 1.0),
            _ => {
                let (re, im) = lambda.split_once('−').expect(&out);
                (re, im, -1.0)
            }
        };
        assert_rel(re.parse::<f64>().unwrap(), limiting.re, PRINTED);
        let im = &im[..im.find('i').unwrap()];
        assert_rel(sign * im.parse::<f64>().unwrap(), limiting.im, PRINTED);
        // the Δt used: the longest step is the recommended one
        let used = out
            .lines()
            .find(|l| l.starts_with("Δt used: "))
            .expect(&out);
        let range = used["Δt used: ".len()..].split(' ').next().unwrap();
        let longest: f64 = range.rsplit('–').next().unwrap().parse().unwrap();
        assert_rel(longest, recommended, PRINTED);
    }
}

#[test]
fn simulate_says_when_the_frames_clamp_a_fixed_dt() {
    let run = |dt: &str| {
        let o = run_cli(&[
            "simulate",
            "--scheme",
            "backward-euler",
            "--problem",
            "stiff-decay",
            "--dt",
            dt,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    for typed in ["1", "1.0", "2/2"] {
        let out = run(typed);
        let head = out.lines().next().unwrap();
        assert!(head.ends_with("10 frames 0.1 apart, Δt = 1"), "{head}");
        assert!(out.contains("Δt used: 0.1 (1 step per frame)"), "{out}");
        assert!(
            out.contains("longer than the frame interval 0.1, so every step is clamped"),
            "{out}"
        );
    }
    // a Δt that divides the frame is used as given
    let out = run("0.05");
    assert!(out.contains("Δt used: 0.05 (2 steps per frame)"), "{out}");
    assert!(out.contains("fixed Δt = 0.05, as given"), "{out}");
    assert!(
        !out.contains("clamped") && !out.contains("shortened"),
        "{out}"
    );
    // a stable bound longer than the frame: clamped the same way (the spring's is not)
    let sim = |problem: &str| {
        let o = run_cli(&["simulate", "--scheme", "rk4", "--problem", problem]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    let out = sim("logistic");
    assert!(out.contains("Δt used: 1 (1 step per frame)"), "{out}");
    assert!(
        out.contains("longer than the frame interval 1, so every step is clamped"),
        "{out}"
    );
    assert!(!sim("spring").contains("clamped"));
}

#[test]
fn simulate_prints_per_frame_steps_when_the_dt_varies() {
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "rk4",
        "--problem",
        "van-der-pol:mu=1",
        "--dt",
        "stable",
        "--frames",
        "4",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("Δt used: varies from frame to frame"), "{out}");
    let head = out
        .lines()
        .find(|l| l.trim_start().starts_with("frame"))
        .unwrap();
    assert!(head.contains("steps") && head.contains("Δt"), "{head}");
    let steps: u64 = out
        .lines()
        .filter(|l| l.trim_start().starts_with(char::is_numeric))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse::<u64>().unwrap())
        .sum();
    assert_eq!(steps as f64, number_after(&out, "\nsteps "), "{out}");
    // JSON: the same steps per frame
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "rk4",
        "--problem",
        "van-der-pol:mu=1",
        "--dt",
        "stable",
        "--frames",
        "4",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let json_steps: u64 = v["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["steps"].as_u64().unwrap())
        .sum();
    assert_eq!(json_steps, steps);
    assert!(v["dt_used"].is_null());
    assert!(v["dt_reason"].as_str().unwrap().contains("stability-based"));
}

#[test]
fn simulate_warns_when_a_run_is_inaccurate_or_diverging() {
    let sim = |args: &[&str]| {
        let mut a = vec!["simulate", "--problem", "spring"];
        a.extend_from_slice(args);
        let o = run_cli(&a);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        (stdout(&o), stderr(&o))
    };
    // the case: stable, errors 33–99 on a velocity of size 100
    let (out, err) = sim(&["--scheme", "rk4", "--dt", "stable"]);
    let max_error = out
        .lines()
        .filter(|l| l.trim_start().starts_with(char::is_numeric))
        .map(|l| l.split_whitespace().last().unwrap().parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert!(max_error > 33.0, "{out}");
    assert!(
        err.starts_with("warning: stable but inaccurate: max error "),
        "{err}"
    );
    assert_rel(number_after(&err, "max error "), max_error, 1e-3);
    let size = number_after(&err, "solution's size ");
    assert!((90.0..=100.0).contains(&size), "the velocity's size: {err}");
    assert!(!out.contains("warning"), "warnings go to stderr only");
    // an accurate run says nothing
    let (_, err) = sim(&["--scheme", "rk4", "--dt", "0.001"]);
    assert!(err.is_empty(), "{err}");
    // Forward Euler grows by √(1 + (ωΔt)²) per step: 2⁵⁰ after 100 steps
    let (_, err) = sim(&["--scheme", "forward-euler", "--dt", "0.01"]);
    assert!(err.starts_with("warning: diverging: |x| reaches "), "{err}");
    assert!(number_after(&err, "|x| reaches ") > 1e14, "{err}");
    // without an exact solution: the growth from the initial state
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "backward-euler",
        "--problem",
        "robertson",
        "--dt",
        "0.1",
    ]);
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
}

// ------------------------------------------------------------------ the work budget (issue 14)

#[test]
fn the_work_budget_bounds_stability_based_runs_that_the_step_cap_allows() {
    // Van der Pol at μ = 10⁶ with RK4 at the stability-based Δt needs ≈ 6·10⁶ steps (within the
    // step cap), each with a Jacobian: the work projection refuses it before the first step.
    let p = Problem::by_name("van-der-pol:mu=1e6").unwrap();
    let mut st = stepper(&scheme::rk4());
    let mut x = p.initial_state();
    let e = st
        .run_frames(&p, 0.0, &mut x, 2.5, 2, DtPolicy::Stable, |_, _, _| {})
        .unwrap_err();
    assert!(matches!(e, StepError::TooMuchWork { .. }), "{e}");
    assert!(st.stats().work() < 100, "refused at once: {:?}", st.stats());
    assert_eq!(st.stats().steps, 0);
    let m = e.to_string();
    assert!(
        m.contains("work budget") && m.contains("implicit scheme") && m.contains("stability-based"),
        "{m}"
    );
    // a stability-based run within it is not hurt: stiff-decay (λ = −1000) with RK4
    let p = Problem::by_name("stiff-decay").unwrap();
    let mut st = stepper(&scheme::rk4());
    let mut x = p.initial_state();
    st.run_frames(&p, 0.0, &mut x, 0.01, 5, DtPolicy::Stable, |_, _, _| {})
        .unwrap();
    assert!(st.stats().steps > 1000, "{:?}", st.stats());
    // a fixed Δt over the budget is known up front; under a small budget a run stops during it
    let st = stepper(&scheme::rk4());
    let e = st.check_fixed_dt(0.0, 1.0, 1e-7).unwrap_err();
    assert!(matches!(e, StepError::TooMuchWork { .. }), "{e}");
    st.check_fixed_dt(0.0, 1.0, 1e-6).unwrap();
    let params = StepParams::default().with_max_work(500);
    let p = Problem::by_name("van-der-pol").unwrap();
    let mut small = Stepper::new(&scheme::backward_euler(), params).unwrap();
    let mut x = p.initial_state();
    let e = small
        .run_frames(
            &p,
            0.0,
            &mut x,
            1.0,
            10,
            DtPolicy::Constant(0.001),
            |_, _, _| {},
        )
        .unwrap_err();
    assert!(
        matches!(e, StepError::TooMuchWork { limit: 500, .. }),
        "{e}"
    );
    assert!(small.stats().work() <= 500, "{:?}", small.stats());
    // a Δt below the resolution of any count says so plainly
    let e = stepwise::integrate::frames::check_step_budget(0.0, 1.0, 1e-320, 100).unwrap_err();
    assert!(e.to_string().contains("more than 1e308 steps"), "{e}");
}
