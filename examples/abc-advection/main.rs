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
use field::{checksum, initial_positions, step_lanes, step_plain, step_stepper};
use std::process::ExitCode;
use std::time::Instant;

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
    let n = args.n;
    // the hand-vectorised loop keeps its coordinates as three arrays (converted untimed)
    let mut soa: [Vec<f64>; 3] = if args.method == Method::Lanes {
        std::array::from_fn(|c| (0..n).map(|i| x[3 * i + c]).collect())
    } else {
        Default::default()
    };
    let start = Instant::now();
    let run = pool.install(|| match args.method {
        Method::Block => step_stepper(&mut x, args.steps, true),
        Method::Stepper => step_stepper(&mut x, args.steps, false),
        Method::Plain => {
            step_plain(&mut x, args.steps);
            Ok(())
        }
        Method::Lanes => {
            step_lanes(&mut soa, args.steps);
            Ok(())
        }
    });
    let secs = start.elapsed().as_secs_f64();
    if args.method == Method::Lanes {
        for i in 0..n {
            for c in 0..3 {
                x[3 * i + c] = soa[c][i];
            }
        }
    }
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
