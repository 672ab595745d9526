//! ABC-flow advection, `dx/dt = u(x, t)` for N particles with RK4 (Δt = 0.01), the field
//! defined as a user would (`field.rs`, outside the crate) and stepped through the public API:
//! `integrate::block::{Particles, BlockRk}` under the `Stepper`'s frame controller.
//!
//! ```text
//! cargo run --release --example abc-advection -- --n 100000 --steps 100 --threads 1
//! ```
//!
//! The last line is `particle-steps/s X checksum C` (C the sum of the final coordinates, 17
//! significant digits), so the run can be timed against other programs (the C anchor in
//! `benches/anchor/` prints the same line). `--method` picks the contestant: `block` (the
//! default), `stepper` (the same system through the ordinary explicit RK4 method, with
//! whole-state stage buffers), `plain` (a scalar loop with the library's `sin_cos`) or `lanes`
//! (a hand-vectorised loop with the crate's `F64x8`). The line before reports the peak
//! resident memory (Linux `VmHWM`) per particle.

mod field;

use clap::{Parser, ValueEnum};
use field::{Abc, DT, checksum, initial_positions, rk4_scalar, velocity_lanes};
use rayon::prelude::*;
use std::process::ExitCode;
use std::time::Instant;
use stepwise::integrate::block::{BlockRk, Particles};
use stepwise::integrate::{DtPolicy, StepParams, Stepper};
use stepwise::simd::{F64x8, LANES, dispatch};

/// The most particles a run may ask for (≈ 1 GB of state and its copy).
const MAX_N: usize = 20_000_000;
/// The most steps a run may ask for.
const MAX_STEPS: usize = 1_000_000;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Method {
    /// `BlockRk` (RK4 a block of particles at a time) through the `Stepper`.
    Block,
    /// The ordinary explicit RK4 method through the `Stepper` (whole-state stage buffers).
    Stepper,
    /// A plain scalar loop with the library's `sin_cos`.
    Plain,
    /// A hand-vectorised loop with `stepwise::simd::F64x8`.
    Lanes,
}

/// ABC-flow advection with RK4, Δt = 0.01.
#[derive(Debug, Parser)]
#[command(name = "abc-advection")]
struct Args {
    /// Number of particles (1 to 20 000 000).
    #[arg(long, default_value_t = 100_000)]
    n: usize,
    /// Number of RK4 steps of Δt = 0.01 (1 to 1 000 000).
    #[arg(long, default_value_t = 100)]
    steps: usize,
    /// Worker threads (1 to 256).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Which implementation steps the particles.
    #[arg(long, value_enum, default_value_t = Method::Block)]
    method: Method,
}

/// The plain loop: every particle stepped by scalar RK4 with the library's `sin_cos`.
fn plain(x: &mut [f64], steps: usize) {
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

/// The hand-vectorised loop: RK4 on [`F64x8`] lanes of structure-of-arrays coordinates.
fn lanes(x: &mut [f64], steps: usize) {
    let n = x.len() / 3;
    let mut soa: [Vec<f64>; 3] = std::array::from_fn(|c| (0..n).map(|i| x[3 * i + c]).collect());
    for s in 0..steps {
        let t = s as f64 * DT;
        let [sx, sy, sz] = &mut soa;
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
    for i in 0..n {
        for c in 0..3 {
            x[3 * i + c] = soa[c][i];
        }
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

/// Through the `Stepper`'s controller: one frame of `steps` steps of Δt.
fn stepper(x: &mut [f64], steps: usize, block: bool) -> Result<(), String> {
    let scheme = stepwise::scheme::rk4();
    let mut st = if block {
        let m = BlockRk::new(&scheme).map_err(|e| e.to_string())?;
        Stepper::with_method(Box::new(m), StepParams::default())
    } else {
        Stepper::new(&scheme, StepParams::default())
    }
    .map_err(|e| e.to_string())?;
    let sys = Particles::new(Abc, x.len() / 3);
    let end = steps as f64 * DT;
    let mut t = 0.0;
    st.advance_to(&sys, &mut t, x, end, end, DtPolicy::Constant(DT))
        .map_err(|e| e.to_string())?;
    if st.stats().steps != steps as u64 {
        return Err(format!(
            "took {} steps instead of {steps}",
            st.stats().steps
        ));
    }
    Ok(())
}

/// Peak resident memory in bytes (Linux `VmHWM`), if known.
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn main() -> ExitCode {
    let args = Args::parse();
    let bad = |what: &str| {
        eprintln!("abc-advection: {what}");
        ExitCode::from(2)
    };
    if !(1..=MAX_N).contains(&args.n) {
        return bad(&format!("--n must be 1 to {MAX_N}, not {}", args.n));
    }
    if !(1..=MAX_STEPS).contains(&args.steps) {
        return bad(&format!(
            "--steps must be 1 to {MAX_STEPS}, not {}",
            args.steps
        ));
    }
    if !(1..=256).contains(&args.threads) {
        return bad(&format!("--threads must be 1 to 256, not {}", args.threads));
    }
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("abc-advection: cannot start {} threads: {e}", args.threads);
            return ExitCode::from(1);
        }
    };
    let mut x = initial_positions(args.n);
    let start = Instant::now();
    let run = pool.install(|| match args.method {
        Method::Block => stepper(&mut x, args.steps, true),
        Method::Stepper => stepper(&mut x, args.steps, false),
        Method::Plain => {
            plain(&mut x, args.steps);
            Ok(())
        }
        Method::Lanes => {
            lanes(&mut x, args.steps);
            Ok(())
        }
    });
    let secs = start.elapsed().as_secs_f64();
    if let Err(e) = run {
        eprintln!("abc-advection: {e}");
        return ExitCode::from(1);
    }
    let rate = (args.n * args.steps) as f64 / secs;
    println!(
        "method {:?}, {} particles, {} steps, {} threads, {}",
        args.method,
        args.n,
        args.steps,
        args.threads,
        stepwise::simd::instruction_set()
    );
    if let Some(rss) = peak_rss() {
        println!(
            "peak RSS {:.1} MB ({:.1} B per particle; the positions are 24 B)",
            rss as f64 / 1e6,
            rss as f64 / args.n as f64
        );
    }
    println!("particle-steps/s {rate:.6e} checksum {:.16e}", checksum(&x));
    ExitCode::SUCCESS
}
