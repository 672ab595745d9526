//! Frame times of the particle world against hand-written loops, alternated in rounds so that
//! the ratios come from one run (issue 16):
//!
//! * `gravity`: the gravity-only scene (RK4, one step per frame: the physics costs nothing,
//!   so this is the machinery's own cost), `ParticleWorld::step_frame` against the plain
//!   hand-written RK4 loop over the same position and velocity columns
//!   (`benches/common/gravity.rs`), at N = 10⁵ and 10⁶ on one and two threads;
//! * `curl`: first-order motion in a curl-noise field (RK4, one step per frame), the
//!   machinery against the plain hand-written loop over the same field's batch evaluation
//!   (`benches/common/curl.rs`; the criterion version is `benches/particles.rs`), at
//!   N = 10⁵ and 10⁶ on one and two threads;
//! * `campfire`: one frame of the shipped campfire scene with 10⁶ live sparks (plume and curl
//!   noise, cooling, deaths), against `fields`: the four RK4 evaluations of the same two
//!   fields at the same points and nothing else (the field arithmetic every RK4 frame of this
//!   scene needs, whoever steps it), on one and two threads.
//!
//! Run: `cargo bench --bench frames` (`FRAMES_ROUNDS`, default 5, sets the rounds; each
//! figure is the median over the rounds; `FRAMES_ONLY=gravity,curl` runs only those parts). `cargo test --benches` runs one small round.

#[path = "common/curl.rs"]
mod curl;
#[path = "common/gravity.rs"]
mod gravity;

use curl::{curl_world, hand_curl_rk4, noise};
use gravity::{DT, gravity_world, hand_gravity_rk4, max_abs_diff, positions, velocities};
use rayon::prelude::*;
use std::hint::black_box;
use std::time::Instant;
use stepwise::particles::{Attribute, Field, ParticleWorld, Scene};

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Seconds of `f`.
fn time(f: impl FnOnce()) -> f64 {
    let start = Instant::now();
    f();
    start.elapsed().as_secs_f64()
}

/// The campfire scene's world with `n` hot sparks spread over the plume (none dies in the
/// first frame).
fn campfire(scene: &Scene, n: usize) -> ParticleWorld {
    let (mut w, _) = scene.build(None, None).unwrap();
    let p = positions(n);
    for i in 0..n {
        w.particles.push(|a| match a {
            Attribute::Position => {
                vec![0.3 * p[3 * i], 0.9 + 0.8 * p[3 * i + 1], 0.3 * p[3 * i + 2]]
            }
            Attribute::Temperature => vec![1900.0],
            _ => vec![0.0; a.width()],
        });
    }
    w
}

/// The fields' part of an RK4 frame: four evaluations of every field at `n` points (the
/// points do not move: the arithmetic is the same), tiles of 64 in parallel chunks.
fn fields_only(fields: &[Box<dyn Field>], soa: &[Vec<f64>; 3], out: &mut [Vec<f64>; 3]) {
    const CHUNK: usize = 4096;
    let [ox, oy, oz] = out;
    ox.par_chunks_mut(CHUNK)
        .zip(oy.par_chunks_mut(CHUNK))
        .zip(oz.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(k, ((ox, oy), oz))| {
            let a = k * CHUNK;
            let t = [0.5; 64];
            for f0 in (0..ox.len()).step_by(64) {
                let m = 64.min(ox.len() - f0);
                let x = [
                    &soa[0][a + f0..a + f0 + m],
                    &soa[1][a + f0..a + f0 + m],
                    &soa[2][a + f0..a + f0 + m],
                ];
                for _stage in 0..4 {
                    for f in fields {
                        f.add_velocity_soa(
                            &t[..m],
                            x,
                            [
                                &mut ox[f0..f0 + m],
                                &mut oy[f0..f0 + m],
                                &mut oz[f0..f0 + m],
                            ],
                        );
                    }
                }
            }
        });
}

/// Median seconds of a machinery frame of `w` and of one run of `hand`, alternated over
/// `rounds` rounds (at least 3) on `pool`.
fn alternate(
    rounds: usize,
    pool: &rayon::ThreadPool,
    w: &mut ParticleWorld,
    mut hand: impl FnMut() + Send,
) -> (f64, f64) {
    let (mut machinery, mut hand_times) = (Vec::new(), Vec::new());
    for _ in 0..rounds.max(3) {
        machinery.push(time(|| pool.install(|| w.step_frame().unwrap())));
        hand_times.push(time(|| pool.install(&mut hand)));
    }
    (median(machinery), median(hand_times))
}

/// Print a workload's rates and the machinery/hand time ratio.
fn report(label: &str, n: usize, threads: usize, (m, h): (f64, f64)) {
    println!(
        "{label:<8} N = {n:>7}, {threads} thread(s): machinery {:>8.2} M particle-steps/s, hand-written {:>8.2} M  machinery/hand time = {:.2}",
        n as f64 / m / 1e6,
        n as f64 / h / 1e6,
        m / h
    );
}

fn main() {
    // `cargo bench` passes `--bench`; `cargo test --benches` runs this with no `--bench`:
    // then one small round checks that everything runs.
    let quick = !std::env::args().any(|a| a == "--bench");
    let rounds: usize = std::env::var("FRAMES_ROUNDS")
        .ok()
        .and_then(|r| r.parse().ok())
        .unwrap_or(5)
        .max(1);
    let rounds = if quick { 1 } else { rounds };
    // `FRAMES_ONLY=gravity` (or `curl`, `campfire`, comma-separated) runs only those parts
    let only = std::env::var("FRAMES_ONLY").unwrap_or_default();
    let part = |name: &str| only.is_empty() || only.split(',').any(|p| p == name);
    println!("frames: dispatch {}", stepwise::simd::instruction_set());
    let sizes: &[usize] = if quick {
        &[3000]
    } else {
        &[100_000, 1_000_000]
    };
    for &n in sizes.iter().filter(|_| part("gravity")) {
        for threads in [1usize, 2] {
            let pool = pool(threads);
            let mut w = gravity_world(n);
            let (mut p, mut v) = (positions(n), velocities(n));
            let times = alternate(rounds, &pool, &mut w, || {
                hand_gravity_rk4(DT, &mut p, &mut v);
                black_box((&p, &v));
            });
            // both contestants took the same steps: RK4 is exact for a parabola, so they
            // agree to round-off
            let got = w.particles.column(Attribute::Position).unwrap();
            let diff = max_abs_diff(got, &p);
            assert!(diff < 1e-9, "machinery and hand loop differ by {diff}");
            report("gravity", n, threads, times);
        }
    }
    for &n in sizes.iter().filter(|_| part("curl")) {
        for threads in [1usize, 2] {
            let pool = pool(threads);
            let mut w = curl_world(n);
            let (f, mut x, mut t) = (noise(), positions(n), 0.0);
            let times = alternate(rounds, &pool, &mut w, || {
                hand_curl_rk4(&f, t, &mut x);
                t += DT;
                black_box(&x);
            });
            // the same field and the same RK4 steps: they agree to round-off
            let got = w.particles.column(Attribute::Position).unwrap();
            let diff = max_abs_diff(got, &x);
            assert!(diff < 1e-9, "machinery and hand loop differ by {diff}");
            report("curl", n, threads, times);
        }
    }
    let scene = Scene::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/campfire.toml"
    )))
    .unwrap();
    let n = if quick { 3000 } else { 1_000_000 };
    for threads in [1usize, 2].into_iter().filter(|_| part("campfire")) {
        let pool = pool(threads);
        let (mut frame, mut fields) = (Vec::new(), Vec::new());
        let world = campfire(&scene, n);
        let p = world.particles.column(Attribute::Position).unwrap();
        let soa: [Vec<f64>; 3] =
            std::array::from_fn(|c| p.iter().skip(c).step_by(3).copied().collect());
        let mut out: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; n]);
        drop(world);
        for _ in 0..rounds {
            let mut w = campfire(&scene, n);
            frame.push(time(|| pool.install(|| w.step_frame().unwrap())));
            assert!(w.particles.len() >= n, "no spark died in the first frame");
            drop(w);
            let f = &scene.build(None, None).unwrap().0.fields;
            fields.push(time(|| pool.install(|| fields_only(f, &soa, &mut out))));
            black_box(&out);
        }
        let (fr, fi) = (median(frame), median(fields));
        println!(
            "campfire N = {n:>7}, {threads} thread(s): one frame {fr:.4} s, the fields' four evaluations alone {fi:.4} s  frame/fields = {:.2}",
            fr / fi
        );
    }
}
