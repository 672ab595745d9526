//! Particle-steps per second: first-order motion in the curl-noise field with RK4 through the
//! effect machinery (`ParticleWorld::step_frame`, the shared `Stepper`) against a plain
//! hand-written loop over the same field, on one and two rayon threads; a gravity-only world
//! (the physics costs nothing, so this is the machinery's own overhead) against a hand-written
//! RK4 loop over the same position and velocity columns; and one campfire frame at 10⁶ live
//! sparks.
//!
//! Run: `cargo bench --bench particles` (or a group: `cargo bench --bench particles -- gravity`).
//! Throughput is reported in elements = particle-steps; one frame is one RK4 step.

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use stepwise::particles::{Attribute, Scene};

#[path = "common/curl.rs"]
mod curl;
#[path = "common/gravity.rs"]
mod gravity;

use curl::{curl_world, hand_curl_rk4, noise};
use gravity::{DT, gravity_world, hand_gravity_rk4, max_abs_diff, positions, velocities};

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

fn curl_noise_rk4(c: &mut Criterion) {
    let mut g = c.benchmark_group("curl-noise-rk4");
    g.sample_size(10);
    for n in [100_000usize, 1_000_000] {
        g.throughput(Throughput::Elements(n as u64));
        for threads in [1usize, 2] {
            let pool = pool(threads);
            let mut w = curl_world(n);
            g.bench_function(
                BenchmarkId::new(format!("machinery/{threads}-thread"), n),
                |b| b.iter(|| pool.install(|| w.step_frame().unwrap())),
            );
            let f = noise();
            let mut x = positions(n);
            let mut t = 0.0;
            g.bench_function(
                BenchmarkId::new(format!("hand-written/{threads}-thread"), n),
                |b| {
                    b.iter(|| {
                        pool.install(|| hand_curl_rk4(&f, t, &mut x));
                        t += DT;
                        black_box(&x);
                    })
                },
            );
        }
    }
    g.finish();
}

fn gravity_rk4(c: &mut Criterion) {
    // Both contestants agree (RK4 is exact for a parabola, so only round-off differs).
    let n = 10_000;
    let mut w = gravity_world(n);
    let (mut p, mut v) = (positions(n), velocities(n));
    for _ in 0..3 {
        w.step_frame().unwrap();
        hand_gravity_rk4(DT, &mut p, &mut v);
    }
    let got = w.particles.column(Attribute::Position).unwrap();
    let diff = max_abs_diff(got, &p);
    assert!(diff < 1e-12, "machinery and hand loop differ by {diff}");

    let mut g = c.benchmark_group("gravity-rk4");
    g.sample_size(20);
    for n in [100_000usize, 1_000_000] {
        g.throughput(Throughput::Elements(n as u64));
        for threads in [1usize, 2] {
            let pool = pool(threads);
            let mut w = gravity_world(n);
            g.bench_function(
                BenchmarkId::new(format!("machinery/{threads}-thread"), n),
                |b| b.iter(|| pool.install(|| w.step_frame().unwrap())),
            );
            let (mut p, mut v) = (positions(n), velocities(n));
            g.bench_function(
                BenchmarkId::new(format!("hand-written/{threads}-thread"), n),
                |b| {
                    b.iter(|| {
                        pool.install(|| hand_gravity_rk4(DT, &mut p, &mut v));
                        black_box((&p, &v));
                    })
                },
            );
        }
    }
    g.finish();
}

fn campfire_million(c: &mut Criterion) {
    let scene = Scene::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/campfire.toml"
    )))
    .unwrap();
    let n = 1_000_000usize;
    let mut g = c.benchmark_group("campfire-frame");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n as u64));
    for threads in [1usize, 2] {
        let pool = pool(threads);
        g.bench_function(BenchmarkId::new(format!("{threads}-thread"), n), |b| {
            b.iter_batched(
                || {
                    let (mut w, _) = scene.build(None, None).unwrap();
                    let p = positions(n);
                    for i in 0..n {
                        w.particles.push(|a| match a {
                            Attribute::Position => p[3 * i..3 * i + 3].to_vec(),
                            Attribute::Temperature => vec![1900.0],
                            _ => vec![0.0; a.width()],
                        });
                    }
                    w
                },
                |mut w| {
                    pool.install(|| w.step_frame().unwrap());
                    w
                },
                BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

criterion_group!(benches, curl_noise_rk4, gravity_rk4, campfire_million);
criterion_main!(benches);
