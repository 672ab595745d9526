//! The gravity-only scene of the particle benchmarks (`benches/particles.rs`,
//! `benches/frames.rs`): its initial state and the hand-written RK4 loop it is measured against.

use rayon::prelude::*;
use stepwise::particles::SceneRng;

/// The frame time (s): one RK4 step per frame.
pub const DT: f64 = 1.0 / 24.0;

/// Gravity (m/s²).
pub const G: [f64; 3] = [0.0, -9.81, 0.0];

/// Initial positions of `n` particles, interleaved xyz, in [−1, 1]³.
pub fn positions(n: usize) -> Vec<f64> {
    let mut rng = SceneRng::new(0, 0);
    (0..3 * n).map(|_| rng.range(-1.0, 1.0)).collect()
}

/// Initial velocities of the gravity scene, interleaved xyz, in [−2, 2]³.
pub fn velocities(n: usize) -> Vec<f64> {
    let mut rng = SceneRng::new(1, 0);
    (0..3 * n).map(|_| rng.range(-2.0, 2.0)).collect()
}

/// Plain RK4 for `dx/dt = v, dv/dt = g` over the interleaved position and velocity columns,
/// one particle at a time with every stage in registers, chunks on rayon: what a user would
/// write by hand for this scene.
pub fn hand_gravity_rk4(h: f64, pos: &mut [f64], vel: &mut [f64]) {
    const CHUNK: usize = 2048;
    let accel = |_x: f64, _v: f64, c: usize| G[c];
    pos.par_chunks_mut(3 * CHUNK)
        .zip(vel.par_chunks_mut(3 * CHUNK))
        .for_each(|(p, v)| {
            for (x, u) in p.chunks_exact_mut(3).zip(v.chunks_exact_mut(3)) {
                for c in 0..3 {
                    let (x0, v0) = (x[c], u[c]);
                    let (k1x, k1v) = (v0, accel(x0, v0, c));
                    let (x2, v2) = (x0 + 0.5 * h * k1x, v0 + 0.5 * h * k1v);
                    let (k2x, k2v) = (v2, accel(x2, v2, c));
                    let (x3, v3) = (x0 + 0.5 * h * k2x, v0 + 0.5 * h * k2v);
                    let (k3x, k3v) = (v3, accel(x3, v3, c));
                    let (x4, v4) = (x0 + h * k3x, v0 + h * k3v);
                    let (k4x, k4v) = (v4, accel(x4, v4, c));
                    x[c] = x0 + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
                    u[c] = v0 + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
                }
            }
        });
}

/// The gravity-only world (RK4, one step per frame at 24 fps) with `n` particles at
/// [`positions`] and [`velocities`].
pub fn gravity_world(n: usize) -> stepwise::particles::ParticleWorld {
    use stepwise::integrate::DtPolicy;
    use stepwise::particles::{Attribute, Gravity, ParticleWorld};
    let mut w = ParticleWorld::builder(stepwise::scheme::rk4(), 1.0 / DT)
        .force(Box::new(Gravity { g: G }))
        .build()
        .unwrap();
    w.set_dt_policy(DtPolicy::FrameFraction(1.0 / f64::from(1)), 1, None)
        .unwrap();
    let (p, v) = (positions(n), velocities(n));
    for i in 0..n {
        w.particles.push(|a| match a {
            Attribute::Position => p[3 * i..3 * i + 3].to_vec(),
            Attribute::Velocity => v[3 * i..3 * i + 3].to_vec(),
            _ => vec![0.0; a.width()],
        });
    }
    w
}

/// The largest `|a − b|` over two coordinate arrays.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}
