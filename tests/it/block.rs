//! Block evaluation and the block-wise explicit stepper (`integrate::block`), the vectorised
//! field interface (`particles::Field::velocity_lanes`), on the ABC flow as a user writes it
//! (`examples/abc-advection/field.rs`).

#[path = "../../examples/abc-advection/field.rs"]
mod field;

use field::{Abc, DT, initial_positions, rk4_scalar};
use stepwise::error::StepError;
use stepwise::integrate::block::{BlockRk, ParticleVelocity, Particles};
use stepwise::integrate::{DtPolicy, StepParams, Stepper, System};
use stepwise::particles::{CurlNoise, Field, Plume, Vortex};
use stepwise::scheme::{self, Scheme};
use stepwise::simd::F64x8;

fn block_stepper(s: &Scheme) -> Stepper {
    Stepper::with_method(Box::new(BlockRk::new(s).unwrap()), StepParams::default()).unwrap()
}

/// `steps` steps of Δt through the controller (one frame).
fn advance<S: System>(st: &mut Stepper, sys: &S, x: &mut [f64], steps: usize) {
    let end = steps as f64 * DT;
    let mut t = 0.0;
    st.advance_to(sys, &mut t, x, end, end, DtPolicy::Constant(DT))
        .unwrap();
    assert_eq!(t, end);
}

#[test]
fn block_rk4_on_the_user_abc_field_equals_the_scalar_reference_to_1e_12() {
    // 2100 particles: three rayon chunks, the last block partly padded.
    let (n, steps) = (2100, 50);
    let x0 = initial_positions(n);
    let mut x = x0.clone();
    let mut st = block_stepper(&scheme::rk4());
    advance(&mut st, &Particles::new(Abc, n), &mut x, steps);
    assert_eq!(st.stats().steps, steps as u64);
    assert_eq!(st.stats().v_evaluations, 4 * steps as u64);
    // the independent reference: scalar RK4 with the library's sin/cos, particle by particle
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let mut p = [x0[3 * i], x0[3 * i + 1], x0[3 * i + 2]];
        for s in 0..steps {
            p = rk4_scalar(s as f64 * DT, DT, p);
        }
        for c in 0..3 {
            worst = worst.max((x[3 * i + c] - p[c]).abs());
        }
    }
    assert!(worst <= 1e-12, "largest difference {worst:e}");
    // the particles did move (a few tenths over 0.5 s)
    let moved = x
        .iter()
        .zip(&x0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.1, "{moved}");
}

#[test]
fn block_rk_is_bit_identical_on_one_and_two_threads() {
    let n = 3000;
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut x = initial_positions(n);
        pool.install(|| {
            advance(
                &mut block_stepper(&scheme::rk4()),
                &Particles::new(Abc, n),
                &mut x,
                7,
            )
        });
        x
    };
    let (a, b) = (run(1), run(2));
    assert!(a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()));
}

/// A velocity with only the scalar method (the default lanes call it lane by lane), depending
/// on the particle index: `v = −(1 + i/10) x + sin(t)` per component, two components.
struct Decay;
impl ParticleVelocity for Decay {
    fn width(&self) -> usize {
        2
    }
    fn velocity_of(&self, t: f64, i: usize, x: &[f64], v: &mut [f64]) {
        let rate = 1.0 + 0.1 * i as f64;
        v[0] = -rate * x[0] + t.sin();
        v[1] = -rate * x[1] * x[0];
    }
}

fn five_stage() -> Scheme {
    // an explicit 5-stage tableau with five nonzero weights (the update takes two passes in
    // the whole-state stepper)
    let text = "a = [[0,0,0,0,0],[0.2,0,0,0,0],[0.1,0.3,0,0,0],[0.3,-0.2,0.6,0,0],[0.1,0.2,0.3,0.1,0]]\n\
                b = [0.1, 0.2, 0.3, 0.25, 0.15]\n";
    scheme::from_toml_str(text, "five").unwrap()
}

#[test]
fn block_rk_with_the_scalar_default_equals_the_whole_state_stepper_bit_for_bit() {
    let n = 29; // not a multiple of the lane count: a padded last block
    let x0: Vec<f64> = (0..2 * n).map(|i| 0.5 + 0.01 * i as f64).collect();
    for s in [
        scheme::forward_euler(),
        scheme::heun(),
        scheme::rk3(),
        scheme::rk4(),
        five_stage(),
    ] {
        let sys = Particles::new(Decay, n);
        let (mut a, mut b) = (x0.clone(), x0.clone());
        let mut blk = block_stepper(&s);
        let mut whole = Stepper::new(&s, StepParams::default()).unwrap();
        advance(&mut blk, &sys, &mut a, 13);
        advance(&mut whole, &sys, &mut b, 13);
        assert_eq!(blk.stats(), whole.stats(), "{}", s.id());
        assert!(
            a.iter().zip(&b).all(|(p, q)| p.to_bits() == q.to_bits()),
            "{}: {a:?} vs {b:?}",
            s.id()
        );
    }
}

#[test]
fn block_rk_lands_on_every_frame_like_the_whole_state_stepper() {
    let sys = Particles::new(Abc, 40);
    let x0 = initial_positions(40);
    let frames = |st: &mut Stepper| {
        let mut seen = Vec::new();
        let mut x = x0.clone();
        st.run_frames(
            &sys,
            0.0,
            &mut x,
            1.0 / 24.0,
            12,
            DtPolicy::Constant(0.01),
            |k, t, _| seen.push((k, t)),
        )
        .unwrap();
        (seen, st.stats().steps)
    };
    let (blk, nb) = frames(&mut block_stepper(&scheme::rk4()));
    let (whole, nw) = frames(&mut Stepper::new(&scheme::rk4(), StepParams::default()).unwrap());
    assert_eq!(blk, whole);
    assert_eq!(nb, nw);
    for (k, t) in blk {
        assert_eq!(t, 0.0 + k as f64 * (1.0 / 24.0));
    }
    // 5 steps per frame of 1/24 s at Δt = 0.01 (the half-remainder rule splits the last)
    assert_eq!(nb, 12 * 5);
}

/// `v = x²` per particle: blows up in finite time (x₀ = 2 at t = 0.5).
struct Blowup;
impl ParticleVelocity for Blowup {
    fn width(&self) -> usize {
        1
    }
    fn velocity_of(&self, _t: f64, _i: usize, x: &[f64], v: &mut [f64]) {
        v[0] = x[0] * x[0] * x[0] * x[0];
    }
}

#[test]
fn a_non_finite_step_stops_with_the_last_good_state() {
    let n = 20;
    let mut x: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
    let mut st = block_stepper(&scheme::rk4());
    let sys = Particles::new(Blowup, n);
    let mut t = 0.0;
    let mut last = x.clone();
    let err = loop {
        last.copy_from_slice(&x);
        match st.step(&sys, &mut t, &mut x, 1.0) {
            Ok(()) => continue,
            Err(e) => break e,
        }
    };
    assert!(matches!(err, StepError::NonFiniteState { .. }), "{err}");
    assert_eq!(x, last);
    assert!(x.iter().all(|v| v.is_finite()));
}

#[test]
fn block_rk_refuses_implicit_schemes_and_systems_without_blocks() {
    let e = BlockRk::new(&scheme::backward_euler()).unwrap_err();
    assert!(e.to_string().contains("explicit tableaux only"), "{e}");
    let p: stepwise::study::problems::Problem = "decay".parse().unwrap();
    let mut st = block_stepper(&scheme::rk4());
    let (mut t, mut x) = (0.0, p.initial_state());
    let e = st.step(&p, &mut t, &mut x, 0.1).unwrap_err();
    assert!(e.to_string().contains("independent particles"), "{e}");
    assert_eq!(t, 0.0);
}

/// A user field with a vectorised `velocity_lanes`: u = (sin y · cos z, e^{−x²}, t).
#[derive(Debug)]
struct Swirl;
impl Field for Swirl {
    fn name(&self) -> &'static str {
        "swirl"
    }
    fn velocity_at(&self, x: [f64; 3], t: f64) -> [f64; 3] {
        let (sy, _) = stepwise::simd::sin_cos(x[1]);
        let (_, cz) = stepwise::simd::sin_cos(x[2]);
        [sy * cz, stepwise::simd::exp(-(x[0] * x[0])), t]
    }
    fn jacobian_bound(&self) -> f64 {
        2.0
    }
    #[inline(always)]
    fn velocity_lanes(&self, t: F64x8, x: [F64x8; 3]) -> [F64x8; 3] {
        [x[1].sin() * x[2].cos(), (-(x[0] * x[0])).exp(), t]
    }
}

#[test]
fn field_batches_equal_point_by_point_evaluation_bit_for_bit() {
    let fields: Vec<Box<dyn Field>> = vec![
        Box::new(Swirl),
        Box::new(CurlNoise::new(0.7, 0.35, 2, 4, 1.0, 3)),
        Box::new(Vortex {
            center: [0.1, 0.0, 0.0],
            axis: [0.0, 0.0, 1.0],
            strength: 2.0,
            core: 0.5,
        }),
        Box::new(Plume {
            center: [0.0; 3],
            radius: 0.4,
            rise: 1.5,
        }),
    ];
    let n = 77;
    let pos: Vec<f64> = (0..3 * n).map(|i| (0.37 * i as f64).sin() * 2.0).collect();
    let t: Vec<f64> = (0..n).map(|i| 0.01 * i as f64).collect();
    for f in &fields {
        let mut out = vec![0.25; 3 * n];
        f.add_velocity(&t, &pos, &mut out);
        let soa: [Vec<f64>; 3] = std::array::from_fn(|c| (0..n).map(|i| pos[3 * i + c]).collect());
        let mut o: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.25; n]);
        let [ox, oy, oz] = &mut o;
        f.add_velocity_soa(&t, [&soa[0], &soa[1], &soa[2]], [ox, oy, oz]);
        for i in 0..n {
            let u = f.velocity_at([pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]], t[i]);
            for c in 0..3 {
                let want = (0.25 + u[c]).to_bits();
                assert_eq!(out[3 * i + c].to_bits(), want, "{} point {i}", f.name());
                assert_eq!(o[c][i].to_bits(), want, "{} soa point {i}", f.name());
            }
        }
    }
}
