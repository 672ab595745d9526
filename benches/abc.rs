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

use field::{DT, initial_positions, step_lanes, step_plain, step_stepper};
use std::hint::black_box;
use std::time::Instant;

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
        "block" => step_stepper(&mut x, steps, true).unwrap(),
        "stepper" => step_stepper(&mut x, steps, false).unwrap(),
        "plain" => step_plain(&mut x, steps),
        "lanes" => step_lanes(&mut soa, steps),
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
