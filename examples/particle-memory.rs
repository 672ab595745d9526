//! Peak memory and frame time of a particle world at N live particles.
//!
//! Builds a shipped scene's world (or the gravity-only world: `--scene gravity`, RK4, one
//! step per frame), adds N particles, steps the frames and prints the active attributes'
//! bytes, the storage's allocated bytes, the process's peak resident set (`VmHWM` of
//! `/proc/self/status`, Linux) against the budget `1.3 × attributes + 16 MB`, and the time of
//! each frame:
//!
//! ```text
//! cargo run --release --example particle-memory -- --scene scenes/campfire.toml --n 1000000 --frames 1 --threads 1
//! ```
//! The added particles are spread over a box inside the scene's region and are hot (1900 K),
//! so none dies in the first frames; they are made one at a time, so no whole-population
//! temporary inflates the peak.

use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;
use stepwise::integrate::DtPolicy;
use stepwise::particles::{Attribute, Gravity, ParticleWorld, Scene, SceneRng};
use stepwise::scheme::rk4;

struct Args {
    scene: String,
    n: usize,
    frames: u32,
    threads: usize,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        scene: "scenes/campfire.toml".into(),
        n: 1_000_000,
        frames: 1,
        threads: 1,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let value = it.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let number = |what: &str| {
            value
                .parse::<usize>()
                .map_err(|_| format!("{what} must be a whole number, got `{value}`"))
        };
        match flag.as_str() {
            "--scene" => a.scene = value.clone(),
            "--n" => a.n = number("--n")?,
            "--frames" => {
                a.frames = u32::try_from(number("--frames")?).map_err(|e| e.to_string())?
            }
            "--threads" => a.threads = number("--threads")?.max(1),
            _ => {
                return Err(format!(
                    "unknown option `{flag}` (options: --scene, --n, --frames, --threads)"
                ));
            }
        }
    }
    if a.n > 100_000_000 {
        return Err(format!("--n {} is more than 10⁸ particles", a.n));
    }
    Ok(a)
}

/// The process's peak resident set in bytes, from `/proc/self/status` (`None` elsewhere).
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The world of `args.scene` (errors: a bad scene, exit 2).
fn world(args: &Args) -> Result<ParticleWorld, String> {
    if args.scene == "gravity" {
        let mut w = ParticleWorld::builder(rk4(), 24.0)
            .force(Box::new(Gravity {
                g: [0.0, -9.81, 0.0],
            }))
            .build()
            .map_err(|e| e.to_string())?;
        w.set_dt_policy(DtPolicy::FrameFraction(1.0), 1, None)
            .map_err(|e| e.to_string())?;
        return Ok(w);
    }
    let scene = Scene::load(Path::new(&args.scene)).map_err(|e| e.to_string())?;
    let (w, _) = scene.build(None, None).map_err(|e| e.to_string())?;
    Ok(w)
}

/// Build, fill and step; errors with their exit code (2 bad input, 1 failed run).
fn run(args: &Args) -> Result<(), (u8, String)> {
    let mut w = world(args).map_err(|e| (2, e))?;
    let mut rng = SceneRng::new(0, 0);
    w.particles.reserve(args.n);
    for _ in 0..args.n {
        let p = [
            rng.range(-0.5, 0.5),
            rng.range(0.0, 1.5),
            rng.range(-0.5, 0.5),
        ];
        w.particles.push(|a| match a {
            Attribute::Position => p.to_vec(),
            Attribute::Temperature => vec![1900.0],
            Attribute::Lifetime => vec![f64::INFINITY],
            _ => vec![0.0; a.width()],
        });
    }
    let attributes = (w.particles.bytes_per_particle() * w.particles.len()) as f64;
    // step_frame, not simulate: simulate keeps a snapshot of every frame.
    let mut times = Vec::new();
    for _ in 0..args.frames {
        let start = Instant::now();
        w.step_frame().map_err(|e| (1, e.to_string()))?;
        times.push(start.elapsed().as_secs_f64());
    }
    let mb = |b: f64| b / 1e6;
    println!(
        "particles {} (after {} frames), {} B each: attributes {:.1} MB, allocated {:.1} MB",
        w.particles.len(),
        args.frames,
        w.particles.bytes_per_particle(),
        mb(attributes),
        mb(w.particles.allocated_bytes() as f64)
    );
    for (k, t) in times.iter().enumerate() {
        println!("frame {} {:.4} s", k + 1, t);
    }
    if let Some(peak) = peak_rss() {
        let budget = 1.3 * attributes + 16e6;
        println!(
            "peak RSS {:.1} MB, budget 1.3 × attributes + 16 MB = {:.1} MB, ratio {:.3}",
            mb(peak as f64),
            mb(budget),
            peak as f64 / budget
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("particle-memory: {e}");
            return ExitCode::from(2);
        }
    };
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads)
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("particle-memory: {e}");
            return ExitCode::from(1);
        }
    };
    match pool.install(|| run(&args)) {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, e)) => {
            eprintln!("particle-memory: {e}");
            ExitCode::from(code)
        }
    }
}
