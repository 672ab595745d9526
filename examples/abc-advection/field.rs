//! The ABC flow of the `abc-advection` example, the `abc` benchmark and the block-stepping
//! test, written the way a user of the crate writes a field: outside the crate, through its
//! public API only (`integrate::block::ParticleVelocity`, `simd::F64x8`).
//!
//! A multi-scale, time-varying Arnold–Beltrami–Childress flow: four modes of wavenumber
//! `k = 1, 2, 4, 8`, amplitude `1/k` and phase `ω t` with `ω = (m + 1)/2`,
//!
//! ```text
//! u = Σ_m (1/k) (A sin(k z + ωt) + C cos(k y + ωt))
//! v = Σ_m (1/k) (B sin(k x + ωt) + A cos(k z + ωt))
//! w = Σ_m (1/k) (C sin(k y + ωt) + B cos(k x + ωt))
//! ```
//!
//! with `A = 1, B = √(2/3), C = √(1/3)`: 24 sines and cosines per evaluation (12 `sin_cos`).
//! The same arithmetic as `benches/anchor/abc.c`.

#![allow(dead_code)] // each of the three users needs a different part

use rayon::prelude::*;
use stepwise::integrate::block::{BlockRk, ParticleVelocity, Particles};
use stepwise::integrate::{DtPolicy, StepParams, Stepper};
use stepwise::simd::{F64x8, LANES, dispatch, sin_cos};

/// Number of modes.
pub const MODES: usize = 4;
/// The amplitudes A, B, C.
pub const AMP: [f64; 3] = [1.0, 0.816496580927726, 0.5773502691896257];
/// The time step of the workload.
pub const DT: f64 = 0.01;

/// The ABC flow as a particle velocity (3 components per particle).
#[derive(Debug, Clone, Copy)]
pub struct Abc;

/// The flow at one point with any `sin_cos` (the library's for the scalar reference, the
/// crate's vectorised one for the block path's scalar default).
#[inline(always)]
pub fn velocity_with(sc: impl Fn(f64) -> (f64, f64), t: f64, p: [f64; 3]) -> [f64; 3] {
    let [a, b, c] = AMP;
    let mut u = [0.0; 3];
    for m in 0..MODES {
        let k = (1u32 << m) as f64;
        let amp = 1.0 / k;
        let ph = 0.5 * (m as f64 + 1.0) * t;
        let (sx, cx) = sc(k * p[0] + ph);
        let (sy, cy) = sc(k * p[1] + ph);
        let (sz, cz) = sc(k * p[2] + ph);
        u[0] += amp * (a * sz + c * cy);
        u[1] += amp * (b * sx + a * cz);
        u[2] += amp * (c * sy + b * cx);
    }
    u
}

/// The flow at [`stepwise::simd::LANES`] points at once (structure of arrays).
#[inline(always)]
pub fn velocity_lanes(t: f64, x: [F64x8; 3]) -> [F64x8; 3] {
    let [a, b, c] = AMP;
    let mut u = [F64x8::ZERO; 3];
    for m in 0..MODES {
        let k = (1u32 << m) as f64;
        let amp = 1.0 / k;
        let ph = 0.5 * (m as f64 + 1.0) * t;
        let (sx, cx) = (k * x[0] + ph).sin_cos();
        let (sy, cy) = (k * x[1] + ph).sin_cos();
        let (sz, cz) = (k * x[2] + ph).sin_cos();
        u[0] += amp * (a * sz + c * cy);
        u[1] += amp * (b * sx + a * cz);
        u[2] += amp * (c * sy + b * cx);
    }
    u
}

impl ParticleVelocity for Abc {
    fn width(&self) -> usize {
        3
    }
    fn velocity_of(&self, t: f64, _i: usize, x: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&velocity_with(sin_cos, t, [x[0], x[1], x[2]]));
    }
    #[inline(always)]
    fn velocity_lanes(&self, t: f64, _first: usize, _live: usize, x: &[F64x8], v: &mut [F64x8]) {
        let u = velocity_lanes(t, [x[0], x[1], x[2]]);
        v[..3].copy_from_slice(&u);
    }
}

/// `n` starting points in `[0, 2π)³`, interleaved xyz: `2π frac(i g_c)` on the R3 additive
/// recurrence (the same doubles as the C anchor's).
pub fn initial_positions(n: usize) -> Vec<f64> {
    const G: [f64; 3] = [0.8191725133961645, 0.6710436067037893, 0.5497004779019703];
    let mut x = Vec::with_capacity(3 * n);
    for i in 0..n {
        for g in G {
            let q = i as f64 * g;
            x.push(std::f64::consts::TAU * (q - q.floor()));
        }
    }
    x
}

/// One classical RK4 step of one particle with the library's `sin_cos`: the plain scalar
/// loop a user would write, and the reference the block stepper is tested against.
#[inline(always)]
pub fn rk4_scalar(t: f64, dt: f64, p: [f64; 3]) -> [f64; 3] {
    let v = |t: f64, q: [f64; 3]| velocity_with(f64::sin_cos, t, q);
    let add =
        |q: [f64; 3], h: f64, k: [f64; 3]| [q[0] + h * k[0], q[1] + h * k[1], q[2] + h * k[2]];
    let k1 = v(t, p);
    let k2 = v(t + 0.5 * dt, add(p, 0.5 * dt, k1));
    let k3 = v(t + 0.5 * dt, add(p, 0.5 * dt, k2));
    let k4 = v(t + dt, add(p, dt, k3));
    std::array::from_fn(|c| {
        p[c] + dt / 6.0 * k1[c] + dt / 3.0 * k2[c] + dt / 3.0 * k3[c] + dt / 6.0 * k4[c]
    })
}

/// The sum of all coordinates (the example's checksum).
pub fn checksum(x: &[f64]) -> f64 {
    x.iter().sum()
}

/// The plain loop: every particle stepped by scalar RK4 with the library's `sin_cos`, on
/// rayon's threads.
pub fn step_plain(x: &mut [f64], steps: usize) {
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

/// The hand-vectorised loop: RK4 on [`F64x8`] lanes of structure-of-arrays coordinates, in
/// the widest instruction set, on rayon's threads.
pub fn step_lanes(soa: &mut [Vec<f64>; 3], steps: usize) {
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

#[inline(always)]
fn lanes_chunk(t: f64, mut c: [&mut [f64]; 3]) {
    let n = c[0].len();
    let h = DT;
    for b in (0..n).step_by(LANES) {
        let live = LANES.min(n - b);
        let load = |v: &[f64]| F64x8::from_fn(|l| v[b + l.min(live - 1)]);
        let p = [load(c[0]), load(c[1]), load(c[2])];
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
        for (cc, o) in c.iter_mut().zip(out) {
            cc[b..b + live].copy_from_slice(&o.0[..live]);
        }
    }
}

/// Through the public API: `Particles<Abc>` stepped by [`BlockRk`] (`block`) or the ordinary
/// explicit RK4 method (whole-state stage buffers) under the `Stepper`'s frame controller, one
/// frame of `steps` steps of Δt. Checks the step count.
pub fn step_stepper(x: &mut [f64], steps: usize, block: bool) -> Result<(), String> {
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
