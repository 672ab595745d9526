//! The curl-noise workload of the particle benchmarks (`benches/particles.rs`,
//! `benches/frames.rs`): first-order motion in a curl-noise field with RK4, one step per
//! frame, and the plain hand-written loop over the same field it is measured against.

use super::gravity::{DT, positions};
use rayon::prelude::*;
use stepwise::particles::{Attribute, CurlNoise, Field, ParticleWorld};
use stepwise::scheme::rk4;

/// The curl-noise field of the workload.
pub fn noise() -> CurlNoise {
    CurlNoise::new(0.7, 0.35, 2, 4, 1.0, 1)
}

/// The curl-noise world (RK4, one step per frame) with `n` particles at [`positions`].
pub fn curl_world(n: usize) -> ParticleWorld {
    let fields: Vec<Box<dyn Field>> = vec![Box::new(noise())];
    let mut w = ParticleWorld::builder(rk4(), 24.0)
        .fields(fields)
        .build()
        .unwrap();
    w.set_dt_policy(stepwise::integrate::DtPolicy::FrameFraction(1.0), 1, None)
        .unwrap();
    let p = positions(n);
    for i in 0..n {
        w.particles.push(|a| match a {
            Attribute::Position => p[3 * i..3 * i + 3].to_vec(),
            _ => vec![0.0; a.width()],
        });
    }
    w
}

/// Plain RK4 over an interleaved xyz array, chunk by chunk on rayon, the field called directly
/// (static dispatch) through its batch evaluation: the same arithmetic as the machinery's.
pub fn hand_curl_rk4(f: &CurlNoise, t: f64, x: &mut [f64]) {
    const CHUNK: usize = 2048;
    x.par_chunks_mut(3 * CHUNK).for_each_init(
        || vec![0.0; 6 * 3 * CHUNK],
        |buf, p| {
            let m = p.len();
            let (k1, rest) = buf.split_at_mut(3 * CHUNK);
            let (k2, rest) = rest.split_at_mut(3 * CHUNK);
            let (k3, rest) = rest.split_at_mut(3 * CHUNK);
            let (k4, rest) = rest.split_at_mut(3 * CHUNK);
            let (y, ts) = rest.split_at_mut(3 * CHUNK);
            let (k1, k2, k3, k4, y) = (
                &mut k1[..m],
                &mut k2[..m],
                &mut k3[..m],
                &mut k4[..m],
                &mut y[..m],
            );
            let n = m / 3;
            let (t0, rest) = ts.split_at_mut(CHUNK);
            let (th, rest) = rest.split_at_mut(CHUNK);
            let t1 = &mut rest[..n];
            let (t0, th) = (&mut t0[..n], &mut th[..n]);
            t0.fill(t);
            th.fill(t + 0.5 * DT);
            t1.fill(t + DT);
            k1.fill(0.0);
            f.add_velocity(t0, p, k1);
            for i in 0..m {
                y[i] = p[i] + 0.5 * DT * k1[i];
            }
            k2.fill(0.0);
            f.add_velocity(th, y, k2);
            for i in 0..m {
                y[i] = p[i] + 0.5 * DT * k2[i];
            }
            k3.fill(0.0);
            f.add_velocity(th, y, k3);
            for i in 0..m {
                y[i] = p[i] + DT * k3[i];
            }
            k4.fill(0.0);
            f.add_velocity(t1, y, k4);
            for i in 0..m {
                p[i] += DT / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        },
    );
}
