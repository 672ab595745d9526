//! Block evaluation of many independent particles, and the block-wise explicit Runge–Kutta
//! stepper [`BlockRk`].
//!
//! A [`ParticleVelocity`] is the velocity of `count` particles of `width` components each,
//! where each particle's velocity depends only on its own components and `t` (the system is
//! *elementwise by blocks*: its Jacobian is block-diagonal). The user writes the velocity of
//! one particle ([`ParticleVelocity::velocity_of`]) and, for speed, of [`LANES`] particles at
//! once in structure-of-arrays lanes ([`ParticleVelocity::velocity_lanes`], with the
//! vectorised `sin`/`cos`/`exp` of [`crate::simd`]). Wrapped in [`Particles`] it is an ordinary
//! [`System`] (state interleaved particle by particle, `[x₀ y₀ z₀ x₁ …]`), so every
//! [`Stepper`](super::Stepper) and the frame controller accept it.
//!
//! [`BlockRk`] is an explicit tableau stepped a block of [`LANES`] particles at a time: the
//! block is gathered into lanes once, all stages run on it while it sits in registers and L1
//! (stage slopes per block, `stages × width × 8` floats, instead of `stages + 2` whole-state
//! buffers), the result is scattered back, and the blocks are spread over rayon's threads in
//! fixed chunks. Every particle's arithmetic is the same whatever the chunking, so the result
//! is bit-identical for any number of threads, and with the scalar default of
//! `velocity_lanes` bit-identical to [`ExplicitRk`](super::ExplicitRk) on the same system.
//! It is a [`Method`]: Δt, frame landing, the step budget and the counters are the one
//! controller's ([`frames`](super::frames)).
//!
//! ```
//! use stepwise::integrate::block::{BlockRk, ParticleVelocity, Particles};
//! use stepwise::integrate::{DtPolicy, StepParams, Stepper};
//! use stepwise::simd::F64x8;
//!
//! /// Rotation about the z axis, u = (−y, x, 0).
//! struct Spin;
//! impl ParticleVelocity for Spin {
//!     fn width(&self) -> usize { 3 }
//!     fn velocity_of(&self, _t: f64, _i: usize, x: &[f64], v: &mut [f64]) {
//!         v.copy_from_slice(&[-x[1], x[0], 0.0]);
//!     }
//!     #[inline(always)]
//!     fn velocity_lanes(&self, _t: f64, _first: usize, _live: usize, x: &[F64x8], v: &mut [F64x8]) {
//!         v[0] = -x[1];
//!         v[1] = x[0];
//!         v[2] = F64x8::ZERO;
//!     }
//! }
//! let sys = Particles::new(Spin, 1000);
//! let mut x: Vec<f64> = (0..3000).map(|i| if i % 3 == 0 { 1.0 } else { 0.0 }).collect();
//! let mut st = Stepper::with_method(Box::new(BlockRk::new(&stepwise::scheme::rk4()).unwrap()),
//!     StepParams::default()).unwrap();
//! let mut t = 0.0;
//! st.advance_to(&sys, &mut t, &mut x, 1.0, 1.0, DtPolicy::Constant(0.01)).unwrap();
//! assert_eq!(t, 1.0);
//! assert!((x[0] - 1f64.cos()).abs() < 1e-9 && (x[1] - 1f64.sin()).abs() < 1e-9);
//! assert_eq!(st.stats().v_evaluations, 400); // 100 steps × 4 stages
//! ```

// Lane and component loops index on purpose: that is the shape LLVM vectorises.
#![allow(clippy::needless_range_loop)]

use super::System;
use super::method::{Method, StepContext, StepFailure, StepReport};
use crate::analysis::StabilityFunction;
use crate::error::StepError;
use crate::scheme::Scheme;
pub use crate::simd::{F64x8, LANES};
use rayon::prelude::*;

/// The most components per particle a block kernel holds (positions, velocities and a few
/// more attributes).
pub const MAX_WIDTH: usize = 16;

/// The most stages of a tableau [`BlockRk`] steps.
pub const MAX_STAGES: usize = 16;

/// Particles per rayon task of [`BlockRk`] (a multiple of [`LANES`]): large enough that the
/// scheduling is negligible, small enough that two threads share the work evenly at 10⁴
/// particles. The result does not depend on it.
pub const CHUNK: usize = 1024;

/// The velocity of `count` independent particles of [`width`](Self::width) components each:
/// particle `i`'s velocity depends only on its own components and `t`.
pub trait ParticleVelocity: Sync {
    /// Components per particle (at most [`MAX_WIDTH`]).
    fn width(&self) -> usize;

    /// The velocity of particle `i` at `(x, t)`: `x` and `v` have [`width`](Self::width)
    /// entries.
    fn velocity_of(&self, t: f64, i: usize, x: &[f64], v: &mut [f64]);

    /// The velocity of the [`LANES`] particles `first, first + 1, …` at once:
    /// `x[c].0[l]` is component `c` of particle `first + l` (structure of arrays, `width`
    /// lane vectors), and so is `v[c].0[l]`. Lanes `live..LANES` (in the last block only)
    /// are padding: they hold copies of particle `first + live − 1` and their results are
    /// dropped (a per-particle parameter table is read at `first + l.min(live − 1)`). The
    /// default calls [`velocity_of`](Self::velocity_of) lane by lane. An implementation with
    /// [`F64x8`] arithmetic vectorises; mark it `#[inline(always)]` so it compiles for the
    /// instruction set [`dispatch`](crate::simd::dispatch) selects.
    #[inline(always)]
    fn velocity_lanes(&self, t: f64, first: usize, live: usize, x: &[F64x8], v: &mut [F64x8]) {
        let w = x.len();
        let mut xs = [0.0; MAX_WIDTH];
        let mut vs = [0.0; MAX_WIDTH];
        for l in 0..LANES {
            for c in 0..w {
                xs[c] = x[c].0[l];
            }
            self.velocity_of(t, first + l.min(live - 1), &xs[..w], &mut vs[..w]);
            for c in 0..w {
                v[c].0[l] = vs[c];
            }
        }
    }
}

/// `count` particles moving by a [`ParticleVelocity`], as a [`System`] whose state holds the
/// particles one after another (`width` floats each). Its velocity is evaluated a block of
/// [`LANES`] particles at a time in the fastest instruction set the CPU has; it declares its
/// block-diagonal Jacobian ([`System::jacobian_block_size`]) and the block kernel that
/// [`BlockRk`] steps ([`System::blocks`]).
#[derive(Debug, Clone)]
pub struct Particles<P> {
    /// The per-particle velocity.
    pub velocity: P,
    count: usize,
}

impl<P: ParticleVelocity> Particles<P> {
    /// `count` particles moving by `velocity`. Panics if the width is 0 or above
    /// [`MAX_WIDTH`].
    pub fn new(velocity: P, count: usize) -> Self {
        let w = velocity.width();
        assert!(
            (1..=MAX_WIDTH).contains(&w),
            "a particle has 1 to {MAX_WIDTH} components, not {w}"
        );
        Self { velocity, count }
    }

    /// Number of particles.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Change the number of particles (births and deaths between steps).
    pub fn set_count(&mut self, count: usize) {
        self.count = count;
    }
}

/// Gather the particles `first..first + live` of `x` (interleaved, `w` floats each, indices
/// relative to `x`) into lanes, padding with copies of the last one.
#[inline(always)]
fn gather(x: &[f64], w: usize, first: usize, live: usize, out: &mut [F64x8; MAX_WIDTH]) {
    for l in 0..LANES {
        let p = first + l.min(live - 1);
        for c in 0..w {
            out[c].0[l] = x[p * w + c];
        }
    }
}

/// Scatter the first `live` lanes back into `x`.
#[inline(always)]
fn scatter(y: &[F64x8; MAX_WIDTH], w: usize, first: usize, live: usize, x: &mut [f64]) {
    for l in 0..live {
        for c in 0..w {
            x[(first + l) * w + c] = y[c].0[l];
        }
    }
}

/// Whole-state velocity a block at a time (the body run inside [`crate::simd::dispatch`]).
#[inline(always)]
fn velocity_blocks<P: ParticleVelocity>(p: &P, t: f64, x: &[f64], out: &mut [f64]) {
    let w = p.width();
    let n = x.len() / w;
    let mut xl = [F64x8::ZERO; MAX_WIDTH];
    let mut vl = [F64x8::ZERO; MAX_WIDTH];
    for first in (0..n).step_by(LANES) {
        let live = LANES.min(n - first);
        gather(x, w, first, live, &mut xl);
        p.velocity_lanes(t, first, live, &xl[..w], &mut vl[..w]);
        scatter(&vl, w, first, live, out);
    }
}

impl<P: ParticleVelocity> System for Particles<P> {
    fn dim(&self) -> usize {
        self.count * self.velocity.width()
    }
    fn velocity(&self, t: f64, x: &[f64], out: &mut [f64]) {
        let p = &self.velocity;
        crate::simd::dispatch(
            #[inline(always)]
            || velocity_blocks(p, t, x, out),
        );
    }
    fn jacobian_block_size(&self) -> Option<usize> {
        Some(self.velocity.width())
    }
    fn blocks(&self) -> Option<&dyn BlockStep> {
        Some(self)
    }
}

/// An explicit tableau prepared for one step of size Δt: `Δt aᵢⱼ`, `Δt bᵢ`, `cᵢ Δt` (the
/// nonzero ones), in the order [`ExplicitRk`](super::ExplicitRk) sums them.
#[derive(Debug, Clone)]
pub struct StepTableau {
    stages: usize,
    /// Per stage `i`: the `(j, Δt aᵢⱼ)` with `aᵢⱼ ≠ 0`, `j < i`.
    a: Vec<Vec<(usize, f64)>>,
    /// The `(i, Δt bᵢ)` with `bᵢ ≠ 0`.
    b: Vec<(usize, f64)>,
    /// Stage time offsets `cᵢ Δt`.
    c_dt: Vec<f64>,
}

impl StepTableau {
    fn new(scheme: &Scheme, dt: f64) -> Self {
        let tab = scheme.tableau();
        let (a, b, c) = (tab.a(), tab.b(), tab.c());
        let s = tab.stages();
        Self {
            stages: s,
            a: (0..s)
                .map(|i| {
                    (0..i)
                        .filter(|&j| a[i][j] != 0.0)
                        .map(|j| (j, dt * a[i][j]))
                        .collect()
                })
                .collect(),
            b: (0..s)
                .filter(|&i| b[i] != 0.0)
                .map(|i| (i, dt * b[i]))
                .collect(),
            c_dt: c.iter().map(|&ci| ci * dt).collect(),
        }
    }
}

/// The block kernel of a system stepped by [`BlockRk`] ([`Particles`] implements it for any
/// [`ParticleVelocity`]; [`System::blocks`] hands it out).
pub trait BlockStep: Sync {
    /// Components per particle.
    fn width(&self) -> usize;
    /// One explicit step `x ← x + Σ Δt bᵢ Kᵢ` of the particles `first, first + 1, …` held in
    /// `x` (interleaved, `width` floats each), from time `t`. Returns false when a new
    /// component is NaN or infinite (`x` is then partly updated).
    fn step_particles(&self, tab: &StepTableau, t: f64, first: usize, x: &mut [f64]) -> bool;
}

/// One explicit step of the particles in `x`, a block of lanes at a time, every stage on the
/// block before the next block (the body run inside [`crate::simd::dispatch`]).
#[inline(always)]
fn step_blocks<P: ParticleVelocity>(
    p: &P,
    tab: &StepTableau,
    t: f64,
    first: usize,
    x: &mut [f64],
) -> bool {
    let w = p.width();
    let n = x.len() / w;
    let mut x0 = [F64x8::ZERO; MAX_WIDTH];
    let mut y = [F64x8::ZERO; MAX_WIDTH];
    let mut k = [[F64x8::ZERO; MAX_WIDTH]; MAX_STAGES];
    let mut bad = 0u64;
    for b in (0..n).step_by(LANES) {
        let live = LANES.min(n - b);
        gather(x, w, b, live, &mut x0);
        for i in 0..tab.stages {
            let (done, rest) = k.split_at_mut(i);
            let ti = t + tab.c_dt[i];
            if tab.a[i].is_empty() {
                p.velocity_lanes(ti, first + b, live, &x0[..w], &mut rest[0][..w]);
            } else {
                y[..w].copy_from_slice(&x0[..w]);
                for &(j, aij) in &tab.a[i] {
                    for c in 0..w {
                        y[c] += aij * done[j][c];
                    }
                }
                p.velocity_lanes(ti, first + b, live, &y[..w], &mut rest[0][..w]);
            }
        }
        y[..w].copy_from_slice(&x0[..w]);
        for &(i, bi) in &tab.b {
            for c in 0..w {
                y[c] += bi * k[i][c];
            }
        }
        for c in 0..w {
            for l in 0..live {
                bad |= ((y[c].0[l].to_bits() & EXP) == EXP) as u64;
            }
        }
        scatter(&y, w, b, live, x);
    }
    bad == 0
}

const EXP: u64 = 0x7ff0_0000_0000_0000;

impl<P: ParticleVelocity> BlockStep for Particles<P> {
    fn width(&self) -> usize {
        self.velocity.width()
    }
    fn step_particles(&self, tab: &StepTableau, t: f64, first: usize, x: &mut [f64]) -> bool {
        let p = &self.velocity;
        crate::simd::dispatch(
            #[inline(always)]
            || step_blocks(p, tab, t, first, x),
        )
    }
}

/// An explicit Runge–Kutta tableau stepped a block of particles at a time (see the [module
/// docs](self)): for systems that hand out a [`BlockStep`] kernel ([`Particles`]). Memory:
/// one copy of the state (so that a step whose result is not finite leaves `x` as it was)
/// and a bounded scratch per thread.
#[derive(Debug, Clone)]
pub struct BlockRk {
    scheme: Scheme,
    r: StabilityFunction,
    save: Vec<f64>,
}

impl BlockRk {
    /// The block stepper for an explicit `scheme` (its Butcher tableau; a Shu–Osher form is
    /// stepped in its Butcher form). Refuses implicit tableaux and more than [`MAX_STAGES`]
    /// stages.
    pub fn new(scheme: &Scheme) -> Result<Self, StepError> {
        let unsupported = |reason: String| StepError::Unsupported {
            scheme: scheme.id().to_string(),
            reason,
        };
        if !scheme.tableau().is_explicit() {
            return Err(unsupported(
                "the block stepper runs explicit tableaux only".to_string(),
            ));
        }
        if scheme.stages() > MAX_STAGES {
            return Err(unsupported(format!(
                "the block stepper runs at most {MAX_STAGES} stages, not {}",
                scheme.stages()
            )));
        }
        Ok(Self {
            r: StabilityFunction::from_tableau(scheme.tableau()),
            scheme: scheme.clone(),
            save: Vec::new(),
        })
    }
}

impl Method for BlockRk {
    tableau_method_accessors!();
    fn resize(&mut self, _n: usize) {
        self.save = Vec::new();
    }
    fn try_step(
        &mut self,
        sys: &dyn System,
        ctx: &mut StepContext<'_>,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<StepReport, StepFailure> {
        let Some(kernel) = sys.blocks() else {
            return Err(StepFailure::Error(StepError::Unsupported {
                scheme: self.scheme.id().to_string(),
                reason: "the block stepper needs a system of independent particles \
                         (integrate::block::Particles)"
                    .to_string(),
            }));
        };
        let w = kernel.width();
        let tab = StepTableau::new(&self.scheme, dt);
        // each task saves its own chunk (in parallel, while it is in cache) for the restore
        self.save.resize(x.len(), 0.0);
        let ok = x
            .par_chunks_mut(CHUNK * w)
            .zip(self.save.par_chunks_mut(CHUNK * w))
            .enumerate()
            .map(|(ci, (xc, saved))| {
                saved.copy_from_slice(xc);
                kernel.step_particles(&tab, t, ci * CHUNK, xc)
            })
            .reduce(|| true, |a, b| a && b);
        ctx.stats.v_evaluations += tab.stages as u64;
        if !ok {
            x.copy_from_slice(&self.save);
            return Err(StepFailure::NonFinite);
        }
        Ok(StepReport::default())
    }
}
