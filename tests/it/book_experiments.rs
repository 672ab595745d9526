//! The book's experiments, checked independently of the code that the book quotes: RK3 against
//! TVD-RK3 on Burgers (hand-written stage formulas against the `Stepper`), and zero stability
//! against absolute stability for Forward Euler on a rotation.

use stepwise::integrate::System;
use stepwise::study::tvd::{
    LimitedBurgers, ROUND_OFF, StepExperiment, run, step_profile, total_variation,
};

fn axpy(x: &[f64], terms: &[(f64, &[f64])]) -> Vec<f64> {
    let mut y = x.to_vec();
    for (c, k) in terms {
        for (yi, ki) in y.iter_mut().zip(k.iter()) {
            *yi += c * ki;
        }
    }
    y
}

/// Kutta's RK3 written out (c = 0, ½, 1; a₃₁ = −1, a₃₂ = 2; b = 1/6, 2/3, 1/6).
fn kutta_step(sys: &LimitedBurgers, u: &[f64], h: f64) -> Vec<f64> {
    let n = u.len();
    let l = |x: &[f64]| {
        let mut v = vec![0.0; n];
        sys.velocity(0.0, x, &mut v);
        v
    };
    let k1 = l(u);
    let k2 = l(&axpy(u, &[(0.5 * h, &k1)]));
    let k3 = l(&axpy(u, &[(-h, &k1), (2.0 * h, &k2)]));
    axpy(u, &[(h / 6.0, &k1), (2.0 * h / 3.0, &k2), (h / 6.0, &k3)])
}

/// TVD-RK3 as Forward Euler steps and convex averages (Shu–Osher).
fn shu_osher_step(sys: &LimitedBurgers, u: &[f64], h: f64) -> Vec<f64> {
    let n = u.len();
    let fe = |x: &[f64]| {
        let mut v = vec![0.0; n];
        sys.velocity(0.0, x, &mut v);
        axpy(x, &[(h, &v)])
    };
    let y1 = fe(u);
    let f1 = fe(&y1);
    let y2: Vec<f64> = (0..n).map(|i| 0.75 * u[i] + 0.25 * f1[i]).collect();
    let f2 = fe(&y2);
    (0..n).map(|i| u[i] / 3.0 + 2.0 / 3.0 * f2[i]).collect()
}

#[test]
fn tvd_experiment_matches_hand_written_stages() {
    let exp = StepExperiment::default();
    let h = exp.dt();
    for (scheme, step) in [
        (
            stepwise::scheme::rk3(),
            kutta_step as fn(&LimitedBurgers, &[f64], f64) -> Vec<f64>,
        ),
        (stepwise::scheme::tvd_rk3(), shu_osher_step),
    ] {
        let r = run(&scheme, &exp).unwrap();
        let mut u = step_profile(exp.system.cells);
        for n in 0..exp.steps {
            u = step(&exp.system, &u, h);
            let tv = total_variation(&u);
            assert!(
                (tv - r.total_variation[n + 1]).abs() < 1e-12,
                "{} step {}: TV {tv} vs {}",
                scheme.id(),
                n + 1,
                r.total_variation[n + 1]
            );
        }
        let diff = u
            .iter()
            .zip(&r.profile)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-12, "{}: profiles differ by {diff}", scheme.id());
    }
}

#[test]
fn rk3_makes_new_extrema_where_forward_euler_and_tvd_rk3_do_not() {
    let exp = StepExperiment::default();
    let fe = run(&stepwise::scheme::forward_euler(), &exp).unwrap();
    let rk3 = run(&stepwise::scheme::rk3(), &exp).unwrap();
    let tvd = run(&stepwise::scheme::tvd_rk3(), &exp).unwrap();
    // Forward Euler is TVD at this step: the premise of the SSP guarantee holds here.
    assert!(
        fe.max_tv_increase() <= ROUND_OFF,
        "{}",
        fe.max_tv_increase()
    );
    assert_eq!(fe.first_new_extremum(ROUND_OFF), None);
    // TVD-RK3 inherits it.
    assert!(
        tvd.max_tv_increase() <= ROUND_OFF,
        "{}",
        tvd.max_tv_increase()
    );
    assert_eq!(tvd.first_new_extremum(ROUND_OFF), None);
    assert!(tvd.overshoot() <= ROUND_OFF);
    // RK3 does not: its TV grows and u leaves [−1, 1], by far more than round-off.
    assert!(rk3.max_tv_increase() > 1e-4, "{}", rk3.max_tv_increase());
    assert!(rk3.overshoot() > 5e-5, "{}", rk3.overshoot());
    assert_eq!(rk3.first_new_extremum(ROUND_OFF), Some(3));
    // At a smaller step RK3 is TVD too: the difference is about the step, not a bug in RK3.
    let small = StepExperiment { cfl: 0.5, ..exp };
    let rk3_small = run(&stepwise::scheme::rk3(), &small).unwrap();
    assert!(rk3_small.max_tv_increase() <= ROUND_OFF);
    // On the linear test equation the two methods are the same map: same R(z).
    let r = |s: stepwise::scheme::Scheme| {
        stepwise::analysis::StabilityFunction::from_tableau(s.tableau())
    };
    let (a, b) = (r(stepwise::scheme::rk3()), r(stepwise::scheme::tvd_rk3()));
    for z in [-0.5, -1.0, -2.5] {
        let z = num_complex::Complex64::new(z, 0.3);
        assert!((a.amplification(z) - b.amplification(z)).norm() < 1e-14);
    }
}

#[test]
fn forward_euler_on_rotation_converges_yet_grows_without_bound() {
    let fe = stepwise::scheme::forward_euler();
    let i = num_complex::Complex64::new(0.0, 1.0);
    let exact = i.exp();
    // Convergence at t = 1: halving Δt halves the error (first order) ...
    let err = |steps: usize| {
        let dt = 1.0 / steps as f64;
        let rows = stepwise::blowup::run(&fe, i, dt, steps).unwrap();
        rows.last().unwrap().error
    };
    let mut prev = err(10);
    for steps in [20, 40, 80, 160, 320, 640, 1280] {
        let e = err(steps);
        assert!((prev / e - 2.0).abs() < 0.2, "{steps}: ratio {}", prev / e);
        prev = e;
    }
    // ... against the closed form: x_n = (1 + iΔt)ⁿ.
    let x = num_complex::Complex64::new(1.0, 1.0 / 1280.0).powu(1280);
    assert!(((x - exact).norm() - err(1280)).abs() < 1e-12);
    // |x_n| at t = 1 is (1 + Δt²)^(n/2) ≤ e^(Δt/2): bounded as Δt → 0 (zero stability).
    for steps in [10usize, 100, 1000] {
        let dt = 1.0 / steps as f64;
        let growth = (1.0 + dt * dt).powf(steps as f64 / 2.0);
        assert!(growth <= (dt / 2.0).exp() + 1e-15);
    }
    // At fixed Δt = 0.01 the amplitude grows like e^(Δt t/2): ≈ e^5 = 148 by t = 1000.
    let rows = stepwise::blowup::run(&fe, i, 0.01, 100_000).unwrap();
    let amp = match rows.last().unwrap().x {
        stepwise::blowup::Value::Complex { re, im } => re.hypot(im),
        stepwise::blowup::Value::Real(x) => x.abs(),
    };
    let predicted = (1.0f64 + 1e-4).powf(50_000.0);
    assert!((amp / predicted - 1.0).abs() < 1e-9, "{amp} vs {predicted}");
    assert!((amp - 148.4).abs() < 0.1, "{amp}");
}

/// Van der Pol (μ = 1000), Backward Euler at Δt = 0.1 to t = 5 as `stability-plot simulate`
/// runs it (10 frames): with and without the line search both finish, both reject steps, and
/// their final states disagree (Newton finds different roots of the step equations).
#[test]
fn van_der_pol_runs_finish_with_rejected_steps_and_disagree_with_and_without_line_search() {
    use stepwise::integrate::{DtPolicy, StepParams, Stepper};
    use stepwise::study::problems::Problem;
    let vdp: Problem = "van-der-pol:mu=1000".parse().unwrap();
    let mut runs = Vec::new();
    for line_search in [true, false] {
        let params = StepParams::default().with_line_search(line_search);
        let mut s = Stepper::new(&stepwise::scheme::backward_euler(), params).unwrap();
        let (mut t, mut x) = (0.0, vdp.initial_state());
        for k in 1..=10 {
            let t_frame = 0.5 * k as f64;
            s.advance_to(&vdp, &mut t, &mut x, t_frame, 0.5, DtPolicy::Constant(0.1))
                .unwrap();
        }
        assert!(x.iter().all(|v| v.is_finite()));
        runs.push((*s.stats(), x));
    }
    let ((with, x_with), (without, x_without)) = (&runs[0], &runs[1]);
    assert!(with.rejected_steps > 0 && without.rejected_steps > 0);
    assert!(with.line_search_backtracks > 0);
    assert_eq!(without.line_search_backtracks, 0);
    assert!(
        (x_with[0] - x_without[0]).abs() > 0.1,
        "{x_with:?} vs {x_without:?}"
    );
}

#[test]
fn zero_stability_figure_data_is_the_closed_form() {
    use stepwise::plot::zero_stability::{FIXED_DTS, T_LONG, convergence_data, long_run_data};
    for (dt, pts) in long_run_data().unwrap() {
        assert!(FIXED_DTS.contains(&dt));
        let &(t, ln_amp) = pts.last().unwrap();
        assert!((t - T_LONG).abs() <= dt);
        // |1 + iΔt|^n = (1 + Δt²)^(n/2)
        let n = (t / dt).round();
        assert!(
            (ln_amp - 0.5 * n * (1.0 + dt * dt).ln()).abs() < 1e-9,
            "{dt}"
        );
    }
    let conv = convergence_data().unwrap();
    for w in conv.windows(2) {
        assert!((w[0].1 / w[1].1 - 2.0).abs() < 0.05, "first order: {w:?}");
    }
}
