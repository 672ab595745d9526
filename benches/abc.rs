//! The ABC advection workload (issue 16): N particles in a four-mode, time-varying ABC flow
//! (24 sin/cos per evaluation), RK4 with Δt = 0.01. The field is the user's
//! (`examples/abc-advection/field.rs`, public API only). Contestants, alternated in rounds:
//!
//! * `block`: `Particles<Abc>` stepped by `BlockRk` through the `Stepper`'s frame controller
//!   (the public API);
//! * `stepper`: the same system through the ordinary explicit RK4 method (whole-state stage
//!   buffers, the velocity still evaluated in lanes);
//! * `plain`: a plain scalar loop with the library's `sin_cos`;
//! * `lanes`: a hand-vectorised loop with the same SIMD library (`stepwise::simd::F64x8`);
//! * `C`: the vectorised C anchor (`benches/anchor/abc.c`, glibc libmvec), when the
//!   environment variable `ABC_ANCHOR` names its binary (one thread).
//!
//! Run: `cargo bench --bench abc` (`ABC_ROUNDS`, default 3, sets the rounds; the N = 10⁶ runs
//! take 10 steps, the N = 10⁵ runs 100). Prints particle-steps/s (median over the rounds) and
//! the ratios within the same run; peak memory per particle is printed by the
//! `abc-advection` example (`--method`), one process per contestant.

#[path = "../examples/abc-advection/field.rs"]
mod field;

use field::{Abc, DT, initial_positions, rk4_scalar, velocity_lanes};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use stepwise::integrate::block::{BlockRk, Particles};
use stepwise::integrate::{DtPolicy, StepParams, Stepper};
use stepwise::simd::{F64x8, LANES, dispatch};

fn run_stepper(x: &mut [f64], steps: usize, block: bool) {
    let scheme = stepwise::scheme::rk4();
    let mut st = if block {
        Stepper::with_method(
            Box::new(BlockRk::new(&scheme).unwrap()),
            StepParams::default(),
        )
    } else {
        Stepper::new(&scheme, StepParams::default())
    }
    .unwrap();
    let sys = Particles::new(Abc, x.len() / 3);
    let end = steps as f64 * DT;
    let mut t = 0.0;
    st.advance_to(&sys, &mut t, x, end, end, DtPolicy::Constant(DT))
        .unwrap();
    assert_eq!(st.stats().steps, steps as u64);
}

fn run_plain(x: &mut [f64], steps: usize) {
    for s in 0..steps {
        let t = s as f64 * DT;
        x.par_chunks_mut(3 * 1024).for_each(|c| {
            for p in c.chunks_exact_mut(3) {
                let q = rk4_scalar(t, DT, [p[0], p[1], p[2]]);
                p.copy_from_slice(&q);
            }
        });
    }
}

#[inline(always)]
fn lanes_chunk(t: f64, c: [&mut [f64]; 3]) {
    let [cx, cy, cz] = c;
    let n = cx.len();
    let h = DT;
    for b in (0..n).step_by(LANES) {
        let live = LANES.min(n - b);
        let load = |v: &[f64]| F64x8::from_fn(|l| v[b + l.min(live - 1)]);
        let p = [load(cx), load(cy), load(cz)];
        let add = |q: [F64x8; 3], s: f64, k: [F64x8; 3]| {
            [q[0] + s * k[0], q[1] + s * k[1], q[2] + s * k[2]]
        };
        let k1 = velocity_lanes(t, p);
        let k2 = velocity_lanes(t + 0.5 * h, add(p, 0.5 * h, k1));
        let k3 = velocity_lanes(t + 0.5 * h, add(p, 0.5 * h, k2));
        let k4 = velocity_lanes(t + h, add(p, h, k3));
        let out: [F64x8; 3] = std::array::from_fn(|i| {
            p[i] + h / 6.0 * k1[i] + h / 3.0 * k2[i] + h / 3.0 * k3[i] + h / 6.0 * k4[i]
        });
        for l in 0..live {
            cx[b + l] = out[0].0[l];
            cy[b + l] = out[1].0[l];
            cz[b + l] = out[2].0[l];
        }
    }
}

/// Structure-of-arrays coordinates, stepped in lanes (the conversion is outside the timing).
fn run_lanes(soa: &mut [Vec<f64>; 3], steps: usize) {
    for s in 0..steps {
        let t = s as f64 * DT;
        let [sx, sy, sz] = soa;
        sx.par_chunks_mut(1024)
            .zip(sy.par_chunks_mut(1024))
            .zip(sz.par_chunks_mut(1024))
            .for_each(|((cx, cy), cz)| {
                dispatch(
                    #[inline(always)]
                    || lanes_chunk(t, [cx, cy, cz]),
                )
            });
    }
}

/// Particle-steps per second of one timed run of `name`.
fn rate(name: &str, n: usize, steps: usize, threads: usize) -> f64 {
    if name == "C" {
        return anchor(n, steps).unwrap_or(f64::NAN);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut x = initial_positions(n);
    let mut soa: [Vec<f64>; 3] = std::array::from_fn(|c| (0..n).map(|i| x[3 * i + c]).collect());
    let start = Instant::now();
    pool.install(|| match name {
        "block" => run_stepper(&mut x, steps, true),
        "stepper" => run_stepper(&mut x, steps, false),
        "plain" => run_plain(&mut x, steps),
        "lanes" => run_lanes(&mut soa, steps),
        _ => unreachable!(),
    });
    let secs = start.elapsed().as_secs_f64();
    black_box((&x, &soa));
    (n * steps) as f64 / secs
}

/// The C anchor's rate, from its last line, when `ABC_ANCHOR` names its binary.
fn anchor(n: usize, steps: usize) -> Option<f64> {
    let bin = std::env::var_os("ABC_ANCHOR")?;
    let out = std::process::Command::new(bin)
        .args([n.to_string(), steps.to_string()])
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let last = text.lines().last()?;
    last.split_whitespace().nth(1)?.parse().ok()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` runs this too, with no `--bench`:
    // then one tiny round checks that everything runs.
    let quick = !std::env::args().any(|a| a == "--bench");
    let rounds: usize = std::env::var("ABC_ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(3)
        .max(1);
    let have_anchor = std::env::var_os("ABC_ANCHOR").is_some();
    println!(
        "abc: RK4, dt = {DT}, dispatch: {}",
        stepwise::simd::instruction_set()
    );
    let sizes: &[(usize, usize)] = if quick {
        &[(1000, 2)]
    } else {
        &[(100_000, 100), (1_000_000, 10)]
    };
    for &(n, steps) in sizes {
        for threads in [1usize, 2] {
            let mut names = vec!["block", "stepper", "plain", "lanes"];
            if have_anchor && threads == 1 {
                names.push("C");
            }
            let mut rates = vec![Vec::new(); names.len()];
            for _ in 0..if quick { 1 } else { rounds } {
                for (k, name) in names.iter().enumerate() {
                    rates[k].push(rate(name, n, steps, threads));
                }
            }
            let med: Vec<f64> = rates.into_iter().map(median).collect();
            let block = med[0];
            for (name, r) in names.iter().zip(&med) {
                println!(
                    "N = {n:>7}, {steps:>3} steps, {threads} thread(s): {name:<8} {:>8.3} M particle-steps/s  block/{name} = {:.2}",
                    r / 1e6,
                    block / r
                );
            }
        }
    }
}
