//! Splitting (symplectic) methods: stepping through the one controller (counters, frames),
//! convergence orders, the oscillator analysis against stepping, the energy study's claims and
//! Wright's varying-Δt experiment, and the CLI.

use crate::common::{run_cli, stderr, stdout};
use stepwise::analysis::Limit;
use stepwise::analysis::oscillator::{
    alternating_growth, amplification_matrix, spectral_radius, stability_bound,
};
use stepwise::integrate::{
    DtPolicy, Partition, SplittingMethod, StepParams, Stepper, System, method_by_spec,
};
use stepwise::scheme::{
    SplittingScheme, forest_ruth, splitting_catalogue, symplectic_euler, symplectic_euler_x,
    verlet, yoshida4,
};
use stepwise::study::energy::{
    EnergyProblem, Kepler, Oscillator, STUDY_PERIODS, WRIGHT_DTS, energy_run, wright_run,
};

fn stepper(s: SplittingScheme) -> Stepper {
    Stepper::with_method(Box::new(SplittingMethod::new(s)), StepParams::default()).unwrap()
}

const SPRING: Oscillator = Oscillator {
    omega: 1.0,
    gamma: 0.0,
};

#[test]
fn stability_bound_two_exact_for_verlet_and_both_symplectic_eulers() {
    for s in [verlet(), symplectic_euler(), symplectic_euler_x()] {
        let b = stability_bound(&s).finite().unwrap();
        assert!((b - 2.0).abs() <= 1e-12, "{}: {b}", s.id());
    }
    // Forest–Ruth: the first root of tr M = −2 of its degree-6 trace polynomial
    assert_eq!(
        stepwise::analysis::oscillator::trace_polynomial(&forest_ruth()).degree(),
        Some(6)
    );
    let fr = stability_bound(&forest_ruth()).finite().unwrap();
    assert!((fr - 1.573_401_947_43).abs() < 1e-10, "{fr}");
}

/// Largest |y| over `steps` steps of ωΔt = w on x'' = −x, and |y| after half and all of them.
fn run_at(s: &SplittingScheme, w: f64, steps: usize) -> (f64, f64, f64) {
    let mut st = stepper(s.clone());
    let (mut t, mut x) = (0.0, vec![1.0, 0.0]);
    let (mut top, mut half): (f64, f64) = (1.0, 0.0);
    for n in 1..=steps {
        st.step(&SPRING, &mut t, &mut x, w).unwrap();
        top = top.max(x[0].hypot(x[1]));
        if n == steps / 2 {
            half = x[0].hypot(x[1]);
        }
    }
    (top, half, x[0].hypot(x[1]))
}

#[test]
fn stepping_just_below_the_bound_stays_bounded_and_just_above_grows() {
    for s in [
        verlet(),
        symplectic_euler(),
        symplectic_euler_x(),
        forest_ruth(),
        yoshida4(),
    ] {
        let b = stability_bound(&s).finite().unwrap();
        let (below, _, _) = run_at(&s, b * (1.0 - 1e-6), 10_000);
        let (_, half, above) = run_at(&s, b * (1.0 + 1e-6), 10_000);
        // below: bounded by the eigenvector condition number (≈ 10³ this close to the bound)
        assert!(below < 1e4, "{} below: max |y| = {below}", s.id());
        // above: the growth the analysis predicts, measured from the stepping
        let rho = spectral_radius(&amplification_matrix(&s, b * (1.0 + 1e-6), 0.0));
        assert!(rho > 1.0 + 1e-4, "{}: ρ = {rho}", s.id());
        // (from the second half of the run: the first carries the start's projection)
        let measured = ((above / half).ln() / 5_000.0).exp();
        assert!(
            (measured - rho).abs() < 2e-4 * rho,
            "{}: measured {measured} vs ρ {rho}",
            s.id()
        );
        assert!(above > 1e8, "{} above: |y| = {above}", s.id());
    }
}

#[test]
fn one_step_equals_the_amplification_matrix() {
    // the stepping and the analysis agree entry by entry (damped too), in (ωx, v) variables
    for s in splitting_catalogue() {
        for (omega, gamma, dt) in [(1.0, 0.0, 0.3), (3.0, 0.0, 0.2), (2.0, 0.5, 0.1)] {
            let sys = Oscillator { omega, gamma };
            let m = amplification_matrix(&s, omega * dt, gamma * dt);
            for (j, start) in [[1.0 / omega, 0.0], [0.0, 1.0]].iter().enumerate() {
                let mut st = stepper(s.clone());
                let (mut t, mut x) = (0.0, start.to_vec());
                st.step(&sys, &mut t, &mut x, dt).unwrap();
                let y = [omega * x[0], x[1]];
                for i in 0..2 {
                    assert!(
                        (y[i] - m[i][j]).abs() < 1e-14,
                        "{} ω={omega} γ={gamma}: M[{i}][{j}] {} vs step {}",
                        s.id(),
                        m[i][j],
                        y[i]
                    );
                }
            }
        }
    }
}

#[test]
fn evaluations_per_step_are_counted_and_first_same_as_last_is_reused() {
    // (scheme, evaluations for 100 steps on the spring, on the damped oscillator)
    let want = [
        ("symplectic-euler", 100, 100),
        ("symplectic-euler-x", 100, 100),
        ("verlet", 101, 200),
        ("forest-ruth", 300, 300),
        ("yoshida4", 301, 400),
    ];
    for (s, (id, spring, damped)) in splitting_catalogue().into_iter().zip(want) {
        assert_eq!(s.id(), id);
        for (sys, expect) in [
            (SPRING, spring),
            (
                Oscillator {
                    omega: 1.0,
                    gamma: 0.1,
                },
                damped,
            ),
        ] {
            let mut st = stepper(s.clone());
            let (mut t, mut x) = (0.0, vec![1.0, 0.0]);
            for _ in 0..100 {
                st.step(&sys, &mut t, &mut x, 0.05).unwrap();
            }
            assert_eq!(st.stats().steps, 100, "{id}");
            assert_eq!(st.stats().v_evaluations, expect, "{id} γ = {}", sys.gamma);
        }
    }
}

#[test]
fn a_state_changed_between_steps_is_evaluated_again() {
    // reuse only at the very state: a kick after x was moved from outside must not use the old a
    let mut st = stepper(verlet());
    let (mut t, mut x) = (0.0, vec![1.0, 0.0]);
    st.step(&SPRING, &mut t, &mut x, 0.1).unwrap();
    let mut moved = x.clone();
    moved[0] += 0.5;
    let mut fresh = stepper(verlet());
    let (mut t2, mut y) = (t, moved.clone());
    fresh.step(&SPRING, &mut t2, &mut y, 0.1).unwrap();
    st.step(&SPRING, &mut t, &mut moved, 0.1).unwrap();
    assert_eq!(moved, y);
    assert_eq!(st.stats().v_evaluations, 4); // 2 + 2: no reuse across the change
}

#[test]
fn frames_land_exactly_through_the_one_controller() {
    let mut st = stepper(verlet());
    let frame = 1.0 / 24.0;
    let frames: Vec<_> = st
        .frames(
            &SPRING,
            0.0,
            vec![1.0, 0.0],
            frame,
            48,
            DtPolicy::Constant(0.01),
        )
        .collect::<Result<_, _>>()
        .unwrap();
    for f in &frames {
        assert_eq!(f.t.to_bits(), (f.index as f64 * frame).to_bits());
    }
    // the landing clamps change Δt per frame; the energy error stays Verlet-small
    let last = frames.last().unwrap();
    let e = SPRING.energy(&last.x);
    assert!((e - 0.5).abs() < 1e-4, "{e}");
    assert_eq!(
        st.stats().steps,
        frames.iter().map(|f| f.steps.steps).sum::<u64>()
    );
}

#[test]
fn a_system_without_partition_is_refused_clearly() {
    let p: stepwise::study::problems::Problem = "decay".parse().unwrap();
    let mut st = stepper(verlet());
    let (mut t, mut x) = (0.0, p.initial_state());
    let e = st.step(&p, &mut t, &mut x, 0.1).unwrap_err().to_string();
    assert!(
        e.contains("second-order system") && e.contains("verlet"),
        "{e}"
    );
    assert_eq!((t, x), (0.0, p.initial_state()));
    // and DtPolicy::Stable says why
    let e = st
        .advance_to(
            &SPRING,
            &mut 0.0,
            &mut [1.0, 0.0],
            1.0,
            1.0,
            DtPolicy::Stable,
        )
        .unwrap_err()
        .to_string();
    assert!(e.contains("no stability function"), "{e}");
}

/// A partition that does not fit the state is an error, not an out-of-bounds panic.
struct Lying;
impl System for Lying {
    fn dim(&self) -> usize {
        3
    }
    fn velocity(&self, _t: f64, _x: &[f64], out: &mut [f64]) {
        out.fill(0.0);
    }
    fn partition(&self) -> Option<Partition> {
        Some(Partition::mechanical(1))
    }
}

#[test]
fn a_partition_that_does_not_fit_is_an_error() {
    let mut st = stepper(verlet());
    let e = st
        .step(&Lying, &mut 0.0, &mut [1.0, 0.0, 0.0], 0.1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not fit its state of 3 entries"), "{e}");
}

/// Error at aphelion, t = π, on the Kepler orbit (e = 0.5): the exact state is
/// `(−1.5, 0, 0, −√(1/3))`. (Not at t = 2π: symplectic Euler is Verlet conjugated by a half
/// kick, and the conjugation's first-order error cancels at a whole period — it shows order 2
/// there.)
fn kepler_error(id: &str, steps: usize) -> f64 {
    let k = Kepler { eccentricity: 0.5 };
    let mut st = Stepper::with_method(method_by_spec(id).unwrap(), StepParams::default()).unwrap();
    let (mut t, mut x) = (0.0, k.initial_state());
    let half = std::f64::consts::PI;
    st.advance_to(
        &k,
        &mut t,
        &mut x,
        half,
        half,
        DtPolicy::Constant(half / steps as f64),
    )
    .unwrap();
    assert_eq!(st.stats().steps, steps as u64);
    let exact = [-1.5, 0.0, 0.0, -(1.0f64 / 3.0).sqrt()];
    x.iter()
        .zip(&exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn observed_orders_on_the_kepler_orbit() {
    for (id, order, n) in [
        ("symplectic-euler", 1.0, 4000),
        ("symplectic-euler-x", 1.0, 4000),
        ("verlet", 2.0, 2000),
        ("forest-ruth", 4.0, 400),
        ("yoshida4", 4.0, 400),
    ] {
        let (e1, e2) = (kepler_error(id, n), kepler_error(id, 2 * n));
        let p = (e1 / e2).log2();
        assert!(
            (p - order).abs() < 0.1,
            "{id}: observed order {p} ({e1:e}, {e2:e})"
        );
    }
}

#[test]
fn spring_energy_bounded_for_verlet_and_drifting_for_rk4_over_1e4_periods() {
    let v = energy_run(EnergyProblem::Spring, "verlet", STUDY_PERIODS).unwrap();
    assert!(v.frames as f64 * v.frame >= 1e4 * 2.0 * std::f64::consts::PI);
    assert_eq!(v.dt, 0.1); // ωΔt = 0.1
    assert!(
        v.max_error() <= 1.5 * v.first_frame_error(),
        "Verlet: max {} vs first period {}",
        v.max_error(),
        v.first_frame_error()
    );
    assert!(v.blew_up_in_frame.is_none());
    // every step counted: one evaluation per step plus the first kick
    assert_eq!(v.v_evaluations, v.steps + 1);
    assert_eq!(v.steps, v.frames as u64 * v.steps_per_frame);
    let r = energy_run(EnergyProblem::Spring, "rk4", STUDY_PERIODS).unwrap();
    assert!(r.drifts_monotonically(), "RK4 energy error not monotone");
    assert!(r.max_error() > 10.0 * r.first_frame_error());
    assert_eq!(r.v_evaluations, 4 * r.steps);
}

#[test]
fn kepler_energy_bounded_for_symplectic_methods_drifting_for_rk4_and_momentum_kept() {
    for id in ["verlet", "symplectic-euler", "forest-ruth"] {
        let run = energy_run(EnergyProblem::Kepler, id, STUDY_PERIODS).unwrap();
        assert!(
            run.max_error() <= 1.5 * run.first_frame_error(),
            "{id}: max {} vs first {}",
            run.max_error(),
            run.first_frame_error()
        );
        // angular momentum: exact for central forces, so only round-off, which grows at most
        // like a few ulps per step
        let bound = 4.0 * f64::EPSILON * run.steps as f64;
        assert!(
            run.max_angular_momentum_error() < bound,
            "{id}: |ΔL|/L = {} ≥ {bound}",
            run.max_angular_momentum_error()
        );
    }
    let rk4 = energy_run(EnergyProblem::Kepler, "rk4", STUDY_PERIODS).unwrap();
    assert!(rk4.drifts_monotonically(), "RK4 energy error not monotone");
    assert!(rk4.max_angular_momentum_error() > 1e3 * 4.0 * f64::EPSILON * rk4.steps as f64);
    let fe = energy_run(EnergyProblem::Kepler, "forward-euler", STUDY_PERIODS).unwrap();
    assert!(fe.blew_up_in_frame.is_some() || fe.max_error() > 0.1);
}

#[test]
fn wright_alternating_steps_grow_as_the_analysis_says_and_a_scalar_r_cannot() {
    let [a, b] = WRIGHT_DTS;
    assert!(a < 2.0 && b < 2.0);
    let rho = alternating_growth(&verlet(), a, b);
    assert!(rho > 1.8, "{rho}");
    let alt = wright_run("alt", "verlet", &[a, b], 40).unwrap();
    // after the transient, |y| grows by ρ per pair of steps
    let measured = (alt.norms[40] / alt.norms[20]).powf(1.0 / 10.0);
    assert!((measured - rho).abs() < 1e-6 * rho, "{measured} vs {rho}");
    for w in [a, b] {
        let c = wright_run("c", "verlet", &[w], 4000).unwrap();
        let top = c.norms.iter().copied().fold(0.0, f64::max);
        // Verlet keeps (ωx)²(1 − w²/4) + v² exactly; from (1, 0) that bounds |y| by 1
        assert!(top <= 1.0 + 1e-12, "ωΔt = {w}: |y| reaches {top}");
        let low = c.norms.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(
            low >= (1.0 - w * w / 4.0).sqrt() * (1.0 - 1e-12),
            "ωΔt = {w}: {low}"
        );
    }
    // RK4: the oscillator is a pair of scalar modes, |y| is multiplied by |R(iw)| ≤ 1 per step
    let rk = wright_run("rk", "rk4", &[a, b], 40).unwrap();
    for w in rk.norms.windows(2) {
        assert!(w[1] <= w[0] * (1.0 + 1e-15), "{} > {}", w[1], w[0]);
    }
}

#[test]
fn cli_info_simulate_and_energy_name_the_splitting_methods() {
    let o = run_cli(&["info", "--scheme", "verlet", "--scheme", "forest-ruth"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("tr M(w) = 2 - w^2"), "{out}");
    assert!(
        out.lines()
            .any(|l| l.starts_with("verlet") && l.contains("  2  ")),
        "{out}"
    );
    let o = run_cli(&["info", "--scheme", "splitting", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), 5);
    assert_eq!(arr[2]["id"], "verlet");
    assert_eq!(arr[2]["stability_bound"], 2.0);
    assert_eq!(arr[3]["order"], 4);
    // simulate steps the spring with Verlet
    let o = run_cli(&[
        "simulate",
        "--scheme",
        "leapfrog",
        "--problem",
        "spring:k=1",
        "--dt",
        "0.1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["scheme"], "verlet");
    // bad input: exit 2 with one clear line
    for (args, needle) in [
        (
            &[
                "simulate",
                "--scheme",
                "verlet",
                "--problem",
                "decay",
                "--dt",
                "0.1",
            ][..],
            "first order",
        ),
        (
            &[
                "simulate",
                "--scheme",
                "verlet",
                "--problem",
                "spring",
                "--dt",
                "stable",
            ][..],
            "ωΔt < 2",
        ),
        (
            &["region", "--scheme", "verlet"][..],
            "not a Runge–Kutta tableau",
        ),
        (&["energy", "--periods", "0"][..], "periods"),
        (
            &["info", "--scheme", "verlet", "--eigenvalue", "-1"][..],
            "--eigenvalue applies",
        ),
    ] {
        let o = run_cli(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(needle), "{args:?}: {e}");
        assert_eq!(e.trim().lines().count(), 1, "{args:?}: {e}");
    }
    let o = run_cli(&["energy", "--periods", "3", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 10);
}

#[test]
fn the_stability_interval_is_open_at_the_bound() {
    // at ωΔt = 2 exactly Verlet's M is a Jordan block (double eigenvalue −1): linear growth
    let m = amplification_matrix(&verlet(), 2.0, 0.0);
    assert_eq!(m, [[-1.0, 2.0], [0.0, -1.0]]);
    assert_eq!(stability_bound(&verlet()), Limit::Finite(2.0));
}
